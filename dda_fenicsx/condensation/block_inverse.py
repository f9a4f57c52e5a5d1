"""A^{-1} by body blocks: the bodies are disconnected, so A is block diagonal by body.

A rigid body has 3 generalized dofs (u0, v0, theta) and a DDA block 6, so their blocks of
A = K + c M are small: they are inverted all at once, a stack of k x k blocks per block
size k (``numpy.linalg.inv`` on a (B, k, k) array), and A^{-1} of these bodies is a sparse
block-diagonal matrix. The blocks of FE bodies (their nodal dofs) are factorized together
by :class:`~dda_fenicsx.condensation.SparseCholesky` (MUMPS by default), or solved by the
factorization of all of A that the caller gives. The influence A^{-1} G^T of the contact
pairs is then sparse: a small block's rows by a sparse product, an FE body's rows solved
only for the columns of the pairs that touch it, and kept only on those pairs' bodies.

The pattern of the blocks (:class:`BlockPattern`: the dofs of each block, where its entries
sit in A's CSR arrays, the CSR pattern of the inverse) depends only on the sparsity of A on
the free dofs, and is reused while that does not change.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.sparse.csgraph

from dda_fenicsx.sparse_products import matvec

if TYPE_CHECKING:
    from dda_fenicsx.condensation.factorization import SparseCholesky
    from dda_fenicsx.condensation.rigid_modes import RigidModeSolver

SMALL_BLOCK_SIZE = 6
"""The largest block inverted in the stack: a DDA block's 6 dofs (a rigid body has 3)."""

BLOCK_DIAGONAL = "block-diagonal"
"""The :attr:`BlockDiagonalInverse.solver_type` when every block is small."""


@dataclass(eq=False)
class BlockGroup:
    """The small blocks of one size k of A on the free dofs.

    Attributes:
        dofs: (B, k) the free dofs of each block, in increasing order.
        gather: (B k k,) the position of each block entry in A's CSR data (A.nnz: a
            structural zero).
    """

    dofs: npt.NDArray[np.int64]
    gather: npt.NDArray[np.int64]


@dataclass(eq=False)
class BlockPattern:
    """The block structure of A on the free dofs, which depends only on A's sparsity.

    Attributes:
        indptr: A's CSR row pointers (to recognize the same pattern).
        indices: A's CSR column indices.
        labels: The block of each free dof (0, 1, ...; a body, or a connected part of one).
        groups: The small blocks (at most :data:`SMALL_BLOCK_SIZE` dofs), one group per size.
        large: The free dofs of the larger blocks (the FE bodies), in increasing order.
        inverse_indptr: CSR row pointers of the small blocks' inverse (n x n).
        inverse_indices: Its column indices.
        inverse_order: Position in the stacked inverses of each of its CSR entries.
    """

    indptr: npt.NDArray[np.int32]
    indices: npt.NDArray[np.int32]
    labels: npt.NDArray[np.int64]
    groups: list[BlockGroup]
    large: npt.NDArray[np.int64]
    inverse_indptr: npt.NDArray[np.int64]
    inverse_indices: npt.NDArray[np.int64]
    inverse_order: npt.NDArray[np.int64]

    def matches(self, A_free: scipy.sparse.csr_matrix) -> bool:
        """True if A on the free dofs has this pattern (its blocks are the same)."""
        return bool(
            np.array_equal(A_free.indptr, self.indptr)
            and np.array_equal(A_free.indices, self.indices)
        )

    @property
    def all_small(self) -> bool:
        """True if every block is small (no FE body's block to factorize)."""
        return not self.large.size


def block_labels(
    A_free: scipy.sparse.csr_matrix, dof_body: npt.NDArray[np.int64] | None = None
) -> npt.NDArray[np.int64]:
    """Return the block of each free dof: its body, or the connected part of A it is in.

    ``dof_body`` is used when A couples no two bodies (checked on A's entries); otherwise,
    or without it, the blocks are the connected components of A's graph.
    """
    if dof_body is not None and len(dof_body) == A_free.shape[0]:
        rows = np.repeat(np.arange(A_free.shape[0]), np.diff(A_free.indptr))
        if np.array_equal(dof_body[rows], dof_body[A_free.indices]):
            return np.unique(dof_body, return_inverse=True)[1].astype(np.int64)
    _, labels = scipy.sparse.csgraph.connected_components(A_free, directed=False)
    return labels.astype(np.int64)


