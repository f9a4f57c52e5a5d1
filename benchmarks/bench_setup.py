"""Cost of setting up block models: meshing, the model, the bodies and the analysis.

For each case of ``benchmarks/bench_blocks.py`` it times, in a child process of its own
(under ``threadpoolctl.threadpool_limits(1)``, after a warm-up on ``wall10``):

- ``layout``: the gmsh layout (:func:`dda_fenicsx.geometry.brick_wall` or ``stack``),
  interfaces, split edges, node counts and meshing;
- ``to_model``: :meth:`dda_fenicsx.geometry.Layout.to_model` (the DOLFINx mesh and tags);
- ``bodies``: the materials, kinds, support, default joint and gravity of
  ``bench_blocks.build_model``;
- ``build``: the sum, i.e. ``bench_blocks.build_model``;
- ``analysis``: ``dda.StaticAnalysis(model, verbose=False)`` (for information).

``--repo PATH`` also runs every case against the package of another checkout (e.g. a
worktree of an older commit, ``PYTHONPATH=PATH``), side by side; ``--old-cases`` limits
the cases run with it (the old code is quadratic: wall10000 takes half an hour). A case
still running after ``--budget`` seconds is stopped.

Usage::

    python benchmarks/bench_setup.py [--cases wall100 wall1000 wall10000]
        [--repo PATH] [--old-cases wall100 wall1000] [--budget 300]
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
PHASES = ("layout", "to_model", "bodies", "build", "analysis")


def worker(name: str) -> None:
    """Time the set-up of one case and print the times as JSON."""
    sys.path.insert(0, str(HERE))
    from mpi4py import MPI  # noqa: F401  (before dolfinx)

    from bench_blocks import CASES, DENSITY, G, build_model
    from threadpoolctl import threadpool_limits

    import dda_fenicsx as dda

    with threadpool_limits(1):
        build_model(CASES["wall10"])  # warm-up: imports, gmsh, form compilation
        case = CASES[name]
        times = {}
        start = time.perf_counter()
        if case.rows == 0:
            layout = dda.geometry.stack(case.bricks_per_row, width=0.4, height=0.2, mesh_size=0.4)
        else:
            layout = dda.geometry.brick_wall(
                case.rows, case.bricks_per_row, brick_width=0.4, brick_height=0.2, mesh_size=0.4
            )
        times["layout"] = time.perf_counter() - start
        start = time.perf_counter()
        model = layout.to_model()
        times["to_model"] = time.perf_counter() - start
        start = time.perf_counter()
        rock = dda.Elastic(E=1e10, nu=0.2, density=DENSITY)
        for body in model.bodies:
            if body == "base":
                model.body(body, rock, kind="rigid", fixed="base_bottom")
            else:
                model.body(body, rock, kind=case.kind)
        model.default_joint = dda.Joint(friction_angle=30.0)
        model.gravity((0.0, -G))
        times["bodies"] = time.perf_counter() - start
        times["build"] = times["layout"] + times["to_model"] + times["bodies"]
        start = time.perf_counter()
        dda.StaticAnalysis(model, verbose=False)
        times["analysis"] = time.perf_counter() - start
    print(
        json.dumps(
            {
                "file": dda.__file__,
                "cells": model.mesh.topology.index_map(2).size_local,
                "n_bodies": len(model.bodies),
                **times,
            }
        )
    )


def run(name: str, repo: str | None, budget: float) -> dict:
    """Run one case in a child process; its times, or an "error" entry."""
    env = dict(os.environ)
    if repo is not None:
        env["PYTHONPATH"] = repo + os.pathsep + env.get("PYTHONPATH", "")
    command = [sys.executable, __file__, "--worker", name]
    try:
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=budget)
    except subprocess.TimeoutExpired:
        return {"error": f"over budget ({budget:.0f} s, stopped)"}
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode or not lines:
        return {"error": (done.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(lines[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", nargs="+", default=["wall100", "wall1000", "wall10000"])
    parser.add_argument("--repo", help="also run against the package at this path")
    parser.add_argument("--old-cases", nargs="+", default=["wall100", "wall1000"])
    parser.add_argument("--budget", type=float, default=300.0)
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker)
        return
    codes = [("current", None)] + ([("repo", args.repo)] if args.repo else [])
    header = f"{'case':10} {'code':8} {'bodies':>7} {'cells':>7} " + " ".join(
        f"{phase + ' s':>11}" for phase in PHASES
    )
    print(header)
    print("-" * len(header))
    for name in args.cases:
        for code, repo in codes:
            if repo is not None and name not in args.old_cases:
                continue
            row = run(name, repo, args.budget)
            if "error" in row:
                print(f"{name:10} {code:8} {row['error']}")
                continue
            cells = " ".join(f"{row[phase]:11.2f}" for phase in PHASES)
            print(f"{name:10} {code:8} {row['n_bodies']:7d} {row['cells']:7d} {cells}", flush=True)
    if args.repo:
        print(f"repo = {args.repo}")


if __name__ == "__main__":
    main()
