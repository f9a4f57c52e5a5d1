"""Lemke warm starts on the LCPs of block systems: ms per solve, old against new.

1. ``--capture``: builds the rigid brick walls of ``bench_blocks.py`` (``--cases``,
   default wall100 and wall1000), runs the first static increment under gravity and
   ``--steps`` dynamic steps (dt = 1e-3 s) with ``newmark="shi"`` and with
   ``newmark="contact-stabilized"`` from it, and saves every LCP the pipeline solves
   (M, q and the warm-start basis it passed) to ``--dir``. Meshing and the static
   increment of wall1000 take a minute or two.
2. Timing (default): every saved LCP is solved ``--repeat`` times with the code under
   test and with the code in ``--old`` (a checkout of the previous version, e.g. made
   with ``git worktree add /tmp/lcp-old HEAD``), each in its own process under one
   BLAS thread, alternately ``--rounds`` times, and a table prints the best time of
   each, the pivots and the error.
   The first static LCP of each case (no basis) is also solved from
   ``contact_basis(pairs, state)`` for each state of ``--states``.

Usage::

    python benchmarks/bench_lcp_warm.py --capture [--cases wall100 wall1000] [--dir D]
    python benchmarks/bench_lcp_warm.py --old /tmp/lcp-old [--dir D] [--repeat 3]
        [--rounds 2] [--states stick closed open]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_DIR = Path("/tmp/bench_lcp_warm")
MESSAGE = "BENCH "


def capture(cases: list[str], steps: int, directory: Path) -> None:
    """Run the cases and save each LCP the pipeline solves (see the module docstring)."""
    sys.path.insert(0, str(HERE))
    from mpi4py import MPI  # noqa: F401  (before dolfinx)

    import numpy as np
    import scipy.sparse
    import threadpoolctl
    from bench_blocks import CASES, build_model

    import dda_fenicsx as dda
    from dda_fenicsx.analysis import pipeline

    directory.mkdir(parents=True, exist_ok=True)
    solve = pipeline.lemke
    tag = {"name": ""}
    count = {"n": 0}

    def recording(M, q, basis=None, **kwargs):
        csr = scipy.sparse.csr_array(M)
        active = basis.active if basis is not None else np.zeros(0, dtype=bool)
        np.savez(
            directory / f"{tag['name']}_{count['n']:02d}.npz",
            data=csr.data, indices=csr.indices, indptr=csr.indptr, q=q,
            active=active, has_basis=basis is not None,
        )  # fmt: skip
        count["n"] += 1
        return solve(M, q, basis=basis, **kwargs)

    pipeline.lemke = recording
    with threadpoolctl.threadpool_limits(1):
        for case in cases:
            start = time.perf_counter()
            model = build_model(CASES[case])
            static = dda.StaticAnalysis(model, verbose=False)
            count["n"] = 0
            tag["name"] = f"{case}_static"
            static.run([1.0])
            for scheme in ("shi", "contact-stabilized"):
                count["n"] = 0
                tag["name"] = f"{case}_{scheme}"
                run = dda.DynamicAnalysis(
                    model, 1e-3, initial=static.state, verbose=False, keep_results=False,
                    newmark=scheme,
                )  # fmt: skip
                list(run.steps(steps))
            print(f"captured {case} in {time.perf_counter() - start:.1f} s", flush=True)
    pipeline.lemke = solve


def time_saved(directory: Path, repeat: int, states: list[str], skip_big_cold: bool) -> None:
    """Child: solve every saved LCP; print one JSON line per solve (run by :func:`compare`)."""
    import numpy as np
    import scipy.sparse
    import threadpoolctl

    import dda_fenicsx.lcp as lcp

    with threadpoolctl.threadpool_limits(1):
        for path in sorted(directory.glob("*.npz")):
            with np.load(path) as data:
                q = data["q"]
                M = scipy.sparse.csr_array(
                    (data["data"], data["indices"], data["indptr"]), shape=(q.size, q.size)
                )
                basis = lcp.LCPBasis(data["active"]) if bool(data["has_basis"]) else None
            starts = [("given", basis)]
            if basis is None and path.stem.endswith("static_00") and hasattr(lcp, "contact_basis"):
                for state in states:
                    starts.append((state, lcp.contact_basis(q.size // 4, state)))  # type: ignore[arg-type]
            for label, start in starts:
                big = q.size > 20_000 and (start is None or label != "given")
                if big and skip_big_cold:
                    continue
                times = []
                for _ in range(1 if big else repeat):  # a cold solve of wall1000 takes minutes
                    begin = time.perf_counter()
                    result = lcp.lemke(M, q, basis=start)
                    times.append(time.perf_counter() - begin)
                best = min(times)
                row = {
                    "lcp": path.stem, "start": label, "n": int(q.size), "ms": 1e3 * best,
                    "pivots": result.pivots, "error": result.error,
                    "status": result.status.name, "how": result.start,
                }  # fmt: skip
                print(MESSAGE + json.dumps(row), flush=True)


def run_child(
    pythonpath: str | None, args: argparse.Namespace, skip_big_cold: bool = False
) -> dict[tuple[str, str], dict]:
    """Run :func:`time_saved` in a child process with ``PYTHONPATH`` set; its rows by key."""
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    command = [sys.executable, __file__, "--child", "--dir", str(args.dir)]
    command += ["--repeat", str(args.repeat), "--states", *args.states]
    command += ["--skip-big-cold"] if skip_big_cold else []
    out = subprocess.run(command, env=env, capture_output=True, text=True, check=True).stdout
    rows = [
        json.loads(line[len(MESSAGE) :]) for line in out.splitlines() if line.startswith(MESSAGE)
    ]
    return {(row["lcp"], row["start"]): row for row in rows}


def compare(args: argparse.Namespace) -> None:
    """Time the saved LCPs with the old and the new code and print the table.

    The two versions run alternately, ``--rounds`` times each (the first round alone
    times the solves of more than 20,000 unknowns without a basis, which take
    minutes), and each solve keeps its best time over the rounds: the load of a
    shared machine then weighs on both alike.
    """
    new: dict[tuple[str, str], dict] = {}
    old: dict[tuple[str, str], dict] = {}
    for round_ in range(args.rounds):
        versions = [(new, str(HERE.parent))] + ([(old, args.old)] if args.old else [])
        for rows, pythonpath in versions:
            for key, row in run_child(pythonpath, args, skip_big_cold=round_ > 0).items():
                if key not in rows or row["ms"] < rows[key]["ms"]:
                    rows[key] = row
    header = (
        f"{'LCP':34s} {'start':8s} {'n':>6s} {'old ms':>9s} {'new ms':>9s} {'speedup':>8s}"
        f" {'pivots old/new':>15s} {'error new':>9s}  how (new)"
    )
    print(header)
    print("-" * len(header))
    for key, row in new.items():
        before = old.get(key) or old.get((key[0], "given"))
        old_ms = f"{before['ms']:9.1f}" if before else f"{'-':>9s}"
        speedup = f"{before['ms'] / row['ms']:7.1f}x" if before else f"{'-':>8s}"
        pivots = f"{before['pivots'] if before else '-'}/{row['pivots']}"
        print(
            f"{key[0]:34s} {key[1]:8s} {row['n']:6d} {old_ms} {row['ms']:9.1f} {speedup}"
            f" {pivots:>15s} {row['error']:9.1e}  {row['how'][:60]}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--capture", action="store_true", help="run the cases, save their LCPs")
    parser.add_argument("--cases", nargs="+", default=["wall100", "wall1000"])
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--dir", type=Path, default=DEFAULT_DIR)
    parser.add_argument("--old", help="checkout of the old version (its PYTHONPATH)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--states", nargs="+", default=["stick", "closed", "open"])
    parser.add_argument("--rounds", type=int, default=2, help="alternate old and new this often")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--skip-big-cold", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.capture:
        capture(args.cases, args.steps, args.dir)
    elif args.child:
        time_saved(args.dir, args.repeat, args.states, args.skip_big_cold)
    else:
        compare(args)


if __name__ == "__main__":
    main()
