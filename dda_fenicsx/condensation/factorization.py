"""The sparse factorization of A on the free dofs, configured by PETSc options.

Every condensation solves with A = K + c M (docs/method.md, section 5) for many right-hand
sides: A^{-1} G^T and A^{-1} C_p. :class:`SparseCholesky` factorizes A once through a PETSc
KSP of type ``preonly`` with a factorization PC, configured as
:class:`dolfinx.fem.petsc.LinearProblem` configures its solver: the options are set in the
PETSc options database under an options prefix, read with ``KSP.setFromOptions``, and
removed afterwards. The defaults are

    ksp_type = preonly,  pc_type = cholesky,  pc_factor_mat_solver_type = mumps,

and another direct solver of this PETSc build is picked with, e.g.,
``{"pc_type": "lu", "pc_factor_mat_solver_type": "superlu_dist"}``; MUMPS takes its own
options (``{"mat_mumps_icntl_14": 80}``). Without petsc4py or MUMPS, the default falls back
to SciPy's SuperLU with a symmetric ordering. ``pc_factor_mat_solver_type = superlu``
selects PETSc's SuperLU when PETSc was built with it, and SciPy's SuperLU otherwise.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.sparse.linalg

if TYPE_CHECKING:
    from petsc4py.PETSc import KSP

    from dda_fenicsx.condensation.block_inverse import BlockDiagonalInverse
    from dda_fenicsx.condensation.cache import CondensationCache
    from dda_fenicsx.condensation.rigid_modes import RigidModeSolver

SCIPY_SUPERLU = "superlu (scipy)"
"""The :attr:`SparseCholesky.solver_type` of SciPy's SuperLU (the fallback)."""

DEFAULT_PETSC_OPTIONS: Mapping[str, str] = MappingProxyType(
    {"ksp_type": "preonly", "pc_type": "cholesky", "pc_factor_mat_solver_type": "mumps"}
)
"""The options a factorization uses where the caller sets none."""

_SOLVER_PACKAGES = {
    "petsc": None,  # PETSc's own sparse factorization, always there
    "mumps": "mumps",
    "superlu": "superlu",
    "superlu_dist": "superlu_dist",
    "umfpack": "suitesparse",
    "klu": "suitesparse",
    "cholmod": "suitesparse",
    "mkl_pardiso": "mkl_pardiso",
    "mkl_cpardiso": "mkl_cpardiso",
    "pastix": "pastix",
    "strumpack": "strumpack",
}
"""PETSc's direct solver types for sequential AIJ matrices, with their external package."""

_FACTOR_TYPES = ("cholesky", "lu")
_MISSING_FACTOR = 92  # PETSC_ERR_MISSING_FACTOR: the solver lacks this factorization
_prefixes = itertools.count()


def _import_petsc() -> Any | None:
    """Return petsc4py's PETSc module, or None when DOLFINx was built without it."""
    try:
        from mpi4py import MPI  # noqa: F401  (before PETSc: it loads the MPI library)
        from petsc4py import PETSc
    except ImportError:
        return None
    return PETSc


def available_solver_types() -> tuple[str, ...]:
    """Return the values ``pc_factor_mat_solver_type`` can take here.

    These are the direct solvers of this PETSc build, and ``"superlu"`` always (SciPy's
    SuperLU stands in for PETSc's when PETSc has none).
    """
    PETSc = _import_petsc()
    if PETSc is None:
        return ("superlu",)
    available = [
        name
        for name, package in _SOLVER_PACKAGES.items()
        if package is None or PETSc.Sys.hasExternalPackage(package)
    ]
    return tuple(available if "superlu" in available else [*available, "superlu"])


def _has_petsc_superlu() -> bool:
    """True if PETSc has SuperLU (otherwise ``superlu`` is SciPy's)."""
    PETSc = _import_petsc()
    return PETSc is not None and bool(PETSc.Sys.hasExternalPackage("superlu"))


class FactorizationReport:
    """Mixin of the objects that solve through a factorization held as ``self.factor``.

    It reports which solver factorized: :attr:`SparseCholesky.backend` and
    :attr:`SparseCholesky.solver_type` of ``self.factor``.
    """

    factor: SparseCholesky | RigidModeSolver | BlockDiagonalInverse
    """The factorization (set by the class that mixes this in)."""

    @property
    def backend(self) -> str:
        """The solver package that factorized A: e.g. ``"mumps"``, ``"superlu"``."""
        return self.factor.backend

    @property
    def solver_type(self) -> str:
        """The solver that factorized A: e.g. ``"mumps"``, ``"superlu (scipy)"``."""
        return self.factor.solver_type


