"""Prandtl strip footing: limit pressures under mesh refinement, LCP sizes and time.

A rigid smooth footing (half width 1 m) is pushed into a weightless Mohr-Coulomb
layer under displacement control with the reference geometry kept
(``update_geometry=False``), until the footing pressure stops growing. For each
crossed-diagonal mesh of the sequence the table gives:

* the limit pressure q / c and its ratio to the exact value of Prandtl's
  mechanism (L. Prandtl 1920, Über die Härte plastischer Körper, Nachr. Ges.
  Wiss. Göttingen, Math.-Phys. Kl., 74-85): N_c = 2 + pi for phi = 0 and
  N_c = (N_q - 1) cot(phi), N_q = exp(pi tan(phi)) tan^2(45 deg + phi / 2), for
  phi > 0 (N_q as written by H. Reissner 1924, Zum Erddruckproblem, Proc. 1st
  Int. Congr. Appl. Mech., Delft, 295-311), and the change of q over the last
  step (the plateau);
* the LCP size with the candidate set (largest over the increments) and
  without it (every plane of every cell), the pivots and the time per increment.

It checks these bounds on the finest mesh and exits with status 1 if one fails:

* phi = 0, N = 6: 0.85 <= q / (5.14 c) <= 1.03;
* phi = 0, N = 24: within 3 % of 5.14 c;
* phi = 20 deg, N = 24, associated flow: within 5 % of 14.83 c.

Each footing runs in a child process, which reports its peak resident memory. The
plastic LCP is the structured one (``plastic_lcp="auto"``, :class:`dda_fenicsx.lcp.MixedLCP`).

* ``--compare``: the 2,768- and 3,552-cell footings (phi = 20 deg, N = 24) with the
  dense and the structured LCP side by side (limit pressures, pivots, time, memory);
* ``--large``: footings of about 10,000, 20,000 and 50,000 cells (phi = 20 deg,
  N = 24), with the growth exponent of the time per increment in the number of cells
  (fitted from the 3,552-cell mesh up to 25,000 cells); ``--large-max N`` stops after
  the first mesh of more than N cells.

Run: ``.venv/bin/python benchmarks/bench_plasticity.py`` (about 2 minutes on 2 cores);
``--quick`` runs the two coarser meshes only (no bounds checked).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import resource
import sys
import time
from typing import Any

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np
from dolfinx import fem

import dda_fenicsx as dda

COHESION = 1.0e4
MESHES = (0.2, 0.1, 0.05)  # element size at the footing edge (m), coarse to fine


def bearing_factor(phi: float) -> float:
    """Prandtl's N_c for a weightless layer."""
    if phi == 0.0:
        return 2.0 + math.pi
    t = math.tan(math.radians(phi))
    n_q = math.exp(math.pi * t) * math.tan(math.radians(45.0 + phi / 2.0)) ** 2
    return (n_q - 1.0) / t


def footing(
    phi: float,
    planes: int,
    edge_size: float,
    plastic_lcp: str = "auto",
    mesh_size: float | None = None,
) -> dict:
    """Push the footing to its limit; return the limit pressure and the LCP statistics.

    ``mesh_size`` (far from the footing) defaults to 0.5 m for phi = 0 and 0.6 m else.
    """
    width, depth, settlements = (
        (6.0, 3.0, [2, 4, 6, 8, 10, 13, 16, 20, 25, 30, 35, 40, 50, 60, 80, 100])
        if phi == 0.0
        else (10.0, 5.0, [10, 20, 30, 40, 50, 60, 70, 80, 100, 120, 140, 170, 200, 250, 300])
    )
    layout = dda.geometry.strip_footing(
        half_width=1.0,
        width=width,
        depth=depth,
        mesh_size=(0.5 if phi == 0.0 else 0.6) if mesh_size is None else mesh_size,
        footing_mesh_size=edge_size,
        grading=0.25,
    )
    model = layout.to_model()
    model.body(
        "soil",
        dda.MohrCoulomb(
            E=1.0e8, nu=0.3, cohesion=COHESION, friction_angle=phi, dilatancy=1.0, planes=planes
        ),
    )
    model.fix("soil_bottom")
    model.fix("soil_side", (0,))
    model.fix("soil_symmetry", (0,))
    model.prescribe("soil_footing", (None, -1.0e-4))
    run = dda.StaticAnalysis(model, verbose=False, update_geometry=False, plastic_lcp=plastic_lcp)
    dofs = fem.locate_dofs_topological(
        run.V.sub(1), 1, model.facet_tags.find(model.boundary_tag("soil_footing"))
    )
    pressures, sizes, pivots, seconds = [], [], [], []
    start = time.perf_counter()
    for result in run.steps(settlements):
        pressures.append(-result.reaction[dofs].sum() / COHESION)
        sizes.append(result.lcp_size)
        pivots.append(result.pivots)
    seconds = time.perf_counter() - start
    return {
        "cells": model.mesh.topology.index_map(2).size_local,
        "q": pressures[-1],
        "plateau": abs(pressures[-1] - pressures[-2]) / pressures[-1],
        "lcp": max(sizes),
        "all_planes": result.plastic.total_planes,
        "pivots": float(np.mean(pivots)),
        "time": seconds / len(settlements),
        "increments": len(settlements),
    }


