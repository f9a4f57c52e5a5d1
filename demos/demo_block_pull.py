# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # A block pulled along a fixed base: stick, partial slip, gross sliding
#
# An elastic block of weight W rests on a fixed elastic base through a
# Mohr-Coulomb joint (friction angle phi, cohesion c, tensile strength T) over
# a contact length l. A horizontal pull P on its left face grows in load
# increments. The block sticks while P < c l + W tan(phi) and slides beyond
# (Coulomb's friction law with cohesion; README.md, "What is verified").
#
# Every increment is one LCP: the contact states (stick / slip / open) come
# out of the complementarity solution, with no penalty and no open-close
# iteration. Slip appears first at the block's edges (partial slip, physical
# and reported); gross sliding means no static equilibrium exists, which the
# static analysis reports as a named limit.
#
# Three joints:
# 1. c = 0 (pure friction), load control;
# 2. a ductile joint, c > 0 and T > 0 with residual values equal to the peak,
#    load control;
# 3. a brittle joint (residual c and T = 0), under displacement control of
#    the left face: the edge pairs debond first, so the peak may be lower than
#    c l + W tan(phi), and afterwards the interface carries W tan(phi).

# %%
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import dda_fenicsx as dda
from dda_fenicsx.plot import plot_result
from dda_fenicsx.results import comparison_line

# %% Parameters
rho, g = 2600.0, 9.81
width, height = 1.0, 0.5
rock = dda.Elastic(E=1.0e9, nu=0.25, density=rho)
phi, cohesion, tension = 30.0, 5.0e3, 5.0e3
weight = rho * g * width * height
friction_strength = weight * np.tan(np.radians(phi))
output = Path("output")

# load factors: coarse to 0.95 of the strength, then fine across it
ramp = np.concatenate(
    [np.linspace(0.1, 0.95, 18), [0.97, 0.98, 0.99, 0.995, 0.9999, 1.005, 1.01, 1.05]]
)


