"""Elasto-plastic generalized elements: Mohr-Coulomb yield planes in the LCP.

The method is that of docs/method.md, sections 3 (yield planes, flow rule, plastic
points), 5.2 (the increment equations) and 6.1 (the condensation).

The plastic unknowns of a :class:`~dda_fenicsx.MohrCoulomb` body live at its plastic
points (``plastic_points`` of :class:`~dda_fenicsx.Model`). With ``"quadrature"`` (the
default) they are the points of the Gauss rule of degree 2 (p - 1), which integrates
the stiffness exactly: for P1 the centroid (one point per cell: the stress of the
constant strain), for P2 the 3 points of the degree-2 rule, each with its own stress,
plastic strain and multipliers, as in return-mapping P2 codes. With ``"cell"`` a P2 cell
has one point with the stress of its element-average strain E_e = int B dx / |e| (the
P2-P0 element: quadratic displacements, constant plastic strain). For P2 with Gauss
points the (linear, DG1) stress field written to the results takes each point's stress
at that point. Constant-strain P1 triangles lock under isochoric plastic flow
(Nagtegaal, Parks & Rice 1974) unless the mesh is crossed-diagonal; P2-P0 locks too on
unstructured meshes (at collapse the elastic strain inside a cell must vanish), so limit
loads with them need crossed-diagonal meshes (:func:`dda_fenicsx.geometry.strip_footing`;
docs/implementation.md has the measurements).

Per point p the linearized yield surface has N planes f_k = a_k . sigma - r_k
(:meth:`~dda_fenicsx.MohrCoulomb.yield_planes`). The increment of plastic
strain is Delta eps^p_p = sum_k b_k Delta lambda_k, with the plastic
multipliers Delta lambda_k as LCP unknowns beside the contact flows. The
increment equations (16a, 16e-f) become

    A Delta U - C_p Delta lambda - C_R R = F,
    w_p = r - a . sigma_t - Y Delta U + H_p Delta lambda >= 0,  Delta lambda >= 0,
    w_p . Delta lambda = 0,

with C_p = sum_p w_p B_p^T D b (the plastic coupling), Y = a^T D B_p (the yield
rate of the displacements) and H_p = a^T D b per point, w_p the point's weight (its
quadrature weight times the cell's Jacobian; |e| for one point per cell) and B_p the
strain at the point (E_e for one point per cell), all from the UFL form
:func:`~dda_fenicsx.elements.average_stress_form` (assembled with DG0 or with a quadrature
element).

Candidate set. Only planes near yield enter the LCP: of the points whose
stress at the start of the increment is within ``margin`` of yield (relative
to the local strength cos(pi/N) R(m)), the planes within 1 - cos(2 pi / N) of
the critical one (at the current stress, and at the stress a repeat of the
last increment's change would give), and the planes that flowed in the
previous increment. After each solve every plane of every point is checked on
the new stress; if one outside the set is violated, it and the planes near
yield at the new stress join the set and the increment is solved again
(warm-started), so no increment is accepted with a point outside its yield
surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import basix
import basix.ufl
import numpy as np
import numpy.typing as npt
import scipy.sparse
import ufl
from dolfinx import fem

from dda_fenicsx._compat import assemble_rectangular_matrix
from dda_fenicsx.elements import average_stress_form
from dda_fenicsx.materials import MohrCoulomb

CANDIDATE_MARGIN = 0.05
"""A cell's planes enter the LCP when its largest f_k >= -CANDIDATE_MARGIN times its strength
scale (see :meth:`PlasticCells.near_yield`)."""

YIELD_TOLERANCE = 1e-9
"""Largest accepted yield function value, relative to the cell's strength scale."""


@dataclass(eq=False)
class PlasticOperators:
    """The candidate yield planes of one increment and their operators (eq. 16a, 16e-f).

    Attributes:
        planes: (m,) global ids of the candidate planes, sorted (a cell's planes together).
        Y: (m x N) yield rate, row k = a_k^T D E_e: the change of f_k per displacement dof.
        C_p: (N x m) plastic coupling, column k = |e| E_e^T D b_k.
        H_p: (m x m) block-diagonal a_k^T D b_l for the planes k, l of one cell.
        margin: (m,) -f_k(sigma_t) = r_k - a_k . sigma_t at the start of the increment.
        points: (m,) the plastic point of each plane (None if not known).
    """

    planes: npt.NDArray[np.integer]
    Y: scipy.sparse.csr_matrix
    C_p: scipy.sparse.csc_matrix
    H_p: scipy.sparse.csr_matrix
    margin: npt.NDArray[np.float64]
    points: npt.NDArray[np.integer] | None = None

    def __len__(self) -> int:
        return int(self.planes.size)


