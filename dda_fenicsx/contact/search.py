"""Geometric search of the point-segment contact pairs of an increment, and overlap checks.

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

from dda_fenicsx.contact.boundary import _FACING, BoundaryGeometry
from dda_fenicsx.contact.pairs import ContactPairs, FoundPairs, assemble_pairs
from dda_fenicsx.contact.topology import BoundaryTopology
from dda_fenicsx.contact.tributary import tributary_lengths
from dda_fenicsx.model import Model


def search_pairs(
    model: Model,
    topology: BoundaryTopology,
    search_distance: float,
    *,
    overlap_tolerance: float | None = None,
    bonded: dict[tuple[int, int], bool] | None = None,
) -> ContactPairs:
    """Search the contact pairs of an increment in the current configuration.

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
        _check_enclosed(model, geometry, far_inside_box, search_distance)
    pairs = assemble_pairs(found_pairs, model, geometry, degree, bonded)
    deepest = np.argmin(pairs.gap) if len(pairs) else None
    if deepest is not None and pairs.gap[deepest] < -overlap_tolerance:
        where = tuple(float(v) for v in np.round(pairs.position[deepest], 6))
        raise ValueError(
            f"bodies {model.body_name(int(pairs.point_body[deepest]))!r} and "
            f"{model.body_name(int(pairs.segment_body[deepest]))!r} overlap by "
            f"{-pairs.gap[deepest]:.3g} at {where} "
            f"(tolerance {overlap_tolerance:.3g}); move them apart so they touch at most"
        )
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


