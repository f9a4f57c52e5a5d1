"""Newmark dynamics, step by step through large motion (docs/method.md, section 5).

Each time step is one increment of the method: a fresh contact search in the
current configuration, the bodies' UFL operators, one LCP, and the update of
geometry, stress, velocity and acceleration. With the paper's Newmark
parameters (alpha, beta) = Newmark's (beta_N, gamma_N), abar = 1 / alpha:

    Delta a = abar Delta U / dt^2 - abar v_t / dt - (abar / 2) a_t
    Delta v = (beta / alpha) Delta U / dt - (beta / alpha) v_t + (1 - beta / (2 alpha)) a_t dt

and the equilibrium (16a) at t + dt has A = K + abar M / dt^2 and

    F = F_ext(t + dt) - f_int(sigma_t) - M a_t + M (abar v_t / dt + (abar / 2) a_t).

With Rayleigh damping C (``damping=``, :class:`RayleighDamping`), A gains
(beta abar / dt) C and F the damping force of the Newmark velocity.

Schemes (``newmark=``):

* ``"shi"``: (1/2, 1), Shi's DDA choice; dissipative (numerical damping of the
  elastic vibrations), exact for constant accelerations. A block landing on a base
  bounces.
* ``"average-acceleration"``: (1/4, 1/2), the trapezoidal rule; conserves energy, but
  position-level unilateral contact makes its contact forces chatter, and a block
  landing on a base bounces (it can even gain energy at the impact).
* ``"contact-stabilized"``: (1/4, 1/2) with the contact-stabilized predictor of
  Deuflhard, Krause & Ertel (2008): the predicted position u_t + dt v_t is first
  projected onto the admissible set in the mass norm (an extra, frictionless
  complementarity solve), the contact force at t is left out of the step, and
  v_{t+dt} = v_c + (2 / dt)(u_{t+dt} - u_pred). The start velocity is corrected by the
  projection, v_c = (u_pred - u_t) / dt (without it a landed block keeps its impact
  speed in the velocity), and a pair that closed within the step and whose normal
  velocity still approaches gets a perfectly plastic impact (a velocity projection in
  the mass norm onto non-approaching velocities). It conserves energy without contact,
  removes the chatter, and a block landing on a rigid base stops. Its contact force of
  the step is reported as the step's mean force (half the LCP's force, whose impulse
  over the step it is); its damping force is C Delta U / dt.

Energy bookkeeping per step (``ENERGY_KEYS``), by the trapezoidal rule (exact for
linear bodies): kinetic energy 1/2 v.Mv, strain energy, work of the external loads,
of the contact forces (the frictional part is the energy dissipated by friction) and
of the supports (the reactions, with their inertia and damping, on the prescribed
motion), plastic dissipation of Mohr-Coulomb bodies, viscous dissipation, impact
dissipation (the kinetic energy the contact-stabilized projections remove, and the
work of a rigid pair's normal force over its closing within a step), and the balance
error

    E_kin + E_strain + D_plastic + D_viscous + D_impact - E_kin,0
        - W_ext - W_contact - W_supports,

absolute (``balance_error_absolute``, J per unit thickness) and relative to a reference
that cannot vanish (``balance_error``): the largest of the work done so far (the sum of
each step's magnitudes), the energies, and m |g| L (total mass, gravity, model size).
With the contact-stabilized scheme the balance closes to round-off for linear elastic
bodies (its bookkeeping follows the scheme's own energy identity); the other schemes
carry their numerical damping (Shi) and the mismatch of the start-of-step acceleration
with the internal forces re-assembled on the moved geometry.

Time step control: a step is retried as two half steps, with a message, when
its LCP fails (secondary ray, pivot cap), when pairs penetrate beyond a
tolerance after the step, or when a body moves further than the contact
search distance in one step; after ``max_halvings`` halvings the analysis
stops with the cause.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.errors import AnalysisError
from dda_fenicsx.model import Model
from dda_fenicsx.results import TIMING_KEYS, FieldValues, IncrementResult, deferred_function
from dda_fenicsx.sparse_products import LinearCombination, matvec

from .damping import Damping, RayleighDamping
from .energy import ENERGY_KEYS, EnergyBookkeeping
from .impact import ContactStabilized
from .outcomes import StepFailure
from .pipeline import IncrementalAnalysis
from .state import AnalysisState

NEWMARK_SCHEMES: dict[str, tuple[float, float]] = {
    "shi": (0.5, 1.0),
    "average-acceleration": (0.25, 0.5),
    "contact-stabilized": (0.25, 0.5),
}
"""The paper's (alpha, beta) of the named Newmark schemes."""


