"""Gmsh model set-up, physical groups, and the meshing of polygonal bodies."""

from __future__ import annotations

import threading
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gmsh
import numpy as np

from dda_fenicsx.geometry.checks import _body_sizes, _check_polygon
from dda_fenicsx.geometry.layout import Layout
from dda_fenicsx.geometry.segments import (
    _Body,
    _conforming_counts,
    _interfaces,
    _nonmatching_counts,
    _Segment,
    _split_segments,
)

_RECTANGLE_SIDES = ("bottom", "right", "top", "left")


def _start_model(name: str, verbose: bool) -> None:
    """Initialize gmsh if needed, clear it and add a fresh current model."""
    if not gmsh.isInitialized():
        try:  # a signal handler can only be installed from the main thread
            gmsh.initialize(
                readConfigFiles=False,
                interruptible=threading.current_thread() is threading.main_thread(),
            )
        except TypeError:  # pragma: no cover (gmsh without the ``interruptible`` argument)
            gmsh.initialize(readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
    gmsh.option.setNumber("General.Verbosity", 5 if verbose else 2)
    gmsh.clear()
    gmsh.option.setNumber("Geometry.AutoCoherence", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.option.setNumber("Mesh.RecombineAll", 0)
    gmsh.option.setNumber("Mesh.ElementOrder", 1)
    gmsh.option.setNumber("Mesh.HighOrderOptimize", 0)
    gmsh.option.setNumber("Mesh.SecondOrderLinear", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFactor", 1.0)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    gmsh.option.setNumber("Mesh.MeshSizeMax", 1e22)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 1)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.model.add(name)


def _finish_model(
    name: str,
    surfaces: list[tuple[str, int]],
    curves: list[tuple[str, list[int]]],
    mesh_order: int,
) -> dict[str, tuple[int, int]]:
    """Add the physical groups, mesh in 2D at ``mesh_order`` and return name -> (dim, tag)."""
    tags: dict[str, tuple[int, int]] = {}
    for tag, (body, surface) in enumerate(surfaces, start=1):
        gmsh.model.addPhysicalGroup(2, [surface], tag)
        tags[body] = (2, tag)
    for tag, (boundary, lines) in enumerate(curves, start=len(surfaces) + 1):
        gmsh.model.addPhysicalGroup(1, lines, tag)
        tags[boundary] = (1, tag)
    # Named after all groups exist: naming each as it is added costs more in gmsh, whose
    # naming of a group scans the names given so far.
    for group, (dim, tag) in tags.items():
        gmsh.model.setPhysicalName(dim, tag, group)
    gmsh.model.mesh.generate(2)
    if mesh_order == 2:
        gmsh.model.mesh.setOrder(2)
    gmsh.model.setCurrent(name)
    return tags


def _refine_near_points(
    points: list[int], fine: float, coarse: float, near: float, slope: float
) -> None:
    """Make the background mesh size grow with the distance d from some gmsh points.

    The size is ``fine`` for ``d <= near`` and rises linearly with ``slope`` up to
    ``coarse``, reached at ``d = near + (coarse - fine) / slope`` (gmsh's "Threshold"
    field of a "Distance" field). Call after the points are synchronized.
    """
    distance = gmsh.model.mesh.field.add("Distance")
    gmsh.model.mesh.field.setNumbers(distance, "PointsList", points)
    threshold = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(threshold, "InField", distance)
    gmsh.model.mesh.field.setNumber(threshold, "SizeMin", fine)
    gmsh.model.mesh.field.setNumber(threshold, "SizeMax", coarse)
    gmsh.model.mesh.field.setNumber(threshold, "DistMin", near)
    gmsh.model.mesh.field.setNumber(threshold, "DistMax", near + (coarse - fine) / slope)
    gmsh.model.mesh.field.setAsBackgroundMesh(threshold)


def _build_polygons(
    model_name: str,
    bodies: list[_Body],
    conforming: bool,
    mesh_order: int,
    verbose: bool,
    info: dict[str, Any],
) -> Layout:
    """Mesh polygonal bodies in a fresh gmsh model and return their :class:`Layout`."""
    names = [b.name for b in bodies]
    if len(set(names)) != len(names):
        duplicates = sorted(n for n, count in Counter(names).items() if count > 1)
        raise ValueError(f"body names must be unique, repeated: {duplicates}")
    boundaries = list(dict.fromkeys(side for body in bodies for side in body.sides))
    clash = sorted(set(boundaries) & set(names))
    if clash:
        raise ValueError(f"boundary names {clash} clash with body names; rename the bodies")
    owners: dict[str, str] = {}
    for body in bodies:
        for side in body.sides:
            if owners.setdefault(side, body.name) != body.name:
                raise ValueError(
                    f"boundary name {side!r} would belong to bodies {owners[side]!r} and "
                    f"{body.name!r}; rename the bodies"
                )

    everything = np.concatenate([b.vertices for b in bodies])
    scale = float(np.max(np.ptp(everything, axis=0)))
    tol = 1e-9 * max(scale, 1e-300)
    segments = _split_segments(bodies, conforming, tol)
    if conforming:
        _conforming_counts(segments, bodies, tol)
    else:
        _nonmatching_counts(segments, bodies, mesh_order, tol)

    _start_model(model_name, verbose)
    geo = gmsh.model.geo
    surfaces: list[tuple[str, int]] = []
    side_lines: dict[str, list[int]] = {side: [] for side in boundaries}
    rings: list[list[_Segment]] = [[] for _ in bodies]
    for segment in segments:
        rings[segment.body].append(segment)
    for body, ring in zip(bodies, rings, strict=True):
        points = [geo.addPoint(s.p0[0], s.p0[1], 0.0, body.size) for s in ring]
        lines = []
        for i, s in enumerate(ring):
            line = geo.addLine(points[i], points[(i + 1) % len(points)])
            geo.mesh.setTransfiniteCurve(line, s.count + 1, "Progression", s.progression)
            side_lines[s.side].append(line)
            lines.append(line)
        loop = geo.addCurveLoop(lines)
        surfaces.append((body.name, geo.addPlaneSurface([loop])))
    geo.synchronize()
    tags = _finish_model(model_name, surfaces, [(s, side_lines[s]) for s in boundaries], mesh_order)

    areas = {}
    for body in bodies:
        x, y = body.vertices.T
        areas[body.name] = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    full_info = dict(info)
    full_info.update(
        areas=areas,
        interfaces=_interfaces(bodies, tol),
        mesh_sizes={b.name: b.size for b in bodies},
        conforming=conforming,
        mesh_order=mesh_order,
        degree=mesh_order,  # the former key, deprecated
        physical_tags=tags,
    )
    return Layout(name=model_name, bodies=names, boundaries=boundaries, info=full_info)


def _polygon_bodies(
    specs: Iterable[tuple[str, object]],
    mesh_size: float | Sequence[float] | Mapping[str, float],
) -> list[_Body]:
    """Checked polygonal bodies, edge k named ``"<name>_side<k>"``."""
    checked = [(body, _check_polygon(body, vertices)) for body, vertices in specs]
    sizes = _body_sizes(mesh_size, [c[0] for c in checked])
    return [
        _Body(body, vertices, [f"{body}_side{k}" for k in range(len(vertices))], size)
        for (body, vertices), size in zip(checked, sizes, strict=True)
    ]


def _rectangle(name: str, x0: float, y0: float, width: float, height: float, size: float) -> _Body:
    """Return a rectangular :class:`_Body` with sides bottom, right, top, left."""
    vertices = np.array(
        [[x0, y0], [x0 + width, y0], [x0 + width, y0 + height], [x0, y0 + height]],
        dtype=np.float64,
    )
    return _Body(name, vertices, [f"{name}_{side}" for side in _RECTANGLE_SIDES], size)
