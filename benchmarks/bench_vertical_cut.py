"""Vertical cut under rising gravity: the collapse load gamma H / c, its bracket and its cost.

The model of dolfinx-external-operator's Mohr-Coulomb demo: a domain 1.2 x 1 (L x H)
fixed at the bottom and on the right side, free on the left (the cut) and on top, of
E = 6778, nu = 0.25, c = 3.45, phi = psi = 30 deg; the unit weight gamma rises with the
load factor, which is gamma H / c. Chen's limit analysis gives gamma H / c = 6.69
(W.-F. Chen, Limit Analysis and Soil Plasticity, Elsevier 1975). Crossed-diagonal
mesh (20 x 16 squares, 1,280 cells), P2 with the plastic unknowns at the 3 Gauss points
of each cell (the package's default for P2) or P1 (``--degrees``), 24 planes, a
geometrically linear analysis
(``update_geometry=False``), load factors 1, 2, ..., 6 and then steps of 0.25, the limit
bracketed to 1e-3 in load factor.

Printed per code: the bracket, its error against 6.69, the total time, and the time of
the accepted increments, of the failed trials past the limit (each with its retry with
pseudo-inertia on every body, which decides it) and of the undecided ones (the LCP
without pseudo-inertia failed and the limit search deferred the retry: it decides a
load factor only if the bracket closes on it; older code decides every trial at once).
``--repo PATH`` runs the same model with the package of
another checkout beside the current one (its default LCP form and plastic points: a
checkout older than the Gauss points runs P2 as P2-P0), e.g. the previous commit's
worktree.

Run: ``.venv/bin/python benchmarks/bench_vertical_cut.py [--degrees 2 1] [--repo PATH]``
(about 50 s for P2, 15 s for P1).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from _bench_common import commit_label

CHEN = 6.69
LENGTH, HEIGHT, COHESION = 1.2, 1.0, 3.45
SQUARES = (20, 16)
FACTORS = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] + [6.0 + 0.25 * k for k in range(1, 9)]


def cut_model(degree: int = 2):
    """The vertical cut model (load factor = gamma H / c), P1 or P2."""
    from mpi4py import MPI

    import numpy as np
    from dolfinx import mesh as dmesh

    import dda_fenicsx as dda

    msh = dmesh.create_rectangle(
        MPI.COMM_WORLD,
        [[0.0, 0.0], [LENGTH, HEIGHT]],
        list(SQUARES),
        diagonal=dmesh.DiagonalType.crossed,
    )
    cells = np.arange(msh.topology.index_map(2).size_local, dtype=np.int32)
    cell_tags = dmesh.meshtags(msh, 2, cells, np.ones_like(cells))
    sides = {
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], LENGTH),
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "top": lambda x: np.isclose(x[1], HEIGHT),
    }
    facets, tags = [], []
    for tag, where in enumerate(sides.values(), start=1):
        found = dmesh.locate_entities_boundary(msh, 1, where)
        facets.append(found)
        tags.append(np.full(len(found), tag))
    facet, tag = np.concatenate(facets), np.concatenate(tags)
    order = np.argsort(facet, kind="stable")
    facet, tag = facet[order], tag[order]
    first = np.concatenate([[True], facet[1:] != facet[:-1]])  # a corner facet: first side
    facet_tags = dmesh.meshtags(msh, 1, facet[first].astype(np.int32), tag[first].astype(np.int32))
    names = {name: t for t, name in enumerate(sides, start=1)}
    model = dda.Model.from_mesh(msh, cell_tags, facet_tags, {"soil": 1}, names, degree)
    soil = dda.MohrCoulomb(
        E=6778.0,
        nu=0.25,
        cohesion=COHESION,
        friction_angle=30.0,
        dilatancy=1.0,
        planes=24,
        density=1.0,
    )
    model.body("soil", soil)
    model.fix("bottom")
    model.fix("right")
    model.gravity((0.0, -COHESION / HEIGHT), scaled=True)
    return model, len(cells)


def run_child(degree: int) -> None:
    """Run the cut in this process and print one JSON line of figures."""
    import dda_fenicsx as dda
    from dda_fenicsx.analysis import static

    trials: list[tuple[bool, float]] = []
    depth = [0]
    solve = static.StaticAnalysis._solve_increment

    def timed(self, *args, **kwargs):  # the outermost trial of each load factor
        depth[0] += 1
        start = time.perf_counter()
        try:
            outcome = solve(self, *args, **kwargs)
        finally:
            depth[0] -= 1
        if depth[0] == 0:  # accepted; failed: decided or not (the limit search defers)
            kind = "accepted" if hasattr(outcome, "load_factor") else "failed"
            if kind == "failed" and not getattr(outcome, "decided", True):
                kind = "undecided"
            trials.append((kind, time.perf_counter() - start))
        return outcome

    static.StaticAnalysis._solve_increment = timed
    model, cells = cut_model(degree)
    run = dda.StaticAnalysis(model, verbose=False, update_geometry=False)
    start = time.perf_counter()
    list(run.steps(FACTORS, limit_tolerance=1e-3 / CHEN))
    total = time.perf_counter() - start
    limit = run.limit
    accepted = sorted(t for kind, t in trials if kind == "accepted")
    failed = sorted(t for kind, t in trials if kind == "failed")
    undecided = sorted(t for kind, t in trials if kind == "undecided")
    print(
        json.dumps(
            {
                "package": dda.__file__,
                "cells": cells,
                "degree": degree,
                "low": None if limit is None else limit.last_accepted,
                "high": None if limit is None else limit.load_factor,
                "total": total,
                "accepted": accepted,
                "failed": failed,
                "undecided": undecided,
            }
        )
    )


def report(label: str, figures: dict) -> None:
    """One table row of a code's figures."""
    low, high = figures["low"], figures["high"]
    accepted, failed = figures["accepted"], figures["failed"]
    undecided = figures.get("undecided", [])
    median = accepted[len(accepted) // 2] if accepted else float("nan")
    worst = max(failed + undecided) if failed or undecided else float("nan")
    bracket = "no limit found" if low is None else f"[{low:.4f}, {high:.4f}]"
    error = "" if low is None else f"{100 * (low / CHEN - 1):+.2f} %"
    print(
        f"| {label} | P{figures['degree']}, {figures['cells']} | {bracket} | {error} | "
        f"{figures['total']:.1f} | "
        f"{len(accepted)}, median {median:.2f}, max {max(accepted, default=0.0):.2f} | "
        f"{len(failed)}, max {max(failed, default=float('nan')):.1f} | "
        f"{len(undecided)}, max {max(undecided, default=float('nan')):.1f} | "
        f"{worst / median:.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repo", help="a checkout whose package runs the same model too")
    parser.add_argument(
        "--degrees", type=int, nargs="+", default=[2], help="displacement degrees (1, 2)"
    )
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        run_child(args.child)
        return
    codes = [("current", None)] + ([(commit_label(args.repo), args.repo)] if args.repo else [])
    print(
        "| code | element, cells | limit bracket of gamma H / c | vs Chen 6.69 | total s | "
        "accepted increments (s) | failed trials (s) | undecided trials (s) | "
        "worst failed or undecided / median accepted |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for degree, (label, path) in ((d, code) for d in args.degrees for code in codes):
        env = dict(os.environ)
        if path is not None:
            env["PYTHONPATH"] = os.path.abspath(path) + os.pathsep + env.get("PYTHONPATH", "")
        done = subprocess.run(
            [sys.executable, os.path.abspath(__file__), "--child", str(degree)],
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
        if done.returncode or not lines:
            print(f"| {label} | failed: {done.stderr.strip().splitlines()[-1:]} |")
            continue
        figures = json.loads(lines[-1])
        report(label, figures)
        print(f"  ({label}: {figures['package']})")


if __name__ == "__main__":
    main()
