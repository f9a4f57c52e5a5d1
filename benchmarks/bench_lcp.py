"""Benchmark of the bundled Lemke solver ``dda_fenicsx.lcp.lemke``, against a target.

Prints one table for n = 100, 500, 1000, 2000 (``--sizes``) over three families:

``psd``
    ``M = A A^T / n + 0.05 I`` with A standard normal and q standard normal: the family
    on which Siconos' C lexicographic Lemke (the reference implementation in nonsmooth
    mechanics, built and run on this machine type) took 0.33 s at n = 1000 (~506 pivots)
    and 2.9 s at n = 2000 (~1052 pivots). The target is 1.5x faster than that:
    <= 0.22 s at n = 1000 and <= 1.9 s at n = 2000, with the time per pivot within 3x of
    one rank-1 update of an n x n array.
``contact``
    A genuine frictional contact increment, solved as the Stewart-Trinkle LCP (docs/method.md,
    section 6, force-based condensation). An elastic strip 1 x 0.25 (P1 triangles, plane strain,
    E = 1, nu = 0.3; ``nx = n_c - 1`` cells along the top, ``min(16, nx // 4)`` layers)
    is fixed at its bottom and indented on its top by a rigid parabolic punch (radius 1)
    that moves down by 10 % of the strip height and sideways by half of that; about 37 %
    of the top is in contact, partly sticking, partly slipping. Each of the
    ``n_c = n / 4`` top nodes is a contact with unknowns
    ``z = (lambda_n, lambda_t+, lambda_t-, beta)``: normal force, the two friction
    directions +x/-x, and the slip magnitude. With the compliance ``C = K^-1`` of the
    top nodes (K the FE stiffness with the bottom fixed), the normal-gap rows
    ``G_n u = -u_y`` and the friction rows ``D = [G_t; -G_t]``, ``G_t u = u_x``, the
    Delassus operator is ``W = G C G^T`` with ``G = [G_n; D]`` and the LCP is::

        w_n    = g0 - delta + W_nn l_n + W_nD l_t                >= 0  _|_ l_n  >= 0
        w_t    = D c        + W_Dn l_n + W_DD l_t + E beta       >= 0  _|_ l_t  >= 0
        w_beta =              mu l_n   - E^T l_t                 >= 0  _|_ beta >= 0

    (``g0`` the punch profile, ``c = -s`` the punch slip, ``mu = 0.3``, E the 0/1 matrix
    summing the two friction rows of a contact). M is non-symmetric and copositive, with
    pairs of opposite rows in D (degenerate); Lemke's method solves it (Anitescu & Potra).
``nonsym``
    Non-symmetric positive definite ``M = A A^T / n + 0.05 I + (B - B^T) / sqrt(n)``.

Columns: pivots, wall time (best of ``--repeat``), error ``||min(z, w)|| / max(1, ||q||)``
and the time per pivot divided by the time of one ``dger`` rank-1 update of an n x n
Fortran array (back to back, best of 20). Comparators, each run once:

* PyPI ``lemkelcp`` 0.1 (pure Python). As published it fails on Python 3 at its first
  pivot (``self.wPos = range(n)`` is then immutable); it is run as published, and with
  that one line patched (``list(range(n))``) to time its algorithm. Skipped above
  ``--lemkelcp-max-n``.
* ``quadprog`` (dense Goldfarb-Idnani QP) on the symmetric family, as
  ``min 1/2 z^T M z + q^T z, z >= 0``. Skipped above ``--qp-max-n``.

Then a warm-start table (q changed by 5 %) and the textbook cases for both Lemke codes.

``--sparse`` prints instead the table of the sparse path (revised Lemke method) on
rigid-block brick walls (``--walls``, rows x columns; the generator is the test suite's
``brick_wall_lcp``: running bond on a fixed base, all blocks touching, gravity down,
mu = 0.6, Stewart-Trinkle LCP with 4 unknowns per contact pair): n, nnz, cold pivots and
time, then warm starts from the cold basis after a 1 % change of q, once uniform (2 %
more weight) and once non-uniform (1 % noise on the nonzero free gaps, capped at
``--noisy-max-pivots``: on the 410-block wall that path exceeds 15,000 pivots), and the
error.

Usage::

    python benchmarks/bench_lcp.py [--sizes 100 500 1000 2000] [--repeat 3]
        [--families psd contact nonsym] [--lemkelcp-max-n 2000] [--qp-max-n 2000]
    python benchmarks/bench_lcp.py --sparse [--walls 3x4 10x10 20x20]

Needs numpy and scipy; the comparators need ``pip install lemkelcp quadprog`` and are
reported as "not installed" without them.

Timings are taken in the default environment: the script does not set
``OMP_NUM_THREADS`` / ``OPENBLAS_NUM_THREADS`` (it prints them and the BLAS thread pools
first). :func:`~dda_fenicsx.lcp.lemke` limits BLAS to one thread during a solve itself
(threadpoolctl), so its timings need no pinning; the dger reference and the comparators
run with the default threading.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import blas

try:
    from dda_fenicsx.lcp import _ONE_BLAS_THREAD_MIN_N, LCPStatus, lemke
except ImportError:  # a source checkout that is not installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from dda_fenicsx.lcp import _ONE_BLAS_THREAD_MIN_N, LCPStatus, lemke

SICONOS_ANCHOR = {1000: (0.33, 506), 2000: (2.9, 1052)}  # seconds, pivots of Siconos' Lemke
TARGET_SPEEDUP = 1.5
TARGET_DGER_RATIO = 3.0


# ---------------------------------------------------------------------------------------
# problem families
# ---------------------------------------------------------------------------------------


def psd_problem(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    return A @ A.T / n + 0.05 * np.eye(n), rng.standard_normal(n)


def nonsym_problem(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, n))
    M = A @ A.T / n + 0.05 * np.eye(n) + (B - B.T) / np.sqrt(n)
    return M, rng.standard_normal(n)


def plane_strain_stiffness(
    nx: int, ny: int, width: float, height: float, young: float = 1.0, poisson: float = 0.3
) -> tuple[sp.csc_matrix, np.ndarray]:
    """P1 plane-strain stiffness of a ``width x height`` strip, nx x ny cells, 2 triangles each.

    Nodes are numbered column by column (y fastest), so K is banded. Returns K (2 DOFs
    per node, x then y) and the node coordinates.
    """
    X, Y = np.meshgrid(np.linspace(0, width, nx + 1), np.linspace(0, height, ny + 1), indexing="ij")
    coords = np.column_stack((X.ravel(), Y.ravel()))
    i, j = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"))
    n00, n10 = i * (ny + 1) + j, (i + 1) * (ny + 1) + j
    n11, n01 = n10 + 1, n00 + 1
    tris = np.concatenate((np.column_stack((n00, n10, n11)), np.column_stack((n00, n11, n01))))
    lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))
    mu = young / (2 * (1 + poisson))
    D = np.array([[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]])
    x, y = coords[tris, 0], coords[tris, 1]
    b = np.stack((y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]), axis=1)
    c = np.stack((x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]), axis=1)
    twice_area = np.einsum("ek,ek->e", x, b)
    B = np.zeros((tris.shape[0], 3, 6))
    B[:, 0, 0::2] = b
    B[:, 1, 1::2] = c
    B[:, 2, 0::2] = c
    B[:, 2, 1::2] = b
    B /= twice_area[:, None, None]
    Ke = 0.5 * twice_area[:, None, None] * np.einsum("eki,kl,elj->eij", B, D, B)
    dofs = np.stack((2 * tris, 2 * tris + 1), axis=2).reshape(-1, 6)
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    size = 2 * coords.shape[0]
    return sp.csc_matrix((Ke.ravel(), (rows, cols)), shape=(size, size)), coords


def contact_problem(n: int, mu: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Stewart-Trinkle frictional contact LCP of a punch on an elastic strip (see top)."""
    if n % 4:
        raise ValueError("the contact family needs n divisible by 4")
    n_c = n // 4
    nx = n_c - 1
    height = 0.25
    K, coords = plane_strain_stiffness(nx, max(2, min(16, nx // 4)), 1.0, height)
    top = np.flatnonzero(np.isclose(coords[:, 1], height))
    top = top[np.argsort(coords[top, 0])]
    bottom = np.flatnonzero(np.isclose(coords[:, 1], 0.0))
    fixed = np.zeros(K.shape[0], dtype=bool)
    fixed[2 * bottom] = fixed[2 * bottom + 1] = True
    free = np.flatnonzero(~fixed)
    position = np.full(K.shape[0], -1)
    position[free] = np.arange(free.size)
    top_dofs = np.concatenate((2 * top, 2 * top + 1))  # u_x of all, then u_y of all
    unit = np.zeros((free.size, top_dofs.size))
    unit[position[top_dofs], np.arange(top_dofs.size)] = 1.0
    compliance = spla.splu(K[free][:, free].tocsc()).solve(unit)[position[top_dofs]]
    compliance = 0.5 * (compliance + compliance.T)  # C = K^-1 on (u_x, u_y) of the top
    eye = np.eye(n_c)
    zero = np.zeros((n_c, n_c))
    G = np.block([[zero, -eye], [eye, zero], [-eye, zero]])  # rows: n, t+, t-
    W = G @ compliance @ G.T
    E = np.vstack((eye, eye))  # sums the two friction rows of a contact
    M = np.zeros((n, n))
    M[: 3 * n_c, : 3 * n_c] = W
    M[n_c : 3 * n_c, 3 * n_c :] = E
    M[3 * n_c :, :n_c] = mu * eye
    M[3 * n_c :, n_c : 3 * n_c] = -E.T
    x = coords[top, 0]
    indentation = 0.1 * height
    slip = 0.5 * indentation
    gap0 = (x - 0.5) ** 2 / 2.0  # punch of radius 1 centred on the strip
    q = np.concatenate((gap0 - indentation, -slip * np.ones(n_c), slip * np.ones(n_c), 0 * x))
    return M, q


FAMILIES: dict[str, tuple[Callable[[int], tuple[np.ndarray, np.ndarray]], bool]] = {
    "psd": (lambda n: psd_problem(n, seed=n), True),
    "contact": (contact_problem, False),
    "nonsym": (lambda n: nonsym_problem(n, seed=7 * n), False),
}


# ---------------------------------------------------------------------------------------
# measurements
# ---------------------------------------------------------------------------------------


def lcp_error(M: np.ndarray, q: np.ndarray, z: np.ndarray | None) -> float:
    if z is None:
        return float("nan")
    z = np.maximum(z, 0.0)
    return float(np.linalg.norm(np.minimum(z, M @ z + q)) / max(1.0, np.linalg.norm(q)))


def blas_environment() -> str:
    """One line on the BLAS threading the timings ran with (the default environment)."""
    variables = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    settings = ", ".join(f"{name}={os.environ.get(name, 'unset')}" for name in variables)
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        pools = "threadpoolctl not installed"
    else:
        pools = "; ".join(
            f"{info['internal_api']} {Path(info['filepath']).name}: {info['num_threads']} threads"
            for info in threadpool_info()
            if info["user_api"] == "blas"
        )
    return (
        f"BLAS: default environment, not pinned by this script ({settings}; {pools}); "
        f"lemke itself runs its pivots on one BLAS thread (threadpoolctl) for n >= "
        f"{_ONE_BLAS_THREAD_MIN_N}, the comparators and dger timings use the default"
    )


def dger_time(n: int, repeat: int = 20) -> float:
    """Best time of one in-place rank-1 update (scipy BLAS dger) of an n x n array."""
    rng = np.random.default_rng(0)
    A = np.asfortranarray(rng.standard_normal((n, n)))
    x, y = rng.standard_normal(n), rng.standard_normal(n)
    best = np.inf
    for _ in range(repeat + 3):
        start = time.perf_counter()
        blas.dger(1e-12, x, y, a=A, overwrite_a=True)
        best = min(best, time.perf_counter() - start)
    return best


def settle() -> None:
    """Let the idle BLAS threads of the data generation go to sleep before timing."""
    time.sleep(0.05)


def time_lemke(M: np.ndarray, q: np.ndarray, repeat: int, **kwargs) -> tuple:
    best, result = np.inf, None
    for _ in range(repeat):
        settle()
        start = time.perf_counter()
        result = lemke(M, q, **kwargs)
        best = min(best, time.perf_counter() - start)
    return result, best


def lemkelcp_module():
    try:
        from lemkelcp import lemkelcp as module  # the package re-exports a submodule
    except ImportError:
        return None
    return module


FOOTNOTES: dict[str, str] = {}


def footnote(text: str) -> str:
    """Short mark for a long message, printed under the table."""
    return FOOTNOTES.setdefault(text, f"[{len(FOOTNOTES) + 1}]")


def run_lemkelcp(M: np.ndarray, q: np.ndarray, patched: bool, max_iter: int) -> str:
    module = lemkelcp_module()
    if module is None:
        return "not installed"
    settle()
    start = time.perf_counter()
    try:
        tableau = module.lemketableau(M, q, max_iter)
        if patched:
            tableau.wPos, tableau.zPos = list(tableau.wPos), list(tableau.zPos)
        z, code, text = tableau.lemkeAlgorithm()
    except Exception as exc:  # noqa: BLE001 - report whatever the comparator does
        return f"fails {footnote(f'{type(exc).__name__}: {exc}')}"
    elapsed = time.perf_counter() - start
    if code != 0:
        return f"{text} ({elapsed:.2f} s)"
    return f"{elapsed:.3f} s, err {lcp_error(M, q, z):.1e}"


def run_quadprog(M: np.ndarray, q: np.ndarray) -> str:
    try:
        import quadprog
    except ImportError:
        return "not installed"
    settle()
    start = time.perf_counter()
    try:
        z = quadprog.solve_qp(M, -q, np.eye(q.size), np.zeros(q.size), 0)[0]
    except ValueError as exc:
        return f"fails {footnote(f'quadprog: {exc}')}"
    elapsed = time.perf_counter() - start
    return f"{elapsed:.3f} s, err {lcp_error(M, q, z):.1e}"


# ---------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------


def brick_wall_lcp(n_rows: int, n_columns: int):
    """The test suite's rigid-block wall LCP (tests/unit/test_lcp.py), as (M, q, base, weight)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "tests" / "test_lcp.py"
    spec = importlib.util.spec_from_file_location("test_lcp", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.brick_wall_lcp(n_rows, n_columns)


def sparse_table(walls: list[str], noisy_cap: int) -> int:
    """Markdown table of the sparse path on brick walls (see the module docstring)."""
    print(
        "| wall | blocks | n | nnz(M) | cold pivots | cold [s] | error | weight check "
        "| warm 1.02 q: pivots / [s] | warm 1 % noise: pivots / [s] (start) | cold on it |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for spec in walls:
        rows, columns = (int(x) for x in spec.split("x"))
        M, q, base, weight = brick_wall_lcp(rows, columns)
        blocks = rows * columns + rows // 2
        settle()
        start = time.perf_counter()
        cold = lemke(M, q)
        cold_time = time.perf_counter() - start
        check = cold.z[0::4][base].sum() / weight - 1.0
        settle()
        start = time.perf_counter()
        heavier = lemke(M, 1.02 * q, basis=cold.basis)
        heavier_time = time.perf_counter() - start
        q_noisy = q.copy()
        nonzero = q != 0
        rng = np.random.default_rng(1)
        q_noisy[nonzero] *= 1.0 + 0.01 * rng.uniform(-1.0, 1.0, nonzero.sum())
        settle()
        start = time.perf_counter()
        noisy = lemke(M, q_noisy, basis=cold.basis, max_pivots=noisy_cap)
        noisy_time = time.perf_counter() - start
        noisy_cold = lemke(M, q_noisy, max_pivots=noisy_cap)
        status = "" if cold.status is LCPStatus.SOLVED else f" {cold.status.name}"
        print(
            f"| {spec} | {blocks} | {q.size} | {M.nnz} | {cold.pivots}{status} | {cold_time:.2f} "
            f"| {cold.error:.1e} | {check:.1e} | {heavier.pivots} / {heavier_time:.2f} "
            f"| {noisy.pivots} / {noisy_time:.2f} ({noisy.start}, {noisy.status.name}) "
            f"| {noisy_cold.pivots} {noisy_cold.status.name} |",
            flush=True,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 500, 1000, 2000])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of lemke (best)")
    parser.add_argument("--families", nargs="+", default=list(FAMILIES), choices=FAMILIES)
    parser.add_argument("--lemkelcp-max-n", type=int, default=2000)
    parser.add_argument("--qp-max-n", type=int, default=2000)
    parser.add_argument("--sparse", action="store_true", help="the sparse path on walls")
    parser.add_argument("--walls", nargs="+", default=["3x4", "10x10", "20x20"])
    parser.add_argument(
        "--noisy-max-pivots", type=int, default=20_000, help="pivot cap of the 1 %% noise runs"
    )
    args = parser.parse_args(argv)
    if args.sparse:
        return sparse_table(args.walls, args.noisy_max_pivots)

    print(f"numpy {np.__version__}; Lemke: dda_fenicsx.lcp; timings are best of {args.repeat}")
    print(blas_environment())
    dger_seconds = {n: dger_time(n) for n in args.sizes}  # before anything else runs
    print(
        "one dger (rank-1 update of an n x n array): "
        + ", ".join(f"{t * 1e3:.4f} ms at n={n}" for n, t in dger_seconds.items())
    )
    header = (
        f"{'family':8} {'n':>5} {'pivots':>6} {'time [s]':>9} {'error':>8} {'t/piv÷dger':>10}"
        f"  {'status':7} | {'lemkelcp 0.1':12} | {'lemkelcp, range->list':28}"
        f" | {'quadprog (QP)':22}"
    )
    print(header)
    print("-" * len(header))
    anchor_rows = []
    for family in args.families:
        make, symmetric = FAMILIES[family]
        for n in args.sizes:
            M, q = make(n)
            result, elapsed = time_lemke(M, q, args.repeat)
            ratio = elapsed / max(result.pivots, 1) / dger_seconds[n]
            if n <= args.lemkelcp_max_n:
                cap = max(10_000, 50 * n)
                as_published = run_lemkelcp(M, q, patched=False, max_iter=cap)
                patched = run_lemkelcp(M, q, patched=True, max_iter=cap)
            else:
                as_published = patched = f"skipped (n > {args.lemkelcp_max_n})"
            if not symmetric:
                qp = "n/a (M not symmetric)"
            elif n > args.qp_max_n:
                qp = f"skipped (n > {args.qp_max_n})"
            else:
                qp = run_quadprog(M, q)
            status = "ok" if result.status is LCPStatus.SOLVED else result.status.name
            print(
                f"{family:8} {n:5d} {result.pivots:6d} {elapsed:9.3f} {result.error:8.1e} "
                f"{ratio:10.2f}  {status:7} | {as_published:12} | {patched:28} | {qp:22}",
                flush=True,
            )
            if family == "psd" and n in SICONOS_ANCHOR:
                anchor_rows.append((n, result.pivots, elapsed, ratio))

    for text, mark in FOOTNOTES.items():
        print(f"{mark} {text}")
    if anchor_rows:
        print("\nSiconos anchor (psd family) and the 1.5x target:")
        for n, pivots, elapsed, ratio in anchor_rows:
            anchor_time, anchor_pivots = SICONOS_ANCHOR[n]
            target = anchor_time / TARGET_SPEEDUP
            met = elapsed <= target and ratio <= TARGET_DGER_RATIO
            print(
                f"  n={n}: Siconos {anchor_time} s (~{anchor_pivots} pivots); target <= "
                f"{target:.2f} s and t/pivot <= {TARGET_DGER_RATIO:g} dger; measured "
                f"{elapsed:.3f} s ({pivots} pivots, {anchor_time / elapsed:.1f}x faster than "
                f"Siconos), t/pivot = {ratio:.2f} dger -> {'met' if met else 'NOT met'}"
            )

    print("\nWarm start, psd family, q <- q + 5% * ||q|| / sqrt(n) * N(0, 1):")
    columns = ("n", "cold piv", "warm piv", "ratio", "cold [s]", "warm [s]")
    print("  " + " ".join(f"{c:>{w}}" for c, w in zip(columns, (5, 8, 8, 6, 9, 8), strict=True)))
    for n in args.sizes:
        M, q = psd_problem(n, seed=n)
        previous = lemke(M, q)
        rng = np.random.default_rng(n + 1)
        q_new = q + 0.05 * np.linalg.norm(q) / np.sqrt(n) * rng.standard_normal(n)
        cold, cold_time = time_lemke(M, q_new, args.repeat)
        warm, warm_time = time_lemke(M, q_new, args.repeat, basis=previous.basis)
        assert np.allclose(warm.z, cold.z, rtol=1e-8, atol=1e-9)
        print(
            f"  {n:5d} {cold.pivots:8d} {warm.pivots:8d} {warm.pivots / cold.pivots:6.1%} "
            f"{cold_time:9.3f} {warm_time:8.3f}  ({warm.start})"
        )

    print("\nTextbook cases (status, pivots):")
    module = lemkelcp_module()
    U = np.eye(8) + 2.0 * np.triu(np.ones((8, 8)), 1)
    cases = {
        "Kostreva ex. 1": (np.array([[1.0, 2, 0], [0, 1, 2], [2, 0, 1]]), -np.ones(3)),
        "CPS 4.4.16": (np.array([[1.0, -1], [-1, 1]]), np.array([1.0, -1])),
        "Murty U_8": (U, -np.array([sum(2.0**j for j in range(i, 9)) for i in range(1, 9)])),
        "infeasible": (np.array([[1.0, -1], [-1, 1]]), np.array([-1.0, -1])),
    }
    for name, (M, q) in cases.items():
        result = lemke(M, q)
        theirs = "not installed"
        if module is not None:
            tableau = module.lemketableau(M, q, 1000)
            tableau.wPos, tableau.zPos = list(tableau.wPos), list(tableau.zPos)
            z, code, text = tableau.lemkeAlgorithm()
            theirs = f"{text}" + (f", err {lcp_error(M, q, z):.1e}" if z is not None else "")
        print(
            f"  {name:15} lemke: {result.status.name} in {result.pivots} pivots, "
            f"err {result.error:.1e} | lemkelcp (patched, cap 1000): {theirs}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
