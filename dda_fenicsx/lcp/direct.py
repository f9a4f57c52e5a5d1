"""The direct warm start: a given complementary basis solved through its own columns only.

In the steady state of an analysis the basis of the previous increment is still right
and the LCP needs no pivot: its solution is the basic solution of that basis,

    M_aa z_a = -q_a,    z_i = 0 (i not in a),    w = M z + q,

with ``a = {i : active_i}``. :func:`_direct_point` computes and verifies it from the
columns ``a`` of M and one pass over the entries of M per sweep of the equilibration
that gives the rows their scales in the acceptance test (two sweeps on the LCPs of
block systems; the columns are copied out during the first one for a CSR M, and
sliced for a CSC M): no product or conversion of the whole M, no n x n work, no
per-unknown Python loop.

* **Factorization.** A symmetric ``M_aa`` with a positive diagonal (the sticking
  basis of a block system) is scaled to a unit diagonal and factorized by ``qdldl``
  (LDL^T), whose ordering and symbolic factorization are reused while the pattern of
  ``M_aa`` is unchanged (:class:`_SymmetricLDL`; 1.0 ms against 4.3 ms for ``splu`` on
  the 1,200 basic columns of the 400-brick wall). Any other ``M_aa``, or one whose LDL^T
  has a pivot that is not positive, is equilibrated on its own (Ruiz,
  :func:`~dda_fenicsx.lcp.scaling._ruiz_scaling`) and factorized by ``splu``. A
  factorization with pivot ratio at most ``max(10, n) eps`` counts as singular, as on
  the sparse path (:class:`~dda_fenicsx.lcp.sparse._SparseBasisFactor`).
* **Polishing** as in :func:`~dda_fenicsx.lcp.polish._polish`: up to ``_REFINE_STEPS``
  steps of iterative refinement against the original data while they help.
* **Acceptance.** The global and per-row tests of :func:`~dda_fenicsx.lcp.polish._point`
  with the same row scales as the full solve: the floor ``alpha / R_i`` of each row
  comes from the Ruiz equilibration of the whole M
  (:func:`~dda_fenicsx.lcp.scaling._ruiz_scaling`), computed without forming ``|M|``
  or converting M (:func:`~dda_fenicsx.lcp.kernels._row_scale_and_columns`). A point
  that misses them is handed to the full solve, which decides as before (the
  equilibration is exact, in powers of two, so both compute the same scales).
* **Degenerate variables leave** (:func:`_without_degenerate`): after any solution of
  a sparse M, the basic variables that came out negative beyond rounding leave the
  basis, so the returned point solves its basic rows without the error of clipping.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
import numpy.typing as npt
import scipy.linalg.lapack
import scipy.sparse
import scipy.sparse.linalg

from dda_fenicsx.lcp.kernels import _row_scale_and_columns, _symmetric_block
from dda_fenicsx.lcp.polish import (
    _REFINE_STEPS,
    _badness,
    _basic_residual,
    _Point,
    _point,
    _refines,
)
from dda_fenicsx.lcp.scaling import _q_scaling, _ruiz_scaling
from dda_fenicsx.lcp.sparse import (
    _SPLU_ORDERING,
    _abs_maxima,
    _column_codes,
    _segment_reduce,
)

try:  # LDL^T with a reusable symbolic factorization (a dependency; splu without it)
    import qdldl
except ImportError:  # pragma: no cover
    qdldl = None

_EPS = float(np.finfo(float).eps)

if TYPE_CHECKING:
    from dda_fenicsx.lcp.scaling import _ScaledLCP

type SparseMatrix = scipy.sparse.csc_array | scipy.sparse.csr_array


class _ActiveColumns:
    """The columns ``a`` of M (CSC, n x |a|): what the acceptance test reads of the LCP.

    It provides the members of :class:`~dda_fenicsx.lcp.scaling._ScaledLCP` that
    :func:`~dda_fenicsx.lcp.polish._point` uses, for z that vanish outside ``a``: the
    Ruiz row scales R of the whole M and alpha, as in the full solve
    (:func:`~dda_fenicsx.lcp.kernels._row_scale_and_columns`).
    """

    def __init__(
        self,
        M: SparseMatrix,
        q: npt.NDArray[np.float64],
        a: npt.NDArray[np.intp],
        atol: npt.NDArray[np.float64] | None = None,
    ):
        self.q = q
        self.atol = atol
        self.n = q.size
        self.a = a
        self.row_scale, self.columns = _row_scale_and_columns(M, a)
        self.abs_columns = abs(self.columns)
        self.position = np.full(self.n, -1, dtype=np.intp)
        self.position[a] = np.arange(a.size)
        _, _, self.q_scale = _q_scaling(q, self.row_scale)

    def restricted(self, keep: npt.NDArray[np.bool_]) -> _ActiveColumns:
        """The columns ``a[keep]``, with the same row scales (no pass over M)."""
        subset = copy.copy(self)
        subset.a = self.a[keep]
        subset.columns = scipy.sparse.csc_array(self.columns[:, np.flatnonzero(keep)])
        subset.abs_columns = abs(subset.columns)
        subset.position = np.full(self.n, -1, dtype=np.intp)
        subset.position[subset.a] = np.arange(subset.a.size)
        return subset

    def original_matvec(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M z`` for z that vanish outside ``a``."""
        return self.columns @ z[self.a]

    def abs_terms(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``|M| z`` for ``z >= 0`` that vanish outside ``a``."""
        return self.abs_columns @ z[self.a]

    def weighted_column_max(
        self, weights: npt.NDArray[np.float64], columns: npt.NDArray[np.intp]
    ) -> npt.NDArray[np.float64]:
        """``max_k weights_k |M_kj|`` for columns j of ``a``."""
        positions = self.position[columns]
        every = positions.size == self.a.size and bool(np.all(np.diff(positions) > 0))
        block = self.abs_columns if every else self.abs_columns[:, positions]
        return _segment_reduce(np.maximum, block.data * weights[block.indices], block.indptr)


class _SymmetricLDL:
    """``qdldl`` LDL^T of a symmetric ``M_aa`` with a positive diagonal: solves ``M_aa x = b``.

    The basis of a sticking block system (forces ``p + T l`` and ``tau_1`` basic) is a
    principal block of ``s P^T W P`` with W symmetric positive definite on the basic
    pairs: symmetric, and positive definite. It is scaled to a unit diagonal,
    ``D M_aa D`` with ``D = diag(M_aa)^(-1/2)``, and factorized without pivoting; a pivot
    of D (the factor's diagonal) that is not positive, or spans more than
    ``1 / (max(10, n) eps)``, counts as failed (the caller uses ``splu``). The ordering
    and symbolic factorization of the last pattern are kept (one entry, module-wide) and
    reused while the pattern of ``M_aa`` is unchanged: in the steady state of an
    analysis only the numerical factorization is repeated.
    """

    _kept: tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], object] | None = None

    def __init__(self, solver: object, scale: npt.NDArray[np.float64]) -> None:
        self.solver = solver
        self.scale = scale

    @classmethod
    def factor(
        cls,
        unit: tuple[npt.NDArray[np.float64], scipy.sparse.csc_array] | None,
        n: int,
    ) -> _SymmetricLDL | None:
        """Factorize ``D M_aa D``; None if there is none, it is not definite or no qdldl.

        ``unit`` is ``(D, triu(D M_aa D))`` of a symmetric ``M_aa`` with a positive
        diagonal (:func:`~dda_fenicsx.lcp.kernels._symmetric_block`), None for any other.
        The upper triangle is what qdldl reads: given the whole matrix, it takes the
        triangle itself through SciPy, some 0.7 ms a call on a 20 x 20 block.
        """
        if qdldl is None or unit is None or unit[1].shape[0] == 0:
            return None
        scale, scaled = unit
        kept = cls._kept
        try:
            if (
                kept is not None
                and np.array_equal(kept[0], scaled.indptr)
                and np.array_equal(kept[1], scaled.indices)
            ):
                solver = kept[2]
                solver.update(scaled, upper=True)  # type: ignore[attr-defined]
            else:
                solver = qdldl.Solver(scaled, upper=True)
                cls._kept = (scaled.indptr.copy(), scaled.indices.copy(), solver)
            pivots = solver.factors()[1]  # type: ignore[attr-defined]
        except (ValueError, RuntimeError):
            cls._kept = None
            return None
        if not (np.all(pivots > 0) and pivots.min() > max(10, n) * _EPS * pivots.max()):
            cls._kept = None  # its numbers are spoiled: the next call starts afresh
            return None
        return cls(solver, scale)

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M_aa^-1 b = D (D M_aa D)^-1 D b``."""
        return self.scale * self.solver.solve(self.scale * b)  # type: ignore[attr-defined]


_DENSE_CHOLESKY = 64
"""A symmetric basis block of at most this size is factorized dense (LAPACK's Cholesky):
on a 40-row block 12-19 us against 49-112 us for qdldl's update and the copy of its
factor L that reading its pivots takes (best of 5 x 2,000 calls, three runs on a busy
machine)."""


class _DenseCholesky:
    """LAPACK Cholesky ``R^T R`` of a small unit-diagonal ``D M_aa D``: solves ``M_aa x = b``.

    The counterpart of :class:`_SymmetricLDL` for a block of at most ``_DENSE_CHOLESKY``
    rows, with the same test: a pivot ``R_ii^2`` that is not positive, or pivots that
    span more than ``1 / (max(10, n) eps)``, count as failed.
    """

    def __init__(self, upper: npt.NDArray[np.float64], scale: npt.NDArray[np.float64]) -> None:
        self.upper = upper
        self.scale = scale

    @classmethod
    def factor(
        cls, unit: tuple[npt.NDArray[np.float64], scipy.sparse.csc_array], n: int
    ) -> _DenseCholesky | None:
        """Factorize ``D M_aa D`` from its upper triangle; None if it is not definite."""
        scale, scaled = unit
        return cls.of(scaled.toarray(), scale, n)

    @classmethod
    def of(
        cls, dense: npt.NDArray[np.float64], scale: npt.NDArray[np.float64], n: int
    ) -> _DenseCholesky | None:
        """Factorize the dense ``D M_aa D`` (its upper triangle is read); None if not definite."""
        upper, info = scipy.linalg.lapack.dpotrf(dense, lower=0, clean=0)
        if info != 0:
            return None
        pivots = np.diagonal(upper) ** 2
        if not pivots.min() > max(10, n) * _EPS * pivots.max():
            return None
        return cls(upper, scale)

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M_aa^-1 b = D (D M_aa D)^-1 D b``."""
        x, _ = scipy.linalg.lapack.dpotrs(self.upper, self.scale * b, lower=0)
        return self.scale * x


@dataclass(eq=False)
class _EquilibratedLU:
    """``splu`` of ``R M_aa C`` (Ruiz scaling of ``M_aa`` alone): solves ``M_aa x = b``."""

    lu: scipy.sparse.linalg.SuperLU
    row: npt.NDArray[np.float64]
    col: npt.NDArray[np.float64]

    @classmethod
    def factor(cls, block: scipy.sparse.csc_array, n: int) -> _EquilibratedLU | None:
        """Factorize ``block``; None if it is singular to working precision."""
        abs_csc = abs(block)
        row, col, _ = _ruiz_scaling(block.shape[0], _abs_maxima(abs_csc.tocsr(), abs_csc))
        data = block.data * row[block.indices]
        data *= col[_column_codes(block)]
        scaled = scipy.sparse.csc_array((data, block.indices, block.indptr), shape=block.shape)
        try:
            lu = scipy.sparse.linalg.splu(scaled, permc_spec=_SPLU_ORDERING)
        except RuntimeError:  # "Factor is exactly singular"
            return None
        pivots = np.abs(lu.U.diagonal())
        if not float(pivots.min()) > max(10, n) * np.finfo(float).eps * float(pivots.max()):
            return None
        return cls(lu, row, col)

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M_aa^-1 b = C (R M_aa C)^-1 R b``."""
        return self.col * self.lu.solve(self.row * b)


def _basis_factor(
    block: scipy.sparse.csc_array,
    unit: tuple[npt.NDArray[np.float64], scipy.sparse.csc_array] | None,
    n: int,
) -> _SymmetricLDL | _DenseCholesky | _EquilibratedLU | None:
    """The factorization of a basis block ``M_aa``: LDL^T if it can, else LU; None if singular.

    A symmetric block of at most ``_DENSE_CHOLESKY`` rows is factorized dense
    (:class:`_DenseCholesky`), a larger one by ``qdldl`` (:class:`_SymmetricLDL`).

    Args:
        block: ``M_aa`` (CSC).
        unit: Its unit-diagonal form (:func:`~dda_fenicsx.lcp.kernels._unit_diagonal`),
            None if it is not symmetric with a positive diagonal.
        n: The size of the LCP (for the singularity threshold ``max(10, n) eps``).
    """
    factor: _SymmetricLDL | _DenseCholesky | None = None
    if unit is not None and 0 < unit[1].shape[0] <= _DENSE_CHOLESKY:
        factor = _DenseCholesky.factor(unit, n)
    else:
        factor = _SymmetricLDL.factor(unit, n)
    return factor if factor is not None else _EquilibratedLU.factor(block, n)


def _direct_point(active_columns: _ActiveColumns, tol: float | None) -> _Point | None:
    """The polished basic solution of the complementary basis of ``active_columns``.

    None if ``M_aa`` is singular to working precision. The point is judged by the
    acceptance test of the full solve (see the module docstring), with the rows'
    resolution ``atol`` of ``active_columns``; its ``ok`` tells whether it solves the
    LCP.
    """
    q, a = active_columns.q, active_columns.a
    columns = cast("_ScaledLCP", active_columns)  # has what _point reads
    if not a.size:
        return _point(columns, np.zeros(q.size), tol)
    factor = _basis_factor(
        *_symmetric_block(active_columns.columns, active_columns.position), q.size
    )
    if factor is None:
        return None
    z = np.zeros(q.size)
    z[a] = factor.solve(-q[a])
    best = _point(columns, z, tol)
    for _ in range(_REFINE_STEPS):
        if not _basic_residual(best, a):
            break
        z = best.z.copy()
        z[a] -= factor.solve(best.w[a])  # M_aa dz_a = -w_a
        refined = _point(columns, z, tol)
        if not _refines(refined, best, a):
            break
        best = refined
    return best


_DEGENERATE_ROUNDS = 3  # rounds of degenerate basic variables leaving (_without_degenerate)


def _without_degenerate(
    M: SparseMatrix,
    q: npt.NDArray[np.float64],
    point: _Point,
    active: npt.NDArray[np.bool_],
    tol: float | None,
    atol: npt.NDArray[np.float64] | None = None,
    columns: _ActiveColumns | None = None,
) -> tuple[_Point, npt.NDArray[np.bool_], int]:
    """Let the basic variables that came out negative leave the basis, if it still solves.

    In a degenerate basis some basic variables are zero, and rounding makes a few of
    them slightly negative; the point clips them to zero, which moves their share of
    ``M z`` into the rows of the other basic variables. That error is small (1e-9 of a
    row's scale in the LCPs of brick walls) but has the same sign every increment: a
    torque on a resting brick that Shi's scheme integrates into a growing rotation, and
    penetrations that grow until Lemke's path meets a degenerate basis it cannot leave.
    A basic variable at zero can leave the basis with a zero step, its complement
    entering at zero (a degenerate principal pivot). The clipped variables leave, the
    most negative first: all of them, else the more negative half, and so on (the basis
    without some of them may be singular, e.g. a slip multiplier without its shear
    force); a reduced basis is solved directly (:func:`_direct_point`, with the row
    scales and columns of the first basis: ``columns``, the columns of ``active`` if
    the caller has them) and kept if it passes the acceptance test and is no worse.
    At most ``_DEGENERATE_ROUNDS`` rounds.

    Returns:
        The point, its basis and the number of variables that left.
    """
    left = 0
    for _ in range(_DEGENERATE_ROUNDS):
        clipped = point.clipped[active[point.clipped]]
        if not clipped.size:
            break
        if columns is None:
            columns = _ActiveColumns(M, q, np.flatnonzero(active), atol)
        count = clipped.size
        reduced: tuple[_Point, npt.NDArray[np.bool_], _ActiveColumns] | None = None
        while count and reduced is None:
            trial = active.copy()
            trial[clipped[:count]] = False
            subset = columns.restricted(trial[columns.a])
            candidate = _direct_point(subset, tol)
            if candidate is not None and candidate.ok and _badness(candidate) <= _badness(point):
                reduced = candidate, trial, subset
            else:
                count //= 2
        if reduced is None:
            break
        (point, active, columns), left = reduced, left + count
    return point, active, left
