# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # A block sliding down an incline (Newmark dynamics)
#
# A 1 m x 0.5 m block rests on an incline of angle alpha = 30 deg through a
# frictional joint with phi = 20 deg < alpha, and is released from rest. A
# rigid block slides with a = g (sin alpha - cos alpha tan phi):
# d(t) = a t^2 / 2 (Newton's second law with Coulomb friction). The incline is
# modelled in the slope's frame: the base is horizontal and gravity is tilted by
# alpha. The block first settles statically under the normal component of its
# weight, so it starts at rest in equilibrium normal to the slope.
#
# Every step searches the contact pairs and solves one LCP; no penalty. We compare
# three Newmark schemes:
#
# * Shi's DDA choice (1/2, 1): dissipative, exact for a constant acceleration;
# * average acceleration (1/4, 1/2): energy-conserving, but its position-level
#   contact forces chatter (known for trapezoidal Newmark with unilateral contact);
# * contact-stabilized Newmark (Deuflhard, Krause & Ertel 2008);
#
# and the contact-stabilized scheme with Rayleigh (stiffness-proportional) damping.
#
# A stiff block (E = 50 GPa) is the rigid-block reference case. The softer
# E = 1 GPa block of the chatter trial sticks for its first steps while shear
# stress builds up in it, so it gains a little more travel than the rigid formula.

# %%
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np

import dda_fenicsx as dda
from dda_fenicsx.dynamics import settle_on_incline
from dda_fenicsx.plot import animate, plot_result
from dda_fenicsx.results import comparison_line

# %% Parameters
g, rho = 9.81, 2600.0
slope, phi = 30.0, 20.0
width, height = 1.0, 0.5
acceleration = g * (np.sin(np.radians(slope)) - np.cos(np.radians(slope)) * np.tan(np.radians(phi)))
duration = 1.05  # about 1 m of travel
output = Path("output")


def slide(E: float, dt: float, newmark: str, until: float = duration, damping=None):
    """Release the block on the incline; return times, travel, normal force, run."""
    rock = dda.Elastic(E=E, nu=0.25, density=rho)
    model = dda.geometry.block_on_base(
        block_width=width, block_height=height, base_width=4.0, base_height=0.5, mesh_size=0.1
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=phi))
    settled = settle_on_incline(model, slope, gravity=g)
    run = dda.DynamicAnalysis(
        model, dt, newmark=newmark, initial=settled, verbose=False, damping=damping
    )
    nodes = model.body_nodes("block")
    dofs = run.topology.dof_of_node[nodes]
    start = run.displacement.x.array[2 * dofs].mean()
    block = model.body_tag("block")
    rows = [
        (r.time, r.displacement.x.array[2 * dofs].mean() - start, r.contacts.force_on(block)[1])
        for r in run.steps(duration=until)
    ]
    t, travel, normal = np.array(rows).T
    return t, travel, normal, run


weight_normal = rho * g * width * height * np.cos(np.radians(slope))
transient = 0.3  # s: the normal force ranges "after the transient" are for t > 0.3 s


def errors(t, travel, normal):
    """Sliding error at the end, largest error beyond 0.1 m, normal force range (last 100)."""
    reference = 0.5 * acceleration * t**2
    beyond = reference > 0.1
    final = abs(travel[-1] - reference[-1]) / reference[-1]
    largest = float(np.max(np.abs(travel[beyond] - reference[beyond]) / reference[beyond]))
    window = normal[-100:] / weight_normal
    return final, largest, float(window.min()), float(window.max())


def after_transient(t, normal):
    """Range of N / (W cos alpha) for t > 0.3 s."""
    window = normal[t > transient] / weight_normal
    return [float(window.min()), float(window.max())]


# %% Shi's scheme on the stiff block: error against the time step
print("Shi (1/2, 1), stiff block E = 50 GPa:")
print(
    "| dt (s) | steps | travel (m) | error at the end | largest error beyond 0.1 m | "
    "N / (W cos alpha), last 100 steps |"
)
print("|---|---|---|---|---|---|")
shi_rows = []
for dt in (4e-3, 2e-3, 1e-3):
    t, travel, normal, run = slide(5e10, dt, "shi")
    final, largest, low, high = errors(t, travel, normal)
    shi_rows.append((dt, final, largest, run, travel[-1], t[-1]))
    print(
        f"| {dt:g} | {len(t)} | {travel[-1]:.4f} | {final:.3%} | {largest:.3%} | "
        f"[{low:.4f}, {high:.4f}] |"
    )

# %% [markdown]
# The last row damps the block and the base with Rayleigh damping C = a_K K,
# 5 % of critical at 104 Hz, the first rocking mode of the block tied to the base (a
# modal analysis of K and M restricted to the motions that keep the closed pairs closed
# gave 103.7 Hz; it needs the analysis' internal operators, so the frequency is given
# here as measured). Stiffness-proportional damping grows with the frequency: the
# rocking seen in the normal force while sliding (about 190 Hz) gets 9 % of critical.

