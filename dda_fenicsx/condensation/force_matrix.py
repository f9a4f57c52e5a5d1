"""The force-based LCP matrix M = P^T s W P + E, laid out from W (docs/method.md, section 6).

P and E have one pattern per pair (see
:class:`~dda_fenicsx.condensation.ForceCondensedSystem`): row 4i of M is row 2i of s W,
rows 4i + 1 and 4i + 2 are row 2i + 1 with opposite signs, and E couples each pair's
four rows. :func:`force_lcp_matrix` writes M entry by entry from W's CSR arrays (a
compiled kernel, two passes: the row counts, then the entries, in sorted order), the
same matrix as the sparse products with P and E, without them.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.condensation.kernels import compiled, enabled, index_type


def coupling_entries(
    pairs: npt.NDArray[np.integer],
    dilation: npt.NDArray[np.float64],
    friction: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.integer], npt.NDArray[np.integer], npt.NDArray[np.float64]]:
    """The entries (rows, columns, values) of E, the coupling of the given pairs' rows.

    Rows 4i, 4i + 1, 4i + 2 get -tan(psi), 1, 1 in column 4i + 3 (the slip multiplier),
    and row 4i + 3 gets (tan(phi), -1, -1) in columns 4i, 4i + 1, 4i + 2.

    Args:
        pairs: The pairs i.
        dilation: tan(psi) of each of them.
        friction: tan(phi) of each of them.
    """
    first = 4 * np.asarray(pairs)
    rows = np.column_stack([first, first + 1, first + 2] + [first + 3] * 3).ravel()
    columns = np.column_stack([first + 3] * 3 + [first, first + 1, first + 2]).ravel()
    return rows, columns, coupling_values(dilation, friction)


def coupling_values(
    dilation: npt.NDArray[np.float64], friction: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """The values of E's entries in the order of :func:`coupling_entries`.

    Per pair: -tan(psi), 1, 1 (column 4i + 3) and tan(phi), -1, -1 (row 4i + 3).
    """
    values = np.empty((np.size(friction), 6))
    values[:, 0] = -np.asarray(dilation)
    values[:, 1:3] = 1.0
    values[:, 3] = friction
    values[:, 4:] = -1.0
    return values.ravel()


def _scipy_force_lcp_matrix(
    W: scipy.sparse.csr_matrix,
    force_scale: float,
    dilation: npt.NDArray[np.float64],
    friction: npt.NDArray[np.float64],
) -> scipy.sparse.csr_matrix:
    """M = P^T s W P + E by SciPy's sparse products with P and E."""
    count = friction.size
    pairs = np.arange(count)
    P = scipy.sparse.csr_matrix(
        (
            np.tile([1.0, -1.0, 1.0], count),
            (
                np.column_stack([2 * pairs, 2 * pairs + 1, 2 * pairs + 1]).ravel(),
                np.column_stack([4 * pairs, 4 * pairs + 1, 4 * pairs + 2]).ravel(),
            ),
        ),
        shape=(2 * count, 4 * count),
    )
    rows, columns, values = coupling_entries(pairs, dilation, friction)
    E = scipy.sparse.csr_matrix((values, (rows, columns)), shape=(4 * count, 4 * count))
    M = (P.T @ (force_scale * W) @ P + E).tocsr()
    M.sort_indices()
    return M


@compiled()
def _force_counts(
    W_indptr: npt.NDArray[np.signedinteger],
    W_indices: npt.NDArray[np.signedinteger],
    dilation: npt.NDArray[np.float64],
    friction: npt.NDArray[np.float64],
    indptr: npt.NDArray[np.signedinteger],
) -> None:  # pragma: no cover (compiled)
    """Row pointers of M = P^T s W P + E: a W column 2j gives one entry, 2j + 1 two."""
    indptr[0] = 0
    for i in range(friction.size):
        length = np.zeros(2, dtype=np.int64)
        for a in range(2):
            r = 2 * i + a
            for entry in range(W_indptr[r], W_indptr[r + 1]):
                length[a] += 1 + W_indices[entry] % 2
        first = 4 * i
        indptr[first + 1] = indptr[first] + length[0] + (dilation[i] != 0.0)
        indptr[first + 2] = indptr[first + 1] + length[1] + 1
        indptr[first + 3] = indptr[first + 2] + length[1] + 1
        indptr[first + 4] = indptr[first + 3] + 2 + (friction[i] != 0.0)


