"""Sparse products whose pattern does not depend on their values, and sums kept between steps.

SciPy's sparse product drops the entries that come out exactly zero, so the pattern of
``G T`` (the contact operator on the generalized dofs, :mod:`dda_fenicsx.generalized`)
changes whenever a normal component or a lever arm passes through an exact zero: a brick
of a wall whose facets are exactly horizontal has ``n_x = 0`` until it rotates by
1e-16. Every pattern built on G (the Delassus operator's, the LCP matrix's, the basis
factorization's symbolic one) must then be rebuilt. :func:`structural_product` keeps
every entry of the product's structural pattern, zeros included, so it stays the same
while the patterns of its factors do.

:class:`LinearCombination` sums matrices ``sum_i c_i A_i`` (the increment's matrix
``K + a M + b C``) and returns the same sum again while its terms are the same objects
with the same coefficients: the mass of rigid bodies is invariant
(:meth:`~dda_fenicsx.block_operators.BlockOperators.mass`), and a matrix that is the same
object lets the condensation keep its inverse
(:func:`~dda_fenicsx.condensation.factorize_free`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.compiled import enabled, index_type, jit

__all__ = [
    "LinearCombination",
    "as_csr",
    "compressed_matrix",
    "matvec",
    "read_only",
    "select_columns",
    "structural_product",
    "transposed",
]


def structural_product(
    A: scipy.sparse.csr_matrix | scipy.sparse.csr_array,
    B: scipy.sparse.csr_matrix | scipy.sparse.csr_array,
) -> scipy.sparse.csr_matrix:
    """Return ``A @ B`` (CSR, sorted indices) with every structural entry kept.

    Row i of the result has an entry in every column of ``B``'s rows ``k`` for the
    stored entries ``A[i, k]``, even where the sum is zero. Without numba this is
    SciPy's product (which drops exact zeros: the same values, a pattern that may vary).

    Args:
        A: (m x k) CSR matrix.
        B: (k x n) CSR matrix.

    Returns:
        The (m x n) product in CSR form.
    """
    if A.shape[1] != B.shape[0]:
        raise ValueError(f"shapes do not match: {A.shape} @ {B.shape}")
    if not enabled():
        product = scipy.sparse.csr_matrix(A @ B)
        product.sort_indices()
        return product
    A, B = as_csr(A), as_csr(B)
    rows, columns = A.shape[0], B.shape[1]
    indptr, indices, data = _product(
        A.indptr, A.indices, A.data, B.indptr, B.indices, B.data, columns
    )
    integer = index_type(max(columns, indices.size))
    return compressed_matrix(
        data, indices.astype(integer), indptr.astype(integer), (rows, columns), sorted_indices=True
    )


class LinearCombination:
    """``sum_i c_i A_i`` of sparse matrices, kept while its terms stay the same objects.

    Empty terms (no stored entries) are left out. Calling it again with the same
    matrices (by identity: they must not have changed in place, e.g. read-only arrays)
    and equal coefficients returns the previous sum, the same object (read-only).
    """

    def __init__(self) -> None:
        self._terms: list[tuple[float, scipy.sparse.spmatrix]] = []
        self._sum: scipy.sparse.csr_matrix | None = None

    def __call__(self, *terms: tuple[float, scipy.sparse.spmatrix]) -> scipy.sparse.csr_matrix:
        """Return ``sum c A`` of the ``(c, A)`` terms (CSR), the kept one if they are the same.

        Raises:
            ValueError: If no term is given.
        """
        if not terms:
            raise ValueError("a linear combination needs at least one (coefficient, matrix)")
        kept = self._sum is not None and len(terms) == len(self._terms)
        if kept and all(
            matrix is old_matrix and coefficient == old_coefficient
            for (coefficient, matrix), (old_coefficient, old_matrix) in zip(
                terms, self._terms, strict=True
            )
        ):
            assert self._sum is not None
            return self._sum
        stored = [(c, A) for c, A in terms if A.nnz] or [(terms[0][0], terms[0][1])]
        total = stored[0][0] * stored[0][1]
        for coefficient, matrix in stored[1:]:
            total = total + coefficient * matrix
        self._terms = list(terms)
        self._sum = read_only(scipy.sparse.csr_matrix(total))
        return self._sum


def select_columns(
    matrix: scipy.sparse.spmatrix, columns: npt.NDArray[np.integer]
) -> scipy.sparse.csr_matrix:
    """Return ``matrix[:, columns]`` (CSR) for increasing ``columns``, with sorted indices.

    The same as SciPy's column slicing, read off the CSR arrays in a few array
    operations (the contact operator G on the free dofs, every increment).

    Args:
        matrix: The matrix (any sparse format; CSR is not copied).
        columns: Strictly increasing column indices.
    """
    matrix = as_csr(matrix)
    if not matrix.has_sorted_indices:
        matrix = matrix.sorted_indices()
    if enabled():  # one pass over the entries
        indptr, indices, data = _selected_columns(
            matrix.indptr,
            matrix.indices,
            matrix.data,
            np.asarray(columns, dtype=np.int64),
            matrix.shape[1],
        )
    else:
        position = np.full(matrix.shape[1], -1, dtype=np.int64)
        position[columns] = np.arange(len(columns))
        new_columns = position[matrix.indices]
        keep = new_columns >= 0
        rows = np.repeat(np.arange(matrix.shape[0]), np.diff(matrix.indptr))
        counts = np.bincount(rows[keep], minlength=matrix.shape[0])
        indptr = np.concatenate([[0], np.cumsum(counts)])
        data, indices = matrix.data[keep], new_columns[keep]
    integer = index_type(max(len(columns), int(indptr[-1])))
    return compressed_matrix(
        data,
        indices.astype(integer),
        indptr.astype(integer),
        (matrix.shape[0], len(columns)),
        sorted_indices=True,
    )


type CompressedClass = (
    type[scipy.sparse.csr_matrix]
    | type[scipy.sparse.csc_matrix]
    | type[scipy.sparse.csr_array]
    | type[scipy.sparse.csc_array]
)


def compressed_matrix(
    data: npt.NDArray[np.float64],
    indices: npt.NDArray[np.integer],
    indptr: npt.NDArray[np.integer],
    shape: tuple[int, int],
    kind: CompressedClass = scipy.sparse.csr_matrix,
    *,
    sorted_indices: bool = False,
) -> Any:
    """A CSR or CSC matrix (``kind``) on these arrays, neither copied nor checked.

    For arrays the package made consistent itself (lengths, index bounds): SciPy's
    constructor checks them and chooses their index type on every call, 7 to 12 us
    (SciPy 1.18), which is much of a small block system's step where a step builds a few
    dozen matrices; this takes 0.2 us. The index arrays are given one integer type. If
    SciPy's matrices cannot be made this way (a SciPy whose classes store other
    attributes: checked once, on a small matrix), SciPy's constructor is used.

    Args:
        data: The values.
        indices: The column (CSR) or row (CSC) index of each value.
        indptr: Where each row (CSR) or column (CSC) starts in ``data``.
        shape: The matrix' shape.
        kind: The SciPy class: ``csr_matrix`` (default), ``csc_matrix``, ``csr_array``
            or ``csc_array``.
        sorted_indices: The indices are sorted within each row (column).
    """
    if indices.dtype != indptr.dtype:
        integer = np.promote_types(indices.dtype, indptr.dtype)
        indices, indptr = indices.astype(integer), indptr.astype(integer)
    if _direct_construction():
        matrix = _set_up(kind, data, indices, indptr, shape)
    else:  # pragma: no cover (a SciPy with other attributes)
        matrix = kind((data, indices, indptr), shape=shape, copy=False)
    if sorted_indices:
        matrix.has_sorted_indices = True
    return matrix


_MAXPRINT = 50  # SciPy's default number of entries printed
_DIRECT: list[bool] = []  # whether compressed_matrix can set SciPy's attributes (once known)


def _set_up(
    kind: CompressedClass,
    data: npt.NDArray[np.float64],
    indices: npt.NDArray[np.integer],
    indptr: npt.NDArray[np.integer],
    shape: tuple[int, int],
) -> Any:
    """A matrix of ``kind`` with SciPy's attributes set directly (no constructor)."""
    matrix = object.__new__(kind)
    matrix.__dict__.update(_shape=shape, maxprint=_MAXPRINT)
    matrix.data, matrix.indices, matrix.indptr = data, indices, indptr
    return matrix


