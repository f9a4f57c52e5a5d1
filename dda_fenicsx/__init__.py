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
    io,
    lcp,
    loads,
    materials,
    model,
    plasticity,
    plot,
    results,
)
from dda_fenicsx.analysis import (  # noqa: E402
    AnalysisState,
    DynamicAnalysis,
    LCPFailure,
    LimitReached,
    RayleighDamping,
    StaticAnalysis,
)
from dda_fenicsx.condensation import RedundantContactError  # noqa: E402
from dda_fenicsx.contact import PairState, contact_force_elements, search_pairs  # noqa: E402
from dda_fenicsx.errors import AnalysisError, DDAError  # noqa: E402
from dda_fenicsx.geometry import Layout  # noqa: E402
from dda_fenicsx.lcp import LCPError, LCPResult, LCPStatus, lemke, read_siconos  # noqa: E402
from dda_fenicsx.materials import Elastic, Joint, MohrCoulomb  # noqa: E402
from dda_fenicsx.model import Model  # noqa: E402
from dda_fenicsx.plot import plot_result  # noqa: E402
from dda_fenicsx.results import ContactResults, IncrementResult  # noqa: E402

__version__ = "0.1.0.dev0"

__all__ = [
    # analyses and their state
    "StaticAnalysis",
    "DynamicAnalysis",
    "RayleighDamping",
    "AnalysisState",
    "LimitReached",
    # model
    "Model",
    "Elastic",
    "MohrCoulomb",
    "Joint",
    "Layout",
    # results
    "IncrementResult",
    "ContactResults",
    "PairState",
    "plot_result",
    # the method's pieces
    "search_pairs",
    "contact_force_elements",
    "lemke",
    "LCPResult",
    "LCPStatus",
    "read_siconos",
    # errors: every failure while an analysis runs is a DDAError
    "DDAError",
    "AnalysisError",
    "LCPFailure",
    "LCPError",
    "RedundantContactError",
    # modules
    "analysis",
    "condensation",
    "contact",
    "dynamics",
    "elements",
    "errors",
    "generalized",
    "geometry",
    "io",
    "lcp",
    "loads",
    "materials",
    "model",
    "plasticity",
    "plot",
    "results",
]
