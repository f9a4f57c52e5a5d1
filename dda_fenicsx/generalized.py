"""Generalized degrees of freedom of rigid bodies and DDA blocks (docs/method.md, section 2).

Every body lives in the one DOLFINx mesh and its operators are assembled from
the same UFL forms (:mod:`dda_fenicsx.elements`). A finite-element body keeps
its nodal values as degrees of freedom. A non-FE body is the FE space reduced
by a linear map T_i, nodal values U_i = T_i q_i, about its reference point c
(the area centroid of its current configuration):

* rigid body, q = (u0, v0, theta): ``u(x) = (u0 - theta (y - c_y), v0 + theta (x - c_x))``;
* DDA block (Shi's first-order block), q = (u0, v0, theta, eps_x, eps_y, gamma_xy): the
  rigid modes plus ``(eps_x (x - c_x) + gamma_xy (y - c_y) / 2,
  eps_y (y - c_y) + gamma_xy (x - c_x) / 2)``.

With T the block-diagonal map of all bodies (the identity on FE bodies), the
increment's operators are reduced as ``T^T A T``, ``T^T F`` and ``G T``. T is
refreshed on the current geometry every increment (a rigid body's lever arms turn
with it): its sparsity pattern is built once, its values by array operations over all
reduced bodies at once. Within an increment the rotation is small (the linear map T); the
geometry update uses the exact rotation ``x' = c + (u0, v0) + R(theta) (x - c)``
(plus the strain part for a DDA block).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import scipy.sparse
from dolfinx import fem

from dda_fenicsx._compat import geometry_dofmap
from dda_fenicsx.compiled import enabled, jit
from dda_fenicsx.sparse_products import as_csr, compressed_matrix, matvec, structural_product

BODY_KINDS = ("fe", "rigid", "dda")
"""The body kinds: finite-element body, rigid body, DDA first-order block."""

GENERALIZED_DOFS = {"rigid": 3, "dda": 6}
"""Number of generalized degrees of freedom of a non-FE body."""

# The rows of T of a node at lever arm r = x - c, as coefficients of (1, r_x, r_y), for the
# dofs (u0, v0, theta, eps_x, eps_y, gamma_xy): t_x = MODES_X @ (1, r_x, r_y), likewise t_y.
MODES_X = np.array(
    [[1, 0, 0], [0, 0, 0], [0, 0, -1], [0, 1, 0], [0, 0, 0], [0, 0, 0.5]], dtype=float
)
"""x components of the block modes as coefficients of (1, r_x, r_y)."""
MODES_Y = np.array(
    [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 1], [0, 0.5, 0]], dtype=float
)
"""y components of the block modes as coefficients of (1, r_x, r_y)."""


_MODE_PRODUCTS = (
    np.einsum("ai,bj->abij", MODES_X, MODES_X) + np.einsum("ai,bj->abij", MODES_Y, MODES_Y)
).reshape(36, 9)
"""The linear map from a moment matrix Q (9 entries) to the 36 entries of the mode products."""


def moment_matrices(sums: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The symmetric moment matrices Q = sum w (1, r)(1, r)^T from their six entries.

    Args:
        sums: Per body (bodies, 6): sum of w, w r_x, w r_y, w r_x^2, w r_x r_y, w r_y^2.

    Returns:
        Q, (bodies, 3, 3).
    """
    moments = np.empty((len(sums), 3, 3))
    for (i, j), column in zip(
        ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), sums.T, strict=True
    ):
        moments[:, i, j] = moments[:, j, i] = column
    return moments


