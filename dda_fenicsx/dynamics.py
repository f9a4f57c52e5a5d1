"""Newmark dynamics, step by step through large motion (METHOD.md section 5).

Each time step is one increment of the method: a fresh contact search in the
current configuration, the bodies' UFL operators, one LCP, and the update of
geometry, stress, velocity and acceleration. With the paper's Newmark
parameters (alpha, beta) = Newmark's (beta_N, gamma_N), abar = 1 / alpha:

    Delta a = abar Delta U / dt^2 - abar v_t / dt - (abar / 2) a_t
    Delta v = (beta / alpha) Delta U / dt - (beta / alpha) v_t + (1 - beta / (2 alpha)) a_t dt

and the equilibrium (16a) at t + dt has A = K + abar M / dt^2 and

    F = F_ext(t + dt) - f_int(sigma_t) - M a_t + M (abar v_t / dt + (abar / 2) a_t).

Schemes (``newmark=``):

* ``"shi"``: (1/2, 1), Shi's DDA choice; dissipative (numerical damping of the
  elastic vibrations), exact for constant accelerations.
* ``"average-acceleration"``: (1/4, 1/2), the trapezoidal rule; conserves energy, but
  position-level unilateral contact makes its contact forces chatter.
* ``"contact-stabilized"``: (1/4, 1/2) with the contact-stabilized predictor of
  Deuflhard, Krause & Ertel (2008): the predicted position u_t + dt v_t is first
  projected onto the admissible set in the mass norm (an extra, frictionless
  complementarity solve), the contact force at t is left out of the step, and
  v_{t+dt} = v_t + (2 / dt)(u_{t+dt} - u_pred). It conserves energy without contact
  and removes the chatter. Its contact force of the step is reported as the step's mean
  force (half the LCP's force, whose impulse over the step it is).

Energy bookkeeping per step, by the trapezoidal rule (exact for linear bodies):
kinetic energy 1/2 v.Mv, strain energy, work of the external loads and of
prescribed supports, work of the contact forces (the frictional part is the
energy dissipated by friction), plastic dissipation of Mohr-Coulomb bodies,
and the balance error

    E_kin + E_strain + D_plastic - (E_kin + E_strain)_0 - W_ext - W_contact - W_supports.

Time step control: a step is retried as two half steps, with a message, when
its LCP fails (secondary ray, pivot cap), when pairs penetrate beyond a
tolerance after the step, or when a body moves further than the contact
search distance in one step; after ``max_halvings`` halvings the analysis
stops with the cause.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from dda_fenicsx.analysis import AnalysisError, IncrementalAnalysis
from dda_fenicsx.contact import ContactPairs
from dda_fenicsx.model import Model
from dda_fenicsx.results import IncrementResult

NEWMARK_SCHEMES: dict[str, tuple[float, float]] = {
    "shi": (0.5, 1.0),
    "average-acceleration": (0.25, 0.5),
    "contact-stabilized": (0.25, 0.5),
}
"""The paper's (alpha, beta) of the named Newmark schemes."""


def frictionless(pairs: ContactPairs) -> ContactPairs:
    """The same pairs as pure non-penetration constraints (no friction, cohesion, stiffness).

    Used by the contact-stabilized predictor, a projection onto the admissible set.
    """
    zero = np.zeros(len(pairs))
    return dataclasses.replace(
        pairs,
        friction=zero,
        dilation=zero,
        cohesion=zero,
        tension=zero,
        residual_cohesion=zero,
        residual_tension=zero,
        normal_compliance=zero,
        shear_compliance=zero,
    )


def settle_on_incline(model: Model, slope: float, *, gravity: float = 9.81):
    """Model an incline in the slope's frame and settle the bodies on it, at rest.

    The bases stay as meshed (their top along x) and gravity is tilted by the slope angle,
    g = (g sin(slope), -g cos(slope)). The bodies first settle statically under the normal
    component alone, so a dynamic analysis started from the returned analysis
    (``initial=``) begins at rest in equilibrium normal to the slope.

    Args:
        model: The model, with materials, joints and supports defined.
        slope: Slope angle in degrees; the downslope direction is +x.
        gravity: Magnitude of the gravitational acceleration (m/s^2).

    Returns:
        The settled :class:`~dda_fenicsx.StaticAnalysis`; ``model`` now has the tilted gravity.
    """
    from dda_fenicsx.analysis import StaticAnalysis

    angle = math.radians(slope)
    model.gravity((0.0, -gravity * math.cos(angle)))
    settled = StaticAnalysis(model, verbose=False)
    settled.run([1.0])
    model.gravity((gravity * math.sin(angle), -gravity * math.cos(angle)))
    return settled


