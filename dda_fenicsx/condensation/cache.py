"""What a condensation keeps for the next increment: patterns and the FE factorization.

In an analysis the pairs, and so the patterns of G and W, often stay the same from one
increment to the next, and A's pattern always does. A :class:`CondensationCache` passed
to :func:`~dda_fenicsx.condensation.condense_force_based` (or
:func:`~dda_fenicsx.condensation.condense`) keeps what depends only on these patterns,
and each is rebuilt when its pattern changes (compared entry by entry):

- the block structure of A (:class:`~dda_fenicsx.condensation.block_inverse.BlockPattern`);
- the incidences of G's rows on the blocks and the slots of W
  (:class:`~dda_fenicsx.condensation.delassus.DelassusPattern`), and those of the basic
  rows of a warm basis (:func:`~dda_fenicsx.condensation.solve_basis`);
- the PETSc factorization of the FE bodies' part of A (or of all of A): its matrix, KSP
  and PC, configured once, refactorized numerically only
  (:meth:`~dda_fenicsx.condensation.SparseCholesky.refactorize`) once the systems that
  solved with it are gone;
- the inverse of an A of small blocks only (rigid bodies, DDA blocks), reused while A is
  the same matrix object on the same free dofs (a dynamic analysis of rigid blocks
  without damping: A = a M with the invariant mass,
  :class:`~dda_fenicsx.sparse_products.LinearCombination`).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from dda_fenicsx.condensation.block_inverse import BlockDiagonalInverse, BlockPattern
    from dda_fenicsx.condensation.delassus import DelassusPattern
    from dda_fenicsx.condensation.factorization import SparseCholesky


@dataclass(eq=False)
class CondensationCache:
    """The patterns and the factorization of the last condensation made with this cache.

    The factorization is refactorized in place only while no system condensed with it
    is still alive (held by weak references): a system kept meanwhile keeps its
    factorization, and the next condensation factorizes anew. Use one cache for one
    sequence of increments (e.g. an analysis' increments).

    Attributes:
        blocks: The block structure of A on the free dofs, or None.
        delassus: The incidences of G's rows on the blocks and W's slots, or None.
        basic_delassus: The same for the basic rows of the last warm basis, or None.
        factorization: The factorization of A's FE bodies (or of all of A), or None.
        inverse: ``(A, free, A^{-1})`` of the last A of small blocks only, or None.
    """

    blocks: BlockPattern | None = None
    delassus: DelassusPattern | None = None
    basic_delassus: DelassusPattern | None = None
    factorization: SparseCholesky | None = None
    inverse: tuple[Any, npt.NDArray[np.int64], BlockDiagonalInverse] | None = None
    _holders: list[weakref.ReferenceType[Any]] = field(default_factory=list, repr=False)

    def reusable_factorization(self) -> SparseCholesky | None:
        """The factorization to refactorize in place: None while a system still holds it."""
        if any(holder() is not None for holder in self._holders):
            return None
        return self.factorization

    def keep_factorization(self, factorization: SparseCholesky | None) -> None:
        """Keep a new factorization (the systems that held the previous one let go of)."""
        if factorization is not self.factorization:
            self._holders = []
        self.factorization = factorization

    def hold(self, system: Any) -> None:
        """Record a system that solves with the kept factorization (if it does)."""
        factor = getattr(system, "factor", None)
        uses = self.factorization is not None and (
            factor is self.factorization
            or getattr(factor, "large_factor", None) is self.factorization
        )
        if uses:
            alive = [holder for holder in self._holders if holder() is not None]
            self._holders = [*alive, weakref.ref(system)]

    def kept_inverse(self, A: Any, free: npt.NDArray[np.int64]) -> BlockDiagonalInverse | None:
        """The inverse kept for this very matrix A (same object) on the same free dofs."""
        if self.inverse is None or self.inverse[0] is not A:
            return None
        return self.inverse[2] if np.array_equal(self.inverse[1], free) else None

    def keep_inverse(
        self, A: Any, free: npt.NDArray[np.int64], inverse: BlockDiagonalInverse
    ) -> None:
        """Keep the inverse of A on the free dofs if A has small blocks only."""
        small = inverse.large_factor is None and inverse.full_factor is None
        self.inverse = (A, free.copy(), inverse) if small else None

    def clear(self) -> None:
        """Forget everything (the next condensation starts afresh)."""
        self.blocks = self.delassus = self.basic_delassus = self.factorization = None
        self.inverse = None
        self._holders = []
