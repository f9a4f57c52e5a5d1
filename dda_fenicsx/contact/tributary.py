"""Tributary lengths: the contact length l each paired point represents.

A pair's strengths are forces, c l and T l (docs/method.md, section 4): l is the part of the
point's adjacent facets that it represents, counted only where those facets lie over facing
segments of the other body, so that the pairs of a block resting on a larger base add up
to its contact length exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from dda_fenicsx.arrays import concatenated_ranges
from dda_fenicsx.contact import kernels
from dda_fenicsx.contact.boundary import _FACING, BoundaryGeometry

# the parameter ranges of a facet represented by its end nodes (xi = 0, 1) and midpoint
# (xi = 0.5), and the weights of the facet's length they carry (trapezoidal for P1,
# Simpson for P2)
_SHARE = {
    1: {0.0: (0.0, 0.5), 1.0: (0.5, 1.0)},
    2: {0.0: (0.0, 1 / 6), 1.0: (5 / 6, 1.0), 0.5: (1 / 6, 5 / 6)},
}
_WEIGHT = {1: {0.0: 0.5, 1.0: 0.5}, 2: {0.0: 1 / 6, 1.0: 1 / 6, 0.5: 2 / 3}}
_SLOTS = {
    degree: tuple(
        np.array(column)
        for column in zip(
            *(
                (*_SHARE[degree].get(p, (0.0, 0.0)), _WEIGHT[degree].get(p, 0.0))
                for p in (0.0, 0.5, 1.0)
            ),
            strict=True,
        )
    )
    for degree in (1, 2)
}
"""Per degree, the share's (lower, upper) ends and the weight of a point at the facet
parameter 0, 1/2 and 1 (slots 0, 1, 2), as arrays."""


def tributary_lengths(
    points: npt.NDArray[np.integer],
    segment_facets: npt.NDArray[np.integer],
    geometry: BoundaryGeometry,
    search_distance: float,
    degree: int,
) -> npt.NDArray[np.float64]:
    """Return the contact length l each paired point represents.

    A point's share of its adjacent facets counts where those facets lie over the other
    body, so the pairs of a block resting on a larger base add up to its contact length.

    Args:
        points: (P,) the paired boundary points (of one body).
        segment_facets: The facets of the segment body.
        geometry: The boundary in the current configuration.
        search_distance: The search distance (widens the look-up of nearby segments).
        degree: Displacement degree (1 or 2).

    Returns:
        (P,) the tributary lengths.
    """
    if len(points) == 0:
        return np.zeros(0)
    topology = geometry.topology
    start, end = geometry.facet_start, geometry.facet_end
    facet_length = geometry.facet_length
    tree = cKDTree(0.5 * (start[segment_facets] + end[segment_facets]))
    reach = search_distance + float(facet_length[segment_facets].max())
    cache: dict[int, list[tuple[float, float]]] = {}
    share, weight = _SHARE[degree], _WEIGHT[degree]
    paired_nodes = set(topology.node_of_point[points].tolist())
    result = np.zeros(len(points))
    for k, point in enumerate(points):
        first, second = topology.point_facets[point]
        entries = [(first, topology.point_position[point])]
        if second != first:
            entries.append((second, 1.0))
        for facet, position in entries:
            if facet not in cache:
                mid = 0.5 * (start[facet] + end[facet])
                near = segment_facets[tree.query_ball_point(mid, reach)]
                cache[facet] = _coverage(facet, near, geometry)
            lo, hi = share[position]
            part = weight[position]
            if degree == 1:
                # the facet's other end is not paired (it is beside the other body): this
                # point represents all of the facet's covered part
                other = topology.facet_nodes[facet, 1 if position == 0.0 else 0]
                if int(other) not in paired_nodes:
                    lo, hi, part = 0.0, 1.0, 1.0
            fraction = _covered(cache[facet], lo, hi) / (hi - lo)
            result[k] += part * facet_length[facet] * fraction
    return result


def _coverage(
    facet: int, segment_facets: npt.NDArray[np.integer], geometry: BoundaryGeometry
) -> list[tuple[float, float]]:
    """Parameter intervals of a point-body facet lying over facing segments of the other body."""
    start, end, facet_normal = geometry.facet_start, geometry.facet_end, geometry.facet_normal
    a, b = start[facet], end[facet]
    intervals = []
    for m in segment_facets:
        if facet_normal[m] @ facet_normal[facet] >= _FACING:
            continue
        e = end[m] - start[m]
        length2 = e @ e
        s0 = (a - start[m]) @ e / length2
        s1 = (b - start[m]) @ e / length2
        if abs(s1 - s0) < 1e-14:
            continue
        lo, hi = sorted(((0.0 - s0) / (s1 - s0), (1.0 - s0) / (s1 - s0)))
        lo, hi = max(lo, 0.0), min(hi, 1.0)
        if hi > lo:
            intervals.append((lo, hi))
    intervals.sort()
    merged: list[tuple[float, float]] = []
    for lo, hi in intervals:
        if merged and lo <= merged[-1][1] + 1e-12:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _covered(intervals: list[tuple[float, float]], lo: float, hi: float) -> float:
    """Length of the part of [lo, hi] inside the union of intervals."""
    return sum(max(0.0, min(hi, b) - max(lo, a)) for a, b in intervals)


@dataclass(frozen=True, eq=False)
class CoverageCandidates:
    """The candidate (facet, segment) pairs of the coverage of facets by other bodies.

    A facet of one body is covered by the segments of another within the search
    distance plus that body's largest facet length of it (midpoint to midpoint); the
    broad phase gives a superset of them, sorted by ``facet * B + body`` (B bodies, the
    body of the segment), and the exact radius is checked here.

    Attributes:
        code: (C,) ``facet * B + body`` of each candidate, sorted.
        facet: (C,) the covered facet.
        segment: (C,) the covering segment (a facet of the other body).
        midpoint: (F, 2) the facets' midpoints.
        reach: (F,) per segment facet, the largest midpoint distance of its coverage.
    """

    code: npt.NDArray[np.int64]
    facet: npt.NDArray[np.integer]
    segment: npt.NDArray[np.integer]
    midpoint: npt.NDArray[np.float64]
    reach: npt.NDArray[np.float64]

    def rows(
        self, needed: npt.NDArray[np.int64]
    ) -> tuple[npt.NDArray[np.integer], npt.NDArray[np.integer]]:
        """The (facet, segment) pairs of the sorted codes ``needed`` within the exact reach."""
        left = np.searchsorted(self.code, needed, side="left")
        counts = np.searchsorted(self.code, needed, side="right") - left
        rows = concatenated_ranges(left, counts)
        facet, segment = self.facet[rows], self.segment[rows]
        offset = self.midpoint[facet] - self.midpoint[segment]
        squared = offset[:, 0] ** 2 + offset[:, 1] ** 2
        within = squared <= self.reach[segment] ** 2
        return facet[within], segment[within]


def grouped_tributary_lengths(
    points: npt.NDArray[np.integer],
    segment_body: npt.NDArray[np.integer],
    body_pair: npt.NDArray[np.integer],
    coverage: CoverageCandidates,
    segment_body_of_facet: npt.NDArray[np.integer],
    geometry: BoundaryGeometry,
    point_of_node: npt.NDArray[np.integer],
    degree: int,
) -> npt.NDArray[np.float64]:
    """The tributary lengths of :func:`tributary_lengths`, for the pairs of all body pairs.

    The same lengths, computed with array operations over all pairs: each paired point's
    facets are covered by the facing segments of its pair's segment body (the union of
    the parameter intervals where the facet lies over them, merged as in
    :func:`_coverage`), and share the facet length with the trapezoidal (P1) or Simpson
    (P2) weights.

    Args:
        points: (K,) the paired boundary points.
        segment_body: (K,) the segment body (an index) of each pair.
        body_pair: (K,) the body pair (an index) of each pair: a P1 facet whose other end
            is not paired in the same body pair is represented by this point alone.
        coverage: The candidate (facet, segment) pairs of the coverage of facets by other
            bodies, with their codes ``facet * B + body`` (B bodies).
        segment_body_of_facet: (F,) the body (an index) of each facet.
        geometry: The boundary in the current configuration.
        point_of_node: Geometry node -> its vertex boundary point (-1 if none).
        degree: Displacement degree (1 or 2).

    Returns:
        (K,) the tributary lengths.
    """
    topology = geometry.topology
    count = len(points)
    if count == 0:
        return np.zeros(0)
    num_bodies = int(segment_body_of_facet.max()) + 1
    lower, upper, weight = _SLOTS[degree]
    if kernels.enabled():
        return kernels.tributary_shares(
            points.astype(np.int64, copy=False),
            segment_body.astype(np.int64, copy=False),
            body_pair.astype(np.int64, copy=False),
            topology.point_facets.astype(np.int64, copy=False),
            topology.point_position,
            topology.facet_nodes.astype(np.int64, copy=False),
            point_of_node.astype(np.int64, copy=False),
            geometry.facet_length,
            lower,
            upper,
            weight,
            degree == 1,
            num_bodies,
            coverage.code,
            coverage.facet.astype(np.int64, copy=False),
            coverage.segment.astype(np.int64, copy=False),
            coverage.midpoint,
            coverage.reach,
            geometry.facet_start,
            geometry.facet_end,
            geometry.facet_normal,
            _FACING,
        )
    # the entries: each pair's (one or two) facets with the point's position on them
    first, second = topology.point_facets[points, 0], topology.point_facets[points, 1]
    has_second = second != first
    entry_pair = np.concatenate([np.arange(count), np.flatnonzero(has_second)])
    entry_facet = np.concatenate([first, second[has_second]])
    entry_position = np.concatenate(
        [topology.point_position[points], np.ones(int(has_second.sum()))]
    )
    slot = np.rint(2 * entry_position).astype(np.int64)
    lo, hi, part = lower[slot], upper[slot], weight[slot]
    if degree == 1:
        # the facet's other end is not paired (it is beside the other body): this point
        # represents all of the facet's covered part
        other_node = topology.facet_nodes[entry_facet, np.where(slot == 0, 1, 0)]
        other_point = point_of_node[other_node]
        num_pairs = int(body_pair.max()) + 1
        paired = np.sort(points.astype(np.int64) * num_pairs + body_pair)
        code = other_point.astype(np.int64) * num_pairs + body_pair[entry_pair]
        where = np.minimum(np.searchsorted(paired, code), len(paired) - 1)
        alone = (other_point < 0) | (paired[where] != code)
        lo, hi, part = (
            np.where(alone, 0.0, lo),
            np.where(alone, 1.0, hi),
            np.where(alone, 1.0, part),
        )
    entry_code = entry_facet.astype(np.int64) * num_bodies + segment_body[entry_pair]

    # the coverage intervals of the (facet, segment body) groups the entries need
    facet, segment = coverage.rows(np.unique(entry_code))
    code = facet.astype(np.int64) * num_bodies + segment_body_of_facet[segment]
    covered = _covered_lengths(entry_code, lo, hi, code, facet, segment, geometry)
    share = part * geometry.facet_length[entry_facet] * (covered / (hi - lo))
    return np.bincount(entry_pair, weights=share, minlength=count)


def _covered_lengths(
    entry_code: npt.NDArray[np.int64],
    lo: npt.NDArray[np.float64],
    hi: npt.NDArray[np.float64],
    code: npt.NDArray[np.int64],
    facet: npt.NDArray[np.integer],
    segment: npt.NDArray[np.integer],
    geometry: BoundaryGeometry,
) -> npt.NDArray[np.float64]:
    """The covered part of each entry's share [lo, hi], summed over its group's intervals.

    The numpy form of the coverage in :func:`dda_fenicsx.contact.kernels.tributary_shares`.
    """
    start, end, facet_normal = geometry.facet_start, geometry.facet_end, geometry.facet_normal
    facing = np.sum(facet_normal[segment] * facet_normal[facet], axis=1) < _FACING
    e = end[segment] - start[segment]
    length2 = np.sum(e * e, axis=1)
    s0 = np.sum((start[facet] - start[segment]) * e, axis=1) / length2
    s1 = np.sum((end[facet] - start[segment]) * e, axis=1) / length2
    spread = s1 - s0
    facing &= np.abs(spread) >= 1e-14
    spread = np.where(facing, spread, 1.0)
    t0, t1 = (0.0 - s0) / spread, (1.0 - s0) / spread
    begin = np.maximum(np.minimum(t0, t1), 0.0)
    finish = np.minimum(np.maximum(t0, t1), 1.0)
    keep = facing & (finish > begin)
    code, begin, finish = code[keep], begin[keep], finish[keep]
    merged_code, merged_begin, merged_finish = _merge_intervals(code, begin, finish)
    left = np.searchsorted(merged_code, entry_code, side="left")
    right = np.searchsorted(merged_code, entry_code, side="right")
    counts = right - left
    owner = np.repeat(np.arange(len(entry_code)), counts)
    interval = concatenated_ranges(left, counts)
    overlap = np.maximum(
        0.0,
        np.minimum(hi[owner], merged_finish[interval])
        - np.maximum(lo[owner], merged_begin[interval]),
    )
    return np.bincount(owner, weights=overlap, minlength=len(entry_code))


def _merge_intervals(
    code: npt.NDArray[np.int64], begin: npt.NDArray[np.float64], finish: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Merge the intervals of each group (as :func:`_coverage`: sorted, gaps up to 1e-12 closed).

    Returns:
        The merged intervals' groups (sorted), starts and ends.
    """
    if len(code) == 0:
        return code, begin, finish
    order = np.lexsort((finish, begin, code))
    code, begin, finish = code[order], begin[order], finish[order]
    # running maximum of the ends within each group, exact: on integer ranks of the ends
    rank = np.empty(len(finish), dtype=np.int64)
    by_finish = np.argsort(finish, kind="stable")
    rank[by_finish] = np.arange(len(finish))
    group_start = np.ones(len(code), dtype=bool)
    group_start[1:] = code[1:] != code[:-1]
    group = np.cumsum(group_start) - 1
    running = np.maximum.accumulate(group * len(finish) + rank) - group * len(finish)
    running_finish = finish[by_finish[running]]
    new_run = group_start.copy()
    new_run[1:] |= begin[1:] > running_finish[:-1] + 1e-12
    run_last = np.append(np.flatnonzero(new_run)[1:] - 1, len(code) - 1)
    return code[new_run], begin[new_run], running_finish[run_last]