@compiled()
def _force_rows(
    W_indptr: npt.NDArray[np.signedinteger],
    W_indices: npt.NDArray[np.signedinteger],
    W_data: npt.NDArray[np.float64],
    force_scale: float,
    dilation: npt.NDArray[np.float64],
    friction: npt.NDArray[np.float64],
    indptr: npt.NDArray[np.signedinteger],
    indices: npt.NDArray[np.signedinteger],
    data: npt.NDArray[np.float64],
) -> None:  # pragma: no cover (compiled)
    """Lay out M = P^T s W P + E in the slots of ``indptr`` (exact counts, sorted columns).

    Row 4i of M is row 2i of s W with columns 4j (W_{2i,2j}), 4j + 1 (-W_{2i,2j+1}) and
    4j + 2 (W_{2i,2j+1}); rows 4i + 1 and 4i + 2 are row 2i + 1 with signs (-1, 1, -1)
    and (1, -1, 1); E adds -tan(psi), 1, 1 in column 4i + 3 and row 4i + 3 is
    (tan(phi), -1, -1) in columns 4i, 4i + 1, 4i + 2.
    """
    count = friction.size
    for i in range(count):
        _coupling_row(
            i, W_indptr, W_indices, W_data, force_scale, -dilation[i], indptr, indices, data
        )
        # rows 4i + 1 (signs -1, 1, -1) and 4i + 2 (1, -1, 1), both from row 2i + 1 of W
        first, second = indptr[4 * i + 1], indptr[4 * i + 2]
        placed = False
        r = 2 * i + 1
        for entry in range(W_indptr[r], W_indptr[r + 1]):
            c = W_indices[entry]
            j = c // 2
            if not placed and j > i:
                indices[first] = indices[second] = 4 * i + 3
                data[first] = data[second] = 1.0
                first += 1
                second += 1
                placed = True
            value = force_scale * W_data[entry]
            if c % 2 == 0:
                indices[first] = indices[second] = 4 * j
                data[first] = -value
                data[second] = value
                first += 1
                second += 1
            else:
                indices[first] = indices[second] = 4 * j + 1
                indices[first + 1] = indices[second + 1] = 4 * j + 2
                data[first] = value
                data[first + 1] = -value
                data[second] = -value
                data[second + 1] = value
                first += 2
                second += 2
        if not placed:
            indices[first] = indices[second] = 4 * i + 3
            data[first] = data[second] = 1.0
        position = indptr[4 * i + 3]
        if friction[i] != 0.0:
            indices[position] = 4 * i
            data[position] = friction[i]
            position += 1
        indices[position] = 4 * i + 1
        data[position] = -1.0
        indices[position + 1] = 4 * i + 2
        data[position + 1] = -1.0


@compiled(inline="always")
def _coupling_row(
    i: int,
    W_indptr: npt.NDArray[np.signedinteger],
    W_indices: npt.NDArray[np.signedinteger],
    W_data: npt.NDArray[np.float64],
    force_scale: float,
    coupling: float,
    indptr: npt.NDArray[np.signedinteger],
    indices: npt.NDArray[np.signedinteger],
    data: npt.NDArray[np.float64],
) -> None:  # pragma: no cover (compiled)
    """Row 4i of M: row 2i of s W (columns 4j, 4j + 1, 4j + 2) and -tan(psi) at 4i + 3."""
    position = indptr[4 * i]
    placed = False
    r = 2 * i
    for entry in range(W_indptr[r], W_indptr[r + 1]):
        c = W_indices[entry]
        j = c // 2
        if not placed and j > i:
            if coupling != 0.0:
                indices[position] = 4 * i + 3
                data[position] = coupling
                position += 1
            placed = True
        value = force_scale * W_data[entry]
        if c % 2 == 0:
            indices[position] = 4 * j
            data[position] = value
            position += 1
        else:
            indices[position] = 4 * j + 1
            data[position] = -value
            indices[position + 1] = 4 * j + 2
            data[position + 1] = value
            position += 2
    if not placed and coupling != 0.0:
        indices[position] = 4 * i + 3
        data[position] = coupling


def force_lcp_matrix(
    W: scipy.sparse.csr_matrix,
    force_scale: float,
    dilation: npt.NDArray[np.float64],
    friction: npt.NDArray[np.float64],
) -> scipy.sparse.csr_matrix:
    """Return M = P^T s W P + E (4P x 4P, CSR) of the force-based LCP, laid out from W.

    The same matrix, entry for entry, as the sparse products with P and E (see
    :class:`~dda_fenicsx.condensation.ForceCondensedSystem`), without them (with them
    where numba is not there, :data:`dda_fenicsx.compiled.USE_NUMBA`).
    """
    if not enabled():
        return _scipy_force_lcp_matrix(W, force_scale, dilation, friction)
    count = friction.size
    if not isinstance(W, scipy.sparse.csr_matrix):
        W = scipy.sparse.csr_matrix(W)
    if not W.has_sorted_indices:
        W = W.sorted_indices()
    dilation = np.ascontiguousarray(dilation, dtype=float)
    friction = np.ascontiguousarray(friction, dtype=float)
    # at most 2 entries per W entry, 1 per pair's coupling row and 3 per pair's slip row
    integer = index_type(2 * W.nnz + 6 * count)
    indptr = np.empty(4 * count + 1, dtype=integer)
    _force_counts(W.indptr, W.indices, dilation, friction, indptr)
    indices = np.empty(int(indptr[-1]), dtype=integer)
    data = np.empty(int(indptr[-1]))
    _force_rows(
        W.indptr, W.indices, W.data, float(force_scale), dilation, friction, indptr, indices, data
    )
    M = scipy.sparse.csr_matrix((data, indices, indptr), shape=(4 * count, 4 * count))
    M.has_canonical_format = True  # sorted, one entry per position: by construction
    return M
