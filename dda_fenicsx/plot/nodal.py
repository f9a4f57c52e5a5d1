"""Values of result fields at the mesh geometry nodes (what pictures draw)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def vertex_values(u) -> npt.NDArray[np.float64]:
    """The values of a vector field at the mesh geometry nodes, (num_nodes, 2).

    Args:
        u: A vector-valued Lagrange ``dolfinx.fem.Function`` (degree 1 or 2) on the mesh.

    Returns:
        Its values at the vertices, in the order of ``mesh.geometry.x``.
    """
    from dda_fenicsx._compat import geometry_dofmap

    mesh = u.function_space.mesh
    values = np.zeros((mesh.geometry.x.shape[0], 2))
    dofs = u.function_space.dofmap.list[:, :3]
    nodes = geometry_dofmap(mesh)[:, :3]
    array = u.x.array.reshape(-1, 2)
    values[nodes.ravel()] = array[dofs.ravel()]
    return values


def _pair_displacement(result, contacts) -> npt.NDArray[np.float64]:
    """Total displacement at the contact pairs' points (nearest geometry node)."""
    from scipy.spatial import cKDTree

    mesh = result.displacement.function_space.mesh
    coordinates = mesh.geometry.x if result.coordinates is None else result.coordinates
    tree = cKDTree(coordinates[:, :2])
    _, nearest = tree.query(contacts.position)
    return vertex_values(result.displacement)[nearest]
