"""Scaling of rigid-block walls under gravity: time per increment against the number of blocks.

Running-bond brick walls of 10, 100 and 400 rigid blocks (0.4 m x 0.2 m bricks, one
or two triangles each, a rigid base fixed at its bottom, joint friction 30 deg) are
solved statically under gravity: one increment, whose LCP is the force-based
(Stewart-Trinkle) condensation, since a rigid brick on four corners has redundant
contacts. The Delassus operator W = G A^{-1} G^T couples only pairs that share a body,
so W and the LCP matrix are sparse, and Lemke runs on the sparse matrix.

Prints a markdown table: blocks, pairs, LCP unknowns and nonzeros, pivots, time per
increment and its phases, the base reaction error against the total weight; then
the growth exponent of the time per increment, fitted as time ~ blocks^k.

Usage::

    python benchmarks/bench_blocks.py [--walls 4x2 8x12 32x12] [--search-distance 0.05]
"""

from __future__ import annotations

import argparse
import time

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np
from dolfinx import fem

import dda_fenicsx as dda

G = 9.81
DENSITY = 2000.0


def wall(rows: int, bricks_per_row: int, search_distance: float) -> dict:
    """Solve one wall; return its row of the table."""
    start = time.perf_counter()
    layout = dda.geometry.brick_wall(
        rows, bricks_per_row, brick_width=0.4, brick_height=0.2, mesh_size=0.4
    )
    model = layout.to_model()
    rock = dda.Elastic(E=1e10, nu=0.2, density=DENSITY)
    for name in model.bodies:
        model.body(name, rock, kind="rigid", fixed="base_bottom" if name == "base" else None)
    model.default_joint = dda.Joint(friction_angle=30.0)
    model.gravity((0.0, -G))
    meshing = time.perf_counter() - start
    run = dda.StaticAnalysis(model, verbose=False, search_distance=search_distance)
    start = time.perf_counter()
    result = run.run([1.0])[-1]
    elapsed = time.perf_counter() - start
    weight = DENSITY * G * fem.assemble_scalar(fem.form(1.0 * model.measure()))
    return {
        "blocks": len(model.bodies) - 1,
        "pairs": len(result.contacts),
        "unknowns": result.lcp_size,
        "pivots": result.pivots,
        "iterations": result.iterations,
        "time": elapsed,
        "lcp": result.timings["lcp"],
        "schur": result.timings["schur"],
        "assembly": result.timings["assembly"],
        "meshing": meshing,
        "error": abs(result.reaction[1::2].sum() - weight) / weight,
        "condensation": result.condensation,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--walls", nargs="+", default=["4x2", "8x12", "32x12"])
    parser.add_argument("--search-distance", type=float, default=0.05)
    args = parser.parse_args()
    rows = []
    print(
        "| blocks | pairs | LCP unknowns | condensation | pivots | iterations | s / increment "
        "| LCP s | Schur s | assembly s | reaction error |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for spec in args.walls:
        r, b = (int(v) for v in spec.split("x"))
        row = wall(r, b, args.search_distance)
        rows.append(row)
        print(
            f"| {row['blocks']} | {row['pairs']} | {row['unknowns']} | {row['condensation']} | "
            f"{row['pivots']} | {row['iterations']} | {row['time']:.2f} | {row['lcp']:.2f} | "
            f"{row['schur']:.2f} | {row['assembly']:.2f} | {row['error']:.1e} |",
            flush=True,
        )
    if len(rows) >= 2:
        blocks = np.log([row["blocks"] for row in rows])
        times = np.log([row["time"] for row in rows])
        exponent = np.polyfit(blocks, times, 1)[0]
        last = np.log(rows[-1]["time"] / rows[-2]["time"]) / np.log(
            rows[-1]["blocks"] / rows[-2]["blocks"]
        )
        print(
            f"growth exponent of the time per increment: {exponent:.2f} (fit over all walls), "
            f"{last:.2f} between the two largest"
        )
    worst = max(row["error"] for row in rows)
    print(f"largest base reaction error against the weight: {worst:.1e} (bound 1e-8)")
    raise SystemExit(0 if worst <= 1e-8 else 1)


if __name__ == "__main__":
    main()
