"""What the parts of an analysis share: declarations of attributes and methods, for the checker.

An analysis is put together from parts, one concept each (:class:`~.forms.BodyForms`,
:class:`~.supports.SupportChecks`, :class:`~.commit.Commit`, the static analysis'
:class:`~.equilibrium.EquilibriumIteration` and :class:`~.limit.LimitSearch`, the dynamic
analysis' :class:`~.energy.EnergyBookkeeping`, :class:`~.damping.Damping` and
:class:`~.impact.ContactStabilized`). A part uses attributes that another part or the
full analysis (:class:`~.pipeline.IncrementalAnalysis`, :class:`~.static.StaticAnalysis`,
:class:`~.dynamic.DynamicAnalysis`) sets. The classes here declare those attributes (with
annotations only: no values, nothing exists at run time) and the methods and read-only
properties the parts call across (under ``TYPE_CHECKING``: the analyses define them), so
that each part is type checked on its own. Every part inherits from one of them:

* :class:`AnalysisParts`: what the increment pipeline sets up (model, dofs, forms,
  supports, state); inherited by every part and by :class:`IncrementalAnalysis`;
* :class:`StaticParts`: in addition, what the static analysis sets up;
* :class:`DynamicParts`: in addition, what the dynamic analysis sets up.

Declared here is what a module uses from another (the dynamic analysis reads the
mass, for instance); what a part defines and uses itself stays in its module.
"""

from __future__ import annotations

import collections
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    import scipy.sparse
    from dolfinx import fem

    from dda_fenicsx.condensation import CondensedSystem, RigidModeSolver, SparseCholesky
    from dda_fenicsx.contact import (
        BoundaryTopology,
        ContactForceElements,
        ContactPairs,
        ContactSearch,
    )
    from dda_fenicsx.contact.pair_table import PairTable
    from dda_fenicsx.generalized import GeneralizedCoordinates
    from dda_fenicsx.io.writers import ResultsWriter
    from dda_fenicsx.lcp import LCPBasis
    from dda_fenicsx.loads import ExternalLoads
    from dda_fenicsx.materials import Elastic
    from dda_fenicsx.model import Body, Model
    from dda_fenicsx.plasticity import PlasticCells
    from dda_fenicsx.results import IncrementResult

    from .damping import RayleighDamping
    from .outcomes import LimitReached, Solution
    from .state import AnalysisState


def body_material(body: Body) -> Elastic:
    """The material of a body of an analysis' model (every body has one: ``Model.check``).

    Raises:
        ValueError: If the body has no material (a model an analysis refuses).
    """
    if body.material is None:
        raise ValueError(
            f"body {body.name!r} has no material: call model.body(name, dda.Elastic(...))"
        )
    return body.material


