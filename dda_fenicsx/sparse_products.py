"""Sparse products whose pattern does not depend on their values.

SciPy's sparse product drops the entries that come out exactly zero, so the pattern of
``G T`` (the contact operator on the generalized dofs, :mod:`dda_fenicsx.generalized`)
changes whenever a normal component or a lever arm passes through an exact zero: a brick
of a wall whose facets are exactly horizontal has ``n_x = 0`` until it rotates by
1e-16. Every pattern built on G (the Delassus operator's, the LCP matrix's, the basis
factorization's symbolic one) must then be rebuilt. :func:`structural_product` keeps
every entry of the product's structural pattern, zeros included, so it stays the same
while the patterns of its factors do.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.compiled import enabled, index_type, jit

__all__ = ["structural_product"]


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
    A = scipy.sparse.csr_matrix(A)
    B = scipy.sparse.csr_matrix(B)
    rows, columns = A.shape[0], B.shape[1]
    indptr = np.empty(rows + 1, dtype=np.int64)
    marker = np.full(columns, -1, dtype=np.int64)
    _count(A.indptr, A.indices, B.indptr, B.indices, marker, indptr)
    indices = np.empty(int(indptr[-1]), dtype=np.int64)
    data = np.empty(int(indptr[-1]))
    marker[:] = -1
    _fill(A.indptr, A.indices, A.data, B.indptr, B.indices, B.data, marker, indptr, indices, data)
    integer = index_type(max(columns, indices.size))
    product = scipy.sparse.csr_matrix(
        (data, indices.astype(integer), indptr.astype(integer)), shape=(rows, columns)
    )
    product.has_sorted_indices = True
    return product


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
