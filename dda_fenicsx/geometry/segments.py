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
import scipy.sparse
import scipy.sparse.csgraph

from dda_fenicsx.geometry.spatial import overlapping_boxes, points_in_boxes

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


def _dot(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Row-wise dot products of two (n, 2) arrays, rounded as ``np.dot`` of each row pair."""
    return (a[:, None, :] @ b[:, :, None])[:, 0, 0]


def _collinear_overlaps(
    a0: npt.NDArray[np.float64],
    a1: npt.NDArray[np.float64],
    b0: npt.NDArray[np.float64],
    b1: npt.NDArray[np.float64],
    tol: float,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Return, per pair of segments (a, b), whether b overlaps a collinearly and where.

    Both ends of b lie within ``tol`` of the line of a, and the projection of b onto a,
    ``[lo, hi] = [max(0, min(s0, s1)), min(|a|, max(s0, s1))]`` with ``s = (b - a0) . u``
    along a, is longer than ``tol``.

    Args:
        a0: First ends of the segments a, shape (n, 2).
        a1: Second ends of a.
        b0: First ends of the segments b.
        b1: Second ends of b.
        tol: Distance tolerance.

    Returns:
        The mask of the overlapping pairs and the overlaps ``lo``, ``hi`` as distances
        along a.
    """
    d = a1 - a0
    length = np.hypot(d[:, 0], d[:, 1])
    u = d / length[:, None]
    normal = np.stack([-u[:, 1], u[:, 0]], axis=1)
    r0, r1 = b0 - a0, b1 - a0
    across0, across1 = np.abs(_dot(r0, normal)), np.abs(_dot(r1, normal))
    s0, s1 = _dot(r0, u), _dot(r1, u)
    lo = np.maximum(0.0, np.minimum(s0, s1))
    hi = np.minimum(length, np.maximum(s0, s1))
    overlap = (across0 <= tol) & (across1 <= tol) & (hi - lo > tol)
    return overlap, lo, hi


def _touching_pairs(
    p0: npt.NDArray[np.float64],
    p1: npt.NDArray[np.float64],
    owner: npt.NDArray[np.int_],
    tol: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Return the pairs ``i < j`` of segments of different bodies overlapping collinearly.

    Candidates are the segments whose boxes, grown by ``tol``, overlap (a grid index,
    :func:`~dda_fenicsx.geometry.spatial.overlapping_boxes`); the pairs come in
    lexicographic order, with the length of each overlap measured along segment i.
    """
    i, j = overlapping_boxes(np.minimum(p0, p1) - tol, np.maximum(p0, p1) + tol)
    keep = owner[i] != owner[j]
    i, j = i[keep], j[keep]
    overlap, lo, hi = _collinear_overlaps(p0[i], p1[i], p0[j], p1[j], tol)
    return i[overlap], j[overlap], (hi - lo)[overlap]


def _edges(
    bodies: list[_Body],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Return the first and second ends and the body of every polygon edge, body by body."""
    p0 = np.concatenate([b.vertices for b in bodies])
    p1 = np.concatenate([np.roll(b.vertices, -1, axis=0) for b in bodies])
    owner = np.repeat(np.arange(len(bodies)), [len(b.vertices) for b in bodies])
    return p0, p1, owner


def _interfaces(bodies: list[_Body], tol: float) -> list[tuple[str, str, float]]:
    """Return ``(body_a, body_b, length)`` for each pair of bodies touching along a line."""
    p0, p1, owner = _edges(bodies)
    i, j, length = _touching_pairs(p0, p1, owner, tol)
    a, b = np.minimum(owner[i], owner[j]), np.maximum(owner[i], owner[j])
    key, inverse = np.unique(a * np.int64(len(bodies)) + b, return_inverse=True)
    total = np.zeros(len(key))
    np.add.at(total, inverse, length)  # in pair order, as a running sum
    return [
        (bodies[k // len(bodies)].name, bodies[k % len(bodies)].name, float(t))
        for k, t in zip(key.tolist(), total.tolist(), strict=True)
    ]


def _kept_splits(
    edge: npt.NDArray[np.int64], along: npt.NDArray[np.float64], tol: float
) -> npt.NDArray[np.bool_]:
    """Which of the sorted split points of each edge to keep: more than ``tol`` apart.

    Walking along an edge, a point is kept if it lies more than ``tol`` beyond the last
    kept one. A run of points each within ``tol`` of the previous keeps its first point
    when the run spans at most ``tol`` (always, but for crowded points); longer runs
    are walked one point at a time.
    """
    kept = np.ones(len(edge), dtype=bool)
    if len(edge) < 2:
        return kept
    close = (edge[1:] == edge[:-1]) & (along[1:] - along[:-1] <= tol)
    kept[1:] = ~close
    first = np.flatnonzero(kept)
    last = np.append(first[1:], len(edge)) - 1
    for start, stop in zip(
        first[along[last] - along[first] > tol], last[along[last] - along[first] > tol], strict=True
    ):
        previous = along[start]
        for k in range(start + 1, stop + 1):
            if along[k] - previous > tol:
                kept[k] = True
                previous = along[k]
    return kept


def _split_segments(bodies: list[_Body], conforming: bool, tol: float) -> list[_Segment]:
    """Return every body's boundary segments in CCW order, split where others' corners touch.

    A conforming layout splits each edge at the corners of the other bodies lying on it
    (within ``tol`` of the edge and more than ``tol`` from its ends), found with a grid
    index (:func:`~dda_fenicsx.geometry.spatial.points_in_boxes`).
    """
    p0, p1, owner = _edges(bodies)
    sides = [side for body in bodies for side in body.sides]
    n_edges = len(p0)
    edge = np.zeros(0, dtype=np.int64)
    point = np.zeros(0, dtype=np.int64)
    if conforming and len(bodies) > 1:
        edge, point = points_in_boxes(p0, np.minimum(p0, p1) - tol, np.maximum(p0, p1) + tol)
        keep = owner[edge] != owner[point]
        edge, point = edge[keep], point[keep]
        d = p1[edge] - p0[edge]
        length = np.hypot(d[:, 0], d[:, 1])
        u = d / length[:, None]
        rel = p0[point] - p0[edge]
        along = rel[:, 0] * u[:, 0] + rel[:, 1] * u[:, 1]
        across = np.abs(rel[:, 1] * u[:, 0] - rel[:, 0] * u[:, 1])
        on_edge = (across <= tol) & (along > tol) & (along < length - tol)
        edge, point, along = edge[on_edge], point[on_edge], along[on_edge]
        order = np.lexsort((point, along, edge))
        edge, point, along = edge[order], point[order], along[order]
        kept = _kept_splits(edge, along, tol)
        edge, point = edge[kept], point[kept]
    splits = np.bincount(edge, minlength=n_edges)
    pieces = splits + 1
    # The ends of the pieces: per edge its first end, its split points, its second end.
    start = np.concatenate(([0], np.cumsum(pieces + 1)[:-1]))
    ends = np.zeros((int(np.sum(pieces + 1)), 2))
    ends[start] = p0
    ends[start + pieces] = p1
    rank = np.arange(len(edge)) - np.repeat(np.cumsum(splits) - splits, splits)
    ends[start[edge] + 1 + rank] = p0[point]
    first = np.delete(np.arange(len(ends)), start + pieces)
    piece_edge = np.repeat(np.arange(n_edges), pieces)
    position = first - start[piece_edge]
    corner0 = (position == 0).tolist()
    corner1 = (position == pieces[piece_edge] - 1).tolist()
    body = owner[piece_edge].tolist()
    return [
        _Segment(
            body=body[k],
            side=sides[e],
            p0=ends[f],
            p1=ends[f + 1],
            corner0=corner0[k],
            corner1=corner1[k],
        )
        for k, (e, f) in enumerate(zip(piece_edge.tolist(), first.tolist(), strict=True))
    ]


def _intervals(length: float, size: float) -> int:
    """Return the number of uniform intervals of spacing <= ``size`` on a curve."""
    return max(1, math.ceil(length / size - 1e-6))


def _segment_arrays(
    segments: list[_Segment],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Return the first and second ends and the body of every segment."""
    p0 = np.array([s.p0 for s in segments], dtype=np.float64).reshape(-1, 2)
    p1 = np.array([s.p1 for s in segments], dtype=np.float64).reshape(-1, 2)
    owner = np.array([s.body for s in segments], dtype=np.int64)
    return p0, p1, owner


def _conforming_counts(segments: list[_Segment], bodies: list[_Body], tol: float) -> None:
    """Give coinciding segments of touching bodies the same interval count.

    Coinciding segments form groups (connected components of the graph of touching
    pairs); each group takes the largest count :func:`_intervals` of its members.
    """
    p0, p1, owner = _segment_arrays(segments)
    i, j, _ = _touching_pairs(p0, p1, owner, tol)
    same = ((np.hypot(*(p0[i] - p0[j]).T) <= tol) & (np.hypot(*(p1[i] - p1[j]).T) <= tol)) | (
        (np.hypot(*(p0[i] - p1[j]).T) <= tol) & (np.hypot(*(p1[i] - p0[j]).T) <= tol)
    )
    if not same.all():
        bad = int(np.argmin(same))
        raise ValueError(
            f"bodies {bodies[owner[i[bad]]].name!r} and {bodies[owner[j[bad]]].name!r} overlap "
            "along their boundaries in a way that cannot be meshed conformingly (do they "
            "overlap?)"
        )
    n = len(segments)
    graph = scipy.sparse.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    _, group = scipy.sparse.csgraph.connected_components(graph, directed=False)
    length = np.hypot(*(p1 - p0).T)
    size = np.array([bodies[k].size for k in range(len(bodies))])[owner]
    count = np.maximum(1, np.ceil(length / size - 1e-6)).astype(np.int64)
    largest = np.zeros(int(group.max(initial=-1)) + 1, dtype=np.int64)
    np.maximum.at(largest, group, count)
    for segment, value in zip(segments, largest[group].tolist(), strict=True):
        segment.count = value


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


def _bumped(
    pair: tuple[int, int],
    segments: list[_Segment],
    nodes: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]],
    tol: float,
) -> int | None:
    """The segment of a pair to re-mesh if a node of one meets a node of the other, or None.

    Nodes meet closer than 2 % of the smaller node spacing (or ``tol``); two corners at
    one point are allowed. The first meeting (row by row over the nodes of the first
    segment) decides: the segment whose node is not a corner, else the upper body's.
    """
    i, j = pair
    (xa, ca), (xb, cb) = nodes[i], nodes[j]
    spacing = min(np.min(np.hypot(*np.diff(x, axis=0).T)) for x in (xa, xb))
    distance = np.hypot(*(xa[:, None, :] - xb[None, :, :]).transpose(2, 0, 1))
    for na, nb in np.argwhere(distance < max(0.02 * spacing, tol)):
        if ca[na] and cb[nb]:
            continue  # two corners at one point: unavoidable, allowed
        body_a, body_b = segments[i].body, segments[j].body
        return i if (not ca[na] and (cb[nb] or body_a > body_b)) else j
    return None


def _nonmatching_counts(
    segments: list[_Segment], bodies: list[_Body], mesh_order: int, tol: float
) -> None:
    """Choose node distributions so that no interface node meets a node of the other body.

    A segment with a node too close to one of the other body (closer than 2 %
    of the smaller node spacing) walks through the candidates ``count + 0, 1,
    2`` intervals with progression ``1, 1.002, 1.004, ...``: changing the count
    alone cannot separate the centre nodes of symmetric P2 layouts. Each round
    re-meshes one segment of the first touching pair (in order) whose nodes meet;
    only the pairs of that segment are checked again.
    """
    base = []
    for s in segments:
        s.count = _intervals(s.length, bodies[s.body].size)
        base.append(s.count)
    attempts = [0] * len(segments)
    p0, p1, owner = _segment_arrays(segments)
    first, second, _ = _touching_pairs(p0, p1, owner, tol)
    pairs = list(zip(first.tolist(), second.tolist(), strict=True))
    pairs_of: list[list[int]] = [[] for _ in segments]
    for k, (i, j) in enumerate(pairs):
        pairs_of[i].append(k)
        pairs_of[j].append(k)
    nodes = [_nodes(s, mesh_order) for s in segments]
    bump: list[int | None] = [_bumped(pair, segments, nodes, tol) for pair in pairs]
    meeting = np.array([b is not None for b in bump], dtype=bool)
    for _ in range(_MAX_NODE_ADJUSTMENTS):
        if not meeting.any():
            return
        segment = bump[int(np.argmax(meeting))]
        assert segment is not None
        attempts[segment] += 1
        segments[segment].count = base[segment] + attempts[segment] % 3
        segments[segment].progression = 1.0 + 0.002 * (attempts[segment] // 3)
        nodes[segment] = _nodes(segments[segment], mesh_order)
        for k in pairs_of[segment]:
            bump[k] = _bumped(pairs[k], segments, nodes, tol)
            meeting[k] = bump[k] is not None
    raise RuntimeError(  # pragma: no cover (not reached for sane layouts)
        "could not make the interface nodes non-matching; try another mesh_size"
    )
