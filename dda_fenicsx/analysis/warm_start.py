"""Lemke warm starts: the basis of the last LCP, kept per pair key and yield plane.

The basis of an increment's LCP is stored by pair identity (point dof, segment body) and
plane id, and the next increment's LCP starts from the stored entries of the pairs and
planes it shares with it (step 4 of docs/method.md, section 5.3): an unchanged contact
state needs no pivot.
"""

from __future__ import annotations

import numpy as np

from dda_fenicsx.condensation import CondensedSystem
from dda_fenicsx.contact import ContactPairs
from dda_fenicsx.lcp import LCPBasis

from .parts import AnalysisParts


class WarmStart(AnalysisParts):
    """The warm-start bases of an analysis (a part of IncrementalAnalysis)."""

    def _warm_basis(self, pairs: ContactPairs, system: CondensedSystem) -> LCPBasis | None:
        """The stored basis of the pairs (by pair key) and yield planes (by id), or None.

        A pair's stored entries are used only if they belong to the same condensation
        (3 unknowns per pair in the paper's, 4 in the force-based one).
        """
        stored, stored_planes = self.state.basis, self.state.plastic_basis
        if not stored and not stored_planes:
            return None
        width = system.unknowns_per_pair
        active = np.zeros((len(pairs), width), dtype=bool)
        for k, key in enumerate(map(tuple, pairs.key.tolist())):
            previous = stored.get(key)
            if previous is not None and previous.size == width:
                active[k] = previous
        planes = system.planes
        plastic = np.array([stored_planes.get(int(p), False) for p in planes], dtype=bool)
        return LCPBasis(np.concatenate([active.ravel(), plastic]))

    def _store_basis(
        self, pairs: ContactPairs, system: CondensedSystem, basis: LCPBasis | None
    ) -> None:
        """Keep the LCP basis per pair key and plane id, to warm-start the next solve."""
        if basis is None:
            self.state.basis, self.state.plastic_basis = {}, {}
            return
        planes = system.planes
        width = system.unknowns_per_pair
        count = width * len(pairs)
        contact = basis.active[:count].reshape(-1, width)
        self.state.basis = {
            tuple(key): contact[k].copy() for k, key in enumerate(pairs.key.tolist())
        }
        self.state.plastic_basis = {
            int(p): bool(a) for p, a in zip(planes, basis.active[count:], strict=True) if a
        }
