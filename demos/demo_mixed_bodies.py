# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # One body of each kind in one analysis
#
# The paper's generalized elements (docs/method.md, section 2) mixed in one model:
#
# * a Mohr-Coulomb **elasto-plastic** soil layer (FE body, fixed at its bottom);
# * on it an **elastic** FE block, a **DDA block** (Shi's first-order block: rigid
#   motion and constant strain, 6 dofs) and a **rigid** block (3 dofs);
# * all joints frictional.
#
# The blocks are heavy enough to make soil cells under their edges yield (the
# contact stress is singular at a stiff block's edge). Every
# body's operators come from the same UFL forms; the rigid and DDA blocks are the FE
# space reduced by their map T. First a static analysis under gravity: the base
# reaction must equal the total weight (the reference). Then, from the unloaded
# state, a dynamic analysis where gravity acts suddenly: the blocks drop onto the
# soil, which yields, and the energy bookkeeping (kinetic, strain, friction and
# plastic dissipation) must balance.

# %%
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

from dolfinx import fem

import dda_fenicsx as dda
from dda_fenicsx.plot import plot_result
from dda_fenicsx.results import comparison_line

g = 9.81
output = Path("output")

# %% The model
KINDS = {"elastic": "fe", "dda": "dda", "rigid": "rigid"}
blocks = [("elastic", -1.3), ("dda", -0.25), ("rigid", 0.8)]
layout = dda.geometry.rectangles(
    [("soil", -2.0, -0.6, 4.0, 0.6)] + [(name, x0, 0.0, 0.5, 0.5) for name, x0 in blocks],
    mesh_size={"soil": 0.1, "elastic": 0.1, "dda": 0.25, "rigid": 0.5},
    conforming=False,
)
soil = dda.MohrCoulomb(
    E=2e7, nu=0.3, cohesion=5e3, friction_angle=20.0, dilatancy=0.0, density=1800.0
)
rock = dda.Elastic(E=1e9, nu=0.25, density=5000.0)


def build():
    """The model with its bodies, joints and gravity."""
    model = layout.to_model()
    model.body("soil", soil, fixed="soil_bottom")
    for name, kind in KINDS.items():
        model.body(name, rock, kind=kind)
        model.joint(name, "soil", dda.Joint(friction_angle=30.0))
    model.gravity((0.0, -g), scaled=True)  # ramped by the load factor in the static run
    return model


# %% Static: settle under gravity
model = build()
weight = sum(  # on the reference configuration (mass is conserved)
    body.material.density * g * fem.assemble_scalar(fem.form(1.0 * model.measure(name)))
    for name, body in model.bodies.items()
)
static = dda.StaticAnalysis(model, output=output / "mixed_static")
result = static.run([0.25, 0.5, 0.75, 1.0])[-1]
reaction = float(result.reaction[1::2].sum())
plastic_cells = int((result.plastic.zone > 0).sum())
print(f"static: base reaction {reaction:.6f} N/m, total weight {weight:.6f} N/m")
print(
    f"static: {plastic_cells} soil cells have yielded; LCP by the {result.condensation} "
    "condensation"
)
for name in ("dda", "rigid"):
    dofs = ", ".join(f"{value:.3e}" for value in static.generalized_dofs(name))
    print(f"  {name} block generalized displacement: ({dofs})")
picture = plot_result(
    result, output / "mixed_static.png", component="plastic_zone", scale=20.0,
    title="Mixed bodies: plastic zone",
)  # fmt: skip

# %% Dynamic: the blocks drop onto the soil from rest
dynamic_model = build()
dynamic = dda.DynamicAnalysis(
    dynamic_model,
    2e-3,
    newmark="contact-stabilized",  # energy-conserving: the balance can be checked
    output=output / "mixed_dynamic",
    progress_every=50,
)
last = dynamic.run(100)[-1]
energy = last.energy
print(
    f"dynamic: t = {last.time:.3f} s, kinetic {energy['kinetic']:.3e} J/m, strain "
    f"{energy['strain']:.3e}, friction {energy['friction_dissipation']:.3e}, plastic "
    f"{energy['plastic_dissipation']:.3e}, balance error {energy['balance_error']:.2e}"
)
print(f"dynamic: {int((last.plastic.zone > 0).sum())} soil cells have yielded")
print(f"pictures: {picture}")

print(
    comparison_line(
        "mixed_bodies",
        "static base reaction (N/m) against the total weight",
        reaction,
        weight,
        {
            "kinds": {"soil": "fe (Mohr-Coulomb)", **KINDS},
            "soil": {"E": soil.E, "nu": soil.nu, "c": soil.cohesion, "phi": 20.0},
            "blocks": {"E": rock.E, "nu": rock.nu, "density": rock.density, "size": 0.5},
            "g": g,
            "dynamic_energy_balance_error": energy["balance_error"],
            "static_plastic_cells": plastic_cells,
        },
    )
)
