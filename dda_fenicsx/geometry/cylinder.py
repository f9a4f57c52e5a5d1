"""A cylinder touching a block at one point, the layout of Hertz contact."""

from __future__ import annotations

import math
from typing import Literal

import gmsh

from dda_fenicsx._checks import positive_number
from dda_fenicsx.geometry.checks import _check_mesh_order, _mesh_order_keyword
from dda_fenicsx.geometry.layout import Layout
from dda_fenicsx.geometry.meshing import _finish_model, _refine_near_points, _start_model


@_mesh_order_keyword
def cylinder_on_block(
    radius: float = 1.0,
    block_width: float = 8.0,
    block_height: float = 4.0,
    mesh_size: float = 0.5,
    contact_mesh_size: float = 0.02,
    contact_zone: float = 0.3,
    half: bool = True,
    mesh_order: Literal[1, 2] = 1,
    *,
    grading: float = 0.3,
    name: str = "cylinder_on_block",
    verbose: bool = False,
) -> Layout:
    """Mesh a cylinder (half or full disk) touching a block at one point (Hertz).

    The block is ``[-block_width/2, block_width/2] x [-block_height, 0]``. The
    disk has centre ``(0, radius)`` and touches the block top at the origin;
    with ``half=True`` it is the lower half disk, its flat face at
    ``y = radius``. Both bodies have a node exactly at ``(0, 0)`` (one each).
    Elements have size ``contact_mesh_size`` within ``contact_zone`` of the
    origin and grow with slope ``grading`` up to ``mesh_size``.

    Args:
        radius: Cylinder radius R (m).
        block_width: Block width (m), > 2 * contact_zone.
        block_height: Block height (m), > contact_zone.
        mesh_size: Element size away from the contact (m).
        contact_mesh_size: Element size near the contact (m), <= mesh_size.
        contact_zone: Radius of the refined zone around the origin (m),
            < radius.
        half: Half disk (True) or full disk.
        mesh_order: Geometry order of the triangles, 1 (straight-sided, as contact
            needs) or 2 (curved arcs); formerly ``degree`` (deprecated).
        grading: Growth of the element size per unit distance beyond the
            contact zone.
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout` with bodies ``["block", "cylinder"]``, curves
        ``"block_bottom"``, ``"block_right"``, ``"block_top"``,
        ``"block_left"``, ``"cylinder_arc"`` and, for a half disk,
        ``"cylinder_top"`` (the flat face); ``info`` has ``"radius"``,
        ``"block_width"``, ``"block_height"``, ``"half"``,
        ``"contact_point"``, ``"mesh_size"``, ``"contact_mesh_size"``,
        ``"contact_zone"``.

    Raises:
        ValueError: For a non-positive size, ``contact_mesh_size >
            mesh_size``, or a contact zone not inside both bodies.
    """
    mesh_order = _check_mesh_order(mesh_order)
    R = positive_number("radius", radius)
    bw = positive_number("block_width", block_width)
    bh = positive_number("block_height", block_height)
    h = positive_number("mesh_size", mesh_size)
    hc = positive_number("contact_mesh_size", contact_mesh_size)
    zone = positive_number("contact_zone", contact_zone)
    slope = positive_number("grading", grading)
    if hc > h:
        raise ValueError(
            f"contact_mesh_size ({hc}) must be <= mesh_size ({h}): the contact is refined"
        )
    if zone >= R or 2 * zone >= bw or zone >= bh:
        raise ValueError(
            f"contact_zone ({zone}) must be smaller than the radius ({R}), half the block "
            f"width ({bw / 2}) and the block height ({bh})"
        )

    _start_model(name, verbose)
    for option in ("MeshSizeExtendFromBoundary", "MeshSizeFromPoints", "MeshSizeFromCurvature"):
        gmsh.option.setNumber(f"Mesh.{option}", 0)
    geo = gmsh.model.geo

    # Block: the top is split at the origin so that the block has a node there.
    b = [
        geo.addPoint(-bw / 2, -bh, 0.0),
        geo.addPoint(bw / 2, -bh, 0.0),
        geo.addPoint(bw / 2, 0.0, 0.0),
        geo.addPoint(0.0, 0.0, 0.0),
        geo.addPoint(-bw / 2, 0.0, 0.0),
    ]
    block_bottom = [geo.addLine(b[0], b[1])]
    block_right = [geo.addLine(b[1], b[2])]
    block_top = [geo.addLine(b[2], b[3]), geo.addLine(b[3], b[4])]
    block_left = [geo.addLine(b[4], b[0])]
    loop = geo.addCurveLoop(block_bottom + block_right + block_top + block_left)
    block = geo.addPlaneSurface([loop])

    # Cylinder, counter-clockwise from its own point at the origin.
    centre = geo.addPoint(0.0, R, 0.0)
    bottom = geo.addPoint(0.0, 0.0, 0.0)
    right = geo.addPoint(R, R, 0.0)
    left = geo.addPoint(-R, R, 0.0)
    if half:
        arc = [geo.addCircleArc(bottom, centre, right)]
        top = [geo.addLine(right, left)]
        arc.append(geo.addCircleArc(left, centre, bottom))
        loop = geo.addCurveLoop([arc[0], top[0], arc[1]])
    else:
        apex = geo.addPoint(0.0, 2 * R, 0.0)
        arc = [
            geo.addCircleArc(bottom, centre, right),
            geo.addCircleArc(right, centre, apex),
            geo.addCircleArc(apex, centre, left),
            geo.addCircleArc(left, centre, bottom),
        ]
        top = []
        loop = geo.addCurveLoop(arc)
    cylinder = geo.addPlaneSurface([loop])
    geo.synchronize()
    gmsh.model.removeEntities([(0, centre)])  # construction point, not part of a body

    _refine_near_points([b[3], bottom], hc, h, zone, slope)

    curves = [
        ("block_bottom", block_bottom),
        ("block_right", block_right),
        ("block_top", block_top),
        ("block_left", block_left),
    ]
    if half:
        curves.append(("cylinder_top", top))
    curves.append(("cylinder_arc", arc))
    tags = _finish_model(name, [("block", block), ("cylinder", cylinder)], curves, mesh_order)

    info = {
        "radius": R,
        "block_width": bw,
        "block_height": bh,
        "half": bool(half),
        "contact_point": (0.0, 0.0),
        "mesh_size": h,
        "contact_mesh_size": hc,
        "contact_zone": zone,
        "grading": slope,
        "areas": {"block": bw * bh, "cylinder": math.pi * R * R / (2.0 if half else 1.0)},
        "interfaces": [("block", "cylinder", 0.0)],
        "mesh_sizes": {"block": h, "cylinder": h},
        "conforming": None,
        "mesh_order": mesh_order,
        "degree": mesh_order,  # the former key, deprecated
        "physical_tags": tags,
    }
    return Layout(
        name=name, bodies=["block", "cylinder"], boundaries=[c[0] for c in curves], info=info
    )
