"""Closed-form operators of rigid bodies and DDA blocks on their generalized dofs.

The UFL operators of :mod:`dda_fenicsx.elements` reduced by the map T of
:mod:`dda_fenicsx.generalized` (docs/method.md, section 2) are, for a body whose
nodal motion is ``u = Phi(x - c) q`` with modes affine in ``r = x - c``, integrals of
polynomials of degree <= 2 in r. On straight-sided triangles (geometry of order 1) they
are exact sums over the cells of the area and of the first and second moments of the
cells' vertex positions (barycentric integration, ``int_e l_i l_j = |e| (1 + d_ij) / 12``):

* mass ``T^T M T = int rho Phi^T Phi``: rigid about the centroid ``diag(m, m, J)`` for a
  rigid configuration; DDA block 6 x 6 from the second moments (Shi's block mass);
* stiffness ``T^T K T``: 0 for a rigid body, ``|A| D`` on the strain dofs
  ``(eps_x, eps_y, gamma_xy)`` of a DDA block (Shi's block stiffness);
* gravity ``T^T F_g = int rho Phi^T g``: ``m g`` on the translations and no moment about
  the centroid for a rigid or affine configuration;
* internal force ``T^T f_int(sigma) = int Phi'^T sigma``: 0 for a rigid body,
  ``int sigma`` (Voigt xx, yy, xy) on the strain dofs of a DDA block.

Only the reduced bodies' dofs are filled: the FE bodies' rows and columns are empty (their
part stays the UFL one; T is the identity on them, :meth:`BlockOperators.fe_part`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import scipy.sparse
from dolfinx import fem

from dda_fenicsx._compat import coordinate_degree, geometry_dofmap
from dda_fenicsx.generalized import (
    MODES_X,
    MODES_Y,
    GeneralizedCoordinates,
    mode_products,
    moment_matrices,
    summation_matrix,
)
from dda_fenicsx.materials import Elastic
from dda_fenicsx.sparse_products import read_only

if TYPE_CHECKING:
    from dda_fenicsx.model import Model


class BlockOperators:
    """Mass, stiffness, gravity and internal force of the reduced bodies in closed form.

    Each method returns an operator on the generalized dofs of ``generalized`` (same
    numbering as its T), equal to the UFL operator reduced by T to quadrature round-off,
    with the reduced bodies' blocks only. Call ``generalized.update()`` on the current
    geometry first (the methods use its centroids and the mesh's current coordinates).

    Args:
        model: The model (its mesh, reference coordinates and bodies' materials).
        generalized: The map T of the model's displacement space.

    Raises:
        ValueError: If the mesh geometry is not of order 1 (curved cells), or a reduced
            body has no material.
    """

    def __init__(self, model: Model, generalized: GeneralizedCoordinates) -> None:
        if coordinate_degree(model.mesh) != 1:
            raise ValueError(
                "closed-form block operators need straight-sided triangles (geometry of order "
                f"1), the mesh has order {coordinate_degree(model.mesh)}: use the UFL operators"
            )
        self.model = model
        self.generalized = generalized
        self.num = generalized.num
        reduced = generalized.reduced
        materials: list[Elastic] = []
        for body in reduced:
            material = model.bodies[body.name].material
            if material is None:
                raise ValueError(f"body {body.name!r} has no material: call model.body(...)")
            materials.append(material)
        self._count = np.array([body.count for body in reduced], dtype=np.int64)
        self._offsets = generalized.reduced_offsets
        self._cell_body = generalized.reduced_cell_body
        self._sum_cells = summation_matrix(self._cell_body, len(reduced))
        self._vertices = geometry_dofmap(model.mesh)[generalized.reduced_cells, :3]
        density = np.array([m.density for m in materials], dtype=np.float64)
        self._cell_density = density[self._cell_body] if len(reduced) else np.zeros(0)
        reference = model.reference_coordinates[:, :2]
        self._reference_area = _triangle_areas(reference, self._vertices)
        self._dda = np.flatnonzero(np.array([body.kind == "dda" for body in reduced], bool))
        self._elasticity = np.array([materials[k].matrix() for k in self._dda]).reshape(-1, 3, 3)
        fe = generalized.fe_dofs
        self._select_fe = scipy.sparse.csr_matrix(
            (np.ones(len(fe)), (fe, np.arange(len(fe)))), shape=(generalized.num_nodal, self.num)
        )
        self._select_fe_transpose = self._select_fe.T.tocsr()
        self._block_pattern = _block_diagonal_pattern(self._offsets, self._count, self.num, 6)
        self._strain_pattern = _block_diagonal_pattern(
            self._offsets[self._dda] + 3, np.full(len(self._dda), 3, np.int64), self.num, 3
        )
        self._rigid_mass: scipy.sparse.csr_matrix | None = None  # mass() without DDA blocks
        no_strain = np.zeros((len(self._dda), 3, 3))
        self._no_stiffness = read_only(self._strain_pattern.matrix(no_strain))

    # -- moments ------------------------------------------------------------------
    def _moments(
        self,
        cell_weight: npt.NDArray[np.float64],
        x: npt.NDArray[np.float64] | None = None,
        centers: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """Weighted moments Q of the lever arms r = x - c of each body, current positions.

        With ``w_e`` a weight per cell (e.g. rho |e| of the reference cell), the vertices'
        current lever arms r_i and the barycentric integrals of an affine r over the cell,
        ``Q = sum_e w_e / |e| int_e (1, r)(1, r)^T``: ``Q_00 = sum w_e``, ``Q_0a = sum w_e
        mean(r_a)``, ``Q_ab = sum w_e (sum_i r_ia r_ib + (sum_i r_ia)(sum_i r_ib)) / 12``.

        Args:
            cell_weight: The weight w_e of each reduced cell.
            x: The vertex positions (default: the mesh's current ones).
            centers: The bodies' centroids c at x (default: the current ones).

        Returns:
            Q, (bodies, 3, 3).
        """
        if x is None:
            x = self.model.mesh.geometry.x[:, :2]
        if centers is None:
            centers = self.generalized.centers
        lever = x[self._vertices] - centers[self._cell_body][:, None, :]
        rx, ry = lever[:, :, 0], lever[:, :, 1]
        tx, ty = rx.sum(axis=1), ry.sum(axis=1)
        terms = np.column_stack(
            [
                np.ones_like(tx),
                tx / 3.0,
                ty / 3.0,
                ((rx * rx).sum(axis=1) + tx * tx) / 12.0,
                ((rx * ry).sum(axis=1) + tx * ty) / 12.0,
                ((ry * ry).sum(axis=1) + ty * ty) / 12.0,
            ]
        )
        return moment_matrices(self._sum_cells @ (cell_weight[:, None] * terms))

    def _current_areas(self) -> npt.NDArray[np.float64]:
        return _triangle_areas(self.model.mesh.geometry.x[:, :2], self._vertices)

    def _block_matrix(self, moments: npt.NDArray[np.float64]) -> scipy.sparse.csr_matrix:
        """The block-diagonal ``int w Phi^T Phi`` of every body from its moments Q."""
        return self._block_pattern.matrix(mode_products(moments))

    # -- operators ------------------------------------------------------------------
    def mass(self) -> scipy.sparse.csr_matrix:
        """T^T M T of the consistent mass M = int rho u . v dx on the reference configuration.

        As the analyses assemble it (dead mass on the reference cells), reduced by T on the
        current geometry: the weights are rho |e_ref| and the lever arms the current ones.
        A rigid body in a rigid configuration gets ``diag(m, m, J)`` (J the polar moment of
        inertia about its centroid).

        Rigid bodies move rigidly (exact rotations, :meth:`GeneralizedCoordinates.motion
        <dda_fenicsx.generalized.GeneralizedCoordinates.motion>`), and in 2D their mass
        about the centroid is invariant under a rigid motion: without DDA blocks it is
        formed once, on the reference configuration, and the same read-only matrix is
        returned at every call (so that what is built on it, the increment's matrix and
        its inverse, can be kept; a restarted analysis gets the same one).
        """
        if self._dda.size:
            moments = self._moments(self._cell_density * self._reference_area)
            return self._block_matrix(moments)
        if self._rigid_mass is None:
            reference = self.model.reference_coordinates[:, :2]
            centers = self.generalized.body_centroids(reference)
            weight = self._cell_density * self._reference_area
            moments = self._moments(weight, reference, centers)
            self._rigid_mass = read_only(self._block_matrix(moments))
        return self._rigid_mass

    def pseudo_mass(self, cell_coefficient: npt.ArrayLike) -> scipy.sparse.csr_matrix:
        """T^T M_c T of ``int c u . v dx`` on the current configuration (static pseudo-mass).

        Args:
            cell_coefficient: c per cell of the mesh (a DG0 function's values, indexed by
                cell).
        """
        coefficient = np.asarray(cell_coefficient, dtype=float)[self.generalized.reduced_cells]
        moments = self._moments(coefficient * self._current_areas())
        return self._block_matrix(moments)

    def stiffness(self) -> scipy.sparse.csr_matrix:
        """T^T K T of ``int sigma(eps(u)) : eps(v) dx`` on the current configuration.

        A rigid body's modes have no strain (no entries); a DDA block's strain modes have
        the constant strains (eps_x, eps_y, gamma_xy): the block ``|A| D`` (Shi's block
        stiffness), D the material's plane-strain or plane-stress matrix
        (:meth:`dda_fenicsx.Elastic.matrix`). Without DDA blocks: one empty read-only
        matrix, the same at every call.
        """
        if not self._dda.size:
            return self._no_stiffness
        area = self._sum_cells @ self._current_areas()
        return self._strain_pattern.matrix(area[self._dda, None, None] * self._elasticity)

    def gravity(self, gravity: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """T^T F_g of the dead gravity load ``int rho g . v dx`` (reference configuration).

        ``m g`` on the translations; the moment about the centroid and the DDA strain
        components vanish in a rigid (or affine) configuration.

        Args:
            gravity: The acceleration (gx, gy), m/s^2.
        """
        g = np.asarray(gravity, dtype=float)
        moments = self._moments(self._cell_density * self._reference_area)
        first = moments[:, 0, :]  # (m, s_x, s_y)
        blocks = g[0] * first @ MODES_X.T + g[1] * first @ MODES_Y.T
        return self._scatter(blocks)

    def internal(self, stress: fem.Function) -> npt.NDArray[np.float64]:
        """T^T f_int of ``int sigma : eps(v) dx`` on the current configuration.

        A rigid body gets none; a DDA block ``int sigma`` on its strain dofs: (xx, yy,
        (xy + yx) / 2), with the cell integral of a DG0 or DG1 stress its area times the
        mean of its cell's values.

        Args:
            stress: The stress, a (2, 2) tensor function of a DG space of degree 0 or 1.
        """
        space = stress.function_space
        if space.element.basix_element.degree > 1:
            raise ValueError("the closed-form internal force takes a DG0 or DG1 stress")
        if not self._dda.size:
            return np.zeros(self.num)
        dofs = space.dofmap.list[self.generalized.reduced_cells]
        values = stress.x.array.reshape(-1, 4)[dofs].mean(axis=1)  # (xx, xy, yx, yy)
        voigt = np.column_stack([values[:, 0], values[:, 3], 0.5 * (values[:, 1] + values[:, 2])])
        blocks = np.zeros((len(self._count), 6))
        blocks[:, 3:] = self._sum_cells @ (self._current_areas()[:, None] * voigt)
        return self._scatter(blocks)

    def _scatter(self, blocks: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Place per-body vectors (bodies, 6) at the bodies' generalized dofs."""
        vector = np.zeros(self.num)
        for size, bodies in ((3, self._count == 3), (6, self._count == 6)):
            dofs = self._offsets[bodies, None] + np.arange(size)
            vector[dofs] = blocks[bodies, :size]
        return vector

    def fe_part(self, nodal_matrix: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
        """The FE bodies' part of T^T A T: ``A[fe, fe]`` on the first generalized dofs.

        T is the identity on the FE bodies' dofs and the bodies share no nodes, so for an
        A coupling no FE body with a reduced one (the bodies' mass and stiffness), T^T A T
        is this plus the closed-form blocks. Computed as ``P^T A P`` with P the FE
        columns of T (built once).
        """
        return (self._select_fe_transpose @ nodal_matrix @ self._select_fe).tocsr()


class _BlockPattern:
    """The CSR pattern of a block-diagonal matrix of square blocks (built once)."""

    def __init__(
        self,
        entry: npt.NDArray[np.int64],
        indices: npt.NDArray[np.int32],
        indptr: npt.NDArray[np.int32],
        num: int,
    ) -> None:
        self.entry, self.indices, self.indptr, self.num = entry, indices, indptr, num

    def matrix(self, blocks: npt.NDArray[np.float64]) -> scipy.sparse.csr_matrix:
        """The matrix of the blocks (bodies, n, n), each cut to its body's size."""
        data = blocks.reshape(-1)[self.entry] if len(self.entry) else np.zeros(0)
        return scipy.sparse.csr_matrix(
            (data, self.indices, self.indptr), shape=(self.num, self.num)
        )


def _block_diagonal_pattern(
    offsets: npt.NDArray[np.int64], sizes: npt.NDArray[np.int64], num: int, width: int
) -> _BlockPattern:
    """CSR pattern of blocks ``sizes[k] x sizes[k]`` at ``offsets[k]``.

    The data are read from a (blocks, width, width) array: block k's top-left part.
    """
    body = np.repeat(np.arange(len(sizes)), sizes * sizes)
    start = np.repeat(np.cumsum(sizes * sizes) - sizes * sizes, sizes * sizes)
    local = np.arange(len(body)) - start
    size = sizes[body]
    i, j = local // size, local % size
    rows, columns = offsets[body] + i, offsets[body] + j
    order = np.lexsort((columns, rows))
    entry = body * width * width + i * width + j
    counts = np.bincount(rows, minlength=num) if len(rows) else np.zeros(num, np.int64)
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    return _BlockPattern(entry[order], columns[order].astype(np.int32), indptr, num)


def _triangle_areas(
    x: npt.NDArray[np.float64], vertices: npt.NDArray[np.integer]
) -> npt.NDArray[np.float64]:
    """Areas of the straight-sided triangles of ``vertices`` (cells x 3) at positions x."""
    a, b, c = x[vertices[:, 0]], x[vertices[:, 1]], x[vertices[:, 2]]
    return 0.5 * np.abs(
        (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    )
