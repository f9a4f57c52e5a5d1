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
rebuilt on the current geometry every increment (a rigid body's lever arms turn
with it). Within an increment the rotation is small (the linear map T); the
geometry update uses the exact rotation ``x' = c + (u0, v0) + R(theta) (x - c)``
(plus the strain part for a DDA block).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import scipy.sparse
from dolfinx import fem

from dda_fenicsx._compat import geometry_dofmap

BODY_KINDS = ("fe", "rigid", "dda")
"""The body kinds: finite-element body, rigid body, DDA first-order block."""

GENERALIZED_DOFS = {"rigid": 3, "dda": 6}
"""Number of generalized degrees of freedom of a non-FE body."""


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
        # body tag of every generalized dof (for the block structure of the operators)
        self.body_of_dof = np.concatenate(
            [nodal_body[self.fe_dofs]] + [np.full(b.count, b.tag) for b in reduced]
        )
        self.centers = np.zeros((len(reduced), 2))
        self.T: scipy.sparse.csr_matrix | None = None
        self.update()

    # -- the map ------------------------------------------------------------
    def update(self) -> None:
        """Rebuild T on the current geometry (call after the mesh has moved)."""
        if self.identity:
            return
        coordinates = self.space.tabulate_dof_coordinates()[:, :2]
        x = self.mesh.geometry.x[:, :2]
        cells = geometry_dofmap(self.mesh)
        rows: list[npt.NDArray[np.integer]] = [self.fe_dofs]
        cols = [np.arange(len(self.fe_dofs))]
        vals = [np.ones(len(self.fe_dofs))]
        for k, body in enumerate(self.reduced):
            a, b, c = (x[cells[body.cells, i]] for i in range(3))
            area = 0.5 * np.abs(
                (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
            )
            center = (area[:, None] * (a + b + c) / 3.0).sum(axis=0) / area.sum()
            self.centers[k] = center
            dx, dy = (coordinates[body.blocks] - center).T
            ux, uy = 2 * body.blocks, 2 * body.blocks + 1
            ones = np.ones(len(body.blocks))
            entries = [(ux, 0, ones), (uy, 1, ones), (ux, 2, -dy), (uy, 2, dx)]
            if body.kind == "dda":
                entries += [(ux, 3, dx), (uy, 4, dy), (ux, 5, 0.5 * dy), (uy, 5, 0.5 * dx)]
            for row, column, value in entries:
                rows.append(row)
                cols.append(np.full(len(row), body.offset + column))
                vals.append(value)
        self.T = scipy.sparse.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(self.num_nodal, self.num),
        )
        self._T_transpose = self.T.T.tocsr()

    def _map(self) -> scipy.sparse.csr_matrix:
        """T, built (the reduced bodies' map exists once :meth:`update` ran)."""
        if self.T is None:
            raise RuntimeError("GeneralizedCoordinates.update() must run before T is used")
        return self.T

    def expand(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return the nodal values U = T q (the linear map: small rotation)."""
        return q if self.identity else self._map() @ q

    def motion(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return the nodal displacement of an accepted increment q, with exact rotations.

        FE dofs move by q. A rigid body's dofs move by ``(u0, v0) + (R(theta) - I)(x - c)``;
        a DDA block's also by its constant strain times (x - c).
        """
        if self.identity:
            return q
        nodal = self._map() @ q
        coordinates = self.space.tabulate_dof_coordinates()[:, :2]
        for k, body in enumerate(self.reduced):
            u0, v0, theta = q[body.offset : body.offset + 3]
            relative = coordinates[body.blocks] - self.centers[k]
            cos, sin = np.cos(theta), np.sin(theta)
            moved = np.column_stack(
                [
                    u0 + (cos - 1.0) * relative[:, 0] - sin * relative[:, 1],
                    v0 + sin * relative[:, 0] + (cos - 1.0) * relative[:, 1],
                ]
            )
            if body.kind == "dda":
                ex, ey, gxy = q[body.offset + 3 : body.offset + 6]
                moved += relative @ np.array([[ex, 0.5 * gxy], [0.5 * gxy, ey]])
            nodal[2 * body.blocks] = moved[:, 0]
            nodal[2 * body.blocks + 1] = moved[:, 1]
        return nodal

    def reduce(self, matrix: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
        """Return T^T A T for a nodal matrix A (stiffness, mass)."""
        if self.identity:
            return matrix
        return (self._T_transpose @ matrix @ self.T).tocsr()

    def reduce_vector(self, vector: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return T^T f for a nodal force vector f."""
        return vector if self.identity else self._T_transpose @ vector

    def reduce_columns(self, matrix: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
        """Return B T for an operator B acting on nodal values (e.g. G, or Y)."""
        return matrix if self.identity else (matrix @ self.T).tocsr()

    def reduce_rows(self, matrix: scipy.sparse.spmatrix) -> scipy.sparse.csr_matrix:
        """Return T^T C for an operator C producing nodal forces (e.g. C_R, C_p)."""
        return matrix if self.identity else (self._T_transpose @ matrix).tocsr()

    def distribute(self, generalized_force: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return nodal forces statically equivalent to a generalized force vector.

        FE dofs keep their values; a non-FE body's generalized force r is spread as
        T_b (T_b^T T_b)^{-1} r (the least-norm nodal forces with T_b^T f = r), so sums of
        nodal force components (resultants) are exact.
        """
        if self.identity:
            return generalized_force
        nodal = np.zeros(self.num_nodal)
        nodal[self.fe_dofs] = generalized_force[: len(self.fe_dofs)]
        for body in self.reduced:
            columns = slice(body.offset, body.offset + body.count)
            rows = self._nodal_dofs(body)
            T_b = self._map()[rows][:, columns].toarray()
            nodal[rows] = T_b @ np.linalg.solve(T_b.T @ T_b, generalized_force[columns])
        return nodal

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
        for body in self.reduced:
            nodal = self._nodal_dofs(body)
            rows = nodal[prescribed[nodal]]
            if not len(rows):
                continue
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
