"""Sparse products whose pattern does not depend on the values, C_R = G^T J, and ranges."""

import numpy as np
import pytest
import scipy.sparse

import dda_fenicsx.compiled
from dda_fenicsx.arrays import concatenated_ranges
from dda_fenicsx.contact import work_conjugate
from dda_fenicsx.sparse_products import structural_product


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
