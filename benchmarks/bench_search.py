"""The contact search: the reference search (one body pair at a time) against the vectorized one.

For each case of :mod:`bench_blocks` (rigid running-bond brick walls and a stack), in the
configuration after the first static increment under gravity (``--reference-config`` cases
stay in the reference configuration: their static increment is too slow for a benchmark of
the search), it times per call (median of ``--repeats``):

- ``reference``: :func:`dda_fenicsx.contact.search_reference.search_pairs_reference`, one
  body pair at a time (the search before vectorization); skipped as "over budget" for
  the cases in ``--skip-reference`` and when one call takes longer than ``--budget``;
- ``vectorized``: :func:`dda_fenicsx.contact.search_pairs` (a fresh
  :class:`~dda_fenicsx.contact.ContactSearch`: broad phase, narrow phase, all body pairs
  at once), with the compiled (numba) narrow phase, and ``numpy`` with its numpy form;
- ``reuse``: calls of one :class:`~dda_fenicsx.contact.ContactSearch` whose broad-phase
  candidates are still valid (the Verlet list, as between the steps of an analysis).

"same" checks the vectorized pairs equal the reference ones (all fields, gaps to 1e-12).

Usage::

    python benchmarks/bench_search.py [--cases stack10 wall100 wall1000 wall10000]
        [--repeats 5] [--budget 60] [--reference-config wall10000]
        [--skip-reference wall10000]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))

from mpi4py import MPI  # noqa: E402, F401  (before dolfinx)

import numpy as np  # noqa: E402
from bench_blocks import CASES, build_model  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

import dda_fenicsx as dda  # noqa: E402
from dda_fenicsx import compiled  # noqa: E402
from dda_fenicsx.contact import (  # noqa: E402
    BoundaryTopology,
    ContactSearch,
    search_pairs,
)
from dda_fenicsx.contact.search_reference import search_pairs_reference  # noqa: E402


def timed(call, repeats: int) -> tuple[float, Any]:
    """Median seconds per call over ``repeats`` calls, and the last result."""
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = call()
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds), result


def same(expected, actual) -> bool:
    """Whether two ContactPairs hold the same pairs in the same order."""
    if len(expected) != len(actual):
        return False
    for item in dataclasses.fields(expected):
        want, got = getattr(expected, item.name), getattr(actual, item.name)
        if want.shape != got.shape:
            return False
        if want.dtype.kind == "f":
            if not np.allclose(got, want, rtol=0, atol=1e-12):
                return False
        elif not np.array_equal(got, want):
            return False
    return True


def run_case(name: str, args: argparse.Namespace) -> dict[str, Any]:
    """Time the searches of one case."""
    start = time.perf_counter()
    model = build_model(CASES[name])
    if name in args.reference_config:
        # the analysis' topology and default search distance, without its setup
        configuration, bonded = "reference", None
        topology = BoundaryTopology.build(model)
        x = model.mesh.geometry.x[:, :2]
        lengths = np.linalg.norm(
            x[topology.facet_nodes[:, 0]] - x[topology.facet_nodes[:, 1]], axis=1
        )
        distance = float(np.median(lengths))
    else:
        static = dda.StaticAnalysis(model, verbose=False)
        static.run([1.0])
        configuration = "static"
        topology, distance = static.topology, static.search_distance
        bonded = static.state.bonded
    setup = time.perf_counter() - start
    row: dict[str, Any] = {"case": name, "blocks": len(model.bodies) - 1}
    row.update(config=configuration, setup=setup)

    def vectorized():
        return search_pairs(model, topology, distance, bonded=bonded)

    compiled.USE_NUMBA = compiled.HAVE_NUMBA
    vectorized()  # compile (or load) the kernel once
    row["vectorized"], pairs = timed(vectorized, args.repeats)
    compiled.USE_NUMBA = False
    row["numpy"], numpy_pairs = timed(vectorized, max(1, args.repeats // 2))
    compiled.USE_NUMBA = compiled.HAVE_NUMBA
    search = ContactSearch(model, topology, distance)
    search(model.mesh.geometry.x, bonded)
    row["reuse"], reused = timed(lambda: search(model.mesh.geometry.x, bonded), args.repeats)
    row["pairs"] = len(pairs)
    row["reference"], row["same"] = None, same(pairs, numpy_pairs) and same(pairs, reused)
    if name not in args.skip_reference:
        first, expected = timed(
            lambda: search_pairs_reference(model, topology, distance, bonded=bonded), 1
        )
        if first <= args.budget:
            more, expected = timed(
                lambda: search_pairs_reference(model, topology, distance, bonded=bonded),
                max(1, min(args.repeats, int(args.budget / max(first, 1e-9))) - 1),
            )
            row["reference"] = statistics.median([first, more])
        else:
            row["reference"] = f"over budget ({first:.0f} s)"
        row["same"] = bool(row["same"]) and same(expected, pairs)
    return row


def ms(value) -> str:
    """Milliseconds of a time in seconds (or the reason it is missing)."""
    if value is None:
        return "over budget"
    if isinstance(value, str):
        return value
    return f"{1e3 * value:.2f}"


def print_header() -> None:
    """Print the table's header."""
    header = (
        f"{'case':<10} {'blocks':>6} {'pairs':>7} {'config':<9} {'reference':>18} "
        f"{'vectorized':>11} {'numpy':>9} {'reuse':>9} {'speed-up':>9} {'same':>5}"
    )
    print(header)
    print("-" * len(header), flush=True)


def print_row(row: dict[str, Any]) -> None:
    """Print one case's row of ms per call."""
    reference = row["reference"]
    speedup = f"{reference / row['vectorized']:.0f}x" if isinstance(reference, float) else "-"
    print(
        f"{row['case']:<10} {row['blocks']:>6} {row['pairs']:>7} {row['config']:<9} "
        f"{ms(reference):>18} {ms(row['vectorized']):>11} {ms(row['numpy']):>9} "
        f"{ms(row['reuse']):>9} {speedup:>9} {'yes' if row['same'] else 'NO':>5}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--cases", nargs="+", default=["stack10", "wall100", "wall1000", "wall10000"]
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--budget", type=float, default=60.0, help="s per reference call")
    parser.add_argument("--reference-config", nargs="*", default=["wall10000"])
    parser.add_argument("--skip-reference", nargs="*", default=["wall10000"])
    args = parser.parse_args()
    print_header()
    with threadpool_limits(1):
        for name in args.cases:
            print_row(run_case(name, args))
    print("ms per call (median); numpy: the vectorized search without the numba kernels;")
    print("reuse: one ContactSearch reusing its broad-phase candidates (Verlet list);")
    print("config: after the first static increment, or the reference configuration.")


if __name__ == "__main__":
    main()
