# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # Hertz contact: an elastic cylinder on an elastic block (plane strain)
#
# A half cylinder of radius R, pressed by a load P per unit thickness on its
# flat face, rests on an elastic block fixed at its bottom. Both bodies are
# deformable and of the same material, so friction does not change the
# normal pressure (Dundurs' beta = 0). Hertz's solution for cylinders in plane
# strain (H. Hertz 1882, Über die Berührung fester elastischer Körper, J. reine
# angew. Math. 92, 156-171; K. L. Johnson 1985, Contact Mechanics, Cambridge
# University Press, chapter 4):
#
# $1/E^* = (1-\nu_1^2)/E_1 + (1-\nu_2^2)/E_2$, $a = 2\sqrt{P R / (\pi E^*)}$,
# $p_0 = 2P/(\pi a)$, $p(x) = p_0\sqrt{1 - x^2/a^2}$.
#
# The contact pressure comes out of the LCP of one increment (no penalty).
# We measure p0 as the largest pair pressure and the half-width a as the
# outer edge of the tributary length of the outermost loaded pair, on three
# meshes refined at the contact.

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

# %% Parameters: P chosen so that a = R / 10
radius, E, nu = 1.0, 1.0e9, 0.3
material = dda.Elastic(E=E, nu=nu)
effective_modulus = 1.0 / (2.0 * (1.0 - nu**2) / E)
a_reference = 0.1 * radius
load = np.pi * effective_modulus * a_reference**2 / (4.0 * radius)
p0_reference = 2.0 * load / (np.pi * a_reference)
contact_sizes = [0.02, 0.01, 0.005]  # element size at the contact: a/5, a/10, a/20
output = Path("output")


def hertz(contact_size: float):
    """Solve the cylinder on the block with a given element size at the contact."""
    model = dda.geometry.cylinder_on_block(
        radius=radius,
        block_width=8.0 * radius,
        block_height=4.0 * radius,
        mesh_size=0.5 * radius,
        contact_mesh_size=contact_size,
        contact_zone=0.3 * radius,
    ).to_model()
    model.body("block", material, fixed="block_bottom")
    model.body("cylinder", material)
    model.joint("block", "cylinder", dda.Joint(friction_angle=30.0))
    model.traction("cylinder_top", (0.0, -load / (2.0 * radius)))  # total P on the flat face
    run = dda.StaticAnalysis(
        model, search_distance=0.2 * a_reference, output=output / f"hertz_{contact_size:g}"
    )
    return run.run([1.0])[-1]


def measure(result):
    """Peak pressure and half-width of the contact zone from the pairs."""
    contacts = result.contacts
    loaded = (contacts.state != dda.PairState.OPEN) & (contacts.normal_force > 0)
    x = contacts.position[:, 0]
    p0 = float(np.nanmax(contacts.normal_stress[loaded]))
    edge = np.abs(x[loaded]) + 0.5 * contacts.tributary[loaded]
    return p0, float(edge.max()), x, contacts.normal_stress, loaded


# %% Refinement study
rows = []
for size in contact_sizes:
    result = hertz(size)
    p0, a, x, pressure, loaded = measure(result)
    rows.append((size, len(result.contacts), result.lcp_size, p0, a, x, pressure, loaded, result))

print("\n| h at contact | a/h | pairs | LCP unknowns | p0 (Pa) | p0 error | a (m) | a error |")
print("|---|---|---|---|---|---|---|---|")
for size, count, unknowns, p0, a, *_ in rows:
    print(
        f"| {size:g} | {a_reference / size:.0f} | {count} | {unknowns} | {p0:.5e} | "
        f"{abs(p0 - p0_reference) / p0_reference:.2%} | {a:.5f} | "
        f"{abs(a - a_reference) / a_reference:.2%} |"
    )
print(f"reference: p0 = {p0_reference:.5e} Pa, a = {a_reference:.5f} m, P = {load:.5e} N/m")

# %% Pictures: pressure profile against Hertz, and the deformed bodies
figure, axes = plt.subplots(figsize=(7, 4))
xs = np.linspace(-1.3 * a_reference, 1.3 * a_reference, 400)
axes.plot(
    xs / a_reference,
    p0_reference * np.sqrt(np.clip(1 - xs**2 / a_reference**2, 0, 1)) / p0_reference,
    "k-",
    label="Hertz",
)
for size, _, _, _, _, x, pressure, _, _ in rows:
    order = np.argsort(x)
    axes.plot(
        x[order] / a_reference,
        np.nan_to_num(pressure[order]) / p0_reference,
        "o",
        ms=3,
        label=f"h = {size:g}",
    )
axes.set_xlim(-1.3, 1.3)
axes.set_xlabel("x / a")
axes.set_ylabel("p / p0")
axes.legend()
figure.tight_layout()
figure.savefig(output / "hertz_pressure.png", dpi=120)
picture = plot_result(
    rows[-1][-1],
    output / "hertz.png",
    component="von_mises",
    title="Hertz contact, finest mesh",
    focus=(0.0, 0.0),
    zoom=25.0,
    scale=1.0,
)
print(f"pictures: {picture}, {output / 'hertz_pressure.png'}")

# %% Comparison with the reference (finest mesh)
_, _, _, p0, a, *_ = rows[-1]
print(
    comparison_line(
        "hertz_cylinder_on_block",
        "peak contact pressure p0 (Pa), finest mesh",
        p0,
        p0_reference,
        {
            "E": E,
            "nu": nu,
            "radius": radius,
            "load_per_thickness": load,
            "plane": "strain",
            "contact_sizes": contact_sizes,
            "half_width": a,
            "half_width_reference": a_reference,
            "half_width_rel_error": abs(a - a_reference) / a_reference,
            "p0_rel_errors": [abs(r[3] - p0_reference) / p0_reference for r in rows],
            "half_width_rel_errors": [abs(r[4] - a_reference) / a_reference for r in rows],
        },
    )
)
