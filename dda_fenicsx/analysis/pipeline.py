"""The increment pipeline that static and dynamic analyses share (docs/method.md, section 5).

Each increment (paper, steps 1-5), run on a trial copy of the analysis' state
(:meth:`IncrementalAnalysis._transaction`) and committed only when accepted:

1. searches the contact pairs once (:class:`dda_fenicsx.contact.ContactSearch`);
2. assembles the bodies' operators (UFL forms; closed forms for rigid bodies and DDA
   blocks, :mod:`dda_fenicsx.block_operators`) and the contact force elements, and reduces
   them to the generalized dofs of rigid bodies and DDA blocks
   (:mod:`dda_fenicsx.generalized`: T^T K T, T^T F, G T) (:meth:`~IncrementalAnalysis._assemble`);
3. condenses equilibrium, contact flow and interface strength into one LCP
   (:mod:`dda_fenicsx.condensation`, eq. 17-18, or the force-based condensation
   where the contacts are redundant) (:meth:`~IncrementalAnalysis._condense`);
4. solves it with :func:`dda_fenicsx.lcp.lemke`, warm-started from the previous
   increment's basis (for block systems that basis is first solved on its own rows of W,
   without forming M: :func:`~dda_fenicsx.condensation.solve_basis`), and recovers the
   flows and forces (eq. 17), growing the set of
   candidate yield planes until no cell violates its yield surface
   (:meth:`~IncrementalAnalysis._solve_coupled`);
5. updates stress, geometry, contact forces and pair states
   (:meth:`~dda_fenicsx.analysis.commit.Commit._update_state`).

The static analysis (:mod:`~dda_fenicsx.analysis.static`) supplies its operator
A = K + c M_1 and its acceptance rule (the equilibrium iteration); the dynamic one
(:mod:`~dda_fenicsx.analysis.dynamic`) its Newmark operator and its step checks.
"""

from __future__ import annotations

import collections
import functools
import math
import os
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from time import perf_counter
from typing import Any, Literal, Self

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.condensation import (
    CONDENSATIONS,
    PLASTIC_LCPS,
    CondensationCache,
    CondensedSystem,
    ForceCondensedSystem,
    RedundantContactError,
    RigidModeSolver,
    SparseCholesky,
    apply_J,
    condense,
    condense_force_based,
    solve_basis,
)
from dda_fenicsx.contact import (
    BoundaryTopology,
    ContactForceElements,
    ContactPairs,
    ContactSearch,
    contact_force_elements,
    gap_resolution,
)
from dda_fenicsx.generalized import GeneralizedCoordinates
from dda_fenicsx.lcp import LCPBasis, LCPStatus, lemke
from dda_fenicsx.materials import MohrCoulomb
from dda_fenicsx.model import Model
from dda_fenicsx.plasticity import PlasticCells
from dda_fenicsx.results import IncrementResult, ResultsWriter
from dda_fenicsx.sparse_products import matvec

from .commit import Commit
from .forms import BodyForms
from .options import checked_petsc_options, results_store
from .outcomes import Assembly, LCPFailure, Solution
from .state import AnalysisState
from .supports import SupportChecks
from .warm_start import WarmStart


