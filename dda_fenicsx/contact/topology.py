"""The boundary of every body, fixed for a mesh, and the shape functions along its facets.

The contact pairs (docs/method.md, section 4) join a boundary *point* of one body (a vertex
of its boundary, or for quadratic displacements also a facet midpoint) to a *segment* (a
boundary facet) of another body. :class:`BoundaryTopology` lists those facets and points
once per mesh; :func:`facet_shape_functions` interpolates the segment's displacements at
the point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from dolfinx import mesh as dmesh

from dda_fenicsx import _compat
from dda_fenicsx.model import Model


@dataclass(eq=False)
class BoundaryTopology:
    """Boundary facets and points of all bodies, fixed for a mesh.

    Attributes:
        facet_nodes: (F, 2) geometry node indices of each exterior facet, ordered so the
            body lies to the left (outward normal = (t_y, -t_x)).
        facet_dofs: (F, k) displacement dof blocks along each facet (k = 2 for P1: the
            end nodes; k = 3 for P2: ends then midpoint).
        facet_body: (F,) body tag of each facet.
        facet_tag: (F,) facet tag value (0 if untagged).
        point_dof: (P,) dof block of each boundary point.
        point_facets: (P, 2) the facets a point lies on (a midpoint lies on one:
            both entries equal).
        point_position: (P,) position of the point on ``point_facets[:, 0]`` as the
            facet parameter xi in [0, 1] (0: first node, 1: second, 0.5: midpoint).
        point_body: (P,) body tag of each point.
        node_of_point: (P,) geometry node of a vertex point, -1 for a midpoint.
        dof_of_node: geometry node -> dof block (vertex dofs).
        facet_index: (F,) the mesh facet index of each boundary facet (for facet meshtags).
    """

    facet_nodes: npt.NDArray[np.integer]
    facet_dofs: npt.NDArray[np.integer]
    facet_body: npt.NDArray[np.integer]
    facet_tag: npt.NDArray[np.integer]
    point_dof: npt.NDArray[np.integer]
    point_facets: npt.NDArray[np.integer]
    point_position: npt.NDArray[np.float64]
    point_body: npt.NDArray[np.integer]
    node_of_point: npt.NDArray[np.integer]
    dof_of_node: npt.NDArray[np.integer]
    facet_index: npt.NDArray[np.integer]

    @classmethod
    def build(cls, model: Model) -> BoundaryTopology:
        """Extract the boundary of every body from the model's mesh and space."""
        msh = model.mesh
        if _compat.coordinate_degree(msh) != 1:
            raise ValueError(
                "contact needs straight-sided (degree-1 geometry) triangles; mesh with gmsh "
                "order 1 and use Model(..., degree=2) for quadratic displacements"
            )
        tdim = msh.topology.dim
        msh.topology.create_connectivity(tdim - 1, tdim)
        msh.topology.create_connectivity(tdim, tdim - 1)
        facets = dmesh.exterior_facet_indices(msh.topology)
        facet_to_cell = msh.topology.connectivity(tdim - 1, tdim)
        cell_to_facet = msh.topology.connectivity(tdim, tdim - 1).array.reshape(-1, 3)
        cells = facet_to_cell.array[facet_to_cell.offsets[facets]].astype(np.int32)
        geometry_dofmap = _compat.geometry_dofmap(msh)
        nodes = dmesh.entities_to_geometry(msh, tdim - 1, facets).reshape(-1, 2)
        x = msh.geometry.x[:, :2]
        # orient: the third node of the cell must lie to the left of (a -> b)
        cell_nodes = geometry_dofmap[cells][:, :3]
        other = (cell_nodes != nodes[:, :1]) & (cell_nodes != nodes[:, 1:2])
        third = cell_nodes[np.arange(len(cells)), np.argmax(other, axis=1)]
        a, b, c = x[nodes[:, 0]], x[nodes[:, 1]], x[third]
        cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (
            c[:, 0] - a[:, 0]
        )
        flip = cross < 0
        nodes[flip] = nodes[flip][:, ::-1]

        space = model.function_space
        dofmap = space.dofmap.list
        dof_of_node = np.full(x.shape[0], -1, dtype=np.int64)
        dof_of_node[geometry_dofmap[:, :3].ravel()] = dofmap[:, :3].ravel()
        facet_dofs = dof_of_node[nodes]
        if model.degree == 2:
            local = np.argmax(cell_to_facet[cells] == np.asarray(facets)[:, None], axis=1)
            middle = dofmap[cells, 3 + local]
            facet_dofs = np.column_stack([facet_dofs, middle])

        cell_body = np.zeros(msh.topology.index_map(tdim).size_local, dtype=np.int64)
        cell_body[model.cell_tags.indices] = model.cell_tags.values
        facet_body = cell_body[cells]
        facet_tag = np.zeros(len(facets), dtype=np.int64)
        if model.facet_tags is not None:
            num_facets = msh.topology.index_map(tdim - 1).size_local
            num_facets += msh.topology.index_map(tdim - 1).num_ghosts
            tag_of = np.zeros(num_facets, dtype=np.int64)
            tag_of[model.facet_tags.indices] = model.facet_tags.values
            facet_tag = tag_of[facets]

        # vertex points: each boundary node with its two facets (incoming, outgoing)
        incoming = np.full(x.shape[0], -1, dtype=np.int64)
        outgoing = np.full(x.shape[0], -1, dtype=np.int64)
        incoming[nodes[:, 1]] = np.arange(len(facets))
        outgoing[nodes[:, 0]] = np.arange(len(facets))
        boundary_nodes = np.flatnonzero(outgoing >= 0)
        point_dof = dof_of_node[boundary_nodes]
        point_facets = np.column_stack([outgoing[boundary_nodes], incoming[boundary_nodes]])
        point_position = np.zeros(len(boundary_nodes))
        node_of_point = boundary_nodes
        if model.degree == 2:
            point_dof = np.concatenate([point_dof, facet_dofs[:, 2]])
            mids = np.arange(len(facets))
            point_facets = np.vstack([point_facets, np.column_stack([mids, mids])])
            point_position = np.concatenate([point_position, np.full(len(facets), 0.5)])
            node_of_point = np.concatenate([node_of_point, np.full(len(facets), -1)])
        point_body = facet_body[point_facets[:, 0]]
        return cls(
            facet_index=np.asarray(facets, dtype=np.int32),
            facet_nodes=nodes,
            facet_dofs=facet_dofs,
            facet_body=facet_body,
            facet_tag=facet_tag,
            point_dof=point_dof,
            point_facets=point_facets,
            point_position=point_position,
            point_body=point_body,
            node_of_point=node_of_point,
            dof_of_node=dof_of_node,
        )


def facet_shape_functions(xi: npt.ArrayLike, degree: int) -> npt.NDArray[np.float64]:
    """Lagrange shape functions along a straight facet at parameters xi, shape (len(xi), k).

    Degree 1: (1 - xi, xi). Degree 2: end nodes then midpoint,
    ((1 - xi)(1 - 2 xi), xi (2 xi - 1), 4 xi (1 - xi)).
    """
    xi = np.asarray(xi, dtype=float)
    if degree == 1:
        return np.column_stack([1.0 - xi, xi])
    return np.column_stack([(1 - xi) * (1 - 2 * xi), xi * (2 * xi - 1), 4 * xi * (1 - xi)])
