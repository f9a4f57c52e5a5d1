"""dda-fenicsx: discontinuous deformation analysis of multi-body systems for FEniCSx.

The method is Li, Feng, Luan & Wang (2004): rigid, elastic and elasto-plastic
bodies in frictional contact, with contact and plasticity condensed into one
linear complementarity problem (LCP) per increment and solved by the bundled
Lemke routine (:func:`dda_fenicsx.lcp.lemke`).

Import order matters for the DOLFINx PyPI wheel: ``mpi4py`` is imported
before ``dolfinx``; this package does that for you.
"""

from dda_fenicsx._compat import import_dolfinx as _import_dolfinx

_import_dolfinx()

from dda_fenicsx import (  # noqa: E402
    analysis,
    condensation,
    contact,
    dynamics,
    elements,
    errors,
    generalized,
    geometry,
    lcp,
    materials,
    model,
    plasticity,
    plot,
    results,
)
from dda_fenicsx.analysis import AnalysisState, LimitReached, StaticAnalysis  # noqa: E402
from dda_fenicsx.contact import PairState, contact_force_elements, search_pairs  # noqa: E402
from dda_fenicsx.dynamics import DynamicAnalysis, RayleighDamping  # noqa: E402
from dda_fenicsx.errors import AnalysisError, DDAError  # noqa: E402
from dda_fenicsx.lcp import LCPResult, LCPStatus, lemke, read_siconos  # noqa: E402
from dda_fenicsx.materials import Elastic, Joint, MohrCoulomb  # noqa: E402
from dda_fenicsx.model import Model  # noqa: E402
from dda_fenicsx.results import ContactResults, IncrementResult  # noqa: E402

__version__ = "0.1.0.dev0"

__all__ = [
    "AnalysisError",
    "AnalysisState",
    "ContactResults",
    "DDAError",
    "DynamicAnalysis",
    "Elastic",
    "IncrementResult",
    "Joint",
    "LCPResult",
    "LCPStatus",
    "LimitReached",
    "Model",
    "MohrCoulomb",
    "PairState",
    "RayleighDamping",
    "StaticAnalysis",
    "analysis",
    "condensation",
    "contact",
    "contact_force_elements",
    "dynamics",
    "elements",
    "errors",
    "generalized",
    "geometry",
    "lcp",
    "lemke",
    "materials",
    "model",
    "plasticity",
    "plot",
    "read_siconos",
    "results",
    "search_pairs",
]
