"""Pair properties: the strengths and compliances each contact pair takes from its joint.

Each pair takes the :class:`~dda_fenicsx.materials.Joint` of its two bodies, or of their
boundary parts (:meth:`~dda_fenicsx.model.Model.joint_between`), and turns its stresses into
the forces of a pair of tributary length l (docs/method.md, section 4, paper eq. 16c-d):
peak strengths c l and T l, residual strengths c_r l and T_r l, and for a finite-stiffness
joint the compliances 1 / (k_n l) and 1 / (k_s l). A pair that is no longer bonded (it
slipped or opened in an earlier increment) has its residual strengths as peak strengths.
"""

from __future__ import annotations

import os
import warnings
import weakref
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact import kernels
from dda_fenicsx.contact.boundary import BoundaryGeometry
from dda_fenicsx.materials import Joint
from dda_fenicsx.model import Model

# warnings name the first caller outside the contact package (the search's caller)
_CONTACT_PACKAGE = os.path.dirname(__file__) + os.sep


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
    The joints of the last call's pairs are kept: a call with the same model, joints and
    pairs (an analysis' steady state) reuses them, without looking them up or warning
    again.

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
    if kernels.enabled():
        signature = kernels.pair_signatures(
            point,
            segment_facet,
            normal,
            topology.point_body,
            topology.facet_body,
            topology.point_facets,
            geometry.facet_start,
            geometry.facet_end,
            topology.facet_tag,
        )
    else:
        signature = np.column_stack(
            [
                topology.point_body[point],
                topology.facet_body[segment_facet],
                _point_tag(geometry, point, normal),
                topology.facet_tag[segment_facet],
            ]
        ).astype(np.int64)
    constants = _kept_constants(model, signature)
    if constants is None:
        constants = _joint_constants(model, signature)
        constants.flags.writeable = False  # kept for the next call
        _KEPT[:] = [(weakref.ref(model), _joint_definitions(model), signature, constants)]
    if kernels.enabled():
        return PairProperties(
            *kernels.scaled_properties(
                constants, tributary, np.zeros(0, bool) if debonded is None else debonded
            )
        )
    friction, dilation, cohesion, tension, residual_cohesion, residual_tension = constants[:, :6].T
    cohesion, tension = cohesion * tributary, tension * tributary
    residual_cohesion, residual_tension = (
        residual_cohesion * tributary,
        residual_tension * tributary,
    )
    if debonded is not None:
        cohesion = np.where(debonded, residual_cohesion, cohesion)
        tension = np.where(debonded, residual_tension, tension)
    return PairProperties(
        friction=np.ascontiguousarray(friction),
        dilation=np.ascontiguousarray(dilation),
        cohesion=cohesion,
        tension=tension,
        residual_cohesion=residual_cohesion,
        residual_tension=residual_tension,
        normal_compliance=_compliance(constants[:, 6], tributary),
        shear_compliance=_compliance(constants[:, 7], tributary),
    )


_KEPT: list[tuple[weakref.ref[Model], tuple, npt.NDArray[np.int64], npt.NDArray[np.float64]]] = []
"""The last model (a weak reference), its joint definitions, the pairs' signatures and
their constants (:func:`_kept_constants`)."""


def _joint_definitions(model: Model) -> tuple:
    """What the joints of the pairs depend on: the model's joints and default joint."""
    return (tuple(model.joints), model.default_joint)


def _kept_constants(
    model: Model, signature: npt.NDArray[np.int64]
) -> npt.NDArray[np.float64] | None:
    """The constants of the last call if it had this model, its joints and these pairs.

    In the steady state of an analysis the same pairs are found increment after
    increment: their joints need not be looked up again.
    """
    if not _KEPT:
        return None
    kept_model, definitions, kept_signature, constants = _KEPT[0]
    if (
        kept_model() is model
        and np.array_equal(kept_signature, signature)
        and definitions == _joint_definitions(model)
    ):
        return constants
    return None


def _joint_constants(model: Model, signature: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
    """The (P, 8) constants of each pair's joint (:func:`_constants`), from its signature.

    The signature rows are (point body, segment body, point part, segment part).
    """
    if len(signature):
        unique, first, inverse = _unique_rows(signature)
    else:
        unique, first, inverse = signature, np.zeros(0, dtype=np.int64), np.zeros(0, np.int64)
    joint_index = _joint_indices(model, unique)
    # pairs without a defined joint: the default joint, or a frictionless one with a
    # warning per body pair, in the order the pairs first meet them
    fallback = model.default_joint or Joint()
    joints: list[Joint] = [joint for _, _, joint in model.joints] + [fallback]
    joint_index[joint_index < 0] = len(joints) - 1
    if model.default_joint is None:
        missing = np.flatnonzero(joint_index == len(joints) - 1)
        missing = missing[np.argsort(first[missing], kind="stable")]
        if len(missing):
            sides = np.sort(unique[missing, :2], axis=1)
            _, once = np.unique(sides, axis=0, return_index=True)
            for low, high in sides[np.sort(once)].tolist():
                warnings.warn(
                    f"no joint defined between {model.body_name(low)!r} and "
                    f"{model.body_name(high)!r}: using a frictionless joint",
                    skip_file_prefixes=(_CONTACT_PACKAGE,),
                )

    # the joints' constants (NaN for a stiffness that is None), one column each, per pair
    constants = np.array(
        [[np.nan if value is None else value for value in _constants(j)] for j in joints],
        dtype=np.float64,
    )[joint_index][inverse]
    return constants


def _constants(joint: Joint) -> tuple[float | None, ...]:
    """A joint's constants in the columns of :func:`pair_properties`' table."""
    return (
        joint.friction_coefficient,
        joint.dilation_coefficient,
        joint.cohesion,
        joint.tensile_strength,
        joint.residual_cohesion,
        joint.residual_tensile_strength,
        joint.normal_stiffness,
        joint.shear_stiffness,
    )


def _joint_indices(model: Model, sides: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Index in ``model.joints`` of the joint of each (U, 4) sides row, -1 for none.

    The rows are (point body, segment body, point part, segment part) (part 0: untagged);
    the rule of :meth:`~dda_fenicsx.model.Model.joint_between`, over all rows at once:
    boundary-part joints take precedence over body joints, the last definition wins.
    """
    best = np.full(len(sides), -1, dtype=np.int64)
    best_rank = np.full(len(sides), -1, dtype=np.int64)
    body_a, body_b, part_a, part_b = sides.T

    def matches(side: tuple[str, int], body, part) -> npt.NDArray[np.bool_]:
        kind, tag = side
        if kind == "body":
            return body == tag
        return (part != 0) & (part == tag)

    for index, (first, second, _) in enumerate(model.joints):
        for x, y in ((first, second), (second, first)):
            rank = int(x[0] == "boundary") + int(y[0] == "boundary")
            hit = matches(x, body_a, part_a) & matches(y, body_b, part_b) & (rank >= best_rank)
            best[hit], best_rank[hit] = index, rank
    return best


def _compliance(
    stiffness: npt.NDArray[np.float64], tributary: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """1 / (k l) where the stiffness k is finite (not NaN) and l > 0, else 0 (rigid)."""
    compliance = np.zeros(len(tributary))
    if np.isnan(stiffness).all():  # rigid joints (the default)
        return compliance
    finite = (tributary > 0) & ~np.isnan(stiffness)
    compliance[finite] = 1.0 / (stiffness[finite] * tributary[finite])
    return compliance


def _unique_rows(
    rows: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """``np.unique(rows, axis=0, return_index=True, return_inverse=True)``, by 1-D codes.

    The columns are read as the digits of one integer (mixed radix, each shifted to
    start at 0), whose order is the rows' lexicographic order: a sort of integers
    instead of numpy's sort of the rows as opaque bytes. Rows whose code would not fit
    in 62 bits go through ``np.unique(axis=0)``.
    """
    low = rows.min(axis=0)
    radix = rows.max(axis=0) - low + 1
    if float(np.prod(radix.astype(float))) >= 2.0**62:
        unique, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        return unique, first, inverse.reshape(-1)
    code = np.zeros(len(rows), dtype=np.int64)
    for column in range(rows.shape[1]):
        code = code * radix[column] + (rows[:, column] - low[column])
    _, first, inverse = np.unique(code, return_index=True, return_inverse=True)
    return rows[first], first, inverse.reshape(-1)


def _point_tag(
    geometry: BoundaryGeometry, point: npt.NDArray[np.integer], normal: npt.NDArray[np.float64]
) -> npt.NDArray[np.integer]:
    """The boundary part (facet tag) of each pair's point, for the joint look-up.

    It is the part of the point's facet facing the segment: at a corner the two facets of
    the point may belong to different parts. (Compiled: :func:`kernels.pair_signatures`.)
    """
    topology = geometry.topology
    own = topology.point_facets[point]  # (P, 2)
    tangent = geometry.facet_end[own] - geometry.facet_start[own]  # (P, 2, 2)
    own_normal = np.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)
    facing = np.argmin(
        own_normal[..., 0] * normal[:, None, 0] + own_normal[..., 1] * normal[:, None, 1], axis=1
    )
    return topology.facet_tag[own[np.arange(len(point)), facing]]
