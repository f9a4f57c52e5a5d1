"""Tests of the bundled Lemke LCP solver (docs/method.md, eq. (18), section 7).

The Siconos test problems, textbook cases, property tests against enumeration, the
warm start, input checks, the acceptance rule, the sparse (revised) path and the
robustness cases. The Siconos problems are vendored in ``tests/data/siconos``.
"""

from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from dda_fenicsx import lcp
from dda_fenicsx.lcp import LCPBasis, LCPError, LCPResult, LCPStatus, lemke, read_siconos

SICONOS_DIR = Path(__file__).resolve().parents[1] / "data" / "siconos"


# ---------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------


def check_invariants(result: LCPResult, M: np.ndarray, q: np.ndarray) -> None:
    """What every result must satisfy, whatever its status."""
    n = q.size
    assert result.z.shape == (n,) and result.w.shape == (n,)
    assert np.all(result.z >= 0.0)
    terms = 1.0 + abs(q).max() + (abs(M) @ result.z).max()  # size of the terms of M z + q
    np.testing.assert_allclose(result.w, M @ result.z + q, rtol=0, atol=1e-13 * terms)
    error = np.linalg.norm(np.minimum(result.z, result.w)) / max(1.0, np.linalg.norm(q))
    assert result.error == pytest.approx(error, rel=1e-6, abs=1e-300)
    assert isinstance(result.pivots, int) and result.pivots >= 0
    assert result.basis.n == n
    if result.status is LCPStatus.SOLVED:
        assert result.error <= result.tol, result


def solve(M, q, **kwargs) -> LCPResult:
    M = np.asarray(M, dtype=float)
    q = np.asarray(q, dtype=float)
    result = lemke(M, q, **kwargs)
    check_invariants(result, M, q)
    return result


def brute_force_solutions(M: np.ndarray, q: np.ndarray, feas_tol: float = 1e-10) -> list:
    """All solutions at complementary bases, by enumerating the 2^n index sets."""
    n = q.size
    found = []
    for mask in itertools.product([False, True], repeat=n):
        active = np.array(mask, dtype=bool)
        z = np.zeros(n)
        if active.any():
            block = M[np.ix_(active, active)]
            if np.linalg.cond(block) > 1e12:
                continue
            z[active] = np.linalg.solve(block, -q[active])
        w = M @ z + q
        scale = 1.0 + abs(q).max()
        if z.min() >= -feas_tol * scale and w.min() >= -feas_tol * scale:
            found.append(z)
    return found


def principal_minors_positive(M: np.ndarray) -> bool:
    n = M.shape[0]
    for size in range(1, n + 1):
        for idx in itertools.combinations(range(n), size):
            if np.linalg.det(M[np.ix_(idx, idx)]) <= 1e-9:
                return False
    return True


