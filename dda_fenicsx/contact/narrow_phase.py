"""Narrow phase of the contact search: the closest facing segment of each candidate point.

Given candidate (point, segment) pairs, each in a group (one point searched against the
facets of one other body), the narrow phase projects the points orthogonally on their
candidate segments, keeps the facing segments whose projection contains the point (or,
beyond a segment end where the boundary is smooth, its neighbour's), and chooses per group
the closest one (docs/method.md, section 4). All steps are array operations over all
candidates at once: the same functions serve the reference search (one body pair at a
time) and the vectorized search (all body pairs at once).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact import kernels
from dda_fenicsx.contact.boundary import _CORNER_ANGLE, _FACING, BoundaryGeometry
from dda_fenicsx.contact.pairs import FoundPairs

NodeNormals = Callable[
    [npt.NDArray[np.integer]], tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]
]
"""Geometry nodes -> (averaged outward normal, boundary smooth there)."""

FacingSide = Callable[
    [npt.NDArray[np.integer], npt.NDArray[np.integer]],
    tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]],
]
"""(segment end nodes, points on them) -> (a node side faces a point side, its normal)."""

NodeArrays = tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.bool_],
    npt.NDArray[np.integer],
    npt.NDArray[np.integer],
]
"""Per geometry node: averaged normal, boundary smooth there, outgoing and incoming facet."""

_TOLERANCE = 1e-9  # parameter tolerance of a projection inside a segment


def project(
    points: npt.NDArray[np.float64], a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Parameter xi of the orthogonal projection of points on lines (a, b), and distance.

    xi = (x - a).e / e.e with e = b - a; the distance is to the closest point of the
    segment, a + clip(xi, 0, 1) e.
    """
    e = b - a
    xi = np.sum((points - a) * e, axis=1) / np.sum(e * e, axis=1)
    closest = a + np.clip(xi, 0.0, 1.0)[:, None] * e
    return xi, np.linalg.norm(points - closest, axis=1)


def first_of_groups(
    group: npt.NDArray[np.integer], distance: npt.NDArray[np.float64]
) -> npt.NDArray[np.intp]:
    """Index of the closest candidate of each group, by group.

    The candidates are sorted by group, then by facet: of equal distances, the first
    (smallest facet) wins.
    """
    count = len(group)
    if count == 0:
        return np.zeros(0, dtype=np.intp)
    starts = np.flatnonzero(np.concatenate([[True], group[1:] != group[:-1]]))
    smallest = np.minimum.reduceat(distance, starts)
    sizes = np.diff(np.append(starts, count))
    index = np.where(distance == np.repeat(smallest, sizes), np.arange(count), count)
    return np.minimum.reduceat(index, starts)