class DynamicAnalysis(IncrementalAnalysis):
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
        initial: An analysis of the same model whose state (displacement, stress, contact
            forces and pair states) this one starts from, at rest: e.g. a
            :class:`~dda_fenicsx.StaticAnalysis` that settled the bodies under their weight.
        output: Optional output stem (XDMF with displacement, velocity, stress; PVD of pairs).
        progress_every: Print a progress line every this many steps (if ``verbose``).
        verbose: Print progress and step-halving messages.
        condensation: ``"auto"`` (default), ``"paper"`` or ``"force"`` (see
            :class:`~dda_fenicsx.analysis.IncrementalAnalysis`).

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
        initial: IncrementalAnalysis | None = None,
        output: str | Path | None = None,
        progress_every: int = 100,
        verbose: bool = True,
        condensation: str = "auto",
    ) -> None:
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"the time step dt must be a finite number > 0, got {dt!r}")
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
        )
        if initial is not None:
            self._take_state(initial)
        self.alpha, self.beta = alpha, beta
        self.stabilized = newmark == "contact-stabilized"
        self.dt = float(dt)
        self.max_halvings = int(max_halvings)
        self.progress_every = int(progress_every)
        self._factor = load_factor if callable(load_factor) else (lambda t, c=load_factor: c)
        x = model.mesh.geometry.x[:, :2]
        facet_lengths = np.linalg.norm(
            x[self.topology.facet_nodes[:, 0]] - x[self.topology.facet_nodes[:, 1]], axis=1
        )
        self.penetration_tolerance = (
            1e-3 * float(facet_lengths.min())
            if penetration_tolerance is None
            else float(penetration_tolerance)
        )
        self.time = 0.0
        self.velocity = np.zeros(self.num_dofs)
        self.acceleration = np.zeros(self.num_dofs)
        self.load_factor = float(self._factor(0.0))
        self._external_previous = self._loads(self.load_factor)
        self._shear_previous: dict[tuple[int, int], float] = {}
        self.energy = dict.fromkeys(
            (
                "kinetic",
                "strain",
                "external_work",
                "contact_work",
                "friction_dissipation",
                "plastic_dissipation",
                "support_work",
                "balance_error",
            ),
            0.0,
        )
        self._steps_done = 0
        self._started = time.perf_counter()
        self._previous_reaction: np.ndarray | None = None  # generalized, of the last step
        self._step_mass = self.generalized.reduce(self.mass)

    def _take_state(self, initial: IncrementalAnalysis) -> None:
        """Start from another analysis' state (same model), at rest."""
        if initial.model is not self.model:
            raise ValueError("initial must be an analysis of the same model")
        self.displacement.x.array[:] = initial.displacement.x.array
        self._total = initial._total.copy()
        self.stress.x.array[:] = initial.stress.x.array
        self.contact_force = initial.contact_force.copy()
        self._bonded = dict(initial._bonded)
        self._accumulated_slip = dict(initial._accumulated_slip)
        self._basis = dict(initial._basis)
        # dead loads and mass as assembled on the reference configuration
        self._unit_loads = initial._unit_loads
        self.mass = initial.mass
        if self.plastic is not None:
            self.plastic.copy_state(initial.plastic)

    # -- driving ------------------------------------------------------------
    def steps(
        self, n_steps: int | None = None, *, duration: float | None = None
    ) -> Iterator[IncrementResult]:
        """Advance by ``n_steps`` steps of ``dt`` (or for ``duration`` seconds).

        Failing steps are retried as two half steps (see the module docstring); each
        accepted (sub)step is yielded.

        Raises:
            AnalysisError: If a step still fails after ``max_halvings`` halvings.
        """
        if (n_steps is None) == (duration is None):
            raise ValueError("give either n_steps or duration")
        if n_steps is None:
            n_steps = max(1, round(duration / self.dt))
        for _ in range(int(n_steps)):
            yield from self._advance(self.dt, 0)

    def run(self, n_steps: int | None = None, *, duration: float | None = None):
        """Run the steps and return the accepted results (see :meth:`steps`)."""
        return list(self.steps(n_steps, duration=duration))

    def _advance(self, dt: float, depth: int) -> Iterator[IncrementResult]:
        outcome = self._try_step(dt)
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
    def _try_step(self, dt: float) -> IncrementResult | str:
        """Solve one Newmark step; return its result, or why it must be retried."""
        timings = dict.fromkeys(("assembly", "factorization", "schur", "lcp", "update"), 0.0)
        start = time.perf_counter()
        t_new = self.time + dt
        load_factor = float(self._factor(t_new))
        if not math.isfinite(load_factor):
            raise ValueError(f"the load factor at t = {t_new:.6g} s is not finite")
        pairs, elements, K, external, internal = self._assemble(load_factor)
        M = self._step_mass = self.generalized.reduce(self.mass)  # T^T M T on this geometry
        start_contact, start_inertia = self.contact_force.copy(), M @ self.acceleration
        abar = 1.0 / self.alpha
        A = K + (abar / dt**2) * M
        free = self.free
        increment = np.zeros(self.num_dofs)
        increment[self.fixed] = self._prescribed_increment(load_factor)
        timings["assembly"] = time.perf_counter() - start
        where = f"step at t = {self.time:.6g} s (dt = {dt:.3g} s)"
        try:
            if self.stabilized:
                # predictor: u_t + dt v_t projected onto the admissible set (mass norm)
                predictor_elements = self._contact_elements(frictionless(pairs))
                projection = self._condense(
                    M / dt**2, predictor_elements, np.zeros(0, int), pairs=pairs
                )
                self._add_timings(timings, projection)
                start = time.perf_counter()
                guess = dt * self.velocity
                correction, *_ = self._solve_lcp(
                    projection,
                    predictor_elements,
                    (M @ (guess - increment))[free] / dt**2,
                    increment,
                    None,
                    where + ", contact-stabilized predictor",
                )
                predicted = increment.copy()
                predicted[free] += correction
                timings["lcp"] += time.perf_counter() - start
                contact_free_inertia = self._external_previous - internal  # M a_t without R_t
                force = (
                    external
                    - internal
                    + (abar / dt**2) * (M @ predicted)
                    + (abar / 2 - 1) * contact_free_inertia
                )
            else:
                force = (
                    external
                    - internal
                    + (abar / dt) * (M @ self.velocity)
                    + (abar / 2 - 1) * (M @ self.acceleration)
                )
            planes = self.plastic.candidates() if self.plastic is not None else np.zeros(0, int)
            system = self._condense(A, elements, planes, pairs=pairs)
            self._add_timings(timings, system)
            start = time.perf_counter()
            first = system
            system, correction, R, delta, multipliers, solution, pivots = self._solve_coupled(
                A,
                pairs,
                elements,
                system,
                (force - A @ increment)[free],
                increment,
                self._warm_basis(pairs, system),
                where,
            )
            if system is not first:
                self._add_timings(timings, system)
            timings["lcp"] += time.perf_counter() - start
        except AnalysisError as error:
            return str(error).split(": ", 1)[-1]
        increment[free] += correction

        # checks before the step is accepted
        motion = self.generalized.expand(increment).reshape(-1, 2)
        largest = float(np.linalg.norm(motion, axis=1).max())
        if largest > self.search_distance:
            return (
                f"a body moved {largest:.3g} in one step, further than the contact search "
                f"distance {self.search_distance:.3g}"
            )
        if len(pairs):
            gap = pairs.gap + (elements.G @ increment)[0::2]
            rigid = pairs.normal_compliance == 0
            if rigid.any() and gap[rigid].min() < -self.penetration_tolerance:
                return (
                    f"pairs penetrate by {-gap[rigid].min():.3g} after the step (tolerance "
                    f"{self.penetration_tolerance:.3g})"
                )

        # accept: velocity and acceleration (Newmark), energies, state
        start = time.perf_counter()
        if self.stabilized:
            velocity = self.velocity + (2.0 / dt) * (increment - predicted)
            acceleration = (velocity - self.velocity) / dt  # the step's mean acceleration
            reported_R = 0.5 * R  # the step's mean contact force (R_t is left out)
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
        contact_force = elements.C_R @ reported_R if len(R) else np.zeros(self.num_dofs)
        mean_contact_force = (
            contact_force if self.stabilized else 0.5 * (self.contact_force + contact_force)
        )
        bonded_now = np.array(
            [self._bonded.get(tuple(k), True) for k in pairs.key.tolist()], dtype=bool
        )
        self._debond(pairs, elements, delta, bonded_now)
        self._bookkeeping(
            increment,
            velocity,
            K,
            internal,
            external,
            mean_contact_force,
            pairs,
            elements,
            R,
            system.planes,
            multipliers,
        )
        contacts, reaction, plastic = self._update_state(
            load_factor,
            pairs,
            elements,
            increment,
            reported_R,
            delta,
            K,
            internal,
            external,
            bonded_now,
            system.planes,
            multipliers,
        )
        inertia = M @ acceleration
        reaction[self.fixed] += inertia[self.fixed]
        if self._previous_reaction is not None:
            previous = self._previous_reaction
        else:  # the reaction of the start state: f_int - F_ext - C_R R + M a at time t
            previous = internal - self._external_previous - start_contact + start_inertia
        self.energy["support_work"] += float(
            0.5 * (reaction + previous)[self.fixed] @ increment[self.fixed]
        )
        self._previous_reaction = reaction
        self._update_balance()
        self.time = t_new
        self.velocity = velocity
        self.acceleration = acceleration
        self._external_previous = external
        velocity_function = self.displacement.copy()
        velocity_function.x.array[:] = self.generalized.expand(velocity)
        velocity_function.name = "velocity"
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
            velocity=velocity_function,
            energy=dict(self.energy),
            plastic=plastic,
            condensation=system.condensation,
        )
        self._steps_done += 1
        line = None
        if self.progress_every and self._steps_done % self.progress_every == 0:
            counts = contacts.states()
            rate = self._steps_done / max(time.perf_counter() - self._started, 1e-12)
            line = (
                f"step {self._steps_done:6d}  t = {t_new:<10.6g} s  dt = {dt:.3g} s  pairs "
                f"{len(pairs)} (stick {counts['stick']}, slip {counts['slip']}, open "
                f"{counts['open']})  energy balance error {self.energy['balance_error']:.2e}  "
                f"{rate:.1f} steps/s"
            )
        self._publish(result, line)
        return result

    def _bookkeeping(
        self,
        increment,
        velocity,
        K,
        internal,
        external,
        mean_contact_force,
        pairs,
        elements,
        R,
        planes,
        multipliers,
    ) -> None:
        """Trapezoidal energy increments of the step (exact for linear elastic bodies).

        The internal work of the step is (f_int(sigma_t) + f_int(sigma_t+dt)) / 2 . Delta U
        with f_int(sigma_t+dt) = f_int(sigma_t) + K Delta U - C_p Delta lambda. Its part
        sum_e |e| sigma_e(t + dt) . Delta eps^p_e is the plastic dissipation; the rest is
        the change of strain energy.
        """
        energy = self.energy
        energy["kinetic"] = float(0.5 * velocity @ (self._step_mass @ velocity))
        work = internal @ increment + 0.5 * increment @ (K @ increment)
        if self.plastic is not None and planes.size:
            plastic_force = self.plastic.internal_force(planes, multipliers)
            work -= 0.5 * increment @ self.generalized.reduce_vector(plastic_force)
            stress = self.plastic.stress_after(
                self.generalized.expand(increment), planes, multipliers
            )
            plastic_strain = self.plastic.plastic_strain_increment(planes, multipliers)
            dissipation = float(np.einsum("e,ej,ej->", self.plastic.area, stress, plastic_strain))
            energy["plastic_dissipation"] += dissipation
            work -= dissipation
        energy["strain"] += float(work)
        energy["external_work"] += float(0.5 * (self._external_previous + external) @ increment)
        energy["contact_work"] += float(mean_contact_force @ increment)
        if len(pairs):
            slip = (elements.G @ increment)[1::2]
            shear = R[1::2] * (0.5 if self.stabilized else 1.0)
            previous = np.array(
                [self._shear_previous.get(tuple(k), 0.0) for k in pairs.key.tolist()]
            )
            mean = shear if self.stabilized else 0.5 * (previous + shear)
            # friction on the segment body acts along t; its work on the relative slip is
            # -tau slip (C_R = G^T J): dissipation is tau slip
            energy["friction_dissipation"] += float(mean @ slip)
            self._shear_previous = {
                tuple(k): float(s) for k, s in zip(pairs.key.tolist(), shear, strict=True)
            }

    def _update_balance(self) -> None:
        energy = self.energy
        stored = energy["kinetic"] + energy["strain"] + energy["plastic_dissipation"]
        supplied = energy["external_work"] + energy["contact_work"] + energy["support_work"]
        scale = max(abs(stored), abs(energy["external_work"]), 1e-300)
        energy["balance_error"] = (stored - supplied) / scale