def random_p_matrix(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    if kind == "pd-nonsymmetric":
        B = rng.standard_normal((n, n))
        C = rng.standard_normal((n, n))
        return B @ B.T / n + 0.1 * np.eye(n) + (C - C.T)
    if kind == "triangular":  # permuted triangular: a P-matrix, usually far from PD
        U = np.triu(3 * rng.standard_normal((n, n)), 1) + np.diag(rng.uniform(0.5, 2.0, n))
        perm = rng.permutation(n)
        return U[np.ix_(perm, perm)]
    if kind == "row-dominant":  # strictly row diagonally dominant, positive diagonal
        M = rng.standard_normal((n, n))
        np.fill_diagonal(M, 0.0)
        M += np.diag(np.abs(M).sum(axis=1) + rng.uniform(0.1, 1.0, n))
        return M
    raise ValueError(kind)


def murty(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Murty's U_n (1 on the diagonal, 2 above) and q_i = -sum_{j=i..n} 2^j (i = 1..n)."""
    U = np.eye(n) + 2.0 * np.triu(np.ones((n, n)), 1)
    q = -np.array([sum(2.0**j for j in range(i, n + 1)) for i in range(1, n + 1)])
    return U, q


def contact_problem(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The benchmark's frictional contact LCP (punch on an elastic strip, Stewart-Trinkle)."""
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_lcp.py"
    spec = importlib.util.spec_from_file_location("bench_lcp", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.contact_problem(n)


def psd_family(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The benchmark's anchor family M = A A^T / n + 0.05 I, q standard normal."""
    A = rng.standard_normal((n, n))
    return A @ A.T / n + 0.05 * np.eye(n), rng.standard_normal(n)


# ---------------------------------------------------------------------------------------
# read_siconos
# ---------------------------------------------------------------------------------------


def test_read_siconos_is_column_major():
    M, q = read_siconos(SICONOS_DIR / "lcp_CPS_2.dat")
    np.testing.assert_array_equal(M, [[0, -1, 2], [2, 0, -2], [-1, 1, 0]])
    np.testing.assert_array_equal(q, [-3, 6, -1])


def test_read_siconos_roundtrip_and_errors(tmp_path):
    path = tmp_path / "p.dat"
    path.write_text("2\n0\n2\n2\n2 2\n1 2\n3 4\n-1 -2\n\ncomment line\n")
    M, q = read_siconos(path)
    np.testing.assert_array_equal(M, [[1, 3], [2, 4]])
    np.testing.assert_array_equal(q, [-1, -2])
    path.write_text("2\n1\n2\n2\n2 2\n1 2 3 4 -1 -2\n")
    with pytest.raises(ValueError, match="dense"):
        read_siconos(path)
    path.write_text("2\n0\n2\n2\n2 2\n1 2 3\n")
    with pytest.raises(ValueError, match="expected 6 numbers"):
        read_siconos(path)


# ---------------------------------------------------------------------------------------
# The Siconos test problems (tests/data/siconos, README.md there)
# ---------------------------------------------------------------------------------------

# file -> (status, known z: a vector, "brute-force" (unique, found by enumeration) or None)
SICONOS_EXPECTED = {
    "lcp_deudeu.dat": (LCPStatus.SOLVED, [4 / 3, 7 / 3]),
    "lcp_CPS_1.dat": (LCPStatus.SOLVED, None),  # solution set z1 + z2 = 1
    "lcp_CPS_2.dat": (LCPStatus.SOLVED, [0, 1, 3]),
    "lcp_CPS_5.dat": (LCPStatus.SOLVED, [0, 1]),  # solutions (t, 1 + t); (0, 1) the vertex
    "lcp_ortiz.dat": (LCPStatus.SOLVED, "brute-force"),
    "lcp_trivial.dat": (LCPStatus.SOLVED, [1 / k for k in range(1, 10)]),
    "lcp_exp_murty.dat": (LCPStatus.SOLVED, "brute-force"),
    "lcp_Pang_isolated_sol.dat": (LCPStatus.SOLVED, [1, 0, 0]),
    "lcp_Pang_isolated_sol_perturbed.dat": (LCPStatus.SECONDARY_RAY, None),
}


def test_every_siconos_file_has_an_expected_outcome():
    assert {p.name for p in SICONOS_DIR.glob("*.dat")} == set(SICONOS_EXPECTED)


@pytest.mark.parametrize("name", sorted(SICONOS_EXPECTED))
def test_siconos_problem(name):
    status, known = SICONOS_EXPECTED[name]
    M, q = read_siconos(SICONOS_DIR / name)
    result = solve(M, q)
    assert result.status is status, result.message
    if status is not LCPStatus.SOLVED:
        assert result.ray is not None
        return
    assert result.error <= 1e-12
    if known == "brute-force":
        solutions = brute_force_solutions(M, q)
        assert len(solutions) == 1  # unique: compare with it
        known = solutions[0]
    if known is not None:
        np.testing.assert_allclose(result.z, known, rtol=0, atol=1e-9)
    if name == "lcp_CPS_1.dat":
        assert result.z.sum() == pytest.approx(1.0, abs=1e-12)
    if name == "lcp_Pang_isolated_sol.dat":
        np.testing.assert_allclose(result.w, 0.0, atol=1e-12)


# ---------------------------------------------------------------------------------------
# Textbook cases
# ---------------------------------------------------------------------------------------

KOSTREVA_M = np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 2.0], [2.0, 0.0, 1.0]])


def test_kostreva_example_1():
    result = solve(KOSTREVA_M, -np.ones(3))
    assert result.status is LCPStatus.SOLVED
    np.testing.assert_allclose(result.z, [1 / 3, 1 / 3, 1 / 3], rtol=0, atol=1e-12)
    assert result.pivots <= 6


def test_kostreva_cycles_when_ties_go_to_the_first_index(monkeypatch):
    # The lexicographic rule is what saves Kostreva's example: with ties broken by first
    # index instead, the same code cycles until the pivot cap.
    monkeypatch.setattr(lcp.dense._Tableau, "lexmin", lambda self, rows, denom: int(rows[0]))
    result = solve(KOSTREVA_M, -np.ones(3), max_pivots=200)
    assert result.status is LCPStatus.MAX_PIVOTS
    assert result.pivots == 200
    assert "max_pivots=200" in result.message


def test_cps_4_4_16_is_no_false_ray():
    # Lemke's path reaches a tie between z0 and w1 on the second pivot: z0 must win.
    result = solve([[1, -1], [-1, 1]], [1, -1])
    assert result.status is LCPStatus.SOLVED
    np.testing.assert_allclose(result.z, [0, 1], atol=1e-12)


@pytest.mark.parametrize("n", range(1, 13))
def test_murty_exponential_family(n):
    U, q = murty(n)
    result = solve(U, q)
    assert result.status is LCPStatus.SOLVED
    expected = np.zeros(n)
    expected[-1] = 2.0**n  # rows i < n: w_i = 2^i > 0; row n: w_n = z_n - 2^n = 0
    np.testing.assert_allclose(result.z, expected, rtol=1e-12)
    assert result.pivots == 2**n  # Lemke's path on U_n has exactly 2^n pivots


def test_murty_12_fits_default_pivot_cap():
    assert lcp.default_max_pivots(12) >= 2**12


def test_infeasible_copositive_plus_gives_secondary_ray():
    M = np.array([[1.0, -1.0], [-1.0, 1.0]])
    result = solve(M, [-1, -1])
    assert result.status is LCPStatus.SECONDARY_RAY
    assert result.z0 > 0
    assert "secondary ray" in result.message and "infeasible" in result.message
    assert not result.success
    with pytest.raises(LCPError, match="secondary ray") as info:
        result.raise_for_status()
    assert info.value.result is result
    # The ray is an unbounded direction of the augmented system: M r >= 0 on it.
    assert result.ray is not None and np.abs(result.ray).max() == pytest.approx(1.0)
    assert np.all(M @ result.ray >= -1e-12)


# ---------------------------------------------------------------------------------------
# Property tests
# ---------------------------------------------------------------------------------------

P_CASES = [
    (n, kind, seed)
    for n in range(1, 9)
    for kind in ("pd-nonsymmetric", "triangular", "row-dominant")
    for seed in range(3)
]


@pytest.mark.parametrize(("n", "kind", "seed"), P_CASES)
def test_random_p_matrix_matches_brute_force(n, kind, seed):
    rng = np.random.default_rng(1000 * n + seed)
    M = random_p_matrix(rng, n, kind)
    assert principal_minors_positive(M)
    q = rng.standard_normal(n)
    solutions = brute_force_solutions(M, q)
    assert len(solutions) == 1  # P-matrix: exactly one solution
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    np.testing.assert_allclose(result.z, solutions[0], rtol=1e-9, atol=1e-9)


def test_p_matrix_with_a_nonuniform_covering_vector():
    rng = np.random.default_rng(7)
    M = random_p_matrix(rng, 6, "triangular")
    q = rng.standard_normal(6)
    reference = solve(M, q)
    other = solve(M, q, d=rng.uniform(0.1, 10.0, 6))
    assert other.status is LCPStatus.SOLVED
    np.testing.assert_allclose(other.z, reference.z, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("n", [5, 50, 200, 500])
@pytest.mark.parametrize(("rows", "eps"), [("full", 1e-6), ("full", 1e-2), ("half", 1e-2)])
def test_random_psd(n, rows, eps):
    rng = np.random.default_rng(n)
    A = rng.standard_normal((n if rows == "full" else n // 2 + 1, n))
    M = A.T @ A + eps * np.eye(n)  # "half": A^T A is singular, M has condition ~ 1/eps
    q = rng.standard_normal(n)
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    assert result.error <= 1e-10


@pytest.mark.parametrize("n", [5, 200, 500])
def test_random_psd_near_singular_is_solved_to_rounding_level(n):
    # A^T A singular and eps = 1e-6: z ~ 1e6, so merely evaluating w = M z + q in double
    # precision costs eps_mach * || |M| |z| || ~ 1e-9 of error, for the exact z too.
    # The solver must reach that floor (and its relative default tolerance must hold).
    rng = np.random.default_rng(n)
    A = rng.standard_normal((n // 2 + 1, n))
    M = A.T @ A + 1e-6 * np.eye(n)
    q = rng.standard_normal(n)
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    floor = np.finfo(float).eps * np.linalg.norm(np.abs(M) @ result.z) / np.linalg.norm(q)
    assert floor > 1e-10  # the absolute 1e-10 is out of reach here
    assert result.error <= floor


@pytest.mark.parametrize("n", [5, 50, 200, 500])
def test_random_nonsymmetric_positive_definite(n):
    rng = np.random.default_rng(10 + n)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, n))
    M = A @ A.T / n + 0.05 * np.eye(n) + (B - B.T) / np.sqrt(n)
    q = rng.standard_normal(n)
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    assert result.error <= 1e-10


def test_badly_scaled_problem():
    # R M C q with row/column scalings over 12 orders of magnitude.
    rng = np.random.default_rng(3)
    n = 40
    M0, q0 = psd_family(rng, n)
    row = 10.0 ** rng.uniform(-6, 6, n)
    col = 10.0 ** rng.uniform(-6, 6, n)
    M = row[:, None] * M0 * col[None, :]
    q = row * q0
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    # same solution as the unscaled problem, mapped back: z = C^-1 z0
    reference = solve(M0, q0)
    np.testing.assert_allclose(result.z * col, reference.z, rtol=1e-8, atol=1e-10)


def test_degenerate_q_with_many_zeros():
    # Singular PSD M and a q built from a known solution z* >= 0: q_i = 0 wherever z*_i = 0
    # and (M z*)_i >= 0, so most q_i vanish and most ratio tests tie at zero.
    rng = np.random.default_rng(11)
    n = 120
    A = rng.standard_normal((n // 3, n))
    M = A.T @ A
    z_star = np.where(rng.random(n) < 0.2, rng.random(n), 0.0)
    Mz = M @ z_star
    q = np.where(z_star > 0, -Mz, np.where(Mz >= 0, 0.0, -Mz))
    assert np.mean(q == 0.0) > 0.3
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    assert result.error <= 1e-10
    assert result.pivots < 5 * n  # no cycling (a cycle runs to the 10_000 cap)


def test_sparse_q_with_positive_definite_m():
    rng = np.random.default_rng(14)
    n = 150
    M, q = psd_family(rng, n)
    q[rng.random(n) < 0.7] = 0.0
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    assert result.error <= 1e-10
    assert result.pivots < 5 * n


def test_secondary_ray_on_psd_is_a_certificate_of_infeasibility():
    # For copositive-plus M a secondary ray r satisfies r >= 0, M r >= 0, r^T M r = 0 and
    # q^T r < 0, which proves that no z >= 0 has M z + q >= 0.
    rng = np.random.default_rng(11)
    n = 120
    A = rng.standard_normal((n // 3, n))
    M = A.T @ A
    q = np.where(rng.random(n) < 0.7, 0.0, -np.abs(rng.standard_normal(n)))
    result = solve(M, q)
    assert result.status is LCPStatus.SECONDARY_RAY
    r = result.ray
    assert r.min() >= 0.0
    assert (M @ r).min() >= -1e-10
    assert abs(r @ M @ r) <= 1e-10
    assert q @ r < -1e-3


def test_degenerate_duplicated_rows():
    # Redundant contacts: every contact constraint appears three times, so M = E W E^T
    # has triplicated rows and columns and q triplicated entries (many ratio ties).
    rng = np.random.default_rng(12)
    m = 40
    G = rng.standard_normal((m, 2 * m))
    W = G @ G.T / m
    E = np.repeat(np.eye(m), 3, axis=0)
    M = E @ W @ E.T
    q = E @ rng.standard_normal(m)
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    assert result.error <= 1e-10
    assert result.pivots < 5 * M.shape[0]
    # the contact forces of each triplet add up to the unique force of the reduced LCP
    reduced = solve(W, E.T @ q / 3)
    np.testing.assert_allclose(E.T @ result.z, reduced.z, rtol=1e-8, atol=1e-9)


def test_degenerate_duplicated_rows_nonsymmetric():
    rng = np.random.default_rng(13)
    m = 30
    A = rng.standard_normal((m, m))
    B = rng.standard_normal((m, m))
    W = A @ A.T / m + 0.1 * np.eye(m) + (B - B.T) / np.sqrt(m)
    E = np.repeat(np.eye(m), 2, axis=0)
    M = E @ W @ E.T
    q = E @ rng.standard_normal(m)
    q[rng.random(2 * m) < 0.3] = 0.0
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED
    assert result.pivots < 5 * M.shape[0]


def test_zero_q_and_nonnegative_q_need_no_pivot():
    M = np.array([[0.0, 1.0], [-1.0, 0.0]])
    for q in ([0.0, 0.0], [1.0, 0.0]):
        result = solve(M, q)
        assert result.status is LCPStatus.SOLVED and result.pivots == 0
        np.testing.assert_array_equal(result.z, 0.0)


def test_empty_problem():
    result = lemke(np.zeros((0, 0)), np.zeros(0))
    assert result.status is LCPStatus.SOLVED and result.z.shape == (0,)


def test_refactorization_at_every_check_changes_nothing(monkeypatch):
    # Force a full refactorization from the data A after every pivot: the path (pivot
    # count) and the solution must be those of the pure rank-1 path.
    rng = np.random.default_rng(21)
    M, q = psd_family(rng, 150)
    reference = solve(M, q)
    monkeypatch.setattr(lcp.path, "_CHECK_EVERY", 1)
    monkeypatch.setattr(lcp.path, "_DRIFT_TOL", -1.0)
    calls = []
    original = lcp.dense._Tableau.refactor

    def counting_refactor(self, factor=None):
        calls.append(1)
        original(self, factor)

    monkeypatch.setattr(lcp.dense._Tableau, "refactor", counting_refactor)
    again = solve(M, q)
    assert len(calls) >= again.pivots - 1
    assert again.pivots == reference.pivots
    np.testing.assert_allclose(again.z, reference.z, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("n", [400, 1000])
def test_frictional_contact_lcp(n):
    M, q = contact_problem(n)
    n_c = n // 4
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED, result.message
    assert result.error <= 1e-12
    normal, friction = result.z[:n_c], result.z[n_c : 3 * n_c].reshape(2, n_c).sum(axis=0)
    assert np.all(friction <= 0.3 * normal + 1e-12)  # Coulomb cone (w_beta >= 0)
    assert 0.2 * n_c < np.count_nonzero(normal) < 0.8 * n_c  # a real contact zone
    # next increment: the punch goes 2 % deeper; warm start from this basis
    q_next = q.copy()
    q_next[:n_c] -= 0.02 * 0.025
    cold = solve(M, q_next)
    warm = solve(M, q_next, basis=result.basis)
    assert warm.status is LCPStatus.SOLVED and warm.pivots <= 0.1 * cold.pivots
    np.testing.assert_allclose(warm.z, cold.z, rtol=1e-9, atol=1e-12)


def test_end_of_degenerate_path_is_no_false_ray(monkeypatch):
    # On the contact LCP (n = 400) rounding leaves z0 at ~1e-18 instead of 0 where the
    # path ends, and the next entering column has no pivot: a false ray. Two safeguards
    # catch it: z0 leaves once it falls below 1e-9 of its first value, and a path that
    # ends with z0 still basic is completed to a complementary basis and verified.
    M, q = contact_problem(400)
    assert solve(M, q).status is LCPStatus.SOLVED
    # the z0 rule alone: with a tolerance no basis can meet, the path still ends on a
    # complementary basis (a numerical failure), not on a ray
    assert solve(M, q, tol=1e-300).status is LCPStatus.NUMERICAL_FAILURE
    monkeypatch.setattr(lcp.rules, "_Z0_RTOL", 0.0)
    completed = solve(M, q)
    assert completed.status is LCPStatus.SOLVED  # the completion alone
    # The trap is a matter of rounding: with some numpy/BLAS builds (those this suite was
    # first run with) z0 stays basic at ~1e-18 and the path ends on a secondary ray; with
    # others (numpy 2.5.5) it leaves the basis at its ratio test, one pivot later. Where
    # the completion cannot be accepted (tol), the path is reported as it ended (after
    # the repairs of its end, which no basis passes either: one of them, without the
    # shift, may pivot too).
    trapped = solve(M, q, tol=1e-300)
    if trapped.status is not LCPStatus.SECONDARY_RAY:  # no trap: z0 left the basis
        assert trapped.status is LCPStatus.NUMERICAL_FAILURE
        assert trapped.z0 == 0.0 and trapped.pivots >= completed.pivots + 1
        return
    # on the ray, at a point that solves the LCP up to z0
    assert trapped.ray is not None
    assert trapped.pivots == completed.pivots
    assert 0.0 < trapped.z0 <= 1e-15 * np.abs(q).max()
    assert trapped.error <= 1e-15
    # The completion made z basic in the one pair with neither member basic, and only the
    # completed basis solves the LCP (the basis as the path left it is singular).
    assert np.all(completed.basis.active >= trapped.basis.active)
    assert completed.basis.active.sum() == trapped.basis.active.sum() + 1
    direct = lemke(M, q, basis=completed.basis, max_pivots=0)
    assert direct.status is LCPStatus.SOLVED and direct.start == "warm: direct"
    as_left = lemke(M, q, basis=trapped.basis, max_pivots=0)
    assert as_left.status is not LCPStatus.SOLVED
    assert as_left.start.startswith("warm: fell back to cold (given basis unusable")


# ---------------------------------------------------------------------------------------
# Warm start
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def psd_1000():
    rng = np.random.default_rng(1000)
    M, q = psd_family(rng, 1000)
    return M, q, solve(M, q), rng


def test_warm_start_same_problem_is_direct(psd_1000):
    M, q, cold, _ = psd_1000
    assert cold.status is LCPStatus.SOLVED and cold.pivots > 300
    warm = solve(M, q, basis=cold.basis)
    assert warm.status is LCPStatus.SOLVED
    assert warm.pivots == 0 and warm.start == "warm: direct"
    np.testing.assert_allclose(warm.z, cold.z, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_warm_start_after_five_percent_change_of_q(psd_1000, seed):
    M, q, previous, _ = psd_1000
    rng = np.random.default_rng(seed)
    q_new = q + 0.05 * np.linalg.norm(q) / np.sqrt(q.size) * rng.standard_normal(q.size)
    cold = solve(M, q_new)
    warm = solve(M, q_new, basis=previous.basis)
    assert cold.status is LCPStatus.SOLVED and warm.status is LCPStatus.SOLVED
    assert warm.start == "warm: pivoted"
    assert warm.pivots <= 0.10 * cold.pivots, (warm.pivots, cold.pivots)
    np.testing.assert_allclose(warm.z, cold.z, rtol=1e-9, atol=1e-10)


def test_stale_and_unrelated_bases_give_the_correct_answer():
    rng = np.random.default_rng(5)
    n = 200
    M, q = psd_family(rng, n)
    reference = solve(M, q)
    other_M, other_q = psd_family(rng, n)
    bases = [
        LCPBasis(np.zeros(n, dtype=bool)),
        LCPBasis(np.ones(n, dtype=bool)),
        LCPBasis(rng.random(n) < 0.5),
        LCPBasis(~reference.basis.active),
        solve(other_M, other_q).basis,
    ]
    for basis in bases:
        warm = solve(M, q, basis=basis)
        assert warm.status is LCPStatus.SOLVED, warm.message
        np.testing.assert_allclose(warm.z, reference.z, rtol=1e-9, atol=1e-10)


def test_singular_or_hopeless_basis_falls_back_to_cold():
    # M has a zero diagonal entry: the basis {z_0} is singular, so it cannot be used.
    M = np.array([[0.0, 1.0, 0.0], [-1.0, 2.0, 0.0], [0.0, 0.0, 1.0]])
    q = np.array([1.0, -1.0, -1.0])
    reference = solve(M, q)
    assert reference.status is LCPStatus.SOLVED
    warm = solve(M, q, basis=LCPBasis([True, False, False]))
    assert warm.status is LCPStatus.SOLVED
    assert warm.start.startswith("warm: fell back to cold (given basis unusable")
    np.testing.assert_allclose(warm.z, reference.z, atol=1e-12)


def test_warm_start_on_an_infeasible_problem_still_reports_the_ray():
    M = np.array([[1.0, -1.0], [-1.0, 1.0]])
    for active in ([False, False], [True, False], [True, True]):
        result = solve(M, [-1, -1], basis=LCPBasis(active))
        assert result.status is LCPStatus.SECONDARY_RAY


def test_basis_of_the_wrong_size_or_type_is_refused():
    M, q = np.eye(3), -np.ones(3)
    with pytest.raises(ValueError, match="basis is for an LCP of size 2"):
        lemke(M, q, basis=LCPBasis([True, False]))
    with pytest.raises(TypeError, match="LCPBasis"):
        lemke(M, q, basis=[True, False, True])


# ---------------------------------------------------------------------------------------
# input checks
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("M", "q", "kwargs", "match"),
    [
        (np.ones((2, 3)), np.ones(2), {}, "M must be square"),
        (np.ones(3), np.ones(3), {}, "M must be a square matrix"),
        (np.eye(3), np.ones(2), {}, "shape mismatch: M is \\(3, 3\\) but q"),
        (np.eye(3), np.ones((3, 1)), {}, "q must be a vector"),
        (np.array([[1.0, np.nan], [0.0, 1.0]]), np.ones(2), {}, "M contains NaN or inf"),
        (np.eye(2), np.array([1.0, np.inf]), {}, "q contains NaN or inf"),
        (np.eye(2), np.ones(2), {"d": np.array([1.0, 0.0])}, "d must be positive"),
        (np.eye(2), np.ones(2), {"d": np.array([1.0, -2.0])}, "d must be positive"),
        (np.eye(2), np.ones(2), {"d": np.ones(3)}, "but d has shape"),
        (np.eye(2), np.ones(2), {"d": np.array([1.0, np.nan])}, "d contains NaN"),
        (np.eye(2), np.ones(2), {"tol": 0.0}, "tol must be positive"),
        (np.eye(2), np.ones(2), {"max_pivots": -1}, "max_pivots must be >= 0"),
        (np.eye(2), np.ones(2), {"atol": -1e-12}, "atol must be finite and non-negative"),
        (np.eye(2), np.ones(2), {"atol": [0.0, np.nan]}, "atol must be finite"),
        (np.eye(2), np.ones(2), {"atol": np.ones(3)}, "atol must be a scalar or a vector"),
        (np.array([["a", "b"], ["c", "d"]]), np.ones(2), {}, "M must be a real array"),
    ],
)
def test_input_checks(M, q, kwargs, match):
    with pytest.raises(ValueError, match=match):
        lemke(M, q, **kwargs)


def test_inputs_are_not_modified():
    rng = np.random.default_rng(8)
    M, q = psd_family(rng, 30)
    M_copy, q_copy = M.copy(), q.copy()
    solve(M, q)
    np.testing.assert_array_equal(M, M_copy)
    np.testing.assert_array_equal(q, q_copy)


# ---------------------------------------------------------------------------------------
# SOLVED is never returned with an error above the tolerance
# ---------------------------------------------------------------------------------------


def test_unreachable_tolerance_gives_numerical_failure_not_solved():
    rng = np.random.default_rng(9)
    failures = 0
    for n in (3, 20, 100):
        M, q = psd_family(rng, n)
        result = solve(M, q, tol=1e-300)  # check_invariants: SOLVED => error <= tol
        if result.error > 1e-300:
            assert result.status is LCPStatus.NUMERICAL_FAILURE
            assert "exceeds tol" in result.message
            with pytest.raises(LCPError, match="failed numerically"):
                result.raise_for_status()
            failures += 1
    assert failures >= 2


def test_ill_conditioned_problems_never_claim_a_bad_solution():
    rng = np.random.default_rng(10)
    for n in (6, 10, 14):
        hilbert = 1.0 / (np.arange(n)[:, None] + np.arange(n)[None, :] + 1.0)
        for _ in range(3):
            result = solve(hilbert, rng.standard_normal(n))  # invariants checked inside
            assert result.status in (LCPStatus.SOLVED, LCPStatus.NUMERICAL_FAILURE)


@pytest.mark.parametrize("sparse", [False, True])
def test_violation_below_the_rows_resolution_is_not_counted(sparse):
    """A row whose q is rounding noise: infeasible as given, solved within ``atol``.

    Row 2 has no terms (a gap that no force moves) and q_2 = -1e-14 beside gaps of
    1e-6 (the scale of a wall's LCP): no z makes w_2 >= 0, and 1e-14 is 1e-8 of the
    row's unit, so without a resolution the LCP is not solved. With ``atol`` 1e-13 on
    that row the solution of the other rows is accepted, and the reported w is the
    computed one; a resolution finer than the violation still refuses it.
    """
    n = 600 if sparse else 3  # the sparse path (revised method, direct warm start)
    M = np.eye(n)
    M[2, 2] = 0.0
    q = -np.linspace(1.0, 2.0, n) * 1e-6
    q[2] = -1e-14
    data = sp.csc_array(M) if sparse else M
    infeasible = lemke(data, q)
    assert infeasible.status is not LCPStatus.SOLVED
    atol = np.zeros(n)
    atol[2] = 1e-13
    solved = lemke(data, q, atol=atol)
    assert solved.status is LCPStatus.SOLVED
    assert solved.error == 0.0 and solved.row_error == 0.0
    expected = -q.copy()
    expected[2] = 0.0
    np.testing.assert_allclose(solved.z, expected, rtol=1e-15)
    assert solved.w[2] == q[2]  # the computed w, not the shrunk one
    warm = lemke(data, q, atol=atol, basis=solved.basis, max_pivots=0)
    assert warm.status is LCPStatus.SOLVED and warm.pivots == 0
    too_fine = lemke(data, q, atol=1e-15, basis=solved.basis)
    assert too_fine.status is not LCPStatus.SOLVED  # 1e-14 is beyond a 1e-15 resolution


def test_degenerate_basic_variable_leaves_the_basis():
    """A basic variable negative by rounding leaves; its complement enters at zero.

    The basis {z_1, z_2} gives z_2 = -1e-13 (clipped to zero, which leaves rows 1 and 2
    off by 1e-13: accepted, but the same small error every increment of an analysis).
    Without z_2 the basis solves row 1 exactly and w_2 = 1e-13 >= 0. Sparse M only; a
    variable clipped by a rounding (1e-15 of its rows' scale) stays.
    """
    M = np.array([[1.0, 1.0], [1.0, 2.0]])
    q = np.array([-1.0, -1.0 + 1e-13])
    both = LCPBasis(np.array([True, True]))
    result = lemke(sp.csc_array(M), q, basis=both)
    assert result.status is LCPStatus.SOLVED and result.pivots == 0
    assert result.degenerate_left == 1
    np.testing.assert_array_equal(result.basis.active, [True, False])
    assert result.z[1] == 0.0 and result.w[0] == 0.0 and result.w[1] > 0.0
    dense = lemke(M, q, basis=both)
    assert dense.status is LCPStatus.SOLVED and dense.degenerate_left == 0
    rounding = lemke(sp.csc_array(M), np.array([-1.0, -1.0 + 1e-15]), basis=both)
    assert rounding.status is LCPStatus.SOLVED and rounding.degenerate_left == 0


def test_direct_start_fails_only_through_its_degenerate_variables():
    """A basis whose clipped zero spoils the other rows beyond the tolerance still solves.

    The basis {z_1, z_2} gives z_2 = -1e-8: clipped, it leaves row 1 off by 1e-8 of its
    scale (the row tolerance is 1e-9). Without z_2 the basis is the solution, found by
    the direct start without a pivot (the closed-and-sticking start of a tall wall has
    thousands of such zero shear forces).
    """
    M = sp.csc_array(np.array([[1.0, 1.0], [1.0, 2.0]]))
    q = np.array([-1.0, -1.0 + 1e-8])
    result = lemke(M, q, basis=LCPBasis(np.array([True, True])))
    assert result.status is LCPStatus.SOLVED
    assert result.pivots == 0 and result.start == "warm: direct"
    assert result.degenerate_left == 1
    np.testing.assert_array_equal(result.basis.active, [True, False])
    np.testing.assert_allclose(result.z, [1.0, 0.0], rtol=0, atol=1e-15)


def test_basic_rows_are_refined_below_the_rows_resolution():
    """The refinement of the basic solution does not stop where the acceptance stops seeing.

    With a resolution far above the rounding, a basic point passes at once; its basic
    rows are still refined as far as without a resolution (an analysis integrates what
    is left there: a resting wall's joints closed by 1.9e-15 m a step).
    """
    data = np.load(Path(__file__).parent.parent / "data" / "block_lcps.npz")
    n = data["wall10_static_indptr"].size - 1
    block = sp.csr_array(
        (data["wall10_static_data"], data["wall10_static_indices"], data["wall10_static_indptr"]),
        shape=(n, n),
    )
    M, q = sp.csr_array(sp.block_diag([block] * 3)), np.tile(data["wall10_static_q"], 3)
    basis = lemke(M, q).basis
    exact = lemke(M, q, basis=basis)
    resolved = lemke(M, q, basis=basis, atol=1e-9)
    assert exact.start == resolved.start == "warm: direct"
    basic = resolved.basis.active
    assert np.abs(resolved.w[basic]).max() <= np.abs(exact.w[exact.basis.active]).max()


def test_pivot_cap_is_reported():
    U, q = murty(10)
    result = solve(U, q, max_pivots=100)
    assert result.status is LCPStatus.MAX_PIVOTS
    assert result.pivots == 100
    assert "pivot cap" in result.message
    assert repr(result).startswith("LCPResult(status=MAX_PIVOTS, n=10, pivots=100")


def test_result_message_and_repr_when_solved():
    result = solve(np.eye(2), [-1.0, 2.0])
    assert result.success and result.raise_for_status() is result
    assert result.message.startswith("LCP solved after 2 pivots (cold start)")  # z0, z_1
    np.testing.assert_allclose(result.z, [1.0, 0.0])
    assert "SOLVED" in repr(result) and repr(result.basis) == "LCPBasis(n=2, basic_z=1)"


# ---------------------------------------------------------------------------------------
# The sparse path (revised Lemke method)
# ---------------------------------------------------------------------------------------


def rigid_block_lcp(blocks, contacts, mu=0.6, gravity=1.0):
    """Stewart-Trinkle LCP (force-based, 2D) of rigid blocks in frictional contact.

    Args:
        blocks: Rectangles ``(x0, x1, y0, y1)``; density 1, so mass = area, and the
            pseudo-mass A of a block is ``diag(m, m, m (w^2 + h^2) / 12)``.
        contacts: ``(point_body, segment_body, x, y, nx, ny)`` per contact pair, body -1
            being the fixed base; n points from the segment body to the point body.
        mu: Friction coefficient of every pair.
        gravity: Weight per unit mass (downwards).

    Returns:
        ``(M, q, base_pairs, weight)``: the sparse M (CSR) and q of
        ``z = (p_k, tau1_k, tau2_k, lam_k)``, a mask of the pairs on the base and the
        total weight.
    """
    blocks = np.asarray(blocks, dtype=float)
    n_bodies = blocks.shape[0]
    width = blocks[:, 1] - blocks[:, 0]
    height = blocks[:, 3] - blocks[:, 2]
    centre = np.column_stack(((blocks[:, 0] + blocks[:, 1]) / 2, (blocks[:, 2] + blocks[:, 3]) / 2))
    mass = width * height
    inertia = mass * (width**2 + height**2) / 12.0
    inv_mass = np.column_stack((1.0 / mass, 1.0 / mass, 1.0 / inertia)).ravel()
    rows, cols, vals = [], [], []
    for k, (point_body, segment_body, x, y, nx, ny) in enumerate(contacts):
        tx, ty = -ny, nx
        for body, sign in ((point_body, 1.0), (segment_body, -1.0)):
            if body < 0:
                continue  # the fixed base
            dx, dy = x - centre[body, 0], y - centre[body, 1]
            for row, (ax, ay) in ((2 * k, (nx, ny)), (2 * k + 1, (tx, ty))):
                rows += [row] * 3
                cols += [3 * body, 3 * body + 1, 3 * body + 2]
                vals += [sign * ax, sign * ay, sign * (ay * dx - ax * dy)]
    n_pairs = len(contacts)
    G = sp.csr_array((vals, (rows, cols)), shape=(2 * n_pairs, 3 * n_bodies))
    force = np.column_stack((np.zeros(n_bodies), -gravity * mass, np.zeros(n_bodies))).ravel()
    free_gap = G @ (inv_mass * force)  # b = g0 + G A^-1 F with g0 = 0 (touching)
    W = G @ sp.diags_array(inv_mass) @ G.T
    k = np.arange(n_pairs)
    ones = np.ones(n_pairs)

    def coo(values, i, j, shape):
        return sp.csr_array(
            (np.concatenate(values), (np.concatenate(i), np.concatenate(j))), shape=shape
        )

    # P: (normal, tangential) force of pair k from z: p = z_4k, t = z_4k+2 - z_4k+1
    P = coo((ones, -ones, ones), (2 * k, 2 * k + 1, 2 * k + 1), (4 * k, 4 * k + 1, 4 * k + 2),
            (2 * n_pairs, 4 * n_pairs))  # fmt: skip
    S = P.T.tocsr()  # rows 4k, 4k+1, 4k+2 of M are (W P)[2k], -(W P)[2k+1], (W P)[2k+1]
    E = coo(
        (ones, ones, mu * ones, -ones, -ones),
        (4 * k + 1, 4 * k + 2, 4 * k + 3, 4 * k + 3, 4 * k + 3),
        (4 * k + 3, 4 * k + 3, 4 * k, 4 * k + 1, 4 * k + 2),
        (4 * n_pairs, 4 * n_pairs),
    )
    M = sp.csr_array(S @ W @ P + E)
    q = S @ free_gap  # (b_n, -b_t, b_t, 0) per pair
    base_pairs = np.array([c[1] < 0 for c in contacts])
    return M, q, base_pairs, float(gravity * mass.sum())


def block_stack_lcp(m, mu=0.6):
    """A stack of m blocks 1 x 0.5 on the base; two corner contacts per interface."""
    blocks = [(0.0, 1.0, 0.5 * i, 0.5 * (i + 1)) for i in range(m)]
    contacts = [(i, i - 1, x, 0.5 * i, 0.0, 1.0) for i in range(m) for x in (0.0, 1.0)]
    return rigid_block_lcp(blocks, contacts, mu)


def brick_wall_lcp(n_rows, n_columns, mu=0.6, length=1.0, height=0.5):
    """A running-bond wall on the base: bed joints and head joints, two corners each.

    Even rows hold ``n_columns`` bricks, odd rows are offset by half a brick (a half
    brick at each end). All blocks touch exactly; W is singular (redundant contacts).
    """
    blocks, row_of = [], []
    for r in range(n_rows):
        if r % 2 == 0:
            edges = np.arange(n_columns + 1) * length
        else:
            inner = (np.arange(n_columns) + 0.5) * length
            edges = np.concatenate(([0.0], inner, [n_columns * length]))
        for x0, x1 in itertools.pairwise(edges):
            blocks.append((x0, x1, r * height, (r + 1) * height))
            row_of.append(r)
    row_of = np.array(row_of)
    contacts = []
    for b, (x0, x1, y0, y1) in enumerate(blocks):
        r = row_of[b]
        if r == 0:
            below = [(-1, 0.0, n_columns * length)]
        else:
            below = [(c, *blocks[c][:2]) for c in np.flatnonzero(row_of == r - 1)]
        for c, u0, u1 in below:
            lo, hi = max(x0, u0), min(x1, u1)
            if hi - lo > 1e-9 * length:  # bed joint: both ends of the overlap
                contacts += [(b, c, lo, y0, 0.0, 1.0), (b, c, hi, y0, 0.0, 1.0)]
        if b + 1 < len(blocks) and row_of[b + 1] == r:  # head joint with the right neighbour
            contacts += [(b + 1, b, x1, y0, 1.0, 0.0), (b + 1, b, x1, y1, 1.0, 0.0)]
    return rigid_block_lcp(blocks, contacts, mu)


def sparse_psd(n, seed, nonsymmetric=False):
    """``M = B B^T + 0.05 I`` with a sparse random B (+ a sparse skew part), q normal."""
    rng = np.random.default_rng(seed)
    B = sp.random_array((n, n), density=4.0 / n, rng=rng, format="csr")
    M = B @ B.T + 0.05 * sp.eye_array(n)
    if nonsymmetric:
        C = sp.random_array((n, n), density=2.0 / n, rng=rng, format="csr")
        M = M + C - C.T
    return sp.csr_array(M), rng.standard_normal(n)


def solve_sparse(M, q, **kwargs) -> LCPResult:
    result = lemke(M, q, **kwargs)
    check_invariants(result, M, q)
    return result


@pytest.fixture
def revised(monkeypatch):
    """Send every sparse problem to the revised method (no densifying of small ones)."""
    monkeypatch.setattr(lcp.driver, "SPARSE_CROSSOVER", 0)


@pytest.mark.parametrize("name", sorted(SICONOS_EXPECTED))
@pytest.mark.parametrize("fmt", ["csr", "csc", "coo"])
def test_sparse_matches_dense_on_siconos(revised, name, fmt):
    M, q = read_siconos(SICONOS_DIR / name)
    dense = solve(M, q)
    result = solve_sparse(sp.csr_array(M).asformat(fmt), q)
    assert result.status is dense.status, result.message
    if dense.status is LCPStatus.SOLVED:
        np.testing.assert_allclose(result.z, dense.z, rtol=1e-9, atol=1e-9)
    else:
        assert result.ray is not None and np.abs(result.ray).max() == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("n", "nonsymmetric"), [(300, False), (2000, False), (300, True), (1000, True)]
)
def test_sparse_random_problems_match_dense(revised, n, nonsymmetric):
    M, q = sparse_psd(n, seed=n + nonsymmetric, nonsymmetric=nonsymmetric)
    result = solve_sparse(M, q)
    assert result.status is LCPStatus.SOLVED, result.message
    assert result.error <= 1e-12
    dense = solve(M.toarray(), q)
    assert result.pivots == dense.pivots  # same path: the same rules, no ties here
    np.testing.assert_allclose(result.z, dense.z, rtol=1e-9, atol=1e-11)


def test_sparse_refactorization_after_every_pivot_changes_nothing(revised, monkeypatch):
    M, q = sparse_psd(600, seed=3)
    reference = solve_sparse(M, q)
    monkeypatch.setattr(lcp.sparse, "_SPARSE_REFACTOR_EVERY", 1)
    again = solve_sparse(M, q)
    assert again.pivots == reference.pivots
    np.testing.assert_allclose(again.z, reference.z, rtol=1e-10, atol=1e-12)


def test_small_sparse_problem_is_densified():
    M, q = sparse_psd(100, seed=4)
    assert q.size < lcp.SPARSE_CROSSOVER
    result = solve_sparse(M, q)
    dense = solve(M.toarray(), q)
    assert result.pivots == dense.pivots
    np.testing.assert_allclose(result.z, dense.z, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(
    ("problem", "size"),
    [(block_stack_lcp, (60,)), (brick_wall_lcp, (4, 5)), (brick_wall_lcp, (10, 10))],
)
def test_degenerate_rigid_block_lcps(revised, problem, size):
    M, q, base_pairs, weight = problem(*size)
    assert np.mean(q == 0.0) > 0.5  # touching blocks: most free gaps vanish
    result = solve_sparse(M, q)
    assert result.status is LCPStatus.SOLVED, result.message
    assert result.error <= result.tol
    assert abs(result.z @ result.w) <= 1e-12 * max(1.0, np.abs(result.z).max())
    normal = result.z[0::4]
    assert normal.min() >= 0.0
    # the base carries the weight: sum of the normal forces on the base pairs
    assert normal[base_pairs].sum() == pytest.approx(weight, rel=1e-8)


def test_degenerate_wall_warm_start(revised):
    M, q, base_pairs, weight = brick_wall_lcp(10, 10)
    cold = solve_sparse(M, q)
    same = solve_sparse(M, q, basis=cold.basis)
    assert same.status is LCPStatus.SOLVED and same.start == "warm: direct"
    assert same.pivots == 0
    heavier = solve_sparse(M, 1.02 * q, basis=cold.basis)  # 2 % more weight: same basis
    assert heavier.status is LCPStatus.SOLVED and heavier.pivots == 0
    assert heavier.z[0::4][base_pairs].sum() == pytest.approx(1.02 * weight, rel=1e-8)


@pytest.mark.parametrize("seed", [1, 2])
def test_sparse_warm_start_after_a_small_change_of_q(revised, seed):
    M, q = sparse_psd(2000, seed=20)
    previous = solve_sparse(M, q)
    rng = np.random.default_rng(seed)
    q_new = q + 0.02 * np.linalg.norm(q) / np.sqrt(q.size) * rng.standard_normal(q.size)
    cold = solve_sparse(M, q_new)
    warm = solve_sparse(M, q_new, basis=previous.basis)
    assert cold.status is LCPStatus.SOLVED and warm.status is LCPStatus.SOLVED
    assert warm.start == "warm: pivoted"
    assert warm.pivots <= 0.1 * cold.pivots, (warm.pivots, cold.pivots)
    np.testing.assert_allclose(warm.z, cold.z, rtol=1e-9, atol=1e-10)


def test_sparse_stale_and_unrelated_bases(revised):
    M, q = sparse_psd(400, seed=6)
    reference = solve_sparse(M, q)
    rng = np.random.default_rng(6)
    for active in (np.ones(400, bool), rng.random(400) < 0.5, ~reference.basis.active):
        warm = solve_sparse(M, q, basis=LCPBasis(active))
        assert warm.status is LCPStatus.SOLVED, warm.message
        np.testing.assert_allclose(warm.z, reference.z, rtol=1e-9, atol=1e-10)


def test_sparse_secondary_ray_is_a_certificate_of_infeasibility(revised):
    rng = np.random.default_rng(11)
    n = 600
    B = sp.random_array((n, n // 3), density=0.02, rng=rng, format="csr")
    M = sp.csr_array(B @ B.T)  # singular PSD
    q = np.where(rng.random(n) < 0.7, 0.0, -np.abs(rng.standard_normal(n)))
    result = solve_sparse(M, q)
    assert result.status is LCPStatus.SECONDARY_RAY, result.message
    r = result.ray
    assert r.min() >= 0.0 and np.abs(r).max() == pytest.approx(1.0)
    assert (M @ r).min() >= -1e-10
    assert abs(r @ (M @ r)) <= 1e-10
    assert q @ r < -1e-3


@pytest.mark.parametrize(
    ("M", "q", "match"),
    [
        (sp.csr_array(np.ones((2, 3))), np.ones(2), "M must be square"),
        (sp.eye_array(3, format="csr"), np.ones(2), "shape mismatch: M is \\(3, 3\\) but q"),
        (sp.csr_array(np.array([[1.0, np.nan], [0.0, 1.0]])), np.ones(2), "M contains NaN or inf"),
        (sp.eye_array(2, format="csc"), np.array([1.0, np.inf]), "q contains NaN or inf"),
        (sp.eye_array(2, dtype=complex, format="csr"), np.ones(2), "M must be a real array"),
    ],
)
def test_sparse_input_checks(M, q, match):
    with pytest.raises(ValueError, match=match):
        lemke(M, q)


# ---------------------------------------------------------------------------------------
# Robustness (false SOLVED on row-scaled problems, degenerate duplicates, spurious
# failures, overflow, complex input, BLAS threads)
# ---------------------------------------------------------------------------------------


def per_row_violation(M: np.ndarray, q: np.ndarray, z: np.ndarray) -> float:
    """Independent check of a solution, every row in its own scale.

    With ``s_i = max(|q_i|, sum_j |M_ij| z_j)`` and ``w = M z + q``: the largest of
    ``-w_i / s_i`` (feasibility), ``min(z_i, |w_i|) / s_i`` (complementarity, z in the
    unscaled units of these problems) and ``min(u_i, |w_i| / s_i)`` with
    ``u_i = max_k |M_ki| z_i / s_k`` (complementarity, scale-free).
    """
    assert np.all(z >= 0.0)
    w = M @ z + q
    terms = np.abs(M) * z[None, :]
    scale = np.maximum(np.abs(q), terms.sum(axis=1))
    assert np.all(scale > 0.0)
    share = (terms / scale[:, None]).max(axis=0)
    return float(
        max(
            (-w / scale).max(),
            (np.minimum(z, np.abs(w)) / scale).max(),
            np.minimum(share, np.abs(w) / scale).max(),
        )
    )


def row_scaled_problem(seed: tuple, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """``D M, D q`` with ``D = 10^U(-4, 4)`` per row, n ~ U{20..100}.

    ``kind``: ``"psd"`` (``A A^T / n + 1e-6 I``) or ``"triangular"`` (a permuted
    triangular P-matrix with off-diagonal ``10 N(0, 1) / sqrt(n)``).
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 101))
    if kind == "psd":
        A = rng.standard_normal((n, n))
        M = A @ A.T / n + 1e-6 * np.eye(n)
    else:
        U = np.triu(10.0 * rng.standard_normal((n, n)) / np.sqrt(n), 1)
        U += np.diag(rng.uniform(0.5, 2.0, n))
        perm = rng.permutation(n)
        M = U[np.ix_(perm, perm)]
    q = rng.standard_normal(n)
    D = 10.0 ** rng.uniform(-4, 4, n)
    return D[:, None] * M, D * q


# (seed, kind) of row-scaled problems that the solver before the per-row acceptance
# returned as SOLVED with a row violated by 1e-5 to 100 % of its own scale
FALSE_SOLVED_BEFORE = [
    ((7, 8), "psd"),
    ((7, 46), "psd"),
    ((11, 70), "triangular"),
    ((11, 153), "triangular"),
    ((11, 156), "triangular"),
    ((11, 158), "triangular"),
    ((11, 178), "triangular"),
]


@pytest.mark.parametrize(("seed", "kind"), FALSE_SOLVED_BEFORE)
def test_row_scaled_problem_is_solved_in_every_row(seed, kind):
    M, q = row_scaled_problem(seed, kind)
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED, result.message
    assert per_row_violation(M, q, result.z) <= 1e-9
    assert result.row_error <= result.row_tol


def test_row_scaled_sample_has_no_false_solved():
    solved = 0
    for k in range(60):
        M, q = row_scaled_problem((12, k), ("psd", "triangular")[k % 2])
        result = solve(M, q)
        if result.status is LCPStatus.SOLVED:
            solved += 1
            assert per_row_violation(M, q, result.z) <= 1e-8, (k, result)
    assert solved >= 55


def psd_with_duplicates(seed: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``G G^T / m`` (G: m x 2m) with m / 5 rows and columns duplicated, ``+ 1e-9 I``."""
    rng = np.random.default_rng(seed)
    G = rng.standard_normal((m, 2 * m))
    W = G @ G.T / m
    index = np.concatenate((np.arange(m), rng.choice(m, m // 5, replace=False)))
    M = W[np.ix_(index, index)] + 1e-9 * np.eye(index.size)
    return M, rng.standard_normal(m)[index]


@pytest.mark.parametrize(("seed", "m"), [(31, 300), (32, 300), (33, 50), (34, 100), (35, 150)])
def test_psd_with_duplicated_rows_and_a_tiny_regularization(seed, m):
    # The duplicates differ only by the 1e-9 I: the solution needs both members of a
    # pair basic; ending with one of them leaves w = -1e-9 z in the other (before:
    # NUMERICAL_FAILURE with error ~2e-10 against tol ~6e-12 on every such problem).
    M, q = psd_with_duplicates(seed, m)
    result = solve(M, q)
    assert result.status is LCPStatus.SOLVED, result.message
    assert result.error <= 1e-14
    assert per_row_violation(M, q, result.z) <= 1e-9


def test_copositive_plus_family_has_no_numerical_failure():
    # skew-symmetric plus positive semidefinite, n = 40, condition number about 80
    rng = np.random.default_rng(41)
    n = 40
    for _ in range(300):
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, n))
        P = A @ A.T / n
        eigenvalues = np.linalg.eigvalsh(P)
        c = max(0.0, (eigenvalues[-1] - 80.0 * eigenvalues[0]) / 79.0)
        M = P + (B - B.T) / np.sqrt(n) + c * np.eye(n)
        q = rng.standard_normal(n)
        result = solve(M, q)
        assert result.status is LCPStatus.SOLVED, result.message
        assert per_row_violation(M, q, result.z) <= 1e-9


@pytest.mark.parametrize("size", [1e200, 1e300, 1e-200])
def test_huge_and_tiny_q_do_not_overflow(size):
    rng = np.random.default_rng(51)
    M, q = psd_family(rng, 30)
    reference = lemke(M, q)
    result = lemke(M, size * q)
    assert result.status is LCPStatus.SOLVED, result.message
    assert np.isfinite(result.error) and np.isfinite(result.tol)
    np.testing.assert_allclose(result.z / size, reference.z, rtol=1e-10, atol=1e-12)
    assert np.all(np.isfinite(result.w))


@pytest.mark.parametrize(
    ("M", "q", "kwargs", "name"),
    [
        (np.eye(2) * (1 + 1j), np.ones(2), {}, "M"),
        (np.eye(2), np.array([1.0, 1j]), {}, "q"),
        (np.eye(2), np.array([-1.0 + 0j, 1.0]), {}, "q"),  # complex dtype, real values
        ([[1.0, 0.0], [0.0, 1j]], [1.0, 1.0], {}, "M"),  # nested lists
        (np.eye(2), -np.ones(2), {"d": np.array([1.0, 1.0 + 1j])}, "d"),
        (sp.eye_array(2, dtype=complex, format="csr"), np.ones(2), {}, "M"),
    ],
)
def test_complex_input_is_a_type_error(M, q, kwargs, name):
    with pytest.raises(TypeError, match=f"{name} must be a real array"):
        lemke(M, q, **kwargs)


def test_blas_thread_setting_is_restored():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    before = [info["num_threads"] for info in threadpoolctl.threadpool_info()]
    rng = np.random.default_rng(61)
    M, q = psd_family(rng, 200)
    assert solve(M, q).status is LCPStatus.SOLVED
    assert [info["num_threads"] for info in threadpoolctl.threadpool_info()] == before
