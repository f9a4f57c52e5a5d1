"""Analysis drivers: static analysis over load increments, Newmark dynamics.

Both run the same increment pipeline (:class:`~dda_fenicsx.analysis.pipeline.IncrementalAnalysis`)
over an explicit :class:`AnalysisState`.
"""

from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.errors import AnalysisError

from .dynamic import ENERGY_KEYS, DynamicAnalysis, RayleighDamping
from .equilibrium import (
    EXTRAPOLATION_ALIGNMENT,
    PLATEAU_RATIO,
    PSEUDO_INERTIA,
    RETRY_INERTIA,
    ROUND_OFF_FLOOR,
)
from .incline import settle_on_incline
from .limit import MAX_HALVINGS, MECHANISM_JUMP, MECHANISM_STIFFNESS, ZERO_BRACKET
from .outcomes import IncrementFailure, LCPFailure, LimitReached, StepFailure
from .pipeline import IncrementalAnalysis
from .state import AnalysisState
from .static import StaticAnalysis
from .supports import rigid_modes

__all__ = [
    "ENERGY_KEYS",
    "EXTRAPOLATION_ALIGNMENT",
    "MAX_HALVINGS",
    "MECHANISM_JUMP",
    "MECHANISM_STIFFNESS",
    "PLATEAU_RATIO",
    "PSEUDO_INERTIA",
    "RETRY_INERTIA",
    "ROUND_OFF_FLOOR",
    "ZERO_BRACKET",
    "AnalysisError",
    "AnalysisState",
    "DynamicAnalysis",
    "IncrementFailure",
    "IncrementalAnalysis",
    "LCPFailure",
    "LimitReached",
    "PairTable",
    "RayleighDamping",
    "StaticAnalysis",
    "StepFailure",
    "rigid_modes",
    "settle_on_incline",
]
