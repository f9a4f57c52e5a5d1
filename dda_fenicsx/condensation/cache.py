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
  solved with it are gone.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from dda_fenicsx.condensation.block_inverse import BlockPattern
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
    """

    blocks: BlockPattern | None = None
    delassus: DelassusPattern | None = None
    basic_delassus: DelassusPattern | None = None
    factorization: SparseCholesky | None = None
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

    def clear(self) -> None:
        """Forget everything (the next condensation starts afresh)."""
        self.blocks = self.delassus = self.basic_delassus = self.factorization = None
        self._holders = []
