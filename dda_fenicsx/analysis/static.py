"""Analysis drivers: static analysis over load increments (docs/method.md, section 5).

Each increment (paper, steps 1-5):

1. searches the contact pairs once (:class:`dda_fenicsx.contact.ContactSearch`);
2. assembles the bodies' UFL operators and the contact force elements, and reduces
   them to the generalized dofs of rigid bodies and DDA blocks
   (:mod:`dda_fenicsx.generalized`: T^T K T, T^T F, G T);
3. condenses equilibrium, contact flow and interface strength into one LCP
   (:mod:`dda_fenicsx.condensation`, eq. 17-18, or the force-based condensation
   where the contacts are redundant);
4. solves it with :func:`dda_fenicsx.lcp.lemke`, warm-started from the
   previous increment's basis;
5. updates stress, geometry, contact forces and pair states.

Static equilibrium with bodies held only by their contacts (a singular K)
follows docs/method.md, section 5: the increment is solved with
A = K + c M_1 (M_1 the unit-density mass of the bodies whose supports leave a
rigid mode free, c = 1e-4 E_ref / area per body, E_ref the smallest Young's
modulus among the body and the bodies it touches, so a stiff block on a soft
base gets a pseudo-mass scaled by the base; a pseudo-inertia that makes
floating bodies solvable; anchored bodies get none; on a floating FE body it
acts on the rigid modes only, c M Q (Q^T M Q)^-1 Q^T M, and A^-1 is applied
split into rigid and deformation parts, so that the solves keep the accuracy
of the body's own stiffness, see condensation.RigidModeSolver) and the step is
repeated on the out-of-balance force, with the same pairs and the same
factorized LCP matrix (only q changes; the previous iteration's contact
forces are taken as acting, so that only their change goes through W^-1),
until the out-of-balance force
F - f_int - K dU + C_R R (measured after each solve) is below ``tolerance``
or its round-off floor (the rounding-error bound n eps |K| |dU| / |F| of
the problem). Where one slow mode dominates (a soft rocking mode), the
iteration is extrapolated (Aitken). The converged answer does not depend on
c: it is the static equilibrium, not a penalty. When no static equilibrium
exists (an interface slides or opens without bound under load control), the
out-of-balance force stops decreasing, the same correction again and again:
the analysis reports "equilibrium lost at load factor ..." and accepts no
increment past it. Every accepted increment reports its equilibrium residual
(from the updated stresses), and a plastic increment that responds like a
collapse mechanism is warned about.
"""

from __future__ import annotations

import functools
import math
import os
import time
from collections.abc import Generator, Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse
import ufl
from dolfinx import fem

from dda_fenicsx._compat import matrix_to_scipy
from dda_fenicsx.condensation import CondensedSystem
from dda_fenicsx.contact import ContactForceElements, ContactPairs
from dda_fenicsx.lcp import LCPBasis, LCPStatus
from dda_fenicsx.model import Model
from dda_fenicsx.results import TIMING_KEYS, IncrementResult

from .equilibrium import (
    PLASTIC_PIVOT_BUDGET,
    PLASTIC_PIVOT_MINIMUM,
    PLATEAU_RATIO,
    RETRY_INERTIA,
    ROUND_OFF_FLOOR,
    EquilibriumIteration,
)
from .limit import MAX_HALVINGS, ZERO_BRACKET, LimitSearch
from .outcomes import IncrementFailure, LCPFailure, LimitReached, Solution
from .pipeline import IncrementalAnalysis
from .state import AnalysisState


