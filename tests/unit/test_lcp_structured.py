"""The structured (mixed) LCP: M = H - Y A^-1 C kept in its blocks (dda_fenicsx.lcp.structured)."""

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

from dda_fenicsx.lcp import LCPBasis, LCPStatus, MixedLCP, lemke


def mixed_problem(dofs, n, symmetric, seed):
    """A sparse SPD A (a 1-D stiffness), random sparse C, Y and a diagonally dominant H.

    H dominates |Y A^-1 C| row by row, so M is a P-matrix and the LCP has one solution.
    """
    rng = np.random.default_rng(seed)
    main = 2.0 + rng.uniform(0.0, 0.5, dofs)
    off = -np.ones(dofs - 1)
    A = scipy.sparse.diags_array([off, main, off], offsets=[-1, 0, 1]).tocsc()
    C = scipy.sparse.random_array((dofs, n), density=3.0 / dofs, rng=rng, format="csc")
    if symmetric:
        Y = C.T.tocsr()
    else:
        Y = scipy.sparse.random_array((n, dofs), density=3.0 / dofs, rng=rng, format="csr")
    coupling = Y @ scipy.sparse.linalg.splu(A).solve(C.toarray())
    dominance = np.abs(coupling).sum(axis=1) + rng.uniform(0.5, 1.0, n)
    H = scipy.sparse.diags_array(dominance).tocsc()
    H = H + 0.1 * scipy.sparse.random_array((n, n), density=2.0 / n, rng=rng)
    return A, C, Y, H, rng


@pytest.mark.parametrize(
    "dofs, n, symmetric", [(40, 15, True), (120, 60, False), (1500, 600, True)]
)
def test_structured_and_dense_lcps_have_the_same_solution(dofs, n, symmetric):
    A, C, Y, H, rng = mixed_problem(dofs, n, symmetric, seed=dofs)
    mixed = MixedLCP(A, C, Y, H)
    q = rng.normal(size=n)
    dense = lemke(mixed.toarray(), q)
    structured = lemke(mixed, q)
    assert dense.status is LCPStatus.SOLVED and structured.status is LCPStatus.SOLVED
    assert structured.pivots > 0
    scale = max(1.0, float(np.abs(dense.z).max()))
    np.testing.assert_allclose(structured.z, dense.z, rtol=0, atol=1e-10 * scale)
    # the result solves the mixed LCP: A u - C z = f, w = H z - Y u + g, z _|_ w
    f, g = rng.normal(size=dofs), rng.normal(size=n)
    solution = lemke(mixed, mixed.lcp_vector(f, g))
    z = solution.z
    u = mixed.displacement(z, f)
    np.testing.assert_allclose(A @ u - C @ z, f, atol=1e-10 * np.abs(f).max())
    w = H @ z - Y @ u + g
    assert w.min() > -1e-10 and z.min() >= 0.0
    assert abs(z @ w) < 1e-10 * max(1.0, np.abs(z).max() * np.abs(w).max())


def test_structured_lcp_warm_starts_from_a_basis():
    A, C, Y, H, rng = mixed_problem(300, 120, False, seed=7)
    mixed = MixedLCP(A, C, Y, H)
    q = rng.normal(size=120)
    first = lemke(mixed, q)
    nearby = q + 0.02 * rng.normal(size=120)
    warm = lemke(mixed, nearby, basis=first.basis)
    cold = lemke(mixed, nearby)
    assert warm.start.startswith("warm") and warm.pivots < cold.pivots
    np.testing.assert_allclose(warm.z, lemke(mixed.toarray(), nearby).z, atol=1e-10)


@pytest.mark.parametrize("symmetric", [True, False])
def test_block_exchanges_solve_a_warm_start_far_from_the_solution(symmetric):
    """A warm basis that misses most of the solution's basis is exchanged in blocks.

    On a P-matrix (H dominates Y A^-1 C) the block principal pivots from the empty basis
    reach the solution in a few factorizations and no pivot of Lemke's path; the
    answer is the dense LCP's.
    """
    A, C, Y, H, rng = mixed_problem(1500, 600, symmetric, seed=11)
    mixed = MixedLCP(A, C, Y, H)
    q = rng.normal(size=600)
    warm = lemke(mixed, q, basis=LCPBasis(np.zeros(600, dtype=bool)))
    assert warm.status is LCPStatus.SOLVED
    assert warm.start.endswith("block exchanges") and warm.pivots == 0
    assert warm.basis.active.sum() > 200  # most of the basis came in by the exchanges
    dense = lemke(mixed.toarray(), q)
    np.testing.assert_allclose(warm.z, dense.z, rtol=0, atol=1e-10 * np.abs(dense.z).max())


