"""Lemke's complementary pivoting method for the linear complementarity problem (LCP).

Every increment of the method ends in one LCP (METHOD.md eq. 18, §6-7)::

    w = M z + q,    z >= 0,    w >= 0,    z^T w = 0.

:func:`lemke` solves it with Lemke's algorithm (METHOD.md §7): the artificial variable
``z0`` and a covering vector ``d > 0`` turn the LCP into the augmented system
``w = M z + q + d z0``, whose almost-complementary path is followed by pivoting until
``z0`` leaves the basis (a solution) or the entering variable is unbounded (a secondary
ray).

Implementation, in the order of METHOD.md §7:

* **Input.** Complex M, q or d raise ``TypeError`` (the imaginary part is never
  dropped); NaN or inf raise ``ValueError``.
* **Scaling.** ``M~ = R M C`` with positive diagonal ``R, C`` (Ruiz equilibration, powers
  of two so the scaling is exact), ``q~ = R q / alpha``, ``z = alpha C z~``,
  ``w = alpha R^-1 w~``. Positive diagonal scalings map complementary solutions onto
  complementary solutions, and, with the cover ``R d``, Lemke's path onto Lemke's path.
  q is divided by the power of two nearest ``max |q|`` before anything else, and the
  norms of the acceptance test are taken scaled by their largest entry, so q up to the
  largest float neither overflows nor turns the error into NaN (before: q ~ 1e200 gave
  error NaN).
* **Covering vector.** Default ``d = e`` when the row scales R span at most a factor
  ``_COVER_SPREAD`` (1024), else ``d = R^-1 e``, the row scales: the cover is then all
  ones in the equilibrated problem, so each row is covered in its own scale. With
  ``d = e`` on rows whose scales span 6 to 8 decades, the cover is 1e-4 in some
  scaled rows and 1e4 in others, and the path ends on inaccurate bases.
* **Condensed tableau.** With ``A = [I, -M~, -d~]`` and ``A x = q~`` the dictionary of a
  basis ``B`` is ``x_B = B^-1 q~ + T x_N`` with ``T = -B^-1 N``. Only the ``n + 1``
  nonbasic columns and the right-hand side are stored, in one Fortran-ordered
  ``n x (n + 2)`` array. A pivot is one in-place BLAS rank-1 update (``dger``) plus a fix
  of one row and one column: no Python loop over rows.
* **Lexicographic minimum-ratio test** with relative tolerances. Ties in the ratio are
  broken by comparing the rows of ``[B^-1 q~, B^-1] / a_i`` column by column (only among
  the tied rows); ``z0`` is preferred whenever its row ties, which ends the path (also
  when a step takes z0 below ``_Z0_RTOL`` times its first value: rounding must not turn
  the end of the path into a false ray). The rule cannot cycle: it is Lemke's method on the
  perturbed ``q~ + (eps, eps^2, ...)``. The first pivot (z0 entering) uses the same
  rule, so every row stays lexicographically positive.
* **Pivot tolerance**: entries below ``_PIVOT_RTOL`` (1e-9) times the column's largest
  entry are no pivot candidates (``_REPAIR_PIVOT_RTOL``, 1e-12, on a repair path, which
  starts from a fresh factorization).
* **Refactorization.** Every ``_CHECK_EVERY`` pivots the basic solution and the next
  entering column are checked against the original (scaled) data ``A`` with one
  ``n x 2`` matrix product; when they drift, and at least every ``max(n, 50)`` pivots, the
  tableau is rebuilt from ``A`` through an LU factorization of the basis (only its
  block of basic z columns is factorized: basic w columns are unit vectors). A ray is
  only reported after such a rebuild has confirmed it.
* **Polishing.** On the final complementary basis ``a = {i : z_i basic}`` the solution is
  recomputed from the data, ``M_aa z_a = -q_a`` (with up to ``_REFINE_STEPS`` = 3 steps
  of iterative refinement against the residual of the original data, while they help),
  ``w = M z + q`` with the original ``M, q``.
* **Acceptance, global and per row.** ``SOLVED`` needs both (1) the global error
  ``||min(z, w)||_2 / max(1, ||q||_2) <= tol`` and (2) every row in its own scale
  ``s_i = max(|q_i|, (|M| z)_i, alpha / R_i)``:
  ``max(-w_i / s_i, min(u_i, |w_i| / s_i)) <= row_tol`` with the share
  ``u_i = z_i max_k |M_ki| / s_k`` of z_i in the rows it enters (``row_tol`` =
  ``DEFAULT_ROW_TOL`` = 1e-9, or ``tol`` if larger). A global norm alone accepted
  row-scaled problems whose small rows were violated by up to 100 % of their own
  scale. The floor ``alpha / R_i`` is the row's unit in the equilibrated problem: it
  keeps rounding noise (a free gap of 1e-20 beside gaps of 1e-5) from being measured
  against itself. ``SOLVED`` is never returned when either test fails (reported as
  ``error``/``tol`` and ``row_error``/``row_tol``).
* **Repair.** A final basis that fails the acceptance is repaired by pivoting from it
  (as in a warm start, with the finer pivot tolerance: duplicated rows that only a
  regularization ``1e-9 I`` tells apart end the path on entries ~1e-9 of the column
  maximum); on the sparse path, if a perturbed path's end cannot be repaired, the path
  of a 1000 times smaller shift is followed and repaired too, before a failure is
  reported.
* **Warm start** (:class:`LCPBasis`): the previous complementary basis is tried directly
  (one LU factorization); if its solution is infeasible, Lemke's method is started from
  that basis with the covering vector ``B e`` (so the artificial column is all ones in
  the basis frame); if that path does not end in a solution, a cold start follows.

Sparse path (a ``scipy.sparse`` M, any format): no dense n x n array is formed.

* **When.** ``n < SPARSE_CROSSOVER`` (500, measured: below it the dense tableau is as
  fast) densifies M and takes the dense path above; larger sparse M takes the *revised*
  Lemke method. A dense ``np.ndarray`` M always takes the dense path.
* **Same scaled problem and rules.** The Ruiz scaling (on ``|M|`` in sparse form, with
  ``M~`` stored in CSC), the pivot and tie tolerances, the z0 rules, the lexicographic
  rule, drift checks, polishing, repair and warm start are shared with the dense path;
  only the representation of the basis differs (:class:`_RevisedTableau`).
* **Basis.** ``B`` (columns of ``[I, -M~, -d~]``) is factorized with ``splu`` through
  its block of basic z (and z0) columns on the rows of nonbasic w, as in the dense
  ``_BasisFactor``. Between factorizations the pivots are kept as eta vectors in product
  form; all of them together are applied as one k x n product and one k x k triangular
  solve. Refactorization every ``_SPARSE_REFACTOR_EVERY`` (32, measured: the eta product
  grows with k and 32 was fastest on the wall LCPs) pivots and when the basic solution
  drifts from the data.
* **Per pivot** one FTRAN of the entering column, the ratio test, and only for rows tied
  in it a BTRAN of those rows of ``B^-1`` in one multi-RHS solve; tied basic w whose
  row of ``B^-1`` is a unit row are decided without a solve.
* **Degenerate starts.** When at least 10 % of the start basis's values are 0 (touching
  contacts: in a rigid-block wall 99 % of q is 0), ties happen at almost every pivot
  and the lexicographic rule is slow (measured on a 105-block wall, n = 2280: 78 % of
  the pivots tie, 33 rows on average, 1262 pivots in 3.4 s; a 410-block wall did not
  finish in minutes). The path of ``q~ + eps B_0 u`` is then followed instead (u a fixed
  pseudo-random vector in [0.5, 1], ``eps = 1e-7 max(1, |B_0^-1 q~|)``, the numerical
  form of the lexicographic perturbation): no ties, and 249 pivots in 0.1 s on the same
  wall. The final basis is polished and verified with the *original* q (and repaired by
  pivoting from it if it misses the tolerance), so the perturbation never reaches the
  result. That basis solves the shifted q and can miss the tolerance on q by about the
  shift, so the repair, and a retry after a ray or breakdown of a perturbed path, follow
  the path of a shift 1000 times smaller (``_FINE_PERTURBATION``).

All matrix products go through scipy's BLAS, never numpy's: the two wheels bundle
separate OpenBLAS builds whose thread pools would otherwise compete for the cores.

**BLAS threads.** For ``_ONE_BLAS_THREAD_MIN_N <= n < _THREADED_BLAS_MIN_N`` (64 to
1000), and for every n >= 64 while the machine is busy (other processes runnable: as
many runnable tasks as cores), every loaded BLAS is limited
to one thread for the whole solve
(``threadpoolctl``; the caller's setting is restored after it). A pivot is a chain of
dependent BLAS-2 calls whose threads cost more to wake than they save at moderate n, and
badly so under load: on 2 busy cores the dense path at n = 500 took 1.09 s with the
default threads against 0.041 s with one. On an idle 2-core machine the caller's threads
win from n = 1000 on (measured, n = 1000 / 2000 / 3000: 0.19 / 0.97 / 5.2 s with two
threads against 0.29 / 1.8 / 10.5 s with one), so they are kept there. The controller is
made once, so entering the limit costs ~10 us; the limit is process-wide while a solve
runs.
"""

from __future__ import annotations

import contextlib
import enum
import os
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from scipy.linalg import blas, lapack
from threadpoolctl import ThreadpoolController

__all__ = [
    "DEFAULT_ROW_TOL",
    "DEFAULT_TOL",
    "LCPBasis",
    "LCPError",
    "LCPResult",
    "LCPStatus",
    "SPARSE_CROSSOVER",
    "default_max_pivots",
    "lemke",
    "read_siconos",
]

DEFAULT_TOL = 1e-12
"""Relative accuracy of the default tolerance (see :func:`lemke`, argument ``tol``)."""

DEFAULT_ROW_TOL = 1e-9
"""Accepted violation of any single row in its own scale (see :func:`lemke`)."""

_PIVOT_RTOL = 1e-9  # entering-column entries below this x its max |entry| are not pivots
_PIVOT_ATOL = 1e-13  # ... nor are entries below this (scaled data have entries <= 1)
_REPAIR_PIVOT_RTOL = 1e-12  # _PIVOT_RTOL of the repair path (from a fresh factorization)
_TIE_RTOL = 1e-11  # ratio-test ties: relative part of the tolerance
_TIE_ATOL = 1e-13  # ratio-test ties: absolute part, times max(1, max |basic value|)
_Z0_RTOL = 1e-9  # z0 leaves when a step takes it below this x its first value
_LEX_RTOL = 1e-11  # lexicographic comparison of B^-1 rows, relative to their max |entry|
_DRIFT_TOL = 1e-10  # relative residual of the tableau against A that triggers a refactor
_CHECK_EVERY = 32  # pivots between two residual checks (each reads M~ once)
_RUIZ_SWEEPS = 8  # at most this many equilibration sweeps
_COVER_SPREAD = 1024.0  # default cover: d = e if max R / min R <= this, else R^-1 e
_REFINE_STEPS = 3  # at most this many steps of iterative refinement in polishing
_WARM_PIVOTS_PER_N = 1.0  # pivoting from a warm basis stops after max(50, this * n)
SPARSE_CROSSOVER = 500
"""Sparse ``M`` with fewer rows than this is densified and solved by the dense path."""
_SPARSE_REFACTOR_EVERY = 32  # revised method: pivots (eta factors) between two sparse LUs
_SPLU_ORDERING = "COLAMD"  # column ordering of scipy's splu for the basis factors
_PERTURBATION = 1e-7  # revised method: relative shift of a degenerate start (0: never)
_FINE_PERTURBATION = 1e-10  # ... of the repair, and of a retry after a perturbed path's ray
_PERTURBATION_SEED = 20_240_613  # of the fixed pseudo-random direction u of the shift
_DEGENERATE_FRACTION = 0.1  # a start is degenerate when this fraction of n basic values
_DEGENERATE_MIN = 32  # ... and at least this many, are zero
_ONE_BLAS_THREAD_MIN_N = 64  # from this n on, BLAS runs on one thread during a solve ...
_THREADED_BLAS_MIN_N = 1000  # ... up to this n, unless the machine is busy