def block_on_base(joint: dda.Joint, conforming: bool = True):
    """The model: block on a fixed base with the given joint, under gravity."""
    model = dda.geometry.block_on_base(
        block_width=width, block_height=height, mesh_size=0.1, conforming=conforming
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", joint)
    model.gravity((0.0, -g))
    return model


def pull_under_load_control(name: str, joint: dda.Joint):
    """Ramp the pull P = load_factor * (c l + W tan phi); return strength, run, curve."""
    strength = joint.cohesion * width + friction_strength
    model = block_on_base(joint)
    model.traction("block_left", (strength / height, 0.0))  # P = strength at factor 1
    run = dda.StaticAnalysis(model, output=output / f"pull_{name}", verbose=False)
    block = model.body_tag("block")
    curve = []
    for result in run.steps(ramp):
        pull = result.load_factor * strength
        shear = -result.contacts.force_on(block)[0]  # friction on the block resists P
        curve.append((pull, shear, result.contacts.states()["slip"], len(result.contacts)))
    return strength, run, np.array(curve)


# %% Cases 1 and 2: load control
summary = {}
for name, joint in (
    ("frictional", dda.Joint(friction_angle=phi)),
    (
        "ductile",
        dda.Joint(
            friction_angle=phi,
            cohesion=cohesion,
            tensile_strength=tension,
            residual_cohesion=cohesion,
            residual_tensile_strength=tension,
        ),
    ),
):
    strength, run, curve = pull_under_load_control(name, joint)
    equilibrium_error = np.max(np.abs(curve[:, 1] - curve[:, 0]) / curve[:, 0])
    first_slip = curve[np.argmax(curve[:, 2] > 0), 0] if (curve[:, 2] > 0).any() else None
    limit = run.limit
    print(f"\n{name} joint: c l + W tan(phi) = {strength:.6g} N")
    print(
        f"  static equilibrium below the limit: max |total shear - P| / P = "
        f"{equilibrium_error:.2e} over {len(curve)} increments"
    )
    if first_slip is not None:
        print(
            f"  partial slip from P = {first_slip:.6g} N ({first_slip / strength:.3f} of the "
            "strength): edge pairs slip first"
        )
    print(f"  {limit.message if limit else 'no limit reached'}")
    summary[name] = {
        "strength": strength,
        "last_equilibrium": limit.last_accepted * strength if limit else None,
        "limit": limit.load_factor * strength if limit else None,
        "equilibrium_error": float(equilibrium_error),
        "curve": curve,
        "result": run.results[-1],
    }

# %% Case 3: brittle joint under displacement control
brittle = dda.Joint(friction_angle=phi, cohesion=cohesion, tensile_strength=tension)
model = block_on_base(brittle)
pull_displacement = 1.0e-4
model.prescribe("block_left", (pull_displacement, None))
run = dda.StaticAnalysis(model, output=output / "pull_brittle", verbose=False)
brittle_curve = []
block = model.body_tag("block")
for result in run.steps(np.linspace(0.02, 1.0, 50)):
    shear = -result.contacts.force_on(block)[0]
    states = result.contacts.states()
    brittle_curve.append(
        (result.load_factor * pull_displacement, shear, states["slip"], len(result.contacts))
    )
brittle_curve = np.array(brittle_curve)
peak = float(brittle_curve[:, 1].max())
residual = float(brittle_curve[-5:, 1].mean())
brittle_strength = cohesion * width + friction_strength
residual_error = abs(residual - friction_strength) / friction_strength
print(
    f"\nbrittle joint: peak pull {peak:.6g} N ({peak / brittle_strength:.3f} of c l + W tan phi "
    f"= {brittle_strength:.6g} N); after debonding the interface carries {residual:.6g} N, "
    f"W tan(phi) = {friction_strength:.6g} N (rel. error {residual_error:.2e})"
)

# %% Table
print("\n| joint | c l + W tan phi (N) | last equilibrium (N) | limit (N) | error of the limit |")
print("|---|---|---|---|---|")
for name, row in summary.items():
    error = abs(row["limit"] - row["strength"]) / row["strength"] if row["limit"] else float("nan")
    print(
        f"| {name} | {row['strength']:.6g} | {row['last_equilibrium']:.6g} | "
        f"{row['limit']:.6g} | {error:.2%} |"
    )
print(
    f"| brittle (displacement control) | {brittle_strength:.6g} | peak {peak:.6g} | "
    f"residual {residual:.6g} | residual vs W tan phi {residual_error:.2%} |"
)

# %% Pictures: the ductile block just before sliding, and the pull curves
picture = plot_result(
    summary["ductile"]["result"],
    output / "block_pull.png",
    component="xy",
    title="Ductile joint just before gross sliding",
)
figure, axes = plt.subplots(figsize=(7, 4.5))
for name, row in summary.items():
    axes.plot(row["curve"][:, 0], row["curve"][:, 1], "o-", ms=3, label=f"{name} (load control)")
axes.plot(brittle_curve[:, 1], brittle_curve[:, 1], alpha=0)
axes.set_xlabel("pull P (N)")
axes.set_ylabel("total interface shear (N)")
axes.legend()
twin = axes.twiny()
twin.plot(
    brittle_curve[:, 0] * 1e3,
    brittle_curve[:, 1],
    "s-",
    ms=3,
    color="C3",
    label="brittle (displacement control)",
)
twin.set_xlabel("prescribed pull displacement (mm), brittle case")
twin.axhline(friction_strength, color="C3", ls=":", lw=1)
twin.legend(loc="lower right")
figure.tight_layout()
figure.savefig(output / "block_pull_curves.png", dpi=120)
print(f"pictures: {picture}, {output / 'block_pull_curves.png'}")

# %% Comparison with the reference (the ductile joint's gross-sliding load)
ductile = summary["ductile"]
print(
    comparison_line(
        "block_pull",
        "gross sliding load of the ductile joint (N)",
        ductile["limit"],
        ductile["strength"],
        {
            "E": rock.E,
            "nu": rock.nu,
            "density": rho,
            "g": g,
            "block_width": width,
            "block_height": height,
            "contact_length": width,
            "friction_angle": phi,
            "cohesion": cohesion,
            "tensile_strength": tension,
            "frictional_limit_N": summary["frictional"]["limit"],
            "frictional_reference_N": summary["frictional"]["strength"],
            "brittle_peak_N": peak,
            "brittle_residual_N": residual,
            "brittle_residual_reference_N": friction_strength,
            "max_equilibrium_error": max(r["equilibrium_error"] for r in summary.values()),
        },
    )
)
