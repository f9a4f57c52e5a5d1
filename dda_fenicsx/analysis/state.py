"""The explicit state of an analysis: everything an increment starts from and commits.

An analysis keeps its whole state in one :class:`AnalysisState`; an increment works on a
copy (the trial state) and replaces the committed state only when it is accepted
(:meth:`~dda_fenicsx.analysis.pipeline.IncrementalAnalysis._transaction`), so an
exception or an interrupt inside an increment leaves the last committed state intact.
The model's mesh stays in its reference configuration between increments: the state
carries the configuration (``coordinates``), and an increment moves the mesh to it only
while it assembles (:meth:`dda_fenicsx.Model.configuration`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, fields

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.plasticity import PlasticState

__all__ = ["AnalysisState"]


@dataclass(eq=False)
class AnalysisState:
    """The state of an analysis after its last accepted increment.

    Arrays are on the generalized dofs (rigid bodies and DDA blocks reduced) unless named
    nodal. ``copy()`` is deep: a copy shares nothing with the original.

    Attributes:
        coordinates: (N, 3) mesh node coordinates of the configuration (the reference
            configuration plus the motion so far; the reference itself in a geometrically
            linear analysis).
        generalized_displacement: The accumulated generalized displacement.
        displacement: The accumulated nodal displacement (the dof array of the analysis'
            displacement function).
        stress: The dof array of the stress function (DG, per cell).
        contact_force: The generalized contact forces C_R R of the last increment.
        velocity: Generalized velocity (zero in a static analysis).
        acceleration: Generalized acceleration (zero in a static analysis).
        time: The time (s) of a dynamic analysis; 0 in a static one.
        load_factor: The load factor of the last accepted increment.
        increment: The number of accepted increments.
        bonded: Per pair key (point dof, segment body), a :class:`PairTable`: True while the
            pair keeps its peak cohesion and tensile strength (missing keys are bonded).
        accumulated_slip: Per pair key: the slip accumulated so far.
        shear_force: Per pair key: the shear force of the last step (dynamics: the
            trapezoidal friction work).
        basis: Per pair key: the pair's complementary basis, a row of 3 or 4 booleans
            (Lemke warm start).
        plastic_basis: Per yield plane id: True if it was basic (Lemke warm start).
        predictor_basis: Per pair key: the basis of the contact-stabilized predictor's
            projection (its warm start at the next step).
        plastic: The Mohr-Coulomb cells' state (None without plasticity).
        energy: The energy totals of a dynamic analysis (empty in a static one).
        external_force: The generalized external force of the last step (dynamics: the
            trapezoidal work of the loads), or None.
        reaction: The generalized reactions of the last step (dynamics: the trapezoidal
            work of the supports), or None before the first step.
        work_scale: The sum of the magnitudes of each step's work so far (dynamics: the
            reference of the relative energy balance error).
        support_work_booked: The support work already counted in ``work_scale``.
        first_stiffness: The secant stiffness of the first plastic increment (statics: the
            reference of the collapse-mechanism warning), or None.
        previous_stiffness: The secant stiffness of the last plastic increment, or None.
        previous_pivots: The Lemke pivots of the last plastic increment, or its basis
            changes if more (statics: the pivot budget of the next one, see
            :data:`~dda_fenicsx.analysis.equilibrium.PLASTIC_PIVOT_BUDGET`), or None.
    """

    coordinates: npt.NDArray[np.float64]
    generalized_displacement: npt.NDArray[np.float64]
    displacement: npt.NDArray[np.float64]
    stress: npt.NDArray[np.float64]
    contact_force: npt.NDArray[np.float64]
    velocity: npt.NDArray[np.float64]
    acceleration: npt.NDArray[np.float64]
    time: float = 0.0
    load_factor: float = 0.0
    increment: int = 0
    bonded: PairTable = field(default_factory=lambda: PairTable.empty(bool))
    accumulated_slip: PairTable = field(default_factory=lambda: PairTable.empty(float))
    shear_force: PairTable = field(default_factory=lambda: PairTable.empty(float))
    basis: PairTable = field(default_factory=lambda: PairTable.empty(bool, 4))
    plastic_basis: dict[int, bool] = field(default_factory=dict)
    predictor_basis: PairTable = field(default_factory=lambda: PairTable.empty(bool, 1))
    plastic: PlasticState | None = None
    energy: dict[str, float] = field(default_factory=dict)
    external_force: npt.NDArray[np.float64] | None = None
    reaction: npt.NDArray[np.float64] | None = None
    work_scale: float = 0.0
    support_work_booked: float = 0.0
    first_stiffness: float | None = None
    previous_stiffness: float | None = None
    previous_pivots: int | None = None

    def copy(self) -> AnalysisState:
        """Return a copy that shares nothing mutable with this state.

        Arrays and the plastic state are copied; the dictionaries are copied one level
        deep (their values are numbers); the pair tables are shared, as the analysis
        replaces them (:meth:`PairTable.merged`) and never changes one in place.
        """
        values = {}
        for name in _field_names():
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                value = value.copy()
            elif isinstance(value, dict):
                value = dict(value)
            elif isinstance(value, PlasticState):
                value = value.copy()
            values[name] = value
        return AnalysisState(**values)

    def at_rest(self) -> AnalysisState:
        """Return a copy with zero velocity and acceleration (a static state to start from)."""
        state = self.copy()
        state.velocity[:] = 0.0
        state.acceleration[:] = 0.0
        return state


@functools.cache
def _field_names() -> tuple[str, ...]:
    """The names of the fields of :class:`AnalysisState` (read once: a copy per step)."""
    return tuple(item.name for item in fields(AnalysisState))
