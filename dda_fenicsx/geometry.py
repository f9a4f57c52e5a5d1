"""Gmsh helpers for common multi-block layouts (2D, metres, y up, gravity along -y).

Every helper builds its geometry and a 2D triangle mesh in a fresh gmsh model
and leaves that model meshed as gmsh's current model. It returns a
:class:`Layout` that names the bodies and boundary parts; the mesh itself
stays in gmsh, from where ``dolfinx.io.gmsh.model_to_mesh`` (or
:meth:`Layout.write` and a ``.msh`` reader) takes it.

Conventions, shared by all helpers:

* One physical surface (dim 2) per body, named by the body, with tags
  ``1 .. m`` in the order of :attr:`Layout.bodies`.
* Physical curves (dim 1) named ``"<body>_<side>"`` (``"base_top"``,
  ``"block3_bottom"``, ``"<polygon>_side2"``, ...) with tags ``m + 1, m + 2, ...``
  in the order of :attr:`Layout.boundaries`, so a tag names one group in
  either dimension. Every boundary curve of every body is in exactly one of
  them, so the facet tags cover all exterior facets.
* Bodies never share gmsh entities or mesh nodes: each is built from its
  own points and curves (no fragment, no coherence), so two bodies touching
  along a line have two distinct curves and two distinct rows of nodes there.
* ``conforming=True``: the nodes of the two sides of every interface
  coincide. An edge is split at the corners of the bodies that touch it, and
  the two coinciding segments get the same number of uniformly spaced nodes.
* ``conforming=False``: the interface nodes are non-matching. The upper body
  of a layout is meshed :data:`NONMATCHING_RATIO` times finer than the one
  below, and the node counts of touching edges are adjusted until no node
  lies within 2 % of a node spacing of a node of the other body, except where
  two corners of the bodies coincide geometrically (e.g. the corners of two
  equally wide blocks of a stack).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gmsh
import numpy as np

from dda_fenicsx._checks import finite_number, positive_number

__all__ = [
    "NONMATCHING_RATIO",
    "Layout",
    "block_on_base",
    "blocks_on_incline",
    "brick_wall",
    "cylinder_on_block",
    "polygons",
    "rectangles",
    "stack",
    "strip_footing",
    "voussoir_arch",
]

NONMATCHING_RATIO: float = 0.62
"""Mesh-size ratio of an upper body to the body below it in non-matching layouts."""

_RECTANGLE_SIDES = ("bottom", "right", "top", "left")
_MAX_NODE_ADJUSTMENTS = 500


@dataclass
class Layout:
    """Names and numbers of a multi-body layout meshed in gmsh's current model.

    Attributes:
        name: Name of the gmsh model holding the mesh.
        bodies: Body names; physical surface ``i + 1`` is ``bodies[i]``.
        boundaries: Physical curve names ``"<body>_<side>"``; physical curve
            ``len(bodies) + 1 + i`` is ``boundaries[i]``.
        info: Layout numbers, e.g. block sizes, ``"contact_length"``,
            ``"n_blocks"``, plus for every helper ``"areas"`` (body -> exact
            area in m^2), ``"interfaces"`` (list of ``(body_a, body_b,
            length)`` for the bodies touching along a line, or length 0 at a
            point), ``"mesh_sizes"`` (body -> target size), ``"conforming"``,
            ``"degree"`` and ``"physical_tags"`` (name -> ``(dim, tag)``).
    """

    name: str
    bodies: list[str]
    boundaries: list[str]
    info: dict[str, Any] = field(default_factory=dict)

    def to_model(self, degree: int = 1):
        """Build a :class:`dda_fenicsx.Model` from this layout's mesh.

        Contact needs straight-sided triangles: mesh the layout with ``degree=1`` and
        choose the displacement degree here (1 or 2).

        Args:
            degree: Lagrange degree of the displacement.

        Returns:
            The model, bodies and boundary parts named as in :attr:`bodies` and
            :attr:`boundaries`.
        """
        from dda_fenicsx.model import Model

        self._make_current()
        return Model.from_gmsh(gmsh.model, degree=degree)

    def _make_current(self) -> None:
        """Make this layout's gmsh model current, or explain why it is gone."""
        if not gmsh.isInitialized() or self.name not in gmsh.model.list():
            raise RuntimeError(
                f"gmsh no longer holds the model {self.name!r}: every geometry helper clears "
                "gmsh, so use a layout before building the next one"
            )
        gmsh.model.setCurrent(self.name)

    def write(self, path: str | Path) -> Path:
        """Write the layout's gmsh model (mesh and physical groups) to a file.

        Args:
            path: Output file; ``.msh`` writes a gmsh MSH 4.1 mesh. Missing
                parent directories are created.

        Returns:
            The path written.

        Raises:
            RuntimeError: If gmsh no longer holds this layout's model (a later
                helper call starts a fresh gmsh state).
        """
        self._make_current()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        gmsh.option.setNumber("Mesh.SaveAll", 0)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.write(str(path))
        return path


