"""Analysis drivers: static analysis over load increments (METHOD.md section 5).

Each increment (paper, steps 1-5):

1. searches the contact pairs once (:func:`dda_fenicsx.contact.search_pairs`);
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
follows METHOD.md section 5: the increment is solved with
A = K + c M_1 (M_1 the unit-density mass of the bodies whose supports leave a
rigid mode free, c = 1e-4 E / area per body, a pseudo-inertia that makes
floating bodies solvable; anchored bodies get none) and the step is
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
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.sparse
import ufl
from dolfinx import fem

from dda_fenicsx._compat import matrix_to_scipy
from dda_fenicsx.condensation import (
    CONDENSATIONS,
    CondensedSystem,
    RedundantContactError,
    condense,
    condense_force_based,
)
from dda_fenicsx.contact import (
    BoundaryTopology,
    ContactPairs,
    PairState,
    contact_force_elements,
    search_pairs,
)
from dda_fenicsx.elements import gravity_form, mass_form, stiffness_form, strain
from dda_fenicsx.generalized import GeneralizedCoordinates
from dda_fenicsx.lcp import LCPBasis, LCPStatus, lemke
from dda_fenicsx.materials import MohrCoulomb
from dda_fenicsx.model import Model
from dda_fenicsx.plasticity import PlasticCells
from dda_fenicsx.results import ContactResults, IncrementResult, ResultsWriter

PSEUDO_INERTIA = 1e-4
"""c = PSEUDO_INERTIA * E / area of each body (see the module docstring)."""


ROUND_OFF_FLOOR = 1e-9
"""Relative out-of-balance below which a stagnating equilibrium iteration has converged."""


class AnalysisError(RuntimeError):
    """An increment could not be solved; the message names the cause."""


class LCPFailure(AnalysisError):
    """Lemke ended without a solution of an increment's LCP.

    Attributes:
        status: The :class:`~dda_fenicsx.LCPStatus` (secondary ray, pivot cap, ...).
        ray: For a secondary ray, the z-part of the unbounded edge (else None).
        system: The condensed system whose LCP failed (set by the analysis).
    """

    def __init__(self, message: str, status: LCPStatus, ray: np.ndarray | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.ray = ray
        self.system = None


@dataclass(frozen=True)
class LimitReached:
    """No static equilibrium exists at a load factor.

    Attributes:
        load_factor: The load factor that could not be carried.
        last_accepted: The last load factor in equilibrium (None if none was).
        message: "equilibrium lost at load factor ...: interface ... slides".
        interfaces: (body name, body name, "slides" | "opens" | "hinges") of the failing
            interfaces ("hinges": some of its pairs open, the joint rotates).
        plastic_cells: Number of Mohr-Coulomb cells flowing plastically at the failed load
            factor (a collapse mechanism when > 0).
    """

    load_factor: float
    last_accepted: float | None
    message: str
    interfaces: tuple[tuple[str, str, str], ...]
    plastic_cells: int = 0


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
        update_geometry: Move the mesh with the displacements (default, the method's large
            motion); False keeps the reference geometry (a geometrically linear analysis,
            e.g. for limit loads), for a single body only.
        condensation: How an increment becomes one LCP: ``"paper"`` (eq. 17-18: the flows
            delta as unknowns, K_R = S^-1), ``"force"`` (the contact forces as unknowns
            with the Delassus operator, for redundant contacts:
            :func:`~dda_fenicsx.condensation.condense_force_based`), or ``"auto"``
            (default: the paper's, and the force-based one in an increment where S is
            singular, e.g. a rigid block on two corners).
    """

    def __init__(
        self,
        model: Model,
        *,
        search_distance: float | None = None,
        output: str | Path | None = None,
        verbose: bool = True,
        update_geometry: bool = True,
        condensation: str = "auto",
    ) -> None:
        model.check()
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
        self.state_tolerance = 1e-9 * float(np.ptp(x, axis=0).max())
        self.V = model.function_space
        self.num_nodal_dofs = 2 * self.V.dofmap.index_map.size_local
        self.generalized = GeneralizedCoordinates(model, self.V)
        """The map T from generalized to nodal dofs (rigid bodies, DDA blocks)."""
        self.num_dofs = self.generalized.num
        self._total = np.zeros(self.num_dofs)  # accumulated generalized displacement
        self._build_forms()
        self._build_supports()
        self.displacement = fem.Function(self.V, name="displacement")
        self.load_factor = 0.0
        self.increment = 0
        self.results: list[IncrementResult] = []
        self._basis: dict[tuple[int, int], np.ndarray] = {}
        self._plastic_basis: dict[int, bool] = {}
        self._lcp_solves = 0
        self.plastic: PlasticCells | None = (
            PlasticCells(model, self.V)
            if any(isinstance(b.material, MohrCoulomb) for b in model.bodies.values())
            else None
        )
        """The Mohr-Coulomb cells' yield planes and plastic state (None without plasticity)."""
        self._bonded: dict[tuple[int, int], bool] = {}
        self._accumulated_slip: dict[tuple[int, int], float] = {}
        self.contact_force = np.zeros(self.num_dofs)
        """Generalized forces C_R R of the contacts at the last accepted increment."""
        self._writer = ResultsWriter(output, model.mesh) if output is not None else None
        self._check_initial_contacts()

    def generalized_dofs(self, body: str | int) -> np.ndarray:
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
                return self._total[reduced.offset : reduced.offset + reduced.count].copy()
        raise ValueError(
            f"body {name!r} is a finite-element body: its dofs are the nodal displacements "
            "(analysis.displacement)"
        )

    # -- set-up -------------------------------------------------------------
    def _build_forms(self) -> None:
        model, V = self.model, self.V
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        degree = model.degree
        self.stress_space = fem.functionspace(model.mesh, ("DG", degree - 1, (2, 2)))
        self.stress = fem.Function(self.stress_space, name="stress")
        stiffness = 0
        gravity_loads = 0
        direction = fem.Constant(model.mesh, np.zeros(2))
        groups = self._material_groups()
        for material, tags, _ in groups:
            dx = ufl.Measure("dx", domain=model.mesh, subdomain_data=model.cell_tags)(tags)
            stiffness += stiffness_form(u, v, material, dx)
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
        mass = sum(
            (
                mass_form(
                    u,
                    v,
                    material,
                    ufl.Measure("dx", domain=model.mesh, subdomain_data=model.cell_tags)(tags),
                )
                for material, tags, _ in groups
                if material.density > 0.0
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
        # rigid bodies carry no stress (their increments have no strain)
        self._stress_expressions = [
            (cells, fem.Expression(material.stress(strain(self._increment_function)), points))
            for material, _, cells in self._material_groups(kinds=("fe", "dda"))
        ]
        self._stress_increment = fem.Function(self.stress_space)

    def _material_groups(
        self, kinds: tuple[str, ...] = ("fe", "rigid", "dda")
    ) -> list[tuple[object, tuple[int, ...], np.ndarray]]:
        """The bodies of the given kinds grouped by material: (material, cell tags, cells).

        One UFL form per material (``dx(tags)``) instead of one per body keeps the
        set-up of models with hundreds of blocks fast.
        """
        groups: dict[int, tuple[object, list[int], list[np.ndarray]]] = {}
        for body in self.model.bodies.values():
            if body.kind not in kinds:
                continue
            material, tags, cells = groups.setdefault(id(body.material), (body.material, [], []))
            tags.append(body.tag)
            cells.append(body.cells)
        return [
            (material, tuple(tags), np.sort(np.concatenate(cells)).astype(np.int32))
            for material, tags, cells in groups.values()
        ]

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
            value = np.concatenate(values)[order][unique]
            scaled_flag = np.concatenate(scaled)[order][unique]
        else:
            fixed_dofs = np.zeros(0, dtype=np.int64)
            value = np.zeros(0)
            scaled_flag = np.zeros(0, dtype=bool)
        self._nodal_fixed = fixed_dofs
        # on the generalized dofs (a supported rigid body or DDA block is fixed entirely)
        dofs, value, scaled_flag = self.generalized.supports(fixed_dofs, value, scaled_flag)
        order = np.argsort(dofs)
        self.fixed = dofs[order]
        self.prescribed_value = value[order]
        self.prescribed_scaled = scaled_flag[order]
        mask = np.ones(self.num_dofs, dtype=bool)
        mask[self.fixed] = False
        self.free = np.flatnonzero(mask)

    def _floating_bodies(self) -> list:
        """The bodies whose supports leave a rigid-body mode free (held only by contacts).

        A body is anchored when its prescribed dofs block its three rigid modes (two
        translations and the rotation): the rigid modes restricted to those dofs have
        rank 3.
        """
        coordinates = self.V.tabulate_dof_coordinates()[:, :2]
        fixed = np.zeros(self.num_nodal_dofs, dtype=bool)
        fixed[self._nodal_fixed] = True
        floating = []
        for body in self.model.bodies.values():
            blocks = np.unique(self.V.dofmap.list[body.cells].ravel())
            x = coordinates[blocks] - coordinates[blocks].mean(axis=0)
            modes = np.zeros((2 * len(blocks), 3))
            modes[0::2, 0] = 1.0
            modes[1::2, 1] = 1.0
            modes[0::2, 2] = -x[:, 1]
            modes[1::2, 2] = x[:, 0]
            dofs = np.column_stack([2 * blocks, 2 * blocks + 1]).ravel()
            held = modes[fixed[dofs]]
            if held.shape[0] < 3 or np.linalg.matrix_rank(held, tol=1e-9 * np.abs(x).max()) < 3:
                floating.append(body)
        return floating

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
        """External generalized forces T^T F at ``load_factor`` (gravity and tractions)."""
        model = self.model
        total = np.zeros(self.num_nodal_dofs)
        for kind, traction, (unit_x, unit_y) in self._unit_loads:
            if kind == "gravity":
                factor = load_factor if model.gravity_scaled else 1.0
                value = np.array(model.gravity_vector) * factor
            else:
                value = np.array(traction.value) * (load_factor if traction.scaled else 1.0)
            total += value[0] * unit_x + value[1] * unit_y
        return self.generalized.reduce_vector(total)

    def _prescribed_increment(self, load_factor: float) -> np.ndarray:
        current = self._total[self.fixed]
        target = np.where(
            self.prescribed_scaled, load_factor * self.prescribed_value, self.prescribed_value
        )
        return target - current

    def _warm_basis(self, pairs: ContactPairs, system: CondensedSystem) -> LCPBasis | None:
        """The stored basis of the pairs (by pair key) and yield planes (by id), or None.

        A pair's stored entries are used only if they belong to the same condensation
        (3 unknowns per pair in the paper's, 4 in the force-based one).
        """
        if not self._basis and not self._plastic_basis:
            return None
        width = system.unknowns_per_pair
        active = np.zeros((len(pairs), width), dtype=bool)
        for k, key in enumerate(map(tuple, pairs.key.tolist())):
            previous = self._basis.get(key)
            if previous is not None and previous.size == width:
                active[k] = previous
        planes = system.planes
        plastic = np.array([self._plastic_basis.get(int(p), False) for p in planes], dtype=bool)
        return LCPBasis(np.concatenate([active.ravel(), plastic]))

    def _store_basis(
        self, pairs: ContactPairs, system: CondensedSystem, basis: LCPBasis | None
    ) -> None:
        """Keep the LCP basis per pair key and plane id, to warm-start the next solve."""
        if basis is None:
            self._basis, self._plastic_basis = {}, {}
            return
        planes = system.planes
        width = system.unknowns_per_pair
        count = width * len(pairs)
        contact = basis.active[:count].reshape(-1, width)
        self._basis = {tuple(key): contact[k].copy() for k, key in enumerate(pairs.key.tolist())}
        self._plastic_basis = {
            int(p): bool(a) for p, a in zip(planes, basis.active[count:], strict=True) if a
        }

    def _assemble(self, load_factor: float):
        """Search the pairs and assemble the increment's operators (paper steps 1-2).

        Returns:
            (pairs, contact force elements, K, external force, internal force f_int(sigma_t)),
            all on the generalized dofs (reduced by T on rigid bodies and DDA blocks).
        """
        self._lcp_solves = 0
        generalized = self.generalized
        generalized.update()  # T on the current geometry
        pairs = search_pairs(self.model, self.topology, self.search_distance, bonded=self._bonded)
        elements = self._contact_elements(pairs)
        K = generalized.reduce(matrix_to_scipy(fem.assemble_matrix(self._stiffness)).tocsr())
        if self.plastic is not None:
            self.plastic.assemble()
        external = self._loads(load_factor)
        internal = generalized.reduce_vector(fem.assemble_vector(self._internal).array.copy())
        if not (np.all(np.isfinite(external)) and np.all(np.isfinite(internal))):
            raise ValueError("the loads contain NaN or inf: check gravity, tractions and density")
        return pairs, elements, K, external, internal

    def _contact_elements(self, pairs: ContactPairs):
        """The contact force elements of the pairs on the generalized dofs (G T, T^T C_R)."""
        nodal = contact_force_elements(pairs, self.num_nodal_dofs)
        return replace(
            nodal,
            G=self.generalized.reduce_columns(nodal.G),
            C_R=self.generalized.reduce_rows(nodal.C_R),
        )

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
            (displacement correction on the free dofs, R, delta, plastic multipliers,
            Lemke result or None).

        Raises:
            LCPFailure: If Lemke ends without a solution (the cause is named).
        """
        displacement_load = system.solve(force_free)
        free_gap = elements.gap + system.G @ increment + system.G_free @ displacement_load
        q = system.lcp_vector(free_gap, system.free_margin(increment, displacement_load))
        if not len(q):
            return displacement_load, np.zeros(0), np.zeros(0), np.zeros(0), None
        solution = lemke(system.M, q, basis=basis)
        if solution.status is not LCPStatus.SOLVED:
            raise LCPFailure(
                f"{where}: the LCP of {len(q)} unknowns was not solved: {solution.message}",
                solution.status,
                solution.ray,
            )
        delta, multipliers, R = system.recover(solution.z, free_gap)
        correction = system.displacement(displacement_load, R, multipliers)
        return correction, R, delta, multipliers, solution

    def _condense(self, A, elements, planes, factor=None, pairs=None) -> CondensedSystem:
        """Condense an increment with the given candidate yield planes.

        The paper's condensation (eq. 17-18) is used unless ``condensation="force"``, or,
        with ``"auto"``, the contact constraints are redundant (S singular): then the
        force-based one (:func:`~dda_fenicsx.condensation.condense_force_based`).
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
        try:
            if self.condensation == "auto" and self._surely_redundant(elements, pair_bodies):
                raise RedundantContactError(
                    "the contact constraints are redundant: more rigid constraint rows than "
                    "rigid-body dofs"
                )
            if self.condensation != "force":
                return condense(A, elements, self.free, plastic, factor=factor)
        except RedundantContactError as error:
            if self.condensation == "paper":
                raise
            if plastic is not None and len(plastic):
                raise RedundantContactError(
                    f"{error}; the force-based condensation does not take Mohr-Coulomb "
                    "bodies (known limit): avoid redundant contacts next to yielding cells"
                ) from error
        return condense_force_based(
            A, elements, self.free, factor=factor, **self._block_structure(pair_bodies)
        )

    def _surely_redundant(self, elements, pair_bodies: np.ndarray | None) -> bool:
        """True if S is singular by counting: more rigid constraint rows than rigid dofs.

        The rows of pairs between rigid bodies and DDA blocks with rigid joints get no
        compliance from an FE body or a joint, so their part of W has rank at most the
        number of free rigid-body and DDA-block dofs; with more rows it is singular, and
        the paper's condensation need not be tried.
        """
        if pair_bodies is None or self.generalized.identity or not len(pair_bodies):
            return False
        reduced = np.array([body.tag for body in self.generalized.reduced])
        stiff = (elements.compliance[0::2] == 0) & (elements.compliance[1::2] == 0)
        rigid_pairs = np.isin(pair_bodies, reduced).all(axis=1) & stiff
        rigid_dofs = np.isin(self.generalized.body_of_dof[self.free], reduced).sum()
        return 2 * int(rigid_pairs.sum()) > int(rigid_dofs)

    def _block_structure(self, pair_bodies: np.ndarray | None) -> dict:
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

    def _solve_coupled(self, A, pairs, elements, system, force_free, increment, basis, where):
        """Solve the coupled contact and plasticity LCP, growing the candidate set.

        After each solve every yield plane left out of the LCP is checked on the
        resulting stress; violated planes join the candidate set and the LCP is solved
        again (warm-started), so the accepted solution has every cell inside its yield
        surface.

        Returns:
            (system, correction, R, delta, multipliers, Lemke result, Lemke pivots).
        """
        pivots = 0
        while True:
            self._lcp_solves += 1
            try:
                correction, R, delta, multipliers, solution = self._solve_lcp(
                    system, elements, force_free, increment, basis, where
                )
            except LCPFailure as failure:
                failure.system = system  # the LCP that failed (its candidate planes)
                raise
            pivots += solution.pivots if solution is not None else 0
            if self.plastic is None:
                return system, correction, R, delta, multipliers, solution, pivots
            total = increment.copy()
            total[self.free] += correction
            violated = self.plastic.violations(
                self.generalized.expand(total), system.planes, multipliers
            )
            if not violated.size:
                return system, correction, R, delta, multipliers, solution, pivots
            planes = np.union1d(system.planes, violated)
            if solution is not None:
                self._store_basis(pairs, system, solution.basis)
            system = self._condense(A, elements, planes, factor=system.factor, pairs=pairs)
            basis = self._warm_basis(pairs, system)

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
            reaction=self.generalized.distribute(reaction),
            coordinates=self.model.mesh.geometry.x.copy() if self.update_geometry else None,
            **fields,
        )

    def _update_state(
        self,
        load_factor,
        pairs,
        elements,
        increment,
        R,
        delta,
        K,
        internal,
        external,
        bonded_now,
        planes=None,
        multipliers=None,
    ):
        """Accept the increment: update stress, plastic state, geometry and pairs (step 5).

        The arrays are on the generalized dofs: ``increment`` is the increment's
        displacement, ``K``, ``internal`` and ``external`` its stiffness and forces, ``R``
        and ``delta`` the pair forces and flows, ``planes`` and ``multipliers`` the
        plastic unknowns of the final LCP.

        Returns:
            The contact results, the generalized reactions at the prescribed dofs, and
            the plastic results (None without plasticity).
        """
        self.increment += 1
        self.load_factor = load_factor
        generalized = self.generalized
        reaction = np.zeros(self.num_dofs)
        residual = internal + K @ increment - external - elements.C_R @ R
        plastic_results = None
        if self.plastic is not None:
            residual -= generalized.reduce_vector(self.plastic.internal_force(planes, multipliers))
        reaction[self.fixed] = residual[self.fixed]
        # stress: sigma_{t+dt} = sigma_t + D (eps(Delta U) - Delta eps^p) on the configuration
        # at t (the linear map T: a rigid body's increment has no strain)
        nodal = generalized.expand(increment)
        self._increment_function.x.array[:] = nodal
        for cells, expression in self._stress_expressions:
            self._stress_increment.interpolate(expression, cells0=cells)
        self.stress.x.array[:] += self._stress_increment.x.array
        if self.plastic is not None:
            self.plastic.correct_stress(self.stress, planes, multipliers)
            plastic_results = self.plastic.accept(
                nodal, planes, multipliers, lcp_solves=self._lcp_solves
            )
        # geometry update (vertex dofs, exact rotation of rigid bodies) and total displacement
        motion = generalized.motion(increment) if self.update_geometry else nodal
        if self.update_geometry:
            x = self.model.mesh.geometry.x
            nodes = np.flatnonzero(self.topology.dof_of_node >= 0)
            blocks = self.topology.dof_of_node[nodes]
            x[nodes, 0] += motion[2 * blocks]
            x[nodes, 1] += motion[2 * blocks + 1]
        self.displacement.x.array[:] += motion
        self._total += increment
        self.contact_force = elements.C_R @ R if len(R) else np.zeros(self.num_dofs)
        contacts = self._contact_results(pairs, elements, increment, R, delta, motion)
        for k, key in enumerate(map(tuple, pairs.key.tolist())):
            self._bonded[key] = bool(bonded_now[k])
        return contacts, reaction, plastic_results

    def _contact_results(self, pairs, elements, increment, R, delta, motion) -> ContactResults:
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
            position=pairs.position + self._point_motion(pairs, motion),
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
    def _point_motion(pairs: ContactPairs, motion: np.ndarray) -> np.ndarray:
        """The nodal motion of the pairs' points."""
        blocks = pairs.point_dof
        return np.column_stack([motion[2 * blocks], motion[2 * blocks + 1]])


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
        update_geometry: Move the mesh with the displacements (default); False for a
            geometrically linear analysis of a single body (e.g. a limit load).
        condensation: ``"auto"`` (default), ``"paper"`` or ``"force"`` (see
            :class:`IncrementalAnalysis`).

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
        condensation: str = "auto",
    ) -> None:
        super().__init__(
            model,
            search_distance=search_distance,
            output=output,
            verbose=verbose,
            update_geometry=update_geometry,
            condensation=condensation,
        )
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.limit: LimitReached | None = None
        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        floating = {body.name for body in self._floating_bodies()}
        cells = fem.functionspace(model.mesh, ("DG", 0))
        cell_area = fem.assemble_vector(fem.form(ufl.TestFunction(cells) * ufl.dx)).array
        # the coefficient c = PSEUDO_INERTIA E / area of each body, cell by cell
        coefficient = np.zeros(cell_area.size)
        for body in model.bodies.values():
            coefficient[body.cells] = PSEUDO_INERTIA * body.material.E / cell_area[body.cells].sum()

        def pseudo_mass_form(names: list[str]) -> fem.Form | None:
            if not names:
                return None
            c = fem.Function(cells)
            for name in names:
                body_cells = model.bodies[name].cells
                c.x.array[body_cells] = coefficient[body_cells]
            return fem.form(c * ufl.inner(u, v) * ufl.dx)

        # bodies anchored by their supports need none: their increments converge at once;
        # every body gets it only in the retry of a plastic increment past a collapse load
        self._pseudo_mass: dict[bool, fem.Form | None] = {
            False: pseudo_mass_form([name for name in model.bodies if name in floating]),
            True: pseudo_mass_form(list(model.bodies)) if self.plastic is not None else None,
        }
        """Pseudo-mass forms: of the floating bodies (False), of every body (True)."""
        self._all_floating = len(floating) == len(model.bodies)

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

    def _solve_increment(
        self, load_factor: float, every_body: bool = False
    ) -> IncrementResult | tuple:
        """Solve one increment.

        Args:
            load_factor: The increment's load factor.
            every_body: Give every body the pseudo-inertia, also those anchored by their
                supports (the retry of a plastic increment whose LCP has no solution).

        Returns:
            Its result, or (pairs, flows, history, flowing plastic cells, cause) if no
            static equilibrium was found.
        """
        timings = dict.fromkeys(("assembly", "factorization", "schur", "lcp", "update"), 0.0)
        start = time.perf_counter()
        pairs, elements, K, external, internal = self._assemble(load_factor)
        form = self._pseudo_mass[every_body]
        pseudo_mass = (
            self.generalized.reduce(matrix_to_scipy(fem.assemble_matrix(form)).tocsr())
            if form is not None
            else scipy.sparse.csr_matrix(K.shape)
        )
        timings["assembly"] = time.perf_counter() - start

        A = K + pseudo_mass
        planes = self.plastic.candidates() if self.plastic is not None else np.zeros(0, int)
        system = self._condense(A, elements, planes, pairs=pairs)
        self._add_timings(timings, system)

        free = self.free
        pseudo_mass_free = pseudo_mass[free][:, free]
        increment = np.zeros(self.num_dofs)
        increment[self.fixed] = self._prescribed_increment(load_factor)
        basis = self._warm_basis(pairs, system)
        pivots, history, lost, settled, cause = 0, [], False, 0, None
        bonded_now = np.array(
            [self._bonded.get(tuple(k), True) for k in pairs.key.tolist()], dtype=bool
        )
        lcp_error = 0.0
        scale = max(np.linalg.norm(external), np.linalg.norm(internal), 1e-300)
        where = f"increment {self.increment + 1} (load factor {load_factor:.6g})"
        delta = multipliers = np.zeros(0)
        for _ in range(self.max_iterations):
            start = time.perf_counter()
            out_of_balance = external - internal - K @ increment
            previous = system
            try:
                system, correction, R, delta, multipliers, solution, spent = self._solve_coupled(
                    A, pairs, elements, system, out_of_balance[free], increment, basis, where
                )
            except LCPFailure as failure:
                if self.plastic is None:
                    raise
                if not (every_body or self._all_floating):
                    # past a plastic collapse load the LCP of anchored bodies has no
                    # solution; with pseudo-inertia on every body it has one, and the lost
                    # equilibrium shows as plastic flow that does not stop
                    return self._solve_increment(load_factor, every_body=True)
                if failure.status is not LCPStatus.SECONDARY_RAY:
                    raise
                # perfect plasticity: a ray at growing load is the collapse mechanism; its
                # plastic part shows the flowing planes
                lost, cause = True, "Lemke ended on a secondary ray (a collapse mechanism)"
                if failure.ray is not None:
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
            increment[free] += correction
            residual = np.linalg.norm(pseudo_mass_free @ correction)
            # force scale: loads, contact forces, and the forces of prescribed displacements
            scale = max(
                scale,
                float(np.linalg.norm(elements.C_R @ R)),
                float(np.linalg.norm(K @ increment)),
            )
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
                # stagnation far below any physical imbalance is the round-off floor of the
                # solves (an increment in equilibrium), not a lost equilibrium
                lost = history[-1] > ROUND_OFF_FLOOR
                break
        else:
            lost = True
        if lost:
            flowing = 0
            if self.plastic is not None and multipliers.size:
                cells = self.plastic.plane_cell[system.planes[multipliers > 0]]
                flowing = int(np.unique(cells).size)
            return pairs, delta, history, flowing, cause

        start = time.perf_counter()
        contacts, reaction, plastic = self._update_state(
            load_factor,
            pairs,
            elements,
            increment,
            R,
            delta,
            K,
            internal,
            external,
            bonded_now,
            system.planes,
            multipliers,
        )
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
        )
        self._store_basis(pairs, system, basis)
        timings["update"] += time.perf_counter() - start
        counts = contacts.states()
        plastic_line = (
            f"  plastic cells {int((plastic.zone == 2).sum())}" if plastic is not None else ""
        )
        self._publish(
            result,
            f"increment {result.increment:4d}  load factor {load_factor:<10.6g} pairs "
            f"{len(pairs):4d} (stick {counts['stick']}, slip {counts['slip']}, open "
            f"{counts['open']}){plastic_line}  LCP {result.lcp_size} unknowns, {pivots} pivots, "
            f"error {lcp_error:.1e}  iterations {len(history)}  {sum(timings.values()):.2f} s",
        )
        return result

    def _report_limit(self, load_factor, pairs, delta, history, flowing, cause) -> None:
        flows = delta.reshape(-1, 3) if len(pairs) else np.zeros((0, 3))
        if flows.shape[0] != len(pairs):  # no solution at all (a Lemke ray)
            flows = np.zeros((len(pairs), 3))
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
            elif opening[mask].any():  # part of the joint opens: it rotates about the rest
                interfaces.append((*names, "hinges", int(opening[mask].sum()), int(mask.sum())))
        parts = [f"interface {a}-{b} {verb} ({n} of {m} pairs)" for a, b, verb, n, m in interfaces]
        if flowing:
            parts.insert(0, f"plastic flow in {flowing} cells (a collapse mechanism)")
        described = "; ".join(parts) or "no interface state change"
        last = self.load_factor if self.increment else None
        evidence = (
            cause
            if cause is not None
            else f"out-of-balance stayed at {history[-1]:.2e} of the load after "
            f"{len(history)} iterations"
        )
        headline = "limit load reached" if flowing or cause else "equilibrium lost"
        message = (
            f"{headline} at load factor {load_factor:.6g}: {described}. "
            f"No static equilibrium exists there ({evidence}); the last "
            f"accepted load factor is {f'{last:.6g}' if last is not None else 'none'}"
        )
        self.limit = LimitReached(
            load_factor,
            last,
            message,
            tuple((a, b, v) for a, b, v, _, _ in interfaces),
            plastic_cells=flowing,
        )
        if self.verbose:
            print(message, flush=True)