class StaticAnalysis(EquilibriumIteration, LimitSearch, IncrementalAnalysis):
    """Static analysis of a multi-body system over load increments.

    Args:
        model: The model (materials, joints, loads and supports defined).
        search_distance: Pairs with a gap up to this distance enter an increment; default:
            the median boundary facet length.
        tolerance: Relative out-of-balance force at which an increment is in equilibrium
            (also accepted, when that is higher: the round-off floor of the problem, see
            :meth:`_round_off_floor`; the value reached is ``result.out_of_balance``).
        max_iterations: Equilibrium iterations per increment before giving up.
        output: Optional output stem, e.g. ``"results/pull"``: writes ``pull.bp``
            (displacement), ``pull_stress.bp`` and ``pull_contacts.pvd`` as the run goes
            (see :class:`IncrementalAnalysis`).
        verbose: Print one progress line per increment.
        update_geometry: Move the mesh with the displacements (default); False for a
            geometrically linear analysis of a single body (e.g. a limit load).
        condensation: ``"auto"`` (default), ``"paper"`` or ``"force"`` (see
            :class:`IncrementalAnalysis`).
        plastic_lcp, initial, petsc_options, petsc_options_prefix, keep_results: See
            :class:`IncrementalAnalysis`.

    Example::

        run = dda.StaticAnalysis(model, output="results/pull")
        for result in run.steps(np.linspace(0, 1, 11)):
            print(result.load_factor, result.contacts.states())
        if run.limit:
            print(run.limit.message)
    """

    def __init__(
        self,
        model: Model,
        *,
        search_distance: float | None = None,
        tolerance: float = 1e-11,
        max_iterations: int = 30,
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
        from dda_fenicsx import _checks

        checked_tolerance = _checks.positive_real(
            "tolerance", tolerance, hint="the relative out-of-balance force, e.g. 1e-11"
        )
        assert checked_tolerance is not None  # allow_none=False: a float or ValueError
        tolerance = checked_tolerance
        max_iterations = _checks.count(
            "max_iterations", max_iterations, 1, hint="equilibrium iterations per increment"
        )
        super().__init__(
            model,
            search_distance=search_distance,
            output=output,
            verbose=verbose,
            update_geometry=update_geometry,
            condensation=condensation,
            plastic_lcp=plastic_lcp,
            initial=initial,
            petsc_options=petsc_options,
            petsc_options_prefix=petsc_options_prefix,
            keep_results=keep_results,
        )
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.limit: LimitReached | None = None
        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        floating = {body.name for body in self._floating_bodies()}
        cells = fem.functionspace(model.mesh, ("DG", 0))
        cell_area = fem.assemble_vector(fem.form(ufl.TestFunction(cells) * ufl.dx)).array
        # c = PSEUDO_INERTIA E_ref / area of each body, cell by cell; E_ref is set per
        # increment from the bodies it touches (_scale_pseudo_inertia)
        self._body_area = {
            name: float(cell_area[body.cells].sum()) for name, body in model.bodies.items()
        }

        def pseudo_mass_form(names: list[str]) -> tuple[fem.Form, fem.Function, list] | None:
            if not names:
                return None
            c = fem.Function(cells)
            return fem.form(c * ufl.inner(u, v) * ufl.dx), c, names

        # bodies anchored by their supports need none: their increments converge at once;
        # every body gets it only in the retry of a plastic increment past a collapse load
        self._pseudo_mass: dict[bool, tuple[fem.Form, fem.Function, list] | None] = {
            False: pseudo_mass_form([name for name in model.bodies if name in floating]),
            True: pseudo_mass_form(list(model.bodies)) if self.plastic is not None else None,
        }
        """Pseudo-mass forms, their coefficient c and bodies: of the floating bodies (False),
        of every body (True)."""
        self._all_floating = len(floating) == len(model.bodies)
        # the rigid modes of a floating FE body are split off its solves (its stiffness
        # annihilates them), unless a user's term (Model.add_form) acts on them
        self._held_by_terms = {tag for tag, _ in model.stiffness_terms}
        """Tags of the bodies with a user's term, which may hold their rigid motion."""
        self._floating_fe = [
            body
            for body in model.bodies.values()
            if body.name in floating and body.kind == "fe" and body.tag not in self._held_by_terms
        ]
        self._rigid_basis = []
        self._mechanism_warned = False
        self._acting: npt.NDArray[np.float64] | None = None
        # on the reference geometry (a collapse distorts the mesh)
        self._crossed_mesh = self._crossed_diagonal_mesh() if self.plastic is not None else True

    @classmethod
    def restart(cls, path: str | os.PathLike[str], model: Model, **options: Any) -> StaticAnalysis:
        """Continue a static analysis from its checkpoint (:meth:`checkpoint`).

        The restarted run reproduces the uninterrupted one (to round-off: bit for bit on
        the same machine). The options default to those the checkpointed analysis had
        (search distance, tolerance, ...); ``output=`` must be given again (a new stem, or
        the old one to overwrite).

        Args:
            path: The checkpoint directory.
            model: The same model (refused if its mesh, bodies or dofs differ).
            **options: Options of :class:`StaticAnalysis`, e.g. ``verbose=False``.

        Returns:
            The analysis, in the checkpoint's state.
        """
        from .checkpoint import read_metadata

        stored = read_metadata(path)["options"]
        for name in ("search_distance", "tolerance", "max_iterations", "update_geometry"):
            if stored.get(name) is not None:
                options.setdefault(name, stored[name])
        for name in ("condensation", "plastic_lcp"):
            if stored.get(name) is not None:
                options.setdefault(name, stored[name])
        run = cls(model, **options)
        run._restore(path)
        return run

    def steps(
        self, load_factors: Sequence[float], *, limit_tolerance: float | None = 1e-3
    ) -> Iterator[IncrementResult]:
        """Run the increments to the given load factors, yielding each accepted result.

        When equilibrium is lost, the load step is halved between the last accepted
        load factor and the failed one until the bracket is narrower than
        ``limit_tolerance`` (relative); then :attr:`limit` is set, its message printed,
        and the run stops. No increment past the limit is accepted. The search is
        bounded: it also stops once the failed load factor falls below
        :data:`ZERO_BRACKET` of the first failed one (no equilibrium even at load factor
        ~0, e.g. under dead loads nothing holds), and after :data:`MAX_HALVINGS`
        halvings. If no increment was ever accepted, :attr:`limit` reports the failure of
        the first increment as such ("the first increment (load factor ...) has no static
        equilibrium ...") with what to check.

        With a ``limit_tolerance``, a plastic increment whose LCP without pseudo-inertia
        fails (a ray, or its pivot budget) is retried with pseudo-inertia on every body
        under the same pivot budget: far past a limit that retry is costly (the plastic
        zone spreads over the body in its first iterations). If it runs out too, the load
        factor is left undecided: it bounds the bracket from above, and is decided (the
        retry without a budget) only if the bracket closes on it; if it then has an
        equilibrium, it is accepted and the search goes on above it (so a hard increment
        below a limit may come in halved steps). The reported bracket is always an
        accepted increment and a decided failure.

        Args:
            load_factors: The load factors of the increments, in order.
            limit_tolerance: Relative width to which the limit load is bracketed, a number
                in (0, 1); None stops at the first failed increment.

        Returns:
            An iterator over the accepted increments' results.

        Raises:
            ValueError: For an invalid ``limit_tolerance`` (at once), or a NaN or
                infinite load factor.
            AnalysisError: If an LCP cannot be solved (the cause is named).
        """
        if limit_tolerance is not None:
            valid = isinstance(limit_tolerance, int | float | np.integer | np.floating)
            if isinstance(limit_tolerance, bool | np.bool_) or not (
                valid and math.isfinite(limit_tolerance) and 0.0 < limit_tolerance < 1.0
            ):
                raise ValueError(
                    "limit_tolerance must be None (stop at the first failed increment) or a "
                    "number in (0, 1), the relative width of the bracket of the limit load "
                    f"(e.g. 1e-3), got {limit_tolerance!r}"
                )
            limit_tolerance = float(limit_tolerance)
        return self._steps(load_factors, limit_tolerance)

    def _steps(
        self, load_factors: Sequence[float], limit_tolerance: float | None
    ) -> Iterator[IncrementResult]:
        """The increments of :meth:`steps`, with the bounded bisection of a limit."""
        for value in load_factors:
            load_factor = float(value)
            if not math.isfinite(load_factor):
                raise ValueError(f"load factor {value!r} is not finite")
            # with a bisection to follow, a failure is decided only where it is needed
            outcome = self._trial(load_factor, defer=limit_tolerance is not None)
            if isinstance(outcome, IncrementResult):
                yield outcome
                continue
            if (yield from self._search_limit(load_factor, outcome, limit_tolerance)):
                return

    def _trial(
        self, load_factor: float, *, defer: bool = False, every_body: bool = False
    ) -> IncrementResult | IncrementFailure:
        """One increment to ``load_factor`` in a transaction (see :meth:`_solve_increment`)."""
        outcome = self._transaction(
            functools.partial(self._solve_increment, load_factor, every_body, defer=defer)
        )
        if self.verbose and isinstance(outcome, IncrementFailure) and not outcome.decided:
            print(
                f"load factor {load_factor:.6g}: {outcome.cause}; decided only if the "
                "limit's bracket closes on it",
                flush=True,
            )
        return outcome

    def _search_limit(
        self, load_factor: float, outcome: IncrementFailure, limit_tolerance: float | None
    ) -> Generator[IncrementResult, None, bool]:
        """Bracket the limit below the failed ``load_factor`` (:meth:`steps`).

        Yields the increments accepted on the way. An undecided failure that the bracket
        closes on is decided (pseudo-inertia on every body); if it has an equilibrium after
        all, it is accepted and the search goes on above it.

        Returns:
            True if the limit was reported (:attr:`limit` set); False if the failed load
            factor turned out to have an equilibrium (the run goes on).
        """
        # the load factors without an accepted increment, decreasing: the last one bounds
        # the bracket
        failures: list[tuple[float, IncrementFailure]] = [(load_factor, outcome)]
        halvings, unresolved = 0, False
        while failures:
            failed, outcome = failures[-1]
            accepted = self.load_factor
            closed = (
                limit_tolerance is None
                or abs(failed - accepted) <= limit_tolerance * abs(failed)
                or abs(failed) <= ZERO_BRACKET * abs(load_factor)  # nothing holds at ~0
            )
            trial = 0.5 * (accepted + failed)
            if not closed and (halvings >= MAX_HALVINGS or trial in (accepted, failed)):
                closed = unresolved = True  # the bound of the search, or no float between
            if not closed:
                halvings += 1
                attempt = self._trial(trial, defer=True)
                if isinstance(attempt, IncrementResult):
                    yield attempt
                else:
                    failures.append((trial, attempt))
                continue
            if outcome.decided:
                break
            decision = self._trial(failed, every_body=True)  # the bracket closes on it
            if isinstance(decision, IncrementFailure):
                failures[-1] = (failed, decision)
                break
            yield decision  # an equilibrium after all: the search goes on above it
            failures.pop()
            unresolved = False
        if not failures:
            return False
        failed, outcome = failures[-1]
        self._report_limit(
            failed, outcome, first_failed=load_factor, halvings=halvings, unresolved=unresolved
        )
        return True

    def run(self, load_factors: Sequence[float]) -> list[IncrementResult]:
        """Run all increments and return the accepted results (see :meth:`steps`)."""
        return list(self.steps(load_factors))

    def _solve_increment(
        self,
        load_factor: float,
        every_body: bool = False,
        inertia: float = 1.0,
        *,
        defer: bool = False,
    ) -> IncrementResult | IncrementFailure:
        """Solve one increment.

        Args:
            load_factor: The increment's load factor.
            every_body: Give every body the pseudo-inertia, also those anchored by their
                supports (the retry of a plastic increment whose LCP has no solution).
            inertia: Factor on the pseudo-inertia c: RETRY_INERTIA in the retry of an
                increment whose LCP failed numerically (the converged answer does not
                depend on c, only the conditioning of the LCP and the convergence rate).
            defer: Budget the pivots of the retry with pseudo-inertia on every body too,
                and return an undecided :class:`IncrementFailure` when they run out (the
                limit search decides it later, if the bracket closes on it).

        Returns:
            Its result, or the evidence (:class:`IncrementFailure`) if no static
            equilibrium was found.
        """
        timings = dict.fromkeys(TIMING_KEYS, 0.0)
        start = time.perf_counter()
        # a plastic increment whose warm start fails is retried with pseudo-inertia on
        # every body (below): the cold path past a limit load can take tens of
        # thousands of pivots to end on the same verdict (collapse)
        self._cold_start = self.plastic is None or every_body or self._all_floating
        # ... and its pivots are budgeted: past a limit load its path is long; so is the
        # retry's, whose plastic zone spreads over the body (budgeted where it may stay
        # undecided: the limit search decides it only if the bracket closes on it)
        last_pivots = self.state.previous_pivots
        self._pivot_budget = None
        if (
            self.plastic is not None
            and last_pivots is not None
            and not self._all_floating
            and (defer or not every_body)
        ):
            self._pivot_budget = max(PLASTIC_PIVOT_MINIMUM, int(PLASTIC_PIVOT_BUDGET * last_pivots))
        budgeted = self._pivot_budget is not None
        assembly = self._assemble(load_factor)
        pairs, elements, external = assembly.pairs, assembly.elements, assembly.external
        K, internal = assembly.stiffness, assembly.internal
        K, internal = self._exact_rigid_modes(K, internal)
        self._rigid_basis = self._fe_rigid_modes()
        pseudo = self._pseudo_mass[every_body]
        if pseudo is not None:
            form, coefficient, names = pseudo
            self._scale_pseudo_inertia(pairs, coefficient, names)
            coefficient.x.array[:] *= inertia
            if self._blocks is not None and all(
                self.model.bodies[name].kind != "fe" for name in names
            ):  # closed form (rigid bodies and DDA blocks only)
                pseudo_mass = self._blocks.pseudo_mass(coefficient.x.array)
            else:
                pseudo_mass = self.generalized.reduce(
                    matrix_to_scipy(fem.assemble_matrix(form)).tocsr()
                )
        else:
            pseudo_mass = scipy.sparse.csr_matrix(K.shape)
        timings["search"] = assembly.search_seconds
        timings["assembly"] = time.perf_counter() - start - assembly.search_seconds

        A = K + pseudo_mass
        planes = self.plastic.candidates() if self.plastic is not None else np.zeros(0, int)
        system = self._condense(
            A, elements, planes, factor=self._rigid_mode_solver(K, pseudo_mass), pairs=pairs
        )
        self._add_timings(timings, system)

        free = self.free
        absolute_K = abs(K)
        increment = np.zeros(self.num_dofs)
        increment[self.fixed] = self._prescribed_increment(load_factor)
        # the increment less the rigid motions of the floating FE bodies, accumulated from
        # the solves' deformation parts (RigidModeSolver.solve_split): K and the strains
        # see it without the rounding errors of the rigid motion
        deformation = increment.copy()
        basis = self._warm_basis(pairs, system)
        history: list[float] = []
        pivots, lost, settled, cause = 0, False, 0, None
        bonded_now = self.state.bonded.lookup(pairs.key, True)
        lcp_error = 0.0
        scale = max(np.linalg.norm(external), np.linalg.norm(internal), 1e-300)
        where = f"increment {self.increment + 1} (load factor {load_factor:.6g})"
        delta = multipliers = np.zeros(0)
        last = None  # (correction, LCP basis, system) of the previous iteration
        self._acting = None  # the contact forces of the previous iteration (_solve_lcp)
        for _ in range(self.max_iterations):
            start = time.perf_counter()
            out_of_balance = external - internal - K @ self._deformation(deformation)
            previous = system
            try:
                solved = self._solve_coupled(
                    A, pairs, elements, system, out_of_balance[free], increment, basis, where
                )
                system, R, delta = solved.system, solved.forces, solved.flows
                multipliers, solution, spent = solved.multipliers, solved.lcp, solved.pivots
            except LCPFailure as failure:
                if (
                    failure.status is LCPStatus.NUMERICAL_FAILURE
                    and pseudo is not None
                    and inertia == 1.0
                ):
                    # the LCP of bodies held by contacts has W = G A^-1 G^T spanning
                    # their rigid modes, 1 / (c m), and the contacts' compliance; with
                    # nearly redundant pairs on a stiff FE block (1e6 times stiffer than
                    # its base: cond(M) ~ 1e12) Lemke can miss its accuracy: retried with
                    # c RETRY_INERTIA times larger, W spans less (a few more iterations)
                    if self.verbose:
                        print(
                            f"{where}: {str(failure).split(': ', 1)[-1]}; solving it again with a "
                            f"{RETRY_INERTIA:g} times larger pseudo-inertia",
                            flush=True,
                        )
                    return self._solve_increment(
                        load_factor, every_body, RETRY_INERTIA, defer=defer
                    )
                if self.plastic is None:
                    raise
                if not (every_body or self._all_floating):
                    # past a plastic collapse load the LCP of anchored bodies has no
                    # solution; with pseudo-inertia on every body it has one, and the lost
                    # equilibrium shows as plastic flow that does not stop
                    return self._solve_increment(load_factor, every_body=True, defer=defer)
                if budgeted and failure.status is LCPStatus.MAX_PIVOTS:
                    return IncrementFailure(  # the limit search decides it if needed
                        pairs,
                        np.zeros(0),
                        history,
                        0,
                        "the retry with pseudo-inertia ran out of its pivot budget",
                        decided=False,
                    )
                if failure.status is not LCPStatus.SECONDARY_RAY:
                    raise
                # perfect plasticity: a ray at growing load is the collapse mechanism; its
                # plastic part shows the flowing planes
                lost, cause = True, "Lemke ended on a secondary ray (a collapse mechanism)"
                if failure.ray is not None and failure.system is not None:
                    system = failure.system
                    delta, multipliers = np.zeros(0), failure.ray[system.contact_unknowns :]
                break
            if system is not previous:
                self._add_timings(timings, system)
            timings["lcp"] += time.perf_counter() - start
            start = time.perf_counter()
            pivots += spent
            if solution is not None:
                lcp_error = solution.error
                basis = solution.basis
            self._acting = R.copy() if len(R) else None
            # the forces on the bodies: the out-of-balance, the contact forces C_R R and the
            # plastic forces C_p Delta lambda; the correction is solved afresh for their sum
            # (small near equilibrium) rather than taken as A^{-1} r + (A^{-1} C_R) R, whose
            # two terms nearly cancel where c is small (a stiff block on a soft base:
            # relative errors of eps cond(A), 5e-5 of the load at E_block / E_base = 1e6)
            forces = out_of_balance.copy()
            if len(R):
                forces += elements.contact_force(R)
            if self.plastic is not None and multipliers.size:
                forces += self.generalized.reduce_vector(
                    self.plastic.internal_force(system.planes, multipliers)
                )
            correction, strained = system.solve_split(forces[free])
            increment[free] += correction
            deformation[free] += strained
            # the out-of-balance after the iteration, F - f_int - K dU + C_R R + C_p dlambda
            # on the free dofs: c M_1 times the correction, up to the round-off of the solve
            step = np.zeros(self.num_dofs)
            step[free] = strained
            residual = np.linalg.norm((forces - K @ self._deformation(step))[free])
            # force scale: loads, contact forces, and the forces of prescribed displacements
            scale = max(
                scale,
                float(np.linalg.norm(elements.contact_force(R))),
                float(np.linalg.norm(K @ self._deformation(deformation))),
            )
            history.append(residual / scale)
            # the round-off floor: the bound of the rounding errors of the out-of-balance
            floor = self._round_off_floor(
                absolute_K, self._deformation(deformation), external, internal, elements, R, scale
            )
            # joints debond once a pair slips or opens: cohesion and tension fall to residual
            newly = self._debond(pairs, elements, delta, bonded_now)
            timings["update"] += time.perf_counter() - start
            if newly:
                settled, last = 0, None  # strengths changed: the iteration restarts
                continue
            settled += 1
            # converged: below the tolerance, or at the round-off floor of the problem
            if history[-1] <= max(self.tolerance, floor):
                break
            active = None if solution is None else solution.basis.active
            if self._extrapolate(
                increment, correction, active, system, last, (deformation, strained)
            ):
                last = None  # the next correction starts a new pair of iterates
                continue
            # stagnation: with unchanged strengths, the out-of-balance no longer falls below
            # PLATEAU_RATIO times the best of the two iterations before (a slow but steady
            # geometric decrease is extrapolated above, or goes on to the tolerance)
            last = (correction, active, system)
            if settled >= 3 and history[-1] > PLATEAU_RATIO * min(history[-3:-1]):
                # at ROUND_OFF_FLOOR times the round-off floor: converged as far as the
                # arithmetic allows; above it, no static equilibrium (the same correction
                # again and again: the bodies move on without bound, or the contact
                # states keep changing)
                lost = history[-1] > ROUND_OFF_FLOOR * floor
                break
        else:
            lost = True
        if lost:
            flowing = 0
            if self.plastic is not None and multipliers.size:
                points = self.plastic.plane_cell[system.planes[multipliers > 0]]
                flowing = int(np.unique(self.plastic.cells[points]).size)
            return IncrementFailure(pairs, delta, history, flowing, cause)

        start = time.perf_counter()
        previous_load_factor = self.load_factor
        contacts, reaction, plastic = self._update_state(
            load_factor,
            replace(assembly, stiffness=K, internal=internal),
            increment,
            replace(solved, system=system, forces=R, flows=delta, multipliers=multipliers),
            bonded_now,
            equilibrium=True,
            deformation=self._deformation(deformation),
        )
        equilibrium_residual = float(np.linalg.norm(self._imbalance[free]) / scale)
        result = self._result(
            contacts,
            reaction,
            lcp_size=system.contact_unknowns + len(multipliers),
            pivots=pivots,
            lcp_error=lcp_error,
            iterations=len(history),
            out_of_balance=history[-1] if history else 0.0,
            timings=timings,
            plastic=plastic,
            condensation=system.condensation,
            equilibrium_residual=equilibrium_residual,
        )
        self._store_basis(pairs, system, basis)
        if self.plastic is not None:
            self.state.previous_pivots = max(pivots, self._basis_changes)
        timings["update"] += time.perf_counter() - start
        counts = contacts.states()
        plastic_line = (
            f"  plastic cells {int((plastic.per_cell(plastic.zone, 'max')[1] == 2).sum())}"
            if plastic is not None
            else ""
        )
        self._publish(
            result,
            f"increment {result.increment:4d}  load factor {load_factor:<10.6g} pairs "
            f"{len(pairs):4d} (stick {counts['stick']}, slip {counts['slip']}, open "
            f"{counts['open']}){plastic_line}  LCP {result.lcp_size} unknowns, {pivots} pivots, "
            f"error {lcp_error:.1e}  iterations {len(history)}  equilibrium "
            f"{equilibrium_residual:.1e}  {sum(timings.values()):.2f} s",
        )
        if plastic is not None:
            self._check_mechanism(previous_load_factor, load_factor, external, increment, plastic)
        return result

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
        """The LCP of an equilibrium iteration, with the previous iteration's R acting.

        Formed with the contact forces R_0 of the previous iteration as acting (see
        :meth:`IncrementalAnalysis._solve_lcp`): q and R = R_0 + K_R (H delta - e) then
        take through W^{-1} only the change of R, so the iteration corrects R's errors
        instead of recomputing R in full with the relative error eps cond(W) each time
        (the floor of a stiff FE block on a soft base: its W spans its rigid modes,
        1 / (c m), and the base's compliance).
        """
        if acting is None:
            acting = self._acting
        if acting is not None and len(acting) != elements.G.shape[0]:
            acting = None
        return super()._solve_lcp(
            system, elements, force_free, increment, basis, where, acting=acting
        )

    def _check_supported(self, pairs: ContactPairs) -> None:
        """Raise ValueError if a body is held by neither supports nor contacts.

        Such a body (a forgotten ``fix``, a block floating above the base, a cluster of
        blocks touching each other but no supported body) has no static equilibrium under
        its loads: the limit search would halve the load factor towards 0. See
        :meth:`IncrementalAnalysis._unheld_groups`.
        """
        groups = self._unheld_groups(pairs)
        if not groups:
            return
        lines = []
        for group in groups[:5]:
            names, held, free = group["names"], group["held"], group["free"]
            alone = len(names) == 1
            its, it = ("its", "it") if alone else ("their", "them")
            if held:
                motions = f"the {free}" if free else f"{3 - held} of {its} 3 rigid motions"
                why = (
                    f"{its} supports hold {held} of {its} 3 rigid motions and leave {motions} "
                    f"free, {its} loads act along {'it' if free else 'them'}"
                )
            else:
                why = f"no support holds {it}"
            if alone:
                lines.append(
                    f"body {names[0]!r} is not supported: fix one of its boundaries, or place "
                    f"it in contact with a supported body ({why}, and no other body is within "
                    f"the search distance {self.search_distance:.3g} of it)"
                )
            else:
                shown = ", ".join(repr(n) for n in names[:8])
                more = f" and {len(names) - 8} more" if len(names) > 8 else ""
                lines.append(
                    f"bodies {shown}{more} are not supported: they touch each other but no "
                    "supported body; fix a boundary of one of them, or place them in contact "
                    f"with a supported body ({why})"
                )
        if len(groups) > 5:
            lines.append(f"and {len(groups) - 5} more unsupported groups of bodies")
        raise ValueError(
            "; ".join(lines) + ". A static analysis has no equilibrium for a body its loads "
            "move as a rigid body (a DynamicAnalysis lets it move)"
        )
