"""The dense representation of a Lemke basis: LU factors and the condensed tableau.

* **Basis factors** (:class:`_BasisFactor`). A basic ``w_j`` is a unit column, so only
  the block of basic z (and z0) columns on the rows of nonbasic w is factorized (LAPACK
  ``dgetrf``, with a condition estimate that refuses singular bases).
* **Condensed tableau** (:class:`_Tableau`). With ``A = [I, -M~, -d~]`` and ``A x = q~``
  the dictionary of a basis ``B`` is ``x_B = B^-1 q~ + T x_N`` with ``T = -B^-1 N``.
  Only the ``n + 1`` nonbasic columns and the right-hand side are stored, in one
  Fortran-ordered ``n x (n + 2)`` array. A pivot is one in-place BLAS rank-1 update
  (``dger``) plus a fix of one row and one column: no Python loop over rows. The
  tableau is rebuilt from ``A`` through the basis factors when it drifts (see
  :mod:`dda_fenicsx.lcp.path`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import scipy.linalg
from scipy.linalg import blas, lapack

from dda_fenicsx.lcp.blas import _matmul
from dda_fenicsx.lcp.rules import _basis_partition, _PathRules
from dda_fenicsx.lcp.types import _SingularBasis

if TYPE_CHECKING:
    from dda_fenicsx.lcp.scaling import _ScaledLCP


class _BasisFactor:
    """LU factors of a basis ``B = A[:, basic]`` through its structural block.

    A basic ``w_j`` is the unit column ``e_j``. The other basic columns (z's and z0,
    "structural", set C) matter only on the rows R not covered by basic w's:
    ``B y = b`` gives ``A[R, C] y_C = b_R`` (one k x k LU, k = |C| = |R|) and
    ``y_W = b_W - A[W, C] y_C`` for the rows W of the basic w's.
    """

    def __init__(
        self, prob: _ScaledLCP, basic: npt.NDArray[np.intp], cover: npt.NDArray[np.float64]
    ) -> None:
        n = prob.n
        self.prob = prob
        self.cover = cover
        self.w_pos, self.s_pos, self.w_rows, self.r_rows = _basis_partition(basic, n)
        self.s_codes = basic[self.s_pos]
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

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Solve ``B y = b`` for a vector b; entries of y follow the basis positions."""
        y = np.empty(b.size)
        y[self.w_pos] = b[self.w_rows]
        if self.lu is not None:
            y_s = scipy.linalg.lu_solve(self.lu, b[self.r_rows], check_finite=False)
            y[self.s_pos] = y_s
            y[self.w_pos] -= self.prob.structural_matvec(self.s_codes, y_s, self.cover)[self.w_rows]
        return y

    def fill_tableau(
        self,
        T: npt.NDArray[np.float64],
        nonbasic_structural: npt.NDArray[np.intp],
        cover: npt.NDArray[np.float64],
    ) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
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


class _Tableau(_PathRules):
    """Dictionary ``x_B = rhs + T x_N`` of a Lemke basis, stored condensed.

    ``self.T`` is Fortran-ordered, ``n x (n + 2)``: columns ``0..n`` belong to the
    nonbasic variables ``self.nonbasic``, column ``n + 1`` is ``rhs = B^-1 q~``.
    """

    def __init__(
        self,
        prob: _ScaledLCP,
        basic: npt.NDArray[np.intp],
        nonbasic: npt.NDArray[np.intp],
        cover: npt.NDArray[np.float64],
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
        active: npt.NDArray[np.bool_],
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

    def set_basis(self, basic: npt.NDArray[np.intp], nonbasic: npt.NDArray[np.intp]) -> None:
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

    def binv_rows(self, rows: npt.NDArray[np.intp]) -> npt.NDArray[np.float64]:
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

    def column(self, entering: int) -> npt.NDArray[np.float64]:
        """Tableau column of a nonbasic variable (a view: ``T[:, col_of[entering]]``)."""
        return self.T[:, self.col_of[entering]]

    def exchange(self, row: int, entering: int) -> None:
        """Pivot ``entering`` into ``row`` (see :meth:`pivot`)."""
        self.pivot(row, self.col_of[entering])