def closest_facing_segments(
    geometry: BoundaryGeometry,
    point: npt.NDArray[np.integer],
    facet: npt.NDArray[np.integer],
    group: npt.NDArray[np.integer],
    half: npt.NDArray[np.float64],
    search_distance: float,
    node_normals: NodeNormals,
    facing_side: FacingSide,
    nodes: NodeArrays | None = None,
) -> tuple[FoundPairs, npt.NDArray[np.integer]]:
    """Pair the point of each group with its closest facing segment containing its projection.

    Args:
        geometry: The boundary in the current configuration.
        point: (C,) boundary point of each candidate.
        facet: (C,) candidate segment (boundary facet of another body).
        group: (C,) group of each candidate: one point against one other body's facets
            (non-negative integers). The candidates are sorted by group, then by facet.
        half: (C,) half the largest facet length of the candidate segment's body.
        search_distance: Largest normal gap of a pair.
        node_normals: Averaged normal and smoothness at geometry nodes.
        facing_side: For points on segment end nodes, the node side facing a point side.
        nodes: The arrays behind ``node_normals`` and ``facing_side`` for every geometry
            node (averaged normal, smoothness, outgoing and incoming facet), if the caller
            has them: the end-node rules then run compiled (:func:`kernels.end_normals`).

    Returns:
        The pairs (tributary lengths 0), at most one per group in increasing group order,
        and the group of each pair.
    """
    topology = geometry.topology
    start, end = geometry.facet_start, geometry.facet_end
    facet_normal, point_xy = geometry.facet_normal, geometry.point_coordinates
    if len(point) == 0:
        return FoundPairs.empty(), np.zeros(0, dtype=np.int64)
    # beyond a segment end the point belongs to that end node if the boundary is smooth
    # there (outside a convex corner, it is beside the other body, not on it)
    _, start_smooth = node_normals(topology.facet_nodes[facet, 0])
    _, end_smooth = node_normals(topology.facet_nodes[facet, 1])
    if kernels.enabled():
        chosen, xi, gap = kernels.closest_candidates(
            point_xy,
            geometry.point_normal,
            start,
            end,
            facet_normal,
            point.astype(np.int64),
            facet.astype(np.int64),
            group.astype(np.int64),
            np.asarray(half, dtype=np.float64),
            start_smooth,
            end_smooth,
            float(search_distance),
            _FACING,
            _TOLERANCE,
        )
    else:
        chosen, xi, gap = _closest_candidates(
            geometry, point, facet, group, half, search_distance, start_smooth, end_smooth
        )
    if len(chosen) == 0:
        return FoundPairs.empty(), np.zeros(0, dtype=np.int64)
    point, facet, chosen_group = point[chosen], facet[chosen], group[chosen]
    if nodes is not None and kernels.enabled():
        normal = kernels.end_normals(
            xi,
            point,
            facet,
            gap,
            topology.facet_nodes,
            *nodes,
            geometry.convex_corner,
            geometry.point_normal,
            topology.point_facets,
            facet_normal,
            start,
            end,
            point_xy,
            _TOLERANCE,
            -math.cos(_CORNER_ANGLE),
        )
    else:
        normal = facet_normal[facet].copy()
        at_end = (xi <= _TOLERANCE) | (xi >= 1 - _TOLERANCE)
        if at_end.any():
            # on a segment end node: the normal of the smoother side decides (the segment
            # body's averaged normal if its node is smooth, else the point's own surface)
            end_facet = facet[at_end]
            near_start = xi[at_end] <= 0.5
            node = topology.facet_nodes[end_facet, np.where(near_start, 0, 1)]
            this = point[at_end]
            node_normal, node_smooth = node_normals(node)
            point_smooth = ~geometry.convex_corner[this]
            # two corners that meet along aligned sides (blocks flush with each other): the
            # normal of the segment's side that faces one of the point's sides
            aligned, aligned_normal = facing_side(node, this)
            replace = np.where(
                node_smooth[:, None],
                node_normal,
                np.where(
                    point_smooth[:, None],
                    -geometry.point_normal[this],
                    np.where(aligned[:, None], aligned_normal, node_normal),
                ),
            )
            normal[at_end] = replace
            node_xy = np.where(near_start[:, None], start[end_facet], end[end_facet])
            gap[at_end] = np.sum((point_xy[this] - node_xy) * replace, axis=1)
    found = FoundPairs(
        point=point,
        segment_facet=facet,
        xi=xi,
        gap=gap,
        normal=normal,
        tributary=np.zeros(len(point)),
    )
    return found, chosen_group


def _closest_candidates(
    geometry: BoundaryGeometry,
    point: npt.NDArray[np.integer],
    facet: npt.NDArray[np.integer],
    group: npt.NDArray[np.integer],
    half: npt.NDArray[np.float64],
    search_distance: float,
    start_smooth: npt.NDArray[np.bool_],
    end_smooth: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The closest valid candidate of each group: (its index, clipped xi, gap), by group.

    The numpy form of :func:`dda_fenicsx.contact.kernels.closest_candidates`.
    """
    start, end = geometry.facet_start, geometry.facet_end
    facet_normal, point_xy = geometry.facet_normal, geometry.point_coordinates
    xy = point_xy[point]
    xi, distance = project(xy, start[facet], end[facet])
    n = facet_normal[facet]
    gap = np.sum((xy - (start[facet] + xi[:, None] * (end[facet] - start[facet]))) * n, axis=1)
    facing = np.sum(geometry.point_normal[point] * n, axis=1) < _FACING
    inside = (xi >= -_TOLERANCE) & (xi <= 1 + _TOLERANCE)
    inside |= start_smooth & (xi < 0) & (xi > -0.5)
    inside |= end_smooth & (xi > 1) & (xi < 1.5)
    valid = facing & inside & (gap <= search_distance)
    # penetration deeper than a facet half-length is the far side of a thin body, not contact
    valid &= gap >= -search_distance - half
    # a point behind a segment is inside the body only if it is behind the body's closest
    # segment too: else the segment is the far side of a body thinner than the search distance
    behind = -1e-9 * np.maximum(half, 1e-300)
    suspect = valid & (gap < behind)
    if suspect.any():
        # only the groups of such candidates need their closest segment's gap
        groups = np.unique(group[suspect])
        where = np.minimum(np.searchsorted(groups, group), len(groups) - 1)
        members = np.flatnonzero(groups[where] == group)
        closest = members[first_of_groups(group[members], distance[members])]
        closest_gap = np.zeros(len(groups))
        closest_gap[where[closest]] = gap[closest]
        valid[suspect] &= ~(closest_gap[where[suspect]] >= behind[suspect])
    candidates = np.flatnonzero(valid)
    chosen = candidates[first_of_groups(group[candidates], distance[candidates])]
    return chosen, np.clip(xi[chosen], 0, 1), gap[chosen]