# %% The three schemes, and the damped contact-stabilized one, on the 1 GPa block (dt = 1e-3)
rocking_frequency = 104.0  # Hz, first rocking mode of the block tied to the base (measured)
damping = dda.dynamics.RayleighDamping(ratio=0.05, frequency=rocking_frequency)
print("\nE = 1 GPa block, dt = 1e-3 s:")
print(
    "| scheme | error at the end | largest error beyond 0.1 m | N / (W cos alpha), last 100 "
    "| N / (W cos alpha), t > 0.3 s |"
)
print("|---|---|---|---|---|")
scheme_rows = {}
for scheme, label, damped in (
    ("shi", "shi", None),
    ("average-acceleration", "average-acceleration", None),
    ("contact-stabilized", "contact-stabilized", None),
    ("contact-stabilized", "contact-stabilized, damped 5 % at 104 Hz", damping),
):
    t, travel, normal, run = slide(1e9, 1e-3, scheme, damping=damped)
    final, largest, low, high = errors(t, travel, normal)
    key = "contact-stabilized-damped" if damped else scheme
    settled_range = after_transient(t, normal)
    scheme_rows[key] = (final, largest, low, high, run.results[-1].energy, settled_range)
    print(
        f"| {label} | {final:.3%} | {largest:.3%} | [{low:.3f}, {high:.3f}] | "
        f"[{settled_range[0]:.3f}, {settled_range[1]:.3f}] |"
    )
energy = scheme_rows["contact-stabilized-damped"][4]
print(
    f"damped run: viscous dissipation {energy['viscous_dissipation']:.3g} J, friction "
    f"{energy['friction_dissipation']:.1f} J, balance error {energy['balance_error']:.1e}"
)

# %% [markdown]
# The undamped energy-conserving schemes' normal force oscillates and grows on this
# soft block. Is that the time integrator or the model? Halving the time step twice
# with the contact-stabilized scheme gives the same normal force at the same
# physical times: the growth is converged in the time step. benchmarks/bench_rocking.py
# measures its growth rate, 110 to 125 1/s at about 190 Hz: it does not change with the
# time step or the mesh, nor with Shi's scheme at a small time step, so it is neither an
# ill-posed (mesh-dependent) instability nor a defect of the integrator, but a
# self-excited (friction-induced) vibration of the elastic block on the elastic base
# under Coulomb friction (docs/dynamics.md). Shi's numerical damping at dt = 1e-3
# hides it, as does physical damping of a few per cent of critical.

# %% The growth is converged in the time step
times = (0.009, 0.015, 0.021, 0.027)
print("\ncontact-stabilized, E = 1 GPa: N / (W cos alpha) at t (s) =", times)
growth = {}
for dt in (1e-3, 5e-4, 2.5e-4):
    t, travel, normal, run = slide(1e9, dt, "contact-stabilized", until=0.0275)
    growth[dt] = [float(np.interp(time, t, normal) / weight_normal) for time in times]
    print(f"  dt = {dt:g}: " + ", ".join(f"{value:.3f}" for value in growth[dt]))
spread = max(abs(growth[5e-4][k] - growth[2.5e-4][k]) for k in range(len(times)))
print(
    f"largest difference between dt = 5e-4 and 2.5e-4: {spread:.3f} of W cos alpha "
    "(a physical vibration, not a numerical instability; see README, Known limits)"
)

# %% Energy of the finest Shi run
energy = shi_rows[-1][3].results[-1].energy
print(
    f"\nenergy at the end (Shi, dt = 1e-3): kinetic {energy['kinetic']:.1f} J, work of gravity "
    f"{energy['external_work']:.1f} J, friction dissipation {energy['friction_dissipation']:.1f}"
    f" J, balance error {energy['balance_error']:.1e}"
)

# %% Pictures: the last state and an animation of the motion
finest = shi_rows[-1][3]
picture = plot_result(
    finest.results[-1],
    output / "sliding_block.png",
    component="von_mises",
    title="Sliding block, t = 1.05 s",
    scale=1.0,
)
gif = animate(
    finest.results,
    output / "sliding_block.gif",
    frames=30,
    title="Block sliding down a 30 deg incline",
    rotation=-slope,
)
print(f"pictures: {picture}, {gif}")

# %% Comparison with the reference (Shi, finest time step, end of the travel)
dt, final, largest, run, travel_end, t_end = shi_rows[-1]
print(
    comparison_line(
        "sliding_block",
        "travel along the slope after about 1 m (m), Shi (1/2, 1), dt = 1e-3",
        travel_end,
        0.5 * acceleration * t_end**2,
        {
            "E": 5e10,
            "nu": 0.25,
            "density": rho,
            "g": g,
            "slope_deg": slope,
            "friction_angle": phi,
            "block_width": width,
            "block_height": height,
            "dt": dt,
            "time": t_end,
            "largest_error_beyond_0.1m": largest,
            "shi_errors_vs_dt": {f"{r[0]:g}": r[1] for r in shi_rows},
            "soft_block_errors": {k: v[0] for k, v in scheme_rows.items()},
            "soft_block_normal_force_range": {k: [v[2], v[3]] for k, v in scheme_rows.items()},
            "soft_block_normal_force_range_after_0.3s": {k: v[5] for k, v in scheme_rows.items()},
            "damping": {
                "kind": damping.kind,
                "ratio": damping.ratio,
                "frequency_hz": damping.frequency,
                "a_K": damping.coefficients[1],
            },
            "damped_travel_error": scheme_rows["contact-stabilized-damped"][0],
            "damped_normal_force_range_after_0.3s": scheme_rows["contact-stabilized-damped"][5],
            "damped_viscous_dissipation": scheme_rows["contact-stabilized-damped"][4][
                "viscous_dissipation"
            ],
            "soft_block_normal_force_growth_vs_dt": {f"{k:g}": v for k, v in growth.items()},
        },
    )
)
