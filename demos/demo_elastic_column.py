# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # Elastic column under its own weight
#
# The smallest end-to-end check of the package's material and element
# layer: a plane-strain column of height H on a fixed base, with rollers on
# its sides, loaded by gravity. The lateral constraint makes the strain
# uniaxial, so the exact solution is
#
# $u_y(y) = -\frac{\rho g}{\lambda + 2\mu}\left(H y - \frac{y^2}{2}\right)$,
# $\sigma_{yy}(y) = -\rho g (H - y)$,
#
# and the top settles by $\rho g H^2 / (2(\lambda + 2\mu))$. Quadratic (P2)
# elements contain the exact solution, so the error is round-off.

# %%
from pathlib import Path

from mpi4py import MPI

import numpy as np
import scipy.sparse.linalg
import ufl
from dolfinx import fem, mesh

import dda_fenicsx as dda
from dda_fenicsx._compat import matrix_to_scipy
from dda_fenicsx.plot import plot_deformed
from dda_fenicsx.results import comparison_line

# %% Parameters
width, height = 1.0, 4.0
material = dda.Elastic(E=1.0e9, nu=0.25, density=2600.0)
g = 9.81

# %% Mesh, space and forms (built with the package's element layer)
domain = mesh.create_rectangle(
    MPI.COMM_WORLD, [np.array([0.0, 0.0]), np.array([width, height])], [4, 16]
)
V = fem.functionspace(domain, ("Lagrange", 2, (2,)))
u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
dx = ufl.Measure("dx", domain=domain)
a = fem.form(dda.elements.stiffness_form(u, v, material, dx))
L = fem.form(dda.elements.gravity_form(v, material, ufl.as_vector((0.0, -g)), dx))

# Rollers on the sides (u_x = 0), fixed vertically at the base (u_y = 0).
fdim = domain.topology.dim - 1
sides = mesh.locate_entities_boundary(
    domain, fdim, lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], width)
)
base = mesh.locate_entities_boundary(domain, fdim, lambda x: np.isclose(x[1], 0.0))
zero = np.float64(0.0)
bcs = [
    fem.dirichletbc(zero, fem.locate_dofs_topological(V.sub(0), fdim, sides), V.sub(0)),
    fem.dirichletbc(zero, fem.locate_dofs_topological(V.sub(1), fdim, base), V.sub(1)),
]

# %% Assemble and solve
A = matrix_to_scipy(fem.assemble_matrix(a, bcs=bcs)).tocsc()
b = fem.assemble_vector(L)
fem.apply_lifting(b.array, [a], [bcs])
for bc in bcs:
    bc.set(b.array)
uh = fem.Function(V, name="displacement")
uh.x.array[:] = scipy.sparse.linalg.spsolve(A, b.array)

# %% Compare with the exact solution
settlement = -float(uh.x.array.reshape(-1, 2)[:, 1].min())
reference = material.density * g * height**2 / (2.0 * material.constrained_modulus)
rel_error = abs(settlement - reference) / reference
print(
    f"top settlement: computed {settlement:.6e} m, exact {reference:.6e} m, "
    f"relative error {rel_error:.2e}"
)

out = Path("output")
picture = plot_deformed(uh, out / "elastic_column.png", title="Elastic column, self-weight")
print(f"picture: {picture}")

print(
    comparison_line(
        "elastic_column_self_weight",
        "top settlement (m)",
        settlement,
        reference,
        {
            "E": material.E,
            "nu": material.nu,
            "density": material.density,
            "g": g,
            "width": width,
            "height": height,
            "plane": material.plane,
        },
    )
)
