"""Compiled kernels of the sparse warm start, with numpy fallbacks.

:func:`_extrema_sweep` is one sweep of the Ruiz equilibration
(:func:`~dda_fenicsx.lcp.scaling._ruiz_scaling`) over a CSR or CSC matrix: the maxima
of ``|M_ij| c_j`` over each stored row (or column) and of ``|M_ij| r_i`` over each of
the other index, in one pass over the stored entries. It is compiled with numba
(imported at the first use) when numba is installed: measured on the 1,000-block
wall's LCP (5.4 million entries), 25 ms per sweep against 70 ms for the numpy
reductions, which need a second pass and an unbuffered scatter ``np.maximum.at``.
The numpy fallback gives the same maxima (a maximum is exact in any order).

:func:`_symmetric_block` takes the principal block ``M_aa`` out of the columns ``a`` of
M and, when it is symmetric with a positive diagonal, scales it to a unit diagonal, in
two passes over its entries (the scipy form: a row slice, a transpose, two sorts and
three comparisons, some thousand Python calls per increment on a 10-block stack).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.compiled import enabled, jit
from dda_fenicsx.lcp.scaling import _ruiz_scaling
from dda_fenicsx.lcp.sparse import _column_codes
from dda_fenicsx.sparse_products import compressed_matrix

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


def _principal_block_compiled(
    indptr: npt.NDArray[np.integer],
    indices: npt.NDArray[np.integer],
    data: npt.NDArray[np.float64],
    position: npt.NDArray[np.intp],
    block_indptr: npt.NDArray[np.intp],
    block_indices: npt.NDArray[np.intp],
    block_data: npt.NDArray[np.float64],
) -> tuple[int, bool]:  # pragma: no cover - compiled
    """The rows i with ``position[i] >= 0`` of CSC columns, renumbered ``position[i]``.

    Returns the number of entries written and whether every column's rows are
    increasing (the entries are copied in their order).
    """
    count = 0
    increasing = True
    block_indptr[0] = 0
    for column in range(indptr.size - 1):
        last = -1
        for k in range(indptr[column], indptr[column + 1]):
            row = position[indices[k]]
            if row >= 0:
                if row <= last:
                    increasing = False
                last = row
                block_indices[count] = row
                block_data[count] = data[k]
                count += 1
        block_indptr[column + 1] = count
    return count, increasing


def _unit_diagonal_compiled(
    indptr: npt.NDArray[np.intp],
    indices: npt.NDArray[np.intp],
    data: npt.NDArray[np.float64],
    scale: npt.NDArray[np.float64],
    upper_indptr: npt.NDArray[np.intp],
    upper_indices: npt.NDArray[np.intp],
    upper_data: npt.NDArray[np.float64],
) -> bool:  # pragma: no cover - compiled
    """Whether a CSC matrix with increasing rows is symmetric with a positive diagonal.

    If it is, ``scale = diag^(-1/2)`` and ``upper_*`` the upper triangle (rows <= column)
    of ``D M D`` in CSC, increasing rows. The mirror of entry (i, j) is the next
    unvisited entry of column i when the columns are walked in order (the classic
    transpose walk): equal pattern and equal values.
    """
    n = indptr.size - 1
    for column in range(n):
        diagonal = 0.0
        for k in range(indptr[column], indptr[column + 1]):
            if indices[k] == column:
                diagonal += data[k]
        if not diagonal > 0.0:
            return False
        scale[column] = 1.0 / np.sqrt(diagonal)
    mirror = indptr[:-1].copy()
    for column in range(n):
        for k in range(indptr[column], indptr[column + 1]):
            row = indices[k]
            m = mirror[row]
            if m >= indptr[row + 1] or indices[m] != column or data[m] != data[k]:
                return False
            mirror[row] = m + 1
    count = 0
    upper_indptr[0] = 0
    for column in range(n):
        if mirror[column] != indptr[column + 1]:
            return False
        for k in range(indptr[column], indptr[column + 1]):
            row = indices[k]
            if row > column:
                break
            upper_indices[count] = row
            upper_data[count] = data[k] * scale[row] * scale[column]
            count += 1
        upper_indptr[column + 1] = count
    return True


_BLOCK_KERNELS: list[Any] = []  # the principal block and unit-diagonal kernels, once made


def _block_kernels() -> list[Any]:
    """The principal block and unit-diagonal kernels, compiled (or loaded) at the first use."""
    if not _BLOCK_KERNELS:
        compile_kernel = jit(nogil=True)
        _BLOCK_KERNELS.extend(
            [compile_kernel(_principal_block_compiled), compile_kernel(_unit_diagonal_compiled)]
        )
    return _BLOCK_KERNELS


def _symmetric_block(
    columns: scipy.sparse.csc_array, position: npt.NDArray[np.intp]
) -> tuple[scipy.sparse.csc_array, tuple[npt.NDArray[np.float64], scipy.sparse.csc_array] | None]:
    """The principal block ``M_aa`` of the columns ``a`` of M, and its unit-diagonal form.

    Args:
        columns: The columns ``a`` of M (CSC, n x |a|).
        position: The position in ``a`` of every row of M, -1 for the rows outside it.

    Returns:
        ``M_aa`` (CSC, sorted rows), and its :func:`_unit_diagonal` form.
    """
    size = columns.shape[1]
    if not enabled():
        block = scipy.sparse.csc_array(columns[np.flatnonzero(position >= 0)])
        return block, _unit_diagonal_numpy(block)
    principal = _block_kernels()[0]
    indptr = np.empty(size + 1, dtype=np.intp)
    indices = np.empty(columns.nnz, dtype=np.intp)
    data = np.empty(columns.nnz)
    count, increasing = principal(
        columns.indptr, columns.indices, columns.data, position, indptr, indices, data
    )
    block = scipy.sparse.csc_array(
        (data[:count], indices[:count], indptr), shape=(size, size), copy=False
    )
    if not increasing:
        block.sort_indices()
    return block, _unit_diagonal(block)


def _unit_diagonal(
    block: scipy.sparse.csc_array,
) -> tuple[npt.NDArray[np.float64], scipy.sparse.csc_array] | None:
    """``(D, triu(D M_aa D))``, ``D = diag(M_aa)^(-1/2)``, for a CSC ``M_aa`` with sorted rows.

    The second is the upper triangle (rows <= column, sorted rows) of the unit-diagonal
    matrix, which is what the LDL^T factorization reads. None unless ``M_aa`` is
    symmetric (equal pattern and values) with a positive diagonal.
    """
    if not enabled():
        return _unit_diagonal_numpy(block)
    size = block.shape[0]
    scale, indptr = np.empty(size), np.empty(size + 1, dtype=block.indptr.dtype)
    indices, data = np.empty(block.nnz, dtype=block.indices.dtype), np.empty(block.nnz)
    unit_diagonal = _block_kernels()[1]
    if not unit_diagonal(block.indptr, block.indices, block.data, scale, indptr, indices, data):
        return None
    count = indptr[-1]
    upper = compressed_matrix(
        data[:count], indices[:count], indptr, block.shape, scipy.sparse.csc_array
    )
    return scale, upper


def _unit_diagonal_numpy(
    block: scipy.sparse.csc_array,
) -> tuple[npt.NDArray[np.float64], scipy.sparse.csc_array] | None:
    """Numpy form of :func:`_unit_diagonal_compiled` (``block`` is sorted in place)."""
    diagonal = block.diagonal()
    if not np.all(diagonal > 0):
        return None
    transpose = block.T.tocsc()
    transpose.sort_indices()
    block.sort_indices()
    if not (
        np.array_equal(block.indptr, transpose.indptr)
        and np.array_equal(block.indices, transpose.indices)
        and np.array_equal(block.data, transpose.data)
    ):
        return None
    scale = 1.0 / np.sqrt(diagonal)
    data = block.data * scale[block.indices]
    data *= scale[_column_codes(block)]
    unit = scipy.sparse.csc_array((data, block.indices, block.indptr), shape=block.shape)
    return scale, scipy.sparse.triu(unit, format="csc")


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