class IncrementalAnalysis(BodyForms, SupportChecks, WarmStart, Commit):
    """What static and dynamic analyses share: set-up, one LCP per increment, updates.

    Not used directly: see :class:`StaticAnalysis` and
    :class:`dda_fenicsx.dynamics.DynamicAnalysis`.

    Args:
        model: The model (materials, joints, loads and supports defined).
        search_distance: Pairs with a gap up to this distance enter an increment; default:
            the median boundary facet length.
        output: Optional output stem, e.g. ``"results/pull"``: writes ``pull.bp``
            (displacement, velocity), ``pull_stress.bp`` (stress, plastic fields) and
            ``pull_contacts.pvd`` as the run goes, each step at its configuration and at
            its time or load factor (ParaView; see :class:`~dda_fenicsx.io.ResultsWriter`).
            A killed run stays readable up to its last completed step.
        verbose: Print progress lines.
        update_geometry: Move the mesh with the displacements (default, the method's large
            motion); False keeps the reference geometry (a geometrically linear analysis,
            e.g. for limit loads), for a single body only.
        condensation: How an increment becomes one LCP: ``"paper"`` (eq. 17-18: the flows
            delta as unknowns, K_R = S^-1), ``"force"`` (the contact forces as unknowns
            with the Delassus operator, for redundant contacts:
            :func:`~dda_fenicsx.condensation.condense_force_based`), or ``"auto"``
            (default: the paper's, and the force-based one in an increment where S is
            singular, e.g. a rigid block on two corners).
        plastic_lcp: The form of the LCP of Mohr-Coulomb bodies' plastic multipliers:
            ``"auto"`` (default) keeps M = H_p - Y A^-1 C_p in its sparse blocks
            (:class:`~dda_fenicsx.lcp.MixedLCP`: no dense matrix, one solve per product)
            in increments without contact pairs, ``"dense"`` forms it (one solve per
            candidate plane; the reference). Increments with contact pairs form it
            densely in either case.
        initial: A state to start from (:class:`~dda_fenicsx.AnalysisState`, e.g.
            ``other.state``, or an analysis of the same model), at rest; default: the
            model's reference configuration, unstressed.
        petsc_options: PETSc options of the sparse factorization of each increment's
            operator (a KSP ``preonly`` with a PC ``cholesky`` and MUMPS by default, as in
            DOLFINx's ``LinearProblem``), e.g. ``{"pc_factor_mat_solver_type": "superlu"}``
            or MUMPS ``mat_mumps_icntl_*`` options; see
            :class:`~dda_fenicsx.condensation.SparseCholesky`.
        petsc_options_prefix: The options prefix of the factorization (default: a unique
            one, so that no global option acts on it).
        keep_results: Which accepted results ``run.results`` keeps: True (default) all,
            an integer n the last n (a long run's memory stays bounded), False none (the
            results are still yielded by ``steps`` and written to ``output``).
    """

    _cold_start: bool = True
    """Whether an LCP whose warm start fails follows the cold path (see
    :func:`~dda_fenicsx.lcp.lemke`); a static plastic increment without pseudo-inertia
    falls back on its retry with pseudo-inertia instead."""

    _pivot_budget: int | None = None
    """Lemke pivots left to the increment's LCPs (None: no budget beyond Lemke's own cap);
    a static plastic increment without pseudo-inertia has one (see
    :data:`~dda_fenicsx.analysis.equilibrium.PLASTIC_PIVOT_BUDGET`)."""

    _basis_changes: int = 0
    """The most unknowns whose basic member changed between the warm basis of one of the
    increment's LCPs and its solution: at most the pivots of a Lemke path, more after
    block exchanges (:mod:`~dda_fenicsx.lcp.block_pivoting`); the next pivot budget
    reads it."""

    def __init__(
        self,
        model: Model,
        *,
        search_distance: float | None = None,
        output: str | Path | None = None,
        verbose: bool = True,
        update_geometry: bool = True,
        condensation: Literal["auto", "paper", "force"] = "auto",
        plastic_lcp: Literal["auto", "dense"] = "auto",
        initial: AnalysisState | IncrementalAnalysis | None = None,
        petsc_options: dict[str, object] | None = None,
        petsc_options_prefix: str | None = None,
        keep_results: bool | int = True,
    ) -> None:
        model.check()
        self.petsc_options = checked_petsc_options(petsc_options, petsc_options_prefix)
        self.petsc_options_prefix = petsc_options_prefix
        self.factorization: str | None = None
        """The solver that factorized the last increment's operator (e.g. "mumps")."""
        self._condensation_cache = CondensationCache()
        if condensation not in CONDENSATIONS:
            raise ValueError(
                f"condensation must be one of {list(CONDENSATIONS)}, got {condensation!r}"
            )
        if condensation == "force" and any(
            isinstance(b.material, MohrCoulomb) for b in model.bodies.values()
        ):
            raise ValueError(
                "condensation='force' does not take Mohr-Coulomb bodies: use 'paper' or 'auto'"
            )
        self.condensation = condensation
        if plastic_lcp not in PLASTIC_LCPS:
            raise ValueError(
                f"plastic_lcp must be one of {list(PLASTIC_LCPS)}, got {plastic_lcp!r}"
            )
        self.plastic_lcp = plastic_lcp
        if not update_geometry and len(model.bodies) > 1:
            raise ValueError(
                "update_geometry=False keeps the reference geometry, which contact between "
                f"bodies cannot (the model has {len(model.bodies)} bodies); use it for a "
                "single body, or keep update_geometry=True"
            )
        self.update_geometry = bool(update_geometry)
        self.model = model
        self.verbose = verbose
        self.topology = BoundaryTopology.build(model)
        x = model.mesh.geometry.x[:, :2]
        lengths = np.linalg.norm(
            x[self.topology.facet_nodes[:, 0]] - x[self.topology.facet_nodes[:, 1]], axis=1
        )
        if search_distance is None:
            search_distance = float(np.median(lengths))
        if not (math.isfinite(search_distance) and search_distance > 0):
            raise ValueError(f"search_distance must be > 0, got {search_distance!r}")
        self.search_distance = float(search_distance)
        self.contact_search = ContactSearch(model, self.topology, self.search_distance)
        """The contact search of the increments (its candidates reused while bodies move
        less than its margin)."""
        self.state_tolerance = 1e-9 * float(np.ptp(x, axis=0).max())
        self.V = model.function_space
        self.num_nodal_dofs = 2 * self.V.dofmap.index_map.size_local
        self.generalized = GeneralizedCoordinates(model, self.V)
        """The map T from generalized to nodal dofs (rigid bodies, DDA blocks)."""
        self.num_dofs = self.generalized.num
        if not np.array_equal(model.mesh.geometry.x, model.reference_coordinates):
            model.record_reference()  # the user moved the mesh nodes: that is the reference
        self.reference_coordinates = model.reference_coordinates
        """The model's reference configuration (the mesh node coordinates, read-only)."""
        self._build_forms()
        self._build_supports()
        self.results: list[IncrementResult] | collections.deque[IncrementResult] = results_store(
            keep_results
        )
        """The accepted results kept (see ``keep_results``)."""
        self.output_every = 1
        self._lcp_solves = 0
        self._pending: list[tuple[IncrementResult, str | None]] = []
        self.plastic: PlasticCells | None = (
            PlasticCells(model, self.V)
            if any(isinstance(b.material, MohrCoulomb) for b in model.bodies.values())
            else None
        )
        """The Mohr-Coulomb cells' yield planes and plastic state (None without plasticity)."""
        zeros = np.zeros(self.num_dofs)
        self.state = AnalysisState(
            coordinates=self.reference_coordinates.copy(),
            generalized_displacement=zeros.copy(),
            displacement=np.zeros_like(self.displacement.x.array),
            stress=np.zeros_like(self.stress.x.array),
            contact_force=zeros.copy(),
            velocity=zeros.copy(),
            acceleration=zeros.copy(),
            plastic=self.plastic.state if self.plastic is not None else None,
        )
        """The committed state (:class:`~dda_fenicsx.analysis.AnalysisState`)."""
        if initial is not None:
            self.state = self._initial_state(initial)
            self._load_state()
        self._writer = ResultsWriter(output, model.mesh) if output is not None else None
        # the bodies of the cells, their kinds and names, shared by every result (pictures)
        tdim = model.mesh.topology.dim
        cell_body = np.zeros(model.mesh.topology.index_map(tdim).size_local, np.int32)
        for body in model.bodies.values():
            cell_body[body.cells] = body.tag
        cell_body.flags.writeable = False
        self._body_fields = {
            "cell_body": cell_body,
            "body_kinds": {b.tag: b.kind for b in model.bodies.values()},
            "body_names": {b.tag: b.name for b in model.bodies.values()},
        }
        with self.model.configuration(self.state.coordinates):
            self._check_initial_contacts()

    @property
    def load_factor(self) -> float:
        """The load factor of the last accepted increment."""
        return self.state.load_factor

    @property
    def increment(self) -> int:
        """The number of accepted increments."""
        return self.state.increment

    @property
    def contact_force(self) -> npt.NDArray[np.float64]:
        """Generalized forces C_R R of the contacts at the last accepted increment."""
        return self.state.contact_force

    def _initial_state(self, initial: AnalysisState | IncrementalAnalysis) -> AnalysisState:
        """The state this analysis starts from: a copy of ``initial``'s, at rest."""
        if isinstance(initial, IncrementalAnalysis):
            if initial.model is not self.model:
                raise ValueError("initial must be an analysis of the same model, or its state")
            initial = initial.state
        if not isinstance(initial, AnalysisState):
            raise TypeError(
                "initial must be an AnalysisState (e.g. run.state) or an analysis of the same "
                f"model, got {type(initial).__name__}"
            )
        sizes = (len(initial.generalized_displacement), len(initial.displacement))
        if sizes != (self.num_dofs, len(self.displacement.x.array)) or (
            initial.coordinates.shape != self.reference_coordinates.shape
        ):
            raise ValueError(
                "initial is the state of another model (its dofs or nodes differ from this "
                "model's): start from a state of an analysis of this model"
            )
        if (initial.plastic is None) != (self.plastic is None):
            raise ValueError("initial is the state of a model with other Mohr-Coulomb bodies")
        state = initial.at_rest()
        state.increment = 0
        state.time = 0.0
        state.energy = {}
        state.external_force = state.reaction = None
        state.work_scale = state.support_work_booked = 0.0
        return state

    def close(self) -> None:
        """Close the output files (steps written so far stay readable without it)."""
        if self._writer is not None:
            self._writer.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exception: object) -> None:
        self.close()

    def checkpoint(self, path: str | os.PathLike) -> Path:
        """Write the committed state to a checkpoint (mesh, functions and every other state).

        The mesh and the displacement, stress and velocity functions are written with
        adios4dolfinx, the rest of the :class:`~dda_fenicsx.AnalysisState` (pairs, bonds,
        plastic state, warm-start bases, energies) beside them; writing is atomic, so a
        kill leaves the previous checkpoint readable. Safe inside ``for r in
        run.steps(...)``: each step is committed before it is yielded. Continue with
        :meth:`StaticAnalysis.restart` / :meth:`DynamicAnalysis.restart`.

        Args:
            path: The checkpoint directory (created or replaced).

        Returns:
            The checkpoint directory.
        """
        from .checkpoint import write_checkpoint

        return write_checkpoint(path, self)

    def _restore(self, path: str | os.PathLike) -> None:
        """Take the committed state of a checkpoint of this model and analysis kind."""
        from .checkpoint import read_checkpoint

        self.state = read_checkpoint(path, self)
        self._load_state()

    def _load_state(self) -> None:
        """Put the state into the work objects (displacement, stress, plastic cells)."""
        self.displacement.x.array[:] = self.state.displacement
        self.stress.x.array[:] = self.state.stress
        if self.plastic is not None and self.state.plastic is not None:
            self.plastic.state = self.state.plastic

    def _transaction[Outcome](self, attempt: Callable[[], Outcome]) -> Outcome:
        """Run one increment's ``attempt`` on a trial state; commit it if accepted.

        The attempt works on a copy of the committed state (``self.state`` is the trial
        state while it runs), with the mesh in the state's configuration. It returns the
        increment's :class:`~dda_fenicsx.IncrementResult` when the increment is accepted:
        the trial state becomes the committed one, and the result is published (written,
        kept and printed). Anything else it returns (why it failed), or an exception or an
        interrupt, leaves the committed state as it was. Either way the mesh is back in
        its reference configuration afterwards.

        Returns:
            What ``attempt`` returned.
        """
        committed = self.state
        self.state = committed.copy()
        pending, self._pending = self._pending, []
        accepted = False
        try:
            with self.model.configuration(self.state.coordinates):
                self._load_state()
                outcome = attempt()
            accepted = isinstance(outcome, IncrementResult)
        finally:
            if not accepted:
                self.state = committed
                self._pending = pending
            self._load_state()
        published, self._pending = self._pending, pending
        for result, line in published:
            self._write(result, line)
        return outcome

    def generalized_dofs(self, body: str | int) -> npt.NDArray[np.float64]:
        """Return the accumulated generalized displacement of a rigid body or DDA block.

        Args:
            body: The body's name or cell tag.

        Returns:
            (u0, v0, theta) of a rigid body, (u0, v0, theta, eps_x, eps_y, gamma_xy) of a
            DDA block: the motion of its centroid, its rotation (rad) and, for a DDA block,
            the sum of its strain increments.

        Raises:
            ValueError: If the body is an FE body (its dofs are the nodal displacements).
        """
        name = self.model.body_name(self.model.body_tag(body))
        for reduced in self.generalized.reduced:
            if reduced.name == name:
                total = self.state.generalized_displacement
                return total[reduced.offset : reduced.offset + reduced.count].copy()
        raise ValueError(
            f"body {name!r} is a finite-element body: its dofs are the nodal displacements "
            "(analysis.displacement)"
        )

    def _assemble(self, load_factor: float, time: float | None = None) -> Assembly:
        """Search the pairs and assemble the increment's operators (paper steps 1-2).

        Returns:
            The pairs, their contact force elements, K, the external force and the internal
            force f_int(sigma_t), all on the generalized dofs (reduced by T on rigid bodies
            and DDA blocks).
        """
        self._lcp_solves = self._basis_changes = 0
        generalized = self.generalized
        generalized.update()  # T on the current geometry
        start = perf_counter()
        pairs = self.contact_search(self.model.mesh.geometry.x, bonded=self.state.bonded)
        search_seconds = perf_counter() - start
        elements = self._contact_elements(pairs)
        K, internal = self._body_operators()
        if self.plastic is not None:
            self.plastic.assemble()
        external = self._loads(load_factor, time)
        if not (np.all(np.isfinite(external)) and np.all(np.isfinite(internal))):
            raise ValueError("the loads contain NaN or inf: check gravity, tractions and density")
        return Assembly(pairs, elements, K, external, internal, search_seconds)

    def _contact_elements(self, pairs: ContactPairs) -> ContactForceElements:
        """The contact force elements of the pairs on the generalized dofs (G T, T^T C_R)."""
        return contact_force_elements(pairs, self.num_nodal_dofs, self.generalized.reduce_columns)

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
        """Solve the increment's LCP (eq. 18) for a right-hand side, and recover (eq. 17).

        Args:
            system: The condensed system.
            elements: Its contact force elements.
            force_free: F of eq. (16a) on the free dofs, less A times ``increment``.
            increment: The displacement increment so far (prescribed part, earlier iterates).
            basis: Warm-start basis or None.
            where: Description of the increment for error messages.
            acting: Contact forces R_0 of the pairs taken as acting already (e.g. the
                previous equilibrium iteration's), or None: the LCP is formed with
                F + C_R R_0 and the gap e = b + W J R_0 (see
                :meth:`~dda_fenicsx.condensation.CondensedSystem.lcp_vector`), the same
                LCP, with only R - R_0 computed through W^{-1}.

        Returns:
            The :class:`~dda_fenicsx.analysis.outcomes.Solution`: the displacement correction
            on the free dofs, R, delta, the plastic multipliers and Lemke's result.

        Raises:
            LCPFailure: If Lemke ends without a solution (the cause is named).
        """
        if acting is not None:
            force_free = force_free + elements.contact_force(acting)[self.free]
        displacement_load = system.solve(force_free)
        free_gap = (
            elements.gap + matvec(system.G, increment) + matvec(system.G_free, displacement_load)
        )
        if acting is not None:  # e = b + W J R_0, W = G A^-1 G^T + D_k: the joints' part
            free_gap = free_gap + elements.compliance * apply_J(acting)
        q = system.lcp_vector(free_gap, system.free_margin(increment, displacement_load), acting)
        if not len(q):
            empty = np.zeros(0)
            return Solution(system, displacement_load, empty, empty, empty, None)
        atol = system.gap_tolerance(gap_resolution(self.model.mesh.geometry.x))
        solution = None
        if basis is not None and isinstance(system, ForceCondensedSystem) and system.deferred:
            solution = solve_basis(system, q, basis, atol)  # the warm basis, without M
        if solution is None:
            solution = lemke(
                system.lcp_matrix(),
                q,
                basis=basis,
                atol=atol,
                cold_start=self._cold_start,
                max_pivots=self._pivot_budget,
            )
            if self._pivot_budget is not None:
                self._pivot_budget = max(self._pivot_budget - solution.pivots, 0)
            if basis is not None and basis.active.size == solution.basis.active.size:
                changed = int(np.count_nonzero(basis.active != solution.basis.active))
                self._basis_changes = max(self._basis_changes, changed)
        if solution.status is not LCPStatus.SOLVED:
            raise LCPFailure(
                f"{where}: the LCP of {len(q)} unknowns was not solved: {solution.message}",
                solution.status,
                solution.ray,
            )
        delta, multipliers, R = system.recover(solution.z, free_gap, acting)
        change = R if acting is None else R - acting
        correction = system.displacement(displacement_load, change, multipliers)
        return Solution(system, correction, R, delta, multipliers, solution, solution.pivots)

    def _condense(
        self,
        A: scipy.sparse.spmatrix,
        elements: ContactForceElements,
        planes: npt.NDArray[np.integer],
        factor: SparseCholesky | RigidModeSolver | None = None,
        pairs: ContactPairs | None = None,
        frictionless: bool = False,
    ) -> CondensedSystem:
        """Condense an increment with the given candidate yield planes.

        The paper's condensation (eq. 17-18) is used unless ``condensation="force"``, or,
        with ``"auto"``, the contact constraints are redundant (S singular): then the
        force-based one (:func:`~dda_fenicsx.condensation.condense_force_based`). With
        ``frictionless`` (pairs without friction, cohesion or dilation: the
        contact-stabilized scheme's projections) and no ``condensation="paper"``, the
        force-based LCP of the normal forces alone
        (:class:`~dda_fenicsx.condensation.NormalForceCondensedSystem`).
        """
        generalized = self.generalized
        plastic = None
        if self.plastic is not None:
            operators = self.plastic.operators(planes)
            plastic = replace(
                operators,
                Y=generalized.reduce_columns(operators.Y),
                C_p=generalized.reduce_rows(operators.C_p),
            )
        pair_bodies = None
        if pairs is not None:
            pair_bodies = np.column_stack([pairs.point_body, pairs.segment_body])
        normal_only = frictionless and self.condensation != "paper" and plastic is None
        try:
            if normal_only:
                pass  # the force-based LCP of the normal forces alone
            elif self.condensation == "auto" and self._surely_redundant(elements, pair_bodies):
                raise RedundantContactError(
                    "the contact constraints are redundant: more rigid constraint rows than "
                    "rigid-body dofs"
                )
            elif self.condensation != "force":
                return self._factorized(
                    condense(
                        A,
                        elements,
                        self.free,
                        plastic,
                        factor=factor,
                        cache=self._condensation_cache,
                        dof_body=self.generalized.body_of_dof[self.free],
                        plastic_lcp=self.plastic_lcp,
                        **self._solver,
                    )
                )
        except RedundantContactError as error:
            if self.condensation == "paper":
                raise
            if plastic is not None and len(plastic):
                raise RedundantContactError(
                    f"{error}; the force-based condensation does not take Mohr-Coulomb "
                    "bodies (known limit): avoid redundant contacts next to yielding cells"
                ) from error
        return self._factorized(
            condense_force_based(
                A,
                elements,
                self.free,
                factor=factor,
                cache=self._condensation_cache,
                normal_only=normal_only,
                deferred=plastic is None,
                **self._block_structure(pair_bodies),
                **self._solver,
            )
        )

    @property
    def _solver(self) -> dict[str, Any]:
        """The factorization's options, as keyword arguments of the condensations."""
        return {
            "petsc_options": self.petsc_options,
            "petsc_options_prefix": self.petsc_options_prefix,
        }

    def _factorized(self, system: CondensedSystem) -> CondensedSystem:
        self.factorization = system.solver_type
        return system

    def _surely_redundant(self, elements, pair_bodies: npt.NDArray[np.integer] | None) -> bool:
        """True if S is singular by counting: more rigid constraint rows than rigid dofs.

        The rows of pairs between rigid bodies and DDA blocks with rigid joints get no
        compliance from an FE body or a joint, so their part of W has rank at most the
        number of free rigid-body and DDA-block dofs; with more rows it is singular, and
        the paper's condensation need not be tried.
        """
        if pair_bodies is None or self.generalized.identity or not len(pair_bodies):
            return False
        is_reduced, rigid_dofs = self._reduced_bodies
        stiff = (elements.compliance[0::2] == 0) & (elements.compliance[1::2] == 0)
        rigid_pairs = is_reduced[pair_bodies].all(axis=1) & stiff
        return 2 * int(rigid_pairs.sum()) > rigid_dofs

    @functools.cached_property
    def _reduced_bodies(self) -> tuple[npt.NDArray[np.bool_], int]:
        """Whether each body tag is a rigid body or DDA block, and their free dofs' count."""
        tags = np.array([body.tag for body in self.generalized.reduced], dtype=np.int64)
        body_of_dof = self.generalized.body_of_dof
        size = int(max(body_of_dof.max(initial=0), tags.max(initial=0))) + 1
        is_reduced = np.zeros(size, dtype=bool)
        is_reduced[tags] = True
        return is_reduced, int(is_reduced[body_of_dof[self.free]].sum())

    def _block_structure(self, pair_bodies: npt.NDArray[np.integer] | None) -> dict[str, Any]:
        """The bodies of the free dofs and of the pairs, for a sparse Delassus operator."""
        if pair_bodies is None:
            return {}
        return {
            "dof_body": self.generalized.body_of_dof[self.free],
            "pair_bodies": pair_bodies,
        }

    @staticmethod
    def _add_timings(timings: dict[str, float], system) -> None:
        timings["factorization"] += system.timings["factorization"]
        timings["schur"] += system.timings["schur"]

    def _solve_coupled(
        self, A, pairs, elements, system, force_free, increment, basis, where
    ) -> Solution:
        """Solve the coupled contact and plasticity LCP, growing the candidate set.

        After each solve every yield plane left out of the LCP is checked on the
        resulting stress; violated planes join the candidate set and the LCP is solved
        again (warm-started), so the accepted solution has every cell inside its yield
        surface.

        Returns:
            The final system's solution, with the pivots of every round.
        """
        pivots = 0
        while True:
            self._lcp_solves += 1
            try:
                solved = self._solve_lcp(system, elements, force_free, increment, basis, where)
            except LCPFailure as failure:
                failure.system = system  # the LCP that failed (its candidate planes)
                raise
            pivots += solved.pivots
            if self.plastic is None:
                return solved  # one round: its own pivots
            total = increment.copy()
            total[self.free] += solved.correction
            violated = self.plastic.violations(
                self.generalized.expand(total), system.planes, solved.multipliers
            )
            if not violated.size:
                return replace(solved, pivots=pivots)
            planes = np.union1d(system.planes, violated)
            if solved.lcp is not None:
                self._store_basis(pairs, system, solved.lcp.basis)
            system = self._condense(A, elements, planes, factor=system.factor, pairs=pairs)
            basis = self._warm_basis(pairs, system)
