"""Pair properties: the strengths and compliances each contact pair takes from its joint.

Each pair takes the :class:`~dda_fenicsx.materials.Joint` of its two bodies, or of their
boundary parts (:meth:`~dda_fenicsx.model.Model.joint_between`), and turns its stresses into
the forces of a pair of tributary length l (docs/method.md, section 4, paper eq. 16c-d):
peak strengths c l and T l, residual strengths c_r l and T_r l, and for a finite-stiffness
joint the compliances 1 / (k_n l) and 1 / (k_s l). A pair that is no longer bonded (it
slipped or opened in an earlier increment) has its residual strengths as peak strengths.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact.boundary import BoundaryGeometry
from dda_fenicsx.materials import Joint
from dda_fenicsx.model import Model


@dataclass(eq=False)
class PairProperties:
    """The joint properties of the contact pairs of one increment, (P,) arrays.

    Attributes:
        friction: tan(phi), the friction coefficient.
        dilation: tan(psi), the dilation coefficient.
        cohesion: Cohesion force c l (the residual c_r l once the pair has debonded).
        tension: Tensile strength force T l (the residual T_r l once debonded).
        residual_cohesion: Residual cohesion force c_r l.
        residual_tension: Residual tensile strength force T_r l.
        normal_compliance: 1 / (k_n l) of a finite normal stiffness, 0 if rigid.
        shear_compliance: 1 / (k_s l) of a finite shear stiffness, 0 if rigid.
    """

    friction: npt.NDArray[np.float64]
    dilation: npt.NDArray[np.float64]
    cohesion: npt.NDArray[np.float64]
    tension: npt.NDArray[np.float64]
    residual_cohesion: npt.NDArray[np.float64]
    residual_tension: npt.NDArray[np.float64]
    normal_compliance: npt.NDArray[np.float64]
    shear_compliance: npt.NDArray[np.float64]


def pair_properties(
    model: Model,
    geometry: BoundaryGeometry,
    point: npt.NDArray[np.integer],
    segment_facet: npt.NDArray[np.integer],
    normal: npt.NDArray[np.float64],
    tributary: npt.NDArray[np.float64],
    debonded: npt.NDArray[np.bool_] | None = None,
) -> PairProperties:
    """Look up the joint of every pair and scale its strengths by the tributary length.

    A pair without a defined joint takes the model's default joint; without one either,
    a frictionless :class:`~dda_fenicsx.materials.Joint` (with a warning per body pair).

    Args:
        model: The model (its joints).
        geometry: The boundary in the current configuration.
        point: (P,) boundary point of each pair.
        segment_facet: (P,) segment (boundary facet) of each pair.
        normal: (P, 2) the pair's unit normal n.
        tributary: (P,) the pair's tributary length l.
        debonded: (P,) True for pairs no longer bonded: their peak strengths become the
            residual ones. None: all bonded.

    Returns:
        The pairs' properties.
    """
    topology = geometry.topology
    count = len(point)
    signature = np.column_stack(
        [
            topology.point_body[point],
            topology.facet_body[segment_facet],
            _point_tag(geometry, point, normal),
            topology.facet_tag[segment_facet],
        ]
    ).astype(np.int64)
    if count:
        unique, first, inverse = np.unique(
            signature, axis=0, return_index=True, return_inverse=True
        )
        inverse = inverse.reshape(-1)
    else:
        unique, first, inverse = signature, np.zeros(0, dtype=np.int64), np.zeros(0, np.int64)
    # the joints in the order the pairs first meet them (the order of the warnings)
    joints: list[Joint | None] = [None] * len(unique)
    warned: set[tuple[int, int]] = set()
    for index in np.argsort(first, kind="stable"):
        sides = tuple(int(v) for v in unique[index])
        joint = model.joint_between(*sides)
        if joint is None:
            joint = model.default_joint or Joint()
            low, high = sorted(sides[:2])
            bodies = (low, high)
            if model.default_joint is None and bodies not in warned:
                warned.add(bodies)
                warnings.warn(
                    f"no joint defined between {model.body_name(bodies[0])!r} and "
                    f"{model.body_name(bodies[1])!r}: using a frictionless joint",
                    stacklevel=4,
                )
        joints[index] = joint

    def per_pair(value) -> npt.NDArray[np.float64]:
        """A joint constant of each pair (NaN for a stiffness that is None)."""
        constants = np.array(
            [np.nan if value(j) is None else value(j) for j in joints], dtype=np.float64
        )
        return constants[inverse]

    cohesion = per_pair(lambda j: j.cohesion) * tributary
    tension = per_pair(lambda j: j.tensile_strength) * tributary
    residual_cohesion = per_pair(lambda j: j.residual_cohesion) * tributary
    residual_tension = per_pair(lambda j: j.residual_tensile_strength) * tributary
    if debonded is not None:
        cohesion = np.where(debonded, residual_cohesion, cohesion)
        tension = np.where(debonded, residual_tension, tension)
    return PairProperties(
        friction=per_pair(lambda j: j.friction_coefficient),
        dilation=per_pair(lambda j: j.dilation_coefficient),
        cohesion=cohesion,
        tension=tension,
        residual_cohesion=residual_cohesion,
        residual_tension=residual_tension,
        normal_compliance=_compliance(per_pair(lambda j: j.normal_stiffness), tributary),
        shear_compliance=_compliance(per_pair(lambda j: j.shear_stiffness), tributary),
    )


def _compliance(
    stiffness: npt.NDArray[np.float64], tributary: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """1 / (k l) where the stiffness k is finite (not NaN) and l > 0, else 0 (rigid)."""
    compliance = np.zeros(len(tributary))
    finite = (tributary > 0) & ~np.isnan(stiffness)
    compliance[finite] = 1.0 / (stiffness[finite] * tributary[finite])
    return compliance


def _point_tag(
    geometry: BoundaryGeometry, point: npt.NDArray[np.integer], normal: npt.NDArray[np.float64]
) -> npt.NDArray[np.integer]:
    """The boundary part (facet tag) of each pair's point, for the joint look-up.

    It is the part of the point's facet facing the segment: at a corner the two facets of
    the point may belong to different parts.
    """
    topology = geometry.topology
    own = topology.point_facets[point]  # (P, 2)
    tangent = geometry.facet_end[own] - geometry.facet_start[own]  # (P, 2, 2)
    own_normal = np.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)
    facing = np.argmin(np.einsum("pkc,pc->pk", own_normal, normal), axis=1)
    return topology.facet_tag[own[np.arange(len(point)), facing]]
