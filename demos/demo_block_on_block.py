# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # A block resting on a fixed block
#
# An elastic block (1 m x 0.5 m) rests under gravity on a larger elastic
# base that is fixed at its bottom. The block is held only by its contacts
# (its stiffness matrix alone is singular). The exact answer: the contact
# pressure integrates to the block's weight W = rho g b h, the shear sums to
# zero, and every pair is closed and sticking (README.md, "What is verified").
# We solve it with conforming and with non-matching interface meshes.

# %%
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import dda_fenicsx as dda
from dda_fenicsx.plot import plot_result
from dda_fenicsx.results import comparison_line

# %% Parameters
rho, g = 2600.0, 9.81
width, height = 1.0, 0.5
rock = dda.Elastic(E=1.0e9, nu=0.25, density=rho)
joint = dda.Joint(friction_angle=35.0)
weight = rho * g * width * height


# %% One analysis per interface mesh
def rest(conforming: bool):
    """Solve the block on the base; return the model and the increment's result."""
    layout = dda.geometry.block_on_base(
        block_width=width, block_height=height, mesh_size=0.1, conforming=conforming
    )
    model = layout.to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", joint)
    model.gravity((0.0, -g))
    label = "conforming" if conforming else "non-matching"
    run = dda.StaticAnalysis(model, output=f"output/block_on_block_{label.replace('-', '_')}")
    return model, run.run([1.0])[-1]


rows = []
for conforming in (True, False):
    model, result = rest(conforming)
    contacts = result.contacts
    normal = float(contacts.normal_force.sum())
    shear = float(contacts.shear_force.sum())
    states = contacts.states()
    rows.append((conforming, normal, shear, states, result, model))
    print(
        f"{'conforming' if conforming else 'non-matching':>13}: {len(contacts)} pairs {states}, "
        f"total normal force {normal:.10g} N (weight {weight:.10g} N, rel. error "
        f"{abs(normal - weight) / weight:.2e}), total shear {shear:.2e} N"
    )

# %% Picture of the non-matching case (deformed shape coloured by stress)
picture = plot_result(
    rows[-1][4],
    Path("output") / "block_on_block.png",
    component="yy",
    title="Block on block, non-matching interface",
)
print(f"picture: {picture}")

# %% Comparison with the reference
worst = max(rows, key=lambda row: abs(row[1] - weight))
print(
    comparison_line(
        "block_on_block",
        "total normal contact force (N)",
        worst[1],
        weight,
        {
            "E": rock.E,
            "nu": rock.nu,
            "density": rho,
            "g": g,
            "block_width": width,
            "block_height": height,
            "friction_angle": joint.friction_angle,
            "plane": rock.plane,
            "largest_shear_sum_N": max(abs(row[2]) for row in rows),
            "all_closed_and_sticking": all(row[3]["stick"] == sum(row[3].values()) for row in rows),
        },
    )
)
