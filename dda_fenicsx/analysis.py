"""Analysis drivers: static analysis over load increments (METHOD.md section 5).

Each increment (paper, steps 1-5):

1. searches the contact pairs once (:func:`dda_fenicsx.contact.search_pairs`);
2. assembles the bodies' UFL operators and the contact force elements;
3. condenses equilibrium, contact flow and interface strength into one LCP
   (:mod:`dda_fenicsx.condensation`, eq. 17-18);
4. solves it with :func:`dda_fenicsx.lcp.lemke`, warm-started from the
   previous increment's basis;
5. updates stress, geometry, contact forces and pair states.

Static equilibrium with bodies held only by their contacts (a singular K)
follows METHOD.md section 5: the increment is solved with
A = K + c M_1 (M_1 the unit-density mass, c = 1e-4 E / area per body, a
pseudo-inertia that makes floating bodies solvable) and the step is
repeated on the out-of-balance force, with the same pairs and the same
factorized LCP matrix (only q changes), until the out-of-balance force is
below ``tolerance``. The converged answer does not depend on c: it is the
static equilibrium, not a penalty. When no static equilibrium exists (an
interface slides or opens without bound under load control), the
out-of-balance force stops decreasing: the analysis reports "equilibrium
lost at load factor ..." and accepts no increment past it.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem

from dda_fenicsx._compat import matrix_to_scipy
from dda_fenicsx.condensation import condense
from dda_fenicsx.contact import (
    BoundaryTopology,
    ContactPairs,
    PairState,
    contact_force_elements,
    search_pairs,
)
from dda_fenicsx.elements import gravity_form, mass_form, stiffness_form, strain
from dda_fenicsx.lcp import LCPBasis, LCPStatus, lemke
from dda_fenicsx.model import Model
from dda_fenicsx.results import ContactResults, IncrementResult, ResultsWriter

PSEUDO_INERTIA = 1e-4
"""c = PSEUDO_INERTIA * E / area of each body (see the module docstring)."""


class AnalysisError(RuntimeError):
    """An increment could not be solved; the message names the cause."""


@dataclass(frozen=True)
class LimitReached:
    """No static equilibrium exists at a load factor.

    Attributes:
        load_factor: The load factor that could not be carried.
        last_accepted: The last load factor in equilibrium (None if none was).
        message: "equilibrium lost at load factor ...: interface ... slides".
        interfaces: (body name, body name, "slides" | "opens") of the failing interfaces.
    """

    load_factor: float
    last_accepted: float | None
    message: str
    interfaces: tuple[tuple[str, str, str], ...]


class IncrementalAnalysis:
    """What static and dynamic analyses share: set-up, one LCP per increment, updates.

    Not used directly: see :class:`StaticAnalysis` and
    :class:`dda_fenicsx.dynamics.DynamicAnalysis`.

    Args:
        model: The model (materials, joints, loads and supports defined).
        search_distance: Pairs with a gap up to this distance enter an increment; default:
            the median boundary facet length.
        output: Optional output stem, e.g. ``"results/pull"``: writes ``pull.xdmf``
            (displacement, stress) and ``pull_contacts.pvd`` as the run goes.
        verbose: Print progress lines.
    """

    def __init__(
        self,
        model: Model,
        *,
        search_distance: float | None = None,
        output: str | Path | None = None,
        verbose: bool = True,
    ) -> None:
        model.check()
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
        self.state_tolerance = 1e-9 * float(np.ptp(x, axis=0).max())
        self.V = model.function_space
        self.num_dofs = 2 * self.V.dofmap.index_map.size_local
        self._build_forms()
        self._build_supports()
        self.displacement = fem.Function(self.V, name="displacement")
        self.load_factor = 0.0
        self.increment = 0
        self.results: list[IncrementResult] = []
        self._basis: dict[tuple[int, int], np.ndarray] = {}
        self._bonded: dict[tuple[int, int], bool] = {}
        self._accumulated_slip: dict[tuple[int, int], float] = {}
        self.contact_force = np.zeros(self.num_dofs)
        """Generalized nodal forces C_R R of the contacts at the last accepted increment."""
        self._writer = ResultsWriter(output, model.mesh) if output is not None else None
        self._check_initial_contacts()

    # -- set-up -------------------------------------------------------------
    def _build_forms(self) -> None:
        model, V = self.model, self.V
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        degree = model.degree
        self.stress_space = fem.functionspace(model.mesh, ("DG", degree - 1, (2, 2)))
        self.stress = fem.Function(self.stress_space, name="stress")
        stiffness = 0
        pseudo_mass = 0
        gravity_loads = 0
        direction = fem.Constant(model.mesh, np.zeros(2))
        for body in model.bodies.values():
            dx = model.measure(body.tag)
            material = body.material
            area = fem.assemble_scalar(fem.form(1.0 * dx))
            stiffness += stiffness_form(u, v, material, dx)
            pseudo_mass += (PSEUDO_INERTIA * material.E / area) * ufl.inner(u, v) * dx
            if material.density > 0.0:
                gravity_loads += gravity_form(v, material, direction, dx)
        # Loads are dead loads: their nodal forces are assembled once, on the reference
        # configuration, for unit components (so mass and applied forces are conserved
        # while the geometry is updated).
        ds = ufl.Measure("ds", domain=model.mesh, subdomain_data=model.facet_tags)
        unit_loads = [("gravity", None, gravity_loads)] + [
            ("traction", traction, ufl.inner(direction, v) * ds(traction.boundary))
            for traction in model.tractions
        ]
        self._unit_loads = []
        for kind, traction, form in unit_loads:
            if not isinstance(form, ufl.Form) or form.empty():
                continue  # e.g. no body has a density
            compiled = fem.form(form)
            vectors = []
            for component in (0, 1):
                direction.value[:] = np.eye(2)[component]
                vectors.append(fem.assemble_vector(compiled).array.copy())
            self._unit_loads.append((kind, traction, vectors))
        self._stiffness = fem.form(stiffness)
        self._pseudo_mass = fem.form(pseudo_mass)
        mass = sum(
            (
                mass_form(u, v, body.material, model.measure(body.tag))
                for body in model.bodies.values()
                if body.material.density > 0.0
            ),
            start=0,
        )
        # the consistent mass, on the reference configuration (mass is conserved)
        self.mass = (
            matrix_to_scipy(fem.assemble_matrix(fem.form(mass))).tocsr().copy()
            if isinstance(mass, ufl.Form)
            else None
        )
        self._internal = fem.form(ufl.inner(self.stress, strain(v)) * model.measure())
        # stress increment expressions per body
        self._increment_function = fem.Function(V)
        points = self.stress_space.element.interpolation_points
        self._stress_expressions = [
            (
                body.cells,
                fem.Expression(body.material.stress(strain(self._increment_function)), points),
            )
            for body in model.bodies.values()
        ]
        self._stress_increment = fem.Function(self.stress_space)

    def _build_supports(self) -> None:
        model = self.model
        fixed, values, scaled = [], [], []
        for condition in model.displacements:
            facets = model.facet_tags.find(condition.boundary)
            for component, value in enumerate(condition.value):
                if value is None:
                    continue
                dofs = fem.locate_dofs_topological(self.V.sub(component), 1, facets)
                fixed.append(dofs)
                values.append(np.full(len(dofs), value))
                scaled.append(np.full(len(dofs), condition.scaled))
        if fixed:
            fixed_dofs = np.concatenate(fixed).astype(np.int64)
            order = np.argsort(fixed_dofs, kind="stable")
            fixed_dofs, unique = np.unique(fixed_dofs[order], return_index=True)
            self.prescribed_value = np.concatenate(values)[order][unique]
            self.prescribed_scaled = np.concatenate(scaled)[order][unique]
        else:
            fixed_dofs = np.zeros(0, dtype=np.int64)
            self.prescribed_value = np.zeros(0)
            self.prescribed_scaled = np.zeros(0, dtype=bool)
        self.fixed = fixed_dofs
        mask = np.ones(self.num_dofs, dtype=bool)
        mask[fixed_dofs] = False
        self.free = np.flatnonzero(mask)

    def _check_initial_contacts(self) -> None:
        """Search the pairs of the start configuration once.

        Raises ValueError if bodies overlap (from the search), and warns about joints
        between parts whose boundaries are not near each other.
        """
        pairs = search_pairs(self.model, self.topology, self.search_distance)
        touching = {
            tuple(sorted((int(a), int(b))))
            for a, b in zip(pairs.point_body, pairs.segment_body, strict=True)
        }
        for first, second, _ in self.model.joints:
            body_of = []
            for kind, tag in (first, second):
                if kind == "body":
                    body_of.append(tag)
                else:
                    owners = self.topology.facet_body[self.topology.facet_tag == tag]
                    body_of.append(int(owners[0]) if len(owners) else -1)
            if tuple(sorted(body_of)) not in touching:
                warnings.warn(
                    f"the joint between {self._side_name(first)!r} and "
                    f"{self._side_name(second)!r} joins parts that are not within the search "
                    f"distance {self.search_distance:.3g} of each other: it has no contact "
                    "pairs now (it will act if they come near)",
                    stacklevel=3,
                )

    def _side_name(self, side: tuple[str, int]) -> str:
        kind, tag = side
        if kind == "body":
            return self.model.body_name(tag)
        names = [n for n, t in (self.model.boundary_names or {}).items() if t == tag]
        return names[0] if names else str(tag)

    # -- the increment --------------------------------------------------------
    def _loads(self, load_factor: float) -> np.ndarray:
        """External nodal forces at ``load_factor`` (gravity and tractions)."""
        model = self.model
        total = np.zeros(self.num_dofs)
        for kind, traction, (unit_x, unit_y) in self._unit_loads:
            if kind == "gravity":
                factor = load_factor if model.gravity_scaled else 1.0
                value = np.array(model.gravity_vector) * factor
            else:
                value = np.array(traction.value) * (load_factor if traction.scaled else 1.0)
            total += value[0] * unit_x + value[1] * unit_y
        return total

    def _prescribed_increment(self, load_factor: float) -> np.ndarray:
        current = self.displacement.x.array[self.fixed]
        target = np.where(
            self.prescribed_scaled, load_factor * self.prescribed_value, self.prescribed_value
        )
        return target - current

    def _warm_basis(self, pairs: ContactPairs) -> LCPBasis | None:
        if not self._basis:
            return None
        active = np.zeros((len(pairs), 3), dtype=bool)
        for k, key in enumerate(map(tuple, pairs.key.tolist())):
            previous = self._basis.get(key)
            if previous is not None:
                active[k] = previous
        return LCPBasis(active.ravel())

    def _store_basis(self, pairs: ContactPairs, basis: LCPBasis | None) -> None:
        """Keep the LCP basis per pair key, to warm-start the next increment."""
        self._basis = (
            {
                tuple(key): basis.active.reshape(-1, 3)[k].copy()
                for k, key in enumerate(pairs.key.tolist())
            }
            if basis is not None and len(pairs)
            else {}
        )

    def _assemble(self, load_factor: float):
        """Search the pairs and assemble the increment's operators (paper steps 1-2).

        Returns:
            (pairs, contact force elements, K, external force, internal force f_int(sigma_t)).
        """
        pairs = search_pairs(self.model, self.topology, self.search_distance, bonded=self._bonded)
        elements = contact_force_elements(pairs, self.num_dofs)
        K = matrix_to_scipy(fem.assemble_matrix(self._stiffness)).tocsr()
        external = self._loads(load_factor)
        internal = fem.assemble_vector(self._internal).array.copy()
        if not (np.all(np.isfinite(external)) and np.all(np.isfinite(internal))):
            raise ValueError("the loads contain NaN or inf: check gravity, tractions and density")
        return pairs, elements, K, external, internal

    def _solve_lcp(self, system, elements, force_free, increment, basis, where: str):
        """Solve the increment's LCP (eq. 18) for a right-hand side, and recover (eq. 17).

        Args:
            system: The condensed system.
            elements: Its contact force elements.
            force_free: F of eq. (16a) on the free dofs, less A times ``increment``.
            increment: The displacement increment so far (prescribed part, earlier iterates).
            basis: Warm-start basis or None.
            where: Description of the increment for error messages.

        Returns:
            (displacement correction on the free dofs, R, delta, Lemke result or None).

        Raises:
            AnalysisError: If Lemke ends without a solution (the cause is named).
        """
        displacement_load = system.solve(force_free)
        free_gap = elements.gap + system.G @ increment + system.G_free @ displacement_load
        q = system.lcp_vector(free_gap)
        if not len(q):
            return displacement_load, np.zeros(0), np.zeros(0), None
        solution = lemke(system.M, q, basis=basis)
        if solution.status is not LCPStatus.SOLVED:
            raise AnalysisError(
                f"{where}: the LCP of {len(q)} unknowns was not solved: {solution.message}"
            )
        R = system.contact_forces(solution.z, free_gap)
        return system.displacement(displacement_load, R), R, solution.z, solution

    def _publish(self, result: IncrementResult, line: str | None) -> None:
        """Write the result, keep it, and print its progress line."""
        if self._writer is not None:
            self._writer.write(result)
        self.results.append(result)
        if self.verbose and line:
            print(line, flush=True)

    def _debond(self, pairs, elements, delta, bonded_now) -> bool:
        """Pairs that slipped or opened lose their cohesion and tensile strength.

        Updates ``bonded_now`` and the strengths K^fc in place.

        Returns:
            True if some pair debonded now.
        """
        if not len(pairs):
            return False
        failed = (delta.reshape(-1, 3) > self.state_tolerance).any(axis=1)
        newly = failed & bonded_now
        if newly.any():
            bonded_now &= ~failed
            elements.K_fc.reshape(-1, 3)[newly] = np.column_stack(
                [pairs.residual_cohesion, pairs.residual_cohesion, pairs.residual_tension]
            )[newly]
        return bool(newly.any())

    def _result(self, contacts, reaction, **fields) -> IncrementResult:
        """The accepted increment's result, with copies of the current fields."""
        displacement = self.displacement.copy()
        displacement.name = "displacement"
        stress = self.stress.copy()
        stress.name = "stress"
        return IncrementResult(
            increment=self.increment,
            load_factor=self.load_factor,
            displacement=displacement,
            stress=stress,
            contacts=contacts,
            reaction=reaction,
            coordinates=self.model.mesh.geometry.x.copy(),
            **fields,
        )

    def _update_state(
        self, load_factor, pairs, elements, increment, R, delta, K, internal, external, bonded_now
    ) -> tuple[ContactResults, np.ndarray]:
        """Accept the increment: update stress, geometry and pair states (paper step 5).

        Returns:
            The contact results and the nodal reactions at the prescribed dofs.
        """
        self.increment += 1
        self.load_factor = load_factor
        reaction = np.zeros(self.num_dofs)
        nodal = internal + K @ increment - external - elements.C_R @ R
        reaction[self.fixed] = nodal[self.fixed]
        # stress: sigma_{t+dt} = sigma_t + D eps(Delta U) on the configuration at t
        self._increment_function.x.array[:] = increment
        for cells, expression in self._stress_expressions:
            self._stress_increment.interpolate(expression, cells0=cells)
        self.stress.x.array[:] += self._stress_increment.x.array
        # geometry update (vertex dofs) and total displacement
        x = self.model.mesh.geometry.x
        nodes = np.flatnonzero(self.topology.dof_of_node >= 0)
        blocks = self.topology.dof_of_node[nodes]
        x[nodes, 0] += increment[2 * blocks]
        x[nodes, 1] += increment[2 * blocks + 1]
        self.displacement.x.array[:] += increment
        self.contact_force = elements.C_R @ R if len(R) else np.zeros(self.num_dofs)
        contacts = self._contact_results(pairs, elements, increment, R, delta)
        for k, key in enumerate(map(tuple, pairs.key.tolist())):
            self._bonded[key] = bool(bonded_now[k])
        return contacts, reaction

    def _contact_results(self, pairs, elements, increment, R, delta) -> ContactResults:
        relative = (elements.G @ increment).reshape(-1, 2) if len(pairs) else np.zeros((0, 2))
        p, tau = R.reshape(-1, 2).T if len(pairs) else (np.zeros(0), np.zeros(0))
        flows = delta.reshape(-1, 3) if len(pairs) else np.zeros((0, 3))
        state = np.full(len(pairs), PairState.STICK, dtype=np.int8)
        state[(flows[:, 0] > self.state_tolerance) | (flows[:, 1] > self.state_tolerance)] = (
            PairState.SLIP
        )
        state[flows[:, 2] > self.state_tolerance] = PairState.OPEN
        accumulated = np.zeros(len(pairs))
        for k, key in enumerate(map(tuple, pairs.key.tolist())):
            total = self._accumulated_slip.get(key, 0.0) + relative[k, 1]
            self._accumulated_slip[key] = total
            accumulated[k] = total
        with np.errstate(divide="ignore", invalid="ignore"):
            length = np.where(pairs.tributary > 0, pairs.tributary, np.nan)
            normal_stress, shear_stress = p / length, tau / length
        return ContactResults(
            position=pairs.position + self._point_motion(pairs, increment),
            normal=pairs.normal,
            normal_force=p,
            shear_force=tau,
            normal_stress=normal_stress,
            shear_stress=shear_stress,
            state=state,
            slip=relative[:, 1],
            accumulated_slip=accumulated,
            opening=pairs.gap + relative[:, 0],
            tributary=pairs.tributary,
            point_body=pairs.point_body,
            segment_body=pairs.segment_body,
        )

    @staticmethod
    def _point_motion(pairs: ContactPairs, increment: np.ndarray) -> np.ndarray:
        blocks = pairs.point_dof
        return np.column_stack([increment[2 * blocks], increment[2 * blocks + 1]])


