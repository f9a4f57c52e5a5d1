"""The reference contact search: the point-segment pairs found one body pair at a time.

This is the search of :func:`dda_fenicsx.contact.search_pairs` written as a loop over the
candidate body pairs (a k-d tree per body, the pairs of each body pair found in turn). It is
kept as the plain reference that the vectorized search
(:class:`~dda_fenicsx.contact.search.ContactSearch`) is tested against; both return the
same pairs in the same order.

Pairs are searched once per increment (docs/method.md, section 4), between boundary facets
of different bodies within a search distance, in the configuration at the start of the
increment; pairs that are open but within that distance enter the increment so they may
close during it. Bodies may touch but not overlap: a penetration beyond a tolerance, or a
boundary point inside another body far from its boundary, is reported as invalid input.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from dda_fenicsx.contact.boundary import BoundaryGeometry
from dda_fenicsx.contact.narrow_phase import closest_facing_segments
from dda_fenicsx.contact.overlap import _check_enclosed, check_penetration
from dda_fenicsx.contact.pairs import ContactPairs, FoundPairs, assemble_pairs
from dda_fenicsx.contact.topology import BoundaryTopology
from dda_fenicsx.contact.tributary import tributary_lengths
from dda_fenicsx.model import Model


def search_pairs_reference(
    model: Model,
    topology: BoundaryTopology,
    search_distance: float,
    *,
    overlap_tolerance: float | None = None,
    bonded: Mapping[tuple[int, int], bool] | None = None,
) -> ContactPairs:
    """Search the contact pairs of an increment, one candidate body pair at a time.

    For every pair of bodies whose boundaries come within ``search_distance``,
    the body with the finer boundary mesh there (or, for equal meshes, the
    smaller body) gives its boundary points; each is paired with the closest
    facing segment of the other body whose orthogonal projection contains it.
    Convex corners of the other body are paired with the first body's facets,
    unless a point already sits on them: this keeps corners from entering the
    other body with non-matching meshes.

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
    geometry = BoundaryGeometry.build(topology, model.mesh.geometry.x[:, :2])
    degree = model.degree
    point_xy = geometry.point_coordinates
    facet_length = geometry.facet_length
    midpoint = 0.5 * (geometry.facet_start + geometry.facet_end)
    if overlap_tolerance is None:
        overlap_tolerance = 1e-3 * float(facet_length.min())
    bodies = sorted({int(t) for t in topology.facet_body})
    facets_of = {tag: np.flatnonzero(topology.facet_body == tag) for tag in bodies}
    points_of = {tag: np.flatnonzero(topology.point_body == tag) for tag in bodies}
    trees = {tag: cKDTree(midpoint[f]) for tag, f in facets_of.items()}
    reach = {
        tag: search_distance + 0.5 * float(facet_length[f].max()) for tag, f in facets_of.items()
    }

    # bodies whose boundary boxes, grown by the search reach, overlap (the candidates)
    lower = np.array([point_xy[points_of[tag]].min(axis=0) for tag in bodies])
    upper = np.array([point_xy[points_of[tag]].max(axis=0) for tag in bodies])
    grown = np.array([reach[tag] for tag in bodies])
    grown = np.maximum(grown[:, None], grown[None, :])[:, :, None]
    overlap = np.all(
        (lower[:, None, :] - grown <= upper[None, :, :])
        & (lower[None, :, :] - grown <= upper[:, None, :]),
        axis=2,
    )
    found_pairs: list[FoundPairs] = []
    # boundary points far from the other body's boundary but inside its box: the pairs
    # cannot see them, so they are tested for lying inside it (a body inside another)
    far_inside_box: list[tuple[npt.NDArray[np.integer], int]] = []
    for index_a, index_b in zip(*np.nonzero(np.triu(overlap, k=1)), strict=True):
        body_a, body_b = bodies[index_a], bodies[index_b]
        near_a = _near(trees[body_b], point_xy[points_of[body_a]], reach[body_b])
        near_b = _near(trees[body_a], point_xy[points_of[body_b]], reach[body_a])
        for points, other in (
            (points_of[body_a][~near_a], index_b),
            (points_of[body_b][~near_b], index_a),
        ):
            inside_box = np.all(
                (point_xy[points] >= lower[other]) & (point_xy[points] <= upper[other]), axis=1
            )
            if inside_box.any():
                far_inside_box.append((points[inside_box], bodies[other]))
        if not (near_a.any() or near_b.any()):
            continue
        point_body, segment_body = _choose_point_body(
            (body_a, body_b), (near_a, near_b), points_of, facets_of, geometry
        )
        found = _pairs_from_points(
            points_of[point_body], facets_of[segment_body], geometry, search_distance
        )
        corners = points_of[segment_body][geometry.convex_corner[points_of[segment_body]]]
        corner_found = _pairs_from_points(corners, facets_of[point_body], geometry, search_distance)
        # drop corners that coincide with a point of the other body already paired
        if len(corner_found) and found.point.size:
            tree = cKDTree(point_xy[found.point])
            distance, _ = tree.query(point_xy[corner_found.point])
            keep = distance > 1e-6 * float(facet_length[facets_of[segment_body]].min())
            corner_found = corner_found.select(keep)
        # corner pairs only prevent penetration: their tributary length stays 0
        found.tributary = tributary_lengths(
            found.point, facets_of[segment_body], geometry, search_distance, degree
        )
        for part in (found, corner_found):
            if len(part):
                found_pairs.append(part)

    if far_inside_box:
        points = np.concatenate([p for p, _ in far_inside_box])
        other = np.concatenate([np.full(len(p), tag, dtype=np.int64) for p, tag in far_inside_box])
        _check_enclosed(model, geometry, points, other, search_distance)
    pairs = assemble_pairs(found_pairs, model, geometry, degree, bonded)
    check_penetration(pairs, model, overlap_tolerance)
    return pairs


