# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # Sliding and toppling of a block on an incline (Wyllie & Mah)
#
# A block of width b (along the slope) and height h stands on an incline of
# angle alpha with joint friction angle phi. Wyllie & Mah's regimes
# (D. C. Wyllie, C. W. Mah 2004, Rock Slope Engineering: Civil and Mining, 4th
# ed., Spon Press, London): stable if alpha < phi and b/h > tan alpha; slides if
# alpha > phi and b/h > tan alpha; topples if alpha < phi and b/h < tan alpha;
# slides and topples if alpha > phi and b/h < tan alpha.
#
# Each case is a Newmark (Shi) run of stiff elastic blocks with a contact search
# every step; the incline is modelled in the slope's frame (horizontal base,
# gravity tilted by alpha), starting at rest from the statically settled state.
# The regime is classified automatically from the motion after 0.4 s: the block
# topples if it has rotated by more than 2 degrees, and slides if its downslope
# corner, the pivot of toppling, has moved along the slope by more than 1e-4 h.
# (The tall block on the steep slope first topples about a sticking pivot; its
# pivot starts to slide once it has rotated by some 30 degrees.)

# %%
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np

import dda_fenicsx as dda
from dda_fenicsx.dynamics import settle_on_incline
from dda_fenicsx.plot import animate
from dda_fenicsx.results import comparison_line

g, rho = 9.81, 2600.0
rock = dda.Elastic(E=5e10, nu=0.25, density=rho)
duration, dt = 0.4, 2e-3
output = Path("output")

CASES = {  # name: (slope alpha, friction phi, width b, height h)
    "stable": (20.0, 35.0, 0.5, 0.5),
    "slides": (30.0, 20.0, 0.5, 0.5),
    "topples": (20.0, 35.0, 0.15, 0.6),
    "slides and topples": (30.0, 20.0, 0.15, 0.6),
}


def regime(slides: bool, topples: bool) -> str:
    """The name of a regime."""
    return {
        (False, False): "stable",
        (True, False): "slides",
        (False, True): "topples",
        (True, True): "slides and topples",
    }[(slides, topples)]


def wyllie_mah(slope: float, phi: float, b: float, h: float) -> str:
    """The regime predicted by Wyllie & Mah."""
    slides = slope > phi
    topples = b / h < np.tan(np.radians(slope))
    return regime(slides, topples)


def simulate(slope: float, phi: float, b: float, h: float):
    """Release the block; return its rotation (deg), the slide of its pivot, the run."""
    model = dda.geometry.block_on_base(
        block_width=b, block_height=h, base_width=3.0, base_height=0.5, mesh_size=min(b, h) / 5
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=phi))
    settled = settle_on_incline(model, slope, gravity=g)
    run = dda.DynamicAnalysis(model, dt, newmark="shi", initial=settled, verbose=False)
    nodes = model.body_nodes("block")
    x = model.mesh.geometry.x[nodes, :2]
    bottom_left = nodes[np.argmin(x[:, 0] + x[:, 1])]
    top_left = nodes[np.argmin(x[:, 0] - x[:, 1])]
    pivot = nodes[np.argmin(-x[:, 0] + x[:, 1])]  # the downslope bottom corner
    before = model.mesh.geometry.x[[bottom_left, top_left, pivot], :2].copy()
    results = run.run(duration=duration)
    after = results[-1].coordinates[[bottom_left, top_left, pivot], :2]
    side_before, side_after = before[1] - before[0], after[1] - after[0]
    rotation = np.degrees(
        np.arctan2(side_before[0], side_before[1]) - np.arctan2(side_after[0], side_after[1])
    )
    return rotation, after[2, 0] - before[2, 0], run


def classify(rotation: float, pivot_slide: float, h: float) -> str:
    """The regime seen in the simulation."""
    slides = pivot_slide > 1e-4 * h
    topples = abs(rotation) > 2.0
    return regime(slides, topples)


# %% The four cases
print(
    "| case | alpha | phi | b/h | tan alpha | rotation (deg) | pivot slide (mm) | "
    "simulated | Wyllie & Mah |"
)
print("|---|---|---|---|---|---|---|---|---|")
matches, runs = 0, {}
for name, (slope, phi, b, h) in CASES.items():
    rotation, pivot_slide, run = simulate(slope, phi, b, h)
    seen, expected = classify(rotation, pivot_slide, h), wyllie_mah(slope, phi, b, h)
    matches += seen == expected
    runs[name] = (run, slope)
    print(
        f"| {name} | {slope:g} | {phi:g} | {b / h:.2f} | {np.tan(np.radians(slope)):.3f} | "
        f"{rotation:.3f} | {pivot_slide * 1e3:.3f} | {seen} | {expected} |"
    )
print(f"{matches} of {len(CASES)} regimes reproduced")

# %% Animation of the case that slides and topples
run, slope = runs["slides and topples"]
gif = animate(
    run.results, output / "toppling.gif", frames=25, title="Slides and topples", rotation=-slope
)
frames = [
    animate(
        runs[name][0].results[-1:],
        output / f"toppling_{name.replace(' ', '_')}.png",
        frames=1,
        title=name,
        rotation=-runs[name][1],
    )
    for name in CASES
]
print(f"pictures: {gif}, {', '.join(str(f) for f in frames)}")

print(
    comparison_line(
        "toppling_regimes",
        "number of Wyllie & Mah regimes reproduced",
        matches,
        len(CASES),
        {
            "cases": {
                k: {"slope_deg": v[0], "friction_angle": v[1], "width": v[2], "height": v[3]}
                for k, v in CASES.items()
            },
            "E": rock.E,
            "nu": rock.nu,
            "density": rho,
            "g": g,
            "duration": duration,
            "dt": dt,
        },
    )
)