@dataclass(eq=False)
class PlasticResults:
    """The plastic state of the Mohr-Coulomb cells at the end of an increment.

    With ``points_per_cell`` > 1 (P2 bodies with their Gauss points as plastic points,
    see ``plastic_points`` of :class:`~dda_fenicsx.Model`) every array has a row per
    point; :meth:`per_cell` reduces them to one value per cell.

    Attributes:
        cells: (n,) mesh cell index of each plastic point (the points of a cell consecutive).
        multipliers: (n, N) plastic multipliers Delta lambda_k of the increment (0 for
            planes not in the LCP; N the largest number of planes of a body).
        plastic_strain: (n, 3) accumulated plastic strain (eps_x, eps_y, gamma_xy).
        equivalent_plastic_strain: (n,) accumulated sum of sqrt(2/3 de:de), de the
            deviatoric part of the plane-strain plastic strain increment (eps_z = 0).
        zone: (n,) 0 elastic so far, 1 yielded in an earlier increment, 2 yielding now.
        cell_stress: (n, 3) stress (sigma_x, sigma_y, tau_xy) of the yield check: at the
            point, or the stress of the cell-average strain.
        yield_value: (n,) largest f_k of the point divided by its strength scale (<= tolerance).
        candidate_planes: Number of planes in the LCP of the increment.
        total_planes: Number of planes of all plastic cells (the LCP size without the
            candidate set).
        lcp_solves: LCP solves of the increment (the candidate set grows between them).
        points_per_cell: Plastic points per cell (1, or 3 for P2 bodies' Gauss points).
    """

    cells: npt.NDArray[np.integer]
    multipliers: npt.NDArray[np.float64]
    plastic_strain: npt.NDArray[np.float64]
    equivalent_plastic_strain: npt.NDArray[np.float64]
    zone: npt.NDArray[np.int8]
    cell_stress: npt.NDArray[np.float64]
    yield_value: npt.NDArray[np.float64]
    candidate_planes: int
    total_planes: int
    lcp_solves: int = 1
    points_per_cell: int = 1

    def per_cell(
        self, values: npt.NDArray, reduction: str = "mean"
    ) -> tuple[npt.NDArray[np.integer], npt.NDArray]:
        """Reduce a per-point array (e.g. ``zone``) to one value per cell.

        Args:
            values: (n, ...) an array with a row per plastic point.
            reduction: ``"mean"`` (with the rule's equal weights, the cell average),
                ``"max"`` or ``"sum"`` over a cell's points.

        Returns:
            The mesh cells and their values, (cells,) and (cells, ...).
        """
        if reduction not in ("mean", "max", "sum"):
            raise ValueError(f"reduction must be 'mean', 'max' or 'sum', got {reduction!r}")
        values = np.asarray(values)
        per_cell = self.points_per_cell
        grouped = values.reshape(-1, per_cell, *values.shape[1:])
        if reduction == "max":
            reduced = grouped.max(axis=1)
        else:
            reduced = grouped.sum(axis=1) / (per_cell if reduction == "mean" else 1)
        return self.cells[::per_cell], reduced


@dataclass(eq=False)
class PlasticState:
    """The state of the Mohr-Coulomb cells after an accepted increment (per plastic point).

    Attributes:
        cell_stress: (n, 3) cell stresses (sigma_x, sigma_y, tau_xy).
        plastic_strain: (n, 3) accumulated plastic strains.
        equivalent_plastic_strain: (n,) accumulated equivalent plastic strain.
        yielded: (n,) True for cells that have flowed.
        flowing: Ids of the planes that flowed in the last increment.
        stress_change: (n, 3) the last increment's stress change (candidate planes).
    """

    cell_stress: npt.NDArray[np.float64]
    plastic_strain: npt.NDArray[np.float64]
    equivalent_plastic_strain: npt.NDArray[np.float64]
    yielded: npt.NDArray[np.bool_]
    flowing: npt.NDArray[np.integer]
    stress_change: npt.NDArray[np.float64]

    def copy(self) -> PlasticState:
        """Return a copy sharing no array with this state."""
        return PlasticState(**{name: value.copy() for name, value in vars(self).items()})


