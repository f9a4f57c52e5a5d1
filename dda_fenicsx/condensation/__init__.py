"""Reduction of an increment to one standard LCP, and recovery.

- :mod:`~dda_fenicsx.condensation.factorization`: the sparse factorization of A on the
  free dofs (:class:`SparseCholesky`, MUMPS through PETSc by default, configured by PETSc
  options);
- :mod:`~dda_fenicsx.condensation.rigid_modes`: A^{-1} with the pseudo-inertia of floating
  FE bodies on their rigid modes only (:class:`RigidModeSolver`);
- :mod:`~dda_fenicsx.condensation.paper`: the paper's condensation, eq. 17-18
  (:func:`condense`, :class:`CondensedSystem`);
- :mod:`~dda_fenicsx.condensation.force_based`: the contact forces as LCP unknowns, for
  redundant contacts (:func:`condense_force_based`, :class:`ForceCondensedSystem`).
"""

from dda_fenicsx.condensation.factorization import (
    DEFAULT_PETSC_OPTIONS,
    SCIPY_SUPERLU,
    SparseCholesky,
    available_solver_types,
)
from dda_fenicsx.condensation.force_based import ForceCondensedSystem, condense_force_based
from dda_fenicsx.condensation.paper import (
    CondensedSystem,
    RedundantContactError,
    apply_J,
    condense,
)
from dda_fenicsx.condensation.rigid_modes import FloatingBody, RigidModeSolver

CONDENSATIONS = ("auto", "paper", "force")
"""The condensations an analysis can use (see :class:`~dda_fenicsx.StaticAnalysis`)."""

__all__ = [
    "CONDENSATIONS",
    "DEFAULT_PETSC_OPTIONS",
    "SCIPY_SUPERLU",
    "CondensedSystem",
    "FloatingBody",
    "ForceCondensedSystem",
    "RedundantContactError",
    "RigidModeSolver",
    "SparseCholesky",
    "apply_J",
    "available_solver_types",
    "condense",
    "condense_force_based",
]
