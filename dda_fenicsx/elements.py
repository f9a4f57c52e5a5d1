"""Generalized-element operators of the bodies as UFL forms (METHOD.md section 2).

Every body's stiffness, mass and load are UFL forms integrated over that
body's cells, ``dx(body_id)``, and assembled by DOLFINx. Non-FE bodies
(rigid, DDA block) reuse the same forms through a linear map T (later issues).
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
