"""The sparse path: the revised Lemke method for a ``scipy.sparse`` M.

No dense n x n array is formed.

* **When.** ``n < SPARSE_CROSSOVER`` (500, measured: below it the dense tableau is as
  fast) densifies M and takes the dense path; larger sparse M takes the *revised*
  Lemke method of this module. A dense ``np.ndarray`` M always takes the dense path.
* **Same scaled problem and rules.** The Ruiz scaling (on ``|M|`` in sparse form, with
  ``M~`` stored in CSC), the pivot and tie tolerances, the z0 rules, the lexicographic
  rule, drift checks, polishing, repair and warm start are shared with the dense path;
  only the representation of the basis differs (:class:`_RevisedTableau`).
* **Basis.** ``B`` (columns of ``[I, -M~, -d~]``) is factorized with ``splu`` through
  its block of basic z (and z0) columns on the rows of nonbasic w, as in the dense
  :class:`~dda_fenicsx.lcp.dense._BasisFactor`. Between factorizations the pivots are
  kept as eta vectors in product form; all of them together are applied as one k x n
  product and one k x k triangular solve. Refactorization every
  ``_SPARSE_REFACTOR_EVERY`` (32, measured: the eta product grows with k and 32 was
  fastest on the wall LCPs) pivots and when the basic solution drifts from the data.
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
  shift times its condition number, so the repair, and a retry after a ray or breakdown
  of a perturbed path, follow the path of a shift 1000 times smaller
  (``_FINE_PERTURBATION``); where those repairs end without a solution, repairs on q
  itself follow, with the lexicographic rule alone (:func:`~dda_fenicsx.lcp.path._repair`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from dda_fenicsx.lcp.blas import _matmul
from dda_fenicsx.lcp.rules import _TIE_ATOL, _basis_partition, _PathRules
from dda_fenicsx.lcp.scaling import _ruiz_scaling, _ScaledLCP
from dda_fenicsx.lcp.types import _SingularBasis

if TYPE_CHECKING:
    from dda_fenicsx.lcp.rules import _TableauClass

_SPARSE_REFACTOR_EVERY = 32  # revised method: pivots (eta factors) between two sparse LUs
_SPLU_ORDERING = "COLAMD"  # column ordering of scipy's splu for the basis factors
_PERTURBATION = 1e-7  # revised method: relative shift of a degenerate start (0: never)
_FINE_PERTURBATION = 1e-10  # ... of the repair, and of a retry after a perturbed path's ray
_PERTURBATION_SEED = 20_240_613  # of the fixed pseudo-random direction u of the shift
_DEGENERATE_FRACTION = 0.1  # a start is degenerate when this fraction of n basic values
_DEGENERATE_MIN = 32  # ... and at least this many, are zero


def _segment_reduce(
    ufunc: np.ufunc, values: npt.NDArray[np.float64], indptr: npt.NDArray[np.integer]
) -> npt.NDArray[np.float64]:
    """``ufunc`` over each segment ``values[indptr[i]:indptr[i + 1]]`` (0 for an empty one)."""
    out = np.zeros(indptr.size - 1)
    nonempty = np.flatnonzero(np.diff(indptr) > 0)
    if nonempty.size:
        out[nonempty] = ufunc.reduceat(values, indptr[nonempty])
    return out


def _abs_maxima(
    abs_csr: scipy.sparse.csr_array, abs_csc: scipy.sparse.csc_array
) -> Callable[[npt.NDArray[np.float64], npt.NDArray[np.float64], int], tuple]:
    """The ``abs_maxima`` of :func:`~dda_fenicsx.lcp.scaling._ruiz_scaling` for a sparse ``|M|``.

    Row maxima and sums of ``|M| C`` over the rows of ``|M|`` in CSR, column maxima of
    ``R |M|`` over its columns in CSC: one pass over the entries each, no product of
    sparse matrices. The scalings are powers of two, so the maxima are exact.
    """

    def abs_maxima(row: npt.NDArray[np.float64], col: npt.NDArray[np.float64], sweep: int) -> tuple:
        by_col = abs_csr.data if sweep == 0 else abs_csr.data * col[abs_csr.indices]
        by_row = abs_csc.data if sweep == 0 else abs_csc.data * row[abs_csc.indices]
        rmax = _segment_reduce(np.maximum, by_col, abs_csr.indptr)
        cmax = _segment_reduce(np.maximum, by_row, abs_csc.indptr)
        return rmax, cmax, _segment_reduce(np.add, by_col, abs_csr.indptr)

    return abs_maxima


def _column_codes(matrix: scipy.sparse.csc_array) -> npt.NDArray[np.intp]:
    """The column of every stored entry of a CSC matrix."""
    return np.repeat(np.arange(matrix.shape[1]), np.diff(matrix.indptr))


def _scaled_copy(
    M: scipy.sparse.csc_array, row: npt.NDArray[np.float64], col: npt.NDArray[np.float64]
) -> scipy.sparse.csc_array:
    """``R M C`` (CSC, sorted indices) by scaling the stored entries of M."""
    data = M.data * row[M.indices]
    data *= col[_column_codes(M)]
    scaled = scipy.sparse.csc_array((data, M.indices.copy(), M.indptr.copy()), shape=M.shape)
    scaled.eliminate_zeros()
    scaled.sort_indices()
    return scaled


def _weighted_column_max(
    abs_csc: scipy.sparse.csc_array,
    weights: npt.NDArray[np.float64],
    columns: npt.NDArray[np.intp],
) -> npt.NDArray[np.float64]:
    """``max_k weights_k |M_kj|`` for the columns j in ``columns``, from ``|M|`` in CSC."""
    block = abs_csc[:, columns]
    return _segment_reduce(np.maximum, block.data * weights[block.indices], block.indptr)


class _SparseScaledLCP(_ScaledLCP):
    """An LCP with a scipy.sparse M; ``M~ = R M C`` is stored (CSC), as is ``|M|``."""

    abs_M: scipy.sparse.csr_array
    """``|M|`` (CSR), set by :meth:`build`."""
    abs_csc: scipy.sparse.csc_array
    """``|M|`` (CSC), set by :meth:`build`."""
    Ms: scipy.sparse.csc_array
    """``M~ = R M C`` (CSC, sorted indices), set by :meth:`build`."""
    refactor_every: int = _SPARSE_REFACTOR_EVERY
    """Pivots (eta factors) between two sparse LUs of the basis."""

    @classmethod
    def build(
        cls,
        M: scipy.sparse.csc_array,
        q: npt.NDArray[np.float64],
        d: npt.NDArray[np.float64] | None,
    ) -> _SparseScaledLCP:
        """Equilibrate the sparse M (:func:`~dda_fenicsx.lcp.scaling._ruiz_scaling`), scale q, d."""
        abs_csc = abs(M)
        abs_M = abs_csc.tocsr()
        prob = cls(M, q, d, *_ruiz_scaling(q.size, _abs_maxima(abs_M, abs_csc)))
        prob.abs_M = abs_M
        prob.abs_csc = abs_csc
        prob.Ms = _scaled_copy(M, prob.row_scale, prob.col_scale)
        return prob

    @property
    def tableau_class(self) -> _TableauClass:
        """The class that follows Lemke's path on this problem (revised method)."""
        return _RevisedTableau

    def factor(
        self, basic: npt.NDArray[np.intp], cover: npt.NDArray[np.float64]
    ) -> _SparseBasisFactor:
        """Sparse LU factors of the basis with variable codes ``basic``."""
        return _SparseBasisFactor(self, basic, cover)

    def original_matvec(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M z`` with the original M."""
        return self.M @ z

    def abs_terms(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``|M| z`` for ``z >= 0``."""
        return self.abs_M @ z

    def weighted_column_max(
        self, weights: npt.NDArray[np.float64], columns: npt.NDArray[np.intp]
    ) -> npt.NDArray[np.float64]:
        """``max_k weights_k |M_kj|`` for the columns j in ``columns``."""
        return _weighted_column_max(self.abs_csc, weights, columns)

    def scaled_matmul(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M~ x`` for a vector or an n x m matrix x."""
        return self.Ms @ x

    def scaled_column(self, j: int) -> npt.NDArray[np.float64]:
        """Column j of ``M~`` as a dense vector."""
        out = np.zeros(self.n)
        span = slice(self.Ms.indptr[j], self.Ms.indptr[j + 1])
        out[self.Ms.indices[span]] = self.Ms.data[span]
        return out

    def structural_columns(
        self, codes: npt.NDArray[np.intp], cover: npt.NDArray[np.float64]
    ) -> scipy.sparse.csc_array:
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


def _checked_splu(
    matrix: scipy.sparse.csc_array, n: int, symmetric: bool = False
) -> scipy.sparse.linalg.SuperLU:
    """``splu`` of a basis block; ``_SingularBasis`` if it is singular to working precision.

    Singular means an exactly zero pivot, or pivots spanning more than
    ``1 / (max(10, n) eps)`` (n the size of the LCP, or of the factorized system).
    ``symmetric=True`` is for matrices of nearly symmetric structure with a strong
    diagonal (the augmented basis of a mixed LCP, whose first block is a stiffness):
    SuperLU's symmetric mode (the ordering of A + A^T, diagonal pivots unless one is
    below 0.1 of its column's largest entry) gives there about a third of the fill of
    COLAMD's, and solves 2-3 times faster.
    """
    try:
        if symmetric:
            lu = scipy.sparse.linalg.splu(
                matrix,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.1,
                options={"SymmetricMode": True},
            )
        else:
            lu = scipy.sparse.linalg.splu(matrix, permc_spec=_SPLU_ORDERING)
    except RuntimeError as exc:  # "Factor is exactly singular"
        raise _SingularBasis(f"basis matrix is exactly singular ({exc})") from exc
    pivots = np.abs(lu.U.diagonal())
    ratio = float(pivots.min()) / float(pivots.max())
    if not ratio > max(10, n) * np.finfo(float).eps:
        raise _SingularBasis(f"basis matrix is singular (pivot ratio {ratio:.1e})")
    return lu


class _SparseBasisFactor:
    """Sparse LU factors (``splu``) of a basis ``B = A[:, basic]``.

    As in :class:`~dda_fenicsx.lcp.dense._BasisFactor`, only the structural block
    ``A[R, C]`` (basic z and z0 columns C on the rows R not covered by a basic w) is
    factorized.
    """

    def __init__(
        self, prob: _SparseScaledLCP, basic: npt.NDArray[np.intp], cover: npt.NDArray[np.float64]
    ) -> None:
        n = prob.n
        self.n = n
        self.w_pos, self.s_pos, self.w_rows, self.r_rows = _basis_partition(basic, n)
        self.lu = None
        self.coupled = None
        if self.s_pos.size:
            columns = prob.structural_columns(basic[self.s_pos], cover)
            self.lu = _checked_splu(scipy.sparse.csc_array(columns[self.r_rows]), n)
            self.coupling = scipy.sparse.csr_array(columns[self.w_rows])  # A[W, C]
            self.coupled = np.zeros(n, dtype=bool)  # positions of w rows that A[W, C] couples
            self.coupled[self.w_pos] = np.diff(self.coupling.indptr) > 0

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Solve ``B y = b`` (b a vector or n x m); rows of y follow the basis positions."""
        y = np.empty(b.shape)
        y[self.w_pos] = b[self.w_rows]
        if self.lu is not None:
            y_s = self.lu.solve(np.asfortranarray(b[self.r_rows]))
            y[self.s_pos] = y_s
            y[self.w_pos] -= self.coupling @ y_s
        return y

    def solve_transpose(self, v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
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

    prob: _SparseScaledLCP

    def __init__(
        self,
        prob: _SparseScaledLCP,
        basic: npt.NDArray[np.intp],
        cover: npt.NDArray[np.float64],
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
        capacity = prob.refactor_every + 1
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

    def path_q(self) -> npt.NDArray[np.float64]:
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
        active: npt.NDArray[np.bool_],
        factor: _SparseBasisFactor,
        perturbation: float | None = None,
    ) -> _RevisedTableau:
        """Complementary basis with the cover ``d~ = B e``, so ``B^-1 d~ = e``."""
        cover = np.where(active, 0.0, 1.0) - prob.scaled_matmul(active.astype(float))
        return cls(prob, prob.complementary_codes(active), cover, factor, perturbation)

    @property
    def refactor_period(self) -> int:
        """A fresh sparse LU every ``prob.refactor_every`` pivots (``_SPARSE_REFACTOR_EVERY``)."""
        return self.prob.refactor_every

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
        # (entering code, its column) for the current basis
        self._cached: tuple[int, npt.NDArray[np.float64] | None] = (-1, None)

    def _eta_solve(self, rhs: npt.NDArray[np.float64], trans: bool) -> npt.NDArray[np.float64]:
        """``L^-1 rhs`` (or ``L^-T rhs``) for the k etas in use."""
        lower = self.eta_lower[: self.k, : self.k]
        return scipy.linalg.solve_triangular(
            lower, rhs, lower=True, trans="T" if trans else "N", check_finite=False
        )

    def ftran(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``B^-1 b`` for a vector or an n x m array b."""
        return self._through_etas(self.factor.solve(b))

    def _through_etas(self, y: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``E_k^-1 ... E_1^-1 y`` for ``y = B_0^-1 b`` (the eta file of the pivots since)."""
        if self.k:
            rows = self.eta_rows[: self.k]
            c = self._eta_solve(y[rows], trans=False)
            y -= _matmul(self.etas[: self.k].T, c)
            np.add.at(y, rows, c)
        return y

    def btran(self, v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``B^-T v`` for an n x m array v indexed by basis positions (v is modified)."""
        if self.k:
            rows = self.eta_rows[: self.k]
            d = self._eta_solve(_matmul(self.etas[: self.k], v) - v[rows], trans=True)
            np.subtract.at(v, rows, d)
        return self.factor.solve_transpose(v)

    def column(self, entering: int) -> npt.NDArray[np.float64]:
        """Dictionary column ``-B^-1 A_s`` (one FTRAN, cached until the basis changes)."""
        code, cached = self._cached
        if code == entering and cached is not None:
            return cached
        n = self.n
        if entering < n:
            a_s = np.zeros(n)
            a_s[entering] = 1.0
        elif entering < 2 * n:
            # a factor that solves with a structural column directly (the mixed LCP's:
            # without forming the column) returns B_0^-1 A_s, else None
            direct = getattr(self.factor, "solve_structural", None)
            y = direct(entering - n) if direct is not None else None
            if y is not None:
                col = self._through_etas(y)
                np.negative(col, out=col)
                self._cached = (entering, col)
                return col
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

    def binv_rows(self, rows: npt.NDArray[np.intp]) -> npt.NDArray[np.float64]:
        """Rows of ``B^-1``: ``B^-T e_i`` for all rows i at once (one multi-RHS BTRAN)."""
        v = np.zeros((self.n, rows.size))
        v[rows, np.arange(rows.size)] = 1.0
        return self.btran(v).T

    def lexmin(self, rows: npt.NDArray[np.intp], denom: npt.NDArray[np.float64]) -> int:
        """The lexicographic rule of :meth:`_PathRules.lexmin`, on fewer rows of ``B^-1``.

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