class SparseCholesky:
    """Factorization of a sparse symmetric positive definite matrix, with multi-column solves.

    By default a Cholesky factorization by MUMPS through petsc4py: its solves with many
    right-hand sides run at BLAS-3 speed, about 3x faster than SuperLU's on the Hertz
    meshes. ``petsc_options`` choose the factorization (``pc_type``: ``"cholesky"`` or
    ``"lu"``) and the solver (``pc_factor_mat_solver_type``, one of
    :func:`available_solver_types`), as for :class:`dolfinx.fem.petsc.LinearProblem`.
    ``"superlu"`` is SciPy's SuperLU (symmetric ordering, diagonal pivots) when PETSc has
    no SuperLU, as is the default without petsc4py or MUMPS; SciPy ignores the other
    options.

    Args:
        A: The matrix (CSR).
        backend: ``"auto"`` (the options, MUMPS by default), ``"mumps"`` (MUMPS or a
            RuntimeError) or ``"superlu"`` (SciPy's SuperLU); not with ``petsc_options``.
        petsc_options: PETSc options of the KSP and its PC, without the prefix, e.g.
            ``{"pc_type": "lu", "pc_factor_mat_solver_type": "superlu_dist"}``. They are
            removed from the options database once A is factorized.
        petsc_options_prefix: The options prefix of the KSP (e.g. ``"dda_"``): options
            already in the database under it apply too. None: a prefix of its own, so
            that no other option applies.

    Raises:
        ValueError: For an unknown or unavailable solver type, a solver without the
            requested factorization, a ``pc_type`` other than ``"cholesky"`` or ``"lu"``,
            a ``ksp_type`` other than ``"preonly"``, an empty prefix, or ``backend`` with
            ``petsc_options``.
    """

    def __init__(
        self,
        A: scipy.sparse.csr_matrix,
        backend: Literal["auto", "mumps", "superlu"] = "auto",
        *,
        petsc_options: Mapping[str, Any] | None = None,
        petsc_options_prefix: str | None = None,
    ) -> None:
        if backend not in ("auto", "mumps", "superlu"):
            raise ValueError(f"backend must be 'auto', 'mumps' or 'superlu', got {backend!r}")
        if backend != "auto" and petsc_options is not None:
            raise ValueError(
                "give either backend or petsc_options: choose the solver with "
                "petsc_options={'pc_factor_mat_solver_type': ...}"
            )
        if petsc_options_prefix == "":
            raise ValueError("petsc_options_prefix must not be empty: pass None or e.g. 'dda_'")
        self.shape = A.shape
        self._ksp: KSP | None = None
        options = {key.lstrip("-"): value for key, value in (petsc_options or {}).items()}
        PETSc = None if backend == "superlu" else _import_petsc()
        if backend == "mumps" and (PETSc is None or not PETSc.Sys.hasExternalPackage("mumps")):
            raise RuntimeError("MUMPS is not available in this PETSc build")
        if PETSc is None:
            if backend == "auto":
                self._check({**DEFAULT_PETSC_OPTIONS, **options}, set(options))
            self._factorize_scipy(A)
            return
        prefix = petsc_options_prefix or f"dda_factorization_{next(_prefixes)}_"
        database = PETSc.Options()
        for key, value in options.items():
            database[prefix + key] = value
        defaults = [key for key in DEFAULT_PETSC_OPTIONS if not database.hasName(prefix + key)]
        for key in defaults:
            database[prefix + key] = DEFAULT_PETSC_OPTIONS[key]
        try:
            chosen = {key: database.getString(prefix + key) for key in DEFAULT_PETSC_OPTIONS}
            solver = self._check(chosen, set(DEFAULT_PETSC_OPTIONS) - set(defaults))
            if solver == SCIPY_SUPERLU:
                self._factorize_scipy(A)
            else:
                self._factorize_petsc(PETSc, A, prefix, chosen["pc_type"], solver)
        finally:
            for key in dict.fromkeys([*options, *defaults]):
                database.delValue(prefix + key)

    @staticmethod
    def _check(chosen: Mapping[str, str], given: set[str]) -> str:
        """Validate the options; return the solver type that will factorize.

        ``given``: the options set by the caller (not defaults). A default MUMPS that is
        not there falls back to SciPy's SuperLU, as does ``superlu`` without PETSc's
        SuperLU; another solver type that is not there is a ValueError.
        """
        if chosen["ksp_type"] != "preonly":
            raise ValueError(
                f"ksp_type must be 'preonly' (a direct solve), got {chosen['ksp_type']!r}"
            )
        if chosen["pc_type"] not in _FACTOR_TYPES:
            raise ValueError(
                f"pc_type must be 'cholesky' or 'lu' (a factorization), got {chosen['pc_type']!r}"
            )
        solver = chosen["pc_factor_mat_solver_type"]
        available = available_solver_types()
        if solver not in available:
            if solver == "mumps" and "pc_factor_mat_solver_type" not in given:
                return SCIPY_SUPERLU
            note = "" if _has_petsc_superlu() else " (superlu: SciPy's SuperLU)"
            raise ValueError(
                f"pc_factor_mat_solver_type {solver!r} is not a direct solver of this PETSc "
                f"build; available: {', '.join(available)}{note}"
            )
        if solver == "superlu" and not _has_petsc_superlu():
            return SCIPY_SUPERLU
        return solver

    def _factorize_scipy(self, A: scipy.sparse.csr_matrix) -> None:
        """Factorize A with SciPy's SuperLU (symmetric ordering, no pivoting off the diagonal)."""
        self._solver_type = SCIPY_SUPERLU
        self._factor_type = "lu"
        self._superlu = scipy.sparse.linalg.splu(
            A.tocsc(),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )

    def _factorize_petsc(
        self, PETSc: Any, A: scipy.sparse.csr_matrix, prefix: str, factor_type: str, solver: str
    ) -> None:
        """Factorize A with the KSP configured from the options under ``prefix``."""
        matrix = PETSc.Mat().createAIJ(
            A.shape,
            csr=(
                A.indptr.astype(PETSc.IntType),
                A.indices.astype(PETSc.IntType),
                A.data.astype(PETSc.ScalarType),
            ),
            comm=PETSc.COMM_SELF,
        )
        matrix.setOption(PETSc.Mat.Option.SPD, True)
        ksp = PETSc.KSP().create(PETSc.COMM_SELF)
        ksp.setOptionsPrefix(prefix)
        ksp.setOperators(matrix)
        ksp.setFromOptions()
        try:
            ksp.setUp()
        except PETSc.Error as error:
            ksp.destroy()
            matrix.destroy()
            if error.ierr != _MISSING_FACTOR:
                raise
            raise ValueError(
                f"pc_factor_mat_solver_type {solver!r} has no {factor_type} factorization of "
                "an AIJ matrix: pass pc_type 'lu' or another pc_factor_mat_solver_type"
            ) from error
        pc = ksp.getPC()
        self._pattern = (A.indptr.copy(), A.indices.copy(), A.data.copy())
        self._solver_type = pc.getFactorSolverType()
        self._factor_type = pc.getType()
        self._ksp, self._matrix, self._petsc = ksp, matrix, PETSc
        self._factor = pc.getFactorMatrix()

    def refactorize(self, A: scipy.sparse.csr_matrix) -> bool:
        """Factorize a new A of the same pattern in place, reusing the symbolic factorization.

        The PETSc matrix, KSP and PC are kept (their options were read once, at
        construction): with A's values copied in, the PC's set-up is a numeric
        factorization only; with A's values unchanged nothing is done. Solves of this
        object are with the new A afterwards.

        Returns:
            False (nothing changed) if A's shape or CSR pattern differs, or the
            factorization is SciPy's: then factorize A anew.
        """
        if self._ksp is None or A.shape != self.shape:
            return False
        A = scipy.sparse.csr_matrix(A)
        indptr, indices, data = self._pattern
        if not (np.array_equal(A.indptr, indptr) and np.array_equal(A.indices, indices)):
            return False
        if np.array_equal(A.data, data):
            return True
        PETSc = self._petsc
        self._matrix.setValuesCSR(
            indptr.astype(PETSc.IntType),
            indices.astype(PETSc.IntType),
            A.data.astype(PETSc.ScalarType),
        )
        self._matrix.assemble()
        self._ksp.setOperators(self._matrix)
        self._ksp.setUp()
        self._factor = self._ksp.getPC().getFactorMatrix()
        self._pattern = (indptr, indices, A.data.copy())
        return True

    @property
    def backend(self) -> str:
        """The solver package that factorized A: ``"mumps"``, ``"superlu_dist"``, ...

        SciPy's SuperLU and PETSc's are both ``"superlu"``; :attr:`solver_type` tells them
        apart.
        """
        return self._solver_type.removesuffix(" (scipy)")

    @property
    def solver_type(self) -> str:
        """The solver that factorized A: PETSc's solver type, or ``"superlu (scipy)"``."""
        return self._solver_type

    @property
    def factor_type(self) -> str:
        """The factorization: ``"cholesky"`` or ``"lu"`` (SciPy's SuperLU is an LU)."""
        return self._factor_type

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return A^{-1} b for a vector or a dense matrix of columns."""
        if self._ksp is None:
            return self._superlu.solve(b)
        PETSc = self._petsc
        if b.ndim == 1:
            rhs = PETSc.Vec().createWithArray(np.ascontiguousarray(b), comm=PETSc.COMM_SELF)
            x = rhs.duplicate()
            self._ksp.solve(rhs, x)
            result = x.getArray().copy()
            rhs.destroy()
            x.destroy()
            return result
        columns = np.asfortranarray(b, dtype=PETSc.ScalarType)
        rhs = PETSc.Mat().createDense(columns.shape, array=columns, comm=PETSc.COMM_SELF)
        x = PETSc.Mat().createDense(columns.shape, comm=PETSc.COMM_SELF)
        x.setUp()
        self._factor.matSolve(rhs, x)
        result = x.getDenseArray().copy()
        rhs.destroy()
        x.destroy()
        return result

    def __del__(self) -> None:
        ksp = getattr(self, "_ksp", None)
        if ksp is not None:
            ksp.destroy()
            self._matrix.destroy()


def factorize_free(
    A: scipy.sparse.spmatrix,
    free: npt.NDArray[np.int64],
    factor: SparseCholesky | RigidModeSolver | BlockDiagonalInverse | None = None,
    petsc_options: Mapping[str, Any] | None = None,
    petsc_options_prefix: str | None = None,
    *,
    dof_body: npt.NDArray[np.int64] | None = None,
    cache: CondensationCache | None = None,
) -> tuple[SparseCholesky | RigidModeSolver | BlockDiagonalInverse, float]:
    """Return the factorization of A on the free dofs and the seconds it took.

    A is block diagonal by body. If it has small blocks (rigid bodies, DDA blocks: at
    most :data:`~dda_fenicsx.condensation.block_inverse.SMALL_BLOCK_SIZE` dofs), it is a
    :class:`~dda_fenicsx.condensation.BlockDiagonalInverse` (the small blocks inverted,
    the FE bodies factorized by :class:`SparseCholesky`); otherwise a
    :class:`SparseCholesky` of A, as it always was for FE bodies.

    Args:
        A: The matrix on all dofs.
        free: The free dofs.
        factor: A factorization to reuse (returned with 0 seconds), or None.
        petsc_options: :class:`SparseCholesky`'s PETSc options.
        petsc_options_prefix: :class:`SparseCholesky`'s options prefix.
        dof_body: The body of each free dof (None: the blocks are A's connected parts).
        cache: The patterns and factorization of the previous increment, reused where
            A's pattern is the same, and its inverse if A is the same matrix object (see
            :class:`~dda_fenicsx.condensation.CondensationCache`).
    """
    from dda_fenicsx.condensation.block_inverse import (
        BlockDiagonalInverse,
        block_pattern,
        prepared,
    )

    if factor is not None:
        return factor, 0.0
    kept = cache.kept_inverse(A, free) if cache is not None else None
    if kept is not None:
        return kept, 0.0
    start = time.perf_counter()
    A_free = prepared(A[free][:, free])
    pattern = cache.blocks if cache is not None else None
    if pattern is None or not pattern.matches(A_free):
        pattern = block_pattern(A_free, dof_body)
    if cache is not None:
        cache.blocks = pattern
    previous = cache.reusable_factorization() if cache is not None else None
    if pattern.groups:
        inverse = BlockDiagonalInverse(
            A_free,
            dof_body,
            pattern=pattern,
            large_factor=previous,
            petsc_options=petsc_options,
            petsc_options_prefix=petsc_options_prefix,
        )
        if cache is not None:
            cache.keep_factorization(inverse.large_factor)
            cache.keep_inverse(A, free, inverse)
        return inverse, time.perf_counter() - start
    if previous is not None and previous.refactorize(A_free):
        return previous, time.perf_counter() - start
    factor = SparseCholesky(
        A_free,
        petsc_options=petsc_options,
        petsc_options_prefix=petsc_options_prefix,
    )
    if cache is not None:
        cache.keep_factorization(factor)
    return factor, time.perf_counter() - start