def block_pattern(
    A_free: scipy.sparse.csr_matrix,
    dof_body: npt.NDArray[np.int64] | None = None,
    large: npt.NDArray[np.int64] | None = None,
) -> BlockPattern:
    """Find the blocks of A on the free dofs (see :func:`block_labels`) and index them.

    Args:
        A_free: A on the free dofs, CSR with sorted indices and no duplicates (as
            :func:`prepared` returns it).
        dof_body: The body of each free dof, or None.
        large: Free dofs whose blocks are taken as larger ones whatever their size
            (solved by a given factorization, e.g. the floating FE bodies of a
            :class:`~dda_fenicsx.condensation.RigidModeSolver`), or None.
    """
    n = A_free.shape[0]
    labels = block_labels(A_free, dof_body)
    true_sizes = np.bincount(labels, minlength=int(labels.max(initial=-1)) + 1)
    sizes = true_sizes.copy()
    if large is not None and len(large):
        sizes[labels[large]] = SMALL_BLOCK_SIZE + 1
    order = np.argsort(labels, kind="stable")  # the dofs block by block, increasing
    starts = np.concatenate([[0], np.cumsum(true_sizes)])
    local = np.empty(n, dtype=np.int64)
    local[order] = np.arange(n) - np.repeat(starts[:-1], true_sizes)
    rows = np.repeat(np.arange(n), np.diff(A_free.indptr))
    columns = A_free.indices.astype(np.int64)
    groups = []
    inverse_rows, inverse_columns = [], []
    for k in range(1, SMALL_BLOCK_SIZE + 1):  # one group per block size, at most six
        blocks = np.flatnonzero(sizes == k)
        if not blocks.size:
            continue
        dofs = order[starts[blocks][:, None] + np.arange(k)]  # (B, k)
        number = np.full(len(sizes), -1, dtype=np.int64)
        number[blocks] = np.arange(blocks.size)
        block_of_entry = number[labels[rows]]
        entries = np.flatnonzero(block_of_entry >= 0)
        gather = np.full(blocks.size * k * k, A_free.nnz, dtype=np.int64)
        gather[
            block_of_entry[entries] * k * k + local[rows[entries]] * k + local[columns[entries]]
        ] = entries
        groups.append(BlockGroup(dofs, gather))
        inverse_rows.append(np.repeat(dofs, k, axis=1).ravel())
        inverse_columns.append(np.tile(dofs, (1, k)).ravel())
    large = np.flatnonzero(sizes[labels] > SMALL_BLOCK_SIZE).astype(np.int64)
    if groups:
        inverse_row = np.concatenate(inverse_rows)
        inverse_column = np.concatenate(inverse_columns)
    else:
        inverse_row = inverse_column = np.zeros(0, dtype=np.int64)
    inverse_order = np.lexsort((inverse_column, inverse_row))
    counts = np.bincount(inverse_row, minlength=n)
    return BlockPattern(
        A_free.indptr.copy(),
        A_free.indices.copy(),
        labels,
        groups,
        large,
        np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        inverse_column[inverse_order],
        inverse_order,
    )


