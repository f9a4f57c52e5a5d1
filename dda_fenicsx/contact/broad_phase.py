"""Broad phase of the contact search: candidate neighbours over the whole model at once.

The search (docs/method.md, section 4) needs, in one configuration, the boundary points near
facets of other bodies, the facets near facets of other bodies, the boundary points inside
other bodies' bounding boxes and the boundary points that coincide with points of other
bodies. Each is a fixed-radius neighbour query answered by k-d trees over the whole model
(:meth:`scipy.spatial.cKDTree.sparse_distance_matrix`, array output): the radius depends on
the body of the second item (its largest facet), so the items are binned by the power of two
of their radius and each bin is one query. The results are supersets (radii grown by a
margin and a round-off slack); the search filters them exactly in each configuration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from dda_fenicsx.compiled import enabled, jit

_SLACK = 1e-9  # relative growth of the radii: candidates on the exact radius are kept


def pairs_within(
    first: cKDTree,
    second: npt.NDArray[np.float64],
    radius: npt.NDArray[np.float64],
    metric: Literal["euclidean", "chebyshev"] = "euclidean",
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """All (i, j) with the distance between ``first.data[i]`` and ``second[j]`` <= ``radius[j]``.

    Args:
        first: A k-d tree of the first items' coordinates.
        second: (m, 2) coordinates of the second items.
        radius: (m,) the radius of each second item.
        metric: The Euclidean distance, or the largest coordinate difference (for boxes).

    Returns:
        The indices (i, j) of the pairs (a superset: radii grown by a round-off slack).
    """
    if len(second) == 0 or first.n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    p = 2.0 if metric == "euclidean" else np.inf
    grown = radius * (1.0 + _SLACK)
    exponent = np.ceil(np.log2(np.maximum(grown, 1e-300)))
    firsts, seconds = [], []
    for value in np.unique(exponent):  # a few bins: one per power of two of the radii
        members = np.flatnonzero(exponent == value)
        found = first.sparse_distance_matrix(
            cKDTree(second[members]), float(grown[members].max()), p=p, output_type="ndarray"
        )
        keep = found["v"] <= grown[members[found["j"]]]
        firsts.append(found["i"][keep])
        seconds.append(members[found["j"][keep]])
    return np.concatenate(firsts), np.concatenate(seconds)


@dataclass(eq=False)
class Candidates:
    """The broad-phase candidates of a configuration, valid while the boundary moves little.

    Built with radii grown by ``margin``: they hold every neighbour of the exact radii in
    any configuration where every boundary node moved less than half the margin (and no
    body's largest facet grew by more than what is left of it), see :meth:`valid`.

    Attributes:
        point_facet: (2, C) boundary point, facet of another body (point to facet midpoint
            within the search distance plus half that body's largest facet), sorted by
            point, then the facet's body, then facet.
        facet_facet: (2, C) facet, facet of another body (midpoint to midpoint within the
            search distance plus the second body's largest facet), sorted by the first
            facet, then the second's body, then the second.
        facet_facet_code: (C,) the code ``facet * B + body`` of each (sorted).
        point_box: (2, C) boundary point, another body (an index) whose bounding box holds it.
        point_point: (2, C) boundary points of different bodies that may coincide.
        node_coordinates: (n, 2) the boundary nodes' coordinates they were built at.
        half: (B,) half the largest facet length of each body they were built with.
        coincidence: The radius of the coincidence candidates, less the margin.
        margin: The margin the radii were grown by.
    """

    point_facet: npt.NDArray[np.int64]
    facet_facet: npt.NDArray[np.int64]
    facet_facet_code: npt.NDArray[np.int64]
    point_box: npt.NDArray[np.int64]
    point_point: npt.NDArray[np.int64]
    node_coordinates: npt.NDArray[np.float64]
    half: npt.NDArray[np.float64]
    coincidence: float
    margin: float

    def valid(
        self,
        node_coordinates: npt.NDArray[np.float64],
        half: npt.NDArray[np.float64],
        coincidence: float,
    ) -> bool:
        """Whether the candidates still hold every neighbour in this configuration.

        A distance changes by at most twice the largest node motion d, a radius grows with
        the largest facet: valid while 2 d + 2 max(growth of half a largest facet) < margin.
        """
        if self.margin <= 0 or coincidence > self.coincidence:
            return False
        if enabled():
            largest, growth = _motion_and_growth(
                node_coordinates, self.node_coordinates, half, self.half
            )
            return 2.0 * largest + 2.0 * growth < self.margin
        motion = node_coordinates - self.node_coordinates
        largest = float(np.sqrt(np.max(np.sum(motion * motion, axis=1)))) if len(motion) else 0.0
        growth = max(float(np.max(half - self.half)), 0.0) if len(half) else 0.0
        return 2.0 * largest + 2.0 * growth < self.margin

    @classmethod
    def build(
        cls,
        point_xy: npt.NDArray[np.float64],
        point_body: npt.NDArray[np.integer],
        midpoint: npt.NDArray[np.float64],
        facet_body: npt.NDArray[np.integer],
        lower: npt.NDArray[np.float64],
        upper: npt.NDArray[np.float64],
        half: npt.NDArray[np.float64],
        search_distance: float,
        coincidence: float,
        margin: float,
        node_coordinates: npt.NDArray[np.float64],
    ) -> Candidates:
        """Find the candidates of a configuration.

        Args:
            point_xy: (P, 2) boundary point coordinates.
            point_body: (P,) body index of each point.
            midpoint: (F, 2) facet midpoints.
            facet_body: (F,) body index of each facet.
            lower: (B, 2) lower corners of the bodies' bounding boxes.
            upper: (B, 2) upper corners.
            half: (B,) half the largest facet length of each body.
            search_distance: The search distance.
            coincidence: Largest distance of two coinciding points.
            margin: The growth of every radius (0: exact radii, rebuilt every time).
            node_coordinates: (n, 2) the boundary nodes' coordinates.
        """
        point_tree, midpoint_tree = cKDTree(point_xy), cKDTree(midpoint)
        # the narrow phase: point to facet midpoint within d + half + 1e-12
        radius = search_distance + half[facet_body] + 1e-12 + margin
        point, facet = pairs_within(point_tree, midpoint, radius)
        other = point_body[point] != facet_body[facet]
        point, facet = point[other], facet[other]
        order = np.lexsort((facet, facet_body[facet], point))
        point_facet = np.stack([point[order], facet[order]])
        # the tributary lengths: midpoint to midpoint within d + largest facet
        radius = search_distance + 2.0 * half[facet_body] + margin
        first, second = pairs_within(midpoint_tree, midpoint, radius)
        other = facet_body[first] != facet_body[second]
        first, second = first[other], second[other]
        order = np.lexsort((second, facet_body[second], first))
        facet_facet = np.stack([first[order], second[order]])
        facet_facet_code = facet_facet[0] * len(lower) + facet_body[facet_facet[1]]
        # the enclosure check: points inside another body's bounding box
        center, extent = 0.5 * (lower + upper), 0.5 * (upper - lower) + margin
        point, body = pairs_within(point_tree, center, extent.max(axis=1), "chebyshev")
        slack = (1.0 + _SLACK) * extent[body]
        inside = np.all(np.abs(point_xy[point] - center[body]) <= slack, axis=1)
        inside &= point_body[point] != body
        point_box = np.stack([point[inside], body[inside]])
        # coinciding corners: points of different bodies within the coincidence distance
        close = point_tree.query_pairs(
            (coincidence + margin) * (1.0 + _SLACK), output_type="ndarray"
        ).T
        close = close[:, point_body[close[0]] != point_body[close[1]]]
        point_point = np.concatenate([close, close[::-1]], axis=1).astype(np.int64)
        return cls(
            point_facet=point_facet,
            facet_facet=facet_facet,
            facet_facet_code=facet_facet_code,
            point_box=point_box,
            point_point=point_point,
            node_coordinates=node_coordinates.copy(),
            half=half.copy(),
            coincidence=coincidence,
            margin=margin,
        )


@jit()
def _motion_and_growth(nodes, kept_nodes, half, kept_half):  # pragma: no cover (compiled)
    """:meth:`Candidates.valid`'s numbers: the largest node motion, the largest growth.

    The motion since the candidates were found, the growth of half a body's largest
    facet (0 if none grew).
    """
    largest = 0.0
    for k in range(nodes.shape[0]):
        dx, dy = nodes[k, 0] - kept_nodes[k, 0], nodes[k, 1] - kept_nodes[k, 1]
        largest = max(largest, dx * dx + dy * dy)
    growth = 0.0
    for b in range(half.size):
        growth = max(growth, half[b] - kept_half[b])
    return np.sqrt(largest), growth
