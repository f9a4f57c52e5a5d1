"""Geometric search of the point-segment contact pairs of an increment, and overlap checks.

Pairs are searched once per increment (docs/method.md, section 4), between boundary facets
of different bodies within a search distance, in the configuration at the start of the
increment; pairs that are open but within that distance enter the increment so they may
close during it. Bodies may touch but not overlap: a penetration beyond a tolerance, or a
boundary point inside another body far from its boundary, is reported as invalid input.

:class:`ContactSearch` searches the whole model at once: one broad phase over all boundary
points and facets (:mod:`~dda_fenicsx.contact.broad_phase`, kept between calls as a Verlet
list while the boundary moves less than half its margin), the narrow phase over all
candidates (:mod:`~dda_fenicsx.contact.narrow_phase`), and the decisions per body pair
(which body gives the points, the corner pairs, the tributary lengths) as grouped array
operations. It returns the pairs of the reference search
(:func:`~dda_fenicsx.contact.search_reference.search_pairs_reference`, one body pair at a
time), in the same order: by body pair (the bodies' tags, in increasing order), the pairs of
the point body's points, then the corner pairs, each by boundary point.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from dda_fenicsx.arrays import concatenated_ranges
from dda_fenicsx.contact import kernels
from dda_fenicsx.contact.boundary import (
    BoundaryGeometry,
    averaged_normals,
    facing_sides,
    node_facet_maps,
)
from dda_fenicsx.contact.broad_phase import Candidates
from dda_fenicsx.contact.narrow_phase import closest_facing_segments
from dda_fenicsx.contact.overlap import _check_enclosed, check_penetration
from dda_fenicsx.contact.pairs import ContactPairs, FoundPairs, assemble_pairs
from dda_fenicsx.contact.search_reference import search_pairs_reference
from dda_fenicsx.contact.topology import BoundaryTopology
from dda_fenicsx.contact.tributary import CoverageCandidates, grouped_tributary_lengths
from dda_fenicsx.model import Model

__all__ = ["ContactSearch", "search_pairs", "search_pairs_reference"]


def search_pairs(
    model: Model,
    topology: BoundaryTopology,
    search_distance: float,
    *,
    overlap_tolerance: float | None = None,
    bonded: Mapping[tuple[int, int], bool] | None = None,
) -> ContactPairs:
    """Search the contact pairs of an increment in the current configuration.

    For every pair of bodies whose boundaries come within ``search_distance``,
    the body with the finer boundary mesh there (or, for equal meshes, the
    smaller body) gives its boundary points; each is paired with the closest
    facing segment of the other body whose orthogonal projection contains it.
    Convex corners of the other body are paired with the first body's facets,
    unless a point already sits on them: this keeps corners from entering the
    other body with non-matching meshes.

    This is one call of a new :class:`ContactSearch` at the mesh's coordinates; an
    analysis searching every increment keeps one :class:`ContactSearch` instead.

    Args:
        model: The model (its mesh holds the current coordinates).
        topology: The model's boundary topology.
        search_distance: Pairs with a normal gap up to this distance enter the increment.
        overlap_tolerance: Largest accepted initial penetration; a deeper one raises
            ValueError. Default 1e-3 of the smallest boundary facet.
        bonded: Pair key -> still bonded (peak cohesion and tension apply). Missing keys are
            bonded.

    Returns:
        The pairs, with joint properties and tributary lengths.

    Raises:
        ValueError: If two bodies overlap beyond the tolerance, or a boundary point of one
            lies inside another far from its boundary (e.g. a body inside another).
    """
    search = ContactSearch(
        model, topology, search_distance, overlap_tolerance=overlap_tolerance, margin=0.0
    )
    return search(model.mesh.geometry.x, bonded=bonded)


class ContactSearch:
    """The contact search of a model, vectorized over all bodies, reusing its candidates.

    The topology maps (node -> facets, point -> body, the bodies' facet counts) are built
    once. Each call searches the pairs at the given coordinates exactly as
    :func:`search_pairs` (the same pairs in the same order); the broad-phase candidates
    are found with radii grown by ``margin`` and reused while every boundary node moved
    less than half the margin since they were found (a Verlet list), which gives the
    same pairs as a fresh search.

    Args:
        model: The model.
        topology: The model's boundary topology.
        search_distance: Pairs with a normal gap up to this distance enter the increment.
        overlap_tolerance: Largest accepted initial penetration; a deeper one raises
            ValueError. Default 1e-3 of the smallest boundary facet (in each configuration).
        margin: Growth of the candidate radii (default half the search distance); 0 finds
            the candidates afresh at every call.

    Example::

        search = ContactSearch(model, topology, 0.05)
        pairs = search(model.mesh.geometry.x, bonded=state.bonded)
    """

    def __init__(
        self,
        model: Model,
        topology: BoundaryTopology,
        search_distance: float,
        *,
        overlap_tolerance: float | None = None,
        margin: float | None = None,
    ) -> None:
        if not (np.isfinite(search_distance) and search_distance > 0):
            raise ValueError(f"search_distance must be > 0, got {search_distance!r}")
        margin = 0.5 * float(search_distance) if margin is None else float(margin)
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin must be >= 0 (0: no reuse), got {margin!r}")
        self.model = model
        self.topology = topology
        self.search_distance = float(search_distance)
        self.overlap_tolerance = overlap_tolerance
        self.margin = margin
        self.bodies = np.unique(topology.facet_body)
        """The body tags, sorted (the bodies' indices below)."""
        self._facet_body = np.searchsorted(self.bodies, topology.facet_body)
        self._point_body = np.searchsorted(self.bodies, topology.point_body)
        self._outgoing, self._incoming = node_facet_maps(topology)
        self._point_of_node = np.full(topology.dof_of_node.shape[0], -1, dtype=np.int64)
        vertex = np.flatnonzero(topology.node_of_point >= 0)
        self._point_of_node[topology.node_of_point[vertex]] = vertex
        self._facet_count = np.bincount(self._facet_body, minlength=len(self.bodies))
        # the facets and points by body, and where each body's run starts (for reduceat)
        indices = np.arange(len(self.bodies))
        self._facet_order = np.argsort(self._facet_body, kind="stable")
        self._facet_first = np.searchsorted(self._facet_body[self._facet_order], indices)
        self._point_order = np.argsort(self._point_body, kind="stable")
        self._point_first = np.searchsorted(self._point_body[self._point_order], indices)
        self._candidates: Candidates | None = None
        self.rebuilds = 0
        """How many times the broad-phase candidates were found (not reused)."""

    def __call__(
        self,
        coordinates: npt.NDArray[np.float64],
        bonded: Mapping[tuple[int, int], bool] | None = None,
    ) -> ContactPairs:
        """Search the contact pairs at the geometry node ``coordinates``.

        Args:
            coordinates: (N, 2) or (N, 3) geometry node coordinates (the mesh's current
                ones: a body inside another is located in the mesh's cells).
            bonded: Pair key -> still bonded (a mapping, e.g. the analysis state's
                :class:`~dda_fenicsx.contact.pair_table.PairTable`); missing keys are bonded.

        Returns:
            The pairs, with joint properties and tributary lengths.

        Raises:
            ValueError: If two bodies overlap beyond the tolerance, or a boundary point of
                one lies inside another far from its boundary (e.g. a body inside another).
        """
        topology = self.topology
        search_distance, num_bodies = self.search_distance, len(self.bodies)
        geometry = BoundaryGeometry.build(topology, np.asarray(coordinates)[:, :2])
        point_xy, length = geometry.point_coordinates, geometry.facet_length
        facet_body, point_body = self._facet_body, self._point_body
        if kernels.enabled():
            half, shortest, lower, upper, midpoint = kernels.body_extents(
                length,
                self._facet_order,
                self._facet_first,
                point_xy,
                self._point_order,
                self._point_first,
                geometry.facet_start,
                geometry.facet_end,
            )
        else:
            half = 0.5 * np.maximum.reduceat(length[self._facet_order], self._facet_first)
            shortest = np.minimum.reduceat(length[self._facet_order], self._facet_first)
            ordered = point_xy[self._point_order]
            lower = np.minimum.reduceat(ordered, self._point_first, axis=0)
            upper = np.maximum.reduceat(ordered, self._point_first, axis=0)
            midpoint = 0.5 * (geometry.facet_start + geometry.facet_end)
        candidates = self._broad_phase(geometry, midpoint, lower, upper, half, shortest)

        # exact radii: point to facet midpoint (the narrow phase, and the near points)
        point, facet = candidates.point_facet
        if kernels.enabled():
            reach = search_distance + half[facet_body]
            within, near = kernels.within_reach(point, facet, point_xy, midpoint, reach)
            point, facet, body, other, pair_code, near_code, near_point, near_other, pairs_code = (
                kernels.near_pairs(point, facet, within, near, point_body, facet_body, num_bodies)
            )
        else:
            offset = point_xy[point] - midpoint[facet]
            squared = offset[:, 0] ** 2 + offset[:, 1] ** 2
            reach = search_distance + half[facet_body[facet]]
            within = squared <= (reach + 1e-12) ** 2
            near = squared < reach**2
            point, facet, near = point[within], facet[within], near[within]
            body, other = point_body[point], facet_body[facet]
            near_code = point[near] * num_bodies + other[near]  # sorted: rows by point, body
            if len(near_code):
                near_code = near_code[np.concatenate([[True], near_code[1:] != near_code[:-1]])]
            near_point, near_other = near_code // num_bodies, near_code % num_bodies
            # the body pairs in contact, by (lower, higher) body index, and their point body
            low, high = np.minimum(body, other), np.maximum(body, other)
            pair_code = low * num_bodies + high
            near_low = np.minimum(point_body[near_point], near_other)
            near_high = np.maximum(point_body[near_point], near_other)
            pairs_code = np.unique(near_low * num_bodies + near_high)
        if len(pairs_code) == 0:
            return self._finish(geometry, candidates, lower, upper, near_code, [], bonded)
        point_giver = self._point_bodies(geometry, pairs_code, near_point, near_other)
        if kernels.enabled():
            corners = geometry.convex_corner
            point, facet, other, group = kernels.chosen_rows(
                pairs_code, pair_code, body, point_giver, corners, point, facet, other
            )
        else:
            pair = np.minimum(np.searchsorted(pairs_code, pair_code), len(pairs_code) - 1)
            active = pairs_code[pair] == pair_code
            main = active & (body == point_giver[pair])
            corner = active & ~main & geometry.convex_corner[point]
            chosen = np.flatnonzero(main | corner)
            point, facet, other = point[chosen], facet[chosen], other[chosen]
            # the groups (one point against one other body), in the rows' order
            change = np.ones(len(point), dtype=bool)
            change[1:] = (point[1:] != point[:-1]) | (other[1:] != other[:-1])
            group = np.cumsum(change) - 1
        node_normal, node_smooth = averaged_normals(
            geometry.facet_normal, self._outgoing, self._incoming
        )
        found, _ = closest_facing_segments(
            geometry,
            point,
            facet,
            group,
            half[other],
            search_distance,
            lambda node: (node_normal[node], node_smooth[node]),
            lambda node, points: facing_sides(
                geometry.facet_normal,
                np.column_stack([self._outgoing[node], self._incoming[node]]),
                topology.point_facets[points],
            ),
            nodes=(node_normal, node_smooth, self._outgoing, self._incoming),
        )
        # the reference's order: by body pair, the point body's pairs, then corners, by point
        if kernels.enabled():
            found_pair, is_corner, key = kernels.pair_order(
                found.point,
                found.segment_facet,
                point_body,
                facet_body,
                pairs_code,
                point_giver,
                num_bodies,
            )
            order = np.argsort(key, kind="stable")
            found_pair, is_corner = found_pair[order], is_corner[order]
        else:
            found_body = point_body[found.point]
            found_other = facet_body[found.segment_facet]
            found_low = np.minimum(found_body, found_other)
            found_high = np.maximum(found_body, found_other)
            found_pair = np.searchsorted(pairs_code, found_low * num_bodies + found_high)
            is_corner = found_body != point_giver[found_pair]
            order = np.lexsort((found.point, is_corner, found_pair))
            found_pair, is_corner = found_pair[order], is_corner[order]
        if is_corner.any():
            ordered_point = found.point[order]
            coincide = self._coincides(
                geometry, candidates, ordered_point, found_pair, is_corner, shortest
            )
            keep = np.flatnonzero(~is_corner | ~coincide)
            order, found_pair, is_corner = order[keep], found_pair[keep], is_corner[keep]
        found = found.select(order)
        found.tributary = np.zeros(len(found))
        # corner pairs only prevent penetration: their tributary length stays 0
        regular = np.flatnonzero(~is_corner)
        found.tributary[regular] = self._tributary(
            geometry,
            candidates,
            midpoint,
            half,
            found.point[regular].astype(np.int64),
            found_pair[regular],
            found.segment_facet[regular].astype(np.int64),
        )

        found_parts = [found] if len(found) else []
        return self._finish(geometry, candidates, lower, upper, near_code, found_parts, bonded)

    def _finish(
        self,
        geometry: BoundaryGeometry,
        candidates: Candidates,
        lower: npt.NDArray[np.float64],
        upper: npt.NDArray[np.float64],
        near_code: npt.NDArray[np.int64],
        found: list[FoundPairs],
        bonded: Mapping[tuple[int, int], bool] | None,
    ) -> ContactPairs:
        """Check enclosures, attach the joint properties, check the penetrations."""
        self._check_enclosed(geometry, candidates, lower, upper, near_code)
        pairs = assemble_pairs(found, self.model, geometry, self.model.degree, bonded)
        tolerance = self.overlap_tolerance
        if tolerance is None:
            tolerance = 1e-3 * float(geometry.facet_length.min())
        check_penetration(pairs, self.model, tolerance)
        return pairs

    def _broad_phase(
        self,
        geometry: BoundaryGeometry,
        midpoint: npt.NDArray[np.float64],
        lower: npt.NDArray[np.float64],
        upper: npt.NDArray[np.float64],
        half: npt.NDArray[np.float64],
        shortest: npt.NDArray[np.float64],
    ) -> Candidates:
        """The candidates of this configuration: the kept ones if still valid, else new."""
        nodes = geometry.facet_start  # every boundary node starts one facet
        coincidence = 1e-6 * float(shortest.max())
        kept = self._candidates
        if kept is not None and kept.valid(nodes, half, coincidence):
            return kept
        self._candidates = Candidates.build(
            geometry.point_coordinates,
            self._point_body,
            midpoint,
            self._facet_body,
            lower,
            upper,
            half,
            self.search_distance,
            2.0 * coincidence,
            self.margin,
            nodes,
        )
        self.rebuilds += 1
        return self._candidates

    def _point_bodies(
        self,
        geometry: BoundaryGeometry,
        pairs_code: npt.NDArray[np.int64],
        near_point: npt.NDArray[np.int64],
        near_other: npt.NDArray[np.int64],
    ) -> npt.NDArray[np.int64]:
        """The body (index) giving the points of each body pair.

        The body with the finer boundary near the other (mean length of the facets of its
        points near the other body, 5 % apart) gives the points; at equal sizes, the body
        with fewer facets.
        """
        num_bodies = len(self.bodies)
        if kernels.enabled():
            return kernels.point_bodies(
                pairs_code,
                near_point,
                near_other,
                self._point_body,
                geometry.topology.point_facets,
                geometry.facet_length,
                self._facet_count,
                num_bodies,
            )
        low, high = pairs_code // num_bodies, pairs_code % num_bodies
        lengths = geometry.facet_length[geometry.topology.point_facets[near_point]].sum(axis=1)
        direction = self._point_body[near_point] * num_bodies + near_other
        directions, index = np.unique(direction, return_inverse=True)
        total = np.bincount(index, weights=lengths, minlength=len(directions))
        size_of = total / (2.0 * np.bincount(index, minlength=len(directions)))

        def local_size(code: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
            where = np.minimum(np.searchsorted(directions, code), max(len(directions) - 1, 0))
            present = directions[where] == code if len(directions) else np.zeros(0, bool)
            return np.where(present, size_of[where] if len(directions) else 0.0, np.inf)

        size_low = local_size(low * num_bodies + high)
        size_high = local_size(high * num_bodies + low)
        with np.errstate(invalid="ignore"):
            finer = np.abs(size_low - size_high) > 0.05 * np.minimum(size_low, size_high)
        low_gives = np.where(
            finer,
            size_low < size_high,
            self._facet_count[low] <= self._facet_count[high],
        )
        return np.where(low_gives, low, high)

    def _coincides(
        self,
        geometry: BoundaryGeometry,
        candidates: Candidates,
        found_point: npt.NDArray[np.integer],
        found_pair: npt.NDArray[np.int64],
        is_corner: npt.NDArray[np.bool_],
        shortest: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.bool_]:
        """Mask of the corner pairs whose corner coincides with a paired point of the pair.

        ``found_point`` is each found pair's point. Coinciding: within 1e-6 of the corner
        body's smallest facet length.
        """
        num_pairs = int(found_pair.max()) + 1
        regular = np.sort(found_point[~is_corner] * num_pairs + found_pair[~is_corner])
        corner, other = candidates.point_point
        if len(regular) == 0 or len(corner) == 0:
            return np.zeros(len(found_point), dtype=bool)
        # each coincidence candidate, once per body pair where its first point is a corner
        order = np.argsort(found_point[is_corner], kind="stable")
        corner_point, corner_pair = found_point[is_corner][order], found_pair[is_corner][order]
        if kernels.enabled():  # the sorts above are numpy's (fast on sorted runs)
            result = np.zeros(len(found_point), dtype=bool)
            result[np.flatnonzero(is_corner)[order]] = kernels.coincident_corners(
                regular.astype(np.int64, copy=False),
                corner_point.astype(np.int64, copy=False),
                corner_pair.astype(np.int64, copy=False),
                corner,
                other,
                geometry.point_coordinates,
                1e-6 * shortest[self._point_body],
                num_pairs,
            )
            return result
        corner_code = found_point[is_corner] * num_pairs + found_pair[is_corner]
        left = np.searchsorted(corner_point, corner, side="left")
        counts = np.searchsorted(corner_point, corner, side="right") - left
        row = np.repeat(np.arange(len(corner)), counts)
        entry = concatenated_ranges(left, counts)
        row_pair = corner_pair[entry]
        paired = _contains(regular, other[row] * num_pairs + row_pair)
        offset = geometry.point_coordinates[corner[row]] - geometry.point_coordinates[other[row]]
        distance = np.sqrt(offset[:, 0] ** 2 + offset[:, 1] ** 2)
        threshold = 1e-6 * shortest[self._point_body[corner[row]]]
        hit = paired & (distance <= threshold)
        coincide_code = np.unique(corner[row][hit] * num_pairs + row_pair[hit])
        result = np.zeros(len(found_point), dtype=bool)
        result[np.flatnonzero(is_corner)] = _contains(coincide_code, corner_code)
        return result

    def _tributary(
        self,
        geometry: BoundaryGeometry,
        candidates: Candidates,
        midpoint: npt.NDArray[np.float64],
        half: npt.NDArray[np.float64],
        point: npt.NDArray[np.int64],
        pair: npt.NDArray[np.int64],
        segment_facet: npt.NDArray[np.int64],
    ) -> npt.NDArray[np.float64]:
        """The tributary lengths of the regular pairs (:func:`grouped_tributary_lengths`)."""
        first, second = candidates.facet_facet
        coverage = CoverageCandidates(
            code=candidates.facet_facet_code,
            facet=first,
            segment=second,
            midpoint=midpoint,
            reach=self.search_distance + 2.0 * half[self._facet_body],
        )
        return grouped_tributary_lengths(
            point,
            self._facet_body[segment_facet],
            pair,
            coverage,
            self._facet_body,
            geometry,
            self._point_of_node,
            self.model.degree,
        )

    def _check_enclosed(
        self,
        geometry: BoundaryGeometry,
        candidates: Candidates,
        lower: npt.NDArray[np.float64],
        upper: npt.NDArray[np.float64],
        near_code: npt.NDArray[np.int64],
    ) -> None:
        """Check the points inside another body's box and not near it (a body inside another)."""
        point, body = candidates.point_box
        num_bodies = len(self.bodies)
        if kernels.enabled():
            point, body = kernels.outside_boxes(
                point, body, geometry.point_coordinates, lower, upper, near_code, num_bodies
            )
        else:
            xy = geometry.point_coordinates[point]
            inside = np.all((xy >= lower[body]) & (xy <= upper[body]), axis=1)
            point, body = point[inside], body[inside]
            code = point * num_bodies + body
            if len(near_code):
                where = np.minimum(np.searchsorted(near_code, code), len(near_code) - 1)
                far = near_code[where] != code
                point, body = point[far], body[far]
        if len(point) == 0:
            return
        # in the reference's order: by body pair, the lower body's points first, by point
        own = self._point_body[point]
        order = np.lexsort((point, own > body, np.maximum(own, body), np.minimum(own, body)))
        _check_enclosed(
            self.model, geometry, point[order], self.bodies[body[order]], self.search_distance
        )


def _contains(
    sorted_codes: npt.NDArray[np.int64], codes: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """Mask of ``codes`` present in the sorted array ``sorted_codes``."""
    if len(sorted_codes) == 0:
        return np.zeros(len(codes), dtype=bool)
    where = np.minimum(np.searchsorted(sorted_codes, codes), len(sorted_codes) - 1)
    return sorted_codes[where] == codes
