"""Generalized-element operators of the bodies as UFL forms (docs/method.md, section 2).

Every body's stiffness, mass and load are UFL forms integrated over that
body's cells, ``dx(body_id)``, and assembled by DOLFINx. Non-FE bodies
(rigid, DDA block) reuse the same forms through a linear map T (:mod:`dda_fenicsx.generalized`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import ufl
from dolfinx import mesh as dmesh

from dda_fenicsx.materials import Elastic


def grouped_measures(
    msh: dmesh.Mesh, cell_groups: Sequence[npt.NDArray[np.integer]]
) -> list[ufl.Measure]:
    """One cell measure per group of cells (e.g. the bodies of one material).

    The groups (disjoint) are tagged k + 1 in one set of cell meshtags, and group k is
    ``dx(k + 1)``: one subdomain per group, where ``dx((tag_1, ..., tag_n))`` over the
    bodies' own cell tags costs UFL and DOLFINx time per tag (a wall of 10,000 blocks
    has 10,000).

    Args:
        msh: The mesh.
        cell_groups: The cells (local indices) of each group.

    Returns:
        The measures, one per group, all on the same subdomain data (so they can be summed
        in one form).
    """
    tdim = msh.topology.dim
    empty = np.zeros(0, dtype=np.int32)
    cells = np.concatenate([np.asarray(c, dtype=np.int32) for c in cell_groups] + [empty])
    values = np.concatenate(
        [np.full(len(c), k + 1, dtype=np.int32) for k, c in enumerate(cell_groups)] + [empty]
    )
    order = np.argsort(cells, kind="stable")
    tags = dmesh.meshtags(msh, tdim, cells[order].astype(np.int32), values[order].astype(np.int32))
    dx = ufl.Measure("dx", domain=msh, subdomain_data=tags)
    return [dx(k + 1) for k in range(len(cell_groups))]


def strain(displacement: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
    """Return the small strain eps(u) = (grad u + grad u^T) / 2."""
    return ufl.sym(ufl.grad(displacement))


def stiffness_form(
    trial: ufl.Argument, test: ufl.Argument, material: Elastic, measure: ufl.Measure
) -> ufl.Form:
    """Return the stiffness bilinear form a(u, v) = int sigma(eps(u)) : eps(v) dx (paper eq. 8).

    Args:
        trial: Trial function u.
        test: Test function v.
        material: The body's elastic material.
        measure: Cell measure restricted to the body, e.g. ``dx(body_id)``.
    """
    return ufl.inner(material.stress(strain(trial)), strain(test)) * measure


def mass_form(
    trial: ufl.Argument, test: ufl.Argument, material: Elastic, measure: ufl.Measure
) -> ufl.Form:
    """Return the consistent mass form m(u, v) = int rho u . v dx.

    Args:
        trial: Trial function u.
        test: Test function v.
        material: The body's material (its density is used).
        measure: Cell measure restricted to the body.
    """
    return material.density * ufl.inner(trial, test) * measure


def gravity_form(
    test: ufl.Argument, material: Elastic, gravity: ufl.core.expr.Expr, measure: ufl.Measure
) -> ufl.Form:
    """Return the body-force load l(v) = int rho g . v dx.

    Args:
        test: Test function v.
        material: The body's material (its density is used).
        gravity: Gravitational acceleration vector (m/s^2), e.g. ``ufl.as_vector((0, -9.81))``.
        measure: Cell measure restricted to the body.
    """
    return material.density * ufl.inner(gravity, test) * measure


def voigt(tensor: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
    """Return a symmetric 2x2 stress tensor as the Voigt vector (xx, yy, xy)."""
    return ufl.as_vector([tensor[0, 0], tensor[1, 1], tensor[0, 1]])


def average_stress_form(
    trial: ufl.Argument, test: ufl.Argument, material: Elastic, measure: ufl.Measure
) -> ufl.Form:
    """Return b(u, q) = int (D eps(u))_voigt . q dx, for q in a space of plastic points.

    Assembled with q in DG0 (3 components), row block e is |e| D E_e U: the cell's
    area times the stress of its element-average strain E_e = int B dx / |e| (docs/method.md,
    section 3). With q in a quadrature space and the measure of its rule, row block p is
    w_p D B(x_p) U, the point's weight times the stress of the strain there. Its
    transpose maps the points' plastic strains (eps_x, eps_y, gamma_xy) to the nodal
    forces int eps(v) : D eps^p dx, the plastic coupling C_p of eq. (16a).

    Args:
        trial: Displacement trial function u.
        test: Test function q of the DG0 or quadrature space of Voigt vectors.
        material: The body's material (its elastic law D).
        measure: Cell measure restricted to the body.
    """
    return ufl.inner(voigt(material.stress(strain(trial))), test) * measure
