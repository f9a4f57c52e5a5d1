"""A soil layer under a strip footing, meshed with crossed-diagonal triangles."""

from __future__ import annotations

import gmsh
import numpy as np

from dda_fenicsx._checks import positive_number
from dda_fenicsx.geometry.layout import Layout
from dda_fenicsx.geometry.meshing import _finish_model, _refine_near_points, _start_model


def strip_footing(
    half_width: float = 1.0,
    width: float = 10.0,
    depth: float = 5.0,
    mesh_size: float = 1.0,
    footing_mesh_size: float = 0.1,
    *,
    grading: float = 0.25,
    footing_height: float | None = None,
    symmetric: bool = True,
    name: str = "strip_footing",
    verbose: bool = False,
) -> Layout:
    """Mesh the half of a soil layer under a strip footing (symmetry plane x = 0).

    The layer is ``[0, width] x [-depth, 0]``; the footing covers the top from
    ``x = 0`` to ``x = half_width``. Elements have size ``footing_mesh_size``
    at the footing's edge, where the stress is singular, and grow with slope
    ``grading`` away from it, up to ``mesh_size``. The mesh is crossed-diagonal:
    gmsh meshes the layer with quadrilaterals, and each is split into four
    triangles meeting where its diagonals cross. Constant-strain (P1)
    triangles arranged so do not lock under isochoric plastic flow
    (Nagtegaal, Parks & Rice 1974), so limit loads converge with the mesh.

    Args:
        half_width: Half the footing width, B / 2 (m).
        width: Width of the half layer (m), > half_width.
        depth: Depth of the layer (m).
        mesh_size: Element size far from the footing (m).
        footing_mesh_size: Element size at the footing's edge (m), <= mesh_size.
        grading: Growth of the element size per unit distance from the edge.
        footing_height: If given, the footing is a body too: the block
            ``[0, half_width] x [0, footing_height]`` resting on the layer (its own
            nodes, so it touches the layer through contact pairs).
        symmetric: Mesh the half ``x >= 0`` (default) or, if False, the whole layer
            ``[-width, width] x [-depth, 0]`` under the whole footing
            ``[-half_width, half_width]`` (no symmetry curves then).
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout` with body ``"soil"`` (and ``"footing"``) and curves
        ``"soil_footing"``, ``"soil_surface"``, ``"soil_side"``, ``"soil_bottom"``,
        ``"soil_symmetry"`` (and ``"footing_bottom"``, ``"footing_side"``,
        ``"footing_top"``, ``"footing_symmetry"``); ``info`` has ``"half_width"``,
        ``"width"``, ``"depth"``, ``"footing_height"``.

    Raises:
        ValueError: For a non-positive size, or a footing not narrower than the layer.
    """
    b = positive_number("half_width", half_width)
    w = positive_number("width", width)
    d = positive_number("depth", depth)
    h = positive_number("mesh_size", mesh_size)
    hf = positive_number("footing_mesh_size", footing_mesh_size)
    slope = positive_number("grading", grading)
    if w <= b:
        raise ValueError(f"width ({w}) must exceed half_width ({b})")
    if hf > h:
        raise ValueError(f"footing_mesh_size ({hf}) must be <= mesh_size ({h})")
    height = None if footing_height is None else positive_number("footing_height", footing_height)

    _start_model(name, verbose)
    for option in ("MeshSizeExtendFromBoundary", "MeshSizeFromPoints", "MeshSizeFromCurvature"):
        gmsh.option.setNumber(f"Mesh.{option}", 0)
    geo = gmsh.model.geo
    left = 0.0 if symmetric else -w  # the layer's left end
    start = 0.0 if symmetric else -b  # the footing's left end
    if symmetric:
        p = [geo.addPoint(x, y, 0.0) for x, y in ((0, -d), (w, -d), (w, 0), (b, 0), (0, 0))]
        lines = [geo.addLine(p[i], p[(i + 1) % 5]) for i in range(5)]
        bottom, side, surface, footing, symmetry = ([line] for line in lines)
        edges = [p[3]]
    else:
        corners = ((-w, -d), (w, -d), (w, 0), (b, 0), (-b, 0), (-w, 0))
        p = [geo.addPoint(x, y, 0.0) for x, y in corners]
        lines = [geo.addLine(p[i], p[(i + 1) % 6]) for i in range(6)]
        bottom, footing = [lines[0]], [lines[3]]
        side, surface = [lines[1], lines[5]], [lines[2], lines[4]]
        symmetry = []
        edges = [p[3], p[4]]
    soil = geo.addPlaneSurface([geo.addCurveLoop(lines)])
    surfaces = [("soil", soil)]
    block_curves = []
    if height is not None:
        q = [geo.addPoint(x, y, 0.0) for x, y in ((start, 0), (b, 0), (b, height), (start, height))]
        sides = [geo.addLine(q[i], q[(i + 1) % 4]) for i in range(4)]
        block = geo.addPlaneSurface([geo.addCurveLoop(sides)])
        surfaces.append(("footing", block))
        block_curves = [
            ("footing_bottom", [sides[0]]),
            ("footing_side", [sides[1]] if symmetric else [sides[1], sides[3]]),
            ("footing_top", [sides[2]]),
        ]
        if symmetric:
            block_curves.append(("footing_symmetry", [sides[3]]))
        edges += [q[1]] + ([] if symmetric else [q[0]])
    geo.synchronize()

    _refine_near_points(edges, hf, h, 0.0, slope)
    gmsh.option.setNumber("Mesh.Algorithm", 8)  # frontal-Delaunay for quadrilaterals
    gmsh.option.setNumber("Mesh.RecombineAll", 1)
    gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 1)  # all quadrilaterals

    curves = [
        ("soil_footing", footing),
        ("soil_surface", surface),
        ("soil_side", side),
        ("soil_bottom", bottom),
        *([("soil_symmetry", symmetry)] if symmetric else []),
        *block_curves,
    ]
    tags = _finish_model(name, surfaces, curves, 1)
    for _, surface in surfaces:
        _cross_quadrilaterals(surface)
    gmsh.option.setNumber("Mesh.RecombineAll", 0)
    gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 0)
    info = {
        "half_width": b,
        "width": w,
        "depth": d,
        "mesh_size": h,
        "footing_mesh_size": hf,
        "grading": slope,
        "footing_height": height,
        "symmetric": bool(symmetric),
        "areas": {"soil": (w - left) * d} | ({"footing": (b - start) * height} if height else {}),
        "interfaces": [("footing", "soil", b - start)] if height else [],
        "mesh_sizes": {body: h for body, _ in surfaces},
        "conforming": None,
        "mesh_order": 1,
        "degree": 1,  # the former key, deprecated
        "physical_tags": tags,
    }
    return Layout(
        name=name,
        bodies=[body for body, _ in surfaces],
        boundaries=[c[0] for c in curves],
        info=info,
    )