class StaticAnalysis(IncrementalAnalysis):
    """Static analysis of a multi-body system over load increments.

    Args:
        model: The model (materials, joints, loads and supports defined).
        search_distance: Pairs with a gap up to this distance enter an increment; default:
            the median boundary facet length.
        tolerance: Relative out-of-balance force at which an increment is in equilibrium.
        max_iterations: Equilibrium iterations per increment before giving up.
        output: Optional output stem, e.g. ``"results/pull"``: writes ``pull.xdmf``
            (displacement, stress) and ``pull_contacts.pvd`` as the run goes.
        verbose: Print one progress line per increment.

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
    ) -> None:
        super().__init__(model, search_distance=search_distance, output=output, verbose=verbose)
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.limit: LimitReached | None = None

    def steps(
        self, load_factors: Sequence[float], *, limit_tolerance: float | None = 1e-3
    ) -> Iterator[IncrementResult]:
        """Run the increments to the given load factors, yielding each accepted result.

        When equilibrium is lost, the load step is halved between the last accepted
        load factor and the failed one until the bracket is narrower than
        ``limit_tolerance`` (relative); then :attr:`limit` is set, its message printed,
        and the run stops. No increment past the limit is accepted.

        Args:
            load_factors: The load factors of the increments, in order.
            limit_tolerance: Relative width to which the limit load is bracketed; None
                stops at the first failed increment.

        Raises:
            ValueError: For a NaN or infinite load factor.
            AnalysisError: If an LCP cannot be solved (the cause is named).
        """
        for value in load_factors:
            load_factor = float(value)
            if not math.isfinite(load_factor):
                raise ValueError(f"load factor {value!r} is not finite")
            outcome = self._solve_increment(load_factor)
            if isinstance(outcome, IncrementResult):
                yield outcome
                continue
            failed = load_factor
            while limit_tolerance is not None:
                accepted = self.load_factor
                if abs(failed - accepted) <= limit_tolerance * max(abs(failed), 1e-300):
                    break
                trial = 0.5 * (accepted + failed)
                attempt = self._solve_increment(trial)
                if isinstance(attempt, IncrementResult):
                    yield attempt
                else:
                    failed, outcome = trial, attempt
            self._report_limit(failed, *outcome)
            return

    def run(self, load_factors: Sequence[float]) -> list[IncrementResult]:
        """Run all increments and return the accepted results (see :meth:`steps`)."""
        return list(self.steps(load_factors))

    def _solve_increment(self, load_factor: float) -> IncrementResult | tuple:
        """Solve one increment.

        Returns:
            Its result, or (pairs, flows, history) if no static equilibrium was found.
        """
        timings = dict.fromkeys(("assembly", "factorization", "schur", "lcp", "update"), 0.0)
        start = time.perf_counter()
        pairs, elements, K, external, internal = self._assemble(load_factor)
        pseudo_mass = matrix_to_scipy(fem.assemble_matrix(self._pseudo_mass)).tocsr()
        timings["assembly"] = time.perf_counter() - start

        system = condense(K + pseudo_mass, elements, self.free)
        timings["factorization"] += system.timings["factorization"]
        timings["schur"] += system.timings["schur"]

        free = self.free
        pseudo_mass_free = pseudo_mass[free][:, free]
        increment = np.zeros(self.num_dofs)
        increment[self.fixed] = self._prescribed_increment(load_factor)
        basis = self._warm_basis(pairs)
        pivots, history, lost, settled = 0, [], False, 0
        bonded_now = np.array(
            [self._bonded.get(tuple(k), True) for k in pairs.key.tolist()], dtype=bool
        )
        lcp_error = 0.0
        scale = max(np.linalg.norm(external), np.linalg.norm(internal), 1e-300)
        where = f"increment {self.increment + 1} (load factor {load_factor:.6g})"
        for _ in range(self.max_iterations):
            start = time.perf_counter()
            out_of_balance = external - internal - K @ increment
            correction, R, delta, solution = self._solve_lcp(
                system, elements, out_of_balance[free], increment, basis, where
            )
            timings["lcp"] += time.perf_counter() - start
            start = time.perf_counter()
            if solution is not None:
                pivots += solution.pivots
                lcp_error = solution.error
                basis = solution.basis
            increment[free] += correction
            residual = np.linalg.norm(pseudo_mass_free @ correction)
            scale = max(scale, float(np.linalg.norm(elements.C_R @ R)))
            history.append(residual / scale)
            # joints debond once a pair slips or opens: cohesion and tension fall to residual
            newly = self._debond(pairs, elements, delta, bonded_now)
            timings["update"] += time.perf_counter() - start
            if newly:
                settled = 0  # strengths changed: the iteration restarts its convergence
                continue
            settled += 1
            if history[-1] <= self.tolerance:
                break
            # no static equilibrium: with unchanged strengths, the out-of-balance force
            # stops decreasing (each iteration should cut it by about PSEUDO_INERTIA)
            if settled >= 3 and history[-1] > 0.5 * history[-2] > 0.25 * history[-3]:
                lost = True
                break
        else:
            lost = True
        if lost:
            return pairs, delta, history

        start = time.perf_counter()
        contacts, reaction = self._update_state(
            load_factor, pairs, elements, increment, R, delta, K, internal, external, bonded_now
        )
        result = self._result(
            contacts,
            reaction,
            lcp_size=len(delta),
            pivots=pivots,
            lcp_error=lcp_error,
            iterations=len(history),
            out_of_balance=history[-1] if history else 0.0,
            timings=timings,
        )
        self._store_basis(pairs, basis)
        timings["update"] += time.perf_counter() - start
        counts = contacts.states()
        self._publish(
            result,
            f"increment {result.increment:4d}  load factor {load_factor:<10.6g} pairs "
            f"{len(pairs):4d} (stick {counts['stick']}, slip {counts['slip']}, open "
            f"{counts['open']})  LCP {len(delta)} unknowns, {pivots} pivots, error "
            f"{lcp_error:.1e}  iterations {len(history)}  {sum(timings.values()):.2f} s",
        )
        return result

    def _report_limit(self, load_factor, pairs, delta, history) -> None:
        flows = delta.reshape(-1, 3) if len(pairs) else np.zeros((0, 3))
        sliding = (flows[:, 0] > self.state_tolerance) | (flows[:, 1] > self.state_tolerance)
        opening = flows[:, 2] > self.state_tolerance
        interfaces = []
        for a, b in sorted(
            {
                tuple(sorted((int(i), int(j))))
                for i, j in zip(pairs.point_body, pairs.segment_body, strict=True)
            }
        ):
            mask = ((pairs.point_body == a) & (pairs.segment_body == b)) | (
                (pairs.point_body == b) & (pairs.segment_body == a)
            )
            names = (self.model.body_name(a), self.model.body_name(b))
            if sliding[mask].any():
                interfaces.append((*names, "slides", int(sliding[mask].sum()), int(mask.sum())))
            elif opening[mask].all():
                interfaces.append((*names, "opens", int(opening[mask].sum()), int(mask.sum())))
        described = (
            "; ".join(
                f"interface {a}-{b} {verb} ({n} of {m} pairs)" for a, b, verb, n, m in interfaces
            )
            or "no interface state change"
        )
        last = self.load_factor if self.increment else None
        message = (
            f"equilibrium lost at load factor {load_factor:.6g}: {described}. "
            f"No static equilibrium exists there (out-of-balance stayed at "
            f"{history[-1]:.2e} of the load after {len(history)} iterations); the last "
            f"accepted load factor is {f'{last:.6g}' if last is not None else 'none'}"
        )
        self.limit = LimitReached(
            load_factor, last, message, tuple((a, b, v) for a, b, v, _, _ in interfaces)
        )
        if self.verbose:
            print(message, flush=True)
