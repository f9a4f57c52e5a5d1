"""The contact pairs of an increment, and their states after it.

A contact pair joins a *point* of body j to a *segment* of body i (docs/method.md,
section 4): :class:`ContactPairs` holds, per pair, the point's dof block, the segment's dof
blocks and shape-function weights at the point, the segment body's unit outward normal n,
the initial gap g0, the tributary length l and the joint properties
(:class:`~dda_fenicsx.contact.properties.PairProperties`).
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact.boundary import BoundaryGeometry
from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.contact.properties import PairProperties, pair_properties
from dda_fenicsx.contact.topology import facet_shape_functions
from dda_fenicsx.model import Model

GAP_RESOLUTION_ULPS = 1024
"""Gaps are resolved to this many units in the last place of the largest coordinate."""


def gap_resolution(coordinates: npt.NDArray[np.float64]) -> float:
    """Return how precisely the gaps between bodies at ``coordinates`` are known.

    A gap is a difference of coordinates of magnitude up to ``X = max |x|``, which are
    updated every increment: each update rounds them by up to ``eps X / 2``, and a gap
    evaluation adds a few roundings more. Where bodies abut exactly (the joints of a
    brick wall) the computed gaps are such roundings, drifting over the increments as
    a random walk that the contact LCP, which cannot tell them from gaps, would otherwise
    chase. ``GAP_RESOLUTION_ULPS eps X`` (1024 ulps: the walk of 10,000 increments of
    eight roundings each) is the resolution handed to the LCP (``atol`` of
    :func:`~dda_fenicsx.lcp.lemke`); for a 10 m model it is 2.3e-12 m.

    Args:
        coordinates: The node coordinates (N x gdim or N x 3).
    """
    extent = float(np.abs(coordinates).max(initial=0.0))
    return GAP_RESOLUTION_ULPS * float(np.finfo(float).eps) * extent


class PairState(enum.IntEnum):
    """State of a contact pair after an increment."""

    OPEN = 0
    STICK = 1
    SLIP = 2


@dataclass(eq=False)
class ContactPairs(PairProperties):
    """The contact pairs of one increment (arrays of length P unless stated).

    The joint properties of the pairs are the attributes of :class:`PairProperties`
    (``friction``, ``dilation``, ``cohesion``, ``tension``, ``residual_cohesion``,
    ``residual_tension``, ``normal_compliance``, ``shear_compliance``), also gathered as
    :attr:`properties`.

    Attributes:
        point_dof: Dof block of the pair's point (on body j).
        segment_facet: Index (into the boundary topology) of the pair's segment (body i).
        segment_dofs: (P, k) dof blocks of the segment.
        weights: (P, k) shape-function values of the segment at the pair's point.
        normal: (P, 2) unit outward normal n of the segment body.
        gap: Initial normal gap g0 (separation-positive).
        position: (P, 2) pair position (the point's coordinates).
        tributary: Contact length l the pair represents (0 for an anti-penetration
            corner pair).
        point_body, segment_body: Body tags of the point (j) and segment (i).
        key: (P, 2) identity of the pair across increments: (point dof, segment body).
    """

    point_dof: npt.NDArray[np.integer]
    segment_facet: npt.NDArray[np.integer]
    segment_dofs: npt.NDArray[np.integer]
    weights: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    gap: npt.NDArray[np.float64]
    position: npt.NDArray[np.float64]
    tributary: npt.NDArray[np.float64]
    point_body: npt.NDArray[np.integer]
    segment_body: npt.NDArray[np.integer]
    key: npt.NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.point_dof.shape[0])

    @property
    def tangent(self) -> npt.NDArray[np.float64]:
        """(P, 2) unit tangents t = (-n_y, n_x)."""
        return np.column_stack([-self.normal[:, 1], self.normal[:, 0]])

    @property
    def properties(self) -> PairProperties:
        """The pairs' joint properties alone (the same arrays as the attributes)."""
        return PairProperties(
            **{item.name: getattr(self, item.name) for item in dataclasses.fields(PairProperties)}
        )


@dataclass(eq=False)
class FoundPairs:
    """Pairs found by the search between two bodies, as boundary indices (length P).

    Attributes:
        point: Boundary point of each pair.
        segment_facet: Boundary facet of each pair's segment.
        xi: Parameter of the point's projection on the segment, in [0, 1].
        gap: Initial normal gap g0.
        normal: (P, 2) the pair's unit normal n.
        tributary: Tributary length l.
    """

    point: npt.NDArray[np.integer]
    segment_facet: npt.NDArray[np.integer]
    xi: npt.NDArray[np.float64]
    gap: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    tributary: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.point)

    @classmethod
    def empty(cls) -> FoundPairs:
        """No pairs."""
        return cls(
            point=np.zeros(0, dtype=np.int64),
            segment_facet=np.zeros(0, dtype=np.int64),
            xi=np.zeros(0),
            gap=np.zeros(0),
            normal=np.zeros((0, 2)),
            tributary=np.zeros(0),
        )

    def select(self, mask: npt.NDArray[np.bool_] | npt.NDArray[np.integer]) -> FoundPairs:
        """The pairs where ``mask`` is True (or at the indices ``mask``, in their order)."""
        return FoundPairs(
            point=self.point[mask],
            segment_facet=self.segment_facet[mask],
            xi=self.xi[mask],
            gap=self.gap[mask],
            normal=self.normal[mask],
            tributary=self.tributary[mask],
        )


