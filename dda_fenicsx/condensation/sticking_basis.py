"""A nonsingular "closed and sticking" starting basis of the force-based LCP.

A cold Lemke path brings the contact forces into the basis about one pivot per loaded
pair: thousands of pivots for a wall of a thousand bricks, tens of thousands for ten
thousand. Most pairs of a block system at rest are closed and sticking, but where the
contacts are redundant (docs/method.md, section 6.3) the basis in which *every* closed
pair sticks is singular: its columns are those of the Delassus operator
W = G A^{-1} G^T + D_k on the closed pairs, and a rigid brick with a dozen pair
directions has three degrees of freedom.

:func:`sticking_basis` keeps a maximal independent part of it, chosen body by body, so
that the chosen rows G_S of G form a block-triangular matrix of full row rank:

1. the bodies are ordered in breadth-first layers from the supports through the closed
   pairs that carry a contact length (a body touching a fixed body is in layer 1, a body
   resting on it in layer 2...); bodies held by corner pairs only come last;
2. each body in turn takes, among its closed pairs with bodies earlier in that order
   (pairs to lower layers first, and of those the pairs that carry a contact length
   before the corner pairs of length 0), the normal directions and then the tangential
   ones of pairs whose normal it took, that are linearly independent on its own dofs
   (a QR factorization with column pivoting, which takes the most distant support
   points first), until its dofs are fixed. A corner pair (length 0, there only to
   prevent penetration) never gets a tangent. A DDA block stops once it has as many
   directions as rigid modes (three): its strain is left free. Held on all six dofs it
   could not deform, so its contact forces would have a zero mean stress, which under
   compression needs tension somewhere; left free, it rests on its supports as a rigid
   block does and deforms (a 100-block DDA wall's first static increment: 1,397
   pivots from this start, 2,421 with the blocks held on all six dofs).

The rows taken for a body act on its own dofs and on earlier bodies' dofs only, so G_S is
block lower triangular with diagonal blocks of full row rank, W_S = G_S A^{-1} G_S^T + D_k
is positive definite and the basis is nonsingular. A taken normal makes ``p + T l``
basic, a taken tangent ``tau_1`` (force-based layout of
:class:`~dda_fenicsx.condensation.ForceCondensedSystem`); the other rows keep ``w``
basic. For a system resting under its loads, this basis is a solution of the LCP (the
first static increment of a 1,000-brick wall: no pivot, against 2,858 from the cold
start); otherwise it is where Lemke's path starts (:func:`~dda_fenicsx.lcp.lemke`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.sparse
from scipy.sparse import csgraph

from dda_fenicsx.arrays import concatenated_ranges
from dda_fenicsx.lcp import LCPBasis

RANK_TOLERANCE = 1e-8
"""A direction is independent on a body's dofs if its part that the directions taken
before it do not span exceeds this fraction of the largest entry of the body's rows."""


