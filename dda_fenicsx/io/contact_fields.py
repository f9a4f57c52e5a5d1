"""Contact results as DOLFINx objects: facet tags of the pair state, stresses on the boundary.

The pairs of an increment (:class:`dda_fenicsx.results.ContactResults`) are points; here
they are put on the mesh facets of their segments, so that they can be used in forms and
written by DOLFINx's writers:

* :func:`pair_state_tags`: facet meshtags (dimension tdim - 1) of the state of the pairs on
  each boundary facet that carries a pair's segment (:class:`PairState` values);
* :func:`contact_stress`: a function on the boundary submesh (:func:`contact_boundary`,
  ``dolfinx.mesh.create_submesh`` of the exterior facets) whose two components are the
  normal stress (contact pressure, compression-positive) and the shear stress (along the
  segment's tangent t = (-n_y, n_x)), in DG0 or P1.

Both need ``ContactResults.segment_facet`` (the mesh facet of each pair's segment).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt
import ufl
from dolfinx import fem, la
from dolfinx import mesh as dmesh

from dda_fenicsx.contact import PairState

if TYPE_CHECKING:
    from dda_fenicsx.model import Model
    from dda_fenicsx.results import ContactResults

__all__ = ["ContactBoundary", "contact_boundary", "contact_stress", "pair_state_tags"]


@dataclass(eq=False)
class ContactBoundary:
    """The exterior facets of a mesh as a submesh, where contact fields live.

    Attributes:
        mesh: The parent mesh.
        submesh: The submesh of the exterior facets (topological dimension tdim - 1).
        entity_map: ``dolfinx.mesh.EntityMap`` between the submesh cells and the parent
            facets (the entity map of mixed-dimensional forms).
        facets: (F,) parent facet of each submesh cell, in submesh cell order.
    """

    mesh: dmesh.Mesh
    submesh: dmesh.Mesh
    entity_map: dmesh.EntityMap
    facets: npt.NDArray[np.int32]

    def cells_of(self, facets: npt.ArrayLike) -> npt.NDArray[np.int32]:
        """Submesh cell of each parent facet (-1 for a facet not on the exterior boundary)."""
        facets = np.asarray(facets, dtype=np.int32)
        return np.asarray(self.entity_map.sub_topology_to_topology(facets, inverse=True))


def _mesh_of(mesh_or_model: dmesh.Mesh | Model) -> dmesh.Mesh:
    """The mesh of a model, or the mesh itself."""
    if isinstance(mesh_or_model, dmesh.Mesh):
        return mesh_or_model
    mesh = getattr(mesh_or_model, "mesh", None)
    if not isinstance(mesh, dmesh.Mesh):
        raise TypeError(
            f"expected a dolfinx.mesh.Mesh or a dda_fenicsx.Model, got "
            f"{type(mesh_or_model).__name__}"
        )
    return mesh


def _segment_facets(contacts: ContactResults, mesh: dmesh.Mesh) -> npt.NDArray[np.int32]:
    """``contacts.segment_facet``, checked against the mesh's facets."""
    if contacts.segment_facet is None:
        raise ValueError(
            "ContactResults.segment_facet is None: the pairs are not placed on mesh facets; "
            "build the ContactResults with segment_facet (the mesh facet of each pair's "
            "segment) to make contact fields"
        )
    facets = np.asarray(contacts.segment_facet, dtype=np.int64)
    if facets.shape != (len(contacts),):
        raise ValueError(
            f"ContactResults.segment_facet has shape {facets.shape}; it needs one facet per "
            f"pair, shape ({len(contacts)},)"
        )
    tdim = mesh.topology.dim
    mesh.topology.create_entities(tdim - 1)
    index_map = mesh.topology.index_map(tdim - 1)
    count = index_map.size_local + index_map.num_ghosts
    if len(facets) and (facets.min() < 0 or facets.max() >= count):
        raise ValueError(
            f"ContactResults.segment_facet has facets outside 0 .. {count - 1}, the mesh's "
            "local facets; pass mesh facet indices (not boundary-topology indices)"
        )
    return facets.astype(np.int32)


def contact_boundary(mesh_or_model: dmesh.Mesh | Model) -> ContactBoundary:
    """The exterior facets of the mesh as a submesh (fixed for a mesh: make it once).

    Args:
        mesh_or_model: The mesh, or a :class:`dda_fenicsx.Model`.

    Returns:
        The submesh, its entity map and its parent facets.
    """
    mesh = _mesh_of(mesh_or_model)
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    facets = dmesh.exterior_facet_indices(mesh.topology).astype(np.int32)
    submesh, entity_map, _, _ = dmesh.create_submesh(mesh, tdim - 1, facets)
    cells = np.arange(submesh.topology.index_map(tdim - 1).size_local, dtype=np.int32)
    parent = np.asarray(entity_map.sub_topology_to_topology(cells, inverse=False))
    return ContactBoundary(mesh=mesh, submesh=submesh, entity_map=entity_map, facets=parent)


