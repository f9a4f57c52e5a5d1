"""Compiled kernels of the sparse warm start, with numpy fallbacks.

:func:`_extrema_sweep` is one sweep of the Ruiz equilibration
(:func:`~dda_fenicsx.lcp.scaling._ruiz_scaling`) over a CSR or CSC matrix: the maxima
of ``|M_ij| c_j`` over each stored row (or column) and of ``|M_ij| r_i`` over each of
the other index, in one pass over the stored entries. It is compiled with numba
(imported at the first use) when numba is installed: measured on the 1,000-block
wall's LCP (5.4 million entries), 25 ms per sweep against 70 ms for the numpy
reductions, which need a second pass and an unbuffered scatter ``np.maximum.at``.
The numpy fallback gives the same maxima (a maximum is exact in any order).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.compiled import enabled, jit
from dda_fenicsx.lcp.scaling import _ruiz_scaling

_Sweep = Callable[
    [
        npt.NDArray[np.integer],
        npt.NDArray[np.integer],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
    ],
    None,
]


def _extrema_sweep_numpy(
    indptr: npt.NDArray[np.integer],
    indices: npt.NDArray[np.integer],
    data: npt.NDArray[np.float64],
    outer_weight: npt.NDArray[np.float64],
    inner_weight: npt.NDArray[np.float64],
    outer_max: npt.NDArray[np.float64],
    inner_max: npt.NDArray[np.float64],
) -> None:
    """Numpy form of :func:`_extrema_sweep`."""
    magnitude = np.abs(data)
    outer_max[:] = 0.0
    nonempty = np.flatnonzero(np.diff(indptr) > 0)
    if nonempty.size:
        outer_max[nonempty] = np.maximum.reduceat(
            magnitude * inner_weight[indices], indptr[nonempty]
        )
    outer = np.repeat(outer_weight, np.diff(indptr))
    inner_max[:] = 0.0
    np.maximum.at(inner_max, indices, magnitude * outer)


def _extrema_sweep_compiled(
    indptr: npt.NDArray[np.integer],
    indices: npt.NDArray[np.integer],
    data: npt.NDArray[np.float64],
    outer_weight: npt.NDArray[np.float64],
    inner_weight: npt.NDArray[np.float64],
    outer_max: npt.NDArray[np.float64],
    inner_max: npt.NDArray[np.float64],
) -> None:  # pragma: no cover - compiled
    """Loop form of :func:`_extrema_sweep`, compiled by numba."""
    inner_max[:] = 0.0
    for outer in range(indptr.size - 1):
        largest = 0.0
        weight = outer_weight[outer]
        for k in range(indptr[outer], indptr[outer + 1]):
            magnitude = abs(data[k])
            inner = indices[k]
            by_inner = magnitude * inner_weight[inner]
            if by_inner > largest:
                largest = by_inner
            by_outer = magnitude * weight
            if by_outer > inner_max[inner]:
                inner_max[inner] = by_outer
        outer_max[outer] = largest


def _gathering_sweep_compiled(
    indptr: npt.NDArray[np.integer],
    indices: npt.NDArray[np.integer],
    data: npt.NDArray[np.float64],
    outer_weight: npt.NDArray[np.float64],
    inner_weight: npt.NDArray[np.float64],
    outer_max: npt.NDArray[np.float64],
    inner_max: npt.NDArray[np.float64],
    position: npt.NDArray[np.intp],
    gathered_outer: npt.NDArray[np.intp],
    gathered_position: npt.NDArray[np.intp],
    gathered_data: npt.NDArray[np.float64],
) -> int:  # pragma: no cover - compiled
    """:func:`_extrema_sweep_compiled` that also copies out the entries of some inner indices.

    Every entry whose inner index i has ``position[i] >= 0`` is appended as
    ``(outer, position[i], data)``; returns how many were.
    """
    count = 0
    inner_max[:] = 0.0
    for outer in range(indptr.size - 1):
        largest = 0.0
        weight = outer_weight[outer]
        for k in range(indptr[outer], indptr[outer + 1]):
            magnitude = abs(data[k])
            inner = indices[k]
            by_inner = magnitude * inner_weight[inner]
            if by_inner > largest:
                largest = by_inner
            by_outer = magnitude * weight
            if by_outer > inner_max[inner]:
                inner_max[inner] = by_outer
            if position[inner] >= 0:
                gathered_outer[count] = outer
                gathered_position[count] = position[inner]
                gathered_data[count] = data[k]
                count += 1
        outer_max[outer] = largest
    return count


_COMPILED: list[Any] = []  # the sweep and the gathering sweep (None without numba), once made


def _extrema_sweep() -> _Sweep:
    """The sweep ``(indptr, indices, data, outer_weight, inner_weight, outer_max, inner_max)``.

    For a compressed matrix (CSR: outer = rows, inner = columns; CSC the other way
    round) it writes ``outer_max[o] = max_k |data_k| inner_weight[indices_k]`` over the
    entries of ``o`` and ``inner_max[i] = max |data_k| outer_weight[o]`` over the
    entries with ``indices_k = i`` (0 where there are none). numba is imported and the
    loop compiled (or loaded from its cache) at the first call, not at import.
    """
    _compile()
    return _COMPILED[0]


def _compile() -> None:
    """Import numba and compile the kernels (or load them from its cache), once."""
    if _COMPILED:
        if (_COMPILED[1] is not None) == enabled():
            return
        _COMPILED.clear()  # dda_fenicsx.compiled.USE_NUMBA changed
    if not enabled():
        _COMPILED.extend([_extrema_sweep_numpy, None])
    else:
        compile_kernel = jit(nogil=True)
        _COMPILED.extend(
            [compile_kernel(_extrema_sweep_compiled), compile_kernel(_gathering_sweep_compiled)]
        )


def _compressed_abs_maxima(
    matrix: object,
) -> Callable[[npt.NDArray[np.float64], npt.NDArray[np.float64], int], tuple]:
    """The ``abs_maxima`` of :func:`~dda_fenicsx.lcp.scaling._ruiz_scaling` for CSR/CSC M.

    One pass of :func:`_extrema_sweep` per sweep, on M as given (no conversion, no
    ``|M|``). The row sums are not formed (zeros): the caller needs only R and C.
    """
    indptr = matrix.indptr  # type: ignore[attr-defined]
    indices = matrix.indices  # type: ignore[attr-defined]
    data = matrix.data  # type: ignore[attr-defined]
    by_rows = matrix.format == "csr"  # type: ignore[attr-defined]
    n = indptr.size - 1
    sweep_entries = _extrema_sweep()

    def abs_maxima(row: npt.NDArray[np.float64], col: npt.NDArray[np.float64], sweep: int) -> tuple:
        outer_max = np.empty(n)
        inner_max = np.empty(n)
        if by_rows:  # rmax of |M| C over rows, cmax of R |M| over columns
            sweep_entries(indptr, indices, data, row, col, outer_max, inner_max)
            return outer_max, inner_max, np.zeros(n)
        sweep_entries(indptr, indices, data, col, row, outer_max, inner_max)
        return inner_max, outer_max, np.zeros(n)

    return abs_maxima


def _row_scale_and_columns(
    M: Any, a: npt.NDArray[np.intp]
) -> tuple[npt.NDArray[np.float64], scipy.sparse.csc_array]:
    """The Ruiz row scales R of the whole M and its columns ``a`` (CSC, n x |a|).

    For a CSR M and numba, the columns are copied out during the first sweep of the
    equilibration (one pass over the entries for both); otherwise they are sliced by
    scipy (a CSC M reads only those columns).
    """
    n = M.shape[0]
    abs_maxima = _compressed_abs_maxima(M)
    _compile()
    gathering = _COMPILED[1]
    if M.format != "csr" or gathering is None:
        row, _, _ = _ruiz_scaling(n, abs_maxima)
        columns = M[:, a] if M.format == "csc" else M[:, a].tocsc()
        return row, scipy.sparse.csc_array(columns)
    position = np.full(n, -1, dtype=np.intp)
    position[a] = np.arange(a.size)
    rows = np.empty(M.nnz, dtype=np.intp)  # pages are only committed where written
    slots = np.empty(M.nnz, dtype=np.intp)
    values = np.empty(M.nnz)
    count = [0]

    def first_gathers(
        row: npt.NDArray[np.float64], col: npt.NDArray[np.float64], sweep: int
    ) -> tuple:
        if sweep:
            return abs_maxima(row, col, sweep)
        rmax, cmax = np.empty(n), np.empty(n)
        count[0] = gathering(
            M.indptr, M.indices, M.data, row, col, rmax, cmax, position, rows, slots, values
        )
        return rmax, cmax, np.zeros(n)

    row, _, _ = _ruiz_scaling(n, first_gathers)
    k = count[0]
    columns = scipy.sparse.csc_array((values[:k], (rows[:k], slots[:k])), shape=(n, a.size))
    return row, columns