def _child(arguments: tuple) -> dict:
    """Run :func:`footing` in this (child) process; add its peak resident memory (MB)."""
    row = footing(*arguments)
    row["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return row


def measured(*arguments: Any) -> dict:
    """:func:`footing` with these arguments in a fresh child process (its own peak memory)."""
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        return pool.apply(_child, (arguments,))


def compare() -> None:
    """The dense and the structured LCP side by side on two footings (phi = 20, N = 24)."""
    print("| cells | LCP form | q / c | pivots / incr. | s / incr. | peak MB |")
    print("|---|---|---|---|---|---|")
    for size in (0.2, 0.05):
        rows = {form: measured(20.0, 24, size, form) for form in ("dense", "auto")}
        for form, row in rows.items():
            label = "structured" if form == "auto" else form
            print(
                f"| {row['cells']} | {label} | {row['q']:.10f} | {row['pivots']:.0f} | "
                f"{row['time']:.2f} | {row['peak_mb']:.0f} |",
                flush=True,
            )
        dense, structured = rows["dense"]["q"], rows["auto"]["q"]
        print(
            f"| | speed-up {rows['dense']['time'] / rows['auto']['time']:.1f}x | "
            f"relative difference of q {abs(dense - structured) / dense:.1e} | | | |",
            flush=True,
        )


LARGE = ((0.6, 0.05), (0.3, 0.03), (0.2, 0.02), (0.125, 0.0125))  # (far, edge) sizes, m


def large(max_cells: int) -> None:
    """Footings of about 3,500 to 50,000 cells (phi = 20, N = 24) and the growth exponent."""
    exact = bearing_factor(20.0)
    print("| cells | q / c | ratio to Prandtl | pivots / incr. | s / incr. | peak MB |")
    print("|---|---|---|---|---|---|")
    rows = []
    for far, edge in LARGE:
        row = measured(20.0, 24, edge, "auto", far)
        rows.append(row)
        print(
            f"| {row['cells']} | {row['q']:.4f} | {row['q'] / exact:.4f} | "
            f"{row['pivots']:.0f} | {row['time']:.2f} | {row['peak_mb']:.0f} |",
            flush=True,
        )
        if row["cells"] > max_cells:
            break
    fitted = [r for r in rows if r["cells"] <= 25_000]
    if len(fitted) >= 2:
        cells = np.log([r["cells"] for r in fitted])
        times = np.log([r["time"] for r in fitted])
        k = float(np.polyfit(cells, times, 1)[0])
        print(
            f"growth exponent of s / increment in cells, {fitted[0]['cells']} to "
            f"{fitted[-1]['cells']} cells: {k:.2f}"
        )


def main(quick: bool = False) -> int:
    cases = [(0.0, 6, (0.85, 1.03)), (0.0, 24, (0.97, 1.03)), (20.0, 24, (0.95, 1.05))]
    meshes = MESHES[:2] if quick else MESHES
    print(
        "| phi | N | edge size | cells | q / c | exact | ratio | last-step change | "
        "LCP (candidates) | LCP (all planes) | pivots / incr. | s / incr. |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    failures = []
    for phi, planes, (low, high) in cases:
        exact = bearing_factor(phi)
        for size in meshes:
            row = footing(phi, planes, size)
            ratio = row["q"] / exact
            print(
                f"| {phi:g} | {planes} | {size:g} | {row['cells']} | {row['q']:.4f} | "
                f"{exact:.4f} | {ratio:.4f} | {row['plateau']:.1e} | {row['lcp']} | "
                f"{row['all_planes']} | {row['pivots']:.0f} | {row['time']:.2f} |",
                flush=True,
            )
        if not quick and not (low <= ratio <= high):
            failures.append(
                f"phi = {phi:g}, N = {planes}: ratio {ratio:.4f} not in [{low}, {high}]"
            )
    for failure in failures:
        print("FAILED:", failure)
    if not quick and not failures:
        print("all limit pressures on the finest mesh are within their bounds")
    return 1 if failures else 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--quick", action="store_true", help="the two coarser meshes only")
    parser.add_argument("--compare", action="store_true", help="dense and structured LCP")
    parser.add_argument("--large", action="store_true", help="10,000 to 50,000 cells")
    parser.add_argument("--large-max", type=int, default=60_000, help="largest mesh (cells)")
    args = parser.parse_args()
    if args.compare:
        compare()
    elif args.large:
        large(args.large_max)
    else:
        sys.exit(main(quick=args.quick))