def pair_state_tags(
    mesh_or_model: dmesh.Mesh | Model, contacts: ContactResults, *, name: str = "pair_state"
) -> dmesh.MeshTags:
    """Facet tags of the pair state on each facet that carries a pair's segment.

    A facet carrying several pairs takes the most active of their states: slip if one
    slips, else stick if one sticks, else open (the largest :class:`PairState` code).
    Facets carrying no pair are not tagged.

    Args:
        mesh_or_model: The mesh, or a :class:`dda_fenicsx.Model`.
        contacts: The pairs, with ``segment_facet``.
        name: Name of the tags (as written to files).

    Returns:
        Meshtags of dimension tdim - 1, values :class:`PairState` codes (int32).

    Raises:
        ValueError: If ``contacts.segment_facet`` is missing or not facets of the mesh.
    """
    mesh = _mesh_of(mesh_or_model)
    facets = _segment_facets(contacts, mesh)
    states = np.asarray(contacts.state, dtype=np.int32)
    if len(states) and (states.min() < min(PairState) or states.max() > max(PairState)):
        raise ValueError(f"pair states must be PairState codes {[int(s) for s in PairState]}")
    tagged, inverse = np.unique(facets, return_inverse=True)
    values = np.full(len(tagged), int(PairState.OPEN), dtype=np.int32)
    np.maximum.at(values, inverse, states)
    tags = dmesh.meshtags(mesh, mesh.topology.dim - 1, tagged, values)
    tags.name = name
    return tags


def _facet_lengths(mesh: dmesh.Mesh, facets: npt.NDArray[np.int32]) -> npt.NDArray[np.float64]:
    """Length of each facet (straight, from its end nodes) in the mesh's geometry."""
    nodes = dmesh.entities_to_geometry(mesh, mesh.topology.dim - 1, facets)
    x = mesh.geometry.x
    return np.linalg.norm(x[nodes[:, 1], :2] - x[nodes[:, 0], :2], axis=1)


def contact_stress(
    contacts: ContactResults,
    boundary: ContactBoundary | dmesh.Mesh | Model,
    *,
    degree: Literal[0, 1] = 0,
    name: str = "contact_stress",
) -> fem.Function:
    """Contact normal and shear stress on the exterior boundary, as a DOLFINx function.

    On each facet the stress is the pairs' force per facet length,

        (p_f, tau_f) = sum over the pairs on facet f of (p_k, tau_k), divided by L_f,

    with p_k, tau_k the pair forces (``normal_force``, ``shear_force``, per unit thickness)
    and L_f the facet length in the mesh's current geometry (to measure the facets in a
    result's configuration, call this inside
    ``dda_fenicsx.io.writers.configuration(mesh, result.coordinates)``). The integral of the
    DG0 field over the boundary is thus the total pair force. ``degree=1`` gives its lumped
    projection onto P1 (the vertex value is the length-weighted mean of the adjacent
    facets' values, zero-valued facets included). Facets without pairs are zero.

    Args:
        contacts: The pairs, with ``segment_facet``.
        boundary: A :class:`ContactBoundary` (make it once per mesh with
            :func:`contact_boundary`), or the mesh, or a :class:`dda_fenicsx.Model`.
        degree: 0 (DG0, per facet) or 1 (continuous P1).
        name: Name of the function.

    Returns:
        A function of value shape (2,) on ``boundary.submesh``: component 0 the normal
        stress (compression-positive), component 1 the shear stress (along the segment's
        t = (-n_y, n_x), on the segment body).

    Raises:
        ValueError: For a degree other than 0 or 1, a missing ``segment_facet``, or a
            segment facet not on the exterior boundary.
    """
    if degree not in (0, 1):
        raise ValueError(f"degree must be 0 (DG0) or 1 (P1), got {degree!r}")
    if not isinstance(boundary, ContactBoundary):
        boundary = contact_boundary(boundary)
    mesh = boundary.mesh
    facets = _segment_facets(contacts, mesh)
    cells = boundary.cells_of(facets)
    if np.any(cells < 0):
        raise ValueError(
            f"{int(np.sum(cells < 0))} pairs have a segment facet that is not an exterior "
            "facet of the mesh; segment_facet must hold exterior (boundary) facets"
        )
    space = fem.functionspace(boundary.submesh, ("DG", 0, (2,)))
    per_facet = fem.Function(space, name=name)
    forces = np.column_stack([contacts.normal_force, contacts.shear_force]).astype(float)
    totals = np.zeros((len(boundary.facets), 2))
    np.add.at(totals, cells, forces)
    lengths = _facet_lengths(mesh, boundary.facets)
    stress = totals / np.where(lengths > 0, lengths, 1.0)[:, None]
    dofs = space.dofmap.list[: len(boundary.facets), 0]
    per_facet.x.array.reshape(-1, 2)[dofs] = stress
    per_facet.x.scatter_forward()
    if degree == 0:
        return per_facet
    return _lumped_projection(per_facet, name)


def _lumped_projection(source: fem.Function, name: str) -> fem.Function:
    """The lumped L2 projection of a DG0 function onto P1: M_lumped^-1 (phi_i, f)."""
    submesh = source.function_space.mesh
    space = fem.functionspace(submesh, ("Lagrange", 1, (2,)))
    v = ufl.TestFunction(space)
    dx = ufl.Measure("dx", domain=submesh)
    weighted = fem.assemble_vector(fem.form(ufl.inner(source, v) * dx))
    mass = fem.assemble_vector(fem.form(ufl.inner(ufl.as_vector((1.0, 1.0)), v) * dx))
    for vector in (weighted, mass):
        vector.scatter_reverse(la.InsertMode.add)
        vector.scatter_forward()
    projected = fem.Function(space, name=name)
    positive = mass.array > 0
    projected.x.array[positive] = weighted.array[positive] / mass.array[positive]
    projected.x.scatter_forward()
    return projected