# --------------------------------------------------------------------------- checks


def _check_degree(degree: int) -> int:
    """Return ``degree`` if it is 1 or 2, else raise ValueError."""
    if degree not in (1, 2) or isinstance(degree, bool):
        raise ValueError(f"degree must be 1 (P1 triangles) or 2 (P2 triangles), got {degree!r}")
    return int(degree)


def _check_count(name: str, value: int, minimum: int = 1) -> int:
    """Return ``value`` if it is an integer >= ``minimum``, else raise ValueError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_name(name: object) -> str:
    """Return a body name, or raise ValueError for an empty or non-string name."""
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"body names must be non-empty strings, got {name!r}")
    return name


def _body_sizes(mesh_size: float | Sequence[float] | Mapping[str, float], names: list[str]):
    """Return one positive mesh size per body from a scalar, sequence or mapping."""
    if isinstance(mesh_size, Mapping):
        missing = [name for name in names if name not in mesh_size]
        if missing:
            raise ValueError(f"mesh_size has no entry for bodies {missing}")
        return [positive_number(f"mesh_size[{name!r}]", mesh_size[name]) for name in names]
    if isinstance(mesh_size, Sequence) and not isinstance(mesh_size, str):
        if len(mesh_size) != len(names):
            raise ValueError(
                f"mesh_size has {len(mesh_size)} entries for {len(names)} bodies; "
                "give one size, one per body, or a mapping name -> size"
            )
        return [positive_number(f"mesh_size[{i}]", size) for i, size in enumerate(mesh_size)]
    return [positive_number("mesh_size", mesh_size)] * len(names)


def _segments_cross(p: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray) -> bool:
    """Return whether closed segments pq and rs intersect (touching counts)."""

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_segment(a, b, c):
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(
            a[1], b[1]
        )

    d1, d2 = orient(r, s, p), orient(r, s, q)
    d3, d4 = orient(p, q, r), orient(p, q, s)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and (
        (d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)
    ):
        return True
    return (
        (d1 == 0 and on_segment(r, s, p))
        or (d2 == 0 and on_segment(r, s, q))
        or (d3 == 0 and on_segment(p, q, r))
        or (d4 == 0 and on_segment(p, q, s))
    )


def _check_polygon(name: str, vertices: object) -> np.ndarray:
    """Return the vertices of a simple counter-clockwise polygon as an (N, 2) array."""
    try:
        points = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"polygon {name!r}: vertices must be an N x 2 array of numbers") from error
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 3:
        raise ValueError(
            f"polygon {name!r}: vertices must be an N x 2 array with N >= 3, got shape "
            f"{points.shape}"
        )
    if not np.all(np.isfinite(points)):
        raise ValueError(f"polygon {name!r}: vertices must be finite")
    n = points.shape[0]
    nxt = np.roll(points, -1, axis=0)
    edge_lengths = np.hypot(*(nxt - points).T)
    scale = float(np.max(np.ptp(points, axis=0)))
    if np.any(edge_lengths <= 1e-12 * max(scale, 1.0)):
        k = int(np.argmin(edge_lengths))
        raise ValueError(
            f"polygon {name!r}: vertices {k} and {(k + 1) % n} coincide (zero-length edge); "
            "do not repeat the first vertex at the end"
        )
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbouring edges share a vertex
            if _segments_cross(points[i], nxt[i], points[j], nxt[j]):
                raise ValueError(
                    f"polygon {name!r} is self-intersecting: edge {i} crosses edge {j}"
                )
    for i in range(n):  # neighbouring edges folding back onto each other
        a, b, c = points[i - 1], points[i], nxt[i]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if abs(cross) <= 1e-12 * scale * scale and np.dot(b - a, c - b) < 0.0:
            raise ValueError(
                f"polygon {name!r} is self-intersecting: edges fold back at vertex {i}"
            )
    area = 0.5 * float(np.sum(points[:, 0] * nxt[:, 1] - nxt[:, 0] * points[:, 1]))
    if area <= 0.0:
        raise ValueError(
            f"polygon {name!r}: vertices must be counter-clockwise (signed area {area:.6g} <= 0); "
            "reverse their order"
        )
    return points


# --------------------------------------------------------------------------- gmsh state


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
    degree: int,
) -> dict[str, tuple[int, int]]:
    """Add the physical groups, mesh in 2D at ``degree`` and return name -> (dim, tag)."""
    tags: dict[str, tuple[int, int]] = {}
    for tag, (body, surface) in enumerate(surfaces, start=1):
        gmsh.model.addPhysicalGroup(2, [surface], tag, name=body)
        tags[body] = (2, tag)
    for tag, (boundary, lines) in enumerate(curves, start=len(surfaces) + 1):
        gmsh.model.addPhysicalGroup(1, lines, tag, name=boundary)
        tags[boundary] = (1, tag)
    gmsh.model.mesh.generate(2)
    if degree == 2:
        gmsh.model.mesh.setOrder(2)
    gmsh.model.setCurrent(name)
    return tags


# --------------------------------------------------------------------------- polygon core


@dataclass
class _Body:
    """A polygonal body: CCW vertices, one physical curve name per edge, a mesh size."""

    name: str
    vertices: np.ndarray
    sides: list[str]
    size: float


@dataclass
class _Segment:
    """A straight boundary curve of a body (an edge or a piece of a split edge)."""

    body: int
    side: str
    p0: np.ndarray
    p1: np.ndarray
    corner0: bool
    corner1: bool
    count: int = 1  # number of mesh intervals (transfinite)
    progression: float = 1.0  # gmsh transfinite "Progression" coefficient

    @property
    def length(self) -> float:
        return float(np.hypot(*(self.p1 - self.p0)))


def _collinear_overlap(a0, a1, b0, b1, tol: float) -> tuple[float, float] | None:
    """Return the overlap of segment b with segment a as distances along a, or None."""
    d = a1 - a0
    length = float(np.hypot(*d))
    u = d / length
    normal = np.array([-u[1], u[0]])
    if abs(float(np.dot(b0 - a0, normal))) > tol or abs(float(np.dot(b1 - a0, normal))) > tol:
        return None
    s0, s1 = float(np.dot(b0 - a0, u)), float(np.dot(b1 - a0, u))
    lo, hi = max(0.0, min(s0, s1)), min(length, max(s0, s1))
    if hi - lo <= tol:
        return None
    return lo, hi


def _candidate_pairs(p0: np.ndarray, p1: np.ndarray, owner: np.ndarray, tol: float):
    """Return index pairs i < j of segments of different bodies whose boxes overlap."""
    lo = np.minimum(p0, p1) - tol
    hi = np.maximum(p0, p1) + tol
    hit = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]), axis=2)
    hit &= owner[:, None] != owner[None, :]
    i, j = np.nonzero(np.triu(hit, 1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


def _interfaces(bodies: list[_Body], tol: float) -> list[tuple[str, str, float]]:
    """Return ``(body_a, body_b, length)`` for each pair of bodies touching along a line."""
    p0 = np.concatenate([b.vertices for b in bodies])
    p1 = np.concatenate([np.roll(b.vertices, -1, axis=0) for b in bodies])
    owner = np.concatenate([np.full(len(b.vertices), k) for k, b in enumerate(bodies)])
    lengths: dict[tuple[int, int], float] = {}
    for i, j in _candidate_pairs(p0, p1, owner, tol):
        overlap = _collinear_overlap(p0[i], p1[i], p0[j], p1[j], tol)
        if overlap is not None:
            key = (min(owner[i], owner[j]), max(owner[i], owner[j]))
            lengths[key] = lengths.get(key, 0.0) + overlap[1] - overlap[0]
    return [(bodies[a].name, bodies[b].name, length) for (a, b), length in sorted(lengths.items())]


def _split_segments(bodies: list[_Body], conforming: bool, tol: float) -> list[_Segment]:
    """Return every body's boundary segments in CCW order, split where others' corners touch."""
    everything = np.concatenate([b.vertices for b in bodies])
    owner = np.concatenate([np.full(len(b.vertices), k) for k, b in enumerate(bodies)])
    segments: list[_Segment] = []
    for k, body in enumerate(bodies):
        others = everything[owner != k]
        n = len(body.vertices)
        for e in range(n):
            p, q = body.vertices[e], body.vertices[(e + 1) % n]
            points = [p]
            if conforming and len(others):
                d = q - p
                length = float(np.hypot(*d))
                u = d / length
                rel = others - p
                along = rel @ u
                across = np.abs(rel @ np.array([-u[1], u[0]]))
                on_edge = (across <= tol) & (along > tol) & (along < length - tol)
                order = np.argsort(along[on_edge], kind="stable")
                last = 0.0
                for point, s in zip(others[on_edge][order], along[on_edge][order], strict=True):
                    if s - last > tol:
                        points.append(point.copy())
                        last = s
            points.append(q)
            for i in range(len(points) - 1):
                segments.append(
                    _Segment(
                        body=k,
                        side=body.sides[e],
                        p0=points[i],
                        p1=points[i + 1],
                        corner0=i == 0,
                        corner1=i == len(points) - 2,
                    )
                )
    return segments


def _intervals(length: float, size: float) -> int:
    """Return the number of uniform intervals of spacing <= ``size`` on a curve."""
    return max(1, math.ceil(length / size - 1e-6))


def _conforming_counts(segments: list[_Segment], bodies: list[_Body], tol: float) -> None:
    """Give coinciding segments of touching bodies the same interval count."""
    parent = list(range(len(segments)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    p0 = np.array([s.p0 for s in segments])
    p1 = np.array([s.p1 for s in segments])
    owner = np.array([s.body for s in segments])
    for i, j in _candidate_pairs(p0, p1, owner, tol):
        a, b = segments[i], segments[j]
        if _collinear_overlap(a.p0, a.p1, b.p0, b.p1, tol) is None:
            continue
        same = (np.hypot(*(a.p0 - b.p0)) <= tol and np.hypot(*(a.p1 - b.p1)) <= tol) or (
            np.hypot(*(a.p0 - b.p1)) <= tol and np.hypot(*(a.p1 - b.p0)) <= tol
        )
        if not same:
            raise ValueError(
                f"bodies {bodies[a.body].name!r} and {bodies[b.body].name!r} overlap along "
                "their boundaries in a way that cannot be meshed conformingly (do they overlap?)"
            )
        parent[find(i)] = find(j)
    counts: dict[int, int] = {}
    for i, s in enumerate(segments):
        root = find(i)
        counts[root] = max(counts.get(root, 1), _intervals(s.length, bodies[s.body].size))
    for i, s in enumerate(segments):
        s.count = counts[find(i)]


def _nodes(segment: _Segment, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the mesh node positions on a segment and whether each is a body corner.

    Gmsh's transfinite "Progression" law puts vertex i of n at
    ``t = (r^i - 1) / (r^n - 1)`` from ``p0`` (uniform for r = 1); P2 meshes add
    the midpoint of every interval (the segment is straight).
    """
    n, r = segment.count, segment.progression
    i = np.arange(n + 1)
    t = i / n if r == 1.0 else (r**i - 1.0) / (r**n - 1.0)
    if degree == 2:
        t = np.sort(np.concatenate([t, 0.5 * (t[:-1] + t[1:])]))
    points = segment.p0 + t[:, None] * (segment.p1 - segment.p0)
    corner = np.zeros(len(t), dtype=bool)
    corner[0], corner[-1] = segment.corner0, segment.corner1
    return points, corner


