"""Masonry layouts: a running-bond brick wall and a voussoir arch."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from dda_fenicsx._checks import finite_number, positive_number
from dda_fenicsx.geometry.checks import _check_count, _check_mesh_order, _mesh_order_keyword
from dda_fenicsx.geometry.layout import NONMATCHING_RATIO, Layout
from dda_fenicsx.geometry.meshing import _build_polygons, _polygon_bodies, _rectangle


@_mesh_order_keyword
def brick_wall(
    rows: int,
    bricks_per_row: int,
    brick_width: float = 0.4,
    brick_height: float = 0.2,
    mesh_size: float = 0.05,
    base: bool = True,
    conforming: bool = True,
    *,
    base_height: float | None = None,
    base_margin: float | None = None,
    mesh_order: Literal[1, 2] = 1,
    name: str = "brick_wall",
    verbose: bool = False,
) -> Layout:
    """Mesh a running-bond brick wall, optionally on a base.

    The wall spans ``[-W/2, W/2] x [0, rows * brick_height]`` with
    ``W = bricks_per_row * brick_width``. Even rows (0, 2, ...) hold
    ``bricks_per_row`` full bricks; odd rows are shifted by half a brick and
    hold a half brick at each end and ``bricks_per_row - 1`` full bricks in
    between, so the wall has straight ends. Columns are numbered from the
    left. In a non-matching wall the rows alternate between the sizes
    ``NONMATCHING_RATIO * mesh_size`` and ``mesh_size`` (the base has
    ``mesh_size``), and the node counts of the vertical joints are shifted
    so their nodes do not meet either.

    Args:
        rows: Number of brick rows, >= 1.
        bricks_per_row: Full bricks in an even row, >= 1.
        brick_width: Full brick width (m).
        brick_height: Brick height (m).
        mesh_size: Element size (m).
        base: Put the wall on a base body named ``"base"``.
        conforming: Coincident interface nodes (True) or non-matching ones.
        base_height: Base height; default ``brick_height``.
        base_margin: Base overhang beyond each wall end; default
            ``brick_width``.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2; formerly ``degree`` (deprecated).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout` with bodies ``["base", "brick_r0_c0", ...]`` row by
        row, curves ``"<body>_bottom"``, ``"_right"``, ``"_top"``, ``"_left"``;
        ``info`` has ``"rows"``, ``"bricks_per_row"``, ``"n_bricks"``,
        ``"brick_width"``, ``"brick_height"``, ``"wall_width"``,
        ``"wall_height"``, ``"base_width"``, ``"base_height"``,
        ``"mesh_size"``.

    Raises:
        ValueError: For ``rows < 1``, ``bricks_per_row < 1`` or a
            non-positive dimension or size.
    """
    mesh_order = _check_mesh_order(mesh_order)
    n_rows = _check_count("rows", rows)
    n_cols = _check_count("bricks_per_row", bricks_per_row)
    bw = positive_number("brick_width", brick_width)
    bh = positive_number("brick_height", brick_height)
    h = positive_number("mesh_size", mesh_size)
    sh = bh if base_height is None else positive_number("base_height", base_height)
    margin = bw if base_margin is None else finite_number("base_margin", base_margin)
    if margin < 0.0:
        raise ValueError(f"base_margin must be >= 0, got {base_margin!r}")
    wall = n_cols * bw
    left = -wall / 2
    bodies = []
    if base:
        bodies.append(_rectangle("base", left - margin, -sh, wall + 2 * margin, sh, h))
    for r in range(n_rows):
        size = h if conforming else h * (NONMATCHING_RATIO if r % 2 == 0 else 1.0)
        if r % 2 == 0:
            edges = [left + c * bw for c in range(n_cols + 1)]
        else:
            edges = [left] + [left + (c + 0.5) * bw for c in range(n_cols)] + [left + wall]
        edges[-1] = left + wall  # exact straight right end
        for c in range(len(edges) - 1):
            bodies.append(
                _rectangle(f"brick_r{r}_c{c}", edges[c], r * bh, edges[c + 1] - edges[c], bh, size)
            )
    info = {
        "rows": n_rows,
        "bricks_per_row": n_cols,
        "n_bricks": len(bodies) - (1 if base else 0),
        "brick_width": bw,
        "brick_height": bh,
        "wall_width": wall,
        "wall_height": n_rows * bh,
        "base": bool(base),
        "base_width": wall + 2 * margin if base else None,
        "base_height": sh if base else None,
        "mesh_size": h,
    }
    return _build_polygons(name, bodies, bool(conforming), mesh_order, verbose, info)


@_mesh_order_keyword
def voussoir_arch(
    n_voussoirs: int = 9,
    inner_radius: float = 2.0,
    thickness: float = 0.4,
    mesh_size: float = 0.1,
    *,
    span_angle: float = 180.0,
    segments: int = 2,
    base_height: float = 0.5,
    base_overhang: float = 0.5,
    conforming: bool = True,
    mesh_order: Literal[1, 2] = 1,
    name: str = "voussoir_arch",
    verbose: bool = False,
) -> Layout:
    """Mesh a circular arch of voussoirs with radial joints, springing from a base block.

    The arch is centred at the origin and symmetric about the y axis: its joints are
    radial, at angles 90 deg +/- span_angle / 2 + k span_angle / n from the x axis.
    Intrados and extrados are polygons of ``segments`` chords per voussoir (blocks
    are polygons). For a span of 180 deg the springings lie on y = 0, on the top of
    the base block ``[-(r + t + overhang), r + t + overhang] x [-base_height, 0]``;
    for smaller spans the base is not built (``base_height=0`` also leaves it out).

    Args:
        n_voussoirs: Number of voussoirs, >= 1.
        inner_radius: Intrados radius r (m).
        thickness: Radial thickness t of the ring (m).
        mesh_size: Element size (m): one for all, or a mapping name -> size.
        span_angle: Angle the arch subtends, degrees in (0, 180].
        segments: Chords per voussoir along the intrados and extrados, >= 1.
        base_height: Height of the base block (m); 0 builds none.
        base_overhang: How far the base extends beyond the extrados at the springings.
        conforming: Coincident interface nodes (True) or non-matching ones.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2; formerly ``degree`` (deprecated).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout` with bodies ``"base"`` (if built) and ``"voussoir0"`` ...
        (from the right springing), curves ``"<body>_side<k>"`` as :func:`polygons`;
        ``info`` has ``"n_voussoirs"``, ``"inner_radius"``, ``"thickness"``,
        ``"span_angle"``, ``"joint_angles"`` (degrees).

    Raises:
        ValueError: For a non-positive size or count, or a span outside (0, 180].
    """
    n = _check_count("n_voussoirs", n_voussoirs)
    k = _check_count("segments", segments)
    r = positive_number("inner_radius", inner_radius)
    t = positive_number("thickness", thickness)
    span = positive_number("span_angle", span_angle)
    if span > 180.0:
        raise ValueError(f"span_angle must be in (0, 180] degrees, got {span_angle!r}")
    height = finite_number("base_height", base_height)
    overhang = positive_number("base_overhang", base_overhang)
    if height < 0.0:
        raise ValueError(f"base_height must be >= 0, got {base_height!r}")
    start = math.radians(90.0 - span / 2.0)
    joints = start + math.radians(span) * np.arange(n + 1) / n
    specs: list[tuple[str, object]] = []  # (body name, its vertices), see _polygon_bodies
    if height > 0.0 and span == 180.0:
        reach = r + t + overhang
        specs.append(("base", [(-reach, -height), (reach, -height), (reach, 0.0), (-reach, 0.0)]))
    for i in range(n):
        angles = joints[i] + (joints[i + 1] - joints[i]) * np.arange(k + 1) / k
        outer = [((r + t) * math.cos(a), (r + t) * math.sin(a)) for a in angles]
        inner = [(r * math.cos(a), r * math.sin(a)) for a in angles[::-1]]
        vertices = np.array(outer + inner)
        vertices[np.abs(vertices) < 1e-14 * (r + t)] = 0.0  # springings exactly on y = 0
        specs.append((f"voussoir{i}", vertices))
    bodies = _polygon_bodies(specs, mesh_size)
    info = {
        "n_voussoirs": n,
        "inner_radius": r,
        "thickness": t,
        "span_angle": span,
        "joint_angles": np.degrees(joints).tolist(),
    }
    return _build_polygons(
        name, bodies, bool(conforming), _check_mesh_order(mesh_order), verbose, info
    )
