"""Fuzzing of the bundled Lemke solver ``dda_fenicsx.lcp.lemke`` on hard LCP families.

Every problem is solved once; its result is then judged by an independent per-row check
(written here, sharing no code with the solver): for each row i, with the row's own
scale ``s_i = max(|q_i|, sum_j |M_ij| z_j)`` and the share of ``z_i`` in the rows it
enters, ``u_i = max_k |M_ki| z_i / s_k`` (in [0, 1]),

* feasibility ``z_i >= 0`` and ``w_i >= -rtol s_i``,
* complementarity ``min(u_i, w_i / s_i) <= rtol`` (``z_i`` negligible in every row it
  enters, or ``w_i`` negligible in its own row), and the literal
  ``min(z_i, w_i) <= rtol s_i`` (for these families z is in unscaled units),

with ``rtol = 1e-8`` (the solver's own acceptance is 1e-9 per row, in a scale that is at
least the row's unit of the equilibrated problem). A SOLVED result that fails any row is
counted as a *false SOLVED*. The old solver can be fuzzed too: put its checkout first on
``PYTHONPATH`` (its pivots run faster with ``OPENBLAS_NUM_THREADS=1``).

Families (seeded; problem k of a family uses ``default_rng((family seed, k))``):

``row-scaled``
    A third each: ``M = A A^T / n + c I``, the same plus a skew part
    ``(B - B^T) / sqrt(n)`` (``c ~ 10^U(-6, 0)``), and a permuted triangular P-matrix
    (unit-order diagonal, off-diagonal ``10 N(0, 1) / sqrt(n)``); ``n ~ U{20..100}``,
    then ``D M, D q`` with ``D = 10^U(-4, 4)`` per row (the family on which the
    solver once returned false SOLVED results).
``psd-duplicates``
    ``G G^T / m`` (G an m x 2m standard normal), a fifth of its rows and columns
    duplicated, ``+ 1e-9 I``; q standard normal with the duplicated entries repeated;
    ``n = m + m / 5`` in {60, 120, 180, 240, 360} (n = 360 once ended in NUMERICAL_FAILURE).
``copositive-plus``
    skew-symmetric plus positive definite, n = 40: ``(B - B^T) / sqrt(n) + A A^T / n +
    c I``, c chosen so the condition number is about 80.
``p-random``, ``psd-random``
    plain random P-matrix (positive definite, non-symmetric) and singular-PSD
    ``A^T A`` (A of rank n / 2 + 1) problems, n ~ U{5..80}; the PSD q is made from a
    known solution (``q = w* - M z*``), so every problem is solvable.

Prints a table: per family the counts of solved, false SOLVED (independent check),
NUMERICAL_FAILURE, SECONDARY_RAY, other statuses, the worst per-row violation among
the SOLVED results, and the time. ``--quick`` runs 100 problems per family.

Usage::

    python benchmarks/fuzz_lcp.py [--count 2000] [--quick] [--families ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

try:
    import dda_fenicsx.lcp as lcp_module
except ImportError:  # a source checkout that is not installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import dda_fenicsx.lcp as lcp_module

CHECK_RTOL = 1e-8


# ---------------------------------------------------------------------------------------
# families
# ---------------------------------------------------------------------------------------


def row_scaled(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    n = int(rng.integers(20, 101))
    kind = rng.integers(3)
    if kind < 2:  # PSD + c I, and half of those plus a skew part
        A = rng.standard_normal((n, n))
        M = A @ A.T / n + 10.0 ** rng.uniform(-6, 0) * np.eye(n)
        if kind == 1:
            B = rng.standard_normal((n, n))
            M += (B - B.T) / np.sqrt(n)
    else:  # permuted triangular P-matrix (median condition number ~1e9)
        U = np.triu(10.0 * rng.standard_normal((n, n)) / np.sqrt(n), 1)
        U += np.diag(rng.uniform(0.5, 2.0, n))
        perm = rng.permutation(n)
        M = U[np.ix_(perm, perm)]
    q = rng.standard_normal(n)
    D = 10.0 ** rng.uniform(-4, 4, n)
    return D[:, None] * M, D * q


def psd_duplicates(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    m = int(rng.choice([50, 100, 150, 200, 300]))
    G = rng.standard_normal((m, 2 * m))
    W = G @ G.T / m
    extra = rng.choice(m, m // 5, replace=False)
    index = np.concatenate((np.arange(m), extra))
    perm = rng.permutation(index.size)
    index = index[perm]
    M = W[np.ix_(index, index)] + 1e-9 * np.eye(index.size)
    q = rng.standard_normal(m)[index]
    return M, q


def copositive_plus(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    n = 40
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, n))
    P = A @ A.T / n
    S = (B - B.T) / np.sqrt(n)
    # cond(P + S + c I) ~ 80: the symmetric part has eigenvalues in [c, lam_max + c]
    lam = np.linalg.eigvalsh(P)
    c = max(0.0, (lam[-1] - 80.0 * lam[0]) / 79.0)
    c *= rng.uniform(0.8, 1.25)
    return P + S + c * np.eye(n), rng.standard_normal(n)


def p_random(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    n = int(rng.integers(5, 81))
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, n))
    M = A @ A.T / n + 0.05 * np.eye(n) + (B - B.T) / np.sqrt(n)
    return M, rng.standard_normal(n)


def psd_random(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    n = int(rng.integers(5, 81))
    A = rng.standard_normal((n // 2 + 1, n))
    M = A.T @ A
    # q from a known solution, so the LCP is feasible: z* >= 0, w* >= 0, z*^T w* = 0
    support = rng.random(n) < 0.5
    z_star = np.where(support, rng.random(n), 0.0)
    w_star = np.where(support, 0.0, rng.random(n))
    return M, w_star - M @ z_star


FAMILIES: dict[str, tuple[int, Callable]] = {
    "row-scaled": (101, row_scaled),
    "psd-duplicates": (202, psd_duplicates),
    "copositive-plus": (303, copositive_plus),
    "p-random": (404, p_random),
    "psd-random": (505, psd_random),
}


# ---------------------------------------------------------------------------------------
# the independent per-row check
# ---------------------------------------------------------------------------------------


def row_violation(M: np.ndarray, q: np.ndarray, z: np.ndarray) -> float:
    """Largest per-row violation of the LCP by z, each row in its own scale (see above)."""
    if np.any(z < 0):
        return float("inf")
    w = M @ z + q
    terms = np.abs(M) * z[None, :]
    scale = np.maximum(np.abs(q), terms.sum(axis=1))
    positive = scale > 0
    inverse = np.where(positive, 1.0 / np.where(positive, scale, 1.0), 0.0)
    w_rel = np.where(positive, w * inverse, np.where(w == 0, 0.0, np.inf))
    share = (terms * inverse[:, None]).max(axis=0)  # u_i
    infeasible = np.maximum(-w_rel, 0.0).max()
    complementary = np.minimum(share, np.abs(w_rel)).max()
    literal = (np.minimum(z, np.abs(w)) * inverse).max()
    return float(max(infeasible, complementary, literal))


# ---------------------------------------------------------------------------------------
# the table
# ---------------------------------------------------------------------------------------


def fuzz(family: str, count: int, verbose: bool) -> dict:
    seed, make = FAMILIES[family]
    counts = dict.fromkeys(("solved", "false SOLVED", "NUMERICAL_FAILURE", "rays", "other"), 0)
    worst = 0.0
    start = time.perf_counter()
    for k in range(count):
        M, q = make(np.random.default_rng((seed, k)))
        result = lcp_module.lemke(M, q)
        status = result.status.name
        if status == "SOLVED":
            violation = row_violation(M, q, result.z)
            if violation > CHECK_RTOL:
                counts["false SOLVED"] += 1
                if verbose:
                    print(f"  {family} #{k}: false SOLVED, row violation {violation:.2e}")
            else:
                counts["solved"] += 1
                worst = max(worst, violation)
        elif status == "NUMERICAL_FAILURE":
            counts["NUMERICAL_FAILURE"] += 1
            if verbose:
                print(f"  {family} #{k}: {result!r}: {result.detail}")
        elif status == "SECONDARY_RAY":
            counts["rays"] += 1
            if verbose:
                print(f"  {family} #{k}: {result!r}")
        else:
            counts["other"] += 1
            if verbose:
                print(f"  {family} #{k}: {result!r}")
    counts["worst"] = worst
    counts["time"] = time.perf_counter() - start
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=2000, help="problems per family")
    parser.add_argument("--quick", action="store_true", help="100 problems per family")
    parser.add_argument("--families", nargs="+", default=list(FAMILIES), choices=FAMILIES)
    parser.add_argument("--verbose", action="store_true", help="print every failure")
    args = parser.parse_args(argv)
    count = 100 if args.quick else args.count
    print(f"solver: {Path(lcp_module.__file__).resolve()}")
    print(f"{count} problems per family; false SOLVED: SOLVED but a row violates {CHECK_RTOL:g}")
    header = (
        f"| {'family':15} | {'problems':>8} | {'solved':>6} | {'false SOLVED':>12} | "
        f"{'NUMERICAL_FAILURE':>17} | {'rays':>4} | {'other':>5} | {'worst row (solved)':>18} "
        f"| {'time [s]':>8} |"
    )
    print(header)
    print("|" + "|".join("-" * len(cell) for cell in header.split("|")[1:-1]) + "|")
    total = 0.0
    for family in args.families:
        c = fuzz(family, count, args.verbose)
        total += c["time"]
        print(
            f"| {family:15} | {count:8d} | {c['solved']:6d} | {c['false SOLVED']:12d} | "
            f"{c['NUMERICAL_FAILURE']:17d} | {c['rays']:4d} | {c['other']:5d} | "
            f"{c['worst']:18.1e} | {c['time']:8.1f} |",
            flush=True,
        )
    print(f"total time {total:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
