"""The closed-and-sticking starting basis of the force-based LCP (docs/method.md, section 7).

The pair directions it takes must be linearly independent (a nonsingular basis), fix
every supported body's dofs, take the most distant support points first, prefer the
pairs to the bodies below, and never give a corner pair (length 0) a friction force.
"""

import numpy as np
import pytest
import scipy.sparse

from dda_fenicsx.condensation import sticking_basis

FIXED = 0  # a body tag without free dofs: the support


def rigid_rows(bodies, pairs):
    """G on the free dofs (u_x, u_y, theta per body, in the order of ``bodies``).

    ``pairs``: (point body, segment body, x, y, n_x, n_y) per pair; the relative motion of
    the point's body j against the segment's body i at (x, y), in the frame (n, t) of the
    segment, as eq. 5: Delta g = L (Delta u_j - Delta u_i) with u = (u_x - theta y,
    u_y + theta x) about the origin.
    """
    column = {body: 3 * k for k, body in enumerate(bodies)}
    G = np.zeros((2 * len(pairs), 3 * len(bodies)))
    for row, (j, i, x, y, nx, ny) in enumerate(pairs):
        L = np.array([[nx, ny], [-ny, nx]])
        motion = np.array([[1.0, 0.0, -y], [0.0, 1.0, x]])
        for body, sign in ((j, 1.0), (i, -1.0)):
            if body in column:
                G[2 * row : 2 * row + 2, column[body] : column[body] + 3] += sign * L @ motion
    dof_body = np.repeat(np.asarray(bodies), 3)
    pair_bodies = np.array([[j, i] for j, i, *_ in pairs])
    return scipy.sparse.csr_matrix(G), dof_body, pair_bodies


def dda_rows(pairs):
    """G of one DDA block (tag 5) against the support.

    Dofs (u0, v0, theta, eps_x, eps_y, gamma_xy), the linear strain map about the origin:
    u = (u0 - theta y + eps_x x + gamma_xy y / 2, v0 + theta x + eps_y y + gamma_xy x / 2).
    """
    G = np.zeros((2 * len(pairs), 6))
    for row, (x, y, nx, ny) in enumerate(pairs):
        L = np.array([[nx, ny], [-ny, nx]])
        motion = np.array([[1.0, 0.0, -y, x, 0.0, y / 2], [0.0, 1.0, x, 0.0, y, x / 2]])
        G[2 * row : 2 * row + 2] = L @ motion
    pair_bodies = np.array([[5, FIXED]] * len(pairs))
    return scipy.sparse.csr_matrix(G), np.full(6, 5), pair_bodies


def taken(basis, count):
    active = basis.active.reshape(count, -1)
    return active[:, 0], active[:, 1]


def test_a_block_on_three_points_takes_the_two_outer_normals_and_one_tangent():
    points = [-0.5, 0.1, 0.5]  # its bottom corners and a node between them
    G, dof_body, pair_bodies = rigid_rows([5], [(5, FIXED, x, 0.0, 0.0, 1.0) for x in points])
    basis = sticking_basis(G, np.ones(3, bool), dof_body, pair_bodies)
    normal, tangent = taken(basis, 3)
    assert basis.n == 12
    assert normal.tolist() == [True, False, True]
    assert tangent.sum() == 1 and not (tangent & ~normal).any()
    assert not basis.active.reshape(3, 4)[:, 2:].any()  # tau_2 and lam nonbasic


def test_the_taken_directions_are_independent_and_fix_every_supported_body():
    """A stack of three blocks, four points per joint: 9 independent directions."""
    pairs = []
    for level, (body, below) in enumerate([(1, FIXED), (2, 1), (3, 2)]):
        y = 0.5 * level
        pairs += [(body, below, x, y, 0.0, 1.0) for x in (-0.5, -0.2, 0.2, 0.5)]
    G, dof_body, pair_bodies = rigid_rows([1, 2, 3], pairs)
    count = len(pairs)
    normal, tangent = taken(sticking_basis(G, np.ones(count, bool), dof_body, pair_bodies), count)
    rows = np.flatnonzero(np.column_stack([normal, tangent]).ravel())
    assert len(rows) == 9 == np.linalg.matrix_rank(G.toarray()[rows])  # 3 bodies x 3 dofs
    assert normal.reshape(3, 4).tolist() == [[True, False, False, True]] * 3  # outer points


