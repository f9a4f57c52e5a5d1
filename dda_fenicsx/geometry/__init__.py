"""Gmsh helpers for common multi-block layouts (2D, metres, y up, gravity along -y).

Every helper builds its geometry and a 2D triangle mesh in a fresh gmsh model
and leaves that model meshed as gmsh's current model. It returns a
:class:`Layout` that names the bodies and boundary parts; the mesh itself
stays in gmsh, from where ``dolfinx.io.gmsh.model_to_mesh`` (or
:meth:`Layout.write` and a ``.msh`` reader) takes it, or :meth:`Layout.to_model`
builds a :class:`dda_fenicsx.Model` from it.

Conventions, shared by all helpers:

* One physical surface (dim 2) per body, named by the body, with tags
  ``1 .. m`` in the order of :attr:`Layout.bodies`.
* Physical curves (dim 1) named ``"<body>_<side>"`` (``"base_top"``,
  ``"block3_bottom"``, ``"<polygon>_side2"``, ...) with tags ``m + 1, m + 2, ...``
  in the order of :attr:`Layout.boundaries`, so a tag names one group in
  either dimension. Every boundary curve of every body is in exactly one of
  them, so the facet tags cover all exterior facets.
* Bodies never share gmsh entities or mesh nodes: each is built from its
  own points and curves (no fragment, no coherence), so two bodies touching
  along a line have two distinct curves and two distinct rows of nodes there.
* ``conforming=True``: the nodes of the two sides of every interface
  coincide. An edge is split at the corners of the bodies that touch it, and
  the two coinciding segments get the same number of uniformly spaced nodes.
* ``conforming=False``: the interface nodes are non-matching. The upper body
  of a layout is meshed :data:`NONMATCHING_RATIO` times finer than the one
  below, and the node counts of touching edges are adjusted until no node
  lies within 2 % of a node spacing of a node of the other body, except where
  two corners of the bodies coincide geometrically (e.g. the corners of two
  equally wide blocks of a stack).
* ``mesh_order`` is the geometry order of the triangles (1 or 2; contact needs
  1). It is not the displacement degree, which :meth:`Layout.to_model` takes.
  The former keyword ``degree`` of the helpers still works for one release,
  with a :class:`DeprecationWarning`.

Modules: :mod:`~dda_fenicsx.geometry.layout` (the :class:`Layout`),
:mod:`~dda_fenicsx.geometry.checks` (input checks),
:mod:`~dda_fenicsx.geometry.segments` (interfaces, split edges, node counts),
:mod:`~dda_fenicsx.geometry.spatial` (the grid index of boxes they use),
:mod:`~dda_fenicsx.geometry.meshing` (gmsh models of polygonal bodies),
:mod:`~dda_fenicsx.geometry.gmsh_mesh` (the DOLFINx mesh and tags of a gmsh model),
:mod:`~dda_fenicsx.geometry.tags` (cell tags grouped by body), and the
layouts in :mod:`~dda_fenicsx.geometry.blocks`, :mod:`~dda_fenicsx.geometry.masonry`,
:mod:`~dda_fenicsx.geometry.cylinder` and :mod:`~dda_fenicsx.geometry.footing`.
"""

from dda_fenicsx.geometry.blocks import (
    block_on_base,
    blocks_on_incline,
    polygons,
    rectangles,
    stack,
)
from dda_fenicsx.geometry.cylinder import cylinder_on_block
from dda_fenicsx.geometry.footing import strip_footing
from dda_fenicsx.geometry.layout import NONMATCHING_RATIO, Layout
from dda_fenicsx.geometry.masonry import brick_wall, voussoir_arch

__all__ = [
    "NONMATCHING_RATIO",
    "Layout",
    "block_on_base",
    "blocks_on_incline",
    "brick_wall",
    "cylinder_on_block",
    "polygons",
    "rectangles",
    "stack",
    "strip_footing",
    "voussoir_arch",
]
