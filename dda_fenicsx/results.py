"""Results of an accepted increment: its fields, its contact pairs, the demos' comparison line.

:class:`IncrementResult` holds the state of the system after an increment (DOLFINx
functions of displacement, stress and velocity, the configuration reached, the solver's
diagnostics) and :class:`ContactResults` its contact pairs. The files ParaView opens are
written by :class:`dda_fenicsx.io.writers.ResultsWriter` (importable from here too); the pair
states and the contact stresses as DOLFINx objects (facet tags, a function on the contact
boundary) come from :mod:`dda_fenicsx.io.contact_fields`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import numpy.typing as npt
from dolfinx import fem

from dda_fenicsx.contact import PairState
from dda_fenicsx.plasticity import PlasticResults

__all__ = [
    "TIMING_KEYS",
    "ContactResults",
    "DeferredValue",
    "FieldValues",
    "IncrementResult",
    "ResultsWriter",
    "comparison_line",
]


TIMING_KEYS = ("search", "assembly", "factorization", "schur", "lcp", "update", "output")
"""The phases of :attr:`IncrementResult.timings` (seconds)."""


@dataclass(eq=False)
class ContactResults:
    """Contact pairs at the end of an increment (arrays of length P).

    Attributes:
        position: (P, 2) pair positions.
        normal: (P, 2) unit normals n (outward of the segment body).
        normal_force: p, compression-positive (N per unit thickness).
        shear_force: tau (on the segment body, along t = (-n_y, n_x)).
        normal_stress: p / l (Pa), NaN where the pair has no tributary length.
        shear_stress: tau / l (Pa).
        state: :class:`PairState` codes (0 open, 1 stick, 2 slip).
        slip: Tangential relative displacement of the increment.
        accumulated_slip: Tangential relative displacement since the pair first appeared.
        opening: Normal gap at the end of the increment (separation-positive).
        tributary: Contact length l of each pair.
        point_body: Body tag of each pair's point.
        segment_body: Body tag of each pair's segment.
        segment_facet: Mesh facet (local index in the mesh's facet numbering, dimension
            tdim - 1) of each pair's segment, or None when the analysis did not record it
            (then :mod:`dda_fenicsx.io.contact_fields` cannot place the pairs on facets).
        point_dof: Displacement dof block of each pair's point, or None.
    """

    position: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    normal_force: npt.NDArray[np.float64]
    shear_force: npt.NDArray[np.float64]
    normal_stress: npt.NDArray[np.float64]
    shear_stress: npt.NDArray[np.float64]
    state: npt.NDArray[np.integer]
    slip: npt.NDArray[np.float64]
    accumulated_slip: npt.NDArray[np.float64]
    opening: npt.NDArray[np.float64]
    tributary: npt.NDArray[np.float64]
    point_body: npt.NDArray[np.integer]
    segment_body: npt.NDArray[np.integer]
    segment_facet: npt.NDArray[np.int32] | None = None
    point_dof: npt.NDArray[np.int64] | None = None

    def __len__(self) -> int:
        return int(self.state.shape[0])

    def states(self) -> dict[str, int]:
        """Count of pairs per state, e.g. ``{"open": 2, "stick": 10, "slip": 0}``."""
        return {s.name.lower(): int(np.sum(self.state == s)) for s in PairState}

    def between(self, body_a: int, body_b: int) -> npt.NDArray[np.bool_]:
        """Boolean mask of the pairs joining bodies with tags ``body_a`` and ``body_b``."""
        return ((self.point_body == body_a) & (self.segment_body == body_b)) | (
            (self.point_body == body_b) & (self.segment_body == body_a)
        )

    def force_on(self, body: int) -> npt.NDArray[np.float64]:
        """Total contact force (fx, fy) that the other bodies exert on body ``body``.

        The force on the segment body of a pair is ``-p n + tau t`` (t = (-n_y, n_x)); the
        point body takes the opposite.
        """
        t = np.column_stack([-self.normal[:, 1], self.normal[:, 0]])
        on_segment = -self.normal_force[:, None] * self.normal + self.shear_force[:, None] * t
        total = np.zeros(2)
        total += on_segment[self.segment_body == body].sum(axis=0)
        total -= on_segment[self.point_body == body].sum(axis=0)
        return total


@dataclass(eq=False, frozen=True)
class FieldValues:
    """The values of a field at the end of an increment, its DOLFINx Function made on demand.

    An analysis yields a result every increment, and many are never read (a run that
    writes every tenth step, or keeps none): the result keeps the values and their
    space, and :meth:`function` makes the Function when it is first read
    (:class:`IncrementResult`'s ``displacement``, ``stress``, ``velocity``; some 8 us
    each on a small model, three every dynamic step before).

    Attributes:
        space: The field's function space.
        values: A copy of the field's local values (``Function.x.array``).
        name: The Function's name.
    """

    space: fem.FunctionSpace
    values: npt.NDArray[np.float64]
    name: str

    @classmethod
    def of(cls, function: fem.Function, name: str) -> FieldValues:
        """The values of ``function`` now (copied), named ``name``."""
        return cls(function.function_space, function.x.array.copy(), name)

    def function(self) -> fem.Function:
        """A new DOLFINx Function with these values."""
        function = fem.Function(self.space, name=self.name)
        function.x.array[:] = self.values
        return function


@dataclass(eq=False, frozen=True)
class DeferredValue:
    """A result's field given as the function that computes it when it is first read.

    Attributes:
        compute: Returns the value; it must not depend on state that changes later
            (e.g. :meth:`GeneralizedCoordinates.distribution
            <dda_fenicsx.generalized.GeneralizedCoordinates.distribution>`).
    """

    compute: Callable[[], Any]


def deferred_array(value: DeferredValue) -> npt.NDArray[np.float64]:
    """``value`` given for an array field of :class:`IncrementResult`, computed when read."""
    return cast("npt.NDArray[np.float64]", value)


def deferred_function(values: FieldValues) -> fem.Function:
    """``values`` given for a Function field of :class:`IncrementResult`, made one when read.

    The field's descriptor (:class:`_DeferredField`) stores ``values`` and returns their
    Function on first access: to the reader, and so to the type checker, the field is a
    Function.
    """
    return cast("fem.Function", values)


class _DeferredField:
    """A field of :class:`IncrementResult` given as its value or made when first read.

    :class:`FieldValues` become a Function, :class:`DeferredValue` its computed value.

    Set on the class after the dataclass is made (so the fields keep their order and
    defaults); the dataclass' ``__init__`` assigns through it.
    """

    def __init__(self, name: str, default: Any) -> None:
        self.slot, self.default = "_" + name, default

    def __get__(self, instance: object | None, owner: type | None = None) -> Any:
        if instance is None:
            return self.default
        value = instance.__dict__.get(self.slot, self.default)
        if isinstance(value, FieldValues):
            value = instance.__dict__[self.slot] = value.function()
        elif isinstance(value, DeferredValue):
            value = instance.__dict__[self.slot] = value.compute()
        return value

    def __set__(self, instance: object, value: Any) -> None:
        instance.__dict__[self.slot] = value


@dataclass(eq=False)
class IncrementResult:
    """The state of the system at the end of an accepted increment.

    Attributes:
        increment: 1-based increment number.
        load_factor: The load factor reached.
        displacement: Total displacement since the start (a DOLFINx Function; given as
            one or as :class:`FieldValues`, whose Function is made when first read).
        stress: Cell-wise stress tensor (a DOLFINx Function, tension-positive; given as
            one or as :class:`FieldValues`).
        contacts: The contact pairs.
        reaction: Nodal reaction forces at prescribed dofs (zero elsewhere), scalar dofs
            (given as an array or as :class:`DeferredValue`, computed when first read).
            A supported rigid body or DDA block gets nodal forces statically equivalent to
            its generalized reaction (their sums are its resultant).
        lcp_size: Number of LCP unknowns.
        pivots: Lemke pivots spent in the increment (all its iterations).
        lcp_error: Complementarity error of the last LCP.
        iterations: Equilibrium iterations of the static increment.
        out_of_balance: Relative out-of-balance force at acceptance, || F - f_int - K dU +
            C_R R || on the free dofs over the load scale, after the last equilibrium
            iteration (below the analysis' tolerance, or at the round-off floor or the noise
            level the iteration reached).
        timings: Seconds per phase (:data:`TIMING_KEYS`): 'search' (the contact search),
            'assembly' (the operators), 'factorization' and 'schur' (the condensation),
            'lcp', 'update' (the state update and the result) and 'output' (writing it).
        coordinates: The configuration after the increment: the mesh geometry coordinates
            (the shape of ``mesh.geometry.x``) at its end, or None when the analysis keeps
            the reference geometry (a geometrically linear run). Writers and pictures draw
            the result in this configuration.
        time: Simulated time at the end of the step (dynamic analyses).
        velocity: Velocity (a DOLFINx Function, or given as :class:`FieldValues`; dynamic
            analyses).
        energy: Energy bookkeeping of a dynamic analysis (see
            :class:`dda_fenicsx.dynamics.DynamicAnalysis`).
        plastic: The plastic state of the Mohr-Coulomb cells (None without plasticity).
        condensation: ``"paper"`` or ``"force"``: the condensation of the increment's LCP.
        cell_body: Body (cell tag value) of each local mesh cell, in cell order (None:
            unknown; pictures then take the mesh's connected parts as the bodies).
        body_kinds: Kind (``"fe"``, ``"rigid"``, ``"dda"``) of each body, by cell tag value
            (pictures colour rigid bodies by body, not by their zero stress).
        body_names: Name of each body, by cell tag value (for picture legends).
        equilibrium_residual: Relative residual of equilibrium of the accepted state (static
            analyses; None in dynamics): || f_int(sigma_new) - F - C_R R || on the free
            dofs over the load scale, f_int assembled from the updated stresses of every
            body, supported or not, after the stress update (independent of the
            iteration's own measure ``out_of_balance``; e.g. 3e-6 for an FE block 1e9 times
            stiffer than its base, whose strains its nodal displacements resolve only so
            far).
    """

    increment: int
    load_factor: float
    displacement: fem.Function
    stress: fem.Function
    contacts: ContactResults
    reaction: npt.NDArray[np.float64]
    lcp_size: int
    pivots: int
    lcp_error: float
    iterations: int
    out_of_balance: float
    timings: dict[str, float] = field(default_factory=dict)
    coordinates: npt.NDArray[np.float64] | None = None
    time: float | None = None
    velocity: fem.Function | None = None
    energy: dict[str, float] | None = None
    plastic: PlasticResults | None = None
    condensation: str = "paper"
    cell_body: npt.NDArray[np.integer] | None = None
    body_kinds: dict[int, str] | None = None
    body_names: dict[int, str] | None = None
    equilibrium_residual: float | None = None

    def reaction_on(self, dofs: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Total reaction (Rx, Ry) over the scalar dofs ``dofs`` (e.g. a support)."""
        dofs = np.asarray(dofs)
        return np.array([self.reaction[dofs[dofs % 2 == c]].sum() for c in (0, 1)])


for _name in ("displacement", "stress", "velocity", "reaction"):  # made when first read
    setattr(IncrementResult, _name, _DeferredField(_name, getattr(IncrementResult, _name, None)))
del _name


def comparison_line(
    case: str, quantity: str, computed: float, reference: float, params: dict
) -> str:
    """The one-line JSON comparison every demo prints last.

    Args:
        case: Name of the benchmark case.
        quantity: What is compared, with its unit.
        computed: The computed value.
        reference: The analytical or published value.
        params: The physical inputs, so that anyone can recompute the reference.

    Returns:
        JSON with keys case, quantity, computed, reference, rel_error, params.
    """
    computed, reference = float(computed), float(reference)
    return json.dumps(
        {
            "case": case,
            "quantity": quantity,
            "computed": computed,
            "reference": reference,
            "rel_error": abs(computed - reference) / abs(reference),
            "params": params,
        }
    )


# The writer lives in its own module; it is importable from here as before.
from dda_fenicsx.io.writers import ResultsWriter  # noqa: E402
