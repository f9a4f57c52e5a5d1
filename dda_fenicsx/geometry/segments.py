"""Boundary segments of polygonal bodies: interfaces, splitting and node counts.

A segment here is a straight piece of a body's boundary: an edge of the polygon, or a
piece of an edge split at the corners of the other bodies touching it. Each becomes one
gmsh curve with a transfinite distribution of nodes, chosen so that the nodes of
touching bodies coincide (conforming layouts) or keep apart (non-matching layouts).
Meshed, it holds many facets, each a contact segment of :mod:`dda_fenicsx.contact`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

_MAX_NODE_ADJUSTMENTS = 500


@dataclass(eq=False)
class _Body:
    """A polygonal body: CCW vertices, one physical curve name per edge, a mesh size."""

    name: str
    vertices: npt.NDArray[np.float64]
    sides: list[str]
    size: float


@dataclass(eq=False)
class _Segment:
    """A straight boundary curve of a body (an edge or a piece of a split edge)."""

    body: int
    side: str
    p0: npt.NDArray[np.float64]
    p1: npt.NDArray[np.float64]
    corner0: bool
    corner1: bool
    count: int = 1  # number of mesh intervals (transfinite)
    progression: float = 1.0  # gmsh transfinite "Progression" coefficient

    @property
    def length(self) -> float:
        return float(np.hypot(*(self.p1 - self.p0)))


def _collinear_overlap(
    a0: npt.NDArray[np.float64],
    a1: npt.NDArray[np.float64],
    b0: npt.NDArray[np.float64],
    b1: npt.NDArray[np.float64],
    tol: float,
) -> tuple[float, float] | None:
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


def _candidate_pairs(
    p0: npt.NDArray[np.float64],
    p1: npt.NDArray[np.float64],
    owner: npt.NDArray[np.int_],
    tol: float,
) -> list[tuple[int, int]]:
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


def _nodes(
    segment: _Segment, mesh_order: int
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Return the mesh node positions on a segment and whether each is a body corner.

    Gmsh's transfinite "Progression" law puts vertex i of n at
    ``t = (r^i - 1) / (r^n - 1)`` from ``p0`` (uniform for r = 1); P2 meshes add
    the midpoint of every interval (the segment is straight).
    """
    n, r = segment.count, segment.progression
    i = np.arange(n + 1)
    t = i / n if r == 1.0 else (r**i - 1.0) / (r**n - 1.0)
    if mesh_order == 2:
        t = np.sort(np.concatenate([t, 0.5 * (t[:-1] + t[1:])]))
    points = segment.p0 + t[:, None] * (segment.p1 - segment.p0)
    corner = np.zeros(len(t), dtype=bool)
    corner[0], corner[-1] = segment.corner0, segment.corner1
    return points, corner


def _nonmatching_counts(
    segments: list[_Segment], bodies: list[_Body], mesh_order: int, tol: float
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
            xa, ca = _nodes(a, mesh_order)
            xb, cb = _nodes(b, mesh_order)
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
