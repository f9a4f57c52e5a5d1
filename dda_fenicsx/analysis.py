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
    FloatingBody,
    RedundantContactError,
    RigidModeSolver,
    apply_J,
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
"""c = PSEUDO_INERTIA * E_ref / area of each floating body, E_ref the smallest Young's
modulus among the body and the bodies in contact with it, directly or through others
(see the module docstring and :meth:`StaticAnalysis._scale_pseudo_inertia`)."""


RETRY_INERTIA = 50.0
"""An increment whose LCP fails numerically is solved again with c RETRY_INERTIA times
larger (:meth:`StaticAnalysis._solve_increment`): the rigid modes' part 1 / (c m) of W is
closer to the contacts' compliance. Measured on an FE block 1e6 times stiffer than its
base: cond(M) 9e11 fails (error 3.2e-12 > tol 1.9e-12); 10 to 200 times larger c converge
in 4 to 5 iterations (not the default: it slows soft modes, a Hertz cylinder stalls)."""

ROUND_OFF_FLOOR = 10.0
"""A stagnating equilibrium iteration has converged if its relative out-of-balance is below
ROUND_OFF_FLOOR times the round-off floor estimated for the increment (the rounding error
bound of F - f_int - K dU, :meth:`StaticAnalysis._round_off_floor`)."""


MECHANISM_STIFFNESS = 1e-2
"""A plastic increment whose secant stiffness falls below this fraction of the first
increment's is a collapse mechanism (a warning, :meth:`StaticAnalysis._check_mechanism`).
Measured on a P1 strip footing under load control: a locking unstructured mesh keeps
1.5e-3 to 6e-3 of it past the exact limit (all cells flowing); a crossed-diagonal mesh has
0.08 at 97 % of its limit, 1e-9 at the limit."""


MECHANISM_JUMP = 1e-2
"""... or below this fraction of the previous increment's (its displacement grows by orders
of magnitude for a similar load step)."""


EXTRAPOLATION_ALIGNMENT = 0.99
"""Two consecutive equilibrium corrections this aligned (cosine) are extrapolated (Aitken,
:meth:`StaticAnalysis._extrapolate`)."""


PLATEAU_RATIO = 0.9
"""An out-of-balance that falls by less than this factor per iteration, three iterations
in a row with unchanged joint strengths, has stopped decreasing (no static equilibrium)."""


MAX_HALVINGS = 60
"""Halvings of the load step at most in one limit search (:meth:`StaticAnalysis.steps`)."""


ZERO_BRACKET = 1e-6
"""A limit search whose failed load factor falls below this fraction of the first failed
one has found no equilibrium even at load factor ~0 (:meth:`StaticAnalysis.steps`)."""


