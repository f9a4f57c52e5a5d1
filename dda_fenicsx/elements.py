"""Generalized-element operators of the bodies as UFL forms (docs/method.md, section 2).

Every body's stiffness, mass and load are UFL forms integrated over that
body's cells, ``dx(body_id)``, and assembled by DOLFINx. Non-FE bodies
(rigid, DDA block) reuse the same forms through a linear map T (:mod:`dda_fenicsx.generalized`).
"""

from __future__ import annotations

import ufl

from dda_fenicsx.materials import Elastic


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
    """Return b(u, q) = int (D eps(u))_voigt . q dx, for q in a cell-wise constant space.

    Assembled with q in DG0 (3 components), row block e is |e| D E_e U: the cell's
    area times the stress of its element-average strain E_e = int B dx / |e| (docs/method.md,
    section 3). Its transpose maps a cell's plastic strain (eps_x, eps_y, gamma_xy) to
    the nodal forces int eps(v) : D eps^p dx, the plastic coupling C_p of eq. (16a).

    Args:
        trial: Displacement trial function u.
        test: Test function q of the DG0 space of Voigt vectors.
        material: The body's material (its elastic law D).
        measure: Cell measure restricted to the body.
    """
    return ufl.inner(voigt(material.stress(strain(trial))), test) * measure