"""The entries of a dynamic analysis' energy dictionary (J per unit thickness)."""


class DynamicAnalysis(EnergyBookkeeping, ContactStabilized, Damping, IncrementalAnalysis):
    """Newmark dynamics of a multi-body system, with a contact search every step.

    Args:
        model: The model (materials with density > 0, joints, loads and supports).
        dt: The time step (s).
        newmark: ``"shi"`` (default), ``"average-acceleration"``, ``"contact-stabilized"``, or
            the paper's (alpha, beta) = Newmark's (beta_N, gamma_N).
        load_factor: The load factor as a function of time, or a constant (default 1: the
            loads act fully from t = 0).
        search_distance: Pairs with a gap up to this distance enter a step; default the
            median boundary facet length.
        max_halvings: Largest number of successive halvings of a failing step.
        penetration_tolerance: Largest accepted penetration of a rigid pair after a step;
            default 1e-3 of the smallest boundary facet.
        initial: A state (:class:`~dda_fenicsx.AnalysisState`, e.g. ``static.state``) of an
            analysis of the same model, or that analysis, to start from at rest: its
            configuration, displacement, stress, plastic state, contact forces and pair
            states (e.g. a :class:`~dda_fenicsx.StaticAnalysis` that settled the bodies under
            their weight). Default: the model's reference configuration, unstressed.
        output: Optional output stem: ADIOS2 time series of displacement, velocity and stress
            (``<stem>.bp``, ``<stem>_stress.bp``) and a PVD of the pairs, written as the run
            goes (every ``output_every`` steps), readable after a kill.
        progress_every: Print a progress line every this many steps (if ``verbose``).
        verbose: Print progress and step-halving messages.
        condensation: ``"auto"`` (default), ``"paper"`` or ``"force"`` (see
            :class:`~dda_fenicsx.analysis.IncrementalAnalysis`).
        damping: Rayleigh damping (:class:`RayleighDamping`), model-wide or per body (a
            list with one entry per group of bodies); None (default) is undamped. Its
            dissipation is booked as ``energy["viscous_dissipation"]``.
        output_every: Write every this many steps to ``output`` (default 1: every step).
        plastic_lcp, petsc_options, petsc_options_prefix, keep_results: See
            :class:`~dda_fenicsx.analysis.IncrementalAnalysis`.

    Example::

        run = dda.DynamicAnalysis(model, dt=1e-3, newmark="contact-stabilized")
        for result in run.steps(1000):
            pass
        print(result.time, result.energy["balance_error"])
    """

    def __init__(
        self,
        model: Model,
        dt: float,
        *,
        newmark: str | tuple[float, float] = "shi",
        load_factor: float | Callable[[float], float] = 1.0,
        search_distance: float | None = None,
        max_halvings: int = 6,
        penetration_tolerance: float | None = None,
        initial: AnalysisState | IncrementalAnalysis | None = None,
        output: str | Path | None = None,
        progress_every: int = 100,
        verbose: bool = True,
        condensation: Literal["auto", "paper", "force"] = "auto",
        plastic_lcp: Literal["auto", "dense"] = "auto",
        damping: RayleighDamping | Sequence[RayleighDamping] | None = None,
        output_every: int = 1,
        petsc_options: dict[str, object] | None = None,
        petsc_options_prefix: str | None = None,
        keep_results: bool | int = True,
    ) -> None:
        from dda_fenicsx import _checks

        checked_dt = _checks.positive_real("the time step dt", dt, hint="seconds")
        assert checked_dt is not None  # allow_none=False: a float or ValueError
        dt = checked_dt
        max_halvings = _checks.count("max_halvings", max_halvings, 0)
        progress_every = _checks.count("progress_every", progress_every, 0, hint="0: never")
        penetration_tolerance = _checks.positive_real(
            "penetration_tolerance", penetration_tolerance, allow_none=True, hint="a length"
        )
        if isinstance(newmark, str):
            if newmark not in NEWMARK_SCHEMES:
                raise ValueError(
                    f"unknown Newmark scheme {newmark!r}; choose one of "
                    f"{sorted(NEWMARK_SCHEMES)} or give (alpha, beta)"
                )
            self.scheme = newmark
            alpha, beta = NEWMARK_SCHEMES[newmark]
        else:
            alpha, beta = (float(v) for v in newmark)
            self.scheme = f"newmark({alpha:g}, {beta:g})"
        if not (alpha > 0 and beta >= 0.5 and alpha >= beta / 4 - 1e-15):
            raise ValueError(
                f"Newmark (alpha, beta) = ({alpha}, {beta}) is not unconditionally stable: "
                "use beta >= 1/2 and alpha >= beta / 4, e.g. (1/2, 1) or (1/4, 1/2)"
            )
        massless = [
            name
            for name, body in model.bodies.items()
            if body.material is not None and body.material.density <= 0
        ]
        if massless:
            raise ValueError(
                f"bodies {massless} have no density: a dynamic analysis needs the mass of every "
                "body (give Elastic(..., density=...))"
            )
        super().__init__(
            model,
            search_distance=search_distance,
            output=output,
            verbose=verbose,
            condensation=condensation,
            plastic_lcp=plastic_lcp,
            initial=initial,
            petsc_options=petsc_options,
            petsc_options_prefix=petsc_options_prefix,
            keep_results=keep_results,
        )
        self.output_every = _checks.count("output_every", output_every, 1, hint="steps")
        self.alpha, self.beta = alpha, beta
        self.stabilized = newmark == "contact-stabilized"
        self.dt = float(dt)
        self.max_halvings = int(max_halvings)
        self.progress_every = int(progress_every)
        self._factor = load_factor if callable(load_factor) else (lambda t, c=load_factor: c)
        x = self.state.coordinates[:, :2]
        facet_lengths = np.linalg.norm(
            x[self.topology.facet_nodes[:, 0]] - x[self.topology.facet_nodes[:, 1]], axis=1
        )
        self.penetration_tolerance = (
            1e-3 * float(facet_lengths.min())
            if penetration_tolerance is None
            else float(penetration_tolerance)
        )
        state = self.state
        state.time = 0.0
        state.load_factor = float(self._factor(0.0))
        state.external_force = self._loads(state.load_factor, state.time)
        state.shear_force = PairTable.empty(float)
        state.energy = dict.fromkeys(ENERGY_KEYS, 0.0)
        self._clock: tuple[float, int] | None = None  # (start time, increment) of the rate
        self._damping = self._damped_dofs(damping)
        self._no_damping = None  # the empty C without damping (Damping._damping_matrix)
        self._step_matrix = LinearCombination()  # A = K + a M + b C, kept while unchanged
        # the balance error's reference: the work done so far (state.work_scale), m |g| L
        extent = float(np.ptp(x, axis=0).max())
        along_x = np.zeros(self.num_nodal_dofs)
        along_x[0::2] = 1.0  # a unit translation in x: its kinetic energy is m / 2
        if self.mass is None:  # refused above: every body has a density > 0
            raise ValueError("a dynamic analysis needs the mass of every body")
        total_mass = float(along_x @ (self.mass @ along_x))
        gravity = float(np.linalg.norm(model.gravity_vector))
        self._gravity_scale = total_mass * gravity * extent

    @classmethod
    def restart(
        cls, path: str | os.PathLike[str], model: Model, dt: float | None = None, **options: Any
    ) -> DynamicAnalysis:
        """Continue a dynamic analysis from its checkpoint (:meth:`checkpoint`).

        The restarted run reproduces the uninterrupted one (to round-off: bit for bit on
        the same machine): time, velocity, energies and the pairs' states go on. The time
        step, scheme and other stored options default to the checkpointed analysis'; the
        ``load_factor`` function, ``damping`` and ``output=`` must be given again.

        Args:
            path: The checkpoint directory.
            model: The same model (refused if its mesh, bodies or dofs differ).
            dt: The time step; default: the checkpointed analysis'.
            **options: Options of :class:`DynamicAnalysis`, e.g. ``verbose=False``.

        Returns:
            The analysis, in the checkpoint's state.
        """
        from .checkpoint import read_metadata

        stored = read_metadata(path)["options"]
        if "newmark" not in options:
            scheme = stored.get("scheme")
            options["newmark"] = (
                scheme if scheme in NEWMARK_SCHEMES else (stored["alpha"], stored["beta"])
            )
        for name in (
            "search_distance",
            "penetration_tolerance",
            "max_halvings",
            "condensation",
            "plastic_lcp",
        ):
            if stored.get(name) is not None:
                options.setdefault(name, stored[name])
        if options.get("initial") is not None:
            raise ValueError("a restart continues the checkpoint's state: give no initial=")
        run = cls(model, stored["dt"] if dt is None else dt, **options)
        run._restore(path)
        return run

    @property
    def time(self) -> float:
        """The time (s) of the last accepted step."""
        return self.state.time

    @property
    def velocity(self) -> npt.NDArray[np.float64]:
        """The generalized velocity after the last accepted step."""
        return self.state.velocity

    @property
    def acceleration(self) -> npt.NDArray[np.float64]:
        """The generalized acceleration after the last accepted step."""
        return self.state.acceleration

    @property
    def energy(self) -> dict[str, float]:
        """The energy totals after the last accepted step (:data:`ENERGY_KEYS`)."""
        return self.state.energy

    # -- driving ------------------------------------------------------------
    def steps(
        self, n_steps: int | None = None, *, duration: float | None = None
    ) -> Iterator[IncrementResult]:
        """Advance by ``n_steps`` steps of ``dt`` (or for ``duration`` seconds).

        Failing steps are retried as two half steps (see the module docstring); each
        accepted (sub)step is yielded. A ``duration`` is rounded to a whole number of
        steps (at least one).

        Raises:
            ValueError: At the call, for an invalid ``n_steps`` or ``duration``.
            AnalysisError: If a step still fails after ``max_halvings`` halvings.
        """
        from dda_fenicsx import _checks

        if (n_steps is None) == (duration is None):
            raise ValueError("give either n_steps or duration")
        if n_steps is not None:
            n_steps = _checks.count("n_steps", n_steps, 1, hint="the number of steps of dt")
        else:
            seconds = _checks.positive_real("duration", duration, hint="seconds")
            assert seconds is not None  # allow_none=False: a float or ValueError
            n_steps = max(1, round(seconds / self.dt))
        return self._steps(int(n_steps))

    def _steps(self, n_steps: int) -> Iterator[IncrementResult]:
        if self._clock is None:
            self._clock = (time.perf_counter(), self.state.increment)
        for _ in range(n_steps):
            yield from self._advance(self.dt, 0)

    def run(self, n_steps: int | None = None, *, duration: float | None = None):
        """Run the steps and return the accepted results (see :meth:`steps`)."""
        return list(self.steps(n_steps, duration=duration))

    def _advance(self, dt: float, depth: int) -> Iterator[IncrementResult]:
        outcome = self._transaction(lambda: self._try_step(dt))
        if isinstance(outcome, IncrementResult):
            yield outcome
            return
        if depth >= self.max_halvings:
            raise AnalysisError(
                f"step at t = {self.time:.6g} s: {outcome}; still failing after {depth} "
                f"halvings of the time step (dt = {dt:.3g} s). The results written so far "
                "stay readable"
            )
        if self.verbose:
            print(
                f"t = {self.time:.6g} s: {outcome}; halving the time step to {dt / 2:.3g} s "
                f"(retry {depth + 1} of {self.max_halvings})",
                flush=True,
            )
        yield from self._advance(dt / 2, depth + 1)
        yield from self._advance(dt / 2, depth + 1)

    # -- one step -------------------------------------------------------------
    def _try_step(self, dt: float) -> IncrementResult | StepFailure:
        """Solve one Newmark step; return its result, or why it must be retried."""
        timings = dict.fromkeys(TIMING_KEYS, 0.0)
        start = time.perf_counter()
        t_new = self.time + dt
        load_factor = float(self._factor(t_new))
        if not math.isfinite(load_factor):
            raise ValueError(f"the load factor at t = {t_new:.6g} s is not finite")
        start_external = self.state.external_force  # F_ext(t), kept by every step
        if start_external is None:  # set by __init__, and by every accepted step
            raise AnalysisError("the dynamic state has no external force at its start time")
        assembly = self._assemble(load_factor, t_new)
        pairs, elements, external = assembly.pairs, assembly.elements, assembly.external
        K, internal = assembly.stiffness, assembly.internal
        M = self._reduced_mass()  # T^T M T on this geometry
        C = self._damping_matrix(M, K)
        start_contact, start_inertia = self.contact_force.copy(), matvec(M, self.acceleration)
        abar = 1.0 / self.alpha
        free = self.free
        increment = np.zeros(self.num_dofs)
        increment[self.fixed] = self._prescribed_increment(load_factor)
        timings["search"] = assembly.search_seconds
        timings["assembly"] = time.perf_counter() - start - assembly.search_seconds
        where = f"step at t = {self.time:.6g} s (dt = {dt:.3g} s)"
        start_velocity = self.velocity
        impact = self._no_impact()
        try:
            if self.stabilized:
                # predictor: u_t + dt v_t projected onto the admissible set (mass norm); the
                # start velocity is corrected with it, v_c = (u_pred - u_t) / dt
                projection, predicted = self._predict(pairs, M, increment, dt, where, timings)
                start_velocity = predicted / dt
                impact = self._velocity_jump(M, self.velocity, start_velocity)
                # mean damping force C Delta U / dt
                A = self._step_matrix((1.0, K), (abar / dt**2, M), (2.0 / dt, C))
                contact_free_inertia = start_external - internal  # M a_t without R_t
                force = (
                    external
                    - internal
                    + (abar / dt**2) * (matvec(M, predicted))
                    + (abar / 2 - 1) * contact_free_inertia
                )
            else:
                A = self._step_matrix((1.0, K), (abar / dt**2, M), (self.beta * abar / dt, C))
                force = (
                    external
                    - internal
                    + (abar / dt) * (matvec(M, self.velocity))
                    + (abar / 2 - 1) * start_inertia
                )
                if C.nnz:  # damped bodies
                    force -= matvec(
                        C,
                        (1 - self.beta * abar) * self.velocity
                        + dt * (1 - self.beta * abar / 2) * self.acceleration,
                    )
            planes = self.plastic.candidates() if self.plastic is not None else np.zeros(0, int)
            system = self._condense(A, elements, planes, pairs=pairs)
            self._add_timings(timings, system)
            start = time.perf_counter()
            first = system
            solved = self._solve_coupled(
                A,
                pairs,
                elements,
                system,
                (force - matvec(A, increment))[free],
                increment,
                self._warm_basis(pairs, system),
                where,
            )
            system, correction, R, delta = (
                solved.system,
                solved.correction,
                solved.forces,
                solved.flows,
            )
            multipliers, solution, pivots = solved.multipliers, solved.lcp, solved.pivots
            if system is not first:
                self._add_timings(timings, system)
            timings["lcp"] += time.perf_counter() - start
        except AnalysisError as error:
            return StepFailure(str(error).split(": ", 1)[-1])
        increment[free] += correction

        # checks before the step is accepted
        motion = self.generalized.expand(increment).reshape(-1, 2)
        largest = math.sqrt(float(np.einsum("ij,ij->i", motion, motion).max()))
        if largest > self.search_distance:
            return StepFailure(
                f"a body moved {largest:.3g} in one step, further than the contact search "
                f"distance {self.search_distance:.3g}"
            )
        if len(pairs):
            gap = pairs.gap + (matvec(elements.G, increment))[0::2]
            rigid = pairs.normal_compliance == 0
            if rigid.any() and gap[rigid].min() < -self.penetration_tolerance:
                return StepFailure(
                    f"pairs penetrate by {-gap[rigid].min():.3g} after the step (tolerance "
                    f"{self.penetration_tolerance:.3g})"
                )

        # accept: velocity and acceleration (Newmark), energies, state
        start = time.perf_counter()
        if self.stabilized:
            velocity = start_velocity + (2.0 / dt) * (increment - predicted)
            acceleration = (velocity - start_velocity) / dt  # the step's mean acceleration
            reported_R = 0.5 * R  # the step's mean contact force (R_t is left out)
            try:  # plastic impact at the pairs that closed within the step
                landed_velocity, landing = self._stop_approach(
                    projection, pairs, elements, M, increment, velocity, dt, where
                )
            except AnalysisError as error:
                return StepFailure(str(error).split(": ", 1)[-1])
            impact = impact + landing
        else:
            acceleration = (
                abar * increment / dt**2
                - abar * self.velocity / dt
                - (abar / 2 - 1) * self.acceleration
            )
            velocity = self.velocity + dt * (
                (1 - self.beta) * self.acceleration + self.beta * acceleration
            )
            reported_R = R
        contact_force = elements.contact_force(reported_R) if len(R) else np.zeros(self.num_dofs)
        mean_contact_force = (
            contact_force if self.stabilized else 0.5 * (self.contact_force + contact_force)
        )
        bonded_now = self.state.bonded.lookup(pairs.key, True)
        self._debond(pairs, elements, delta, bonded_now)
        plastic_force = (
            self.generalized.reduce_vector(self.plastic.internal_force(system.planes, multipliers))
            if self.plastic is not None and system.planes.size
            else np.zeros(self.num_dofs)
        )
        self._bookkeeping(
            assembly,
            solved,
            increment,
            velocity,
            start_velocity,
            C,
            mean_contact_force,
            plastic_force,
            dt,
        )
        if self.stabilized:
            # the support reaction of the step's mean equilibrium (its work closes the balance)
            mean_reaction = (
                matvec(M, velocity - start_velocity) / dt
                + matvec(C, increment) / dt
                + internal
                + 0.5 * (matvec(K, increment) - plastic_force)
                - 0.5 * (start_external + external)
                - mean_contact_force
            )
            self.energy["support_work"] += float(mean_reaction[self.fixed] @ increment[self.fixed])
            velocity = landed_velocity
        self._book_impact(impact)
        self.energy["kinetic"] = float(0.5 * velocity @ (matvec(M, velocity)))
        contacts, reaction, plastic = self._update_state(
            load_factor,
            assembly,
            increment,
            solved if reported_R is solved.forces else replace(solved, forces=reported_R),
            bonded_now,
            contact_force=contact_force,  # C_R of reported_R, formed above
        )
        inertia = matvec(M, acceleration)
        if C.nnz:  # the damping force
            inertia += matvec(C, increment) / dt if self.stabilized else matvec(C, velocity)
        reaction[self.fixed] += inertia[self.fixed]
        if not self.stabilized:
            if self.state.reaction is not None:
                previous = self.state.reaction
            else:  # the reaction of the start state: f_int - F_ext - C_R R + M a + C v at t
                previous = (
                    internal
                    - start_external
                    - start_contact
                    + start_inertia
                    + matvec(C, self.velocity)
                )
            self.energy["support_work"] += float(
                0.5 * (reaction + previous)[self.fixed] @ increment[self.fixed]
            )
        self.state.reaction = reaction
        self._update_balance()
        self.state.time = t_new
        self.state.velocity = velocity
        self.state.acceleration = acceleration
        self.state.external_force = external
        velocity_values = FieldValues(
            self.displacement.function_space,
            np.array(self.generalized.expand(velocity)),  # a copy (T may be the identity)
            "velocity",
        )
        self._store_basis(pairs, system, solution.basis if solution is not None else None)
        timings["update"] += time.perf_counter() - start
        result = self._result(
            contacts,
            reaction,
            lcp_size=system.contact_unknowns + len(multipliers),
            pivots=pivots,
            lcp_error=solution.error if solution is not None else 0.0,
            iterations=1,
            out_of_balance=0.0,
            timings=timings,
            time=t_new,
            velocity=deferred_function(velocity_values),
            energy=dict(self.energy),
            plastic=plastic,
            condensation=system.condensation,
        )
        line = None
        step = self.state.increment
        if self.progress_every and step % self.progress_every == 0:
            counts = contacts.states()
            started, counted_from = self._clock if self._clock is not None else (0.0, 0)
            rate = (step - counted_from) / max(time.perf_counter() - started, 1e-12)
            line = (
                f"step {step:6d}  t = {t_new:<10.6g} s  dt = {dt:.3g} s  pairs "
                f"{len(pairs)} (stick {counts['stick']}, slip {counts['slip']}, open "
                f"{counts['open']})  energy balance error {self.energy['balance_error']:.2e} "
                f"({self.energy['balance_error_absolute']:.2e} J/m)  {rate:.1f} steps/s"
            )
        self._publish(result, line)
        return result

    # -- the contact-stabilized predictor and impacts -----------------------------------
