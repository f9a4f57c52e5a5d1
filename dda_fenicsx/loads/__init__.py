"""External loads: gravity, tractions, body forces and pressures as nodal forces.

The loads are dead loads: each is the linear form

    l(v) = int_body b . v dx + int_boundary t . v ds,    t = -p n for a pressure,

assembled on the reference configuration of the model (the mesh coordinates of
:attr:`dda_fenicsx.Model.reference_coordinates`, with the reference ``ufl.FacetNormal`` n),
so that the applied forces do not change while the analysis updates the geometry.

A load value is one of:

- constants: ``(tx, ty)`` (a number ``p`` for a pressure); assembled once for unit components;
- a UFL expression: varying in space (``ufl.SpatialCoordinate(model.mesh)``) and/or holding
  ``dolfinx.fem.Constant`` or ``Function`` coefficients that the user may change between
  increments; compiled once and re-assembled at every evaluation if it holds coefficients;
- a function of time ``f(t)`` returning either of those; ``t`` is the time of a dynamic
  analysis and the load factor of a static one. A function returning numbers is called with
  a float at every evaluation; a function returning a UFL expression is called once with a
  symbolic ``t`` (a ``dolfinx.fem.Constant``), so its form is compiled once: build such an
  expression from ``t`` with UFL operations (``ufl.sin(t)``, ``ufl.conditional(...)``), not
  with ``math`` functions or ``if``. A function is called at t = 0 (and with the symbolic
  t) when the load is defined, to check it.

:class:`ExternalLoads` compiles the model's loads once and returns the nodal force vector
F = F_dead + load_factor F_scaled.
"""

from dda_fenicsx.loads.external import ExternalLoads
from dda_fenicsx.loads.values import (
    BodyForce,
    LoadDefinitions,
    LoadValue,
    Pressure,
    Traction,
    load_value,
)

__all__ = [
    "BodyForce",
    "ExternalLoads",
    "LoadDefinitions",
    "LoadValue",
    "Pressure",
    "Traction",
    "load_value",
]