def _cross_quadrilaterals(surface: int) -> None:
    """Split every quadrilateral of a meshed surface into four triangles.

    The four triangles meet at the intersection of the quadrilateral's diagonals (the
    arrangement whose volumetric constraints are dependent, so it does not lock).
    """
    types, _, node_tags = gmsh.model.mesh.getElements(2, surface)
    quad_blocks = [
        np.asarray(nodes, dtype=np.int64).reshape(-1, 4)
        for kind, nodes in zip(types, node_tags, strict=True)
        if kind == 3
    ]
    triangles = [
        np.asarray(nodes, dtype=np.int64).reshape(-1, 3)
        for kind, nodes in zip(types, node_tags, strict=True)
        if kind == 2
    ]
    if triangles and sum(len(t) for t in triangles):
        raise RuntimeError("gmsh left triangles in the quadrilateral mesh of the footing layer")
    quads = np.vstack(quad_blocks)
    tags, coordinates, _ = gmsh.model.mesh.getNodes()
    position = np.zeros((int(tags.max()) + 1, 3))
    position[tags.astype(np.int64)] = np.asarray(coordinates).reshape(-1, 3)
    p0, p1, p2, p3 = (position[quads[:, i], :2] for i in range(4))
    # p0 + s (p2 - p0) = p1 + t (p3 - p1)
    d1, d2, rhs = p2 - p0, p3 - p1, p1 - p0
    det = d1[:, 0] * (-d2[:, 1]) - d1[:, 1] * (-d2[:, 0])
    s = (rhs[:, 0] * (-d2[:, 1]) - rhs[:, 1] * (-d2[:, 0])) / det
    centres = np.zeros((len(quads), 3))
    centres[:, :2] = p0 + s[:, None] * d1
    first = int(tags.max()) + 1
    centre_tags = np.arange(first, first + len(quads))
    gmsh.model.mesh.addNodes(2, surface, centre_tags.tolist(), centres.ravel().tolist())
    split = np.vstack(
        [np.column_stack([quads[:, i], quads[:, (i + 1) % 4], centre_tags]) for i in range(4)]
    )
    gmsh.model.mesh.removeElements(2, surface)
    gmsh.model.mesh.addElementsByType(surface, 2, [], split.ravel().tolist())