def sticking_basis(
    G_free: scipy.sparse.csr_matrix,
    closed: npt.NDArray[np.bool_],
    dof_body: npt.NDArray[np.integer],
    pair_bodies: npt.NDArray[np.integer],
    tributary: npt.NDArray[np.float64] | None = None,
    unknowns_per_pair: int = 4,
    strain_dofs: npt.NDArray[np.bool_] | None = None,
) -> LCPBasis:
    """Return the closed-and-sticking starting basis of independent pair directions.

    See the module docstring for the choice (breadth-first layers from the supports,
    then per body the independent normal and tangential directions of its closed pairs
    with earlier bodies, by pivoted QR).

    Args:
        G_free: (2P x free dofs) kinematic operator on the free dofs (rows: normal,
            tangent per pair; docs/method.md, eq. 5, 16b).
        closed: (P,) True where a pair is closed (its gap within the gaps' resolution).
        dof_body: Body tag of each free dof. A body without free dofs is fixed.
        pair_bodies: (P, 2) body tags of each pair's point and segment.
        tributary: (P,) contact length of each pair (None: every pair carries one); the
            corner pairs of length 0 come last and never get a tangent.
        unknowns_per_pair: 4 for the force-based LCP (``p + T l, tau_1, tau_2, lam``), 1
            for the normal-force one (``p + T l``: the tangents are not taken).
        strain_dofs: True at the free dofs that are a DDA block's strains (None: none).
            A body takes at most as many directions as it has other dofs.

    Returns:
        The :class:`~dda_fenicsx.lcp.LCPBasis` of ``unknowns_per_pair * P`` entries.

    Raises:
        ValueError: If the sizes do not match or ``unknowns_per_pair`` is not 1 or 4.
    """
    count = len(closed)
    if unknowns_per_pair not in (1, 4):
        raise ValueError(f"unknowns_per_pair must be 1 or 4, got {unknowns_per_pair}")
    corner = np.zeros(count, dtype=bool) if tributary is None else np.asarray(tributary) <= 0
    strain = np.zeros(len(dof_body), dtype=bool) if strain_dofs is None else strain_dofs
    if (
        G_free.shape != (2 * count, len(dof_body))
        or np.shape(pair_bodies) != (count, 2)
        or corner.shape != (count,)
        or np.shape(strain) != (len(dof_body),)
    ):
        raise ValueError(
            f"sizes do not match: G_free {G_free.shape}, {count} pairs, "
            f"{len(dof_body)} free dofs, pair_bodies {np.shape(pair_bodies)}, "
            f"tributary {corner.shape}, strain_dofs {np.shape(strain)}"
        )
    taken = np.zeros((count, 2), dtype=bool)  # normal, tangent taken per pair
    if count and len(dof_body):
        G = scipy.sparse.csr_matrix(G_free)
        _take_directions(G, closed, corner, dof_body, np.asarray(strain, bool), pair_bodies, taken)
    active = np.zeros((count, unknowns_per_pair), dtype=bool)
    active[:, 0] = taken[:, 0]
    if unknowns_per_pair == 4:
        active[:, 1] = taken[:, 1]
    return LCPBasis(active.ravel())


def _take_directions(
    G: scipy.sparse.csr_matrix,
    closed: npt.NDArray[np.bool_],
    corner: npt.NDArray[np.bool_],
    dof_body: npt.NDArray[np.integer],
    strain: npt.NDArray[np.bool_],
    pair_bodies: npt.NDArray[np.integer],
    taken: npt.NDArray[np.bool_],
) -> None:
    """Mark in ``taken`` the normal and tangential directions of the basis (see module)."""
    tags, dof_group = np.unique(dof_body, return_inverse=True)
    bodies = len(tags)
    held = np.bincount(dof_group[~strain], minlength=bodies)  # the directions a body takes
    ground = bodies  # the fixed bodies, one node
    sides = np.searchsorted(tags, pair_bodies).clip(max=bodies - 1)
    sides = np.where(tags[sides] == pair_bodies, sides, ground)
    # the layers follow the pairs that carry a length: a corner pair's gap is its normal
    # distance, which is also 0 for a corner on the extension of a facet it does not touch
    links = closed & ~corner & (sides[:, 0] != sides[:, 1])
    graph = scipy.sparse.coo_matrix(
        (np.ones(int(links.sum())), (sides[links, 0], sides[links, 1])),
        shape=(bodies + 1, bodies + 1),
    ).tocsr()
    layer = csgraph.shortest_path(graph, directed=False, unweighted=True, indices=ground)
    order = np.lexsort((np.arange(bodies + 1), layer))
    position = np.empty(bodies + 1, dtype=np.int64)
    position[order] = np.arange(bodies + 1)

    # candidates: (body, pair) with the pair's other body earlier in the order
    pair = np.flatnonzero(closed & (sides[:, 0] != sides[:, 1]))
    body = np.concatenate([sides[pair, 0], sides[pair, 1]])
    other = np.concatenate([sides[pair, 1], sides[pair, 0]])
    pair = np.concatenate([pair, pair])
    keep = (body != ground) & (position[other] < position[body])
    body, other, pair = body[keep], other[keep], pair[keep]
    # per body: pairs to lower layers first, corner pairs after the others of a layer
    level = 2 * layer[other] + corner[pair]
    by_body = np.lexsort((pair, level, body))
    body, level, pair = body[by_body], level[by_body], pair[by_body]
    candidate_start = np.searchsorted(body, np.arange(bodies + 2))

    # each body's dofs, as local column indices
    dofs_by_body = np.argsort(dof_group, kind="stable")
    dof_start = np.searchsorted(dof_group[dofs_by_body], np.arange(bodies + 1))
    local = np.empty(len(dof_group), dtype=np.int64)
    local[dofs_by_body] = np.arange(len(dof_group)) - dof_start[dof_group[dofs_by_body]]

    for x in order:
        first, last = candidate_start[x], candidate_start[x + 1]
        if x == ground or first == last:
            continue
        pairs = pair[first:last]
        rows = _local_rows(G, pairs, dof_group, local, x, dof_start[x + 1] - dof_start[x])
        _take_body(rows, pairs, level[first:last], corner[pairs], int(held[x]), taken)