def _project(
    points: npt.NDArray[np.float64], a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Parameter xi of the orthogonal projection of points on lines (a, b), and distance."""
    e = b - a
    xi = np.sum((points - a) * e, axis=1) / np.sum(e * e, axis=1)
    closest = a + np.clip(xi, 0.0, 1.0)[:, None] * e
    return xi, np.linalg.norm(points - closest, axis=1)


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
        The pairs (tributary lengths 0).
    """
    if len(points) == 0 or len(segment_facets) == 0:
        return FoundPairs.empty()
    topology = geometry.topology
    start, end = geometry.facet_start, geometry.facet_end
    facet_normal, point_xy = geometry.facet_normal, geometry.point_coordinates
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
    xy = point_xy[points[p_index]]
    xi, distance = _project(xy, start[f_index], end[f_index])
    n = facet_normal[f_index]
    gap = np.sum(
        (xy - (start[f_index] + xi[:, None] * (end[f_index] - start[f_index]))) * n, axis=1
    )
    facing = np.sum(geometry.point_normal[points[p_index]] * n, axis=1) < _FACING
    tolerance = 1e-9
    # beyond a segment end the point belongs to that end node if the boundary is smooth
    # there (outside a convex corner, it is beside the other body, not on it)
    _, start_smooth = geometry.node_normals(topology.facet_nodes[f_index, 0])
    _, end_smooth = geometry.node_normals(topology.facet_nodes[f_index, 1])
    inside = (xi >= -tolerance) & (xi <= 1 + tolerance)
    inside |= start_smooth & (xi < 0) & (xi > -0.5)
    inside |= end_smooth & (xi > 1) & (xi < 1.5)
    valid = facing & inside & (gap <= search_distance)
    # penetration deeper than a facet half-length is the far side of a thin body, not contact
    valid &= gap >= -search_distance - half
    # a point behind a segment is inside the body only if it is behind the body's closest
    # segment too: else the segment is the far side of a body thinner than the search distance
    order = np.lexsort((distance, p_index))
    first = np.ones(len(order), dtype=bool)
    first[1:] = p_index[order][1:] != p_index[order][:-1]
    closest_gap = np.zeros(len(points))
    closest_gap[p_index[order[first]]] = gap[order[first]]
    behind = -1e-9 * max(half, 1e-300)
    valid &= ~((gap < behind) & (closest_gap[p_index] >= behind))
    if not valid.any():
        return FoundPairs.empty()
    p_index, f_index, xi, gap, distance = (
        p_index[valid],
        f_index[valid],
        np.clip(xi[valid], 0, 1),
        gap[valid],
        distance[valid],
    )
    # the closest candidate per point
    order = np.lexsort((distance, p_index))
    first = np.ones(len(order), dtype=bool)
    first[1:] = p_index[order][1:] != p_index[order][:-1]
    chosen = order[first]
    normal = facet_normal[f_index[chosen]].copy()
    gap = gap[chosen]
    at_end = (xi[chosen] <= tolerance) | (xi[chosen] >= 1 - tolerance)
    if at_end.any():
        # on a segment end node: the normal of the smoother side decides (the segment
        # body's averaged normal if its node is smooth, else the point's own surface)
        facet_index = f_index[chosen][at_end]
        node = topology.facet_nodes[facet_index, np.where(xi[chosen][at_end] <= 0.5, 0, 1)]
        this = points[p_index[chosen][at_end]]
        node_normal, node_smooth = geometry.node_normals(node)
        point_smooth = ~geometry.convex_corner[this]
        # two corners that meet along aligned sides (blocks flush with each other): the
        # normal of the segment's side that faces one of the point's sides
        aligned, aligned_normal = geometry.facing_side(node, this)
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
        node_xy = np.where(
            (xi[chosen][at_end] <= 0.5)[:, None], start[facet_index], end[facet_index]
        )
        gap[at_end] = np.sum((point_xy[this] - node_xy) * replace, axis=1)
    return FoundPairs(
        point=points[p_index[chosen]],
        segment_facet=f_index[chosen],
        xi=xi[chosen],
        gap=gap,
        normal=normal,
        tributary=np.zeros(len(chosen)),
    )


def _check_enclosed(
    model: Model,
    geometry: BoundaryGeometry,
    candidates: list[tuple[npt.NDArray[np.integer], int]],
    search_distance: float,
) -> None:
    """Raise ValueError if a boundary point lies inside another body, far from its boundary.

    The contact pairs measure penetration only near the other body's boundary: a body
    placed entirely inside another (no boundary nearby) has no pairs. The candidates are
    boundary points inside the other body's bounding box and farther than the search
    reach from its boundary; each is located in the other body's triangles (the body's
    exact region, holes and concave sides included) with DOLFINx's bounding-box tree.

    Args:
        model: The model (its mesh holds the current coordinates).
        geometry: The boundary in the current configuration.
        candidates: (boundary points, the body tag they may lie inside) per body pair.
        search_distance: The search distance, for the message.

    Raises:
        ValueError: Naming the two bodies, if a candidate point lies inside the other body.
    """
    from dolfinx import geometry as dgeometry

    topology, point_xy = geometry.topology, geometry.point_coordinates
    points = np.concatenate([p for p, _ in candidates])
    other = np.concatenate([np.full(len(p), tag, dtype=np.int64) for p, tag in candidates])
    msh = model.mesh
    tdim = msh.topology.dim
    cell_body = np.zeros(msh.topology.index_map(tdim).size_local, dtype=np.int64)
    cell_body[model.cell_tags.indices] = model.cell_tags.values
    cells = np.flatnonzero(np.isin(cell_body, np.unique(other))).astype(np.int32)
    tree = dgeometry.bb_tree(msh, tdim, entities=cells)

    def inside(
        chosen: npt.NDArray[np.integer], body: npt.NDArray[np.int64]
    ) -> npt.NDArray[np.bool_]:
        """Mask of the boundary points ``chosen`` that lie in a triangle of ``body``."""
        xyz = np.zeros((len(chosen), 3))
        xyz[:, :2] = point_xy[chosen]
        colliding = dgeometry.compute_colliding_cells(
            msh, dgeometry.compute_collisions_points(tree, xyz), xyz
        )
        owner = np.repeat(np.arange(len(chosen)), np.diff(colliding.offsets))
        hit = cell_body[colliding.array] == body[owner]
        return np.bincount(owner[hit], minlength=len(chosen)) > 0

    found = inside(points, other)
    if not found.any():
        return
    first = int(np.flatnonzero(found)[0])
    body, enclosing = int(topology.point_body[points[first]]), int(other[first])
    name, enclosing_name = model.body_name(body), model.body_name(enclosing)
    own = np.flatnonzero(topology.point_body == body)
    where = tuple(float(v) for v in np.round(point_xy[points[first]], 6))
    extent = (
        f"{name!r} lies entirely inside {enclosing_name!r}"
        if inside(own, np.full(len(own), enclosing)).all()
        else f"a boundary point of {name!r} lies inside {enclosing_name!r}"
    )
    raise ValueError(
        f"bodies {name!r} and {enclosing_name!r} overlap: {extent} (e.g. at {where}, farther "
        f"than the search distance {search_distance:.3g} from the boundary of "
        f"{enclosing_name!r}); move {name!r} out of {enclosing_name!r} so they touch at most "
        "(bodies may not overlap)"
    )