class LCPStatus(enum.Enum):
    """How :func:`lemke` ended."""

    SOLVED = "solved"
    """A complementary solution with ``error <= tol`` and ``row_error <= row_tol``."""
    SECONDARY_RAY = "secondary ray"
    """The path ended on an unbounded edge: no solution if M is copositive-plus."""
    MAX_PIVOTS = "max pivots"
    """The pivot cap was reached before the path ended."""
    NUMERICAL_FAILURE = "numerical failure"
    """Singular basis, loss of accuracy, or a final error above the tolerance."""


class LCPError(RuntimeError):
    """Raised by :meth:`LCPResult.raise_for_status` for any status but ``SOLVED``.

    Attributes:
        result: The :class:`LCPResult` that failed.
    """

    def __init__(self, message: str, result: LCPResult) -> None:
        """Store the message and the failed result."""
        super().__init__(message)
        self.result = result


@dataclass(frozen=True, eq=False, repr=False)
class LCPBasis:
    """A complementary basis of an LCP, to warm-start :func:`lemke` on a nearby problem.

    Attributes:
        active: Boolean array of length n; ``active[i]`` is True where ``z_i`` is basic
            (may be positive) and False where ``w_i`` is basic. The analysis layer may
            also build one from a contact state, e.g. ``LCPBasis(z > 0)``.
    """

    active: np.ndarray

    def __post_init__(self) -> None:
        """Store ``active`` as a read-only boolean vector."""
        active = np.array(self.active, dtype=bool, copy=True)
        if active.ndim != 1:
            raise ValueError(f"LCPBasis.active must be a 1-D boolean array, got {active.shape}")
        active.setflags(write=False)
        object.__setattr__(self, "active", active)

    @property
    def n(self) -> int:
        """Size of the LCP this basis belongs to."""
        return int(self.active.size)

    def __repr__(self) -> str:
        """Size and number of basic z."""
        return f"LCPBasis(n={self.n}, basic_z={int(self.active.sum())})"


@dataclass(eq=False, repr=False)
class LCPResult:
    """Outcome of :func:`lemke`.

    Attributes:
        z: The unknowns z (clipped to z >= 0). For a ray or a cap: the last point of
            the path, with the artificial variable ignored.
        w: ``M z + q`` recomputed from the original M and q.
        status: How the solve ended (:class:`LCPStatus`).
        pivots: Number of pivots, over all phases (warm start and cold start).
        error: ``||min(z, w)||_2 / max(1, ||q||_2)``.
        tol: The tolerance the error was checked against.
        row_error: The largest violation of one row in its own scale (see
            :func:`lemke`): ``max_i max(-w_i / s_i, min(u_i, |w_i| / s_i))`` with
            ``s_i = max(|q_i|, (|M| z)_i)`` and ``u_i = z_i max_k |M_ki| / s_k``.
        row_tol: The tolerance every row was checked against.
        basis: Complementary basis at the end; pass it as ``basis=`` to warm-start.
        z0: Value of the artificial variable at the end (0 when solved).
        ray: For ``SECONDARY_RAY``: the z-part of the unbounded edge (max-norm 1),
            else None. In a plasticity increment this is the collapse mechanism.
        start: How the solve started: ``"cold"``, ``"warm: direct"`` (the given
            basis solved it), ``"warm: pivoted"`` (pivoting from the given basis), or
            ``"warm: fell back to cold (...)"``.
        detail: Human-readable cause of a failure, or a note on the solve.
        max_pivots: The pivot cap that was in force.
    """

    z: np.ndarray
    w: np.ndarray
    status: LCPStatus
    pivots: int
    error: float
    tol: float
    basis: LCPBasis
    z0: float = 0.0
    ray: np.ndarray | None = None
    start: str = "cold"
    detail: str = ""
    max_pivots: int = 0
    row_error: float = 0.0
    row_tol: float = DEFAULT_ROW_TOL

    @property
    def success(self) -> bool:
        """True when ``status is LCPStatus.SOLVED``."""
        return self.status is LCPStatus.SOLVED

    @property
    def message(self) -> str:
        """One sentence naming the outcome and, for a failure, its cause."""
        head = f"after {self.pivots} pivots ({self.start} start)"
        if self.status is LCPStatus.SOLVED:
            return (
                f"LCP solved {head}: error {self.error:.2e} <= tol {self.tol:.2e}, "
                f"row error {self.row_error:.2e} <= {self.row_tol:.2e}."
            )
        if self.status is LCPStatus.SECONDARY_RAY:
            return (
                f"Lemke's method ended on a secondary ray {head}, artificial variable "
                f"z0 = {self.z0:.3g} > 0: if M is copositive-plus the LCP has no solution "
                "(infeasible); in a plasticity increment this is a collapse mechanism "
                "(limit load reached). The edge direction is in `ray`."
            )
        if self.status is LCPStatus.MAX_PIVOTS:
            return (
                f"Lemke's method hit the pivot cap max_pivots={self.max_pivots} {head} "
                f"without a solution (z0 = {self.z0:.3g}); the path may be very long: "
                "raise max_pivots."
            )
        return f"Lemke's method failed numerically {head}: {self.detail}"

    def raise_for_status(self) -> LCPResult:
        """Return self if solved, else raise :class:`LCPError` with :attr:`message`.

        Raises:
            LCPError: if ``status`` is not ``SOLVED``.
        """
        if not self.success:
            raise LCPError(self.message, self)
        return self

    def __repr__(self) -> str:
        """Status, size, pivots and error (no arrays)."""
        return (
            f"LCPResult(status={self.status.name}, n={self.z.size}, pivots={self.pivots}, "
            f"error={self.error:.3e}, tol={self.tol:.1e}, start={self.start!r})"
        )


def default_max_pivots(n: int) -> int:
    """Default pivot cap: ``max(10_000, 50 n)`` (Murty's U_12 needs 2^12 pivots)."""
    return max(10_000, 50 * n)


