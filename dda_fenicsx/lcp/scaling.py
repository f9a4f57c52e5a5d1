"""The equilibrated LCP: Ruiz scaling of M, scaling of q and the covering vector.

* **Scaling.** ``M~ = R M C`` with positive diagonal ``R, C`` (Ruiz equilibration,
  :func:`_ruiz_scaling`, powers of two so the scaling is exact), ``q~ = R q / alpha``,
  ``z = alpha C z~``, ``w = alpha R^-1 w~``. Positive diagonal scalings map
  complementary solutions onto complementary solutions, and, with the cover ``R d``,
  Lemke's path onto Lemke's path. q is divided by the power of two nearest ``max |q|``
  before anything else, and the norms of the acceptance test are taken scaled by their
  largest entry, so q up to the largest float neither overflows nor turns the error
  into NaN.
* **Covering vector.** Default ``d = e`` when the row scales R span at most a factor
  ``_COVER_SPREAD`` (1024), else ``d = R^-1 e``, the row scales: the cover is then all
  ones in the equilibrated problem, so each row is covered in its own scale. With
  ``d = e`` on rows whose scales span 6 to 8 decades, the cover is 1e-4 in some
  scaled rows and 1e4 in others, and the path ends on inaccurate bases.

:class:`_ScaledLCP` is the scaled problem of a dense M (its products and columns are
formed from M and the scalings, ``M~`` is never stored); the sparse path subclasses it
(:class:`~dda_fenicsx.lcp.sparse._SparseScaledLCP`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dda_fenicsx.lcp.blas import _matmul
from dda_fenicsx.lcp.dense import _BasisFactor, _Tableau

if TYPE_CHECKING:
    from dda_fenicsx.lcp.rules import _TableauClass
    from dda_fenicsx.lcp.sparse import _SparseBasisFactor

_RUIZ_SWEEPS = 8  # at most this many equilibration sweeps
_COVER_SPREAD = 1024.0  # default cover: d = e if max R / min R <= this, else R^-1 e


def _power_of_two(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Nearest powers of two of positive numbers, so scaling by them is exact."""
    return np.exp2(np.round(np.log2(x)))


def _abs_column_blocks(
    M: npt.NDArray[np.float64], width: int = 256
) -> Iterator[tuple[slice, npt.NDArray[np.float64]]]:
    """Yield ``(columns, |M[:, columns]|)`` in slabs, to avoid an n x n temporary."""
    for start in range(0, M.shape[1], width):
        cols = slice(start, min(M.shape[1], start + width))
        yield cols, np.abs(M[:, cols])


