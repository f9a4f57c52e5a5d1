"""Warm starts of Lemke's method on the LCPs of block systems.

The LCPs in ``tests/data/block_lcps.npz`` were captured from the increment pipeline
(force-based condensation, rigid blocks under gravity, joint friction 30 deg): the first
static increment (``*_static``) and a dynamic step of dt = 1e-3 s (``*_step``) of the
10-block running-bond wall and of the 10-block stack of ``benchmarks/bench_blocks.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from dda_fenicsx.lcp import LCPBasis, LCPStatus, contact_basis, lemke

DATA = Path(__file__).parent.parent / "data" / "block_lcps.npz"
NAMES = ("wall10_static", "wall10_step", "stack10_static", "stack10_step")


@pytest.fixture(scope="module")
def block_lcps() -> dict[str, tuple[sp.csr_array, np.ndarray]]:
    with np.load(DATA) as data:
        problems = {}
        for name in NAMES:
            q = data[f"{name}_q"]
            M = sp.csr_array(
                (data[f"{name}_data"], data[f"{name}_indices"], data[f"{name}_indptr"]),
                shape=(q.size, q.size),
            )
            problems[name] = (M, q)
    return problems


def tiled(M: sp.csr_array, q: np.ndarray, copies: int = 3) -> tuple[sp.csr_array, np.ndarray]:
    """``copies`` independent copies of an LCP: above the sparse crossover (revised path)."""
    return sp.csr_array(sp.block_diag([M] * copies)), np.tile(q, copies)


def check_solution(M, q, result) -> None:
    """The result is SOLVED and its z, w solve the LCP to its reported tolerances."""
    assert result.status is LCPStatus.SOLVED, result.message
    assert result.error <= result.tol and result.row_error <= result.row_tol
    w = M @ result.z + q
    np.testing.assert_allclose(result.w, w, rtol=0, atol=1e-12 * max(1.0, np.abs(q).max()))
    assert result.z.min() >= 0.0
    error = np.linalg.norm(np.minimum(result.z, w)) / max(1.0, np.linalg.norm(q))
    assert error <= result.tol


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("layout", ["csr", "csc", "tiled"])
def test_exact_basis_is_direct_and_matches_cold(block_lcps, name, layout):
    M, q = block_lcps[name]
    if layout == "tiled":
        M, q = tiled(M, q)
    elif layout == "csc":
        M = sp.csc_array(M)
    cold = lemke(M, q)
    check_solution(M, q, cold)
    warm = lemke(M, q, basis=cold.basis)
    check_solution(M, q, warm)
    assert warm.pivots == 0 and warm.start == "warm: direct"
    np.testing.assert_allclose(warm.z, cold.z, rtol=1e-10, atol=1e-10 * np.abs(cold.z).max())
    assert np.array_equal(warm.basis.active, cold.basis.active)


@pytest.mark.parametrize("name", ["wall10_static", "stack10_step"])
def test_sparse_and_dense_warm_starts_agree(block_lcps, name):
    M, q = block_lcps[name]
    basis = lemke(M, q).basis
    sparse = lemke(M, q, basis=basis)
    dense = lemke(M.toarray(), q, basis=basis)
    assert sparse.start == dense.start == "warm: direct"
    np.testing.assert_allclose(sparse.z, dense.z, rtol=1e-10, atol=1e-10 * np.abs(dense.z).max())


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("wrong", [1, 4, 16])
def test_basis_wrong_in_a_few_entries_still_solves(block_lcps, name, wrong):
    M, q = tiled(*block_lcps[name])
    active = lemke(M, q).basis.active.copy()
    rng = np.random.default_rng(wrong)
    flip = rng.choice(active.size, size=wrong, replace=False)
    active[flip] = ~active[flip]
    warm = lemke(M, q, basis=LCPBasis(active))
    check_solution(M, q, warm)
    assert warm.start.startswith("warm")


@pytest.mark.parametrize(
    ("problem", "other"), [("stack10_step", "stack10_static"), ("stack10_static", "stack10_step")]
)
def test_stale_basis_of_another_problem_still_solves(block_lcps, problem, other):
    M, q = tiled(*block_lcps[problem])
    stale = lemke(*tiled(*block_lcps[other])).basis
    warm = lemke(M, q, basis=stale)
    check_solution(M, q, warm)


def test_no_basis_and_nonnegative_q_is_solved_at_zero(block_lcps):
    M, q = block_lcps["wall10_step"]
    q = np.abs(q)
    result = lemke(M, q)
    assert result.status is LCPStatus.SOLVED and result.pivots == 0
    assert result.start == "cold"
    assert not result.z.any() and np.array_equal(result.w, q)


def test_csr_with_duplicates_is_summed_without_touching_the_input(block_lcps):
    M, q = block_lcps["wall10_step"]
    coo = sp.coo_array(M)
    half = 0.5 * coo.data
    doubled = sp.coo_array(
        (np.concatenate([half, half]), (np.tile(coo.row, 2), np.tile(coo.col, 2))),
        shape=M.shape,
    )
    duplicated = sp.csr_array(doubled)
    duplicated.has_canonical_format = False
    before = (duplicated.data.copy(), duplicated.indices.copy())
    basis = lemke(M, q).basis
    result = lemke(duplicated, q, basis=basis)
    check_solution(M, q, result)
    assert result.pivots == 0
    assert np.array_equal(duplicated.data, before[0])
    assert np.array_equal(duplicated.indices, before[1])


def test_contact_basis_patterns():
    stick = contact_basis(3)
    assert stick.n == 12
    assert stick.active.tolist() == [True, True, False, False] * 3
    assert contact_basis(2, "closed").active.tolist() == [True, False, False, False] * 2
    assert not contact_basis(5, "open").active.any()
    assert contact_basis(0).n == 0
    with pytest.raises(ValueError, match="state must be one of"):
        contact_basis(2, "slide")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="count must be >= 0"):
        contact_basis(-1)
    with pytest.raises(TypeError, match="count must be an integer"):
        contact_basis(2.0)  # type: ignore[arg-type]


@pytest.mark.parametrize("state", ["stick", "closed", "open"])
@pytest.mark.parametrize("name", ["wall10_static", "stack10_static"])
def test_lemke_from_a_contact_basis_solves_the_static_increment(block_lcps, name, state):
    M, q = tiled(*block_lcps[name])
    result = lemke(M, q, basis=contact_basis(q.size // 4, state))
    check_solution(M, q, result)
    if state == "open":
        assert result.start == "warm: pivoted"
    else:  # redundant contacts of rigid blocks: the closed states are singular
        assert result.start.startswith("warm: fell back to cold (given basis unusable")


@pytest.mark.parametrize("layout", ["csr", "csc"])
def test_warm_start_without_numba_gives_the_same_solution(block_lcps, layout, monkeypatch):
    """The numpy form of the warm start's sweeps gives the compiled one's z, bit for bit."""
    from dda_fenicsx import compiled

    M, q = tiled(*block_lcps["wall10_step"])
    if layout == "csc":
        M = sp.csc_array(M)
    basis = lemke(M, q).basis
    fast = lemke(M, q, basis=basis)
    monkeypatch.setattr(compiled, "USE_NUMBA", False)
    plain = lemke(M, q, basis=basis)
    check_solution(M, q, plain)
    assert plain.start == fast.start == "warm: direct"
    assert np.array_equal(plain.z, fast.z)


def test_dda_wall_lcp_is_solved_through_repeated_repairs():
    """The first static increment of a wall of 17 DDA blocks (``tests/data/dda_wall_lcp.npz``).

    Captured from the increment pipeline: ``brick_wall(5, 3)`` of 0.4 x 0.2 m DDA blocks
    (E = 1e10 Pa, nu = 0.2) on a fixed rigid base, friction 30 deg, gravity, with the
    closed-and-sticking start and the gaps' resolution ``atol``. The blocks deform, so
    the start is infeasible (a block fixed on all six dofs would need tension), and the
    redundant contacts make the bases ill-conditioned: the ends of the paths miss the
    tolerance (errors of 1e-3 to 1e-11), and one repair of such an end was not always
    enough. Repairing each repaired end that still misses it took 945 pivots; one
    repair, then the cold path, 1,413.
    """
    with np.load(Path(__file__).parent.parent / "data" / "dda_wall_lcp.npz") as data:
        q = data["q"]
        M = sp.csr_array((data["data"], data["indices"], data["indptr"]), shape=(q.size, q.size))
        start, atol = LCPBasis(data["active"]), data["atol"]
    result = lemke(M, q, basis=start, atol=atol)
    assert result.status is LCPStatus.SOLVED, result.message
    assert result.error <= result.tol and result.row_error <= result.row_tol
    assert result.z.min() >= 0.0
    assert result.pivots <= 1200, result.pivots
