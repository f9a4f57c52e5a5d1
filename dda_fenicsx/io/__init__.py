"""Output: time series for ParaView written as a run goes, and contact results as DOLFINx objects.

- :class:`ResultsWriter` (:mod:`~dda_fenicsx.io.writers`): ADIOS2/VTX time series of the
  displacement (P1 or P2, natively), velocity and stress, each step in its own
  configuration at the physical time or load factor, appended so that a killed run stays
  readable up to its last completed step; the contact points as a PVD series
  (:mod:`~dda_fenicsx.io.contact_series`), replaced atomically; optionally an XDMF file.
- :mod:`~dda_fenicsx.io.contact_fields`: the pair states as facet meshtags and the contact
  pressure and shear as a function on the contact boundary (a boundary submesh), for a
  user's own forms and writers.
"""

from dda_fenicsx.io.contact_fields import (
    ContactBoundary,
    contact_boundary,
    contact_stress,
    pair_state_tags,
)
from dda_fenicsx.io.contact_series import ContactPointSeries
from dda_fenicsx.io.writers import ResultsWriter, configuration

__all__ = [
    "ContactBoundary",
    "ContactPointSeries",
    "ResultsWriter",
    "configuration",
    "contact_boundary",
    "contact_stress",
    "pair_state_tags",
]
