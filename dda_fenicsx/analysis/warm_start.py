"""Lemke warm starts: the basis of the last LCP, kept per pair key and yield plane.

The basis of an increment's LCP is stored by pair identity (point dof, segment body) and
plane id, and the next increment's LCP starts from the stored entries of the pairs and
planes it shares with it (step 4 of docs/method.md, section 5.3): an unchanged contact
state needs no pivot. With nothing stored (the first increment), the force-based LCP
starts from its closed pairs sticking, the independent part of them
(:func:`~dda_fenicsx.condensation.sticking_basis.sticking_basis`).
"""

from __future__ import annotations

import numpy as np

from dda_fenicsx.condensation import CondensedSystem, ForceCondensedSystem, sticking_basis
from dda_fenicsx.contact import ContactPairs, gap_resolution
from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.lcp import LCPBasis

from .parts import AnalysisParts


class WarmStart(AnalysisParts):
    """The warm-start bases of an analysis (a part of IncrementalAnalysis)."""

    def _warm_basis(
        self, pairs: ContactPairs, system: CondensedSystem, stored: PairTable | None = None
    ) -> LCPBasis | None:
        """The stored basis of the pairs (by pair key) and yield planes (by id), or None.

        A pair's stored entries are used only if they belong to the same condensation
        (3 unknowns per pair in the paper's, 4 in the force-based one). ``stored`` is the
        table of pair bases to use (default: the state's increment basis, with the plastic
        planes' one; another table, e.g. the contact-stabilized predictor's, has no planes).
        With nothing stored, a force-based system starts from the closed-and-sticking
        basis of its independent pair directions (:meth:`_sticking_basis`).
        """
        if stored is None:
            stored, stored_planes = self.state.basis, self.state.plastic_basis
        else:
            stored_planes = {}
        if not len(stored) and not stored_planes:
            return self._sticking_basis(pairs, system)
        width = system.unknowns_per_pair
        if stored.width == width:
            active = stored.lookup(pairs.key, False)
        else:
            active = np.zeros((len(pairs), width), dtype=bool)
        planes = system.planes
        plastic = np.array([stored_planes.get(int(p), False) for p in planes], dtype=bool)
        return LCPBasis(np.concatenate([active.ravel(), plastic]))

    def _sticking_basis(self, pairs: ContactPairs, system: CondensedSystem) -> LCPBasis | None:
        """The closed-and-sticking start of a force-based LCP (None for the paper's).

        A pair is closed if its gap is within the gaps' resolution
        (:func:`~dda_fenicsx.contact.gap_resolution`).
        """
        if not isinstance(system, ForceCondensedSystem) or not len(pairs):
            return None
        closed = pairs.gap <= gap_resolution(self.model.mesh.geometry.x)
        return sticking_basis(
            system.G_free,
            closed,
            self.generalized.body_of_dof[self.free],
            np.column_stack([pairs.point_body, pairs.segment_body]),
            pairs.tributary,
            system.unknowns_per_pair,
            self.generalized.strain_dofs[self.free],
        )

    def _store_basis(
        self, pairs: ContactPairs, system: CondensedSystem, basis: LCPBasis | None
    ) -> None:
        """Keep the LCP basis per pair key and plane id, to warm-start the next solve."""
        self.state.basis, self.state.plastic_basis = self._basis_table(pairs, system, basis), {}
        if basis is None:
            return
        planes = system.planes
        count = system.unknowns_per_pair * len(pairs)
        self.state.plastic_basis = {
            int(p): bool(a) for p, a in zip(planes, basis.active[count:], strict=True) if a
        }

    @staticmethod
    def _basis_table(
        pairs: ContactPairs, system: CondensedSystem, basis: LCPBasis | None
    ) -> PairTable:
        """The pairs' part of an LCP basis as a table by pair key (empty without a basis)."""
        width = system.unknowns_per_pair
        if basis is None:
            return PairTable.empty(bool, width)
        count = width * len(pairs)
        return PairTable(pairs.key, basis.active[:count].reshape(-1, width))