def _near(tree: cKDTree, points: npt.NDArray[np.float64], radius: float) -> npt.NDArray[np.bool_]:
    """Mask of points with a facet midpoint of ``tree`` within ``radius``."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    distance, _ = tree.query(points, distance_upper_bound=radius)
    return np.isfinite(distance)


def _choose_point_body(
    bodies: tuple[int, int],
    near: tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]],
    points_of: Mapping[int, npt.NDArray[np.integer]],
    facets_of: Mapping[int, npt.NDArray[np.integer]],
    geometry: BoundaryGeometry,
) -> tuple[int, int]:
    """Return (point body, segment body): the finer boundary near the other gives points.

    Args:
        bodies: The two body tags.
        near: Per body, the mask of its boundary points near the other body.
        points_of: Body tag -> its boundary points.
        facets_of: Body tag -> its boundary facets.
        geometry: The boundary in the current configuration.
    """

    def local_size(body: int, near: npt.NDArray[np.bool_]) -> float:
        facets = geometry.topology.point_facets[points_of[body][near]].ravel()
        return float(np.mean(geometry.facet_length[facets])) if len(facets) else math.inf

    (body_a, body_b), (near_a, near_b) = bodies, near
    size_a, size_b = local_size(body_a, near_a), local_size(body_b, near_b)
    if abs(size_a - size_b) > 0.05 * min(size_a, size_b):
        return (body_a, body_b) if size_a < size_b else (body_b, body_a)
    count_a, count_b = len(facets_of[body_a]), len(facets_of[body_b])
    return (body_a, body_b) if count_a <= count_b else (body_b, body_a)


def _pairs_from_points(
    points: npt.NDArray[np.integer],
    segment_facets: npt.NDArray[np.integer],
    geometry: BoundaryGeometry,
    search_distance: float,
) -> FoundPairs:
    """Pair each point with its closest facing segment whose projection contains it.

    Args:
        points: Boundary points of one body.
        segment_facets: Boundary facets of the other body (the candidate segments).
        geometry: The boundary in the current configuration.
        search_distance: Largest normal gap of a pair.

    Returns:
        The pairs (tributary lengths 0), by point.
    """
    if len(points) == 0 or len(segment_facets) == 0:
        return FoundPairs.empty()
    start, end = geometry.facet_start, geometry.facet_end
    point_xy = geometry.point_coordinates
    tree = cKDTree(0.5 * (start[segment_facets] + end[segment_facets]))
    half = 0.5 * float(np.max(np.linalg.norm(end[segment_facets] - start[segment_facets], axis=1)))
    candidates = tree.query_ball_point(point_xy[points], search_distance + half + 1e-12)
    counts = np.array([len(c) for c in candidates])
    if counts.sum() == 0:
        return FoundPairs.empty()
    p_index = np.repeat(np.arange(len(points)), counts)
    f_index = segment_facets[
        np.concatenate([np.asarray(c, dtype=np.int64) for c in candidates if c])
    ]
    found, _ = closest_facing_segments(
        geometry,
        points[p_index],
        f_index,
        p_index,
        np.full(len(p_index), half),
        search_distance,
        geometry.node_normals,
        geometry.facing_side,
    )
    return found
