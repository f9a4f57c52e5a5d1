"""Elasto-plastic generalized elements: Mohr-Coulomb yield planes in the LCP.

The method is that of docs/method.md, sections 3 (yield planes, flow rule, one stress
per cell), 5.2 (the increment equations) and 6.1 (the condensation).

Each cell of a :class:`~dda_fenicsx.MohrCoulomb` body carries one stress for
plasticity, the stress of its element-average strain (the paper's E_e =
int B dx / |e|, exact for P1), and one plastic strain increment, constant
over the cell. For P2 bodies this is the P2-P0 element: quadratic
displacements with cell-average (constant) plastic strain. The yield check
uses the cell-average stress; the stress field written to the results stays
the full (linear, for P2) field. Constant-strain P1 triangles lock under
isochoric plastic flow (Nagtegaal, Parks & Rice 1974) unless the mesh is
crossed-diagonal; P2-P0 locks too on unstructured meshes (at collapse the
elastic strain inside a cell must vanish), so limit loads need
crossed-diagonal meshes (:func:`dda_fenicsx.geometry.strip_footing`), with P1
or P2 (docs/implementation.md has the measurements).

Per cell the linearized yield surface has N planes f_k = a_k . sigma - r_k
(:meth:`~dda_fenicsx.MohrCoulomb.yield_planes`). The increment of plastic
strain is Delta eps^p_e = sum_k b_k Delta lambda_k, with the plastic
multipliers Delta lambda_k as LCP unknowns beside the contact flows. The
increment equations (16a, 16e-f) become

    A Delta U - C_p Delta lambda - C_R R = F,
    w_p = r - a . sigma_t - Y Delta U + H_p Delta lambda >= 0,  Delta lambda >= 0,
    w_p . Delta lambda = 0,

with C_p = sum_e |e| E_e^T D b (the plastic coupling), Y = a^T D E_e (the yield
rate of the displacements) and H_p = a^T D b per cell, all from the UFL form
:func:`~dda_fenicsx.elements.average_stress_form`.

Candidate set. Only planes near yield enter the LCP: of the cells whose
stress at the start of the increment is within ``margin`` of yield (relative
to the local strength cos(pi/N) R(m)), the planes within 1 - cos(2 pi / N) of
the critical one (at the current stress, and at the stress a repeat of the
last increment's change would give), and the planes that flowed in the
previous increment. After each solve every plane of every cell is checked on
the new stress; if one outside the set is violated, it and the planes near
yield at the new stress join the set and the increment is solved again
(warm-started), so no increment is accepted with a cell outside its yield
surface.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    """

    planes: npt.NDArray[np.integer]
    Y: scipy.sparse.csr_matrix
    C_p: scipy.sparse.csc_matrix
    H_p: scipy.sparse.csr_matrix
    margin: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.planes.size)


@dataclass(eq=False)
class PlasticResults:
    """The plastic state of the Mohr-Coulomb cells at the end of an increment.

    Attributes:
        cells: (n,) mesh cell indices of the plastic cells.
        multipliers: (n, N) plastic multipliers Delta lambda_k of the increment (0 for
            planes not in the LCP; N the largest number of planes of a body).
        plastic_strain: (n, 3) accumulated plastic strain (eps_x, eps_y, gamma_xy).
        equivalent_plastic_strain: (n,) accumulated sum of sqrt(2/3 de:de), de the
            deviatoric part of the plane-strain plastic strain increment (eps_z = 0).
        zone: (n,) 0 elastic so far, 1 yielded in an earlier increment, 2 yielding now.
        cell_stress: (n, 3) cell-average stress (sigma_x, sigma_y, tau_xy) used by the
            yield check.
        yield_value: (n,) largest f_k of the cell divided by its strength scale (<= tolerance).
        candidate_planes: Number of planes in the LCP of the increment.
        total_planes: Number of planes of all plastic cells (the LCP size without the
            candidate set).
        lcp_solves: LCP solves of the increment (the candidate set grows between them).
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


@dataclass(eq=False)
class PlasticState:
    """The state of the Mohr-Coulomb cells after an accepted increment (per plastic cell).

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
        self.cells = np.concatenate([b.cells for b in bodies]).astype(np.int32)
        count = len(self.cells)
        # UFL: row block e of P is |e| D E_e (the cell's area times its average-strain stress)
        Q = fem.functionspace(mesh, ("DG", 0, (3,)))
        u, q = ufl.TrialFunction(function_space), ufl.TestFunction(Q)
        forms = [average_stress_form(u, q, b.material, model.measure(b.tag)) for b in bodies]
        self._average_stress = fem.form(sum(forms[1:], start=forms[0]))
        cell_dof = Q.dofmap.list[self.cells, 0].astype(np.int64)
        self._rows = (3 * cell_dof[:, None] + np.arange(3)).ravel()
        Q0 = fem.functionspace(mesh, ("DG", 0))
        self._area = fem.form(ufl.TestFunction(Q0) * model.measure())
        self._area_dofs = Q0.dofmap.list[self.cells, 0]
        self.assemble()
        # planes, flattened: the planes of plastic cell e are offsets[e]:offsets[e + 1]
        a_rows, b_rows, r_rows, counts, D = [], [], [], [], []
        for body in bodies:
            a, b, r = body.material.yield_planes()
            for _ in range(len(body.cells)):
                a_rows.append(a)
                b_rows.append(b)
                r_rows.append(r)
                counts.append(len(r))
            D.extend([body.material.matrix()] * len(body.cells))
        self.a = np.vstack(a_rows)
        self.b = np.vstack(b_rows)
        self.r = np.concatenate(r_rows)
        self.D = np.array(D)  # (n, 3, 3)
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.plane_cell = np.repeat(np.arange(count), counts)
        self.max_planes = int(max(counts))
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
        planes_of = np.repeat(np.array(counts), counts)
        self._plane_spread = 1.0 - np.cos(2.0 * np.pi / planes_of)

    def assemble(self) -> None:
        """Assemble P (row block e: |e| D E_e) and the cell areas on the current geometry."""
        self.P = assemble_rectangular_matrix(self._average_stress)[self._rows].tocsr()
        self.area = fem.assemble_vector(self._area).array[self._area_dofs].copy()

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
            ((self.a[planes] / self.area[cell][:, None]).ravel(), (rows, cols)), shape=shape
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
        return PlasticOperators(planes, Y, C_p, H_p, margin)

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
        elastic = (self.P @ displacement_increment).reshape(-1, 3) / self.area[:, None]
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
        )

    def correct_stress(
        self,
        stress: fem.Function,
        planes: npt.NDArray[np.integer],
        multipliers: npt.NDArray[np.float64],
    ) -> None:
        """Subtract D Delta eps^p_e from the stress field in every plastic cell."""
        plastic = self.plastic_stress(planes, multipliers)
        tensor = np.column_stack([plastic[:, 0], plastic[:, 2], plastic[:, 2], plastic[:, 1]])
        space = stress.function_space
        dofs = space.dofmap.list[self.cells]  # (n, dofs per cell)
        block = space.dofmap.bs
        index = (block * dofs[:, :, None] + np.arange(block)).reshape(len(self.cells), -1)
        values = np.repeat(tensor[:, None, :], dofs.shape[1], axis=1).reshape(len(self.cells), -1)
        stress.x.array[index.ravel()] -= values.ravel()