def _abs_matvec(M: npt.NDArray[np.float64], x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``|M| x`` without forming |M|."""
    out = np.zeros(M.shape[0])
    for cols, block in _abs_column_blocks(M):
        out += _matmul(block, x[cols])
    return out


def _ruiz_scaling(
    n: int, abs_maxima: Callable[[npt.NDArray[np.float64], npt.NDArray[np.float64], int], tuple]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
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


def _q_scaling(
    q: npt.NDArray[np.float64], row: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], float, float]:
    """The scaling of q: ``(R q / q_pre, q_rest, alpha)``.

    ``q_pre`` and ``q_rest`` are the powers of two nearest ``max |q|`` and
    ``max |R q / q_pre|``, ``alpha = q_pre q_rest`` and ``q~ = (R q / q_pre) / q_rest``.
    """
    qmax = float(np.abs(q).max(initial=0.0))
    q_pre = float(_power_of_two(np.array(qmax))) if qmax > 0 else 1.0
    rq = row * (q / q_pre)
    rqmax = float(np.abs(rq).max(initial=0.0))
    q_rest = float(_power_of_two(np.array(rqmax))) if rqmax > 0 else 1.0
    return rq, q_rest, q_pre * q_rest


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
        atol: Absolute resolution of each row of w (see :mod:`~dda_fenicsx.lcp.polish`),
            or None; set by :func:`~dda_fenicsx.lcp.lemke` after :meth:`build`.
    """

    block_pivoting: bool = False
    """Whether a warm start tries block principal pivots before Lemke's path
    (:mod:`~dda_fenicsx.lcp.block_pivoting`)."""
    groups: npt.NDArray[np.intp] | None = None
    """The group of each unknown for those block pivots (None: every unknown alone)."""
    repair_on_q: bool = True
    """Whether repairs that make no progress with the shift of q are followed by repairs
    on q itself (:func:`~dda_fenicsx.lcp.path._repair`)."""

    atol: npt.NDArray[np.float64] | None = None

    @property
    def n(self) -> int:
        return self.q.size

    @classmethod
    def build(
        cls,
        M: npt.NDArray[np.float64],
        q: npt.NDArray[np.float64],
        d: npt.NDArray[np.float64] | None,
    ) -> _ScaledLCP:
        """Equilibrate a dense M (see :func:`_ruiz_scaling`) and scale q and d."""

        def abs_maxima(
            row: npt.NDArray[np.float64], col: npt.NDArray[np.float64], sweep: int
        ) -> tuple:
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
        M: npt.NDArray[np.float64],
        q: npt.NDArray[np.float64],
        d: npt.NDArray[np.float64] | None,
        row: npt.NDArray[np.float64],
        col: npt.NDArray[np.float64],
        row_sums: npt.NDArray[np.float64],
    ) -> None:
        """Scale q and d for the equilibration ``R = diag(row)``, ``C = diag(col)``.

        q is first divided by the power of two nearest ``max |q|`` (so ``R q`` cannot
        overflow for q up to the largest float), then ``q~ = R q / alpha``. The default
        cover (``d`` None) is ``d = e`` if the row scales R span at most a factor
        ``_COVER_SPREAD``, else ``d = R^-1 e``: all ones in the equilibrated problem,
        ``d~ = e``, so each row is covered in its own scale.
        """
        rq, q_rest, q_scale = _q_scaling(q, row)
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
    def tableau_class(self) -> _TableauClass:
        """The class that follows Lemke's path on this problem (condensed tableau)."""
        return _Tableau

    def factor(
        self, basic: npt.NDArray[np.intp], cover: npt.NDArray[np.float64]
    ) -> _BasisFactor | _SparseBasisFactor:
        """LU factors of the basis with variable codes ``basic`` (column of z0: -cover)."""
        return _BasisFactor(self, basic, cover)

    def original_matvec(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M z`` with the original M."""
        return _matmul(self.M, z)

    def abs_terms(self, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``|M| z`` for ``z >= 0`` (only the columns where z > 0 are read)."""
        nz = np.flatnonzero(z)
        return _abs_matvec(np.take(self.M, nz, axis=1), z[nz])

    def weighted_column_max(
        self, weights: npt.NDArray[np.float64], columns: npt.NDArray[np.intp]
    ) -> npt.NDArray[np.float64]:
        """``max_k weights_k |M_kj|`` for the columns j in ``columns``."""
        out = np.zeros(columns.size)
        for start in range(0, columns.size, 256):
            part = slice(start, start + 256)
            block = np.abs(np.take(self.M, columns[part], axis=1))
            block *= weights[:, None]
            out[part] = block.max(axis=0, initial=0.0)
        return out

    def scaled_column(self, j: int) -> npt.NDArray[np.float64]:
        """Column j of ``M~`` as a dense vector."""
        return self.row_scale * self.M[:, j] * self.col_scale[j]

    @property
    def unscaled(self) -> bool:
        """True when R = C = I."""
        return bool(np.all(self.row_scale == 1.0) and np.all(self.col_scale == 1.0))

    def scaled_matmul(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``M~ x = R M C x`` for a vector or an n x m matrix x."""
        if x.ndim == 1:
            return self.row_scale * _matmul(self.M, self.col_scale * x)
        cx = np.asfortranarray(self.col_scale[:, None] * x)
        return self.row_scale[:, None] * _matmul(self.M, cx)

    def z_original(self, z_scaled: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``z = alpha C z~``."""
        return z_scaled * (self.q_scale * self.col_scale)

    def w_scaled(self, w: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``w~ = R w / alpha``."""
        return w * self.row_scale / self.q_scale

    def structural_block(
        self,
        rows: npt.NDArray[np.intp],
        codes: npt.NDArray[np.intp],
        cover: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]:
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

    def structural_matvec(
        self,
        codes: npt.NDArray[np.intp],
        y: npt.NDArray[np.float64],
        cover: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]:
        """``A[:, codes] y`` for z and z0 codes."""
        n = self.n
        x = np.zeros(n)
        is_z = codes < 2 * n
        x[codes[is_z] - n] = y[is_z]
        out = -self.scaled_matmul(x)
        if not is_z.all():
            out -= cover * float(y[~is_z][0])
        return out

    def complementary_codes(self, active: npt.NDArray[np.bool_]) -> npt.NDArray[np.intp]:
        """Basic variable codes of the complementary basis {z_i : active} + {w_i : not}."""
        idx = np.arange(self.n)
        return np.where(active, idx + self.n, idx)
