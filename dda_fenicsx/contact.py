"""Contact pairs and contact force elements (METHOD.md section 4, paper eq. 11-16).

A contact pair joins a *point* of one body (a boundary node, or a convex
corner) to a *segment* (a boundary facet) of another body, in the
configuration at the start of the increment. With n the unit outward normal
of the segment's body i (pointing towards the point's body j),
t = (-n_y, n_x) and L = [[n_x, n_y], [-n_y, n_x]], the relative displacement
of the pair in its local frame is

    Delta g = L (Delta u_j - Delta u_i),

normal part separation-positive, tangential part the slip of j relative to
i. The pair force R = (p, tau) has p compression-positive; it acts as
``-p n + tau t`` on body i and as its opposite on body j.

Per pair this module builds the contact force element operators:

* G (2 x dofs): Delta g = G Delta U, the kinematic operator;
* C_R = G^T J with J = diag(1, -1): the generalized nodal forces of R, the
  work conjugate of G (R . (J G dU) = (C_R R) . dU for every dU);
* H = [h1 h2 h3] (2 x 3): flow directions h1 = (tan psi, 1),
  h2 = (tan psi, -1), h3 = (1, 0) (eq. 16b);
* M^c (3 x 2) and K^fc (3): the interface strength lambda^c = K^fc - M^c R
  >= 0 with rows F1 = tau - p tan phi - c l, F2 = -tau - p tan phi - c l,
  F3 = -p - T l (eq. 16c-d), l the pair's tributary length.

Pairs are searched once per increment, between boundary facets of
different bodies within a search distance; pairs that are open but within
that distance enter the increment so they may close during it.
"""

from __future__ import annotations

import enum
import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse
from dolfinx import mesh as dmesh
from scipy.spatial import cKDTree

from dda_fenicsx import _compat
from dda_fenicsx.materials import Joint
from dda_fenicsx.model import Model

_CORNER_ANGLE = math.radians(30.0)
_FACING = -0.3  # n_point . n_segment below this: the two surfaces face each other


class PairState(enum.IntEnum):
    """State of a contact pair after an increment."""

    OPEN = 0
    STICK = 1
    SLIP = 2


