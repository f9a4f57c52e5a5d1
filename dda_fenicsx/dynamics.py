"""Newmark dynamics of multi-body systems (the module of :class:`DynamicAnalysis`).

The driver lives in :mod:`dda_fenicsx.analysis.dynamic`, beside the static one, on the
same increment pipeline; this module keeps its public names at their documented place.
"""

from dda_fenicsx.analysis.dynamic import (
    ENERGY_KEYS,
    NEWMARK_SCHEMES,
    DynamicAnalysis,
    RayleighDamping,
)
from dda_fenicsx.analysis.impact import frictionless
from dda_fenicsx.analysis.incline import settle_on_incline

__all__ = [
    "ENERGY_KEYS",
    "NEWMARK_SCHEMES",
    "DynamicAnalysis",
    "RayleighDamping",
    "frictionless",
    "settle_on_incline",
]