class AnalysisParts:
    """The attributes and methods the parts of every analysis share (declarations only).

    Set by :class:`~dda_fenicsx.analysis.pipeline.IncrementalAnalysis` (its ``__init__``
    and :meth:`~dda_fenicsx.analysis.forms.BodyForms._build_forms` /
    :meth:`~dda_fenicsx.analysis.forms.BodyForms._build_supports`); see the documentation
    of the attributes there.
    """

    # -- set up by IncrementalAnalysis.__init__
    model: Model
    verbose: bool
    update_geometry: bool
    topology: BoundaryTopology
    contact_search: ContactSearch
    search_distance: float
    state_tolerance: float
    V: fem.FunctionSpace
    num_nodal_dofs: int
    num_dofs: int
    generalized: GeneralizedCoordinates
    plastic: PlasticCells | None
    state: AnalysisState
    results: list[IncrementResult] | collections.deque[IncrementResult]
    output_every: int
    _writer: ResultsWriter | None
    _pending: list[tuple[IncrementResult, str | None]]
    _lcp_solves: int
    _body_fields: dict[str, Any]

    # -- the bodies' forms and loads (BodyForms._build_forms)
    stress: fem.Function
    displacement: fem.Function
    external_loads: ExternalLoads
    mass: scipy.sparse.csr_matrix | None
    _internal: fem.Form
    _increment_function: fem.Function
    _stress_expressions: list[tuple[npt.NDArray[np.int32], fem.Expression]]
    _stress_increment: fem.Function

    # -- the supports on the nodal and the generalized dofs (BodyForms._build_supports)
    _nodal_fixed: npt.NDArray[np.int64]
    fixed: npt.NDArray[np.int64]
    free: npt.NDArray[np.int64]

    if TYPE_CHECKING:

        @property
        def load_factor(self) -> float:
            """The load factor of the last accepted increment."""
            ...

        @property
        def increment(self) -> int:
            """The number of accepted increments."""
            ...

        @property
        def _solver(self) -> dict[str, Any]:
            """The factorization's options, as keyword arguments of the condensations."""
            ...

        def _loads(self, load_factor: float, time: float | None = None) -> npt.NDArray[np.float64]:
            """External generalized forces T^T F (:class:`~.forms.BodyForms`)."""
            ...

        def _internal_force(self) -> npt.NDArray[np.float64]:
            """T^T f_int(sigma) of the current stresses (:class:`~.forms.BodyForms`)."""
            ...

        def _reduced_mass(self) -> scipy.sparse.csr_matrix:
            """T^T M T on the current geometry (:class:`~.forms.BodyForms`)."""
            ...

        def _contact_groups(
            self, pairs: ContactPairs
        ) -> tuple[npt.NDArray[np.int64], int, npt.NDArray[np.int32]]:
            """The bodies connected through contact pairs (:class:`~.supports.SupportChecks`)."""
            ...

        def _contact_elements(self, pairs: ContactPairs) -> ContactForceElements:
            """The contact force elements of the pairs on the generalized dofs."""
            ...

        def _condense(
            self,
            A: scipy.sparse.spmatrix,
            elements: ContactForceElements,
            planes: npt.NDArray[np.integer],
            factor: SparseCholesky | RigidModeSolver | None = None,
            pairs: ContactPairs | None = None,
            frictionless: bool = False,
        ) -> CondensedSystem:
            """Condense an increment with the given candidate yield planes."""
            ...

        def _solve_lcp(
            self,
            system: CondensedSystem,
            elements: ContactForceElements,
            force_free: npt.NDArray[np.float64],
            increment: npt.NDArray[np.float64],
            basis: LCPBasis | None,
            where: str,
            acting: npt.NDArray[np.float64] | None = None,
        ) -> Solution:
            """Solve the increment's LCP (eq. 18) for a right-hand side, and recover (eq. 17)."""
            ...

        @staticmethod
        def _add_timings(timings: dict[str, float], system: CondensedSystem) -> None:
            """Add a condensation's timings (:class:`~.pipeline.IncrementalAnalysis`)."""
            ...

        def _warm_basis(
            self, pairs: ContactPairs, system: CondensedSystem, stored: PairTable | None = None
        ) -> LCPBasis | None:
            """The stored basis of the pairs (:class:`~.warm_start.WarmStart`)."""
            ...

        @staticmethod
        def _basis_table(
            pairs: ContactPairs, system: CondensedSystem, basis: LCPBasis | None
        ) -> PairTable:
            """An LCP basis as a table by pair key (:class:`~.warm_start.WarmStart`)."""
            ...


class StaticParts(AnalysisParts):
    """In addition, what the parts of a static analysis share (declarations only).

    Set by :class:`~dda_fenicsx.analysis.static.StaticAnalysis`.
    """

    limit: LimitReached | None
    _body_area: dict[str, float]
    _floating_fe: list[Body]
    _rigid_basis: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]]
    _mechanism_warned: bool
    _crossed_mesh: bool
    _held_by_terms: set[int]


class DynamicParts(AnalysisParts):
    """In addition, what the parts of a dynamic analysis share (declarations only).

    Set by :class:`~dda_fenicsx.analysis.dynamic.DynamicAnalysis`.
    """

    stabilized: bool
    _damping: list[tuple[RayleighDamping, npt.NDArray[np.bool_]]]
    _no_damping: scipy.sparse.csr_matrix | None
    _gravity_scale: float

    if TYPE_CHECKING:

        @property
        def energy(self) -> dict[str, float]:
            """The energy totals after the last accepted step."""
            ...

        @property
        def velocity(self) -> npt.NDArray[np.float64]:
            """The generalized velocity after the last accepted step."""
            ...

        def _no_impact(self) -> npt.NDArray[np.float64]:
            """Impact bookkeeping of a step without impact (:class:`~.energy.EnergyBookkeeping`)."""
            ...

        def _velocity_jump(
            self,
            M: scipy.sparse.csr_matrix,
            before: npt.NDArray[np.float64],
            after: npt.NDArray[np.float64],
        ) -> npt.NDArray[np.float64]:
            """Energy of a velocity jump by an impulse (:class:`~.energy.EnergyBookkeeping`)."""
            ...
