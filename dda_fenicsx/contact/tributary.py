"""Tributary lengths: the contact length l each paired point represents.

A pair's strengths are forces, c l and T l (docs/method.md, section 4): l is the part of the
point's adjacent facets that it represents, counted only where those facets lie over facing
segments of the other body, so that the pairs of a block resting on a larger base add up
to its contact length exactly.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from dda_fenicsx.contact.boundary import _FACING, BoundaryGeometry

# the parameter ranges of a facet represented by its end nodes (xi = 0, 1) and midpoint
# (xi = 0.5), and the weights of the facet's length they carry (trapezoidal for P1,
# Simpson for P2)
_SHARE = {
    1: {0.0: (0.0, 0.5), 1.0: (0.5, 1.0)},
    2: {0.0: (0.0, 1 / 6), 1.0: (5 / 6, 1.0), 0.5: (1 / 6, 5 / 6)},
}
_WEIGHT = {1: {0.0: 0.5, 1.0: 0.5}, 2: {0.0: 1 / 6, 1.0: 1 / 6, 0.5: 2 / 3}}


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