def mode_products(moments: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The (bodies, 6, 6) sums ``sum w (t_x t_x^T + t_y t_y^T)`` of the block modes.

    With t_x = MODES_X (1, r), t_y = MODES_Y (1, r) affine in r, the sum is
    ``MODES_X Q MODES_X^T + MODES_Y Q MODES_Y^T`` for the moment matrices Q.
    """
    return (moments.reshape(-1, 9) @ _MODE_PRODUCTS.T).reshape(-1, 6, 6)


def summation_matrix(group: npt.NDArray[np.integer], count: int) -> scipy.sparse.csr_matrix:
    """The (count x len(group)) 0/1 matrix summing the entries of each group."""
    return scipy.sparse.csr_matrix(
        (np.ones(len(group)), (group, np.arange(len(group)))), shape=(count, len(group))
    )


@dataclasses.dataclass(eq=False)
class _ReducedBody:
    """A non-FE body: its dof blocks, cells and place among the generalized dofs."""

    name: str
    tag: int
    kind: str
    blocks: npt.NDArray[np.integer]
    cells: npt.NDArray[np.integer]
    offset: int
    count: int


class GeneralizedCoordinates:
    """The map T from the generalized dofs q of all bodies to the nodal dofs, U = T q.

    Generalized dofs are numbered with the FE bodies' nodal dofs first (in their
    nodal order), then each rigid body (3) and DDA block (6) in the model's order.
    For a model of FE bodies only T is the identity and every method returns its
    argument.

    All reduced bodies are handled at once: their nodes, cells and dof offsets are
    concatenated arrays, T's sparsity pattern (and that of T^T) is built once and
    :meth:`update` only refreshes its values from the lever arms ``x - c`` of the
    nodes, with the centroids c summed cell by cell (``numpy.bincount``).

    Args:
        model: The model (bodies with their kinds).
        space: The vector Lagrange space of the displacement.

    Attributes:
        T: The sparse map (nodal dofs x generalized dofs) on the current geometry, None
            when every body is an FE body.
        num: Number of generalized dofs.
        identity: True when every body is an FE body (T is the identity).
        fe_dofs: The nodal dofs of the FE bodies (the first generalized dofs).
        reduced: The rigid bodies and DDA blocks, with their place among the dofs.
        body_of_dof: Body tag of every generalized dof.
        centers: Reference points (centroids) of the reduced bodies, current geometry.
        reduced_offsets: First generalized dof of every reduced body (in :attr:`reduced`
            order).
        reduced_cells: The cells of the reduced bodies, concatenated in :attr:`reduced`
            order.
        reduced_cell_body: Index (into :attr:`reduced`) of the body of each of
            :attr:`reduced_cells`.
    """

    def __init__(self, model, space: fem.FunctionSpace) -> None:
        self.space = space
        self.mesh = model.mesh
        self.num_nodal = 2 * space.dofmap.index_map.size_local
        dofmap = space.dofmap.list
        fe = np.zeros(self.num_nodal, dtype=bool)
        nodal_body = np.zeros(self.num_nodal, dtype=np.int64)
        reduced: list[_ReducedBody] = []
        for body in model.bodies.values():
            blocks = np.unique(dofmap[body.cells].ravel())
            nodal_body[2 * blocks] = nodal_body[2 * blocks + 1] = body.tag
            if body.kind == "fe":
                fe[2 * blocks] = fe[2 * blocks + 1] = True
            else:
                reduced.append(
                    _ReducedBody(body.name, body.tag, body.kind, blocks, body.cells, 0, 0)
                )
        self.fe_dofs = np.flatnonzero(fe)
        offset = len(self.fe_dofs)
        for body in reduced:
            body.offset, body.count = offset, GENERALIZED_DOFS[body.kind]
            offset += body.count
        self.reduced = reduced
        self.num = offset
        self.identity = not reduced
        counts = np.array([body.count for body in reduced], dtype=np.int64)
        # body tag of every generalized dof (for the block structure of the operators)
        self.body_of_dof = np.concatenate(
            [
                nodal_body[self.fe_dofs],
                np.repeat(np.array([b.tag for b in reduced], dtype=np.int64), counts),
            ]
        )
        self.strain_dofs = np.zeros(self.num, dtype=bool)
        """True at the strain dofs of the DDA blocks (eps_x, eps_y, gamma_xy)."""
        for body in reduced:
            if body.kind == "dda":
                self.strain_dofs[body.offset + 3 : body.offset + 6] = True
        self.centers = np.zeros((len(reduced), 2))
        self.T: scipy.sparse.csr_matrix | None = None
        self._T_transpose: scipy.sparse.csr_matrix | None = None
        self._build_pattern(counts)
        self.update()

    # -- the map ------------------------------------------------------------
    def _build_pattern(self, counts: npt.NDArray[np.int64]) -> None:
        """Concatenate the reduced bodies' nodes and cells; build T's sparsity pattern once.

        The entries of T are laid out as: the FE identity, then for every node of a
        reduced body the rigid modes ``(ux, u0) = (uy, v0) = 1``, ``(ux, theta) = -dy``,
        ``(uy, theta) = dx``, then for every node of a DDA block ``(ux, eps_x) = dx``,
        ``(uy, eps_y) = dy``, ``(ux, gamma_xy) = dy / 2``, ``(uy, gamma_xy) = dx / 2``;
        :meth:`update` fills the values in this order and permutes them into CSR order.
        """
        empty = np.zeros(0, dtype=np.int64)
        self.reduced_cells, self.reduced_cell_body, self.reduced_offsets = empty, empty, empty
        if self.identity:
            return
        reduced = self.reduced
        sizes = np.array([len(body.blocks) for body in reduced], dtype=np.int64)
        self._node_body = np.repeat(np.arange(len(reduced)), sizes)
        """Index (into :attr:`reduced`) of the body of every reduced node."""
        self._nodes = np.concatenate([body.blocks for body in reduced]).astype(np.int64)
        """The dof blocks (nodes of the vector space) of the reduced bodies, concatenated."""
        cell_sizes = np.array([len(body.cells) for body in reduced], dtype=np.int64)
        self.reduced_cell_body = np.repeat(np.arange(len(reduced)), cell_sizes)
        self.reduced_cells = np.concatenate([body.cells for body in reduced]).astype(np.int64)
        self.reduced_offsets = np.array([body.offset for body in reduced], dtype=np.int64)
        self._counts = counts
        self._is_dda = np.array([body.kind == "dda" for body in reduced], dtype=bool)
        self._dda_nodes = np.flatnonzero(self._is_dda[self._node_body])
        """Positions (in the reduced nodes) of the nodes of DDA blocks."""
        ux, uy = 2 * self._nodes, 2 * self._nodes + 1
        column = self.reduced_offsets[self._node_body]
        d = self._dda_nodes
        rows = np.concatenate([self.fe_dofs, ux, uy, ux, uy, ux[d], uy[d], ux[d], uy[d]])
        columns = np.concatenate(
            [
                np.arange(len(self.fe_dofs)),
                column,
                column + 1,
                column + 2,
                column + 2,
                column[d] + 3,
                column[d] + 4,
                column[d] + 5,
                column[d] + 5,
            ]
        )
        self._row_order = np.lexsort((columns, rows))
        self._column_order = np.lexsort((rows, columns))
        self._T_indices = columns[self._row_order].astype(np.int32)
        self._T_indptr = np.concatenate(
            [[0], np.cumsum(np.bincount(rows, minlength=self.num_nodal))]
        ).astype(np.int32)
        self._Tt_indices = rows[self._column_order].astype(np.int32)
        self._Tt_indptr = np.concatenate(
            [[0], np.cumsum(np.bincount(columns, minlength=self.num))]
        ).astype(np.int32)
        self._fe_values = np.ones(len(self.fe_dofs))
        self._node_ones = np.ones(len(self._nodes))
        self._sum_nodes = summation_matrix(self._node_body, len(reduced))
        """Sums over the nodes of each reduced body."""
        self._lever = np.zeros((len(self._nodes), 2))
        """The lever arms x - c of the reduced nodes on the current geometry."""

    @functools.cached_property
    def _cell_vertices(self) -> npt.NDArray[np.int64]:
        """(n, 3) the geometry nodes of the reduced bodies' cells' vertices (fixed topology)."""
        return np.ascontiguousarray(
            geometry_dofmap(self.mesh)[self.reduced_cells, :3], dtype=np.int64
        )

    def cell_areas_and_centroids(
        self, x: npt.NDArray[np.float64] | None = None
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Areas and centroids of the reduced bodies' cells on the current geometry.

        The cells are the straight-sided triangles of their vertices (the first three
        geometry nodes), in the order of the concatenated cells of :attr:`reduced`.

        Args:
            x: The geometry nodes' positions (default: the mesh's current ones).

        Returns:
            (areas (n,), centroids (n, 2)).
        """
        x = self.mesh.geometry.x[:, :2] if x is None else x[:, :2]
        vertices = self._cell_vertices
        a, b, c = x[vertices[:, 0]], x[vertices[:, 1]], x[vertices[:, 2]]
        area = 0.5 * np.abs(
            (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        )
        return area, (a + b + c) / 3.0

    def update(self) -> None:
        """Refresh T on the current geometry (call after the mesh has moved).

        The centroid of every reduced body is its area-weighted mean of cell centroids,
        ``c = sum_e |e| x_e / sum_e |e|``; T's values are the lever arms of its nodes.
        """
        if self.identity:
            return
        self.centers[:] = self.body_centroids()
        positions = self.space.tabulate_dof_coordinates()[self._nodes, :2]
        if enabled():
            self._lever, row_values, column_values = _map_values(
                positions,
                self.centers,
                self._node_body,
                self._dda_nodes,
                len(self.fe_dofs),
                self._row_order,
                self._column_order,
            )
        else:
            lever = positions - self.centers[self._node_body]
            self._lever = lever
            dx, dy = lever[:, 0], lever[:, 1]
            d = self._dda_nodes
            values = np.concatenate(
                [
                    self._fe_values,
                    self._node_ones,
                    self._node_ones,
                    -dy,
                    dx,
                    dx[d],
                    dy[d],
                    0.5 * dy[d],
                    0.5 * dx[d],
                ]
            )
            row_values, column_values = values[self._row_order], values[self._column_order]
        self.T = compressed_matrix(  # the patterns' rows are sorted by column
            row_values,
            self._T_indices,
            self._T_indptr,
            (self.num_nodal, self.num),
            sorted_indices=True,
        )
        self._T_transpose = compressed_matrix(
            column_values,
            self._Tt_indices,
            self._Tt_indptr,
            (self.num, self.num_nodal),
            sorted_indices=True,
        )

    def body_centroids(self, x: npt.NDArray[np.float64] | None = None) -> npt.NDArray[np.float64]:
        """The reduced bodies' centroids ``c = sum_e |e| x_e / sum_e |e|``, (bodies, 2).

        Args:
            x: The geometry nodes' positions (default: the mesh's current ones).
        """
        count = len(self.reduced)
        if enabled():  # one pass over the cells, the same arithmetic in the same order
            nodes = self.mesh.geometry.x if x is None else x
            return _body_centroids(nodes, self._cell_vertices, self.reduced_cell_body, count)
        area, centroid = self.cell_areas_and_centroids(x)
        body_area = np.bincount(self.reduced_cell_body, weights=area, minlength=count)
        centers = np.empty((count, 2))
        for axis in (0, 1):
            moment = np.bincount(
                self.reduced_cell_body, weights=area * centroid[:, axis], minlength=count
            )
            centers[:, axis] = moment / body_area
        return centers

    def _map(self) -> scipy.sparse.csr_matrix:
        """T, built (the reduced bodies' map exists once :meth:`update` ran)."""
        if self.T is None:
            raise RuntimeError("GeneralizedCoordinates.update() must run before T is used")
        return self.T

    def _transpose(self) -> scipy.sparse.csr_matrix:
        """T^T in CSR form (built with T)."""
        if self._T_transpose is None:
            raise RuntimeError("GeneralizedCoordinates.update() must run before T is used")
        return self._T_transpose

    def expand(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return the nodal values U = T q (the linear map: small rotation)."""
        return q if self.identity else matvec(self._map(), q)

    def motion(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return the nodal displacement of an accepted increment q, with exact rotations.

        FE dofs move by q. A rigid body's dofs move by ``(u0, v0) + (R(theta) - I)(x - c)``;
        a DDA block's also by its constant strain times (x - c). The lever arms ``x - c``
        are those of T, on the geometry of the last :meth:`update`.
        """
        if self.identity:
            return q
        nodal = matvec(self._map(), q)
        if enabled():
            _rotated_motion(
                nodal, q, self.reduced_offsets, self._node_body, self._lever, self._nodes,
                self._is_dda,
            )  # fmt: skip
            return nodal
        offset = self.reduced_offsets[self._node_body]
        u0, v0, theta = q[offset], q[offset + 1], q[offset + 2]
        relative = self._lever
        cos, sin = np.cos(theta), np.sin(theta)
        moved_x = u0 + (cos - 1.0) * relative[:, 0] - sin * relative[:, 1]
        moved_y = v0 + sin * relative[:, 0] + (cos - 1.0) * relative[:, 1]
        d = self._dda_nodes
        if len(d):
            strain_offset = offset[d]
            ex, ey = q[strain_offset + 3], q[strain_offset + 4]
            half_gamma = 0.5 * q[strain_offset + 5]
            moved_x[d] += relative[d, 0] * ex + relative[d, 1] * half_gamma
            moved_y[d] += relative[d, 0] * half_gamma + relative[d, 1] * ey
        nodal[2 * self._nodes] = moved_x
        nodal[2 * self._nodes + 1] = moved_y
        return nodal

    def reduce(self, matrix: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
        """Return T^T A T for a nodal matrix A (stiffness, mass)."""
        if self.identity:
            return matrix
        return (self._transpose() @ matrix @ self._map()).tocsr()

    def reduce_vector(self, vector: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return T^T f for a nodal force vector f."""
        return vector if self.identity else self._transpose() @ vector

    def reduce_columns(self, matrix: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
        """Return B T for an operator B acting on nodal values (e.g. G, or Y).

        The product keeps its zeros (:func:`~dda_fenicsx.sparse_products.structural_product`),
        so its pattern is that of B and T and the patterns built on it are reused.
        """
        if self.identity:
            return matrix
        return structural_product(as_csr(matrix), self._map())

    def reduce_rows(self, matrix: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
        """Return T^T C for an operator C producing nodal forces (e.g. C_R, C_p)."""
        return matrix if self.identity else (self._transpose() @ matrix).tocsr()

    def _gram_matrices(self, lever: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """T_b^T T_b of every reduced body as a (bodies, 6, 6) array (rigid: its 3 x 3 part).

        Sums over a body's nodes of ``t_x t_x^T + t_y t_y^T`` with the rows of T,
        ``t_x = (1, 0, -dy, dx, 0, dy / 2)`` and ``t_y = (0, 1, dx, 0, dy, dx / 2)``, for
        the nodes' lever arms ``lever`` (dx, dy).
        """
        dx, dy = lever[:, 0], lever[:, 1]
        terms = np.column_stack([self._node_ones, dx, dy, dx * dx, dx * dy, dy * dy])
        return mode_products(moment_matrices(self._sum_nodes @ terms))

    def distribute(self, generalized_force: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return nodal forces statically equivalent to a generalized force vector.

        FE dofs keep their values; a non-FE body's generalized force r is spread as
        T_b (T_b^T T_b)^{-1} r (the least-norm nodal forces with T_b^T f = r), so sums of
        nodal force components (resultants) are exact. Only the bodies with a nonzero r
        are solved (a reaction acts on the supported bodies alone).
        """
        if self.identity:
            return generalized_force
        return self._distributed(generalized_force, self._map(), self._lever)

    def distribution(
        self, generalized_force: npt.NDArray[np.float64]
    ) -> Callable[[], npt.NDArray[np.float64]]:
        """:meth:`distribute` on the current geometry, computed when called.

        The function keeps a copy of the force and the current T and lever arms (which
        :meth:`update` replaces, never changes), so it gives the same forces whenever it
        is called (an increment's reaction, read from its result or not at all).
        """
        force = np.array(generalized_force)
        if self.identity:
            return lambda: force
        T, lever = self._map(), self._lever
        return lambda: self._distributed(force, T, lever)

    def _distributed(
        self,
        generalized_force: npt.NDArray[np.float64],
        T: scipy.sparse.csr_matrix,
        lever: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]:
        """The forces of :meth:`distribute` with the map T and the lever arms given."""
        coefficients = np.zeros(self.num)
        coefficients[: len(self.fe_dofs)] = generalized_force[: len(self.fe_dofs)]
        gram = None
        for is_dda, size in ((False, 3), (True, 6)):
            bodies = np.flatnonzero(self._is_dda == is_dda)
            dofs = self.reduced_offsets[bodies, None] + np.arange(size)
            loaded = np.any(generalized_force[dofs] != 0.0, axis=1)  # e.g. supported bodies
            bodies, dofs = bodies[loaded], dofs[loaded]
            if not len(bodies):
                continue
            gram = self._gram_matrices(lever) if gram is None else gram
            solved = np.linalg.solve(
                gram[bodies, :size, :size], generalized_force[dofs][:, :, None]
            )
            coefficients[dofs] = solved[:, :, 0]
        return T @ coefficients

    @staticmethod
    def _nodal_dofs(body: _ReducedBody) -> npt.NDArray[np.integer]:
        """The scalar nodal dofs (x, y interleaved) of a reduced body."""
        return np.column_stack([2 * body.blocks, 2 * body.blocks + 1]).ravel()

    # -- supports -------------------------------------------------------------
    def supports(
        self,
        nodal_dofs: npt.NDArray[np.integer],
        nodal_values: npt.NDArray[np.float64],
        nodal_scaled: npt.NDArray[np.bool_],
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """Turn prescribed nodal displacements into prescribed generalized dofs.

        A non-FE body's prescribed nodal values must fix all of its generalized dofs
        and be one motion of the body (e.g. a rigid body fixed on an edge); its dofs are
        then the least-squares fit of the values.

        Returns:
            (generalized dofs, their values per unit load factor, scaled flags).

        Raises:
            ValueError: If supports leave a rigid body or DDA block partly free, or
                prescribe values it cannot follow, or mix scaled and fixed conditions.
        """
        if self.identity:
            return nodal_dofs.astype(np.int64, copy=False), nodal_values, nodal_scaled
        index = np.full(self.num_nodal, -1, dtype=np.int64)
        index[self.fe_dofs] = np.arange(len(self.fe_dofs))
        on_fe = index[nodal_dofs] >= 0
        dofs = [index[nodal_dofs[on_fe]]]
        values = [nodal_values[on_fe]]
        scaled = [nodal_scaled[on_fe]]
        prescribed = np.zeros(self.num_nodal, dtype=bool)
        prescribed[nodal_dofs] = True
        value_of = np.zeros(self.num_nodal)
        value_of[nodal_dofs] = nodal_values
        scaled_of = np.zeros(self.num_nodal, dtype=bool)
        scaled_of[nodal_dofs] = nodal_scaled
        # only the bodies with a prescribed node (a support) are visited
        node_prescribed = prescribed[2 * self._nodes] | prescribed[2 * self._nodes + 1]
        for position in np.unique(self._node_body[node_prescribed]):
            body = self.reduced[position]
            nodal = self._nodal_dofs(body)
            rows = nodal[prescribed[nodal]]
            T_b = self._map()[rows][:, body.offset : body.offset + body.count].toarray()
            rank = np.linalg.matrix_rank(T_b, tol=1e-9 * max(np.abs(T_b).max(), 1.0))
            if rank < body.count:
                raise ValueError(
                    f"the supports of {body.kind} body {body.name!r} fix {rank} of its "
                    f"{body.count} generalized degrees of freedom; supports of a rigid body or "
                    "DDA block must fix it entirely (fix both components on an edge), or let "
                    "it rest on a fixed body through contact"
                )
            if len(set(scaled_of[rows].tolist())) > 1:
                raise ValueError(
                    f"{body.kind} body {body.name!r} has both fixed and load-scaled prescribed "
                    "displacements; give it one kind"
                )
            target = value_of[rows]
            fit, *_ = np.linalg.lstsq(T_b, target, rcond=None)
            misfit = np.abs(T_b @ fit - target).max()
            if misfit > 1e-9 * max(np.abs(target).max(), 1e-300) and misfit > 1e-300:
                raise ValueError(
                    f"the prescribed displacements of {body.kind} body {body.name!r} are not a "
                    f"motion it can make (misfit {misfit:.3g}): prescribe a translation (and "
                    "for a DDA block a constant strain)"
                )
            dofs.append(body.offset + np.arange(body.count))
            values.append(fit)
            scaled.append(np.full(body.count, scaled_of[rows][0]))
        return np.concatenate(dofs), np.concatenate(values), np.concatenate(scaled)


@jit()
def _rotated_motion(
    nodal, q, offsets, node_body, lever, nodes, is_dda
):  # pragma: no cover (compiled)
    """The exact motion of the reduced nodes (:meth:`GeneralizedCoordinates.motion`), in place.

    Node k of body b moves by ``(u0, v0) + (R(theta) - I) r`` with its lever arm r,
    plus, in a DDA block, its constant strain times r: the numpy form's operations in its
    order (cos and sin from numba's math library: equal to round-off).
    """
    for k in range(nodes.size):
        body = node_body[k]
        offset = offsets[body]
        u0, v0, theta = q[offset], q[offset + 1], q[offset + 2]
        rx, ry = lever[k, 0], lever[k, 1]
        cos, sin = np.cos(theta), np.sin(theta)
        moved_x = u0 + (cos - 1.0) * rx - sin * ry
        moved_y = v0 + sin * rx + (cos - 1.0) * ry
        if is_dda[body]:
            ex, ey, half_gamma = q[offset + 3], q[offset + 4], 0.5 * q[offset + 5]
            moved_x += rx * ex + ry * half_gamma
            moved_y += rx * half_gamma + ry * ey
        nodal[2 * nodes[k]] = moved_x
        nodal[2 * nodes[k] + 1] = moved_y


@jit()
def _map_values(
    positions, centers, node_body, dda_nodes, fe_count, row_order, column_order
):  # pragma: no cover (compiled)
    """The lever arms ``x - c`` of the reduced nodes and T's values in CSR and CSC order.

    The values are laid out as :meth:`GeneralizedCoordinates._build_pattern` says (the FE
    identity, the rigid modes of every node, the strain modes of the DDA blocks' nodes),
    then permuted by ``row_order`` and ``column_order``.
    """
    count, dda = positions.shape[0], dda_nodes.size
    lever = np.empty((count, 2))
    for k in range(count):
        lever[k, 0] = positions[k, 0] - centers[node_body[k], 0]
        lever[k, 1] = positions[k, 1] - centers[node_body[k], 1]
    values = np.empty(fe_count + 4 * count + 4 * dda)
    values[:fe_count] = 1.0
    at = fe_count
    for k in range(count):
        values[at + k] = 1.0
        values[at + count + k] = 1.0
        values[at + 2 * count + k] = -lever[k, 1]
        values[at + 3 * count + k] = lever[k, 0]
    at += 4 * count
    for m in range(dda):
        k = dda_nodes[m]
        values[at + m] = lever[k, 0]
        values[at + dda + m] = lever[k, 1]
        values[at + 2 * dda + m] = 0.5 * lever[k, 1]
        values[at + 3 * dda + m] = 0.5 * lever[k, 0]
    return lever, values[row_order], values[column_order]


@jit()
def _body_centroids(
    x: npt.NDArray[np.float64],
    vertices: npt.NDArray[np.int64],
    cell_body: npt.NDArray[np.integer],
    count: int,
) -> npt.NDArray[np.float64]:  # pragma: no cover (compiled)
    """The area-weighted centroids of :meth:`GeneralizedCoordinates.body_centroids`.

    The cells' areas ``|(b - a) x (c - a)| / 2`` and centroids ``(a + b + c) / 3``, summed
    per body in the cells' order, as ``numpy.bincount`` does.
    """
    body_area = np.zeros(count)
    moment = np.zeros((count, 2))
    for e in range(vertices.shape[0]):
        a, b, c = vertices[e, 0], vertices[e, 1], vertices[e, 2]
        area = 0.5 * abs(
            (x[b, 0] - x[a, 0]) * (x[c, 1] - x[a, 1]) - (x[b, 1] - x[a, 1]) * (x[c, 0] - x[a, 0])
        )
        body = cell_body[e]
        body_area[body] += area
        for axis in range(2):
            moment[body, axis] += area * ((x[a, axis] + x[b, axis] + x[c, axis]) / 3.0)
    centers = np.empty((count, 2))
    for body in range(count):
        for axis in range(2):
            centers[body, axis] = moment[body, axis] / body_area[body]
    return centers