# ---------------------------------------------------------------------------------------
# The scaled problem
# ---------------------------------------------------------------------------------------


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` (b a vector or a matrix) through scipy's BLAS, without copying ``a``.

    numpy and scipy wheels each bundle an OpenBLAS with its own thread pool. Calling
    numpy's between scipy's ``dger`` calls keeps both pools spinning on the same cores
    and makes every pivot two to three times slower, so this module uses scipy's only.
    """
    if a.shape[0] == 0 or a.shape[1] == 0 or b.size == 0:
        return np.zeros((a.shape[0],) + b.shape[1:])
    if a.flags.f_contiguous:
        a_f, trans = a, False
    elif a.flags.c_contiguous:
        a_f, trans = a.T, True
    else:
        a_f, trans = np.asfortranarray(a), False
    if b.ndim == 1:
        return blas.dgemv(1.0, a_f, b, trans=trans)
    return blas.dgemm(1.0, a_f, b, trans_a=trans)


def _power_of_two(x: np.ndarray) -> np.ndarray:
    """Nearest powers of two of positive numbers, so scaling by them is exact."""
    return np.exp2(np.round(np.log2(x)))


def _abs_column_blocks(M: np.ndarray, width: int = 256):
    """Yield ``(columns, |M[:, columns]|)`` in slabs, to avoid an n x n temporary."""
    for start in range(0, M.shape[1], width):
        cols = slice(start, min(M.shape[1], start + width))
        yield cols, np.abs(M[:, cols])


def _abs_matvec(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``|M| x`` without forming |M|."""
    out = np.zeros(M.shape[0])
    for cols, block in _abs_column_blocks(M):
        out += _matmul(block, x[cols])
    return out


def _ruiz_scaling(n: int, abs_maxima) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ruiz equilibration: ``R, C <- R, C / sqrt(max |row|, max |col|)`` of ``|R M C|``.

    Args:
        n: Size of M.
        abs_maxima: ``abs_maxima(row, col, sweep)`` returns ``(rmax, cmax, row_sums)``:
            the row maxima of ``|M| C`` (``|M|`` itself at sweep 0), the column maxima of
            ``R |M|`` (``|M|`` at sweep 0) and the row sums of ``|M| C``.

    Returns:
        ``(row, col, row_sums)``: the diagonals of R and C, rounded to powers of two so
        that ``R M C`` is exact, and the row sums of ``|M| C`` for the final C.
    """
    row = np.ones(n)
    col = np.ones(n)
    for sweep in range(_RUIZ_SWEEPS + 1):
        rmax, cmax, row_sums = abs_maxima(row, col, sweep)
        rmax *= row
        cmax *= col
        rfix = _power_of_two(np.sqrt(np.where(rmax > 0, rmax, 1.0)))
        cfix = _power_of_two(np.sqrt(np.where(cmax > 0, cmax, 1.0)))
        if sweep == _RUIZ_SWEEPS or (np.all(rfix == 1.0) and np.all(cfix == 1.0)):
            break
        row /= rfix
        col /= cfix
    return row, col, row_sums


class _ScaledLCP:
    """An LCP and its equilibrated form ``M~ = R M C``, ``q~ = R q / alpha``.

    ``M~`` is never stored: products and columns are formed from M and the scalings.
    Variables are coded ``0..n-1`` for ``w_j``, ``n..2n-1`` for ``z_j``, ``2n`` for ``z0``.

    Attributes:
        M, q: The original data (not modified).
        qs: Scaled ``q~``, max |entry| in [0.7, 1.4] unless q = 0.
        ds: Scaled cold covering vector ``R d / beta``; all ones for the default
            ``d = R^-1 e`` (the row scales) of badly row-scaled problems, ``beta = 1``.
        row_scale, col_scale: The diagonals of R and C.
        q_scale, d_scale: alpha and beta.
        Ms_norm_inf: Max row sum of ``|M~|``.
    """

    @property
    def n(self) -> int:
        return self.q.size

    @classmethod
    def build(cls, M: np.ndarray, q: np.ndarray, d: np.ndarray) -> _ScaledLCP:
        """Equilibrate a dense M (see :func:`_ruiz_scaling`) and scale q and d."""

        def abs_maxima(row: np.ndarray, col: np.ndarray, sweep: int) -> tuple:
            rmax = np.zeros(q.size)
            cmax = np.zeros(q.size)
            row_sums = np.zeros(q.size)  # of |M C|, for the final norm
            for cols, block in _abs_column_blocks(M):
                by_col = block if sweep == 0 else block * col[cols]
                np.maximum(rmax, by_col.max(axis=1, initial=0.0), out=rmax)
                row_sums += by_col.sum(axis=1)
                by_row = block if sweep == 0 else block * row[:, None]
                cmax[cols] = by_row.max(axis=0, initial=0.0)
            return rmax, cmax, row_sums

        return cls(M, q, d, *_ruiz_scaling(q.size, abs_maxima))

    def __init__(
        self,
        M: np.ndarray,
        q: np.ndarray,
        d: np.ndarray | None,
        row: np.ndarray,
        col: np.ndarray,
        row_sums: np.ndarray,
    ) -> None:
        """Scale q and d for the equilibration ``R = diag(row)``, ``C = diag(col)``.

        q is first divided by the power of two nearest ``max |q|`` (so ``R q`` cannot
        overflow for q up to the largest float), then ``q~ = R q / alpha``. The default
        cover (``d`` None) is ``d = e`` if the row scales R span at most a factor
        ``_COVER_SPREAD``, else ``d = R^-1 e``: all ones in the equilibrated problem,
        ``d~ = e``, so each row is covered in its own scale.
        """
        qmax = float(np.abs(q).max(initial=0.0))
        q_pre = float(_power_of_two(np.array(qmax))) if qmax > 0 else 1.0
        rq = row * (q / q_pre)
        rqmax = float(np.abs(rq).max(initial=0.0))
        q_rest = float(_power_of_two(np.array(rqmax))) if rqmax > 0 else 1.0
        q_scale = q_pre * q_rest
        if d is None and float(row.max()) > _COVER_SPREAD * float(row.min()):
            # d = R^-1 e, the row scales: d~ = R d / beta = e with beta = 1
            d_scale = 1.0
            self.ds = np.ones(q.size)
        else:
            d = np.ones(q.size) if d is None else d
            rd = row * d
            d_scale = float(_power_of_two(np.array(rd.max())))
            self.ds = rd / d_scale
        self.M = M
        self.q = q
        self.qs = rq / q_rest
        self.row_scale = row
        self.col_scale = col
        self.q_scale = q_scale
        self.d_scale = d_scale
        self.Ms_norm_inf = float((row * row_sums).max(initial=0.0))

    @property
    def tableau_class(self) -> type:
        """The class that follows Lemke's path on this problem (condensed tableau)."""
        return _Tableau

    def factor(self, basic: np.ndarray, cover: np.ndarray) -> _BasisFactor:
        """LU factors of the basis with variable codes ``basic`` (column of z0: -cover)."""
        return _BasisFactor(self, basic, cover)

    def original_matvec(self, z: np.ndarray) -> np.ndarray:
        """``M z`` with the original M."""
        return _matmul(self.M, z)

    def abs_terms(self, z: np.ndarray) -> np.ndarray:
        """``|M| z`` for ``z >= 0`` (only the columns where z > 0 are read)."""
        nz = np.flatnonzero(z)
        return _abs_matvec(np.take(self.M, nz, axis=1), z[nz])

    def weighted_column_max(self, weights: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """``max_k weights_k |M_kj|`` for the columns j in ``columns``."""
        out = np.zeros(columns.size)
        for start in range(0, columns.size, 256):
            part = slice(start, start + 256)
            block = np.abs(np.take(self.M, columns[part], axis=1))
            block *= weights[:, None]
            out[part] = block.max(axis=0, initial=0.0)
        return out

    def scaled_column(self, j: int) -> np.ndarray:
        """Column j of ``M~`` as a dense vector."""
        return self.row_scale * self.M[:, j] * self.col_scale[j]

    @property
    def unscaled(self) -> bool:
        """True when R = C = I."""
        return bool(np.all(self.row_scale == 1.0) and np.all(self.col_scale == 1.0))

    def scaled_matmul(self, x: np.ndarray) -> np.ndarray:
        """``M~ x = R M C x`` for a vector or an n x m matrix x."""
        if x.ndim == 1:
            return self.row_scale * _matmul(self.M, self.col_scale * x)
        cx = np.asfortranarray(self.col_scale[:, None] * x)
        return self.row_scale[:, None] * _matmul(self.M, cx)

    def z_original(self, z_scaled: np.ndarray) -> np.ndarray:
        """``z = alpha C z~``."""
        return z_scaled * (self.q_scale * self.col_scale)

    def w_scaled(self, w: np.ndarray) -> np.ndarray:
        """``w~ = R w / alpha``."""
        return w * self.row_scale / self.q_scale

    def structural_block(
        self, rows: np.ndarray, codes: np.ndarray, cover: np.ndarray
    ) -> np.ndarray:
        """``A[rows, codes]`` for z and z0 codes, ``A = [I, -M~, -cover]`` (C order)."""
        n = self.n
        is_z = codes < 2 * n
        z_idx = codes[is_z] - n
        sub = np.take(np.take(self.M, rows, axis=0), z_idx, axis=1)
        if self.unscaled:
            np.negative(sub, out=sub)
        else:
            sub *= -self.row_scale[rows, None]
            sub *= self.col_scale[z_idx]
        if is_z.all():
            return sub
        block = np.empty((rows.size, codes.size))
        block[:, is_z] = sub
        block[:, ~is_z] = -cover[rows, None]
        return block

    def structural_matvec(self, codes: np.ndarray, y: np.ndarray, cover: np.ndarray) -> np.ndarray:
        """``A[:, codes] y`` for z and z0 codes."""
        n = self.n
        x = np.zeros(n)
        is_z = codes < 2 * n
        x[codes[is_z] - n] = y[is_z]
        out = -self.scaled_matmul(x)
        if not is_z.all():
            out -= cover * float(y[~is_z][0])
        return out

    def complementary_codes(self, active: np.ndarray) -> np.ndarray:
        """Basic variable codes of the complementary basis {z_i : active} + {w_i : not}."""
        idx = np.arange(self.n)
        return np.where(active, idx + self.n, idx)


class _SingularBasis(Exception):
    """The basis matrix is singular to working precision."""


class _BasisFactor:
    """LU factors of a basis ``B = A[:, basic]`` through its structural block.

    A basic ``w_j`` is the unit column ``e_j``. The other basic columns (z's and z0,
    "structural", set C) matter only on the rows R not covered by basic w's:
    ``B y = b`` gives ``A[R, C] y_C = b_R`` (one k x k LU, k = |C| = |R|) and
    ``y_W = b_W - A[W, C] y_C`` for the rows W of the basic w's.
    """

    def __init__(self, prob: _ScaledLCP, basic: np.ndarray, cover: np.ndarray) -> None:
        n = prob.n
        self.prob = prob
        self.cover = cover
        is_w = basic < n
        self.w_pos = np.flatnonzero(is_w)
        self.s_pos = np.flatnonzero(~is_w)
        self.w_rows = basic[self.w_pos]
        self.s_codes = basic[self.s_pos]
        uncovered = np.ones(n, dtype=bool)
        uncovered[self.w_rows] = False
        self.r_rows = np.flatnonzero(uncovered)
        self.lu = None
        self.rcond = 1.0
        if self.s_pos.size:
            block = prob.structural_block(self.r_rows, self.s_codes, cover)
            anorm = float(np.abs(block).sum(axis=0).max())
            lu, piv, info = lapack.dgetrf(block)
            if info > 0 or anorm == 0.0:
                raise _SingularBasis("basis matrix is exactly singular")
            self.rcond = float(lapack.dgecon(lu, anorm, norm="1")[0])
            if not self.rcond > max(10, n) * np.finfo(float).eps:
                raise _SingularBasis(f"basis matrix is singular (rcond = {self.rcond:.1e})")
            self.lu = (lu, piv)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve ``B y = b`` for a vector b; entries of y follow the basis positions."""
        y = np.empty(b.size)
        y[self.w_pos] = b[self.w_rows]
        if self.lu is not None:
            y_s = scipy.linalg.lu_solve(self.lu, b[self.r_rows], check_finite=False)
            y[self.s_pos] = y_s
            y[self.w_pos] -= self.prob.structural_matvec(self.s_codes, y_s, self.cover)[self.w_rows]
        return y

    def fill_tableau(
        self, T: np.ndarray, nonbasic_structural: np.ndarray, cover: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Write ``[-B^-1 N, B^-1 q~]`` into T; return the new (basic, nonbasic) codes.

        ``cover`` is the z0 column of A; it must be the factor's own if z0 is basic.

        Rows are ordered ``[C, W]`` and columns ``[w_R, nonbasic z/z0, rhs]``, so every
        piece is a contiguous block: with ``P = A[[R, W], [C, NS]]``,
        ``Y_C = P_RC^-1 [I, P_RN, q~_R]`` and ``Y_W = [0, P_WN, q~_W] - P_WC Y_C``.
        """
        prob, n = self.prob, self.prob.n
        k = self.s_pos.size
        rows = np.concatenate((self.r_rows, self.w_rows))
        cols = np.concatenate((self.s_codes, nonbasic_structural))
        P = prob.structural_block(rows, cols, cover)
        if k:
            G = np.zeros((k, n + 2), order="F")
            G[:, :k] = np.eye(k)
            G[:, k : n + 1] = P[:k, k:]
            G[:, n + 1] = prob.qs[self.r_rows]
            y_c = scipy.linalg.lu_solve(self.lu, G, overwrite_b=True, check_finite=False)
            np.negative(y_c, out=T[:k])
            T[:k, n + 1] = y_c[:, n + 1]
        if k < n:
            H = np.zeros((n - k, n + 2), order="F")
            H[:, k : n + 1] = P[k:, k:]
            H[:, n + 1] = prob.qs[self.w_rows]
            if k:
                H -= _matmul(np.ascontiguousarray(P[k:, :k]), y_c)
            np.negative(H, out=T[k:])
            T[k:, n + 1] = H[:, n + 1]
        basic = np.concatenate((self.s_codes, self.w_rows))
        nonbasic = np.concatenate((self.r_rows, nonbasic_structural))
        return basic, nonbasic


# ---------------------------------------------------------------------------------------
# The condensed tableau
# ---------------------------------------------------------------------------------------


class _PathRules:
    """The pivoting rules of Lemke's method, shared by the two representations of a basis.

    A subclass (:class:`_Tableau`, dense; :class:`_RevisedTableau`, sparse) holds the
    basis: ``basic`` (variable code of each basis row), ``row_of`` (row of each code,
    -1 if nonbasic), ``rhs`` (the basic solution ``B^-1 q~``), ``cover`` (the z0 column
    is ``-cover``), ``z0_start``, ``rhs_scale`` and the refactorization counters, and
    provides :meth:`column` (the dictionary column ``-B^-1 A_s`` of a nonbasic
    variable), :meth:`binv_rows`, :meth:`exchange` (a pivot) and :meth:`refactor`.
    """

    prob: _ScaledLCP
    n: int
    basic: np.ndarray
    row_of: np.ndarray
    rhs: np.ndarray
    cover: np.ndarray
    z0_start: float
    rhs_scale: float
    since_refactor: int
    since_check: int
    pivot_rtol: float | None = None  # pivot tolerance of this path (None: _PIVOT_RTOL)

    @property
    def refactor_period(self) -> int:
        """Pivots between two refactorizations from the data."""
        raise NotImplementedError

    def column(self, entering: int) -> np.ndarray:
        """Dictionary column ``-B^-1 A_s`` of the nonbasic variable ``entering``."""
        raise NotImplementedError

    def binv_rows(self, rows: np.ndarray) -> np.ndarray:
        """Rows ``rows`` of ``B^-1`` (one per row of the result)."""
        raise NotImplementedError

    def exchange(self, row: int, entering: int) -> None:
        """Pivot: ``entering`` replaces the basic variable of ``row``."""
        raise NotImplementedError

    def refactor(self) -> None:
        """Recompute the basis representation and ``rhs`` from the data."""
        raise NotImplementedError

    def path_q(self) -> np.ndarray:
        """The right-hand side ``q~`` whose path is followed (``A x = q~``)."""
        return self.prob.qs

    def values(self, column: np.ndarray) -> np.ndarray:
        """Scatter a basis-row vector (e.g. ``rhs``) to all 2n + 1 variable codes."""
        x = np.zeros(2 * self.n + 1)
        x[self.basic] = column
        return x

    def drift(self, entering: int) -> float:
        """Relative residuals of ``rhs`` and of the entering column against ``A``.

        Checks ``A x = q~`` for the basic solution and ``B a = A_s`` for the entering
        column ``a = -T[:, s]``, with one ``M~ @ (n x 2)`` product.
        """
        prob, n = self.prob, self.n
        if not np.isfinite(self.rhs).all():
            return np.inf
        x = self.values(self.rhs)
        a = self.values(-self.column(entering))
        Mz = prob.scaled_matmul(np.column_stack((x[n : 2 * n], a[n : 2 * n])))
        cover_max = float(np.abs(self.cover).max())
        # A x - q~ with A = [I, -M~, -cover]
        q_path = self.path_q()
        res_x = x[:n] - Mz[:, 0] - self.cover * x[2 * n] - q_path
        size_x = (
            float(np.abs(x[:n]).max())
            + prob.Ms_norm_inf * float(np.abs(x[n : 2 * n]).max())
            + cover_max * abs(x[2 * n])
            + float(np.abs(q_path).max())
        )
        # B a - A_s
        res_a = a[:n] - Mz[:, 1] - self.cover * a[2 * n]
        if entering < n:
            res_a[entering] -= 1.0
        elif entering < 2 * n:
            res_a += prob.scaled_column(entering - n)
        else:
            res_a += self.cover
        size_a = (
            float(np.abs(a[:n]).max())
            + prob.Ms_norm_inf * float(np.abs(a[n : 2 * n]).max())
            + cover_max * (abs(a[2 * n]) + 1.0)
            + 1.0
        )
        self.since_check = 0
        self.rhs_scale = max(1.0, float(np.abs(self.rhs).max()))
        return max(float(np.abs(res_x).max()) / size_x, float(np.abs(res_a).max()) / size_a)

    def lexmin(self, rows: np.ndarray, denom: np.ndarray) -> int:
        """Row with the lexicographically smallest ``B^-1[i, :] / denom_i`` among ``rows``.

        Columns of B^-1 are visited in order, but only those that differ among the tied
        rows; each visited column removes at least one row.
        """
        ratios = self.binv_rows(rows) / denom[:, None]
        lex_tol = _LEX_RTOL * float(np.abs(ratios).max())
        alive = np.arange(rows.size)
        spread = ratios.max(axis=0) - ratios.min(axis=0)
        for j in np.flatnonzero(spread > lex_tol):
            values = ratios[alive, j]
            alive = alive[values <= values.min() + lex_tol]
            if alive.size == 1:
                break
        best = alive[np.argmax(denom[alive])]  # numerically equal rows: largest pivot
        return int(rows[best])

    def leaving_row(self, entering: int) -> int | None:
        """Lexicographic minimum-ratio test for ``entering``; None if its edge is unbounded.

        ``x_B = rhs + T[:, s] t``: rows with ``a_i = -T[i, s] > tol`` block the step
        ``t = min rhs_i / a_i``. Rows within the tie tolerance of the minimum are tied;
        the row of z0 wins a tie, else the lexicographic rule decides. z0 also leaves if
        the step takes it below ``_Z0_RTOL`` times its first value: the path is then at a
        solution up to rounding (polishing verifies it, and repairs the basis if not).
        """
        col = self.column(entering)
        col_min = float(col.min())
        rtol = _PIVOT_RTOL if self.pivot_rtol is None else self.pivot_rtol
        tol = max(rtol * max(-col_min, float(col.max())), _PIVOT_ATOL)
        if col_min >= -tol:
            return None
        cand = (col < -tol).nonzero()[0]
        a = col[cand]  # negative: these basic variables decrease
        b = self.rhs[cand]
        np.maximum(b, 0.0, out=b)
        ratios = b / a  # minus the step at which each one reaches zero
        k = int(ratios.argmax())
        step = -float(ratios[k])
        z0_row = int(self.row_of[2 * self.n])
        if z0_row >= 0 and col[z0_row] < -tol:
            z0_after = max(float(self.rhs[z0_row]), 0.0) + step * float(col[z0_row])
            if z0_after <= _Z0_RTOL * self.z0_start:
                return z0_row
        slack = a * step  # value of each basic variable after the step: b + step * a
        slack += b
        tied = self.tied(slack, b)
        if tied.size <= 1:
            return int(cand[k])
        return self.lexmin(cand[tied], -a[tied])

    def tied(self, slack: np.ndarray, size: np.ndarray) -> np.ndarray:
        """Indices of the basic variables that a step leaves at zero up to rounding.

        ``slack`` are their values after the step, ``size`` their values before (>= 0):
        tied means ``slack <= 2 _TIE_RTOL size + _TIE_ATOL max(1, max |rhs|)``.
        """
        limit = size * (2.0 * _TIE_RTOL)
        limit += _TIE_ATOL * self.rhs_scale
        return (slack <= limit).nonzero()[0]

    def first_row(self) -> int | None:
        """Row that z0 replaces first: the lexicographic most infeasible row.

        ``x_B = rhs + t z0`` with ``t = T[:, z0] > 0``: z0 rises to
        ``max_i -rhs_i / t_i``; the leaving row is the lexicographic minimum of
        ``[rhs_i, B^-1[i, :]] / t_i``, so every new row is lexicographically positive.
        """
        t = self.column(2 * self.n)
        usable = t > 0.0  # the cover is positive (cold) or all ones (warm) in this frame
        if np.any((self.rhs < 0) & ~usable):
            return None
        cand = np.flatnonzero(usable)
        rhs, tc = self.rhs[cand], t[cand]
        step = float(np.max(-rhs / tc))
        self.z0_start = step
        tied = cand[self.tied(rhs + step * tc, np.abs(rhs))]
        if tied.size == 1:
            return int(tied[0])
        return self.lexmin(tied, t[tied])


class _Tableau(_PathRules):
    """Dictionary ``x_B = rhs + T x_N`` of a Lemke basis, stored condensed.

    ``self.T`` is Fortran-ordered, ``n x (n + 2)``: columns ``0..n`` belong to the
    nonbasic variables ``self.nonbasic``, column ``n + 1`` is ``rhs = B^-1 q~``.
    """

    def __init__(
        self, prob: _ScaledLCP, basic: np.ndarray, nonbasic: np.ndarray, cover: np.ndarray
    ) -> None:
        n = prob.n
        self.prob = prob
        self.n = n
        self.cover = cover
        self.T = np.empty((n, n + 2), order="F")
        self.rhs = self.T[:, n + 1]
        self.set_basis(basic, nonbasic)
        self.since_refactor = 0
        self.since_check = 0
        self.rhs_scale = 1.0
        self.z0_start = 0.0  # value of z0 after the first pivot

    @classmethod
    def cold(cls, prob: _ScaledLCP, perturbation: float | None = None) -> _Tableau:
        """Start basis: all w basic, ``w~ = q~ + M~ z~ + d~ z0`` (never perturbed)."""
        n = prob.n
        idx = np.arange(n)
        tab = cls(prob, idx, np.append(idx + n, 2 * n), prob.ds)
        block = tab.T[:, :n]
        block[...] = prob.M
        if not prob.unscaled:
            block *= prob.row_scale[:, None]
            block *= prob.col_scale[None, :]
        tab.T[:, n] = prob.ds
        tab.T[:, n + 1] = prob.qs
        tab.rhs_scale = max(1.0, float(np.abs(prob.qs).max(initial=0.0)))
        return tab

    @classmethod
    def from_complementary(
        cls,
        prob: _ScaledLCP,
        active: np.ndarray,
        factor: _BasisFactor,
        perturbation: float | None = None,
    ) -> _Tableau:
        """Complementary basis with the cover ``d~ = B e``, so ``B^-1 d~ = e``."""
        n = prob.n
        basic = prob.complementary_codes(active)
        nonbasic = np.append(prob.complementary_codes(~active), 2 * n)
        cover = np.where(active, 0.0, 1.0) - prob.scaled_matmul(active.astype(float))
        tab = cls(prob, basic, nonbasic, cover)
        tab.refactor(factor)
        return tab

    def set_basis(self, basic: np.ndarray, nonbasic: np.ndarray) -> None:
        """Set the variable codes of the rows and columns, and their inverse maps."""
        n = self.n
        self.basic = np.array(basic, dtype=np.intp)
        self.nonbasic = np.array(nonbasic, dtype=np.intp)
        self.row_of = np.full(2 * n + 1, -1, dtype=np.intp)
        self.col_of = np.full(2 * n + 1, -1, dtype=np.intp)
        self.row_of[self.basic] = np.arange(n)
        self.col_of[self.nonbasic] = np.arange(n + 1)

    def refactor(self, factor: _BasisFactor | None = None) -> None:
        """Rebuild ``T = -B^-1 N`` and ``rhs = B^-1 q~`` from the data A (one LU of B).

        Rows and columns come back permuted (see :meth:`_BasisFactor.fill_tableau`);
        nothing depends on their order.
        """
        if factor is None:
            factor = _BasisFactor(self.prob, self.basic, self.cover)
        structural = self.nonbasic[self.nonbasic >= self.n]
        self.set_basis(*factor.fill_tableau(self.T, structural, self.cover))
        self.since_refactor = 0
        self.since_check = 0
        self.rhs_scale = max(1.0, float(np.abs(self.rhs).max()))

    def pivot(self, row: int, col: int) -> None:
        """Exchange basic ``x_row`` with nonbasic ``x_col``: one rank-1 update (dger).

        With pivot ``p = T[r, s]``: ``T <- T - T[:, s] T[r, :] / p``, then row r becomes
        ``-T[r, :] / p`` and column s becomes ``T[:, s] / p`` with ``T[r, s] = 1 / p``.
        """
        T = self.T
        pivot_col = T[:, col].copy()
        pivot_row = T[row, :].copy()
        p = pivot_col[row]
        blas.dger(-1.0 / p, pivot_col, pivot_row, a=T, overwrite_a=True)
        pivot_row *= -1.0 / p
        T[row, :] = pivot_row
        pivot_col *= 1.0 / p
        T[:, col] = pivot_col
        T[row, col] = 1.0 / p
        entering, leaving = self.nonbasic[col], self.basic[row]
        self.basic[row] = entering
        self.nonbasic[col] = leaving
        self.row_of[entering] = row
        self.row_of[leaving] = -1
        self.col_of[leaving] = col
        self.col_of[entering] = -1
        self.since_refactor += 1
        self.since_check += 1

    def binv_rows(self, rows: np.ndarray) -> np.ndarray:
        """Rows of ``B^-1``: column j is ``e_r`` if w_j is basic in row r, else ``-T[:, w_j]``."""
        n = self.n
        out = np.zeros((rows.size, n))
        w_cols = self.col_of[:n]
        nonbasic_w = np.flatnonzero(w_cols >= 0)
        out[:, nonbasic_w] = -self.T[np.ix_(rows, w_cols[nonbasic_w])]
        basic_codes = self.basic[rows]
        is_w = np.flatnonzero(basic_codes < n)
        out[is_w, basic_codes[is_w]] = 1.0
        return out

    @property
    def refactor_period(self) -> int:
        """Rebuild the tableau at least every ``max(n, 50)`` pivots."""
        return max(self.n, 50)

    def column(self, entering: int) -> np.ndarray:
        """Tableau column of a nonbasic variable (a view: ``T[:, col_of[entering]]``)."""
        return self.T[:, self.col_of[entering]]

    def exchange(self, row: int, entering: int) -> None:
        """Pivot ``entering`` into ``row`` (see :meth:`pivot`)."""
        self.pivot(row, self.col_of[entering])


# ---------------------------------------------------------------------------------------
# The sparse path: revised Lemke method
# ---------------------------------------------------------------------------------------


def _dense_rows(matrix) -> np.ndarray:
    """A sparse reduction (e.g. ``.max(axis=1)``) as a flat dense vector."""
    if scipy.sparse.issparse(matrix):
        matrix = matrix.toarray()
    return np.asarray(matrix, dtype=float).ravel()


class _SparseScaledLCP(_ScaledLCP):
    """An LCP with a scipy.sparse M; ``M~ = R M C`` is stored (CSC), as is ``|M|``."""

    @classmethod
    def build(cls, M: scipy.sparse.csc_array, q: np.ndarray, d: np.ndarray) -> _SparseScaledLCP:
        """Equilibrate the sparse M (see :func:`_ruiz_scaling`) and scale q and d."""
        abs_M = abs(M).tocsr()

        def abs_maxima(row: np.ndarray, col: np.ndarray, sweep: int) -> tuple:
            by_col = abs_M if sweep == 0 else abs_M @ scipy.sparse.diags_array(col)
            by_row = abs_M if sweep == 0 else scipy.sparse.diags_array(row) @ abs_M
            rmax = _dense_rows(by_col.max(axis=1))
            cmax = _dense_rows(by_row.max(axis=0))
            return rmax, cmax, _dense_rows(by_col.sum(axis=1))

        prob = cls(M, q, d, *_ruiz_scaling(q.size, abs_maxima))
        prob.abs_M = abs_M
        scaled = (
            scipy.sparse.diags_array(prob.row_scale) @ M @ scipy.sparse.diags_array(prob.col_scale)
        )
        prob.Ms = scipy.sparse.csc_array(scaled)
        prob.Ms.sort_indices()
        return prob

    @property
    def tableau_class(self) -> type:
        """The class that follows Lemke's path on this problem (revised method)."""
        return _RevisedTableau

    def factor(self, basic: np.ndarray, cover: np.ndarray) -> _SparseBasisFactor:
        """Sparse LU factors of the basis with variable codes ``basic``."""
        return _SparseBasisFactor(self, basic, cover)

    def original_matvec(self, z: np.ndarray) -> np.ndarray:
        """``M z`` with the original M."""
        return self.M @ z

    def abs_terms(self, z: np.ndarray) -> np.ndarray:
        """``|M| z`` for ``z >= 0``."""
        return self.abs_M @ z

    def weighted_column_max(self, weights: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """``max_k weights_k |M_kj|`` for the columns j in ``columns``."""
        weighted = scipy.sparse.diags_array(weights) @ self.abs_M
        return _dense_rows(weighted.max(axis=0))[columns]

    def scaled_matmul(self, x: np.ndarray) -> np.ndarray:
        """``M~ x`` for a vector or an n x m matrix x."""
        return self.Ms @ x

    def scaled_column(self, j: int) -> np.ndarray:
        """Column j of ``M~`` as a dense vector."""
        out = np.zeros(self.n)
        span = slice(self.Ms.indptr[j], self.Ms.indptr[j + 1])
        out[self.Ms.indices[span]] = self.Ms.data[span]
        return out

    def structural_columns(self, codes: np.ndarray, cover: np.ndarray) -> scipy.sparse.csc_array:
        """``A[:, codes]`` (CSC) for z and z0 codes, ``A = [I, -M~, -cover]``."""
        n = self.n
        is_z = codes < 2 * n
        columns = -self.Ms[:, codes[is_z] - n]
        if is_z.all():
            return scipy.sparse.csc_array(columns)
        z0_column = scipy.sparse.csc_array(-cover[:, None])
        stacked = scipy.sparse.hstack((columns, z0_column), format="csc")
        order = np.empty(codes.size, dtype=np.intp)  # column of each code in `stacked`
        order[is_z] = np.arange(is_z.sum())
        order[~is_z] = is_z.sum()
        return scipy.sparse.csc_array(stacked[:, order])


class _SparseBasisFactor:
    """Sparse LU factors (``splu``) of a basis ``B = A[:, basic]``.

    As in :class:`_BasisFactor`, only the structural block ``A[R, C]`` (basic z and z0
    columns C on the rows R not covered by a basic w) is factorized.
    """

    def __init__(self, prob: _SparseScaledLCP, basic: np.ndarray, cover: np.ndarray) -> None:
        n = prob.n
        is_w = basic < n
        self.n = n
        self.w_pos = np.flatnonzero(is_w)
        self.s_pos = np.flatnonzero(~is_w)
        self.w_rows = basic[self.w_pos]
        uncovered = np.ones(n, dtype=bool)
        uncovered[self.w_rows] = False
        self.r_rows = np.flatnonzero(uncovered)
        self.lu = None
        self.coupled = None
        if self.s_pos.size:
            columns = prob.structural_columns(basic[self.s_pos], cover)
            block = scipy.sparse.csc_array(columns[self.r_rows])
            try:
                self.lu = scipy.sparse.linalg.splu(block, permc_spec=_SPLU_ORDERING)
            except RuntimeError as exc:  # "Factor is exactly singular"
                raise _SingularBasis(f"basis matrix is exactly singular ({exc})") from exc
            pivots = np.abs(self.lu.U.diagonal())
            ratio = float(pivots.min()) / float(pivots.max())
            if not ratio > max(10, n) * np.finfo(float).eps:
                raise _SingularBasis(f"basis matrix is singular (pivot ratio {ratio:.1e})")
            self.coupling = scipy.sparse.csr_array(columns[self.w_rows])  # A[W, C]
            self.coupled = np.zeros(n, dtype=bool)  # positions of w rows that A[W, C] couples
            self.coupled[self.w_pos] = np.diff(self.coupling.indptr) > 0

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve ``B y = b`` (b a vector or n x m); rows of y follow the basis positions."""
        y = np.empty(b.shape)
        y[self.w_pos] = b[self.w_rows]
        if self.lu is not None:
            y_s = self.lu.solve(np.asfortranarray(b[self.r_rows]))
            y[self.s_pos] = y_s
            y[self.w_pos] -= self.coupling @ y_s
        return y

    def solve_transpose(self, v: np.ndarray) -> np.ndarray:
        """Solve ``B^T u = v`` (v indexed by basis positions, vector or n x m)."""
        u = np.empty(v.shape)
        u[self.w_rows] = v[self.w_pos]
        if self.lu is not None:
            rhs = v[self.s_pos] - self.coupling.T @ u[self.w_rows]
            u[self.r_rows] = self.lu.solve(np.asfortranarray(rhs), trans="T")
        return u


class _RevisedTableau(_PathRules):
    """A Lemke basis in the revised form: sparse LU of ``B_0`` and an eta file.

    After ``k`` pivots since the last factorization ``B = B_0 E_1 ... E_k``, where
    ``E_i`` is the identity with column ``r_i`` replaced by the entering column
    ``alpha_i = B_{i-1}^-1 A_s`` (the eta vector). Basis positions never move: the
    entering variable takes the position ``r_i`` of the leaving one.

    ``E_i^-1 y = y - c_i (alpha_i - e_{r_i})`` with ``c_i = y_{r_i} / alpha_i[r_i]``, so
    all k etas together are ``y = y_0 - (H - E)^T c`` with H the k x n array of the
    alphas, E the rows ``e_{r_i}`` and c the solution of the k x k lower triangular
    system ``L c = y_0[r]``, ``L[i, j] = alpha_j[r_i] - [r_i = r_j]`` (j < i),
    ``L[i, i] = alpha_i[r_i]``. FTRAN (``B^-1 b``) is one LU solve, one triangular
    solve and one product with H; BTRAN (``B^-T v``, rows of ``B^-1`` for ties) is
    ``B_0^-T (v - E^T d)`` with ``L^T d = (H - E) v``.
    """

    def __init__(
        self,
        prob: _SparseScaledLCP,
        basic: np.ndarray,
        cover: np.ndarray,
        factor: _SparseBasisFactor | None = None,
        perturbation: float | None = None,
    ) -> None:
        n = prob.n
        self.prob = prob
        self.n = n
        self.cover = cover
        self.perturbation = _PERTURBATION if perturbation is None else perturbation
        self.basic = np.array(basic, dtype=np.intp)
        self.row_of = np.full(2 * n + 1, -1, dtype=np.intp)
        self.row_of[self.basic] = np.arange(n)
        self.z0_start = 0.0
        self.perturbed = False
        self.q_path = prob.qs
        capacity = _SPARSE_REFACTOR_EVERY + 1
        self.etas = np.zeros((capacity, n))  # H: row i is alpha_i
        self.eta_rows = np.zeros(capacity, dtype=np.intp)  # r_i
        self.eta_lower = np.zeros((capacity, capacity))  # L
        self.refactor(factor)
        zeros = np.count_nonzero(np.abs(self.rhs) <= _TIE_ATOL * self.rhs_scale)
        if self.perturbation > 0 and zeros >= max(_DEGENERATE_MIN, _DEGENERATE_FRACTION * n):
            self.perturb()

    def perturb(self) -> None:
        """Follow the path of ``q~ + eps B_0 u`` instead of ``q~`` (degenerate start).

        ``u`` is a fixed pseudo-random vector in [0.5, 1], ``eps = perturbation``
        (``_PERTURBATION`` unless given) times ``max(1, max |B_0^-1 q~|)``, so every
        basic variable of the start basis ``B_0`` rises by ``eps u``: the numerical
        counterpart of the lexicographic perturbation, without its ties. The path then
        ends on a basis of the perturbed problem, which polishing solves and verifies
        with the original q.
        """
        n = self.n
        u = np.random.default_rng(_PERTURBATION_SEED).uniform(0.5, 1.0, n)
        eps = self.perturbation * self.rhs_scale
        shift = np.zeros(n)  # B_0 u: w columns are unit vectors, z columns -M~, z0 -cover
        is_w = self.basic < n
        shift[self.basic[is_w]] = u[is_w]
        is_z = (self.basic >= n) & (self.basic < 2 * n)
        z_part = np.zeros(n)
        z_part[self.basic[is_z] - n] = u[is_z]
        shift -= self.prob.scaled_matmul(z_part)
        shift -= self.cover * u[self.basic == 2 * n].sum()
        self.q_path = self.prob.qs + eps * shift
        self.rhs = self.rhs + eps * u
        self.rhs_scale = max(1.0, float(np.abs(self.rhs).max()))
        self.perturbed = True

    def path_q(self) -> np.ndarray:
        """``q~``, or ``q~ + eps B_0 u`` if the start was degenerate."""
        return self.q_path

    @classmethod
    def cold(cls, prob: _SparseScaledLCP, perturbation: float | None = None) -> _RevisedTableau:
        """Start basis: all w basic (B = I), cover ``d~``."""
        return cls(prob, np.arange(prob.n), prob.ds, perturbation=perturbation)

    @classmethod
    def from_complementary(
        cls,
        prob: _SparseScaledLCP,
        active: np.ndarray,
        factor: _SparseBasisFactor,
        perturbation: float | None = None,
    ) -> _RevisedTableau:
        """Complementary basis with the cover ``d~ = B e``, so ``B^-1 d~ = e``."""
        cover = np.where(active, 0.0, 1.0) - prob.scaled_matmul(active.astype(float))
        return cls(prob, prob.complementary_codes(active), cover, factor, perturbation)

    @property
    def refactor_period(self) -> int:
        """A fresh sparse LU every ``_SPARSE_REFACTOR_EVERY`` pivots."""
        return _SPARSE_REFACTOR_EVERY

    def refactor(self, factor: _SparseBasisFactor | None = None) -> None:
        """Factorize the current basis afresh, empty the eta file, ``rhs = B^-1 q~``."""
        if factor is None:
            factor = self.prob.factor(self.basic, self.cover)
        self.factor = factor
        self.k = 0  # etas in use
        self.rhs = factor.solve(self.q_path)
        self.since_refactor = 0
        self.since_check = 0
        self.rhs_scale = max(1.0, float(np.abs(self.rhs).max(initial=0.0)))
        self._cached = (-1, None)  # (entering code, its column) for the current basis

    def _eta_solve(self, rhs: np.ndarray, trans: bool) -> np.ndarray:
        """``L^-1 rhs`` (or ``L^-T rhs``) for the k etas in use."""
        lower = self.eta_lower[: self.k, : self.k]
        return scipy.linalg.solve_triangular(
            lower, rhs, lower=True, trans="T" if trans else "N", check_finite=False
        )

    def ftran(self, b: np.ndarray) -> np.ndarray:
        """``B^-1 b`` for a vector or an n x m array b."""
        y = self.factor.solve(b)
        if self.k:
            rows = self.eta_rows[: self.k]
            c = self._eta_solve(y[rows], trans=False)
            y -= _matmul(self.etas[: self.k].T, c)
            np.add.at(y, rows, c)
        return y

    def btran(self, v: np.ndarray) -> np.ndarray:
        """``B^-T v`` for an n x m array v indexed by basis positions (v is modified)."""
        if self.k:
            rows = self.eta_rows[: self.k]
            d = self._eta_solve(_matmul(self.etas[: self.k], v) - v[rows], trans=True)
            np.subtract.at(v, rows, d)
        return self.factor.solve_transpose(v)

    def column(self, entering: int) -> np.ndarray:
        """Dictionary column ``-B^-1 A_s`` (one FTRAN, cached until the basis changes)."""
        code, cached = self._cached
        if code == entering:
            return cached
        n = self.n
        if entering < n:
            a_s = np.zeros(n)
            a_s[entering] = 1.0
        elif entering < 2 * n:
            a_s = -self.prob.scaled_column(entering - n)
        else:
            a_s = -self.cover
        col = self.ftran(a_s)
        np.negative(col, out=col)
        self._cached = (entering, col)
        return col

    def exchange(self, row: int, entering: int) -> None:
        """Pivot: update ``rhs``, append the eta of the entering column ``alpha``."""
        alpha = -self.column(entering)
        pivot = float(alpha[row])
        step = self.rhs[row] / pivot
        self.rhs -= step * alpha
        self.rhs[row] = step
        k = self.k
        if k == self.etas.shape[0]:  # more pivots than the period: grow the eta file
            self.etas = np.vstack((self.etas, np.zeros_like(self.etas)))
            self.eta_rows = np.concatenate((self.eta_rows, np.zeros_like(self.eta_rows)))
            lower = np.zeros((2 * k, 2 * k))
            lower[:k, :k] = self.eta_lower
            self.eta_lower = lower
        self.etas[k] = alpha
        self.eta_rows[k] = row
        self.eta_lower[k, :k] = self.etas[:k, row] - (self.eta_rows[:k] == row)
        self.eta_lower[k, k] = pivot
        self.k = k + 1
        leaving = self.basic[row]
        self.basic[row] = entering
        self.row_of[entering] = row
        self.row_of[leaving] = -1
        self.since_refactor += 1
        self.since_check += 1
        self._cached = (-1, None)

    def binv_rows(self, rows: np.ndarray) -> np.ndarray:
        """Rows of ``B^-1``: ``B^-T e_i`` for all rows i at once (one multi-RHS BTRAN)."""
        v = np.zeros((self.n, rows.size))
        v[rows, np.arange(rows.size)] = 1.0
        return self.btran(v).T

    def lexmin(self, rows: np.ndarray, denom: np.ndarray) -> int:
        """The lexicographic rule of :meth:`_PathRules.lexmin`, on fewer rows of B^-1.

        A basic ``w_j`` whose row of ``B^-1`` is the unit row ``e_j`` (untouched by the
        etas and by the basic z: common in degenerate contact problems, where most
        rows are such) cannot be the lexicographic minimum unless its ``j`` is the
        largest among those rows: any other is removed at its own column ``j``, where
        it is positive and the unit row with the larger index is 0. So only that one
        and the other tied rows are read, by one multi-RHS BTRAN.
        """
        codes = self.basic[rows]
        unit = codes < self.n
        if self.factor.coupled is not None:
            unit &= ~self.factor.coupled[rows]
        if self.k:
            unit &= ~np.any(self.etas[: self.k, rows] != 0.0, axis=0)
            unit &= ~np.isin(rows, self.eta_rows[: self.k])
        if np.count_nonzero(unit) > 1:
            last = np.flatnonzero(unit)[np.argmax(codes[unit])]
            keep = ~unit
            keep[last] = True
            rows, denom = rows[keep], denom[keep]
            if rows.size == 1:
                return int(rows[0])
        return super().lexmin(rows, denom)


@dataclass
class _PathEnd:
    """How one run of complementary pivoting ended."""

    kind: LCPStatus
    pivots: int
    detail: str = ""
    ray_scaled: np.ndarray | None = field(default=None, repr=False)


def _follow_path(tab: _PathRules, budget: int) -> _PathEnd:
    """Lemke's complementary pivoting from the tableau's basis, with z0 entering first.

    Returns ``SOLVED`` when z0 leaves (the basis is complementary; the caller polishes
    and verifies it), ``SECONDARY_RAY``, ``MAX_PIVOTS`` or ``NUMERICAL_FAILURE``.
    """
    n = tab.n
    z0 = 2 * n
    if tab.rhs.min() >= 0.0:
        return _PathEnd(LCPStatus.SOLVED, 0)
    row = tab.first_row()
    if row is None:
        return _PathEnd(LCPStatus.NUMERICAL_FAILURE, 0, "artificial column cannot cover q")
    refactor_every = tab.refactor_period
    pivots = 0
    entering = z0
    try:
        while True:
            if pivots >= budget:
                return _PathEnd(LCPStatus.MAX_PIVOTS, pivots)
            leaving = int(tab.basic[row])
            tab.exchange(row, entering)
            pivots += 1
            if leaving == z0:
                return _PathEnd(LCPStatus.SOLVED, pivots)
            entering = leaving + n if leaving < n else leaving - n
            if tab.since_refactor >= refactor_every:
                tab.refactor()
            elif tab.since_check >= _CHECK_EVERY and tab.drift(entering) > _DRIFT_TOL:
                tab.refactor()
            row = tab.leaving_row(entering)
            if row is None and tab.since_refactor > 0:
                tab.refactor()  # never report a ray that rounding errors made
                row = tab.leaving_row(entering)
            if row is None:
                direction = tab.values(tab.column(entering))
                direction[entering] = 1.0
                return _PathEnd(LCPStatus.SECONDARY_RAY, pivots, ray_scaled=direction)
            if not np.isfinite(tab.rhs[row]):
                return _PathEnd(LCPStatus.NUMERICAL_FAILURE, pivots, "non-finite tableau")
    except _SingularBasis as exc:
        return _PathEnd(LCPStatus.NUMERICAL_FAILURE, pivots, f"refactorization failed: {exc}")


# ---------------------------------------------------------------------------------------
# Polishing and the solution in original variables
# ---------------------------------------------------------------------------------------


@dataclass
class _Point:
    """A candidate solution in original units and how well it solves the LCP."""

    z: np.ndarray
    w: np.ndarray
    error: float
    tol: float
    row_error: float = 0.0
    row_tol: float = DEFAULT_ROW_TOL

    @property
    def ok(self) -> bool:
        """The acceptance rule: ``error <= tol`` and ``row_error <= row_tol``."""
        return self.error <= self.tol and self.row_error <= self.row_tol

    def why_not(self) -> str:
        """Which test of :attr:`ok` fails, with its numbers ("" if none)."""
        if not self.error <= self.tol:
            return f"its error {self.error:.2e} exceeds tol {self.tol:.2e}"
        if not self.row_error <= self.row_tol:
            return (
                f"a row misses its own-scale tolerance: row error {self.row_error:.2e} > "
                f"{self.row_tol:.2e}"
            )
        return ""


def _norm(x: np.ndarray) -> float:
    """``||x||_2`` without overflow or underflow (scaled by ``max |x_i|``)."""
    big = float(np.abs(x).max(initial=0.0))
    if big == 0.0 or not np.isfinite(big):
        return big
    return big * float(np.linalg.norm(x / big))


def _row_error(prob: _ScaledLCP, z: np.ndarray, w: np.ndarray, terms: np.ndarray) -> float:
    """Largest violation of a row of the LCP, each row measured in its own scale.

    Row i has the scale ``s_i = max(|q_i|, (|M| z)_i, alpha / R_i)``: its largest term,
    but at least its unit in the equilibrated problem (where ``max |q~| = 1`` and every
    row of ``M~`` has entries up to 1): a q_i or z_j of rounding noise (a free gap of
    1e-20 next to gaps of 1e-5) is not measured against itself, while the rows of a
    badly row-scaled problem are each measured in their own unit ``alpha / R_i``.
    ``z_i`` has the share ``u_i = z_i max_k |M_ki| / s_k`` in [0, 1] of the rows it
    enters. The violation of row i is ``max(-w_i / s_i, min(u_i, |w_i| / s_i))``:
    infeasibility of ``w_i``, or a complementarity gap where neither ``z_i`` nor ``w_i``
    is negligible. Both are invariant under positive row and column scalings of the
    LCP. A row whose terms are all zero has ``w_i = 0`` exactly.
    """
    floor = prob.q_scale / prob.row_scale
    scale = np.maximum(np.maximum(np.abs(prob.q), terms), floor)
    positive = scale > 0.0
    inverse = np.zeros(prob.n)
    np.divide(1.0, scale, out=inverse, where=positive)
    w_rel = np.zeros(prob.n)
    np.divide(w, scale, out=w_rel, where=positive)
    w_rel[~positive & (w != 0.0)] = np.inf
    violation = float(np.max(-w_rel, initial=0.0))
    nz = np.flatnonzero(z)
    if nz.size:
        share = np.minimum(z[nz] * prob.weighted_column_max(inverse, nz), 1.0)
        violation = max(violation, float(np.max(np.minimum(share, np.abs(w_rel[nz])))))
    return violation


def _point(prob: _ScaledLCP, z: np.ndarray, tol: float | None) -> _Point:
    """Clip z to z >= 0, recompute ``w = M z + q`` from the original data, and judge it.

    The global error is ``||min(z, w)||_2 / max(1, ||q||_2)``; its default tolerance is
    ``DEFAULT_TOL * max(1, || |M| |z| ||_2 / max(1, ||q||_2))``: relative to the size of
    the terms of ``w = M z + q``, below which rounding makes the error unresolvable.
    Every row must besides pass its own-scale check (:func:`_row_error`) with the
    tolerance ``max(tol, DEFAULT_ROW_TOL)``: a global norm alone lets rows of a small
    scale be violated by most of their size when row scales span many decades.
    ``DEFAULT_ROW_TOL`` is looser than ``DEFAULT_TOL`` because the global error is
    absolute for ``||q|| < 1`` (the analysis' LCPs have ``||q|| ~ 1e-6``), while the
    row check is scale-invariant: there the perturbed paths of degenerate walls end on
    bases that are accurate to about 1e-10 in each row's own scale.
    """
    z = np.maximum(z, 0.0)
    w = prob.original_matvec(z) + prob.q
    q_norm = max(1.0, _norm(prob.q))
    error = _norm(np.minimum(z, w)) / q_norm
    terms = prob.abs_terms(z)
    if tol is None:
        tol = DEFAULT_TOL * max(1.0, _norm(terms) / q_norm)
        row_tol = DEFAULT_ROW_TOL
    else:
        row_tol = max(tol, DEFAULT_ROW_TOL)
    return _Point(z, w, error, tol, _row_error(prob, z, w, terms), row_tol)


def _badness(point: _Point) -> float:
    """How far a point is from acceptance: ``max(error / tol, row_error / row_tol)``."""
    return max(point.error / point.tol, point.row_error / point.row_tol)


def _polish(
    prob: _ScaledLCP,
    active: np.ndarray,
    tol: float | None,
    factor: _BasisFactor | _SparseBasisFactor | None = None,
) -> _Point:
    """Solve ``M_aa z_a = -q_a`` on the complementary basis, refine, recompute w.

    Iterative refinement in working precision (Skeel): ``-M~_aa dz~ = w~_a`` with the
    residual ``w = M z + q`` recomputed from the original data, at most
    ``_REFINE_STEPS`` times while it brings the point closer to acceptance
    (:func:`_badness`). ``factor`` (made if None) factors the complementary basis in
    pair order, whose structural block is ``-M~_aa``.

    Raises:
        _SingularBasis: if ``M_aa`` is singular to working precision.
    """
    if factor is None:
        factor = prob.factor(prob.complementary_codes(active), prob.ds)
    y = factor.solve(prob.qs)
    best = _point(prob, prob.z_original(np.where(active, y, 0.0)), tol)
    for _ in range(_REFINE_STEPS if active.any() else 0):
        if best.error == 0.0 and best.row_error == 0.0:
            break
        residual = np.zeros(prob.n)
        residual[active] = prob.w_scaled(best.w)[active]  # -M~_aa dz~ = w~_a
        dz = factor.solve(residual)
        refined = _point(prob, best.z + prob.z_original(np.where(active, dz, 0.0)), tol)
        if not _badness(refined) < _badness(best):
            break
        best = refined
    return best


def _path_point(prob: _ScaledLCP, tab: _PathRules, tol: float | None) -> tuple[_Point, float]:
    """The current basic solution (artificial z0 dropped) and z0 in original units."""
    x = tab.values(tab.rhs)
    z0 = float(x[2 * prob.n]) * prob.q_scale / prob.d_scale
    return _point(prob, prob.z_original(x[prob.n : 2 * prob.n]), tol), z0


def _active_set(prob: _ScaledLCP, tab: _PathRules) -> np.ndarray:
    return tab.row_of[prob.n : 2 * prob.n] >= 0


# ---------------------------------------------------------------------------------------
# The driver
# ---------------------------------------------------------------------------------------


class _ComplexInputError(TypeError, ValueError):
    """Complex M, q or d: a TypeError (and, as before for a complex sparse M, a ValueError)."""


def _refuse_complex(name: str, value: object) -> None:
    """Raise :class:`_ComplexInputError` for complex data (never drop its imaginary part)."""
    dtype = getattr(value, "dtype", None)
    if (dtype is not None and dtype.kind == "c") or (dtype is None and np.iscomplexobj(value)):
        raise _ComplexInputError(f"{name} must be a real array, got complex data")


_blas_controller: ThreadpoolController | None = None


def _one_blas_thread(n: int) -> contextlib.AbstractContextManager:
    """Limit every loaded BLAS (numpy's and scipy's OpenBLAS) to one thread, if ``n`` is big.

    The pivots are chains of small, dependent BLAS-2 calls (dger, dgemv): OpenBLAS'
    threads cost more to wake and synchronize than they save, and under load from other
    processes they were 2 to 25 times slower than one thread (n = 500 dense: 1.09 s
    against 0.041 s on 2 busy cores). ``threadpoolctl`` limits them for the whole solve
    and restores the caller's setting after it. The controller that finds the libraries
    is made once (about 0.3 ms), so entering the limit costs about 10 us; below
    ``_ONE_BLAS_THREAD_MIN_N`` nothing is done (BLAS does not thread such small calls).
    From ``_THREADED_BLAS_MIN_N`` on, the caller's threads are kept unless the machine is
    busy (:func:`_machine_busy`): on idle cores they are faster there (the module
    docstring has the numbers). The limit is process-wide
    while it lasts: BLAS calls of other Python threads during a solve also run on one
    thread.
    """
    global _blas_controller
    if n < _ONE_BLAS_THREAD_MIN_N or (n >= _THREADED_BLAS_MIN_N and not _machine_busy()):
        return contextlib.nullcontext()
    if _blas_controller is None:
        _blas_controller = ThreadpoolController()
    return _blas_controller.limit(limits=1, user_api="blas")


def _machine_busy() -> bool:
    """True if other processes keep the cores busy now.

    On Linux from the number of runnable tasks now (``/proc/loadavg``, this process
    included): busy when it reaches the number of cores. The load averages would lag
    (a minute after heavy work they still read busy); elsewhere the 1-minute average
    above the number of cores less a half is used.
    """
    cores = os.cpu_count() or 1
    try:
        with open("/proc/loadavg") as status:
            running = int(status.read().split()[3].split("/")[0])
        return running >= cores
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.getloadavg()[0] > cores - 0.5
    except (AttributeError, OSError):  # not available on this platform
        return True


def _as_finite(name: str, value: object, ndim: int) -> np.ndarray:
    _refuse_complex(name, value)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real array: {exc}") from exc
    if array.ndim != ndim:
        kind = "a square matrix" if ndim == 2 else "a vector"
        raise ValueError(f"{name} must be {kind} ({ndim}-D), got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or inf")
    return array


def _check_sparse_matrix(M: object) -> scipy.sparse.csc_array:
    """The checks of :func:`_as_finite` for a scipy.sparse M; returns it as float CSC."""
    if M.ndim != 2:
        raise ValueError(f"M must be a square matrix (2-D), got shape {M.shape}")
    _refuse_complex("M", M)
    if M.dtype.kind not in "biuf":
        raise ValueError(f"M must be a real array: its dtype is {M.dtype}")
    M = scipy.sparse.csc_array(M, dtype=float)
    M.sum_duplicates()
    if not np.isfinite(M.data).all():
        raise ValueError("M contains NaN or inf")
    return M


def _check_inputs(
    M: object, q: object, d: object, basis: LCPBasis | None, tol: float | None
) -> tuple[np.ndarray | scipy.sparse.csc_array, np.ndarray, np.ndarray | None]:
    if scipy.sparse.issparse(M):
        M = _check_sparse_matrix(M)
    else:
        M = _as_finite("M", M, 2)
    if M.shape[0] != M.shape[1]:
        raise ValueError(f"M must be square, got shape {M.shape}")
    if not scipy.sparse.issparse(M) and not (M.flags.c_contiguous or M.flags.f_contiguous):
        M = np.ascontiguousarray(M)
    n = M.shape[0]
    q = _as_finite("q", q, 1)
    if q.shape != (n,):
        raise ValueError(f"shape mismatch: M is {M.shape} but q has shape {q.shape}")
    if d is not None:
        d = _as_finite("d", d, 1)
        if d.shape != (n,):
            raise ValueError(f"shape mismatch: M is {M.shape} but d has shape {d.shape}")
        if not np.all(d > 0):
            raise ValueError("covering vector d must be positive (d > 0 entrywise)")
    if basis is not None:
        if not isinstance(basis, LCPBasis):
            raise TypeError(f"basis must be an LCPBasis or None, got {type(basis).__name__}")
        if basis.n != n:
            raise ValueError(f"basis is for an LCP of size {basis.n}, but M is {M.shape}")
    if tol is not None and not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be positive and finite, got {tol!r}")
    return M, q, d


def _result(
    point: _Point,
    status: LCPStatus,
    active: np.ndarray,
    pivots: int,
    start: str,
    cap: int,
    **extra: object,
) -> LCPResult:
    if status is LCPStatus.SOLVED and not point.ok:
        status = LCPStatus.NUMERICAL_FAILURE
        extra["detail"] = (
            f"complementary basis found, but {point.why_not()} (ill-conditioned basis)"
        )
    return LCPResult(
        z=point.z,
        w=point.w,
        status=status,
        pivots=pivots,
        error=point.error,
        tol=point.tol,
        row_error=point.row_error,
        row_tol=point.row_tol,
        basis=LCPBasis(active),
        start=start,
        max_pivots=cap,
        **extra,
    )


def _solution_on(
    prob: _ScaledLCP, active: np.ndarray, tol: float | None
) -> tuple[_Point | None, str]:
    """Polished point of the complementary basis ``active`` and why it is not a solution.

    Returns ``(point, "")`` if it solves the LCP to ``tol``; else the point (None if the
    basis is singular) and the reason.
    """
    try:
        point = _polish(prob, active, tol)
    except _SingularBasis as exc:
        return None, f"final complementary basis is singular: {exc}"
    if point.ok:
        return point, ""
    return point, f"on the complementary basis: {point.why_not()}"


def _solution_at_end(
    prob: _ScaledLCP, tab: _PathRules, tol: float | None
) -> tuple[_Point | None, np.ndarray, str]:
    """Polished point of the complementary basis where a path ended, if it is a solution.

    If the path ended with z0 still basic (a ray or the cap, z0 possibly ~0 there), one
    pair has neither member basic; both completions are tried. Returns the point (None
    if singular), the active set and, if it is no solution, why.
    """
    n = prob.n
    active = _active_set(prob, tab)
    options = [active]
    missing = np.flatnonzero((tab.row_of[:n] < 0) & (tab.row_of[n : 2 * n] < 0))
    if missing.size:
        with_z = active.copy()
        with_z[missing] = True
        options = [with_z, active]
    for option in options:
        point, why_not = _solution_on(prob, option, tol)
        if not why_not:
            break
    return point, option, why_not


def _from_complementary(
    prob: _ScaledLCP,
    active: np.ndarray,
    tol: float | None,
    budget: int,
    perturbation: float | None = None,
    pivot_rtol: float | None = None,
) -> tuple[_Point | None, np.ndarray, int, str]:
    """Try a complementary basis directly, then pivot from it with cover ``B e``.

    ``perturbation`` is the shift of a degenerate start (sparse path; default
    ``_PERTURBATION``), ``pivot_rtol`` the pivot tolerance of that path (default
    ``_PIVOT_RTOL``).

    Returns the verified point (or None), the final active set, the pivots spent and a
    note on what happened.
    """
    try:
        factor = prob.factor(prob.complementary_codes(active), prob.ds)
    except _SingularBasis as exc:
        return None, active, 0, f"given basis unusable: {exc}"
    point = _polish(prob, active, tol, factor)
    if point.ok:
        return point, active, 0, "direct"
    tab = prob.tableau_class.from_complementary(prob, active, factor, perturbation)
    tab.pivot_rtol = pivot_rtol
    end = _follow_path(tab, budget)
    point, active, why_not = _solution_at_end(prob, tab, tol)
    if not why_not:
        return point, active, end.pivots, "pivoted"
    if end.kind is LCPStatus.SOLVED:
        return None, active, end.pivots, why_not
    return None, active, end.pivots, f"pivoting from it ended in {end.kind.value}"


def _repair(
    prob: _ScaledLCP,
    point: _Point | None,
    active: np.ndarray,
    why_not: str,
    tol: float | None,
    budget: int,
) -> tuple[_Point | None, np.ndarray, str, int]:
    """Pivot from a complementary basis that misses the tolerance, as from a warm start.

    Tie tolerances, or the shift of a perturbed path (its basis solves the shifted q,
    and may miss the tolerance on q by about the shift), may leave the final basis
    slightly infeasible. The repair pivots from it with a shift far below the one that
    made the basis (``_FINE_PERTURBATION``) and with the pivot tolerance
    ``_REPAIR_PIVOT_RTOL``: entries of the entering columns far below ``_PIVOT_RTOL``
    may be what decides the end of the path (e.g. a duplicated row made distinct by a
    regularization 1e-9 I), and the repair starts from a fresh factorization, so it may
    pivot on them. At most ``max(50, n)`` pivots.

    Returns the (point, active set, reason) of the repaired basis if it is a solution,
    else those given, and the pivots spent.
    """
    repaired, repaired_active, used, _ = _from_complementary(
        prob,
        active,
        tol,
        min(budget, max(50, prob.n)),
        _FINE_PERTURBATION,
        _REPAIR_PIVOT_RTOL,
    )
    if repaired is not None:
        return repaired, repaired_active, "", used
    return point, active, why_not, used


def lemke(
    M: np.ndarray,
    q: np.ndarray,
    *,
    d: np.ndarray | None = None,
    basis: LCPBasis | None = None,
    tol: float | None = None,
    max_pivots: int | None = None,
) -> LCPResult:
    """Solve the LCP ``w = M z + q, z >= 0, w >= 0, z^T w = 0`` by Lemke's method.

    This is METHOD.md eq. (18), solved as in §7; see the module docstring for the
    algorithm (scaling, covering vector, condensed tableau with BLAS rank-1 pivots,
    lexicographic ratio test preferring z0, refactorization, polishing, global and
    per-row acceptance, repair, warm start) and for the sparse path (revised method
    with sparse LU and eta updates).

    Args:
        M: n x n matrix (need not be symmetric): a dense array, or any ``scipy.sparse``
            matrix or array, which is solved without forming a dense n x n array when
            ``n >= SPARSE_CROSSOVER``.
        q: Vector of length n.
        d: Covering vector of the artificial variable z0, ``w = M z + q + d z0``;
            positive. Default: all ones, or the row scales ``R^-1 e`` of the Ruiz
            equilibration when they span more than a factor 1024 (each row covered in
            its own scale).
        basis: A :class:`LCPBasis` from an earlier :class:`LCPResult` (or built from an
            active set) to warm-start from. Any basis of the right size is safe: a stale
            or unrelated one only costs time, never correctness.
        tol: Accepted error ``||min(z, w)||_2 / max(1, ||q||_2)``. Default:
            ``DEFAULT_TOL * max(1, || |M| |z| ||_2 / max(1, ||q||_2))``, i.e. 1e-12
            relative to the size of the terms in ``M z + q``. Every row must besides
            be solved to ``max(tol, DEFAULT_ROW_TOL)`` (default ``DEFAULT_ROW_TOL`` =
            1e-9) in its own scale ``s_i = max(|q_i|, (|M| z)_i, alpha / R_i)``; see
            :attr:`LCPResult.row_error`.
        max_pivots: Pivot cap over all phases; default :func:`default_max_pivots`
            (``max(10_000, 50 n)``).

    Returns:
        An :class:`LCPResult`. Its status is ``SOLVED`` only if ``error <= tol`` and
        ``row_error <= row_tol``.

    Raises:
        ValueError: non-square M, shape mismatch, NaN or inf in the data, a d that is
            not positive, a basis of the wrong size, or a non-positive tol/max_pivots.
        TypeError: a basis that is not an :class:`LCPBasis`, or complex M, q or d
            (the error is also a ValueError, as a complex sparse M raised before).

    For ``n >= 64`` the solve runs with every BLAS limited to one thread
    (threadpoolctl; restored afterwards).
    """
    M, q, d = _check_inputs(M, q, d, basis, tol)
    n = q.size
    cap = default_max_pivots(n) if max_pivots is None else int(max_pivots)
    if cap < 0:
        raise ValueError(f"max_pivots must be >= 0, got {max_pivots!r}")
    if n == 0:
        empty = np.zeros(0)
        row_tol = DEFAULT_ROW_TOL if tol is None else max(tol, DEFAULT_ROW_TOL)
        tol = DEFAULT_TOL if tol is None else tol
        point = _Point(empty, empty, 0.0, tol, 0.0, row_tol)
        return _result(point, LCPStatus.SOLVED, empty.astype(bool), 0, "cold", cap)
    with _one_blas_thread(n):
        return _solve(M, q, d, basis, tol, cap)


def _solve(
    M: np.ndarray | scipy.sparse.csc_array,
    q: np.ndarray,
    d: np.ndarray | None,
    basis: LCPBasis | None,
    tol: float | None,
    cap: int,
) -> LCPResult:
    """The body of :func:`lemke` for checked, non-empty data."""
    n = q.size
    if scipy.sparse.issparse(M):
        if n < SPARSE_CROSSOVER:
            prob = _ScaledLCP.build(M.toarray(), q, d)
        else:
            prob = _SparseScaledLCP.build(M, q, d)
    else:
        prob = _ScaledLCP.build(M, q, d)

    pivots = 0
    start = "cold"
    if basis is not None:
        warm_budget = min(cap, max(50, int(_WARM_PIVOTS_PER_N * n)))
        point, active, used, note = _from_complementary(prob, basis.active, tol, warm_budget)
        pivots += used
        if point is not None:
            return _result(point, LCPStatus.SOLVED, active, pivots, f"warm: {note}", cap)
        start = f"warm: fell back to cold ({note})"

    tab = prob.tableau_class.cold(prob)
    end = _follow_path(tab, cap - pivots)
    pivots += end.pivots
    # Polish the final basis. After a ray or the cap this only helps if z0 is ~0 there;
    # it is verified like any other candidate, so it is safe to try.
    point, active, why_not = _solution_at_end(prob, tab, tol)
    if why_not and end.kind is LCPStatus.SOLVED and cap > pivots:
        point, active, why_not, used = _repair(prob, point, active, why_not, tol, cap - pivots)
        pivots += used
    if why_not and getattr(tab, "perturbed", False) and pivots < cap:
        # A ray, a breakdown or an unrepairable end of the perturbed path may belong to
        # the perturbed problem only: confirm it on the path of a much smaller shift.
        tab = prob.tableau_class.cold(prob, _FINE_PERTURBATION)
        end = _follow_path(tab, cap - pivots)
        pivots += end.pivots
        point, active, why_not = _solution_at_end(prob, tab, tol)
        if why_not and end.kind is LCPStatus.SOLVED and cap > pivots:
            point, active, why_not, used = _repair(prob, point, active, why_not, tol, cap - pivots)
            pivots += used
    if not why_not:
        return _result(point, LCPStatus.SOLVED, active, pivots, start, cap)
    if end.kind is LCPStatus.SOLVED:
        if point is None:
            point, _ = _path_point(prob, tab, tol)
        return _result(
            point, LCPStatus.NUMERICAL_FAILURE, active, pivots, start, cap, detail=why_not
        )

    point, z0 = _path_point(prob, tab, tol)
    ray = None
    if end.ray_scaled is not None:
        ray = prob.z_original(end.ray_scaled[n : 2 * n])
        ray /= max(float(np.abs(ray).max()), np.finfo(float).tiny)
    return _result(
        point, end.kind, active, pivots, start, cap,
        z0=z0, ray=ray, detail=end.detail,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------
# Siconos test files
# ---------------------------------------------------------------------------------------


def read_siconos(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read an LCP from a Siconos Numerics test file (``numerics/src/LCP/test/data``).

    Format (text, whitespace-separated): ``n``; storage type (0 = dense); rows; columns;
    rows and columns again; the ``n * n`` entries of M **column by column**; the ``n``
    entries of q. Anything after q (a comment naming the source) is ignored.

    Args:
        path: The ``.dat`` file.

    Returns:
        ``(M, q)`` as float arrays of shapes (n, n) and (n,).

    Raises:
        ValueError: if the header is not that of a dense square problem or numbers are
            missing.
    """
    with open(path, encoding="utf-8") as handle:
        tokens = handle.read().split()
    try:
        header = [int(tok) for tok in tokens[:6]]
    except ValueError as exc:
        raise ValueError(f"{path}: bad Siconos header: {exc}") from exc
    if len(header) < 6:
        raise ValueError(f"{path}: Siconos header needs 6 integers")
    n, storage, rows, cols, rows2, cols2 = header
    if storage != 0:
        raise ValueError(f"{path}: only dense storage (type 0) is supported, got {storage}")
    if not (n == rows == cols == rows2 == cols2) or n < 0:
        raise ValueError(f"{path}: inconsistent sizes in header {header}")
    numbers = tokens[6 : 6 + n * n + n]
    if len(numbers) < n * n + n:
        raise ValueError(f"{path}: expected {n * n + n} numbers after the header")
    values = np.array([float(tok) for tok in numbers])
    M = values[: n * n].reshape((n, n), order="F")
    return np.ascontiguousarray(M), values[n * n :].copy()
