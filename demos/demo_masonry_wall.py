# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # A rigid-block masonry wall under gravity
#
# A running-bond wall of 55 rigid bricks (0.4 m x 0.2 m, 10 courses, half bricks
# at the ends of every other course) stands on a rigid base fixed at its bottom;
# every joint is frictional (30 degrees). A rigid brick has 3 degrees of freedom
# and rests on at least two corners, so its contacts are redundant (the paper's
# S = G A^-1 C_R is singular): the increment is condensed with the contact forces as
# LCP unknowns (the force-based, Stewart-Trinkle condensation, docs/method.md, section 6.3).
#
# Checks (README.md, "What is verified"):
#
# * standing: the total base reaction equals the total weight, and no brick moves;
# * on a base tilted by 35 degrees, beyond the friction angle, the wall slides:
#   the static analysis reports the lost equilibrium, and in a dynamic run a
#   squat wall (4 courses, 18 bricks) slides on its base as one body, with
#   a = g (sin(alpha) - cos(alpha) tan(phi)). (The tall wall does not: its head
#   joints carry no force, every bed joint is at its friction limit, and its
#   bricks rock as they slide, so the one-body formula is no reference for it.)

# %%
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np
from dolfinx import fem

import dda_fenicsx as dda
from dda_fenicsx.dynamics import settle_on_incline
from dda_fenicsx.plot import plot_result
from dda_fenicsx.results import comparison_line

g, rho, phi = 9.81, 2000.0, 30.0
rows, bricks_per_row = 10, 5
output = Path("output")


def build(rows: int, bricks_per_row: int, slope: float = 0.0):
    """The wall of rigid bricks on a rigid base, with gravity tilted by ``slope`` degrees."""
    layout = dda.geometry.brick_wall(
        rows, bricks_per_row, brick_width=0.4, brick_height=0.2, mesh_size=0.4
    )
    model = layout.to_model()
    rock = dda.Elastic(E=1e10, nu=0.2, density=rho)
    for name in model.bodies:
        model.body(name, rock, kind="rigid", fixed="base_bottom" if name == "base" else None)
    model.default_joint = dda.Joint(friction_angle=phi)
    angle = np.radians(slope)
    model.gravity((g * np.sin(angle), -g * np.cos(angle)))
    return model


# %% The wall stands
model = build(rows, bricks_per_row)
weight = rho * g * fem.assemble_scalar(fem.form(1.0 * model.measure()))
bricks = [name for name in model.bodies if name != "base"]
run = dda.StaticAnalysis(model, search_distance=0.05, output=output / "masonry_wall")
result = run.run([1.0])[-1]
reaction = float(result.reaction[1::2].sum())
motion = max(np.abs(run.generalized_dofs(name)).max() for name in bricks)
print(
    f"{len(bricks)} rigid bricks: base reaction {reaction:.6f} N/m, weight {weight:.6f} N/m, "
    f"relative error {abs(reaction - weight) / weight:.1e}"
)
print(
    f"largest brick motion {motion:.1e}; pairs {len(result.contacts)} "
    f"{result.contacts.states()}; LCP {result.lcp_size} unknowns ({result.condensation} "
    f"condensation), {result.pivots} pivots, {sum(result.timings.values()):.2f} s"
)
picture = plot_result(result, output / "masonry_wall.png", scale=1.0, title="Rigid-block wall")

# %% Tilted beyond the friction angle, it slides
slope = 35.0
tilted = dda.StaticAnalysis(build(rows, bricks_per_row, slope), search_distance=0.05, verbose=False)
list(tilted.steps([1.0], limit_tolerance=None))  # friction: no load factor is carried
print(f"tilted by {slope:g} deg (static): {tilted.limit.message if tilted.limit else 'stands'}")

sliding = build(4, 4)
settled = settle_on_incline(sliding, slope, gravity=g)
dynamic = dda.DynamicAnalysis(
    sliding, 2e-3, newmark="shi", initial=settled, search_distance=0.05, verbose=False
)
bricks = [name for name in sliding.bodies if name != "base"]
start = {name: dynamic.generalized_dofs(name)[0] for name in bricks}
results = dynamic.run(100)
a = g * (np.sin(np.radians(slope)) - np.cos(np.radians(slope)) * np.tan(np.radians(phi)))
expected = 0.5 * a * dynamic.time**2
travel = np.array([dynamic.generalized_dofs(name)[0] - start[name] for name in bricks])
print(
    f"tilted by {slope:g} deg (dynamic, {len(bricks)} bricks): after {dynamic.time:.2f} s "
    f"every brick travelled "
    f"{travel.min():.5f} to {travel.max():.5f} m downslope; rigid sliding on the base: "
    f"{expected:.5f} m (error {np.abs(travel - expected).max() / expected:.1e})"
)
slide_picture = plot_result(
    results[-1], output / "masonry_wall_sliding.png", scale=1.0, title="Sliding wall"
)
print(f"pictures: {picture}, {slide_picture}")

print(
    comparison_line(
        "masonry_wall",
        "base reaction (N/m) of a 55-brick rigid wall against its weight",
        reaction,
        weight,
        {
            "rows": rows,
            "bricks_per_row": bricks_per_row,
            "brick": [0.4, 0.2],
            "density": rho,
            "g": g,
            "friction_angle": phi,
            "tilted_slope_deg": slope,
            "tilted_travel_error": float(np.abs(travel - expected).max() / expected),
        },
    )
)