def _direct_construction() -> bool:
    """Whether a matrix set up attribute by attribute equals SciPy's (checked once)."""
    if not _DIRECT:
        data, indices = np.array([1.0, 2.0, 3.0]), np.array([1, 0, 2])
        indptr = np.array([0, 1, 3, 3])
        works = True
        for kind in (scipy.sparse.csr_matrix, scipy.sparse.csc_array):
            reference = kind((data, indices, indptr), shape=(3, 3))
            matrix = _set_up(kind, data, indices, indptr, (3, 3))
            try:
                works = works and (
                    set(matrix.__dict__) == set(reference.__dict__)
                    and matrix.shape == reference.shape
                    and np.array_equal(matrix.toarray(), reference.toarray())
                    and np.array_equal(matrix @ np.ones(3), reference @ np.ones(3))
                    and np.array_equal(matrix.T.toarray(), reference.T.toarray())
                )
            except Exception:  # pragma: no cover (a SciPy with other attributes)
                works = False
        _DIRECT.append(works)
    return _DIRECT[0]


def as_csr(matrix: scipy.sparse.spmatrix | scipy.sparse.sparray) -> scipy.sparse.csr_matrix:
    """``matrix`` if it is a ``csr_matrix``, else converted to one."""
    if isinstance(matrix, scipy.sparse.csr_matrix):
        return matrix
    return scipy.sparse.csr_matrix(matrix)


