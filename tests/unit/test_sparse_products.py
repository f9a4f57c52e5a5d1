"""Sparse products whose pattern does not depend on the values, C_R = G^T J, and ranges."""

import numpy as np
import pytest
import scipy.sparse

import dda_fenicsx.compiled
from dda_fenicsx.arrays import concatenated_ranges
from dda_fenicsx.contact import work_conjugate
from dda_fenicsx.sparse_products import (
    LinearCombination,
    as_csr,
    compressed_matrix,
    matvec,
    select_columns,
    structural_product,
)


def cancelling_factors():
    """A B with an entry that cancels exactly: (1, 1) . (1, -1) = 0."""
    A = scipy.sparse.csr_matrix(np.array([[1.0, 1.0, 0.0], [0.0, 2.0, 3.0]]))
    B = scipy.sparse.csr_matrix(np.array([[1.0, 0.0, 4.0], [-1.0, 5.0, 0.0], [0.0, 0.0, 6.0]]))
    return A, B


def test_structural_product_keeps_the_entries_that_cancel():
    A, B = cancelling_factors()
    product = structural_product(A, B)
    np.testing.assert_array_equal(product.toarray(), (A @ B).toarray())
    assert (A @ B).nnz == 5  # SciPy drops the exact zero at (0, 0)
    assert product.nnz == 6 and product[0, 0] == 0.0
    assert product.has_sorted_indices
    for row in range(product.shape[0]):
        columns = product.indices[product.indptr[row] : product.indptr[row + 1]]
        assert np.all(np.diff(columns) > 0)


def test_structural_product_of_random_matrices_and_without_numba(monkeypatch):
    rng = np.random.default_rng(7)
    A = scipy.sparse.random(40, 30, density=0.1, random_state=rng, format="csr")
    B = scipy.sparse.random(30, 25, density=0.2, random_state=rng, format="csr")
    reference = (A @ B).toarray()
    np.testing.assert_allclose(structural_product(A, B).toarray(), reference, rtol=1e-14)
    monkeypatch.setattr(dda_fenicsx.compiled, "USE_NUMBA", False)
    np.testing.assert_allclose(structural_product(A, B).toarray(), reference, rtol=1e-14)
    with pytest.raises(ValueError, match="shapes do not match"):
        structural_product(A, A)


def test_work_conjugate_is_G_transposed_times_J():
    rng = np.random.default_rng(3)
    G = scipy.sparse.random(6, 9, density=0.4, random_state=rng, format="csr")  # 3 pairs
    J = np.diag(np.tile([1.0, -1.0], 3))
    C_R = work_conjugate(G)
    assert C_R.format == "csc" and C_R.shape == (9, 6)
    np.testing.assert_array_equal(C_R.toarray(), G.toarray().T @ J)
    R = rng.standard_normal(6)
    dU = rng.standard_normal(9)
    assert R @ (J @ (G @ dU)) == pytest.approx((C_R @ R) @ dU, rel=1e-14)


def test_concatenated_ranges():
    positions = concatenated_ranges(np.array([5, 0, 9]), np.array([2, 0, 3]))
    np.testing.assert_array_equal(positions, [5, 6, 9, 10, 11])
    assert concatenated_ranges(np.zeros(0, int), np.zeros(0, int)).size == 0


@pytest.mark.parametrize("kernels", [True, False])
def test_select_columns_equals_scipy_column_slicing(kernels, monkeypatch):
    compiled = dda_fenicsx.compiled
    monkeypatch.setattr(compiled, "USE_NUMBA", kernels and compiled.HAVE_NUMBA)
    rng = np.random.default_rng(11)
    for seed in range(30):
        rows, columns = int(rng.integers(1, 25)), int(rng.integers(1, 40))
        A = scipy.sparse.random(rows, columns, 0.3, format="csr", random_state=seed)
        keep = np.flatnonzero(rng.random(columns) < 0.6)
        selected = select_columns(A, keep)
        assert selected.shape == (rows, keep.size)
        assert selected.has_sorted_indices
        assert np.array_equal(selected.toarray(), A[:, keep].toarray())
    csc = scipy.sparse.random(6, 9, 0.4, format="csc", random_state=1)  # any format
    assert np.array_equal(select_columns(csc, [1, 4, 8]).toarray(), csc.toarray()[:, [1, 4, 8]])


@pytest.mark.parametrize(
    "kind", [scipy.sparse.csr_matrix, scipy.sparse.csc_matrix, scipy.sparse.csc_array]
)
def test_compressed_matrix_equals_scipys_constructor(kind):
    reference = kind(scipy.sparse.random(7, 7, 0.4, format="csr", random_state=3))
    reference.sort_indices()
    indices = reference.indices.astype(np.int32)
    indptr = reference.indptr.astype(np.int64)  # two index types: given one
    made = compressed_matrix(reference.data, indices, indptr, (7, 7), kind, sorted_indices=True)
    assert type(made) is kind and made.shape == (7, 7)
    assert made.indices.dtype == made.indptr.dtype
    assert made.has_sorted_indices and made.nnz == reference.nnz
    x = np.arange(7.0)
    assert np.array_equal(made @ x, reference @ x)
    assert np.array_equal((made @ made.T).toarray(), (reference @ reference.T).toarray())


def test_as_csr_keeps_a_csr_matrix_and_converts_the_rest():
    A = scipy.sparse.csr_matrix(np.eye(3))
    assert as_csr(A) is A
    converted = as_csr(scipy.sparse.csc_array(np.eye(3)))
    assert isinstance(converted, scipy.sparse.csr_matrix)
    assert np.array_equal(converted.toarray(), np.eye(3))


def test_linear_combination_is_kept_while_its_terms_are_the_same():
    K = scipy.sparse.csr_matrix(np.array([[2.0, -1.0], [-1.0, 2.0]]))
    M = scipy.sparse.csr_matrix(np.diag([1.0, 3.0]))
    empty = scipy.sparse.csr_matrix((2, 2))
    combine = LinearCombination()
    A = combine((1.0, K), (4.0, M), (7.0, empty))
    assert np.array_equal(A.toarray(), K.toarray() + 4.0 * M.toarray())
    assert combine((1.0, K), (4.0, M), (7.0, empty)) is A  # the same terms: kept
    with pytest.raises(ValueError, match="read-only"):
        A.data[0] = 1.0
    other = combine((1.0, K), (5.0, M), (7.0, empty))  # another coefficient
    assert other is not A
    assert np.array_equal(other.toarray(), K.toarray() + 5.0 * M.toarray())
    copy = M.copy()  # an equal matrix, another object: summed anew
    assert combine((1.0, K), (5.0, copy), (7.0, empty)) is not other
    assert combine((3.0, empty)).nnz == 0
    with pytest.raises(ValueError, match="at least one"):
        combine()


@pytest.mark.parametrize("form", ["csr", "csc"])
def test_matvec_equals_scipys_product(form, monkeypatch):
    A = scipy.sparse.random(9, 6, 0.4, format=form, random_state=5)
    x = np.linspace(-1.0, 2.0, 6)
    np.testing.assert_allclose(matvec(A, x), A @ x, rtol=1e-15, atol=1e-15)
    with pytest.raises(ValueError, match="shapes"):
        matvec(A, np.ones(5))
    columns = np.ones((6, 2))  # a matrix of columns: SciPy's product
    np.testing.assert_array_equal(matvec(A, columns), A @ columns)
    monkeypatch.setattr(dda_fenicsx.compiled, "USE_NUMBA", False)
    np.testing.assert_array_equal(matvec(A, x), A @ x)