@dataclass
class BoundaryTopology:
    """Boundary facets and points of all bodies, fixed for a mesh.

    Attributes:
        facet_nodes: (F, 2) geometry node indices of each exterior facet, ordered so the
            body lies to the left (outward normal = (t_y, -t_x)).
        facet_dofs: (F, k) displacement dof blocks along each facet (k = 2 for P1: the
            end nodes; k = 3 for P2: ends then midpoint).
        facet_body: (F,) body tag of each facet.
        facet_tag: (F,) facet tag value (0 if untagged).
        point_dof: (P,) dof block of each boundary point.
        point_facets: (P, 2) the facets a point lies on (a midpoint lies on one:
            both entries equal).
        point_position: (P,) position of the point on ``point_facets[:, 0]`` as the
            facet parameter xi in [0, 1] (0: first node, 1: second, 0.5: midpoint).
        point_body: (P,) body tag of each point.
        node_of_point: (P,) geometry node of a vertex point, -1 for a midpoint.
        dof_of_node: geometry node -> dof block (vertex dofs).
    """

    facet_nodes: np.ndarray
    facet_dofs: np.ndarray
    facet_body: np.ndarray
    facet_tag: np.ndarray
    point_dof: np.ndarray
    point_facets: np.ndarray
    point_position: np.ndarray
    point_body: np.ndarray
    node_of_point: np.ndarray
    dof_of_node: np.ndarray

    @classmethod
    def build(cls, model: Model) -> BoundaryTopology:
        """Extract the boundary of every body from the model's mesh and space."""
        msh = model.mesh
        if _compat.coordinate_degree(msh) != 1:
            raise ValueError(
                "contact needs straight-sided (degree-1 geometry) triangles; mesh with gmsh "
                "order 1 and use Model(..., degree=2) for quadratic displacements"
            )
        tdim = msh.topology.dim
        msh.topology.create_connectivity(tdim - 1, tdim)
        msh.topology.create_connectivity(tdim, tdim - 1)
        facets = dmesh.exterior_facet_indices(msh.topology)
        facet_to_cell = msh.topology.connectivity(tdim - 1, tdim)
        cell_to_facet = msh.topology.connectivity(tdim, tdim - 1).array.reshape(-1, 3)
        cells = np.array([facet_to_cell.links(f)[0] for f in facets], dtype=np.int32)
        geometry_dofmap = _compat.geometry_dofmap(msh)
        nodes = dmesh.entities_to_geometry(msh, tdim - 1, facets).reshape(-1, 2)
        x = msh.geometry.x[:, :2]
        # orient: the third node of the cell must lie to the left of (a -> b)
        third = np.array(
            [np.setdiff1d(geometry_dofmap[c], n)[0] for c, n in zip(cells, nodes, strict=True)]
        )
        a, b, c = x[nodes[:, 0]], x[nodes[:, 1]], x[third]
        cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (
            c[:, 0] - a[:, 0]
        )
        flip = cross < 0
        nodes[flip] = nodes[flip][:, ::-1]

        space = model.function_space
        dofmap = space.dofmap.list
        dof_of_node = np.full(x.shape[0], -1, dtype=np.int64)
        dof_of_node[geometry_dofmap[:, :3].ravel()] = dofmap[:, :3].ravel()
        facet_dofs = dof_of_node[nodes]
        if model.degree == 2:
            local = np.array(
                [
                    np.flatnonzero(cell_to_facet[c] == f)[0]
                    for c, f in zip(cells, facets, strict=True)
                ]
            )
            middle = dofmap[cells, 3 + local]
            facet_dofs = np.column_stack([facet_dofs, middle])

        cell_body = np.zeros(msh.topology.index_map(tdim).size_local, dtype=np.int64)
        cell_body[model.cell_tags.indices] = model.cell_tags.values
        facet_body = cell_body[cells]
        facet_tag = np.zeros(len(facets), dtype=np.int64)
        if model.facet_tags is not None:
            lookup = dict(zip(model.facet_tags.indices, model.facet_tags.values, strict=True))
            facet_tag = np.array([lookup.get(int(f), 0) for f in facets], dtype=np.int64)

        # vertex points: each boundary node with its two facets (incoming, outgoing)
        incoming = np.full(x.shape[0], -1, dtype=np.int64)
        outgoing = np.full(x.shape[0], -1, dtype=np.int64)
        incoming[nodes[:, 1]] = np.arange(len(facets))
        outgoing[nodes[:, 0]] = np.arange(len(facets))
        boundary_nodes = np.flatnonzero(outgoing >= 0)
        point_dof = dof_of_node[boundary_nodes]
        point_facets = np.column_stack([outgoing[boundary_nodes], incoming[boundary_nodes]])
        point_position = np.zeros(len(boundary_nodes))
        node_of_point = boundary_nodes
        if model.degree == 2:
            point_dof = np.concatenate([point_dof, facet_dofs[:, 2]])
            mids = np.arange(len(facets))
            point_facets = np.vstack([point_facets, np.column_stack([mids, mids])])
            point_position = np.concatenate([point_position, np.full(len(facets), 0.5)])
            node_of_point = np.concatenate([node_of_point, np.full(len(facets), -1)])
        point_body = facet_body[point_facets[:, 0]]
        return cls(
            facet_nodes=nodes,
            facet_dofs=facet_dofs,
            facet_body=facet_body,
            facet_tag=facet_tag,
            point_dof=point_dof,
            point_facets=point_facets,
            point_position=point_position,
            point_body=point_body,
            node_of_point=node_of_point,
            dof_of_node=dof_of_node,
        )


def facet_shape_functions(xi: np.ndarray, degree: int) -> np.ndarray:
    """Lagrange shape functions along a straight facet at parameters xi, shape (len(xi), k).

    Degree 1: (1 - xi, xi). Degree 2: end nodes then midpoint,
    ((1 - xi)(1 - 2 xi), xi (2 xi - 1), 4 xi (1 - xi)).
    """
    xi = np.asarray(xi, dtype=float)
    if degree == 1:
        return np.column_stack([1.0 - xi, xi])
    return np.column_stack([(1 - xi) * (1 - 2 * xi), xi * (2 * xi - 1), 4 * xi * (1 - xi)])