def matvec(matrix: Any, vector: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``matrix @ vector`` for a CSR or CSC matrix and a vector, by a compiled loop.

    The same sums as SciPy's product in 0.9 against 2.5 us on a small matrix (SciPy's
    checks and dispatch); a step of a small block system makes some thirty such products.
    Other formats, a 2-D ``vector`` or no numba: SciPy's product.

    Raises:
        ValueError: If the vector's length is not the matrix' number of columns.
    """
    form = getattr(matrix, "format", None)
    if not enabled() or form not in ("csr", "csc") or np.ndim(vector) != 1:
        return np.asarray(matrix @ vector)
    x = np.ascontiguousarray(vector, dtype=np.float64)
    if x.size != matrix.shape[1]:
        raise ValueError(f"shapes do not match: {matrix.shape} @ ({x.size},)")
    y = np.zeros(matrix.shape[0])
    kernel = _csr_matvec if form == "csr" else _csc_matvec
    kernel(matrix.indptr, matrix.indices, matrix.data, x, y)
    return y


@jit()
def _csr_matvec(
    indptr: npt.NDArray[np.integer],
    indices: npt.NDArray[np.integer],
    data: npt.NDArray[np.float64],
    x: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
) -> None:  # pragma: no cover (compiled)
    """``y = A x`` for A in CSR."""
    for i in range(indptr.size - 1):
        total = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            total += data[k] * x[indices[k]]
        y[i] = total


@jit()
def _csc_matvec(
    indptr: npt.NDArray[np.integer],
    indices: npt.NDArray[np.integer],
    data: npt.NDArray[np.float64],
    x: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
) -> None:  # pragma: no cover (compiled)
    """``y += A x`` for A in CSC (``y`` zero on entry)."""
    for j in range(indptr.size - 1):
        value = x[j]
        for k in range(indptr[j], indptr[j + 1]):
            y[indices[k]] += data[k] * value


def transposed(
    matrix: scipy.sparse.spmatrix, data: npt.NDArray[np.float64] | None = None
) -> scipy.sparse.csc_matrix:
    """``matrix^T`` in CSC, on the CSR arrays of ``matrix`` (no copy, no product).

    Args:
        matrix: The matrix (CSR is not converted).
        data: Values to take instead of the matrix' own, entry for entry (e.g. with
            signs applied), or None.
    """
    matrix = as_csr(matrix)
    return compressed_matrix(
        matrix.data if data is None else data,
        matrix.indices,
        matrix.indptr,
        (matrix.shape[1], matrix.shape[0]),
        scipy.sparse.csc_matrix,
        sorted_indices=matrix.has_sorted_indices,
    )


def read_only(matrix: scipy.sparse.csr_matrix) -> scipy.sparse.csr_matrix:
    """``matrix`` with its arrays made read-only, as a matrix shared between increments is."""
    for array in (matrix.data, matrix.indices, matrix.indptr):
        array.flags.writeable = False
    return matrix


@jit()
def _selected_columns(
    indptr: npt.NDArray[np.integer],
    indices: npt.NDArray[np.integer],
    data: npt.NDArray[np.float64],
    columns: npt.NDArray[np.int64],
    width: int,
) -> tuple[
    npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]
]:  # pragma: no cover (compiled)
    """The CSR arrays of the entries of a CSR matrix (``width`` columns) in ``columns``.

    The kept columns are renumbered by their position in ``columns``.
    """
    position = np.full(width, -1, dtype=np.int64)
    for k in range(columns.size):
        position[columns[k]] = k
    rows = indptr.size - 1
    out_indptr = np.empty(rows + 1, dtype=np.int64)
    out_indices = np.empty(indices.size, dtype=np.int64)
    out_data = np.empty(indices.size)
    count = 0
    out_indptr[0] = 0
    for i in range(rows):
        for p in range(indptr[i], indptr[i + 1]):
            column = position[indices[p]]
            if column >= 0:
                out_indices[count] = column
                out_data[count] = data[p]
                count += 1
        out_indptr[i + 1] = count
    return out_indptr, out_indices[:count], out_data[:count]


@jit()
def _product(
    a_indptr: npt.NDArray[np.integer],
    a_indices: npt.NDArray[np.integer],
    a_data: npt.NDArray[np.float64],
    b_indptr: npt.NDArray[np.integer],
    b_indices: npt.NDArray[np.integer],
    b_data: npt.NDArray[np.float64],
    columns: int,
) -> tuple[
    npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]
]:  # pragma: no cover (compiled)
    """The CSR arrays of the structural product A B (:func:`_count`, then :func:`_fill`)."""
    rows = a_indptr.size - 1
    indptr = np.empty(rows + 1, dtype=np.int64)
    marker = np.full(columns, -1, dtype=np.int64)
    _count(a_indptr, a_indices, b_indptr, b_indices, marker, indptr)
    indices = np.empty(indptr[rows], dtype=np.int64)
    data = np.empty(indptr[rows])
    marker[:] = -1
    _fill(a_indptr, a_indices, a_data, b_indptr, b_indices, b_data, marker, indptr, indices, data)
    return indptr, indices, data


@jit()
def _count(
    a_indptr: npt.NDArray[np.integer],
    a_indices: npt.NDArray[np.integer],
    b_indptr: npt.NDArray[np.integer],
    b_indices: npt.NDArray[np.integer],
    marker: npt.NDArray[np.int64],
    indptr: npt.NDArray[np.int64],
) -> None:  # pragma: no cover (compiled)
    """The row pointers of the structural pattern of A B (``marker``: -1 on entry)."""
    indptr[0] = 0
    total = 0
    for i in range(a_indptr.size - 1):
        for p in range(a_indptr[i], a_indptr[i + 1]):
            k = a_indices[p]
            for r in range(b_indptr[k], b_indptr[k + 1]):
                j = b_indices[r]
                if marker[j] != i:
                    marker[j] = i
                    total += 1
        indptr[i + 1] = total


@jit()
def _fill(
    a_indptr: npt.NDArray[np.integer],
    a_indices: npt.NDArray[np.integer],
    a_data: npt.NDArray[np.float64],
    b_indptr: npt.NDArray[np.integer],
    b_indices: npt.NDArray[np.integer],
    b_data: npt.NDArray[np.float64],
    marker: npt.NDArray[np.int64],
    indptr: npt.NDArray[np.int64],
    indices: npt.NDArray[np.int64],
    data: npt.NDArray[np.float64],
) -> None:  # pragma: no cover (compiled)
    """The columns (sorted per row) and values of A B; ``marker`` holds each column's slot."""
    for i in range(a_indptr.size - 1):
        start = indptr[i]
        end = start
        for p in range(a_indptr[i], a_indptr[i + 1]):
            k = a_indices[p]
            for r in range(b_indptr[k], b_indptr[k + 1]):
                j = b_indices[r]
                if marker[j] < start:  # first time in this row
                    marker[j] = end
                    indices[end] = j
                    data[end] = 0.0
                    end += 1
                data[marker[j]] += a_data[p] * b_data[r]
        # insertion sort of the row by column (rows hold a few to a few dozen entries)
        for s in range(start + 1, end):
            column, value = indices[s], data[s]
            t = s - 1
            while t >= start and indices[t] > column:
                indices[t + 1] = indices[t]
                data[t + 1] = data[t]
                t -= 1
            indices[t + 1] = column
            data[t + 1] = value