def prepared(A_free: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
    """A as CSR with sorted indices and summed duplicates (the form the pattern indexes)."""
    A_free = scipy.sparse.csr_matrix(A_free)
    if not A_free.has_canonical_format:
        A_free = A_free.copy()
        A_free.sum_duplicates()  # also sorts the indices
    return A_free


class BlockDiagonalInverse:
    """A^{-1} of a block-diagonal A: the small blocks inverted, the FE bodies factorized.

    The small blocks B (at most :data:`SMALL_BLOCK_SIZE` dofs: rigid bodies, DDA blocks)
    are symmetrized from their upper triangle, as a Cholesky factorization reads A, and
    inverted in one stack per block size (the inverses symmetrized too); the larger
    blocks (FE bodies) are factorized together by
    :class:`~dda_fenicsx.condensation.SparseCholesky`, or solved by ``factor``, a
    factorization of all of A on the free dofs (then only its rows of the
    larger blocks are used).

    Args:
        A_free: A on the free dofs.
        dof_body: The body of each free dof, or None (the blocks are A's connected parts).
        factor: A factorization of A on the free dofs for the larger blocks, or None.
        pattern: The block pattern of an earlier A to reuse if A's pattern is the same.
        large_factor: A factorization of an earlier A's larger blocks to refactorize
            in place when their pattern is the same
            (:meth:`~dda_fenicsx.condensation.SparseCholesky.refactorize`), or None.
        petsc_options: :class:`~dda_fenicsx.condensation.SparseCholesky`'s PETSc options.
        petsc_options_prefix: Its options prefix.

    Raises:
        numpy.linalg.LinAlgError: If a small block is singular.
    """

    def __init__(
        self,
        A_free: scipy.sparse.spmatrix,
        dof_body: npt.NDArray[np.int64] | None = None,
        *,
        factor: SparseCholesky | RigidModeSolver | None = None,
        pattern: BlockPattern | None = None,
        large_factor: SparseCholesky | None = None,
        petsc_options: Mapping[str, Any] | None = None,
        petsc_options_prefix: str | None = None,
    ) -> None:
        from dda_fenicsx.condensation.factorization import SparseCholesky

        A_free = prepared(A_free)
        self.shape = A_free.shape
        if pattern is None or not pattern.matches(A_free):
            pattern = block_pattern(A_free, dof_body)
        self.pattern = pattern
        data = np.append(A_free.data, 0.0)
        inverses = []
        for group in pattern.groups:
            k = group.dofs.shape[1]
            blocks = data[group.gather].reshape(-1, k, k)
            upper = np.triu(blocks)
            blocks = upper + np.swapaxes(np.triu(blocks, 1), 1, 2)
            inverse = np.linalg.inv(blocks)
            inverses.append((0.5 * (inverse + np.swapaxes(inverse, 1, 2))).ravel())
        self.block_inverses = [
            inverse.reshape(-1, group.dofs.shape[1], group.dofs.shape[1])
            for group, inverse in zip(pattern.groups, inverses, strict=True)
        ]
        """The inverses of the small blocks, one (B, k, k) stack per group."""
        stacked = np.concatenate(inverses) if inverses else np.zeros(0)
        self.inverse = scipy.sparse.csr_matrix(
            (stacked[pattern.inverse_order], pattern.inverse_indices, pattern.inverse_indptr),
            shape=self.shape,
        )
        """The small blocks' inverse (sparse, block diagonal; zero rows on larger blocks)."""
        self.full_factor = factor
        self.large_factor: SparseCholesky | None = None
        if pattern.large.size and factor is None:
            large = pattern.large
            block = A_free[large][:, large].tocsr()
            if large_factor is not None and large_factor.refactorize(block):
                self.large_factor = large_factor
            else:
                self.large_factor = SparseCholesky(
                    block, petsc_options=petsc_options, petsc_options_prefix=petsc_options_prefix
                )

    @property
    def _large_solver(self) -> SparseCholesky | RigidModeSolver | None:
        return self.full_factor if self.full_factor is not None else self.large_factor

    @property
    def solver_type(self) -> str:
        """``"block-diagonal"``, or with FE bodies e.g. ``"block-diagonal + mumps"``."""
        large = self._large_solver
        return BLOCK_DIAGONAL if large is None else f"{BLOCK_DIAGONAL} + {large.solver_type}"

    @property
    def backend(self) -> str:
        """``"block-diagonal"``, or with FE bodies e.g. ``"block-diagonal + mumps"``."""
        large = self._large_solver
        return BLOCK_DIAGONAL if large is None else f"{BLOCK_DIAGONAL} + {large.backend}"

    @property
    def factor_type(self) -> str:
        """``"inverse"`` (the blocks inverted), or with FE bodies that of their factorization."""
        large = self._large_solver
        return "inverse" if large is None else getattr(large, "factor_type", "cholesky")

    def _solve_large(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """A^{-1} b on the larger blocks' dofs, for b given on those dofs."""
        large = self.pattern.large
        if self.full_factor is not None:
            full = np.zeros((self.shape[0], *b.shape[1:]))
            full[large] = b
            return self.full_factor.solve(full)[large]
        assert self.large_factor is not None
        return self.large_factor.solve(b)

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return A^{-1} b for a vector or a dense matrix of columns."""
        b = np.asarray(b, dtype=float)
        x = matvec(self.inverse, b)  # a dense matrix of columns: SciPy's product
        large = self.pattern.large
        if large.size:
            x[large] = self._solve_large(b[large])
        return x

    def solve_sparse(self, B: scipy.sparse.spmatrix) -> scipy.sparse.csc_matrix:
        """Return A^{-1} B for a sparse B, sparse: only the rows of the blocks B touches.

        A column's larger-block rows are solved only if the column has entries there,
        and kept only on the blocks the column touches (A^{-1} is block diagonal).
        """
        B = scipy.sparse.csc_matrix(B)
        result = (self.inverse @ B).tocsc()
        large = self.pattern.large
        if not large.size or not B.shape[1]:
            return result
        B_large = B[large].tocsc()
        columns = np.flatnonzero(np.diff(B_large.indptr))
        if not columns.size:
            return result
        B_large = B_large[:, columns]
        solved = self._solve_large(B_large.toarray())
        labels = np.unique(self.pattern.labels[large], return_inverse=True)[1]
        touched = scipy.sparse.csc_matrix(
            (
                np.ones(B_large.nnz, dtype=bool),
                labels[B_large.indices],
                B_large.indptr,
            ),
            shape=(int(labels.max()) + 1, columns.size),
        ).toarray()  # (larger blocks x columns): the column touches the block
        keep = touched[labels]
        rows, positions = np.nonzero(keep)
        part = scipy.sparse.csc_matrix(
            (solved[rows, positions], (large[rows], columns[positions])), shape=B.shape
        )
        return (result + part).tocsc()
