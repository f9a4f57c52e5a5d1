"""The boundary in the current configuration: facet normals, point normals, convex corners.

The contact search (docs/method.md, section 4) works on the boundary facets and points of
:class:`~dda_fenicsx.contact.topology.BoundaryTopology` at the coordinates of the start of
the increment. With a facet running from a to b (its body on the left), its outward unit
normal is ``n = (t_y, -t_x) / |t|``, t = b - a; a point's normal is the normalized sum of
the normals of the (one or two) facets it lies on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact import kernels
from dda_fenicsx.contact.topology import BoundaryTopology

_CORNER_ANGLE = math.radians(30.0)
_FACING = -0.3  # n_point . n_segment below this: the two surfaces face each other


@dataclass(eq=False)
class BoundaryGeometry:
    """The boundary facets and points of all bodies at the current coordinates.

    Attributes:
        topology: The boundary topology the arrays refer to.
        facet_start: (F, 2) coordinates of the first node of each facet (a).
        facet_end: (F, 2) coordinates of the second node of each facet (b).
        facet_length: (F,) length |b - a| of each facet.
        facet_normal: (F, 2) outward unit normal of each facet.
        point_coordinates: (P, 2) coordinates of each boundary point.
        point_normal: (P, 2) averaged outward unit normal at each boundary point.
        convex_corner: (P,) True at points where the boundary turns by more than 30 degrees
            at a convex corner.
    """

    topology: BoundaryTopology
    facet_start: npt.NDArray[np.float64]
    facet_end: npt.NDArray[np.float64]
    facet_length: npt.NDArray[np.float64]
    facet_normal: npt.NDArray[np.float64]
    point_coordinates: npt.NDArray[np.float64]
    point_normal: npt.NDArray[np.float64]
    convex_corner: npt.NDArray[np.bool_]

    @classmethod
    def build(cls, topology: BoundaryTopology, x: npt.NDArray[np.float64]) -> BoundaryGeometry:
        """The boundary at the geometry node coordinates ``x`` (N, 2)."""
        if kernels.enabled():
            arrays = (topology.facet_nodes, topology.point_facets, topology.point_position)
            start, end, length, normal, xy, point_normal, convex = kernels.boundary_geometry(
                x, *arrays, _CORNER_ANGLE
            )
            return cls(topology, start, end, length, normal, xy, point_normal, convex)
        start, end = x[topology.facet_nodes[:, 0]], x[topology.facet_nodes[:, 1]]
        tangent = end - start
        length = np.linalg.norm(tangent, axis=1)
        facet_normal = np.column_stack([tangent[:, 1], -tangent[:, 0]]) / length[:, None]
        averaged = facet_normal[topology.point_facets].sum(axis=1)
        averaged /= np.linalg.norm(averaged, axis=1)[:, None]
        first = topology.point_facets[:, 0]
        coordinates = start[first] + topology.point_position[:, None] * (end[first] - start[first])
        return cls(
            topology=topology,
            facet_start=start,
            facet_end=end,
            facet_length=length,
            facet_normal=facet_normal,
            point_coordinates=coordinates,
            point_normal=averaged,
            convex_corner=_convex_corners(topology, facet_normal),
        )

    def node_facets(
        self, node: npt.NDArray[np.integer]
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """The boundary facets starting and ending at geometry nodes."""
        start, finish = node_facet_maps(self.topology)
        return start[node], finish[node]

    def node_normals(
        self, node: npt.NDArray[np.integer]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """Averaged outward normal at geometry nodes, and whether the boundary is smooth there.

        The boundary is smooth at a node where its two facets turn by less than 30 degrees.
        """
        return averaged_normals(self.facet_normal, *self.node_facets(node))

    def facing_side(
        self, node: npt.NDArray[np.integer], points: npt.NDArray[np.integer]
    ) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
        """For points on segment end nodes: whether a side at the node faces a side of the point.

        Args:
            node: (k,) the geometry nodes (segment ends).
            points: (k,) the boundary points lying on them.

        Returns:
            (mask, normal): True where one of the node's two facets is anti-parallel (within
            the corner angle) to one of the point's two facets, and that facet's normal.
        """
        sides = np.stack(self.node_facets(node), axis=1)  # (k, 2)
        return facing_sides(self.facet_normal, sides, self.topology.point_facets[points])


def node_facet_maps(
    topology: BoundaryTopology,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Geometry node -> the boundary facet starting there, and the one ending there (-1)."""
    facet_nodes = topology.facet_nodes
    start = np.full(topology.dof_of_node.shape[0], -1, dtype=np.int64)
    finish = np.full(topology.dof_of_node.shape[0], -1, dtype=np.int64)
    start[facet_nodes[:, 0]] = np.arange(facet_nodes.shape[0])
    finish[facet_nodes[:, 1]] = np.arange(facet_nodes.shape[0])
    return start, finish


def averaged_normals(
    facet_normal: npt.NDArray[np.float64],
    outgoing: npt.NDArray[np.integer],
    incoming: npt.NDArray[np.integer],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Normalized sum of the normals of a node's outgoing and incoming facets, and smoothness.

    The boundary is smooth where the two facets turn by less than 30 degrees.
    """
    if kernels.enabled():
        return kernels.averaged_normals(facet_normal, outgoing, incoming, math.cos(_CORNER_ANGLE))
    n_out, n_in = facet_normal[outgoing], facet_normal[incoming]
    averaged = n_out + n_in
    averaged /= np.linalg.norm(averaged, axis=1)[:, None]
    smooth = np.sum(n_out * n_in, axis=1) > math.cos(_CORNER_ANGLE)
    return averaged, smooth


def facing_sides(
    facet_normal: npt.NDArray[np.float64],
    sides: npt.NDArray[np.integer],
    point_sides: npt.NDArray[np.integer],
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """Whether one of the (k, 2) facets ``sides`` faces one of the (k, 2) ``point_sides``.

    Returns:
        (mask, normal): True where a facet of ``sides`` is anti-parallel (within the corner
        angle) to one of ``point_sides``, and the normal of the most anti-parallel one.
    """
    if kernels.enabled():
        return kernels.facing_sides(facet_normal, sides, point_sides, -math.cos(_CORNER_ANGLE))
    node_sides = facet_normal[sides]  # (k, 2, 2)
    own_sides = facet_normal[point_sides]  # (k, 2, 2)
    nx, ny = node_sides[..., 0], node_sides[..., 1]  # (k, 2): the node's two sides
    # each node side against the point's first and second side, and the more anti-parallel
    first = nx * own_sides[:, None, 0, 0] + ny * own_sides[:, None, 0, 1]
    second = nx * own_sides[:, None, 1, 0] + ny * own_sides[:, None, 1, 1]
    dots = np.minimum(first, second)  # (k, 2)
    best = np.argmin(dots, axis=1)
    chosen = node_sides[np.arange(len(sides)), best]
    return dots.min(axis=1) < -math.cos(_CORNER_ANGLE), chosen


def _convex_corners(
    topology: BoundaryTopology, facet_normal: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """Boolean mask of points at convex corners (normals turning by more than 30 degrees)."""
    n_out = facet_normal[topology.point_facets[:, 0]]
    n_in = facet_normal[topology.point_facets[:, 1]]
    turn = np.arccos(np.clip(np.sum(n_out * n_in, axis=1), -1.0, 1.0))
    # convex if the outgoing facet turns left (counter-clockwise boundary)
    cross = n_in[:, 0] * n_out[:, 1] - n_in[:, 1] * n_out[:, 0]
    return (turn > _CORNER_ANGLE) & (cross > 0)
