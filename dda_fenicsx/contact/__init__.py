"""Contact pairs and contact force elements (docs/method.md, section 4, paper eq. 11-16).

A contact pair joins a *point* of one body (a boundary node, or a convex corner) to a
*segment* (a boundary facet) of another body, in the configuration at the start of the
increment. The modules, in the order an increment uses them:

* :mod:`~dda_fenicsx.contact.topology`: the boundary facets and points of every body
  (:class:`BoundaryTopology`, fixed for a mesh) and the shape functions along a segment;
* :mod:`~dda_fenicsx.contact.boundary`: that boundary at the current coordinates (facet
  and point normals, convex corners);
* :mod:`~dda_fenicsx.contact.search`: the geometric search of the point-segment pairs
  (:func:`search_pairs`, :class:`ContactSearch`), vectorized over the whole model with
  :mod:`~dda_fenicsx.contact.broad_phase` and :mod:`~dda_fenicsx.contact.narrow_phase`
  (:mod:`~dda_fenicsx.contact.search_reference`: the same search one body pair at a
  time), and the overlap checks (:mod:`~dda_fenicsx.contact.overlap`);
* :mod:`~dda_fenicsx.contact.tributary`: the contact length each pair represents;
* :mod:`~dda_fenicsx.contact.properties`: the joint strengths and compliances of each pair
  (:class:`PairProperties`);
* :mod:`~dda_fenicsx.contact.pairs`: the pairs of an increment (:class:`ContactPairs`) and
  their states (:class:`PairState`);
* :mod:`~dda_fenicsx.contact.force_elements`: the contact force element operators G, C_R,
  H, M^c and K^fc (:func:`contact_force_elements`; C_R of any G by :func:`work_conjugate`).
"""

from dda_fenicsx.contact.boundary import BoundaryGeometry
from dda_fenicsx.contact.force_elements import (
    ContactForceElements,
    contact_force_elements,
    work_conjugate,
)
from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.contact.pairs import ContactPairs, PairState, gap_resolution
from dda_fenicsx.contact.properties import PairProperties, pair_properties
from dda_fenicsx.contact.search import ContactSearch, search_pairs
from dda_fenicsx.contact.topology import BoundaryTopology, facet_shape_functions

__all__ = [
    "BoundaryGeometry",
    "BoundaryTopology",
    "ContactForceElements",
    "ContactPairs",
    "ContactSearch",
    "PairProperties",
    "PairState",
    "PairTable",
    "contact_force_elements",
    "facet_shape_functions",
    "gap_resolution",
    "pair_properties",
    "search_pairs",
    "work_conjugate",
]