def test_block_exchanges_enter_one_unknown_of_a_group_at_a_time():
    """Of the violated unknowns of one group (one point's planes) the most violated enters.

    Nearly dependent planes do not enter together. Each group is a nearly singular 2 x 2
    block of H with both rows violated at the start; its solution has the more violated one
    basic. With the groups, one exchange reaches it (no pivot); the answer is the dense
    LCP's.
    """
    n_groups = 40
    block = np.array([[1.001, 1.0], [1.0, 1.001]])
    H = scipy.sparse.block_diag([scipy.sparse.csc_array(block)] * n_groups, format="csc")
    A = scipy.sparse.identity(3, format="csc")
    C, Y = scipy.sparse.csc_array((3, 2 * n_groups)), scipy.sparse.csr_array((2 * n_groups, 3))
    q = np.tile([-1.0, -0.5], n_groups)
    groups = np.repeat(np.arange(n_groups), 2)
    mixed = MixedLCP(A, C, Y, H, groups=groups)
    warm = lemke(mixed, q, basis=LCPBasis(np.zeros(2 * n_groups, dtype=bool)))
    dense = lemke(mixed.toarray(), q)
    assert warm.status is LCPStatus.SOLVED and dense.status is LCPStatus.SOLVED
    assert warm.start == "warm: 1 block exchanges" and warm.pivots == 0
    np.testing.assert_allclose(warm.z, dense.z, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(warm.basis.active, np.tile([True, False], n_groups))
    with pytest.raises(ValueError, match="groups must have one label per unknown"):
        MixedLCP(A, C, Y, H, groups=groups[:-1])


def test_structured_lcp_without_solution_ends_on_a_ray():
    """C = 0 leaves M = H = -I: w = q - z >= 0 with q < 0 has no solution."""
    A = scipy.sparse.identity(5, format="csc")
    mixed = MixedLCP(A, scipy.sparse.csc_array((5, 3)), scipy.sparse.csr_array((3, 5)), -np.eye(3))
    result = lemke(mixed, -np.ones(3))
    assert result.status is LCPStatus.SECONDARY_RAY
    assert result.ray is not None and np.all(result.ray >= 0)


def test_mixed_lcp_rejects_bad_blocks():
    A = scipy.sparse.diags_array([1.0, 2.0, 3.0]).tocsc()
    C, Y, H = np.ones((3, 2)), np.ones((2, 3)), np.eye(2)
    with pytest.raises(ValueError, match="A must be symmetric"):
        MixedLCP(A + scipy.sparse.csc_array(([1.0], ([0], [2])), shape=(3, 3)), C, Y, H)
    with pytest.raises(ValueError, match=r"C must have shape \(3, 2\)"):
        MixedLCP(A, np.ones((3, 3)), Y, H)
    with pytest.raises(ValueError, match="Y contains NaN"):
        MixedLCP(A, C, np.full((2, 3), np.nan), H)
    with pytest.raises(ValueError, match="H must be a square matrix"):
        MixedLCP(A, C, Y, np.ones((2, 3)))
    with pytest.raises(ValueError, match="A is singular"):
        MixedLCP(scipy.sparse.csc_array((3, 3)), C, Y, H)


def test_warm_start_without_cold_path_reports_the_warm_end():
    """cold_start=False: a warm path that ends on a ray is reported as it ended."""
    A = scipy.sparse.identity(4, format="csc")
    H = np.array([[-1.0, 0.0], [0.0, 1.0]])
    mixed = MixedLCP(A, scipy.sparse.csc_array((4, 2)), scipy.sparse.csr_array((2, 4)), H)
    q = np.array([-1.0, 1.0])  # row 0: w = -z - 1 >= 0 has no solution
    warm = lemke(mixed, q, basis=LCPBasis(np.array([False, True])), cold_start=False)
    assert warm.status is LCPStatus.SECONDARY_RAY
    assert warm.start.startswith("warm only")
    cold = lemke(mixed, q, basis=LCPBasis(np.array([False, True])))
    assert cold.status is LCPStatus.SECONDARY_RAY and "fell back to cold" in cold.start