def _local_rows(
    G: scipy.sparse.csr_matrix,
    pairs: npt.NDArray[np.int64],
    dof_group: npt.NDArray[np.int64],
    local: npt.NDArray[np.int64],
    body: int,
    width: int,
) -> npt.NDArray[np.float64]:
    """The (2, k, dofs) normal and tangential rows of ``pairs`` on the body's own dofs.

    A finite-element body keeps only the dofs the rows touch, so the block stays of the
    size of its candidate pairs.
    """
    rows = np.stack([2 * pairs, 2 * pairs + 1])  # (2, k)
    begin, end = G.indptr[rows], G.indptr[rows + 1]
    lengths = (end - begin).ravel()
    entry = concatenated_ranges(begin.ravel(), lengths)
    row = np.repeat(np.arange(rows.size), lengths)
    column = G.indices[entry]
    mine = dof_group[column] == body
    row, column, value = row[mine], local[column[mine]], G.data[entry[mine]]
    if width > 4 * len(pairs):  # a finite-element body: its touched dofs only
        touched, column = np.unique(column, return_inverse=True)
        width = len(touched)
    block = np.zeros((rows.size, width))
    np.add.at(block, (row, column), value)
    return block.reshape(2, len(pairs), width)


def _take_body(
    rows: npt.NDArray[np.float64],
    pairs: npt.NDArray[np.int64],
    levels: npt.NDArray[np.float64],
    corner: npt.NDArray[np.bool_],
    held: int,
    taken: npt.NDArray[np.bool_],
) -> None:
    """Take one body's independent directions, level by level (see :func:`_take_directions`).

    In each level the normals come first, then the tangents of the pairs whose normal
    was taken, except the corner pairs'; at most ``held`` directions in all.
    """
    size = min(rows.shape[2], held)
    scale = float(np.abs(rows).max())
    if scale == 0.0 or size == 0:
        return
    basis = np.zeros((rows.shape[2], 0))
    for level in np.unique(levels):
        group = np.flatnonzero(levels == level)
        for direction in (0, 1):
            if direction == 1:  # a tangent only where its pair's normal was taken
                group = group[taken[pairs[group], 0] & ~corner[group]]
            basis, picked = _independent(basis, rows[direction, group].T, scale, size)
            taken[pairs[group[picked]], direction] = True
            if basis.shape[1] >= size:
                return


def _independent(
    basis: npt.NDArray[np.float64],
    columns: npt.NDArray[np.float64],
    scale: float,
    size: int,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Extend an orthonormal ``basis`` by the independent ``columns`` (pivoted QR).

    At most ``size`` columns in all.

    Returns:
        The extended orthonormal basis and the indices of the columns taken, in the order
        of the pivoting (largest remaining part first).
    """
    if not columns.shape[1]:
        return basis, np.zeros(0, dtype=np.int64)
    residual = columns - basis @ (basis.T @ columns)
    Q, R, pivots = scipy.linalg.qr(residual, mode="economic", pivoting=True)
    rank = int(np.sum(np.abs(np.diag(R)) > RANK_TOLERANCE * scale))
    rank = min(rank, size - basis.shape[1])
    return np.hstack([basis, Q[:, :rank]]), pivots[:rank]
