# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # Prandtl's strip footing on a Mohr-Coulomb layer
#
# A rigid, smooth strip footing of width B = 2 m is pushed into a weightless
# layer of cohesion c with phi = 0 (Tresca). Prandtl's limit pressure is
# q = (2 + pi) c = 5.14 c (L. Prandtl 1920, Über die Härte plastischer Körper,
# Nachr. Ges. Wiss. Göttingen, Math.-Phys. Kl., 74-85). By symmetry we model
# half of the layer; the footing is a prescribed vertical displacement with
# free horizontal motion (smooth), increased step by step (displacement
# control), so the analysis follows the load-displacement curve up to the
# limit plateau.
#
# Every cell carries six yield planes (the paper's inscribed hexagon); the
# plastic multipliers of the cells near yield are LCP unknowns, solved by Lemke
# with any contact in one LCP per increment. The mesh is crossed-diagonal:
# constant-strain triangles so arranged do not lock under isochoric plastic
# flow. The analysis keeps the reference geometry (``update_geometry=False``),
# as Prandtl's solution does.
#
# The inscribed hexagon is a lower bound of the circle (0.87 c to c), and the
# finite elements overestimate: tests/demos/test_demos.py accepts 0.85 to 1.03 of
# 5.14 c.
# `benchmarks/bench_plasticity.py` runs the mesh refinement with 6 and 24
# planes, and phi = 20 deg.

# %%
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import matplotlib.pyplot as plt
import numpy as np
from dolfinx import fem

import dda_fenicsx as dda
from dda_fenicsx.plot import plot_result
from dda_fenicsx.results import comparison_line

# %% Parameters
c, E, nu = 1.0e4, 1.0e8, 0.3  # Pa
half_width = 1.0  # B / 2 (m)
settlement = 1.0e-4  # prescribed settlement per unit load factor (m)
prandtl = (2.0 + np.pi) * c
output = Path("output")

# %% The model: half layer, rigid smooth footing under displacement control
layout = dda.geometry.strip_footing(
    half_width=half_width,
    width=6.0,
    depth=3.0,
    mesh_size=0.6,
    footing_mesh_size=0.08,
    grading=0.3,
)
model = layout.to_model()
soil = dda.MohrCoulomb(E=E, nu=nu, cohesion=c, friction_angle=0.0, planes=6)
model.body("soil", soil)
model.fix("soil_bottom")
model.fix("soil_side", (0,))
model.fix("soil_symmetry", (0,))
model.prescribe("soil_footing", (None, -settlement))
print(f"{model.mesh.topology.index_map(2).size_local} cells, {soil.planes} yield planes per cell")

# %% Load the footing step by step and record the mean footing pressure
run = dda.StaticAnalysis(model, output=output / "strip_footing", update_geometry=False)
footing_dofs = fem.locate_dofs_topological(
    run.V.sub(1), 1, model.facet_tags.find(model.boundary_tag("soil_footing"))
)
curve = [(0.0, 0.0)]
for result in run.steps([2, 4, 6, 8, 10, 13, 16, 20, 25, 30, 40, 50, 60, 80]):
    pressure = -result.reaction[footing_dofs].sum() / half_width
    curve.append((settlement * result.load_factor, pressure))
    print(
        f"  settlement {curve[-1][0] * 1e3:.2f} mm  q / c = {pressure / c:.4f}  "
        f"LCP {result.lcp_size} of {result.plastic.total_planes} planes"
    )
settlements, pressures = np.array(curve).T
limit = pressures[-1]
plateau = abs(pressures[-1] - pressures[-2]) / pressures[-1]
print(
    f"limit pressure q = {limit / c:.4f} c (Prandtl 5.1416 c); "
    f"last step changed it by {plateau:.1e}"
)

# %% Pictures: load-displacement curve and the plastic zone at the limit
figure, axes = plt.subplots(figsize=(6, 4))
axes.plot(settlements * 1e3, pressures / c, "o-", label="dda-fenicsx, hexagon (N = 6)")
axes.axhline(prandtl / c, color="k", linestyle="--", label="Prandtl, 2 + pi")
axes.axhline(np.cos(np.pi / 6) * prandtl / c, color="gray", linestyle=":", label="0.87 x Prandtl")
axes.set_xlabel("settlement (mm)")
axes.set_ylabel("mean footing pressure q / c")
axes.legend(loc="lower right")
figure.tight_layout()
output.mkdir(exist_ok=True)
figure.savefig(output / "strip_footing_curve.png", dpi=120)
zone = plot_result(
    result,
    output / "strip_footing_plastic_zone.png",
    component="plastic_zone",
    title="Plastic zone at the limit (2: yielding now)",
)
print(f"pictures: {output / 'strip_footing_curve.png'}, {zone}")

# %% Comparison with Prandtl
print(
    comparison_line(
        "strip_footing",
        "limit pressure of a rigid smooth strip footing, phi = 0, 6 planes (Pa)",
        limit,
        prandtl,
        {
            "cohesion": c,
            "friction_angle": 0.0,
            "planes": 6,
            "E": E,
            "nu": nu,
            "footing_width": 2 * half_width,
            "cells": int(model.mesh.topology.index_map(2).size_local),
            "ratio": limit / prandtl,
            "last_step_change": plateau,
        },
    )
)
