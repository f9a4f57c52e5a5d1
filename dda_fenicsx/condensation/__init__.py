"""Reduction of an increment to one standard LCP, and recovery.

- :mod:`~dda_fenicsx.condensation.factorization`: the sparse factorization of A on the
  free dofs (:class:`SparseCholesky`, MUMPS through PETSc by default, configured by PETSc
  options);
- :mod:`~dda_fenicsx.condensation.rigid_modes`: A^{-1} with the pseudo-inertia of floating
  FE bodies on their rigid modes only (:class:`RigidModeSolver`);
- :mod:`~dda_fenicsx.condensation.block_inverse`: A^{-1} by body blocks, the rigid bodies'
  and DDA blocks' inverted all at once (:class:`BlockDiagonalInverse`);
- :mod:`~dda_fenicsx.condensation.delassus`: the sparse Delassus operator of block
  systems; :mod:`~dda_fenicsx.condensation.force_matrix`: the force-based LCP matrix
  laid out from it; :mod:`~dda_fenicsx.condensation.kernels`: their numba switch;
- :mod:`~dda_fenicsx.condensation.cache`: the patterns and factorization reused from one
  increment to the next (:class:`CondensationCache`);
- :mod:`~dda_fenicsx.condensation.paper`: the paper's condensation, eq. 17-18
  (:func:`condense`, :class:`CondensedSystem`);
- :mod:`~dda_fenicsx.condensation.force_based`: the contact forces as LCP unknowns, for
  redundant contacts (:func:`condense_force_based`, :class:`ForceCondensedSystem`);
- :mod:`~dda_fenicsx.condensation.sticking_basis`: the closed-and-sticking starting basis
  of its LCP, the independent pair directions chosen body by body
  (:func:`sticking_basis`);
- :mod:`~dda_fenicsx.condensation.basis_solution`: a warm basis of that LCP solved
  through its own rows of W, without forming M (:func:`solve_basis`).
"""

from dda_fenicsx.condensation.basis_solution import solve_basis
from dda_fenicsx.condensation.block_inverse import BlockDiagonalInverse
from dda_fenicsx.condensation.cache import CondensationCache
from dda_fenicsx.condensation.factorization import (
    DEFAULT_PETSC_OPTIONS,
    SCIPY_SUPERLU,
    SparseCholesky,
    available_solver_types,
)
from dda_fenicsx.condensation.force_based import (
    ForceCondensedSystem,
    NormalForceCondensedSystem,
    condense_force_based,
)
from dda_fenicsx.condensation.paper import (
    PLASTIC_LCPS,
    CondensedSystem,
    RedundantContactError,
    apply_J,
    condense,
)
from dda_fenicsx.condensation.rigid_modes import FloatingBody, RigidModeSolver
from dda_fenicsx.condensation.sticking_basis import sticking_basis

CONDENSATIONS = ("auto", "paper", "force")
"""The condensations an analysis can use (see :class:`~dda_fenicsx.StaticAnalysis`)."""

__all__ = [
    "CONDENSATIONS",
    "DEFAULT_PETSC_OPTIONS",
    "PLASTIC_LCPS",
    "SCIPY_SUPERLU",
    "BlockDiagonalInverse",
    "CondensationCache",
    "CondensedSystem",
    "FloatingBody",
    "ForceCondensedSystem",
    "NormalForceCondensedSystem",
    "RedundantContactError",
    "RigidModeSolver",
    "SparseCholesky",
    "apply_J",
    "available_solver_types",
    "condense",
    "condense_force_based",
    "solve_basis",
    "sticking_basis",
]
