# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # An elastic footing pressed into a Mohr-Coulomb layer through a frictional joint
#
# Plasticity and contact in one LCP. A stiff elastic footing block (B = 2 m)
# rests on a weightless Tresca layer (cohesion c, phi = 0) through a frictional
# joint (phi_j = 30 deg, no cohesion): a rough footing. The whole footing is
# modelled (a half model would make the footing and the layer meet at corners
# on the symmetry plane, where their relative tangential motion is
# prescribed). The footing's top is pushed down step by step (displacement
# control). Each increment solves one LCP whose unknowns are the contact flows
# of the joint's pairs and the plastic multipliers of the cells near yield; the
# force reaches the soil only through the contact forces.
#
# For phi = 0 the limit pressure of a rough footing is Prandtl's as for a smooth
# one, q = (2 + pi) c (L. Prandtl 1920, Über die Härte plastischer Körper,
# Nachr. Ges. Wiss. Göttingen, Math.-Phys. Kl., 74-85); the inscribed hexagon
# (6 planes) and the mesh give a value a few per cent off it. Under the rough footing an elastic
# wedge forms (cells that yielded early and then stopped flowing), and the
# joint sticks.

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
c = 1.0e4  # Pa
half_width, height = 1.0, 0.5  # m
settlement = 1.0e-4  # m per unit load factor
prandtl = (2.0 + np.pi) * c
output = Path("output")

# %% The model: footing block on the half layer
layout = dda.geometry.strip_footing(
    half_width=half_width,
    width=4.0,
    depth=2.0,
    mesh_size=0.8,
    footing_mesh_size=0.12,
    grading=0.3,
    footing_height=height,
    symmetric=False,
)
model = layout.to_model()
model.body("soil", dda.MohrCoulomb(E=1.0e8, nu=0.3, cohesion=c, friction_angle=0.0))
model.body("footing", dda.Elastic(E=1.0e10, nu=0.2))
model.fix("soil_bottom")
model.fix("soil_side", (0,))
model.prescribe("footing_top", (0.0, -settlement))
model.joint("footing", "soil", dda.Joint(friction_angle=30.0))

# %% Push the footing down and record its mean pressure
run = dda.StaticAnalysis(model, output=output / "rough_footing")
top = fem.locate_dofs_topological(
    run.V.sub(1), 1, model.facet_tags.find(model.boundary_tag("footing_top"))
)
curve = [(0.0, 0.0)]
for result in run.steps([3, 6, 10, 15, 20, 30, 40, 50]):
    pressure = -result.reaction[top].sum() / (2 * half_width)
    curve.append((settlement * result.load_factor, pressure))
    states = result.contacts.states()
    print(
        f"  settlement {curve[-1][0] * 1e3:.2f} mm  q / c = {pressure / c:.4f}  pairs: "
        f"stick {states['stick']}, slip {states['slip']}, open {states['open']}  "
        f"plastic cells {int((result.plastic.zone == 2).sum())}"
    )
settlements, pressures = np.array(curve).T
limit = pressures[-1]

# %% The joint carries the load: contact forces balance the footing's reaction
contact_force = result.contacts.force_on(model.body_tag("soil"))[1]
load = limit * 2 * half_width
balance = abs(-contact_force - load) / load
print(f"contact force on the soil {-contact_force:.1f} N, footing load {load:.1f} N")
print(f"relative difference {balance:.1e}")

# %% Pictures
figure, axes = plt.subplots(figsize=(6, 4))
axes.plot(settlements * 1e3, pressures / c, "o-", label="rough footing on a frictional joint")
axes.axhline(prandtl / c, color="k", linestyle="--", label="Prandtl, 2 + pi")
axes.set_xlabel("settlement (mm)")
axes.set_ylabel("mean footing pressure q / c")
axes.legend(loc="lower right")
figure.tight_layout()
output.mkdir(exist_ok=True)
figure.savefig(output / "rough_footing_curve.png", dpi=120)
zone = plot_result(
    result,
    output / "rough_footing_plastic_zone.png",
    component="plastic_zone",
    title="Plastic zone (2: yielding now) and pair states",
)
print(f"pictures: {output / 'rough_footing_curve.png'}, {zone}")

# %% Comparison with Prandtl
print(
    comparison_line(
        "rough_footing",
        "limit pressure of an elastic footing on a Tresca layer through a frictional joint (Pa)",
        limit,
        prandtl,
        {
            "cohesion": c,
            "friction_angle": 0.0,
            "planes": 6,
            "joint_friction_angle": 30.0,
            "footing_width": 2 * half_width,
            "contact_force_balance": balance,
            "ratio": limit / prandtl,
        },
    )
)
