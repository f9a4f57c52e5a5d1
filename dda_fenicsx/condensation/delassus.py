"""The sparse Delassus operator W = G A^{-1} G^T + D_k of block systems.

With A block diagonal by body (:class:`~dda_fenicsx.condensation.block_inverse.
BlockDiagonalInverse`), the Delassus operator W = G A^{-1} G^T + D_k (docs/method.md,
section 6) is a sum over the small blocks b (rigid bodies, DDA blocks) of

    W_rs += g_rb . (A_b^{-1} g_sb)     for the rows r, s of G that touch block b,

g_rb the k entries of row r of G on block b: each pair of rows sharing a block, so W has
the pattern of the pairs that share a body. :func:`block_delassus` forms it in one pass
over the rows (a compiled kernel: a pair's row merges the sorted rows of its two bodies),
exactly symmetric (each term is the average of its two orders, as 0.5 (W + W^T) of the
dense product). The force-based LCP matrix is laid out from it
(:func:`~dda_fenicsx.condensation.force_matrix.force_lcp_matrix`).

The incidences of the rows on the blocks and the slots of W's rows depend only on the
patterns of G and A (:class:`DelassusPattern`) and are reused while those do not change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.condensation.block_inverse import BlockDiagonalInverse
from dda_fenicsx.condensation.kernels import compiled, enabled, index_type
from dda_fenicsx.sparse_products import compressed_matrix, structural_product


@dataclass(eq=False)
class DelassusPattern:
    """The incidences of G's rows on the small blocks, and the pattern of W they give.

    Attributes:
        indptr: G's CSR row pointers on the free dofs (to recognize the same pattern).
        indices: G's CSR column indices.
        labels: The block labels of the free dofs it was built for.
        entry: (nnz of G on small blocks,) the position of each such entry in G's data.
        slot: Its position in the flattened (incidences x k) local vectors.
        block: (incidences,) the small block of each incidence, ordered by block, row.
        row: (incidences,) its row of G.
        block_start: (blocks + 1,) the first incidence of each small block.
        row_incidences: The incidences ordered by row (and by block in a row).
        row_start: (rows + 1,) the first of each row in ``row_incidences``.
        width: k, the largest small block size (the local vectors' length).
        bound: (rows + 1,) the slots of each row of W: an upper bound of its entries.
    """

    indptr: npt.NDArray[np.int32]
    indices: npt.NDArray[np.int32]
    labels: npt.NDArray[np.int64]
    entry: npt.NDArray[np.int64]
    slot: npt.NDArray[np.int64]
    block: npt.NDArray[np.int64]
    row: npt.NDArray[np.int64]
    block_start: npt.NDArray[np.int64]
    row_incidences: npt.NDArray[np.int64]
    row_start: npt.NDArray[np.int64]
    width: int
    bound: npt.NDArray[np.int64]

    def matches(self, G_free: scipy.sparse.csr_matrix, labels: npt.NDArray[np.int64]) -> bool:
        """True if G on the free dofs and the blocks have the pattern this was built for."""
        return bool(
            np.array_equal(G_free.indptr, self.indptr)
            and np.array_equal(G_free.indices, self.indices)
            and np.array_equal(labels, self.labels)
        )


def _small_blocks(inverse: BlockDiagonalInverse) -> tuple[npt.NDArray[np.int64], ...]:
    """The small block of each free dof (-1: a larger block), its local index, and sizes."""
    n = inverse.shape[0]
    block = np.full(n, -1, dtype=np.int64)
    local = np.zeros(n, dtype=np.int64)
    sizes = []
    first = 0
    for group in inverse.pattern.groups:
        count, k = group.dofs.shape
        block[group.dofs] = first + np.arange(count)[:, None]
        local[group.dofs] = np.arange(k)[None, :]
        sizes.append(np.full(count, k))
        first += count
    return block, local, np.concatenate(sizes) if sizes else np.zeros(0, dtype=np.int64)


def delassus_pattern(
    G_free: scipy.sparse.csr_matrix, inverse: BlockDiagonalInverse
) -> DelassusPattern:
    """Index the incidences of G's rows on the small blocks of ``inverse``."""
    block_of_dof, local, sizes = _small_blocks(inverse)
    width = int(sizes.max(initial=1))
    if enabled():
        arrays = _incidences(G_free.indptr, G_free.indices, block_of_dof, local, sizes.size, width)
        entry, slot, block, row, block_start, row_incidences, row_start, bound = arrays
        return DelassusPattern(
            G_free.indptr.copy(),
            G_free.indices.copy(),
            inverse.pattern.labels,
            entry,
            slot,
            block,
            row,
            block_start,
            row_incidences,
            row_start,
            width,
            bound,
        )
    rows_of_entries = np.repeat(np.arange(G_free.shape[0]), np.diff(G_free.indptr))
    blocks_of_entries = block_of_dof[G_free.indices]
    entry = np.flatnonzero(blocks_of_entries >= 0)
    rows = G_free.shape[0]
    key = blocks_of_entries[entry] * rows + rows_of_entries[entry]
    keys, incidence = np.unique(key, return_inverse=True)
    block, row = keys // rows, keys % rows
    slot = incidence * width + local[G_free.indices[entry]]
    block_start = np.searchsorted(block, np.arange(sizes.size + 1))
    row_incidences = np.argsort(row, kind="stable")
    row_start = np.searchsorted(row[row_incidences], np.arange(rows + 1))
    per_row = np.bincount(row, weights=np.diff(block_start)[block], minlength=rows) + 1
    bound = np.concatenate([[0], np.cumsum(per_row.astype(np.int64))])  # + the diagonal
    return DelassusPattern(
        G_free.indptr.copy(),
        G_free.indices.copy(),
        inverse.pattern.labels,
        entry,
        slot,
        block,
        row,
        block_start.astype(np.int64),
        row_incidences.astype(np.int64),
        row_start.astype(np.int64),
        width,
        bound,
    )


@compiled()
def _incidences(
    indptr: npt.NDArray[np.signedinteger],
    indices: npt.NDArray[np.signedinteger],
    block_of_dof: npt.NDArray[np.int64],
    local_of_dof: npt.NDArray[np.int64],
    blocks: int,
    width: int,
) -> tuple[npt.NDArray[np.int64], ...]:  # pragma: no cover (compiled)
    """The arrays of :class:`DelassusPattern` from G's CSR pattern, in two passes.

    Incidences are numbered by block, then row (a counting sort: the rows are visited
    in order); each row's incidences are listed by block.
    """
    rows = indptr.size - 1
    count = np.zeros(blocks, dtype=np.int64)
    seen = np.full(blocks, -1, dtype=np.int64)
    for r in range(rows):
        for position in range(indptr[r], indptr[r + 1]):
            b = block_of_dof[indices[position]]
            if b >= 0 and seen[b] != r:
                seen[b] = r
                count[b] += 1
    block_start = np.zeros(blocks + 1, dtype=np.int64)
    block_start[1:] = np.cumsum(count)
    total = block_start[blocks]
    cursor = block_start[:-1].copy()
    current = np.empty(blocks, dtype=np.int64)
    block = np.empty(total, dtype=np.int64)
    row = np.empty(total, dtype=np.int64)
    entry = np.empty(indptr[rows], dtype=np.int64)
    slot = np.empty(indptr[rows], dtype=np.int64)
    row_incidences = np.empty(total, dtype=np.int64)
    row_start = np.zeros(rows + 1, dtype=np.int64)
    bound = np.zeros(rows + 1, dtype=np.int64)
    seen[:] = -1
    entries = 0
    listed = 0
    for r in range(rows):
        first = listed
        for position in range(indptr[r], indptr[r + 1]):
            b = block_of_dof[indices[position]]
            if b < 0:
                continue
            if seen[b] != r:
                seen[b] = r
                incidence = cursor[b]
                cursor[b] += 1
                current[b] = incidence
                block[incidence] = b
                row[incidence] = r
                k = listed  # insert it among the row's incidences, by block
                while k > first and block[row_incidences[k - 1]] > b:
                    row_incidences[k] = row_incidences[k - 1]
                    k -= 1
                row_incidences[k] = incidence
                listed += 1
            entry[entries] = position
            slot[entries] = current[b] * width + local_of_dof[indices[position]]
            entries += 1
        row_start[r + 1] = listed
        slots = 1  # the diagonal
        for k in range(first, listed):
            slots += count[block[row_incidences[k]]]
        bound[r + 1] = bound[r] + slots
    return (
        entry[:entries].copy(),
        slot[:entries].copy(),
        block,
        row,
        block_start,
        row_incidences,
        row_start,
        bound,
    )


def _padded_inverses(inverse: BlockDiagonalInverse, width: int) -> npt.NDArray[np.float64]:
    """The small blocks' inverses in one (blocks, width, width) stack, zero-padded."""
    stacks = []
    for group, stacked in zip(inverse.pattern.groups, inverse.block_inverses, strict=True):
        k = group.dofs.shape[1]
        padded = np.zeros((stacked.shape[0], width, width))
        padded[:, :k, :k] = stacked
        stacks.append(padded)
    return np.concatenate(stacks) if stacks else np.zeros((0, width, width))


@compiled()
def _delassus_rows(
    rows: int,
    block: npt.NDArray[np.int64],
    row: npt.NDArray[np.int64],
    block_start: npt.NDArray[np.int64],
    row_incidences: npt.NDArray[np.int64],
    row_start: npt.NDArray[np.int64],
    local: npt.NDArray[np.float64],
    influence: npt.NDArray[np.float64],
    compliance: npt.NDArray[np.float64],
    indptr: npt.NDArray[np.signedinteger],
    indices: npt.NDArray[np.signedinteger],
    data: npt.NDArray[np.float64],
    diagonal: npt.NDArray[np.float64],
) -> None:  # pragma: no cover (compiled)
    """Fill W's CSR arrays and its diagonal row by row (``indices``, ``data``: room for W).

    W_rs = sum over the blocks b shared by rows r and s of
    0.5 (g_rb . (A_b^{-1} g_sb) + (A_b^{-1} g_rb) . g_sb), plus the compliance on the
    diagonal; exact zeros are left out. The columns of each row are sorted.
    """
    width = local.shape[1]
    accumulator = np.zeros(rows)
    marker = np.full(rows, -1, dtype=np.int64)
    columns = np.empty(rows, dtype=np.int64)
    merged = np.empty(rows, dtype=np.int64)
    runs = np.empty(row_incidences.size + 2, dtype=np.int64)
    total = 0
    indptr[0] = 0
    for r in range(rows):
        if row_start[r + 1] - row_start[r] <= 2:  # a pair's row: on one or two bodies
            total = _two_block_row(
                r, block, row, block_start, row_incidences, row_start, local, influence,
                compliance, indices, data, diagonal, total,
            )  # fmt: skip
            indptr[r + 1] = total
            continue
        count = 0
        number = 0
        for position in range(row_start[r], row_start[r + 1]):
            runs[number] = count  # each block adds a sorted run of new columns
            number += 1
            a = row_incidences[position]
            b = block[a]
            for c in range(block_start[b], block_start[b + 1]):
                s = row[c]
                value = 0.0
                other = 0.0
                for k in range(width):
                    value += local[a, k] * influence[c, k]
                    other += influence[a, k] * local[c, k]
                value = 0.5 * (value + other)
                if marker[s] != r:
                    marker[s] = r
                    accumulator[s] = value
                    columns[count] = s
                    count += 1
                else:
                    accumulator[s] += value
        if compliance[r] != 0.0:
            if marker[r] != r:
                marker[r] = r
                accumulator[r] = 0.0
                runs[number] = count
                number += 1
                columns[count] = r
                count += 1
            accumulator[r] += compliance[r]
        runs[number] = count
        diagonal[r] = accumulator[r] if marker[r] == r else 0.0
        if number > 1:
            sorted_columns = _merge_runs(columns, merged, runs, number)
        else:
            sorted_columns = columns
        for position in range(count):
            s = sorted_columns[position]
            if accumulator[s] != 0.0:
                indices[total] = s
                data[total] = accumulator[s]
                total += 1
        indptr[r + 1] = total


@compiled(inline="always")
def _term(
    a: int,
    c: int,
    local: npt.NDArray[np.float64],
    influence: npt.NDArray[np.float64],
) -> float:  # pragma: no cover (compiled)
    """0.5 (g_a . (A_b^{-1} g_c) + (A_b^{-1} g_a) . g_c), the same for (a, c) and (c, a)."""
    value = 0.0
    other = 0.0
    for k in range(local.shape[1]):
        value += local[a, k] * influence[c, k]
        other += influence[a, k] * local[c, k]
    return 0.5 * (value + other)


@compiled()
def _two_block_row(
    r: int,
    block: npt.NDArray[np.int64],
    row: npt.NDArray[np.int64],
    block_start: npt.NDArray[np.int64],
    row_incidences: npt.NDArray[np.int64],
    row_start: npt.NDArray[np.int64],
    local: npt.NDArray[np.float64],
    influence: npt.NDArray[np.float64],
    compliance: npt.NDArray[np.float64],
    indices: npt.NDArray[np.signedinteger],
    data: npt.NDArray[np.float64],
    diagonal: npt.NDArray[np.float64],
    total: int,
) -> int:  # pragma: no cover (compiled)
    """Row r of W when it touches at most two blocks: their sorted rows merged.

    The same sums in the same order as the general path of :func:`_delassus_rows`;
    returns the entries so far.
    """
    first, last = row_start[r], row_start[r + 1]
    diagonal[r] = 0.0
    if first == last:  # on no free dof
        if compliance[r] != 0.0:
            indices[total] = r
            data[total] = compliance[r]
            diagonal[r] = compliance[r]
            total += 1
        return total
    a = row_incidences[first]
    i, i_end = block_start[block[a]], block_start[block[a] + 1]
    b = row_incidences[last - 1] if last - first == 2 else -1
    j, j_end = (block_start[block[b]], block_start[block[b] + 1]) if b >= 0 else (0, 0)
    while i < i_end or j < j_end:
        s_i = row[i] if i < i_end else -1
        s_j = row[j] if j < j_end else -1
        if s_j < 0 or (s_i >= 0 and s_i < s_j):
            s = s_i
            value = _term(a, i, local, influence)
            i += 1
        elif s_i < 0 or s_j < s_i:
            s = s_j
            value = _term(b, j, local, influence)
            j += 1
        else:  # the rows share both blocks: the first block's term first
            s = s_i
            value = _term(a, i, local, influence)
            value += _term(b, j, local, influence)
            i += 1
            j += 1
        if s == r:
            value += compliance[r]
            diagonal[r] = value
        if value != 0.0:
            indices[total] = s
            data[total] = value
            total += 1
    return total


@compiled()
def _merge_runs(
    columns: npt.NDArray[np.int64],
    merged: npt.NDArray[np.int64],
    runs: npt.NDArray[np.int64],
    number: int,
) -> npt.NDArray[np.int64]:  # pragma: no cover (compiled)
    """Merge the ``number`` sorted runs of ``columns`` (``runs``: their bounds) pairwise.

    Both buffers are overwritten; returns the one that holds the sorted columns.
    """
    source, target = columns, merged
    while number > 1:
        kept = 0
        for pair in range(0, number, 2):
            low, middle = runs[pair], runs[pair + 1]
            runs[kept] = low
            kept += 1
            if pair + 1 == number:  # an odd run left: copied as it is
                target[low:middle] = source[low:middle]
                continue
            high = runs[pair + 2]
            i, j, out = low, middle, low
            while i < middle and j < high:
                if source[i] <= source[j]:
                    target[out] = source[i]
                    i += 1
                else:
                    target[out] = source[j]
                    j += 1
                out += 1
            target[out : out + middle - i] = source[i:middle]
            out += middle - i
            target[out : out + high - j] = source[j:high]
        runs[kept] = runs[number]
        number = kept
        source, target = target, source
    return source


def block_delassus(
    G_free: scipy.sparse.csr_matrix,
    inverse: BlockDiagonalInverse,
    compliance: npt.NDArray[np.float64],
    pattern: DelassusPattern | None = None,
    *,
    influence: bool = True,
) -> tuple[
    scipy.sparse.csr_matrix,
    npt.NDArray[np.float64],
    scipy.sparse.csc_matrix | None,
    DelassusPattern | None,
]:
    """Return W = G A^{-1} G^T + D_k on the small blocks, its diagonal, A^{-1} G^T, the pattern.

    Rows of G on larger blocks (FE bodies) get no term here (see
    :func:`~dda_fenicsx.condensation.force_based.condense_force_based`).

    Args:
        G_free: G on the free dofs (CSR, sorted indices).
        inverse: A^{-1} by blocks.
        compliance: D_k's diagonal (2P,).
        pattern: The pattern of an earlier condensation, reused if G's and A's are the same.
        influence: False: A^{-1} G^T is not laid out (None in its place).

    Without numba (:data:`dda_fenicsx.compiled.USE_NUMBA`) W is formed by
    SciPy's sparse products, and the pattern is returned as it was given.
    """
    if not enabled():
        W, diagonal = _scipy_delassus(G_free, inverse, compliance)
        small = (inverse.inverse @ G_free.T).tocsc() if influence else None
        return W, diagonal, small, pattern
    if pattern is None or not pattern.matches(G_free, inverse.pattern.labels):
        pattern = delassus_pattern(G_free, inverse)
    rows = G_free.shape[0]
    width = pattern.width
    flat = np.zeros(pattern.block.size * width)
    flat[pattern.slot] = G_free.data[pattern.entry]
    local = flat.reshape(-1, width)
    inverses = _padded_inverses(inverse, width)
    product = np.einsum("ikl,il->ik", inverses[pattern.block], local)
    size = int(pattern.bound[-1])
    integer = index_type(size)
    indptr = np.empty(rows + 1, dtype=integer)
    indices = np.empty(size, dtype=integer)
    data = np.empty(size)
    diagonal = np.empty(rows)
    _delassus_rows(
        rows,
        pattern.block,
        pattern.row,
        pattern.block_start,
        pattern.row_incidences,
        pattern.row_start,
        local,
        product,
        np.ascontiguousarray(compliance, dtype=float),
        indptr,
        indices,
        data,
        diagonal,
    )
    nnz = int(indptr[-1])
    W = compressed_matrix(data[:nnz], indices[:nnz], indptr, (rows, rows), sorted_indices=True)
    small = _influence_matrix(pattern, inverse, product) if influence else None
    return W, diagonal, small, pattern


def _influence_matrix(
    pattern: DelassusPattern,
    inverse: BlockDiagonalInverse,
    influence: npt.NDArray[np.float64],
) -> scipy.sparse.csc_matrix:
    """A^{-1} G^T on the small blocks (CSC, a column per row of G) from the incidences.

    Column r has, for each block b that row r of G touches, A_b^{-1} g_rb on b's dofs.
    """
    width = pattern.width
    dofs = [
        np.pad(group.dofs, ((0, 0), (0, width - group.dofs.shape[1])), constant_values=-1)
        for group in inverse.pattern.groups
    ]
    block_dofs = np.concatenate(dofs) if dofs else np.zeros((0, width), dtype=np.int64)
    ordered = pattern.row_incidences
    rows = block_dofs[pattern.block[ordered]]
    present = rows >= 0
    counts = np.bincount(
        pattern.row[ordered], weights=present.sum(axis=1), minlength=pattern.row_start.size - 1
    ).astype(np.int64)
    return scipy.sparse.csc_matrix(
        (influence[ordered][present], rows[present], np.concatenate([[0], np.cumsum(counts)])),
        shape=(inverse.shape[0], pattern.row_start.size - 1),
    )


def delassus_diagonal(
    G_free: scipy.sparse.csr_matrix,
    inverse: BlockDiagonalInverse,
    compliance: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """diag(W) = diag(G A^{-1} G^T) + D_k on the small blocks, without forming W.

    Row r of G gives ``g_r . (A^{-1} g_r)``: the entries of G times those of G A^{-1},
    summed by row. A^{-1} is block diagonal, so G A^{-1} has G's pattern where G's rows
    hold every dof of the blocks they touch (rigid bodies and DDA blocks: G T keeps its
    structural zeros, and so does this product,
    :func:`~dda_fenicsx.sparse_products.structural_product`); the entries are then
    multiplied in place, else by SciPy.
    """
    applied = structural_product(G_free, inverse.inverse)
    if np.array_equal(applied.indptr, G_free.indptr) and np.array_equal(
        applied.indices, G_free.indices
    ):
        terms = G_free.data * applied.data
        sums = np.zeros(G_free.shape[0])
        rows = np.flatnonzero(np.diff(G_free.indptr))
        if rows.size:
            sums[rows] = np.add.reduceat(terms, G_free.indptr[rows])
        return sums + compliance
    product = G_free.multiply(applied)
    return np.asarray(product.sum(axis=1)).ravel() + compliance


def _scipy_delassus(
    G_free: scipy.sparse.csr_matrix,
    inverse: BlockDiagonalInverse,
    compliance: npt.NDArray[np.float64],
) -> tuple[scipy.sparse.csr_matrix, npt.NDArray[np.float64]]:
    """W = 0.5 (W + W^T) of W = G (A_small^{-1} G^T) + D_k by SciPy's sparse products."""
    W = (G_free @ (inverse.inverse @ G_free.T)).tocsr() + scipy.sparse.diags(compliance)
    W = (0.5 * (W + W.T)).tocsr()
    W.sort_indices()
    return W, W.diagonal()