@dataclass
class ContactPairs:
    """The contact pairs of one increment (arrays of length P unless stated).

    Attributes:
        point_dof: Dof block of the pair's point (on body j).
        segment_facet: Index (into the boundary topology) of the pair's segment (body i).
        segment_dofs: (P, k) dof blocks of the segment.
        weights: (P, k) shape-function values of the segment at the pair's point.
        normal: (P, 2) unit outward normal n of the segment body.
        gap: Initial normal gap g0 (separation-positive).
        position: (P, 2) pair position (the point's coordinates).
        tributary: Contact length l the pair represents (0 for an anti-penetration
            corner pair).
        point_body, segment_body: Body tags of the point (j) and segment (i).
        friction, dilation: tan(phi), tan(psi).
        cohesion, tension: Peak c l and T l (forces).
        residual_cohesion, residual_tension: Residual c_r l and T_r l.
        normal_compliance, shear_compliance: 1 / (k l) of a finite-stiffness joint, 0 if rigid.
        key: (P, 2) identity of the pair across increments: (point dof, segment body).
    """

    point_dof: np.ndarray
    segment_facet: np.ndarray
    segment_dofs: np.ndarray
    weights: np.ndarray
    normal: np.ndarray
    gap: np.ndarray
    position: np.ndarray
    tributary: np.ndarray
    point_body: np.ndarray
    segment_body: np.ndarray
    friction: np.ndarray
    dilation: np.ndarray
    cohesion: np.ndarray
    tension: np.ndarray
    residual_cohesion: np.ndarray
    residual_tension: np.ndarray
    normal_compliance: np.ndarray
    shear_compliance: np.ndarray
    key: np.ndarray

    def __len__(self) -> int:
        return int(self.point_dof.shape[0])

    @property
    def tangent(self) -> np.ndarray:
        """(P, 2) unit tangents t = (-n_y, n_x)."""
        return np.column_stack([-self.normal[:, 1], self.normal[:, 0]])


