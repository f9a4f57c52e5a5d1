"""The DOLFINx mesh and tags of a meshed gmsh model, read in a few gmsh calls.

``dolfinx.io.gmsh.model_to_mesh`` asks gmsh for the entities of every physical group
one group at a time, and each such call scans the whole model: for the thousands of
groups of a block layout (one per body and per boundary part) the reading grows with
the square of the number of bodies. This reader takes the groups with their entities
in one call (``getPhysicalGroupsEntities``), the nodes in one call, and the elements
of each tagged entity (``getElementsByType``), so it is linear in the size of the
model. It gives the same mesh, cell tags, facet tags and physical names as
``model_to_mesh``: the elements are gathered in the same order (physical groups by
dimension and tag, their entities in order) before DOLFINx builds the mesh.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mpi4py import MPI

import numpy as np
import numpy.typing as npt
from dolfinx import mesh as dmesh

from dda_fenicsx._compat import gmsh_cell_permutation, gmsh_io, gmsh_ufl_domain


def _marked_elements(
    model: Any, dim: int, groups: list[tuple[int, list[int]]]
) -> dict[int, tuple[npt.NDArray[np.int64], npt.NDArray[np.int32], npt.NDArray[np.int64]]]:
    """Return per gmsh element type the (node tags - 1, group tag, element tag) of the groups.

    Args:
        model: ``gmsh.model``, its mesh current.
        dim: Dimension of the elements.
        groups: (group tag, entity tags) of the physical groups of dimension ``dim``.

    Returns:
        element type -> (nodes of each element, zero-based, one row per element; the
        group tag of each; the gmsh tag of each), in the order of the groups and their
        entities.
    """
    found: dict[int, tuple[Any, Any, Any]] = {}
    for element_type in model.mesh.getElementTypes(dim):
        num_nodes = int(model.mesh.getElementProperties(element_type)[3])
        nodes: list[npt.NDArray[np.uint64]] = []
        markers: list[npt.NDArray[np.int32]] = []
        tags: list[npt.NDArray[np.uint64]] = []
        for group, entities in groups:
            for entity in entities:
                element_tags, node_tags = model.mesh.getElementsByType(element_type, entity)
                nodes.append(node_tags)
                tags.append(element_tags)
                markers.append(np.full(len(element_tags), group, dtype=np.int32))
        if tags and sum(len(t) for t in tags):
            topology = np.concatenate(nodes).astype(np.int64).reshape(-1, num_nodes) - 1
            found[int(element_type)] = (
                topology,
                np.concatenate(markers),
                np.concatenate(tags).astype(np.int64),
            )
    return found


def _check_tagged_once(model: Any, tdim: int, cells: dict[int, tuple[Any, Any, Any]]) -> None:
    """Raise RuntimeError unless every cell of dimension ``tdim`` is in one physical group."""
    for element_type, element_tags in zip(*model.mesh.getElements(tdim)[:2], strict=True):
        if element_type not in cells:
            raise RuntimeError(
                f"All cells are expected to be tagged once; none found for {element_type}"
            )
        tagged = cells[element_type][2]
        if len(element_tags) != len(tagged):
            raise RuntimeError(
                "All cells are expected to be tagged once;"
                f"found: {len(tagged)}, expected: {len(element_tags)}"
            )
        if len(np.unique(tagged)) != len(tagged):
            raise RuntimeError("All cells are expected to be tagged once, found duplicates")


def _meshtags(
    mesh: dmesh.Mesh, dim: int, entities: npt.NDArray[np.int64], values: npt.NDArray[np.int32]
) -> dmesh.MeshTags:
    """Mesh tags of the entities of dimension ``dim`` given by their input node indices."""
    from dolfinx.graph import adjacencylist
    from dolfinx.io.utils import distribute_entity_data

    local_entities, local_values = distribute_entity_data(mesh, dim, entities, values)
    mesh.topology.create_connectivity(dim, mesh.topology.dim)
    return dmesh.meshtags_from_entities(
        mesh, dim, adjacencylist(local_entities), local_values.astype(np.int32, copy=False)
    )


def mesh_from_gmsh_model(model: Any, comm: MPI.Comm = MPI.COMM_WORLD, gdim: int = 2) -> Any:
    """Build the DOLFINx mesh, cell tags and facet tags of a meshed gmsh model.

    The cells are the elements of the highest dimension in a physical group; cell tags
    are the group tags of the cells, facet tags those of the elements of the physical
    groups one dimension lower. In parallel, ``dolfinx.io.gmsh.model_to_mesh`` is used.

    Args:
        model: ``gmsh.model`` with a mesh, the model current.
        comm: MPI communicator of the mesh.
        gdim: Geometric dimension of the mesh.

    Returns:
        ``dolfinx.io.gmsh.MeshData`` (mesh, cell_tags, facet_tags, ridge_tags and
        peak_tags None, physical_groups name -> (dim, tag)), as ``model_to_mesh``.

    Raises:
        RuntimeError: If the model has no physical groups or a cell is not in exactly one
            physical group.
    """
    io = gmsh_io()
    if comm.size > 1:
        return io.model_to_mesh(model, comm, 0, gdim=gdim)
    dim_tags, entities = model.getPhysicalGroupsEntities()
    if not dim_tags:
        raise RuntimeError("No 'physical groups' in gmsh mesh. Cannot continue.")
    physical_groups = {
        model.getPhysicalName(dim, tag): io.PhysicalGroup(dim, tag) for dim, tag in dim_tags
    }
    tdim = max(dim for dim, _ in dim_tags)
    by_dim: dict[int, list[tuple[int, list[int]]]] = {tdim: [], tdim - 1: []}
    for (dim, tag), members in zip(dim_tags, entities, strict=True):
        if dim in by_dim:
            by_dim[dim].append((tag, [entity for _, entity in members]))
    cells = _marked_elements(model, tdim, by_dim[tdim])
    _check_tagged_once(model, tdim, cells)
    if len(cells) != 1:
        return io.model_to_mesh(model, comm, 0, gdim=gdim)  # mixed cell types
    node_tags, coordinates, _ = model.mesh.getNodes()
    order = np.argsort(node_tags)
    if not np.array_equal(node_tags[order], np.arange(1, len(node_tags) + 1)):
        raise RuntimeError("the gmsh nodes are not numbered 1, 2, ..., n: renumber the mesh")
    x = coordinates.reshape(-1, 3)[order]
    ((cell_type, (topology, cell_values, _)),) = cells.items()
    domain = gmsh_ufl_domain(cell_type, gdim)
    permutation = gmsh_cell_permutation(domain, topology.shape[1])
    mesh = dmesh.create_mesh(comm, topology[:, permutation].copy(), domain, x[:, :gdim].copy())
    cell_tags = _meshtags(mesh, tdim, topology, cell_values)
    cell_tags.name = "cell_tags"
    facet_tags = None
    facets = _marked_elements(model, tdim - 1, by_dim[tdim - 1]) if tdim > 0 else {}
    if len(facets) == 1:
        ((_, (facet_topology, facet_values, _)),) = facets.items()
        facet_tags = _meshtags(mesh, tdim - 1, facet_topology, facet_values)
        facet_tags.name = "facet_tags"
    return io.MeshData(mesh, cell_tags, facet_tags, None, None, physical_groups)


def mesh_from_msh_file(path: str | Path, comm: MPI.Comm = MPI.COMM_WORLD, gdim: int = 2) -> Any:
    """Read a ``.msh`` file as :func:`mesh_from_gmsh_model`; gmsh is finalized after.

    As ``dolfinx.io.gmsh.read_from_msh``: gmsh is initialized, the file merged into a
    new model, and gmsh finalized once the mesh is built.

    Args:
        path: The mesh file.
        comm: MPI communicator of the mesh.
        gdim: Geometric dimension of the mesh.
    """
    import gmsh

    if comm.size > 1:
        return gmsh_io().read_from_msh(str(path), comm, 0, gdim=gdim)
    gmsh.initialize()
    try:
        gmsh.model.add("Mesh from file")
        gmsh.merge(str(path))
        return mesh_from_gmsh_model(gmsh.model, comm, gdim)
    finally:
        gmsh.finalize()