def assemble_pairs(
    found: list[FoundPairs],
    model: Model,
    geometry: BoundaryGeometry,
    degree: int,
    bonded: Mapping[tuple[int, int], bool] | None,
) -> ContactPairs:
    """Concatenate the pairs found per body pair and attach their joint properties.

    Args:
        found: The pairs found between each pair of bodies.
        model: The model (its joints).
        geometry: The boundary in the current configuration.
        degree: Displacement degree (1 or 2).
        bonded: Pair key -> still bonded; missing keys are bonded (a mapping, e.g. a
            :class:`~dda_fenicsx.contact.pair_table.PairTable`).

    Returns:
        The increment's contact pairs.
    """
    topology = geometry.topology
    if len(found) == 1:  # the vectorized search's one part: its arrays as they are
        part = found[0]
        point, segment_facet, xi, gap = part.point, part.segment_facet, part.xi, part.gap
        normal, tributary = part.normal, part.tributary
    elif found:
        point = np.concatenate([part.point for part in found])
        segment_facet = np.concatenate([part.segment_facet for part in found])
        xi = np.concatenate([part.xi for part in found])
        gap = np.concatenate([part.gap for part in found])
        normal = np.vstack([part.normal for part in found])
        tributary = np.concatenate([part.tributary for part in found])
    else:
        empty = FoundPairs.empty()
        point, segment_facet = empty.point, empty.segment_facet
        xi, gap, normal, tributary = empty.xi, empty.gap, empty.normal, empty.tributary
    segment_body = topology.facet_body[segment_facet]
    key = np.column_stack([topology.point_dof[point], segment_body]).astype(np.int64)
    key.flags.writeable = False  # the pairs' identity (its codes are kept: pair_codes)
    debonded = None
    if bonded and _bonds_matter(model):
        debonded = ~still_bonded(bonded, key)
    properties = pair_properties(model, geometry, point, segment_facet, normal, tributary, debonded)
    return ContactPairs(
        point_dof=topology.point_dof[point],
        segment_facet=segment_facet,
        segment_dofs=topology.facet_dofs[segment_facet],
        weights=facet_shape_functions(xi, degree),
        normal=normal,
        gap=gap,
        position=geometry.point_coordinates[point],
        tributary=tributary,
        point_body=topology.point_body[point],
        segment_body=segment_body,
        key=key,
        **vars(properties),
    )


def _bonds_matter(model: Model) -> bool:
    """Whether a joint of the model loses strength when its bond fails (peak > residual).

    Without one, a pair's properties are the same bonded or not, and the bonds need not
    be looked up.
    """
    joints = [joint for _, _, joint in model.joints]
    if model.default_joint is not None:
        joints.append(model.default_joint)
    return any(
        joint.cohesion > joint.residual_cohesion
        or joint.tensile_strength > joint.residual_tensile_strength
        for joint in joints
    )


def still_bonded(
    bonded: Mapping[tuple[int, int], bool], key: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """Whether each pair key (point dof, segment body) is still bonded (missing: bonded).

    A :class:`~dda_fenicsx.contact.pair_table.PairTable` (the analysis state's) is looked
    up directly; a plain mapping is made one first.
    """
    if not isinstance(bonded, PairTable):
        keys = np.array(list(bonded.keys()), dtype=np.int64).reshape(-1, 2)
        bonded = PairTable(keys, np.array([bool(v) for v in bonded.values()], dtype=bool))
    return bonded.lookup(key, True).astype(bool, copy=False)
