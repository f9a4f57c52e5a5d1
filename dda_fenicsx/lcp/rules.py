"""The pivoting rules of Lemke's method, shared by the dense and the sparse basis.

* **Lexicographic minimum-ratio test** with relative tolerances. Ties in the ratio are
  broken by comparing the rows of ``[B^-1 q~, B^-1] / a_i`` column by column (only among
  the tied rows); ``z0`` is preferred whenever its row ties, which ends the path (also
  when a step takes z0 below ``_Z0_RTOL`` times its first value: rounding must not turn
  the end of the path into a false ray). The rule cannot cycle: it is Lemke's method on
  the perturbed ``q~ + (eps, eps^2, ...)``. The first pivot (z0 entering) uses the same
  rule, so every row stays lexicographically positive.
* **Pivot tolerance**: entries below ``_PIVOT_RTOL`` (1e-9) times the column's largest
  entry are no pivot candidates (a repair path passes a finer one, see
  :func:`~dda_fenicsx.lcp.path._repair`).
* **Drift**: the residual of the basic solution and of the entering column against the
  scaled data, which decides a refactorization.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from dda_fenicsx.lcp.scaling import _ScaledLCP

_PIVOT_RTOL = 1e-9  # entering-column entries below this x its max |entry| are not pivots
_PIVOT_ATOL = 1e-13  # ... nor are entries below this (scaled data have entries <= 1)
_TIE_RTOL = 1e-11  # ratio-test ties: relative part of the tolerance
_TIE_ATOL = 1e-13  # ratio-test ties: absolute part, times max(1, max |basic value|)
_Z0_RTOL = 1e-9  # z0 leaves when a step takes it below this x its first value
_LEX_RTOL = 1e-11  # lexicographic comparison of B^-1 rows, relative to their max |entry|


def _basis_partition(
    basic: npt.NDArray[np.intp], n: int
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """The parts of a basis with variable codes ``basic`` that its factors treat apart.

    Returns ``(w_pos, s_pos, w_rows, r_rows)``: the basis positions of the basic w's and
    of the structural (z and z0) columns, the rows W of the basic w's, and the rows R not
    covered by a basic w (``|R| = |s_pos|``), on which the structural block is factorized.
    """
    is_w = basic < n
    w_pos = np.flatnonzero(is_w)
    s_pos = np.flatnonzero(~is_w)
    w_rows = basic[w_pos]
    uncovered = np.ones(n, dtype=bool)
    uncovered[w_rows] = False
    return w_pos, s_pos, w_rows, np.flatnonzero(uncovered)


class _TableauClass(Protocol):
    """A class that holds a basis on Lemke's path: its two constructors.

    :class:`~dda_fenicsx.lcp.dense._Tableau` (dense) or
    :class:`~dda_fenicsx.lcp.sparse._RevisedTableau` (sparse); each takes the problem
    (and basis factors) of its own kind, the one whose :attr:`tableau_class` it is.
    """

    def cold(self, prob: Any, perturbation: float | None = None) -> _PathRules:
        """The start basis: all w basic."""
        ...

    def from_complementary(
        self,
        prob: Any,
        active: npt.NDArray[np.bool_],
        factor: Any,
        perturbation: float | None = None,
    ) -> _PathRules:
        """A complementary basis, factorized by ``factor``."""
        ...


class _PathRules:
    """The pivoting rules of Lemke's method, shared by the two representations of a basis.

    A subclass (:class:`~dda_fenicsx.lcp.dense._Tableau`, dense;
    :class:`~dda_fenicsx.lcp.sparse._RevisedTableau`, sparse) holds the basis: ``basic``
    (variable code of each basis row), ``row_of`` (row of each code, -1 if nonbasic),
    ``rhs`` (the basic solution ``B^-1 q~``), ``cover`` (the z0 column is ``-cover``),
    ``z0_start``, ``rhs_scale`` and the refactorization counters, and provides
    :meth:`column` (the dictionary column ``-B^-1 A_s`` of a nonbasic variable),
    :meth:`binv_rows`, :meth:`exchange` (a pivot) and :meth:`refactor`.
    """

    prob: _ScaledLCP
    n: int
    basic: npt.NDArray[np.intp]
    row_of: npt.NDArray[np.intp]
    rhs: npt.NDArray[np.float64]
    cover: npt.NDArray[np.float64]
    z0_start: float
    rhs_scale: float
    since_refactor: int
    since_check: int
    pivot_rtol: float | None = None  # pivot tolerance of this path (None: _PIVOT_RTOL)

    @property
    def refactor_period(self) -> int:
        """Pivots between two refactorizations from the data."""
        raise NotImplementedError

    def column(self, entering: int) -> npt.NDArray[np.float64]:
        """Dictionary column ``-B^-1 A_s`` of the nonbasic variable ``entering``."""
        raise NotImplementedError

    def binv_rows(self, rows: npt.NDArray[np.intp]) -> npt.NDArray[np.float64]:
        """Rows ``rows`` of ``B^-1`` (one per row of the result)."""
        raise NotImplementedError

    def exchange(self, row: int, entering: int) -> None:
        """Pivot: ``entering`` replaces the basic variable of ``row``."""
        raise NotImplementedError

    def refactor(self) -> None:
        """Recompute the basis representation and ``rhs`` from the data."""
        raise NotImplementedError

    def path_q(self) -> npt.NDArray[np.float64]:
        """The right-hand side ``q~`` whose path is followed (``A x = q~``)."""
        return self.prob.qs

    def values(self, column: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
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

    def lexmin(self, rows: npt.NDArray[np.intp], denom: npt.NDArray[np.float64]) -> int:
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

    def tied(
        self, slack: npt.NDArray[np.float64], size: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.intp]:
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
