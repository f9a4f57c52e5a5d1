"""Speed of dynamics: steps per second and wall time for 1 s of simulated sliding.

The sliding-block case of demos/demo_sliding_block.py (1 m x 0.5 m block, mesh size
0.1, a 4 m base, slope 30 deg, phi = 20 deg, dt = 1e-3 s), for each Newmark scheme.
Run:

    .venv/bin/python benchmarks/bench_sliding.py [--dt 1e-3] [--duration 1.0]
"""

import argparse
import time

from mpi4py import MPI  # noqa: F401

import numpy as np

import dda_fenicsx as dda
from dda_fenicsx.dynamics import settle_on_incline


def sliding_run(newmark: str, dt: float) -> dda.DynamicAnalysis:
    rock = dda.Elastic(E=5e10, nu=0.25, density=2600.0)
    model = dda.geometry.block_on_base(
        block_width=1.0, block_height=0.5, base_width=4.0, base_height=0.5, mesh_size=0.1
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=20.0))
    settled = settle_on_incline(model, 30.0)
    return dda.DynamicAnalysis(model, dt, newmark=newmark, initial=settled, verbose=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--duration", type=float, default=1.0)
    args = parser.parse_args()
    sliding_run("shi", args.dt).run(5)  # JIT-compile the forms outside the timings
    print(
        "| scheme | dofs | steps | wall time (s) | steps/s | ms per step: assembly, "
        "factorization, schur, lcp, update |"
    )
    print("|---|---|---|---|---|---|")
    for scheme in ("shi", "average-acceleration", "contact-stabilized"):
        run = sliding_run(scheme, args.dt)
        start = time.perf_counter()
        results = run.run(duration=args.duration)
        wall = time.perf_counter() - start
        phases = ("assembly", "factorization", "schur", "lcp", "update")
        mean = [1e3 * np.mean([r.timings[p] for r in results]) for p in phases]
        print(
            f"| {scheme} | {run.num_dofs} | {len(results)} | {wall:.2f} | "
            f"{len(results) / wall:.0f} | " + ", ".join(f"{m:.2f}" for m in mean) + " |",
            flush=True,
        )


if __name__ == "__main__":
    main()
