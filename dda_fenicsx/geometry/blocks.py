"""Layouts of blocks: rectangles, polygons, a block on a base, stacks, blocks on an incline."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np

from dda_fenicsx._checks import finite_number, positive_number
from dda_fenicsx.geometry.checks import (
    _body_sizes,
    _check_count,
    _check_mesh_order,
    _check_name,
    _mesh_order_keyword,
)
from dda_fenicsx.geometry.layout import NONMATCHING_RATIO, Layout
from dda_fenicsx.geometry.meshing import _build_polygons, _polygon_bodies, _rectangle


@_mesh_order_keyword
def rectangles(
    specs: Sequence[tuple[str, float, float, float, float]],
    mesh_size: float | Sequence[float] | Mapping[str, float],
    *,
    conforming: bool = True,
    mesh_order: Literal[1, 2] = 1,
    name: str = "rectangles",
    verbose: bool = False,
) -> Layout:
    """Mesh axis-aligned rectangular blocks, each its own body.

    Args:
        specs: ``(name, x0, y0, width, height)`` per block; ``(x0, y0)`` is the
            lower-left corner. Blocks may touch, not overlap.
        mesh_size: Target element size (m): one for all, one per block, or a
            mapping name -> size.
        conforming: Coincident interface nodes (True) or non-matching ones.
            With equal sizes and ``conforming=False`` the node counts of
            touching edges are shifted so their nodes do not meet.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2; formerly ``degree`` (deprecated).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout`; curves are ``"<name>_bottom"``, ``"_right"``,
        ``"_top"``, ``"_left"`` per block.

    Raises:
        ValueError: For an empty ``specs``, a non-positive size, a repeated
            name, or blocks overlapping along their edges when conforming.
    """
    mesh_order = _check_mesh_order(mesh_order)
    if len(specs) == 0:
        raise ValueError("rectangles needs at least one (name, x0, y0, width, height)")
    checked = []
    for spec in specs:
        if len(spec) != 5:
            raise ValueError(f"each rectangle is (name, x0, y0, width, height), got {spec!r}")
        body, x0, y0, width, height = spec
        body = _check_name(body)
        checked.append(
            (
                body,
                finite_number(f"{body}: x0", x0),
                finite_number(f"{body}: y0", y0),
                positive_number(f"{body}: width", width),
                positive_number(f"{body}: height", height),
            )
        )
    sizes = _body_sizes(mesh_size, [c[0] for c in checked])
    bodies = [_rectangle(*c, size) for c, size in zip(checked, sizes, strict=True)]
    return _build_polygons(
        name, bodies, bool(conforming), mesh_order, verbose, {"n_bodies": len(bodies)}
    )


@_mesh_order_keyword
def polygons(
    specs: Sequence[tuple[str, Sequence[Sequence[float]]]],
    mesh_size: float | Sequence[float] | Mapping[str, float],
    *,
    conforming: bool = True,
    mesh_order: Literal[1, 2] = 1,
    name: str = "polygons",
    verbose: bool = False,
) -> Layout:
    """Mesh simple polygons, each its own body.

    Args:
        specs: ``(name, vertices)`` per body, vertices an N x 2 sequence in
            counter-clockwise order, the first vertex not repeated at the end.
        mesh_size: Target element size (m): one for all, one per body, or a
            mapping name -> size.
        conforming: Coincident interface nodes (True) or non-matching ones.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2; formerly ``degree`` (deprecated).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout`; curves are ``"<name>_side<k>"``, edge k running
        from vertex k to vertex k + 1 (mod N).

    Raises:
        ValueError: For an empty ``specs``, a polygon with fewer than 3
            vertices, repeated vertices, clockwise order or self-intersection,
            a non-positive size or a repeated name.
    """
    mesh_order = _check_mesh_order(mesh_order)
    if len(specs) == 0:
        raise ValueError("polygons needs at least one (name, vertices)")
    for spec in specs:
        if len(spec) != 2:
            raise ValueError(f"each polygon is (name, vertices), got {spec!r}")
    bodies = _polygon_bodies([(_check_name(body), vertices) for body, vertices in specs], mesh_size)
    return _build_polygons(
        name, bodies, bool(conforming), mesh_order, verbose, {"n_bodies": len(bodies)}
    )


@_mesh_order_keyword
def block_on_base(
    block_width: float = 1.0,
    block_height: float = 0.5,
    base_width: float = 3.0,
    base_height: float = 1.0,
    mesh_size: float = 0.1,
    block_mesh_size: float | None = None,
    conforming: bool = True,
    mesh_order: Literal[1, 2] = 1,
    *,
    name: str = "block_on_base",
    verbose: bool = False,
) -> Layout:
    """Mesh a block resting centred on a base.

    The base is ``[-base_width/2, base_width/2] x [-base_height, 0]``, the
    block ``[-block_width/2, block_width/2] x [0, block_height]``.

    Args:
        block_width: Block width (m).
        block_height: Block height (m).
        base_width: Base width (m).
        base_height: Base height (m).
        mesh_size: Element size of the base (m).
        block_mesh_size: Element size of the block; default ``mesh_size``
            when conforming, ``NONMATCHING_RATIO * mesh_size`` otherwise.
        conforming: Coincident interface nodes (True) or non-matching ones.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2; formerly ``degree`` (deprecated).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout` with bodies ``["base", "block"]``, curves
        ``"base_bottom"``, ``"base_right"``, ``"base_top"``, ``"base_left"``,
        ``"block_bottom"``, ``"block_right"``, ``"block_top"``,
        ``"block_left"``; ``info`` has the four dimensions,
        ``"contact_length"``, ``"mesh_size"`` and ``"block_mesh_size"``.

    Raises:
        ValueError: For a non-positive dimension or size.
    """
    mesh_order = _check_mesh_order(mesh_order)
    bw = positive_number("block_width", block_width)
    bh = positive_number("block_height", block_height)
    sw = positive_number("base_width", base_width)
    sh = positive_number("base_height", base_height)
    h = positive_number("mesh_size", mesh_size)
    if block_mesh_size is None:
        hb = h if conforming else NONMATCHING_RATIO * h
    else:
        hb = positive_number("block_mesh_size", block_mesh_size)
    bodies = [
        _rectangle("base", -sw / 2, -sh, sw, sh, h),
        _rectangle("block", -bw / 2, 0.0, bw, bh, hb),
    ]
    info = {
        "block_width": bw,
        "block_height": bh,
        "base_width": sw,
        "base_height": sh,
        "contact_length": min(bw, sw),
        "mesh_size": h,
        "block_mesh_size": hb,
    }
    return _build_polygons(name, bodies, bool(conforming), mesh_order, verbose, info)


@_mesh_order_keyword
def stack(
    n_blocks: int,
    width: float = 1.0,
    height: float = 0.5,
    mesh_size: float = 0.1,
    conforming: bool = True,
    base: bool = True,
    *,
    base_width: float | None = None,
    base_height: float | None = None,
    mesh_order: Literal[1, 2] = 1,
    name: str = "stack",
    verbose: bool = False,
) -> Layout:
    """Mesh a vertical stack of equal blocks, optionally on a base.

    Block k is ``[-width/2, width/2] x [k height, (k + 1) height]``; the base
    is ``[-base_width/2, base_width/2] x [-base_height, 0]``. In a
    non-matching stack every body is meshed at ``NONMATCHING_RATIO`` times
    the size of the body below it, alternating between ``mesh_size`` and
    ``NONMATCHING_RATIO * mesh_size``.

    Args:
        n_blocks: Number of blocks, >= 1.
        width: Block width (m).
        height: Block height (m).
        mesh_size: Element size (m).
        conforming: Coincident interface nodes (True) or non-matching ones.
        base: Put the stack on a base body named ``"base"``.
        base_width: Base width; default ``3 * width``.
        base_height: Base height; default ``height``.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2; formerly ``degree`` (deprecated).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout` with bodies ``["base", "block0", ...,
        "block{n-1}"]`` (no ``"base"`` if ``base=False``), curves
        ``"<body>_bottom"``, ``"_right"``, ``"_top"``, ``"_left"``; ``info``
        has ``"n_blocks"``, ``"width"``, ``"height"``, ``"base_width"``,
        ``"base_height"``, ``"contact_length"`` (block-block) and
        ``"mesh_size"``.

    Raises:
        ValueError: For ``n_blocks < 1`` or a non-positive dimension or size.
    """
    mesh_order = _check_mesh_order(mesh_order)
    n = _check_count("n_blocks", n_blocks)
    w = positive_number("width", width)
    hgt = positive_number("height", height)
    h = positive_number("mesh_size", mesh_size)
    sw = 3.0 * w if base_width is None else positive_number("base_width", base_width)
    sh = hgt if base_height is None else positive_number("base_height", base_height)
    ratios = [1.0, NONMATCHING_RATIO]
    bodies = []
    if base:
        bodies.append(_rectangle("base", -sw / 2, -sh, sw, sh, h))
    for k in range(n):
        level = k + 1 if base else k
        size = h if conforming else h * ratios[level % 2]
        bodies.append(_rectangle(f"block{k}", -w / 2, k * hgt, w, hgt, size))
    info = {
        "n_blocks": n,
        "width": w,
        "height": hgt,
        "base": bool(base),
        "base_width": sw if base else None,
        "base_height": sh if base else None,
        "contact_length": w,
        "mesh_size": h,
    }
    return _build_polygons(name, bodies, bool(conforming), mesh_order, verbose, info)


@_mesh_order_keyword
def blocks_on_incline(
    slope: float = 30.0,
    n_blocks: int = 1,
    block_width: float = 1.0,
    block_height: float = 0.5,
    mesh_size: float = 0.1,
    *,
    spacing: float = 0.5,
    base_length: float | None = None,
    base_thickness: float = 0.5,
    conforming: bool = True,
    mesh_order: Literal[1, 2] = 1,
    name: str = "blocks_on_incline",
    verbose: bool = False,
) -> Layout:
    """Mesh a row of rectangular blocks resting on an inclined base.

    The base is the slab below the line from the origin up the slope, its bottom
    horizontal at y = -base_thickness. Block k rests on the slope with its lower
    corner at distance ``margin + k (block_width + spacing)`` along it, its sides
    along and normal to the slope (``spacing=0`` puts the blocks side by side).

    Args:
        slope: Slope angle in degrees, in [0, 90).
        n_blocks: Number of blocks, >= 1.
        block_width: Block size along the slope b (m).
        block_height: Block size normal to the slope h (m).
        mesh_size: Element size (m): one for all, or a mapping name -> size.
        spacing: Gap between neighbouring blocks along the slope (m), >= 0.
        base_length: Length of the slope surface (m); default leaves one block width
            free below and above the row.
        base_thickness: Thickness of the base below the origin (m).
        conforming: Coincident interface nodes (True) or non-matching ones.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2; formerly ``degree`` (deprecated).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout` with bodies ``"base"``, ``"block0"`` ... (up the slope),
        curves ``"<body>_side<k>"`` as :func:`polygons` (a block's ``side0`` rests on the
        slope); ``info`` has ``"slope"``, ``"n_blocks"``, ``"block_width"``,
        ``"block_height"``, ``"positions"`` (distance of each block along the slope).

    Raises:
        ValueError: For a slope outside [0, 90), a non-positive size or count, or a
            base too short for the row.
    """
    angle = finite_number("slope", slope)
    if not 0.0 <= angle < 90.0:
        raise ValueError(f"slope must be in [0, 90) degrees, got {slope!r}")
    n = _check_count("n_blocks", n_blocks)
    b = positive_number("block_width", block_width)
    h = positive_number("block_height", block_height)
    gap = finite_number("spacing", spacing)
    if gap < 0.0:
        raise ValueError(f"spacing must be >= 0, got {spacing!r}")
    thickness = positive_number("base_thickness", base_thickness)
    row = n * b + (n - 1) * gap
    length = row + 2.0 * b if base_length is None else positive_number("base_length", base_length)
    if length < row:
        raise ValueError(f"base_length ({length}) is shorter than the row of blocks ({row})")
    margin = 0.5 * (length - row)
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    along, normal = np.array([c, s]), np.array([-s, c])
    top = length * along
    specs = [("base", [(0.0, -thickness), (top[0], -thickness), tuple(top), (0.0, 0.0)])]
    positions = [margin + i * (b + gap) for i in range(n)]
    for i, position in enumerate(positions):
        corner = position * along
        specs.append(
            (
                f"block{i}",
                [
                    tuple(corner),
                    tuple(corner + b * along),
                    tuple(corner + b * along + h * normal),
                    tuple(corner + h * normal),
                ],
            )
        )
    bodies = _polygon_bodies(specs, mesh_size)
    info = {
        "slope": angle,
        "n_blocks": n,
        "block_width": b,
        "block_height": h,
        "positions": positions,
    }
    return _build_polygons(
        name, bodies, bool(conforming), _check_mesh_order(mesh_order), verbose, info
    )