def _nonmatching_counts(
    segments: list[_Segment], bodies: list[_Body], degree: int, tol: float
) -> None:
    """Choose node distributions so that no interface node meets a node of the other body.

    A segment with a node too close to one of the other body (closer than 2 %
    of the smaller node spacing) walks through the candidates ``count + 0, 1,
    2`` intervals with progression ``1, 1.002, 1.004, ...``: changing the count
    alone cannot separate the centre nodes of symmetric P2 layouts.
    """
    base = []
    for s in segments:
        s.count = _intervals(s.length, bodies[s.body].size)
        base.append(s.count)
    attempts = [0] * len(segments)
    p0 = np.array([s.p0 for s in segments])
    p1 = np.array([s.p1 for s in segments])
    owner = np.array([s.body for s in segments])
    pairs = [
        (i, j)
        for i, j in _candidate_pairs(p0, p1, owner, tol)
        if _collinear_overlap(segments[i].p0, segments[i].p1, segments[j].p0, segments[j].p1, tol)
        is not None
    ]
    for _ in range(_MAX_NODE_ADJUSTMENTS):
        bump = None
        for i, j in pairs:
            a, b = segments[i], segments[j]
            xa, ca = _nodes(a, degree)
            xb, cb = _nodes(b, degree)
            spacing = min(np.min(np.hypot(*np.diff(x, axis=0).T)) for x in (xa, xb))
            distance = np.hypot(*(xa[:, None, :] - xb[None, :, :]).transpose(2, 0, 1))
            close = np.argwhere(distance < max(0.02 * spacing, tol))
            for na, nb in close:
                if ca[na] and cb[nb]:
                    continue  # two corners at one point: unavoidable, allowed
                bump = i if (not ca[na] and (cb[nb] or a.body > b.body)) else j
                break
            if bump is not None:
                break
        if bump is None:
            return
        attempts[bump] += 1
        segments[bump].count = base[bump] + attempts[bump] % 3
        segments[bump].progression = 1.0 + 0.002 * (attempts[bump] // 3)
    raise RuntimeError(  # pragma: no cover (not reached for sane layouts)
        "could not make the interface nodes non-matching; try another mesh_size"
    )


def _build_polygons(
    model_name: str,
    bodies: list[_Body],
    conforming: bool,
    degree: int,
    verbose: bool,
    info: dict[str, Any],
) -> Layout:
    """Mesh polygonal bodies in a fresh gmsh model and return their :class:`Layout`."""
    names = [b.name for b in bodies]
    if len(set(names)) != len(names):
        duplicates = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"body names must be unique, repeated: {duplicates}")
    boundaries: list[str] = []
    for body in bodies:
        for side in body.sides:
            if side not in boundaries:
                boundaries.append(side)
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
        _nonmatching_counts(segments, bodies, degree, tol)

    _start_model(model_name, verbose)
    geo = gmsh.model.geo
    surfaces: list[tuple[str, int]] = []
    side_lines: dict[str, list[int]] = {side: [] for side in boundaries}
    for k, body in enumerate(bodies):
        ring = [s for s in segments if s.body == k]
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
    tags = _finish_model(model_name, surfaces, [(s, side_lines[s]) for s in boundaries], degree)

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
        degree=degree,
        physical_tags=tags,
    )
    return Layout(name=model_name, bodies=names, boundaries=boundaries, info=full_info)


