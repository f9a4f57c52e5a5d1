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

from dda_fenicsx import elements, materials  # noqa: E402
from dda_fenicsx.materials import Elastic  # noqa: E402

__version__ = "0.1.0.dev0"

__all__ = [
    "Elastic",
    "elements",
    "materials",
]
