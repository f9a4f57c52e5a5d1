"""Time per static increment, split by phase, on the Hertz mesh sequence.

Phases: assembly (UFL operators, contact search and contact force elements),
factorization (sparse LU of A), Schur complement (A^-1 G^T, S and K_R, the
LCP matrix), LCP (Lemke, all equilibrium iterations) and update (right-hand
sides, recovery, stress and geometry update). Run:

    .venv/bin/python benchmarks/bench_increment.py [--sizes 0.02 0.01 0.005 0.0025]
"""

import argparse
import time

from mpi4py import MPI  # noqa: F401

import numpy as np

import dda_fenicsx as dda


def hertz_increment(contact_size: float) -> tuple[dda.IncrementResult, int, float]:
    radius, E, nu = 1.0, 1.0e9, 0.3
    material = dda.Elastic(E=E, nu=nu)
    a = 0.1 * radius
    load = np.pi * E / (2 * (1 - nu**2)) * a**2 / (4 * radius)
    model = dda.geometry.cylinder_on_block(
        radius=radius, mesh_size=0.5, contact_mesh_size=contact_size, contact_zone=0.3
    ).to_model()
    model.body("block", material, fixed="block_bottom")
    model.body("cylinder", material)
    model.joint("block", "cylinder", dda.Joint(friction_angle=30.0))
    model.traction("cylinder_top", (0.0, -load / (2 * radius)))
    run = dda.StaticAnalysis(model, search_distance=0.2 * a, verbose=False)
    start = time.perf_counter()
    result = run.run([1.0])[-1]
    return result, run.num_dofs, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[0.02, 0.01, 0.005, 0.0025])
    args = parser.parse_args()
    hertz_increment(0.05)  # JIT-compile the forms outside the timings
    phases = ("assembly", "factorization", "schur", "lcp", "update")
    print(
        "| h at contact | dofs | pairs | LCP unknowns | pivots | iterations | "
        + " | ".join(f"{p} (s)" for p in phases)
        + " | total (s) |"
    )
    print("|" + "---|" * (7 + len(phases)))
    for size in args.sizes:
        result, dofs, total = hertz_increment(size)
        t = result.timings
        print(
            f"| {size:g} | {dofs} | {len(result.contacts)} | {result.lcp_size} | "
            f"{result.pivots} | {result.iterations} | "
            + " | ".join(f"{t[p]:.3f}" for p in phases)
            + f" | {total:.3f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