def _polygon_bodies(specs, mesh_size) -> list[_Body]:
    """Checked polygonal bodies, edge k named ``"<name>_side<k>"``."""
    checked = [(body, _check_polygon(body, vertices)) for body, vertices in specs]
    sizes = _body_sizes(mesh_size, [c[0] for c in checked])
    return [
        _Body(body, vertices, [f"{body}_side{k}" for k in range(len(vertices))], size)
        for (body, vertices), size in zip(checked, sizes, strict=True)
    ]


def _rectangle(name: str, x0: float, y0: float, width: float, height: float, size: float):
    """Return a rectangular :class:`_Body` with sides bottom, right, top, left."""
    vertices = np.array(
        [[x0, y0], [x0 + width, y0], [x0 + width, y0 + height], [x0, y0 + height]],
        dtype=np.float64,
    )
    return _Body(name, vertices, [f"{name}_{side}" for side in _RECTANGLE_SIDES], size)


# --------------------------------------------------------------------------- public helpers


def rectangles(
    specs: Sequence[tuple[str, float, float, float, float]],
    mesh_size: float | Sequence[float] | Mapping[str, float],
    *,
    conforming: bool = True,
    degree: int = 1,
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
        degree: Mesh order, 1 (P1 triangles) or 2.
        name: Name of the gmsh model.
        verbose: Let gmsh print to the terminal.

    Returns:
        The :class:`Layout`; curves are ``"<name>_bottom"``, ``"_right"``,
        ``"_top"``, ``"_left"`` per block.

    Raises:
        ValueError: For an empty ``specs``, a non-positive size, a repeated
            name, or blocks overlapping along their edges when conforming.
    """
    degree = _check_degree(degree)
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
        name, bodies, bool(conforming), degree, verbose, {"n_bodies": len(bodies)}
    )


def polygons(
    specs: Sequence[tuple[str, Sequence[Sequence[float]]]],
    mesh_size: float | Sequence[float] | Mapping[str, float],
    *,
    conforming: bool = True,
    degree: int = 1,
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
        degree: Mesh order, 1 (P1 triangles) or 2.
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
    degree = _check_degree(degree)
    if len(specs) == 0:
        raise ValueError("polygons needs at least one (name, vertices)")
    for spec in specs:
        if len(spec) != 2:
            raise ValueError(f"each polygon is (name, vertices), got {spec!r}")
    bodies = _polygon_bodies([(_check_name(body), vertices) for body, vertices in specs], mesh_size)
    return _build_polygons(
        name, bodies, bool(conforming), degree, verbose, {"n_bodies": len(bodies)}
    )


def block_on_base(
    block_width: float = 1.0,
    block_height: float = 0.5,
    base_width: float = 3.0,
    base_height: float = 1.0,
    mesh_size: float = 0.1,
    block_mesh_size: float | None = None,
    conforming: bool = True,
    degree: int = 1,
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
        degree: Mesh order, 1 (P1 triangles) or 2.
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
    degree = _check_degree(degree)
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
    return _build_polygons(name, bodies, bool(conforming), degree, verbose, info)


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
    degree: int = 1,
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
        degree: Mesh order, 1 (P1 triangles) or 2.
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
    degree = _check_degree(degree)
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
    return _build_polygons(name, bodies, bool(conforming), degree, verbose, info)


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
    degree: int = 1,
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
        degree: Mesh order, 1 (P1 triangles) or 2.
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
    degree = _check_degree(degree)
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
    return _build_polygons(name, bodies, bool(conforming), degree, verbose, info)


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
    degree: int = 1,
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
        degree: Mesh order, 1 or 2.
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
    specs = []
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
    return _build_polygons(name, bodies, bool(conforming), _check_degree(degree), verbose, info)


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
    degree: int = 1,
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
        degree: Mesh order, 1 or 2.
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
    return _build_polygons(name, bodies, bool(conforming), _check_degree(degree), verbose, info)


def cylinder_on_block(
    radius: float = 1.0,
    block_width: float = 8.0,
    block_height: float = 4.0,
    mesh_size: float = 0.5,
    contact_mesh_size: float = 0.02,
    contact_zone: float = 0.3,
    half: bool = True,
    degree: int = 1,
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
        degree: Mesh order, 1 (P1 triangles) or 2 (curved arcs).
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
    degree = _check_degree(degree)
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

    distance = gmsh.model.mesh.field.add("Distance")
    gmsh.model.mesh.field.setNumbers(distance, "PointsList", [b[3], bottom])
    threshold = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(threshold, "InField", distance)
    gmsh.model.mesh.field.setNumber(threshold, "SizeMin", hc)
    gmsh.model.mesh.field.setNumber(threshold, "SizeMax", h)
    gmsh.model.mesh.field.setNumber(threshold, "DistMin", zone)
    gmsh.model.mesh.field.setNumber(threshold, "DistMax", zone + (h - hc) / slope)
    gmsh.model.mesh.field.setAsBackgroundMesh(threshold)

    curves = [
        ("block_bottom", block_bottom),
        ("block_right", block_right),
        ("block_top", block_top),
        ("block_left", block_left),
    ]
    if half:
        curves.append(("cylinder_top", top))
    curves.append(("cylinder_arc", arc))
    tags = _finish_model(name, [("block", block), ("cylinder", cylinder)], curves, degree)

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
        "degree": degree,
        "physical_tags": tags,
    }
    return Layout(
        name=name, bodies=["block", "cylinder"], boundaries=[c[0] for c in curves], info=info
    )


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

    distance = gmsh.model.mesh.field.add("Distance")
    gmsh.model.mesh.field.setNumbers(distance, "PointsList", edges)
    threshold = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(threshold, "InField", distance)
    gmsh.model.mesh.field.setNumber(threshold, "SizeMin", hf)
    gmsh.model.mesh.field.setNumber(threshold, "SizeMax", h)
    gmsh.model.mesh.field.setNumber(threshold, "DistMin", 0.0)
    gmsh.model.mesh.field.setNumber(threshold, "DistMax", (h - hf) / slope)
    gmsh.model.mesh.field.setAsBackgroundMesh(threshold)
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
        "degree": 1,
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
    quads = [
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
    quads = np.vstack(quads)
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