def test_a_body_is_held_by_the_body_below_before_its_neighbour():
    """Blocks 2 and 3 side by side on block 1; 3 touches 2, which comes first in its layer."""
    pairs = [(1, FIXED, x, 0.0, 0.0, 1.0) for x in (-1.0, 1.0)]
    pairs += [(2, 1, x, 0.5, 0.0, 1.0) for x in (-1.0, 0.0)]
    pairs += [(3, 1, x, 0.5, 0.0, 1.0) for x in (0.0, 1.0)]
    pairs += [(3, 2, 0.0, y, 1.0, 0.0) for y in (0.5, 1.0)]  # the joint between 2 and 3
    G, dof_body, pair_bodies = rigid_rows([1, 2, 3], pairs)
    normal, tangent = taken(sticking_basis(G, np.ones(8, bool), dof_body, pair_bodies), 8)
    assert normal.tolist() == [True] * 6 + [False] * 2
    assert not tangent[6:].any()


def test_open_pairs_and_corner_pairs():
    """Open pairs take nothing; a corner pair (length 0) comes last, without a tangent."""
    pairs = [
        (4, FIXED, -0.5, 0.0, 0.0, 1.0),  # a corner pair, listed first
        (4, FIXED, -0.4, 0.0, 0.0, 1.0),
        (4, FIXED, 0.5, 0.0, 0.0, 1.0),
        (4, FIXED, 0.0, 0.0, 0.0, 1.0),  # open
    ]
    G, dof_body, pair_bodies = rigid_rows([4], pairs)
    closed = np.array([True, True, True, False])
    tributary = np.array([0.0, 0.5, 0.5, 0.5])
    normal, tangent = taken(sticking_basis(G, closed, dof_body, pair_bodies, tributary), 4)
    assert normal.tolist() == [False, True, True, False]
    assert tangent[1:3].sum() == 1 and not tangent[[0, 3]].any()

    # held by its corner alone: the corner pair's normal only, no friction force on it
    G, dof_body, pair_bodies = rigid_rows([4], pairs[:1])
    normal, tangent = taken(sticking_basis(G, closed[:1], dof_body, pair_bodies, [0.0]), 1)
    assert normal.tolist() == [True] and tangent.tolist() == [False]


def test_normal_force_layout_and_bad_input():
    G, dof_body, pair_bodies = rigid_rows([2], [(2, FIXED, x, 0.0, 0.0, 1.0) for x in (-1, 1)])
    basis = sticking_basis(G, np.ones(2, bool), dof_body, pair_bodies, unknowns_per_pair=1)
    assert basis.active.tolist() == [True, True]
    with pytest.raises(ValueError, match="unknowns_per_pair must be 1 or 4"):
        sticking_basis(G, np.ones(2, bool), dof_body, pair_bodies, unknowns_per_pair=3)
    with pytest.raises(ValueError, match="sizes do not match"):
        sticking_basis(G, np.ones(3, bool), dof_body, pair_bodies)
    with pytest.raises(ValueError, match="sizes do not match"):
        sticking_basis(G, np.ones(2, bool), dof_body, pair_bodies, tributary=[1.0])


def test_a_dda_block_takes_as_many_directions_as_rigid_modes():
    """Its strain stays free: held on all six dofs it would need tension to rest."""
    pairs = [(x, 0.0, 0.0, 1.0) for x in (-0.5, 0.1, 0.5)] + [(-0.5, 0.3, 1.0, 0.0)]
    G, dof_body, pair_bodies = dda_rows(pairs)
    closed = np.ones(len(pairs), bool)
    # without the strain dofs named: the bed's 4 directions and the side's 2, all six dofs
    held = sticking_basis(G, closed, dof_body, pair_bodies)
    normal, tangent = taken(held, len(pairs))
    assert normal.sum() + tangent.sum() == 6
    strain = np.array([False] * 3 + [True] * 3)
    free = sticking_basis(G, closed, dof_body, pair_bodies, strain_dofs=strain)
    normal, tangent = taken(free, len(pairs))
    assert normal[[0, 2]].all() and not normal[1]  # the outer bed points
    assert normal.sum() + tangent.sum() == 3 and not (tangent & ~normal).any()
    rows = G.toarray()[np.flatnonzero(np.column_stack([normal, tangent]).ravel())]
    assert np.linalg.matrix_rank(rows[:, :3]) == 3  # they hold the rigid modes
    with pytest.raises(ValueError, match="strain_dofs"):
        sticking_basis(G, closed, dof_body, pair_bodies, strain_dofs=strain[:3])