def rigid_modes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The three rigid motions of a set of nodes: translations and rotation about their mean.

    Args:
        points: (n, 2) node coordinates.

    Returns:
        (x, modes): the coordinates relative to their mean, and the (2n x 3) displacements
        (x, y interleaved) of the unit translations along x and y and of the unit
        (small) rotation, u = (-y, x).
    """
    x = points - points.mean(axis=0)
    modes = np.zeros((2 * len(points), 3))
    modes[0::2, 0] = 1.0
    modes[1::2, 1] = 1.0
    modes[0::2, 2] = -x[:, 1]
    modes[1::2, 2] = x[:, 0]
    return x, modes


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
            x, modes = rigid_modes(coordinates[blocks])
            dofs = np.column_stack([2 * blocks, 2 * blocks + 1]).ravel()
            held = modes[fixed[dofs]]
            if held.shape[0] < 3 or np.linalg.matrix_rank(held, tol=1e-9 * np.abs(x).max()) < 3:
                floating.append(body)
        return floating

    def _unheld_groups(self, pairs: ContactPairs) -> list[dict]:
        """The groups of bodies that neither supports nor contacts hold against their loads.

        Bodies are grouped by the contact pairs of the start configuration (pairs within
        the search distance, open or closed). A group is held if one of its bodies is
        anchored by its supports (:meth:`_floating_bodies`), if the supports of its bodies
        together block the group's three rigid motions, or if its loads (the dead part and
        the part scaled by the load factor, each) do no work on the rigid motions its
        supports leave free (a self-balanced group). Vectorized over the groups: the rank
        of the supports comes from each group's 3 x 3 Gram matrix of its rigid motions at
        the fixed dofs.

        Args:
            pairs: The contact pairs of the start configuration.

        Returns:
            Per unheld group: ``names`` (its bodies), ``held`` (how many of its 3 rigid
            motions the supports hold) and ``free`` (a description of the free motion when
            one is free, else None).
        """
        model = self.model
        bodies = list(model.bodies.values())
        floating = {body.name for body in self._floating_bodies()}
        anchored = np.array([body.name not in floating for body in bodies])
        if anchored.all():
            return []
        index_of_tag, count, group_of_body = self._contact_groups(pairs)
        if np.isin(np.arange(count), group_of_body[anchored]).all():
            return []

        # every dof block (node) with its group, position, loads and supports
        dofmap = self.V.dofmap.list
        num_blocks = self.num_nodal_dofs // 2
        block_body = np.full(num_blocks, -1, dtype=np.int64)
        cell_body = np.full(dofmap.shape[0], -1, dtype=np.int64)
        for body in bodies:
            cell_body[body.cells] = index_of_tag[body.tag]
        block_body[dofmap.ravel()] = np.repeat(cell_body, dofmap.shape[1])
        on_body = block_body >= 0
        group = np.where(on_body, group_of_body[np.maximum(block_body, 0)], count)
        x = self.V.tabulate_dof_coordinates()[:num_blocks, :2]
        fixed = np.zeros(self.num_nodal_dofs, dtype=bool)
        fixed[self._nodal_fixed] = True
        fixed = fixed.reshape(-1, 2)

        def per_group(weights: np.ndarray) -> np.ndarray:
            return np.bincount(group, weights=weights, minlength=count + 1)[:count]

        nodes = np.maximum(per_group(np.ones(num_blocks)), 1.0)
        centre = np.column_stack([per_group(x[:, 0]), per_group(x[:, 1])]) / nodes[:, None]
        relative = x - np.vstack([centre, np.zeros((1, 2))])[group]
        size = np.sqrt(per_group((relative**2).sum(axis=1)) / nodes)
        size = np.where(size > 0, size, 1.0)
        xi, eta = (relative / np.append(size, 1.0)[group][:, None]).T
        # Gram matrix of the rigid motions (u, v, theta L) at the fixed dofs:
        # a fixed x dof is the row (1, 0, -eta), a fixed y dof (0, 1, xi)
        fx, fy = fixed[:, 0].astype(float), fixed[:, 1].astype(float)
        gram = np.zeros((count, 3, 3))
        gram[:, 0, 0] = per_group(fx)
        gram[:, 1, 1] = per_group(fy)
        gram[:, 0, 2] = gram[:, 2, 0] = per_group(-eta * fx)
        gram[:, 1, 2] = gram[:, 2, 1] = per_group(xi * fy)
        gram[:, 2, 2] = per_group(eta**2 * fx + xi**2 * fy)
        values, vectors = np.linalg.eigh(gram)
        free = values <= 1e-12 * values.max(axis=1, keepdims=True)

        unbalanced = np.zeros(count, dtype=bool)
        for load in self._nodal_load_parts():
            f = load.reshape(-1, 2)
            work = np.column_stack(
                [per_group(f[:, 0]), per_group(f[:, 1]), per_group(xi * f[:, 1] - eta * f[:, 0])]
            )
            scale = per_group(np.abs(f).sum(axis=1))
            along = np.abs(np.einsum("gij,gi->gj", vectors, work))
            unbalanced |= (free & (along > 1e-8 * scale[:, None])).any(axis=1)
        unheld = unbalanced & ~np.isin(np.arange(count), group_of_body[anchored])
        order = np.argsort(group_of_body, kind="stable")
        members = np.split(order, np.cumsum(np.bincount(group_of_body, minlength=count))[:-1])
        groups = []
        for g in np.flatnonzero(unheld):
            held = int(3 - free[g].sum())
            description = None
            if held == 2:
                u, v, rotation = vectors[g][:, np.flatnonzero(free[g])[0]]
                theta = rotation / size[g]
                if abs(rotation) <= 1e-6 * np.hypot(u, v):
                    direction = np.round(np.array([u, v]) / np.hypot(u, v), 6) + 0.0
                    description = (
                        "translation along x"
                        if abs(direction[1]) < 1e-6
                        else "translation along y"
                        if abs(direction[0]) < 1e-6
                        else f"translation along {tuple(direction.tolist())}"
                    )
                else:
                    point = centre[g] + np.array([-v, u]) / theta
                    description = f"rotation about {tuple(np.round(point, 6).tolist())}"
            groups.append(
                {
                    "names": [bodies[i].name for i in members[g]],
                    "held": held,
                    "free": description,
                }
            )
        return groups

    def _contact_groups(self, pairs: ContactPairs) -> tuple[np.ndarray, int, np.ndarray]:
        """The bodies connected through contact pairs (the components of the contact graph).

        Returns:
            (body index of each cell tag value, in the order of ``model.bodies``; the
            number of groups; the group of each body, in that order).
        """
        from scipy.sparse.csgraph import connected_components

        tags = np.array([body.tag for body in self.model.bodies.values()])
        index_of_tag = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
        index_of_tag[tags] = np.arange(len(tags))
        edges = (index_of_tag[pairs.point_body], index_of_tag[pairs.segment_body])
        graph = scipy.sparse.coo_matrix((np.ones(len(pairs)), edges), shape=(len(tags),) * 2)
        count, group_of_body = connected_components(graph, directed=False)
        return index_of_tag, int(count), group_of_body

    def _nodal_load_parts(self) -> tuple[np.ndarray, np.ndarray]:
        """The nodal external forces: (the dead part, the part at load factor 1 that scales)."""
        model = self.model
        dead, scaled = np.zeros(self.num_nodal_dofs), np.zeros(self.num_nodal_dofs)
        for kind, traction, (unit_x, unit_y) in self._unit_loads:
            if kind == "gravity":
                value, is_scaled = np.array(model.gravity_vector), model.gravity_scaled
            else:
                value, is_scaled = np.array(traction.value), traction.scaled
            part = scaled if is_scaled else dead
            part += value[0] * unit_x + value[1] * unit_y
        return dead, scaled

    def _check_supported(self, pairs: ContactPairs) -> None:
        """Check the bodies are held at the start (a hook: a static analysis needs it).

        A dynamic analysis lets bodies without support or contact move (a block dropped
        onto a base), so this default does nothing.
        """

    def _check_initial_contacts(self) -> None:
        """Search the pairs of the start configuration once.

        Raises ValueError if bodies overlap (from the search: also a body inside
        another) or, in a static analysis, if a body is held by neither supports nor
        contacts (:meth:`_check_supported`), and warns about joints between parts whose
        boundaries are not near each other.
        """
        pairs = search_pairs(self.model, self.topology, self.search_distance)
        self._check_supported(pairs)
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
        dead, scaled = self._nodal_load_parts()
        return self.generalized.reduce_vector(dead + load_factor * scaled)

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

    def _solve_lcp(self, system, elements, force_free, increment, basis, where: str, acting=None):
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
            (displacement correction on the free dofs, R, delta, plastic multipliers,
            Lemke result or None).

        Raises:
            LCPFailure: If Lemke ends without a solution (the cause is named).
        """
        if acting is not None:
            force_free = force_free + (elements.C_R @ acting)[self.free]
        displacement_load = system.solve(force_free)
        free_gap = elements.gap + system.G @ increment + system.G_free @ displacement_load
        if acting is not None:  # e = b + W J R_0, W = G A^-1 G^T + D_k: the joints' part
            free_gap = free_gap + elements.compliance * apply_J(acting)
        q = system.lcp_vector(free_gap, system.free_margin(increment, displacement_load), acting)
        if not len(q):
            return displacement_load, np.zeros(0), np.zeros(0), np.zeros(0), None
        solution = lemke(system.M, q, basis=basis)
        if solution.status is not LCPStatus.SOLVED:
            raise LCPFailure(
                f"{where}: the LCP of {len(q)} unknowns was not solved: {solution.message}",
                solution.status,
                solution.ray,
            )
        delta, multipliers, R = system.recover(solution.z, free_gap, acting)
        change = R if acting is None else R - acting
        correction = system.displacement(displacement_load, change, multipliers)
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
            **self._body_fields,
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
        *,
        equilibrium: bool = False,
        deformation: np.ndarray | None = None,
    ):
        """Accept the increment: update stress, plastic state, geometry and pairs (step 5).

        The arrays are on the generalized dofs: ``increment`` is the increment's
        displacement, ``K``, ``internal`` and ``external`` its stiffness and forces, ``R``
        and ``delta`` the pair forces and flows, ``planes`` and ``multipliers`` the
        plastic unknowns of the final LCP. With ``equilibrium=True`` (statics) the
        imbalance of the accepted state, f_int(sigma_new) - F - C_R R with f_int assembled
        from the updated stresses on the configuration at t, is kept in
        ``self._imbalance`` (generalized dofs; nonzero at the prescribed dofs: the
        reactions). ``deformation``, if given, is ``increment`` less rigid motions that K
        annihilates (:meth:`StaticAnalysis._deformation`): the reactions and the strains
        are taken from it, free of their round-off.

        Returns:
            The contact results, the generalized reactions at the prescribed dofs, and
            the plastic results (None without plasticity).
        """
        self.increment += 1
        self.load_factor = load_factor
        generalized = self.generalized
        reaction = np.zeros(self.num_dofs)
        strained = increment if deformation is None else deformation
        residual = internal + K @ strained - external - elements.C_R @ R
        plastic_results = None
        if self.plastic is not None:
            residual -= generalized.reduce_vector(self.plastic.internal_force(planes, multipliers))
        reaction[self.fixed] = residual[self.fixed]
        # stress: sigma_{t+dt} = sigma_t + D (eps(Delta U) - Delta eps^p) on the configuration
        # at t (the linear map T: a rigid body's increment has no strain)
        nodal = generalized.expand(increment)
        self._increment_function.x.array[:] = (
            nodal if deformation is None else generalized.expand(deformation)
        )
        for cells, expression in self._stress_expressions:
            self._stress_increment.interpolate(expression, cells0=cells)
        self.stress.x.array[:] += self._stress_increment.x.array
        if self.plastic is not None:
            self.plastic.correct_stress(self.stress, planes, multipliers)
            plastic_results = self.plastic.accept(
                nodal, planes, multipliers, lcp_solves=self._lcp_solves
            )
        if equilibrium:  # before the geometry moves: the stresses are on the configuration t
            accepted = generalized.reduce_vector(fem.assemble_vector(self._internal).array)
            self._imbalance = accepted - external
            if len(R):
                self._imbalance -= elements.C_R @ R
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
        tolerance: Relative out-of-balance force at which an increment is in equilibrium
            (also accepted, when that is higher: the round-off floor of the problem, see
            :meth:`_round_off_floor`; the value reached is ``result.out_of_balance``).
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
        from dda_fenicsx import _checks

        tolerance = _checks.positive_real(
            "tolerance", tolerance, hint="the relative out-of-balance force, e.g. 1e-11"
        )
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
        self._floating_fe = [
            body for body in model.bodies.values() if body.name in floating and body.kind == "fe"
        ]
        self._rigid_basis: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._first_stiffness: float | None = None
        self._previous_response: float | None = None
        self._mechanism_warned = False
        self._acting: np.ndarray | None = None
        # on the reference geometry (a collapse distorts the mesh)
        self._crossed_mesh = self._crossed_diagonal_mesh() if self.plastic is not None else True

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
            outcome = self._solve_increment(load_factor)
            if isinstance(outcome, IncrementResult):
                yield outcome
                continue
            failed, halvings, unresolved = load_factor, 0, False
            while limit_tolerance is not None:
                accepted = self.load_factor
                if abs(failed - accepted) <= limit_tolerance * abs(failed):
                    break  # the limit is bracketed
                if abs(failed) <= ZERO_BRACKET * abs(load_factor):
                    break  # no equilibrium even at load factor ~0
                trial = 0.5 * (accepted + failed)
                if halvings >= MAX_HALVINGS or trial in (accepted, failed):
                    unresolved = True  # the bound of the search, or no float in between
                    break
                halvings += 1
                attempt = self._solve_increment(trial)
                if isinstance(attempt, IncrementResult):
                    yield attempt
                else:
                    failed, outcome = trial, attempt
            self._report_limit(
                failed,
                *outcome,
                first_failed=load_factor,
                halvings=halvings,
                unresolved=unresolved,
            )
            return

    def run(self, load_factors: Sequence[float]) -> list[IncrementResult]:
        """Run all increments and return the accepted results (see :meth:`steps`)."""
        return list(self.steps(load_factors))

    def _solve_increment(
        self, load_factor: float, every_body: bool = False, inertia: float = 1.0
    ) -> IncrementResult | tuple:
        """Solve one increment.

        Args:
            load_factor: The increment's load factor.
            every_body: Give every body the pseudo-inertia, also those anchored by their
                supports (the retry of a plastic increment whose LCP has no solution).
            inertia: Factor on the pseudo-inertia c: RETRY_INERTIA in the retry of an
                increment whose LCP failed numerically (the converged answer does not
                depend on c, only the conditioning of the LCP and the convergence rate).

        Returns:
            Its result, or (pairs, flows, history, flowing plastic cells, cause) if no
            static equilibrium was found.
        """
        timings = dict.fromkeys(("assembly", "factorization", "schur", "lcp", "update"), 0.0)
        start = time.perf_counter()
        pairs, elements, K, external, internal = self._assemble(load_factor)
        K, internal = self._exact_rigid_modes(K, internal)
        self._rigid_basis = self._fe_rigid_modes()
        pseudo = self._pseudo_mass[every_body]
        if pseudo is not None:
            form, coefficient, names = pseudo
            self._scale_pseudo_inertia(pairs, coefficient, names)
            coefficient.x.array[:] *= inertia
            pseudo_mass = self.generalized.reduce(
                matrix_to_scipy(fem.assemble_matrix(form)).tocsr()
            )
        else:
            pseudo_mass = scipy.sparse.csr_matrix(K.shape)
        timings["assembly"] = time.perf_counter() - start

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
        pivots, history, lost, settled, cause = 0, [], False, 0, None
        bonded_now = np.array(
            [self._bonded.get(tuple(k), True) for k in pairs.key.tolist()], dtype=bool
        )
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
                system, correction, R, delta, multipliers, solution, spent = self._solve_coupled(
                    A, pairs, elements, system, out_of_balance[free], increment, basis, where
                )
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
                    return self._solve_increment(load_factor, every_body, RETRY_INERTIA)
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
            self._acting = R.copy() if len(R) else None
            # the forces on the bodies: the out-of-balance, the contact forces C_R R and the
            # plastic forces C_p Delta lambda; the correction is solved afresh for their sum
            # (small near equilibrium) rather than taken as A^{-1} r + (A^{-1} C_R) R, whose
            # two terms nearly cancel where c is small (a stiff block on a soft base:
            # relative errors of eps cond(A), 5e-5 of the load at E_block / E_base = 1e6)
            forces = out_of_balance.copy()
            if len(R):
                forces += elements.C_R @ R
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
                float(np.linalg.norm(elements.C_R @ R)),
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
                cells = self.plastic.plane_cell[system.planes[multipliers > 0]]
                flowing = int(np.unique(cells).size)
            return pairs, delta, history, flowing, cause

        start = time.perf_counter()
        previous_load_factor = self.load_factor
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
            f"error {lcp_error:.1e}  iterations {len(history)}  equilibrium "
            f"{equilibrium_residual:.1e}  {sum(timings.values()):.2f} s",
        )
        if plastic is not None:
            self._check_mechanism(previous_load_factor, load_factor, external, increment, plastic)
        return result

    def _solve_lcp(self, system, elements, force_free, increment, basis, where: str, acting=None):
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

    def _scale_pseudo_inertia(
        self, pairs: ContactPairs, coefficient: fem.Function, names: list[str]
    ) -> None:
        """Set c = PSEUDO_INERTIA * E_ref / area on the cells of the bodies ``names``.

        E_ref is the smallest Young's modulus among the body and the bodies it is in
        contact with, directly or through others (the connected part of the graph of the
        increment's pairs). A stiff block on a soft base thus gets a pseudo-mass scaled by
        the base it rests on: with c ~ E_block, each iteration would cut the out-of-balance
        only by c m / (c m + k_base) ~ 1.

        Args:
            pairs: The increment's contact pairs.
            coefficient: The DG0 coefficient of the pseudo-mass form (set in place).
            names: The bodies that get pseudo-inertia.
        """
        index_of_tag, count, group_of_body = self._contact_groups(pairs)
        modulus = np.array([body.material.E for body in self.model.bodies.values()])
        smallest = np.full(count, np.inf)
        np.minimum.at(smallest, group_of_body, modulus)
        reference = smallest[group_of_body]
        for name in names:
            body = self.model.bodies[name]
            E_ref = reference[index_of_tag[body.tag]]
            coefficient.x.array[body.cells] = PSEUDO_INERTIA * E_ref / self._body_area[name]

    def _check_mechanism(
        self, previous_load_factor, load_factor, external, increment, plastic
    ) -> None:
        """Warn when an accepted plastic increment responds like a collapse mechanism.

        Under load control the secant stiffness of an increment, k = ||dF|| / ||dU|| on
        the free dofs (dF the change of the loads), falls towards 0 at a collapse load.
        On a mesh that locks (constant-strain triangles not crossed-diagonal) the LCP
        may still be solvable past the exact limit: the increment is accepted with a
        displacement orders of magnitude larger than before. This warns (once) when k
        falls below MECHANISM_STIFFNESS times the first increment's k, or below
        MECHANISM_JUMP times the previous increment's, while cells flow. Increments with
        prescribed displacements are not judged (their loads need not change).
        """
        free = self.free
        if self._mechanism_warned or np.any(increment[self.fixed] != 0.0):
            return
        load_change = float(np.linalg.norm((external - self._loads(previous_load_factor))[free]))
        motion = float(np.linalg.norm(increment[free]))
        if load_change == 0.0 or motion == 0.0:
            return
        stiffness = load_change / motion
        previous = self._previous_response
        self._previous_response = stiffness
        if self._first_stiffness is None:
            self._first_stiffness = stiffness
            return
        flowing = int((plastic.zone == 2).sum())
        falls = stiffness < MECHANISM_STIFFNESS * self._first_stiffness
        jumps = previous is not None and stiffness < MECHANISM_JUMP * previous
        if not flowing or not (falls or jumps):
            return
        self._mechanism_warned = True
        advice = (
            ""
            if self._crossed_mesh
            else " The Mohr-Coulomb mesh is not crossed-diagonal: constant-strain triangles "
            "lock under plastic flow and can carry loads past the true limit; use a "
            "crossed-diagonal mesh (dda.geometry.strip_footing builds them)."
        )
        relative = stiffness / self._first_stiffness
        message = (
            f"increment {self.increment} (load factor {load_factor:.6g}) responds like a "
            f"collapse mechanism although its LCP was solved: {flowing} cells flow and its "
            f"stiffness ||dF|| / ||dU|| is {relative:.1e} of the first increment's"
            + (f" ({stiffness / previous:.1e} of the previous one's)" if previous else "")
            + f"; the load may be past the limit load.{advice}"
        )
        warnings.warn(message, UserWarning, stacklevel=4)
        if self.verbose:
            print(f"warning: {message}", flush=True)

    def _crossed_diagonal_mesh(self) -> bool:
        """True if the Mohr-Coulomb bodies' triangles are crossed-diagonal.

        In a crossed-diagonal mesh every quadrilateral is split by its two diagonals:
        its centre vertex has four triangles and its four neighbours lie pairwise on
        straight lines through it. The mesh is taken as crossed when such centres
        account for (4 each) at least 90 % of the cells.
        """
        from dda_fenicsx._compat import geometry_dofmap

        cells = [b.cells for b in self.model.bodies.values() if isinstance(b.material, MohrCoulomb)]
        if not cells:
            return True
        cells = np.concatenate(cells)
        triangles = geometry_dofmap(self.model.mesh)[cells][:, :3]
        x = self.model.mesh.geometry.x[:, :2]
        # the triangles around each vertex, grouped by vertex (a stable sort)
        vertex = triangles.ravel()
        order = np.argsort(vertex, kind="stable")
        count = np.bincount(vertex, minlength=len(x))
        start = np.concatenate([[0], np.cumsum(count)[:-1]])
        candidates = np.flatnonzero(count == 4)
        around = triangles[order[start[candidates, None] + np.arange(4)] // 3]  # (k, 4, 3)
        # the other two vertices of each of the four triangles; kept: four distinct ones
        others = np.sort(around[around != candidates[:, None, None]].reshape(-1, 8), axis=1)
        first = np.column_stack([np.ones(len(others), bool), np.diff(others, axis=1) != 0])
        four = first.sum(axis=1) == 4
        neighbours = others[four][first[four]].reshape(-1, 4)  # (k', 4) distinct neighbours
        arms = x[neighbours] - x[candidates[four], None, :]
        angles = np.sort(np.arctan2(arms[..., 1], arms[..., 0]), axis=1)
        opposite = np.abs(np.abs(angles[:, 2:] - angles[:, :2]) - np.pi) < 1e-6
        centres = int(opposite.all(axis=1).sum())
        return 4 * centres >= 0.9 * len(cells)

    def _fe_rigid_modes(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Orthonormal bases of the rigid motions of the floating FE bodies (current geometry).

        Returns:
            Per floating FE body: its generalized dofs (2n,), a (2n x 3) orthonormal
            basis Q of its translations and rotation about its centroid, and three of its
            dofs that hold these statically determinately (both components of the node
            farthest from the centroid, and of the node farthest from that one the
            component across the line joining them).
        """
        if not self._floating_fe:
            return []
        generalized = self.generalized
        position = np.full(self.num_nodal_dofs, -1, dtype=np.int64)
        position[generalized.fe_dofs] = np.arange(len(generalized.fe_dofs))
        coordinates = self.V.tabulate_dof_coordinates()[:, :2]
        bases = []
        for body in self._floating_fe:
            blocks = np.unique(self.V.dofmap.list[body.cells].ravel())
            x, modes = rigid_modes(coordinates[blocks])
            dofs = position[np.column_stack([2 * blocks, 2 * blocks + 1]).ravel()]
            first = int(np.argmax(np.linalg.norm(x, axis=1)))
            arm = x - x[first]
            second = int(np.argmax(np.linalg.norm(arm, axis=1)))
            across = 1 if abs(arm[second, 0]) >= abs(arm[second, 1]) else 0
            clamps = dofs[[2 * first, 2 * first + 1, 2 * second + across]]
            bases.append((dofs, np.linalg.qr(modes)[0], clamps))
        return bases

    def _rigid_mode_solver(self, K, pseudo_mass) -> RigidModeSolver | None:
        """The solver of A with the floating FE bodies' pseudo-inertia on their rigid modes.

        A = K + c Pi on those bodies, Pi = M Q (Q^T M Q)^{-1} Q^T M (rank 3; see
        :class:`~dda_fenicsx.condensation.RigidModeSolver`); their pseudo-mass c M (of
        the form) gives c M Q. Their blocks of A are K otherwise: the deformation modes
        are not perturbed by c, and the solves are as accurate as those of a supported
        body (with c M, the solves of an FE block 1e6 times stiffer than its base carry
        relative errors of eps cond(A) ~ 1e-4). Rigid bodies and DDA blocks keep c M (T^T
        M T, their rigid modes only); so does a floating FE body with prescribed dofs.

        Returns:
            The solver, or None when there is no such body (A is factorized as it is).
        """
        free = self.free
        position = np.full(self.num_dofs, -1, dtype=np.int64)
        position[free] = np.arange(len(free))
        bodies, split = [], np.zeros(self.num_dofs, dtype=bool)
        for dofs, Q, clamps in self._rigid_basis:
            if (position[dofs] < 0).any():
                continue
            inertia = np.asarray(pseudo_mass[dofs][:, dofs] @ Q)
            if not np.any(inertia):
                continue
            bodies.append(FloatingBody(position[dofs], Q, inertia, position[clamps]))
            split[dofs] = True
        if not bodies:
            return None
        mask = scipy.sparse.diags((~split).astype(float))
        A = (K + mask @ pseudo_mass @ mask).tocsr()
        return RigidModeSolver(A[free][:, free].tocsr(), bodies)

    def _deformation(self, increment: np.ndarray) -> np.ndarray:
        """The increment less the rigid motion of each floating FE body: K dU = K (dU - Q Q^T dU).

        A body's stiffness annihilates its rigid motions, so this changes K dU only by
        round-off: the eps |K| |Q Q^T dU| that the rigid motion of a stiff block (its
        settlement into a soft base, times its stiffness) would add, 2e-5 of the load
        for E_block / E_base = 1e9. The strains (the stress update) are taken from it too.
        The equilibrium iteration passes it the deformation accumulated from the split
        solves (:meth:`~dda_fenicsx.condensation.RigidModeSolver.solve_split`), not the
        increment: removing the rigid motion from the increment would leave its rounding
        errors, eps |Q Q^T dU| (a residual of 4e-6 at 1e9, 4e-9 at 1e6, measured).
        """
        if not self._rigid_basis:
            return increment
        result = increment.copy()
        for dofs, Q, _ in self._rigid_basis:
            result[dofs] -= Q @ (Q.T @ increment[dofs])
        return result

    def _exact_rigid_modes(self, K, internal):
        """Zero the rows and columns of K and f_int on rigid-body dofs (u0, v0, theta).

        The rigid motion of a rigid body or DDA block strains nothing, so these entries of
        T^T K T and T^T f_int vanish; computed, they are round-off of order eps E per
        unit motion, a spurious stiffness of the body's rigid modes. For a stiff block on
        a soft base (E_block / E_base = 1e9) it competes with the base's stiffness and
        spoils the contact forces (a base reaction off by 2e-7 of the weight).

        Returns:
            (K, f_int) with those entries zero (the same objects for FE bodies only).
        """
        if self.generalized.identity:
            return K, internal
        rigid = np.concatenate(
            [np.arange(body.offset, body.offset + 3) for body in self.generalized.reduced]
        )
        keep = np.ones(self.num_dofs)
        keep[rigid] = 0.0
        mask = scipy.sparse.diags(keep)
        internal = internal.copy()
        internal[rigid] = 0.0
        return (mask @ K @ mask).tocsr(), internal

    @staticmethod
    def _same_basis(active, system, before) -> bool:
        """True if an iteration had the LCP basis and system of the one ``before``."""
        _, previous_active, previous_system = before
        if system is not previous_system or (active is None) != (previous_active is None):
            return False
        return active is None or bool(np.array_equal(active, previous_active))

    def _extrapolate(self, increment, correction, active, system, last, strained=None) -> bool:
        """Aitken's extrapolation of the equilibrium iteration along its slowest mode.

        With the same LCP basis (the same stick, slip and open pairs and flowing planes)
        in two consecutive iterations, the pseudo-inertia iteration is affine, its error
        multiplied each time by B = (A_c)^{-1} c M_1 (A_c the condensed A), with
        eigenvalues c m / (c m + k) in [0, 1). Once one mode dominates (a soft rocking
        mode, a stiff block on a soft base), the corrections decrease geometrically,
        d_k = rho d_{k-1}, and the rest of the series is sum_{j>k} d_j = rho / (1 - rho)
        d_k: it is added to the increment (in place). The answer is the fixed point
        still (the next iteration measures its out-of-balance; a changed basis is
        corrected by the next LCP); only the number of iterations changes. A plateau
        (rho ~ 1: no static equilibrium) is not extrapolated.

        Args:
            increment: The increment's generalized displacement (updated in place).
            correction: d_k on the free dofs.
            active: The LCP basis of d_k (None: no LCP).
            system: The condensed system of d_k.
            last: (d_{k-1}, its basis, its system), or None.
            strained: (the increment's deformation, that of d_k), the first extrapolated
                alike (in place), or None.

        Returns:
            True if the increment was extrapolated.
        """
        if last is None or not self._same_basis(active, system, last):
            return False
        previous = last[0]
        norms = float(np.linalg.norm(correction)) * float(np.linalg.norm(previous))
        if norms == 0.0:
            return False
        rho = float(correction @ previous) / float(previous @ previous)
        if float(correction @ previous) / norms < EXTRAPOLATION_ALIGNMENT or not (
            0.0 < rho <= 1.0 - 1e-6
        ):
            return False
        increment[self.free] += rho / (1.0 - rho) * correction
        if strained is not None:
            strained[0][self.free] += rho / (1.0 - rho) * strained[1]
        return True

    def _round_off_floor(self, absolute_K, increment, external, internal, elements, R, scale):
        """The relative out-of-balance that round-off alone leaves in an increment.

        The out-of-balance F - f_int - K dU is computed with rounding errors bounded by
        gamma_n (|F| + |f_int| + |K| |dU| + |C_R| |R|), gamma_n = n eps (n the largest
        number of entries in a row of K, eps the machine epsilon; Higham, Accuracy and
        Stability of Numerical Algorithms, eq. 3.5), and a backward-stable solve adds
        errors of the same form. Where |K| |dU| exceeds the loads by orders of magnitude
        (a stiff FE block on a soft base: its rigid motion times its stiffness), this
        floor exceeds any fixed tolerance. ``increment`` is the deformation (the rigid
        motions of floating FE bodies apart, see :meth:`_deformation`): with the rigid
        settlement of a stiff FE block in |dU| the bound would be eps E_block times it,
        2e-6 of the load at E_block / E_base = 1e9, where the split solves
        (RigidModeSolver) reach 2.5e-14. Measured plateau: 1e-12 under a bound of 5e-11
        (graded Hertz mesh, 100:1).

        Returns:
            gamma_n || (|F| + |f_int| + |K| |dU| + |C_R| |R|) on the free dofs || / scale.
        """
        free = self.free
        rows = int(np.diff(absolute_K.indptr).max()) if absolute_K.nnz else 1
        gamma = rows * np.finfo(float).eps
        magnitude = np.abs(external) + np.abs(internal) + absolute_K @ np.abs(increment)
        if len(R):
            magnitude += abs(elements.C_R) @ np.abs(R)
        return float(gamma * np.linalg.norm(magnitude[free]) / scale)

    def _report_limit(
        self,
        load_factor,
        pairs,
        delta,
        history,
        flowing,
        cause,
        *,
        first_failed: float | None = None,
        halvings: int = 0,
        unresolved: bool = False,
    ) -> None:
        """Set :attr:`limit` from the failed increment at ``load_factor`` (and print it).

        Args:
            load_factor: The smallest failed load factor of the search.
            pairs: The pairs of that failed increment.
            delta: Its contact flows (empty if its LCP had no solution).
            history: Its relative out-of-balance force per equilibrium iteration.
            flowing: Its number of plastically flowing cells.
            cause: Why it failed, if not the out-of-balance (e.g. a Lemke ray), or None.
            first_failed: The load factor whose failure started the search.
            halvings: How many times the load step was halved.
            unresolved: The search stopped (:data:`MAX_HALVINGS`, or no load factor
                between the bracket's ends) before the bracket reached ``limit_tolerance``.
        """
        first_failed = load_factor if first_failed is None else first_failed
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
            if history
            else "no equilibrium iteration ran"
        )
        headline = "limit load reached" if flowing or cause else "equilibrium lost"
        if last is not None:
            message = (
                f"{headline} at load factor {load_factor:.6g}: {described}. "
                f"No static equilibrium exists there ({evidence}); the last "
                f"accepted load factor is {last:.6g}"
            )
            if unresolved:
                message += (
                    f" (the search stopped after {halvings} halvings of the load step, with "
                    f"the limit bracketed to {abs(load_factor - last) / abs(load_factor):.1e} "
                    "relative, not to limit_tolerance)"
                )
        elif halvings == 0:  # the first increment failed, no search (or at load factor 0)
            message = (
                f"the first increment (load factor {load_factor:.6g}) has no static "
                f"equilibrium: {described} ({evidence}). No load factor was accepted: check "
                f"the supports, the joints' strengths and the dead loads (gravity, and "
                "tractions with scaled=False, act in full at every load factor)"
            )
        else:
            message = (
                f"the first increment (load factor {first_failed:.6g}) has no static "
                f"equilibrium, nor has any of {halvings} smaller load factors down to "
                f"{load_factor:.3g}: no equilibrium even at load factor ~0 ({described}; "
                f"{evidence}). No load factor was accepted: check the supports, the gravity "
                "and the dead loads (gravity acts in full at every load factor unless "
                "model.gravity(..., scaled=True); so do tractions with scaled=False)"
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