class PlasticCells:
    """Yield planes, operators and plastic state of a model's Mohr-Coulomb cells.

    The state arrays (``cell_stress``, ``plastic_strain``, ...) and the planes' "cells"
    (``plane_cell``) are per plastic point: a cell, or one of the 3 Gauss points of a P2
    cell (see the module docstring).

    Args:
        model: The model; the cells of its :class:`~dda_fenicsx.MohrCoulomb` bodies are
            plastic.
        function_space: The displacement space.

    Attributes:
        use_candidates: False puts every plane of every cell in the LCP (for comparison).
        margin: Candidate margin (see :data:`CANDIDATE_MARGIN`).
        tolerance: Yield tolerance (see :data:`YIELD_TOLERANCE`).
    """

    def __init__(self, model, function_space: fem.FunctionSpace) -> None:
        bodies = [b for b in model.bodies.values() if isinstance(b.material, MohrCoulomb)]
        if not bodies:
            raise ValueError("the model has no MohrCoulomb body")
        mesh = model.mesh
        mesh_cells = np.concatenate([b.cells for b in bodies]).astype(np.int32)
        quadrature = model.degree == 2 and model.plastic_points == "quadrature"
        self.points_per_cell = 3 if quadrature else 1
        """Plastic points per cell: 3 (the degree-2 Gauss points of a P2 cell) or 1."""
        per_cell = self.points_per_cell
        self.cells = np.repeat(mesh_cells, per_cell)
        """(n,) the mesh cell of each plastic point (a cell's points consecutive)."""
        count = len(self.cells)
        # UFL: row block p of P is w_p D B(x_p) (a point's weight times the stress of the
        # strain there); one point per cell: |e| D E_e, the cell-average strain's stress
        if quadrature:
            triangle = basix.CellType.triangle
            points, _ = basix.make_quadrature(triangle, 2)
            self._reference_points: npt.NDArray[np.float64] = np.asarray(points, dtype=float)
            Q = fem.functionspace(mesh, basix.ufl.quadrature_element(triangle, (3,), degree=2))
            Q0 = fem.functionspace(mesh, basix.ufl.quadrature_element(triangle, (), degree=2))
            degree: int | None = 2
        else:
            Q = fem.functionspace(mesh, ("DG", 0, (3,)))
            Q0 = fem.functionspace(mesh, ("DG", 0))
            self._reference_points = np.full((1, 2), 1.0 / 3.0)  # the centroid
            degree = None
        u, q = ufl.TrialFunction(function_space), ufl.TestFunction(Q)
        forms = [
            average_stress_form(u, q, b.material, model.measure(b.tag, quadrature_degree=degree))
            for b in bodies
        ]
        self._average_stress = fem.form(sum(forms[1:], start=forms[0]))
        point_dof = Q.dofmap.list[mesh_cells].ravel().astype(np.int64)
        self._rows = (3 * point_dof[:, None] + np.arange(3)).ravel()
        self._weight = fem.form(ufl.TestFunction(Q0) * model.measure(quadrature_degree=degree))
        self._weight_dofs = Q0.dofmap.list[mesh_cells].ravel()
        self.assemble()
        # planes, flattened: the planes of plastic point p are offsets[p]:offsets[p + 1]
        a_rows, b_rows, r_rows, counts, D = [], [], [], [], []
        for body in bodies:
            a, b, r = body.material.yield_planes()
            points = len(body.cells) * per_cell
            a_rows.append(np.tile(a, (points, 1)))
            b_rows.append(np.tile(b, (points, 1)))
            r_rows.append(np.tile(r, points))
            counts.append(np.full(points, len(r)))
            D.append(np.broadcast_to(body.material.matrix(), (points, 3, 3)))
        self.a = np.vstack(a_rows)
        self.b = np.vstack(b_rows)
        self.r = np.concatenate(r_rows)
        self.D = np.concatenate(D)  # (n, 3, 3)
        counts_array = np.concatenate(counts)
        self.offsets = np.concatenate([[0], np.cumsum(counts_array)]).astype(np.int64)
        self.plane_cell = np.repeat(np.arange(count), counts_array)
        """The plastic point of each plane."""
        self.max_planes = int(counts_array.max())
        # plastic state
        self.cell_stress = np.zeros((count, 3))
        self.plastic_strain = np.zeros((count, 3))
        self.equivalent_plastic_strain = np.zeros(count)
        self.yielded = np.zeros(count, dtype=bool)
        self._flowing: npt.NDArray[np.integer] = np.zeros(0, dtype=np.int64)
        self._stress_change = np.zeros((count, 3))  # of the last accepted increment
        self.use_candidates = True
        self.margin = CANDIDATE_MARGIN
        self.tolerance = YIELD_TOLERANCE
        strength = np.array([b.material.cohesion for b in bodies])
        self._floor = 1e-6 * max(float(strength.max()), 1.0)
        # f_k - f_critical of the neighbouring plane at a face centre, relative: 1 - cos(2 pi/N)
        planes_of = np.repeat(counts_array, counts_array)
        self._plane_spread = 1.0 - np.cos(2.0 * np.pi / planes_of)

    def assemble(self) -> None:
        """Assemble P (row block p: w_p D B(x_p)) and the point weights on the current geometry."""
        self.P = assemble_rectangular_matrix(self._average_stress)[self._rows].tocsr()
        self.weight = fem.assemble_vector(self._weight).array[self._weight_dofs].copy()
        """(n,) each plastic point's weight: its quadrature weight times the cell's
        Jacobian (a cell's area with one point per cell)."""

    @property
    def total_planes(self) -> int:
        """Number of yield planes of all plastic cells."""
        return int(self.r.size)

    @property
    def state(self) -> PlasticState:
        """A copy of the plastic state (what an accepted increment changes)."""
        return PlasticState(
            cell_stress=self.cell_stress.copy(),
            plastic_strain=self.plastic_strain.copy(),
            equivalent_plastic_strain=self.equivalent_plastic_strain.copy(),
            yielded=self.yielded.copy(),
            flowing=self._flowing.copy(),
            stress_change=self._stress_change.copy(),
        )

    @state.setter
    def state(self, state: PlasticState) -> None:
        """Take over a plastic state (of an analysis of the same model)."""
        self.cell_stress = state.cell_stress.copy()
        self.plastic_strain = state.plastic_strain.copy()
        self.equivalent_plastic_strain = state.equivalent_plastic_strain.copy()
        self.yielded = state.yielded.copy()
        self._flowing = state.flowing.copy()
        self._stress_change = state.stress_change.copy()

    # -- yield functions ---------------------------------------------------
    def yield_values(self, cell_stress: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return f_k = a_k . sigma_e - r_k for every plane of every cell."""
        return np.einsum("kj,kj->k", self.a, cell_stress[self.plane_cell]) - self.r

    def strength_scale(self, cell_stress: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Per plane the local strength cos(pi/N) R(m), the scale of tolerance and margin.

        R(m) = c cos(phi) - m sin(phi), m the cell's mean in-plane stress; a small floor
        (1e-6 of the largest cohesion, at least 1e-6 Pa) keeps it positive at the apex.
        """
        mean = 0.5 * (cell_stress[:, 0] + cell_stress[:, 1])[self.plane_cell]
        strength = self.r - (self.a[:, 0] + self.a[:, 1]) * mean
        return np.maximum(strength, 0.0) + self._floor

    def near_yield(self, cell_stress: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Boolean mask of the planes near yield at the given cell stresses.

        A cell is near yield when its largest f_k is within ``margin`` of its strength
        scale; its planes within 1 - cos(2 pi / N) of that one (the neighbours of a
        face it is on) are near.
        """
        values = self.yield_values(cell_stress) / self.strength_scale(cell_stress)
        critical = np.full(len(self.cells), -np.inf)
        np.maximum.at(critical, self.plane_cell, values)
        near = (critical >= -self.margin)[self.plane_cell]
        near &= values >= critical[self.plane_cell] - self._plane_spread
        return near

    def candidates(self) -> npt.NDArray[np.integer]:
        """Return the planes that enter the next increment's LCP (sorted global ids).

        They are the planes near yield at the current stress and at the stress a repeat
        of the last increment's change would give, and the planes that flowed last.
        """
        if not self.use_candidates:
            return np.arange(self.total_planes)
        # near yield now, or after a repeat of the last increment's stress change (the
        # cells that a monotonic load brings to yield next)
        near = self.near_yield(self.cell_stress)
        near |= self.near_yield(self.cell_stress + self._stress_change)
        near[self._flowing] = True
        return np.flatnonzero(near)

    # -- operators -----------------------------------------------------------
    def operators(self, planes: npt.NDArray[np.integer]) -> PlasticOperators:
        """Return Y, C_p, H_p and the margins of the given planes (eq. 16a, 16e)."""
        planes = np.asarray(planes, dtype=np.int64)
        m = planes.size
        cell = self.plane_cell[planes]
        rows = np.repeat(np.arange(m), 3)
        cols = (3 * cell[:, None] + np.arange(3)).ravel()
        shape = (m, 3 * len(self.cells))
        selector_a = scipy.sparse.csr_matrix(
            ((self.a[planes] / self.weight[cell][:, None]).ravel(), (rows, cols)), shape=shape
        )
        selector_b = scipy.sparse.csr_matrix((self.b[planes].ravel(), (rows, cols)), shape=shape)
        Y = (selector_a @ self.P).tocsr()
        C_p = (self.P.T @ selector_b.T).tocsc()
        # a_k^T D b_l for the planes k, l of one cell
        first = np.flatnonzero(np.r_[True, cell[1:] != cell[:-1]]) if m else np.zeros(0, int)
        bounds = np.r_[first, m]
        h_rows, h_cols, h_vals = [], [], []
        for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
            k = np.arange(start, stop)
            block = self.a[planes[k]] @ self.D[cell[start]] @ self.b[planes[k]].T
            h_rows.append(np.repeat(k, k.size))
            h_cols.append(np.tile(k, k.size))
            h_vals.append(block.ravel())
        H_p = scipy.sparse.csr_matrix(
            (
                np.concatenate(h_vals) if h_vals else np.zeros(0),
                (
                    np.concatenate(h_rows) if h_rows else np.zeros(0, int),
                    np.concatenate(h_cols) if h_cols else np.zeros(0, int),
                ),
            ),
            shape=(m, m),
        )
        margin = -self.yield_values(self.cell_stress)[planes]
        return PlasticOperators(planes, Y, C_p, H_p, margin, cell)

    # -- states ----------------------------------------------------------------
    def plastic_strain_increment(
        self, planes: npt.NDArray[np.integer], multipliers: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """Return Delta eps^p_e = sum_k b_k Delta lambda_k per cell, (n, 3)."""
        increment = np.zeros((len(self.cells), 3))
        np.add.at(increment, self.plane_cell[planes], self.b[planes] * multipliers[:, None])
        return increment

    def plastic_stress(
        self, planes: npt.NDArray[np.integer], multipliers: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """Return D Delta eps^p_e per cell, (n, 3): the stress the plastic flow relaxes."""
        return np.einsum("eij,ej->ei", self.D, self.plastic_strain_increment(planes, multipliers))

    def stress_after(
        self,
        displacement_increment: npt.NDArray[np.float64],
        planes: npt.NDArray[np.integer],
        multipliers: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]:
        """Return the cell-average stress sigma_t + D (E_e Delta U - Delta eps^p_e), (n, 3)."""
        elastic = (self.P @ displacement_increment).reshape(-1, 3) / self.weight[:, None]
        return self.cell_stress + elastic - self.plastic_stress(planes, multipliers)

    def violations(
        self,
        displacement_increment: npt.NDArray[np.float64],
        planes: npt.NDArray[np.integer],
        multipliers: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.integer]:
        """Return the planes to add to the candidate set after a solve (empty: none).

        If some plane outside the set is violated by the solution, the planes near yield
        at the solution's stress join it too, so that the set grows in few rounds.
        """
        stress = self.stress_after(displacement_increment, planes, multipliers)
        violated = self.yield_values(stress) > self.tolerance * self.strength_scale(stress)
        violated[planes] = False
        if not violated.any():
            return np.zeros(0, dtype=np.int64)
        violated |= self.near_yield(stress)
        violated[planes] = False
        return np.flatnonzero(violated)

    def internal_force(
        self, planes: npt.NDArray[np.integer], multipliers: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """Return C_p Delta lambda, the nodal forces of the plastic strain increment."""
        plastic = self.plastic_strain_increment(planes, multipliers)
        return self.P.T @ plastic.ravel()

    def accept(
        self,
        displacement_increment: npt.NDArray[np.float64],
        planes: npt.NDArray[np.integer],
        multipliers: npt.NDArray[np.float64],
        lcp_solves: int = 1,
    ) -> PlasticResults:
        """Update the plastic state with an accepted increment and return its results.

        Args:
            displacement_increment: Delta U of the increment (all dofs).
            planes: The candidate planes of the increment's last LCP.
            multipliers: Their plastic multipliers.
            lcp_solves: LCP solves the increment took (recorded in the results).

        Returns:
            The :class:`PlasticResults` of the increment.
        """
        stress = self.stress_after(displacement_increment, planes, multipliers)
        increment = self.plastic_strain_increment(planes, multipliers)
        volumetric = (increment[:, 0] + increment[:, 1]) / 3.0
        deviatoric = (
            (increment[:, 0] - volumetric) ** 2
            + (increment[:, 1] - volumetric) ** 2
            + volumetric**2
            + 0.5 * increment[:, 2] ** 2
        )
        scale = self.strength_scale(stress)
        flowing_planes = planes[multipliers > 1e-10 * multipliers.max(initial=0.0)]
        now = np.zeros(len(self.cells), dtype=bool)
        now[self.plane_cell[flowing_planes]] = True
        zone = np.where(now, 2, np.where(self.yielded, 1, 0)).astype(np.int8)
        self._stress_change = stress - self.cell_stress
        self.cell_stress = stress
        self.plastic_strain += increment
        self.equivalent_plastic_strain += np.sqrt(2.0 / 3.0 * deviatoric)
        self.yielded |= now
        self._flowing = flowing_planes
        table = np.zeros((len(self.cells), self.max_planes))
        local = planes - self.offsets[self.plane_cell[planes]]
        table[self.plane_cell[planes], local] = multipliers
        ratio = self.yield_values(stress) / scale
        largest = np.full(len(self.cells), -np.inf)
        np.maximum.at(largest, self.plane_cell, ratio)
        return PlasticResults(
            cells=self.cells.copy(),
            multipliers=table,
            plastic_strain=self.plastic_strain.copy(),
            equivalent_plastic_strain=self.equivalent_plastic_strain.copy(),
            zone=zone,
            cell_stress=stress.copy(),
            yield_value=largest,
            candidate_planes=int(planes.size),
            total_planes=self.total_planes,
            lcp_solves=int(lcp_solves),
            points_per_cell=self.points_per_cell,
        )

    def correct_stress(
        self,
        stress: fem.Function,
        planes: npt.NDArray[np.integer],
        multipliers: npt.NDArray[np.float64],
    ) -> None:
        """Subtract the plastic stress D Delta eps^p from the stress field.

        With one point per cell the cell's correction is constant. With the 3 Gauss
        points of a P2 cell the correction of the (linear, DG1) stress field is the
        linear field through the 3 points' corrections, so that the field at each point
        is that point's stress.
        """
        plastic = self.plastic_stress(planes, multipliers)
        tensor = np.column_stack([plastic[:, 0], plastic[:, 2], plastic[:, 2], plastic[:, 1]])
        space = stress.function_space
        per_cell = self.points_per_cell
        mesh_cells = self.cells[::per_cell]
        dofs = space.dofmap.list[mesh_cells]  # (cells, dofs per cell)
        block = space.dofmap.bs
        index = (block * dofs[:, :, None] + np.arange(block)).reshape(len(mesh_cells), -1)
        if per_cell == 1:
            values = np.repeat(tensor[:, None, :], dofs.shape[1], axis=1)
        else:
            # the field's basis at the points: values at the points = basis @ nodal values
            table = np.asarray(space.element.basix_element.tabulate(0, self._reference_points))
            to_nodes = np.linalg.inv(table[0, :, :, 0])  # (nodes, points)
            corrections = tensor.reshape(len(mesh_cells), per_cell, 4)
            values = np.einsum("vq,cqj->cvj", to_nodes, corrections)
        stress.x.array[index.ravel()] -= values.reshape(len(mesh_cells), -1).ravel()