def _point_normals(topology: BoundaryTopology, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals of the facets, and the averaged normal at each point."""
    a, b = x[topology.facet_nodes[:, 0]], x[topology.facet_nodes[:, 1]]
    tangent = b - a
    length = np.linalg.norm(tangent, axis=1)
    facet_normal = np.column_stack([tangent[:, 1], -tangent[:, 0]]) / length[:, None]
    averaged = facet_normal[topology.point_facets].sum(axis=1)
    averaged /= np.linalg.norm(averaged, axis=1)[:, None]
    return facet_normal, averaged


def _corner_points(topology: BoundaryTopology, facet_normal: np.ndarray) -> np.ndarray:
    """Boolean mask of points at convex corners (normals turning by more than 30 degrees)."""
    n_out = facet_normal[topology.point_facets[:, 0]]
    n_in = facet_normal[topology.point_facets[:, 1]]
    turn = np.arccos(np.clip(np.sum(n_out * n_in, axis=1), -1.0, 1.0))
    # convex if the outgoing facet turns left (counter-clockwise boundary)
    cross = n_in[:, 0] * n_out[:, 1] - n_in[:, 1] * n_out[:, 0]
    return (turn > _CORNER_ANGLE) & (cross > 0)


def _project(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameter xi of the orthogonal projection of points on lines (a, b), and distance."""
    e = b - a
    xi = np.sum((points - a) * e, axis=1) / np.sum(e * e, axis=1)
    closest = a + np.clip(xi, 0.0, 1.0)[:, None] * e
    return xi, np.linalg.norm(points - closest, axis=1)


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
    facing facet of the other body whose orthogonal projection contains it.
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
    x = model.mesh.geometry.x[:, :2]
    degree = model.degree
    facet_normal, point_normal = _point_normals(topology, x)
    a_all, b_all = x[topology.facet_nodes[:, 0]], x[topology.facet_nodes[:, 1]]
    facet_length = np.linalg.norm(b_all - a_all, axis=1)
    if overlap_tolerance is None:
        overlap_tolerance = 1e-3 * float(facet_length.min())
    ends = topology.point_facets[:, 0]
    point_xy = a_all[ends] + topology.point_position[:, None] * (b_all[ends] - a_all[ends])
    corner = _corner_points(topology, facet_normal)
    bodies = sorted({int(t) for t in topology.facet_body})
    facets_of = {tag: np.flatnonzero(topology.facet_body == tag) for tag in bodies}
    points_of = {tag: np.flatnonzero(topology.point_body == tag) for tag in bodies}
    trees = {tag: cKDTree(0.5 * (a_all[f] + b_all[f])) for tag, f in facets_of.items()}
    reach = {
        tag: search_distance + 0.5 * float(facet_length[f].max()) for tag, f in facets_of.items()
    }

    def pair_points(points: np.ndarray, facets: np.ndarray) -> dict[str, np.ndarray]:
        return _pairs_from_points(
            points,
            facets,
            point_xy,
            point_normal,
            facet_normal,
            a_all,
            b_all,
            search_distance,
            topology,
        )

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
    rows: list[dict[str, np.ndarray]] = []
    # boundary points far from the other body's boundary but inside its box: the pairs
    # cannot see them, so they are tested for lying inside it (a body inside another)
    far_inside_box: list[tuple[np.ndarray, int]] = []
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
        slave, master = _choose_point_body(
            body_a,
            body_b,
            near_a,
            near_b,
            points_of,
            facets_of,
            facet_length,
            topology,
        )
        found = pair_points(points_of[slave], facets_of[master])
        corners = points_of[master][corner[points_of[master]]]
        corner_found = pair_points(corners, facets_of[slave])
        # drop corners that coincide with a point of the other body already paired
        if len(corner_found["point"]) and found["point"].size:
            tree = cKDTree(point_xy[found["point"]])
            distance, _ = tree.query(point_xy[corner_found["point"]])
            keep = distance > 1e-6 * float(facet_length[facets_of[master]].min())
            corner_found = {k: v[keep] for k, v in corner_found.items()}
        found["tributary"] = _tributary(
            found,
            facets_of[master],
            point_xy,
            a_all,
            b_all,
            facet_normal,
            search_distance,
            topology,
            degree,
        )
        corner_found["tributary"] = np.zeros(len(corner_found["point"]))
        for part in (found, corner_found):
            if len(part["point"]):
                rows.append(part)

    if far_inside_box:
        _check_enclosed(model, topology, point_xy, far_inside_box, search_distance)
    pairs = _assemble_pairs(rows, model, topology, point_xy, a_all, b_all, degree, bonded)
    deepest = np.argmin(pairs.gap) if len(pairs) else None
    if deepest is not None and pairs.gap[deepest] < -overlap_tolerance:
        raise ValueError(
            f"bodies {model.body_name(int(pairs.point_body[deepest]))!r} and "
            f"{model.body_name(int(pairs.segment_body[deepest]))!r} overlap by "
            f"{-pairs.gap[deepest]:.3g} at {tuple(np.round(pairs.position[deepest], 6))} "
            f"(tolerance {overlap_tolerance:.3g}); move them apart so they touch at most"
        )
    return pairs


def _check_enclosed(
    model: Model,
    topology: BoundaryTopology,
    point_xy: np.ndarray,
    candidates: list[tuple[np.ndarray, int]],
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
        topology: The model's boundary topology.
        point_xy: (P, 2) coordinates of the boundary points.
        candidates: (boundary points, the body tag they may lie inside) per body pair.
        search_distance: The search distance, for the message.

    Raises:
        ValueError: Naming the two bodies, if a candidate point lies inside the other body.
    """
    from dolfinx import geometry

    points = np.concatenate([p for p, _ in candidates])
    other = np.concatenate([np.full(len(p), tag, dtype=np.int64) for p, tag in candidates])
    msh = model.mesh
    tdim = msh.topology.dim
    cell_body = np.zeros(msh.topology.index_map(tdim).size_local, dtype=np.int64)
    cell_body[model.cell_tags.indices] = model.cell_tags.values
    cells = np.flatnonzero(np.isin(cell_body, np.unique(other))).astype(np.int32)
    tree = geometry.bb_tree(msh, tdim, entities=cells)

    def inside(chosen: np.ndarray, body: np.ndarray) -> np.ndarray:
        """Mask of the boundary points ``chosen`` that lie in a triangle of ``body``."""
        xyz = np.zeros((len(chosen), 3))
        xyz[:, :2] = point_xy[chosen]
        colliding = geometry.compute_colliding_cells(
            msh, geometry.compute_collisions_points(tree, xyz), xyz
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


def _near(tree: cKDTree, points: np.ndarray, radius: float) -> np.ndarray:
    """Mask of points with a facet midpoint of ``tree`` within ``radius``."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    distance, _ = tree.query(points, distance_upper_bound=radius)
    return np.isfinite(distance)


def _choose_point_body(
    body_a, body_b, near_a, near_b, points_of, facets_of, facet_length, topology
) -> tuple[int, int]:
    """Return (point body, segment body): the finer boundary near the other gives points."""

    def local_size(body: int, near: np.ndarray) -> float:
        facets = topology.point_facets[points_of[body][near]].ravel()
        return float(np.mean(facet_length[facets])) if len(facets) else math.inf

    size_a, size_b = local_size(body_a, near_a), local_size(body_b, near_b)
    if abs(size_a - size_b) > 0.05 * min(size_a, size_b):
        return (body_a, body_b) if size_a < size_b else (body_b, body_a)
    count_a, count_b = len(facets_of[body_a]), len(facets_of[body_b])
    return (body_a, body_b) if count_a <= count_b else (body_b, body_a)


def _pairs_from_points(
    points, facets, point_xy, point_normal, facet_normal, a_all, b_all, search_distance, topology
) -> dict[str, np.ndarray]:
    """Pair each point with its closest facing facet whose projection contains it."""
    empty = {
        "point": np.zeros(0, dtype=np.int64),
        "facet": np.zeros(0, dtype=np.int64),
        "xi": np.zeros(0),
        "gap": np.zeros(0),
        "normal": np.zeros((0, 2)),
    }
    if len(points) == 0 or len(facets) == 0:
        return empty
    midpoints = 0.5 * (a_all[facets] + b_all[facets])
    tree = cKDTree(midpoints)
    half = 0.5 * float(np.max(np.linalg.norm(b_all[facets] - a_all[facets], axis=1)))
    candidates = tree.query_ball_point(point_xy[points], search_distance + half + 1e-12)
    counts = np.array([len(c) for c in candidates])
    if counts.sum() == 0:
        return empty
    p_index = np.repeat(np.arange(len(points)), counts)
    f_index = facets[np.concatenate([np.asarray(c, dtype=np.int64) for c in candidates if c])]
    xy = point_xy[points[p_index]]
    xi, distance = _project(xy, a_all[f_index], b_all[f_index])
    n = facet_normal[f_index]
    gap = np.sum(
        (xy - (a_all[f_index] + xi[:, None] * (b_all[f_index] - a_all[f_index]))) * n, axis=1
    )
    facing = np.sum(point_normal[points[p_index]] * n, axis=1) < _FACING
    tolerance = 1e-9
    # beyond a facet end the point belongs to that end node if the boundary is smooth there
    # (outside a convex corner, it is beside the other body, not on it)
    _, start_smooth = _node_normals(topology, facet_normal, topology.facet_nodes[f_index, 0])
    _, end_smooth = _node_normals(topology, facet_normal, topology.facet_nodes[f_index, 1])
    inside = (xi >= -tolerance) & (xi <= 1 + tolerance)
    inside |= start_smooth & (xi < 0) & (xi > -0.5)
    inside |= end_smooth & (xi > 1) & (xi < 1.5)
    valid = facing & inside & (gap <= search_distance)
    # penetration deeper than a facet half-length is the far side of a thin body, not contact
    valid &= gap >= -search_distance - half
    # a point behind a facet is inside the body only if it is behind the body's closest
    # facet too: else the facet is the far side of a body thinner than the search distance
    order = np.lexsort((distance, p_index))
    first = np.ones(len(order), dtype=bool)
    first[1:] = p_index[order][1:] != p_index[order][:-1]
    closest_gap = np.zeros(len(points))
    closest_gap[p_index[order[first]]] = gap[order[first]]
    behind = -1e-9 * max(half, 1e-300)
    valid &= ~((gap < behind) & (closest_gap[p_index] >= behind))
    if not valid.any():
        return empty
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
        node_normal, node_smooth = _node_normals(topology, facet_normal, node)
        point_smooth = ~_corner_points(topology, facet_normal)[this]
        # two corners that meet along aligned sides (blocks flush with each other): the
        # normal of the segment's side that faces one of the point's sides
        aligned, aligned_normal = _facing_side(topology, facet_normal, node, this)
        replace = np.where(
            node_smooth[:, None],
            node_normal,
            np.where(
                point_smooth[:, None],
                -point_normal[this],
                np.where(aligned[:, None], aligned_normal, node_normal),
            ),
        )
        normal[at_end] = replace
        node_xy = np.where(
            (xi[chosen][at_end] <= 0.5)[:, None], a_all[facet_index], b_all[facet_index]
        )
        gap[at_end] = np.sum((point_xy[this] - node_xy) * replace, axis=1)
    return {
        "point": points[p_index[chosen]],
        "facet": f_index[chosen],
        "xi": xi[chosen],
        "gap": gap,
        "normal": normal,
    }


def _node_facets(topology: BoundaryTopology, node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The boundary facets starting and ending at geometry nodes."""
    start = np.full(topology.dof_of_node.shape[0], -1, dtype=np.int64)
    finish = np.full(topology.dof_of_node.shape[0], -1, dtype=np.int64)
    start[topology.facet_nodes[:, 0]] = np.arange(topology.facet_nodes.shape[0])
    finish[topology.facet_nodes[:, 1]] = np.arange(topology.facet_nodes.shape[0])
    return start[node], finish[node]


def _facing_side(
    topology: BoundaryTopology, facet_normal: np.ndarray, node: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For points on segment end nodes: whether a side at the node faces a side of the point.

    Returns:
        (mask, normal): True where one of the node's two facets is anti-parallel (within
        the corner angle) to one of the point's two facets, and that facet's normal.
    """
    sides = np.stack(_node_facets(topology, node), axis=1)  # (k, 2)
    node_sides = facet_normal[sides]  # (k, 2, 2)
    point_sides = facet_normal[topology.point_facets[points]]  # (k, 2, 2)
    dots = np.einsum("kic,kjc->kij", node_sides, point_sides).min(axis=2)  # (k, 2)
    best = np.argmin(dots, axis=1)
    chosen = node_sides[np.arange(len(node)), best]
    return dots.min(axis=1) < -math.cos(_CORNER_ANGLE), chosen


def _node_normals(
    topology: BoundaryTopology, facet_normal: np.ndarray, node: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Averaged outward normal at geometry nodes, and whether the boundary is smooth there."""
    start, finish = _node_facets(topology, node)
    n_out, n_in = facet_normal[start], facet_normal[finish]
    averaged = n_out + n_in
    averaged /= np.linalg.norm(averaged, axis=1)[:, None]
    smooth = np.sum(n_out * n_in, axis=1) > math.cos(_CORNER_ANGLE)
    return averaged, smooth


def _coverage(
    facet: int, masters: np.ndarray, a_all, b_all, facet_normal
) -> list[tuple[float, float]]:
    """Parameter intervals of a point-body facet lying over facing facets of the other body."""
    a, b = a_all[facet], b_all[facet]
    intervals = []
    for m in masters:
        if facet_normal[m] @ facet_normal[facet] >= _FACING:
            continue
        e = b_all[m] - a_all[m]
        length2 = e @ e
        s0 = (a - a_all[m]) @ e / length2
        s1 = (b - a_all[m]) @ e / length2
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


def _tributary(
    found, master_facets, point_xy, a_all, b_all, facet_normal, search_distance, topology, degree
) -> np.ndarray:
    """Return the contact length l each paired point represents.

    A point's share of its adjacent facets counts where those facets lie over the other
    body, so the pairs of a block resting on a larger base add up to its contact length.
    """
    if len(found["point"]) == 0:
        return np.zeros(0)
    facet_length = np.linalg.norm(b_all - a_all, axis=1)
    tree = cKDTree(0.5 * (a_all[master_facets] + b_all[master_facets]))
    reach = search_distance + float(facet_length[master_facets].max())
    cache: dict[int, list[tuple[float, float]]] = {}
    # parameter ranges of a facet represented by its end nodes and midpoint
    share = {
        1: {0.0: (0.0, 0.5), 1.0: (0.5, 1.0)},
        2: {0.0: (0.0, 1 / 6), 1.0: (5 / 6, 1.0), 0.5: (1 / 6, 5 / 6)},
    }[degree]
    weight = {1: {0.0: 0.5, 1.0: 0.5}, 2: {0.0: 1 / 6, 1.0: 1 / 6, 0.5: 2 / 3}}[degree]
    paired_nodes = set(topology.node_of_point[found["point"]].tolist())
    result = np.zeros(len(found["point"]))
    for k, point in enumerate(found["point"]):
        first, second = topology.point_facets[point]
        entries = [(first, topology.point_position[point])]
        if second != first:
            entries.append((second, 1.0))
        for facet, position in entries:
            if facet not in cache:
                mid = 0.5 * (a_all[facet] + b_all[facet])
                near = master_facets[tree.query_ball_point(mid, reach)]
                cache[facet] = _coverage(facet, near, a_all, b_all, facet_normal)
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


def _assemble_pairs(rows, model, topology, point_xy, a_all, b_all, degree, bonded) -> ContactPairs:
    """Concatenate the pairs found per body pair and attach joint properties."""
    if rows:
        point = np.concatenate([r["point"] for r in rows])
        facet = np.concatenate([r["facet"] for r in rows])
        xi = np.concatenate([r["xi"] for r in rows])
        gap = np.concatenate([r["gap"] for r in rows])
        normal = np.vstack([r["normal"] for r in rows])
        tributary = np.concatenate([r["tributary"] for r in rows])
    else:
        point = facet = np.zeros(0, dtype=np.int64)
        xi = gap = tributary = np.zeros(0)
        normal = np.zeros((0, 2))
    point_body = topology.point_body[point]
    segment_body = topology.facet_body[facet]
    # the point's boundary part is that of its facet facing the segment (at a corner the
    # two facets of the point may belong to different parts)
    own = topology.point_facets[point]  # (P, 2)
    tangent = b_all[own] - a_all[own]  # (P, 2, 2)
    own_normal = np.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)
    facing = np.argmin(np.einsum("pkc,pc->pk", own_normal, normal), axis=1)
    point_tag = topology.facet_tag[own[np.arange(len(point)), facing]]
    segment_tag = topology.facet_tag[facet]
    count = len(point)
    props = np.zeros((count, 8))
    warned: set[tuple[int, int]] = set()
    cache: dict[tuple[int, int, int, int], Joint] = {}
    for k in range(count):
        signature = (
            int(point_body[k]),
            int(segment_body[k]),
            int(point_tag[k]),
            int(segment_tag[k]),
        )
        if signature not in cache:
            joint = model.joint_between(*signature)
            if joint is None:
                joint = model.default_joint or Joint()
                bodies = tuple(sorted(signature[:2]))
                if model.default_joint is None and bodies not in warned:
                    warned.add(bodies)
                    warnings.warn(
                        f"no joint defined between {model.body_name(bodies[0])!r} and "
                        f"{model.body_name(bodies[1])!r}: using a frictionless joint",
                        stacklevel=3,
                    )
            cache[signature] = joint
        joint = cache[signature]
        length = tributary[k]
        normal_compliance = shear_compliance = 0.0
        if length > 0 and joint.normal_stiffness is not None:
            normal_compliance = 1.0 / (joint.normal_stiffness * length)
        if length > 0 and joint.shear_stiffness is not None:
            shear_compliance = 1.0 / (joint.shear_stiffness * length)
        props[k] = (
            joint.friction_coefficient,
            joint.dilation_coefficient,
            joint.cohesion * length,
            joint.tensile_strength * length,
            joint.residual_cohesion * length,
            joint.residual_tensile_strength * length,
            normal_compliance,
            shear_compliance,
        )
    key = np.column_stack([topology.point_dof[point], segment_body]).astype(np.int64)
    if bonded:
        broken = np.array([not bonded.get((int(i), int(j)), True) for i, j in key], dtype=bool)
        props[broken, 2] = props[broken, 4]
        props[broken, 3] = props[broken, 5]
    weights = facet_shape_functions(xi, degree)
    return ContactPairs(
        point_dof=topology.point_dof[point],
        segment_facet=facet,
        segment_dofs=topology.facet_dofs[facet],
        weights=weights,
        normal=normal,
        gap=gap,
        position=point_xy[point],
        tributary=tributary,
        point_body=point_body,
        segment_body=segment_body,
        friction=props[:, 0],
        dilation=props[:, 1],
        cohesion=props[:, 2],
        tension=props[:, 3],
        residual_cohesion=props[:, 4],
        residual_tension=props[:, 5],
        normal_compliance=props[:, 6],
        shear_compliance=props[:, 7],
        key=key,
    )


@dataclass
class ContactForceElements:
    """Operators of the contact force elements of one increment (METHOD.md section 4).

    Attributes:
        G: (2P x N) sparse kinematic operator, Delta g = G Delta U (rows: n, t per pair).
        C_R: (N x 2P) sparse contact force operator, C_R = G^T J, J = diag(1, -1).
        H: (2P x 3P) sparse block-diagonal flow directions [h1 h2 h3] (eq. 16b).
        M_c: (3P x 2P) sparse strength matrix, lambda^c = K_fc - M_c R (eq. 16c).
        K_fc: (3P,) strength vector (c l, c l, T l).
        compliance: (2P,) joint compliance 1/(k l) per local direction (0: rigid).
        gap: (2P,) initial gap vector (g0, 0) per pair.
        friction: (P,) tan(phi) per pair.
        dilation: (P,) tan(psi) per pair.
    """

    G: scipy.sparse.csr_matrix
    C_R: scipy.sparse.csc_matrix
    H: scipy.sparse.csr_matrix
    M_c: scipy.sparse.csr_matrix
    K_fc: np.ndarray
    compliance: np.ndarray
    gap: np.ndarray
    friction: np.ndarray
    dilation: np.ndarray


def contact_force_elements(pairs: ContactPairs, num_dofs: int) -> ContactForceElements:
    """Build G, C_R, H, M^c and K^fc for the pairs (paper eq. 11-16).

    Args:
        pairs: The increment's contact pairs.
        num_dofs: Number of scalar displacement dofs (2 x dof blocks).

    Returns:
        The operators; the virtual-work identity R . (J G dU) = (C_R R) . dU holds exactly.
    """
    count = len(pairs)
    n, t = pairs.normal, pairs.tangent
    k = pairs.segment_dofs.shape[1]
    # each local row (n or t) has 2 entries for the point and 2 k for the segment
    blocks = np.column_stack([pairs.point_dof[:, None], pairs.segment_dofs])  # (P, 1 + k)
    coefficient = np.column_stack([np.ones(count), -pairs.weights])  # (P, 1 + k)
    rows, cols, vals = [], [], []
    for local, direction in enumerate((n, t)):
        for component in (0, 1):
            rows.append(np.repeat(2 * np.arange(count) + local, 1 + k))
            cols.append((2 * blocks + component).ravel())
            vals.append((coefficient * direction[:, component][:, None]).ravel())
    G = scipy.sparse.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(2 * count, num_dofs),
    )
    J = scipy.sparse.diags(np.tile([1.0, -1.0], count))
    C_R = (G.T @ J).tocsc()
    tan_psi, tan_phi = pairs.dilation, pairs.friction
    h_rows = np.concatenate([2 * np.arange(count)] * 3 + [2 * np.arange(count) + 1] * 2)
    h_cols = np.concatenate(
        [
            3 * np.arange(count),
            3 * np.arange(count) + 1,
            3 * np.arange(count) + 2,
            3 * np.arange(count),
            3 * np.arange(count) + 1,
        ]
    )
    h_vals = np.concatenate([tan_psi, tan_psi, np.ones(count), np.ones(count), -np.ones(count)])
    H = scipy.sparse.csr_matrix((h_vals, (h_rows, h_cols)), shape=(2 * count, 3 * count))
    # F1 = tau - p tan phi - c ; F2 = -tau - p tan phi - c ; F3 = -p - T  (R = (p, tau))
    m_rows = np.concatenate(
        [3 * np.arange(count)] * 2 + [3 * np.arange(count) + 1] * 2 + [3 * np.arange(count) + 2]
    )
    m_cols = np.concatenate(
        [
            2 * np.arange(count),
            2 * np.arange(count) + 1,
            2 * np.arange(count),
            2 * np.arange(count) + 1,
            2 * np.arange(count),
        ]
    )
    m_vals = np.concatenate([-tan_phi, np.ones(count), -tan_phi, -np.ones(count), -np.ones(count)])
    M_c = scipy.sparse.csr_matrix((m_vals, (m_rows, m_cols)), shape=(3 * count, 2 * count))
    K_fc = np.column_stack([pairs.cohesion, pairs.cohesion, pairs.tension]).ravel()
    compliance = np.column_stack([pairs.normal_compliance, pairs.shear_compliance]).ravel()
    gap = np.column_stack([pairs.gap, np.zeros(count)]).ravel()
    return ContactForceElements(
        G, C_R, H, M_c, K_fc, compliance, gap, tan_phi.copy(), tan_psi.copy()
    )
