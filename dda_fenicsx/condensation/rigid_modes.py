"""A^{-1} with the pseudo-inertia of floating FE bodies on their rigid modes only."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.condensation.factorization import FactorizationReport, SparseCholesky


@dataclass(eq=False)
class FloatingBody:
    """A floating FE body whose pseudo-inertia acts on its rigid modes only.

    Attributes:
        dofs: Its dofs among the free dofs (2n,).
        modes: Q, an orthonormal basis of its rigid motions (2n x 3).
        inertia: c M Q, its pseudo-mass times its rigid modes (2n x 3).
        clamps: Three of ``dofs`` (two components of a node and one of another) that
            hold its rigid motions statically determinately.
    """

    dofs: npt.NDArray[np.int64]
    modes: npt.NDArray[np.float64]
    inertia: npt.NDArray[np.float64]
    clamps: npt.NDArray[np.int64]


class RigidModeSolver(FactorizationReport):
    """A^{-1} for A = K + c Pi on floating FE bodies, without solving K + c M.

    With A = K + c M, an FE body held only by contacts has deformation modes of order
    its E and rigid modes held by c ~ 1e-4 E_base / area: for a block 1e6 times
    stiffer than its base, cond(A) ~ 1e12, and the solves (so W = G A^{-1} G^T and the
    LCP) carry relative errors of eps cond(A) ~ 1e-4. Here the pseudo-inertia of such a
    body acts on its rigid modes Q only, c Pi = c M Q (Q^T M Q)^{-1} Q^T M (rank 3),
    and A^{-1} is applied in its exact split form: with S = Q^T (c M Q),

        a = S^{-1} Q^T b,   b_d = b - (c M Q) a   (self-equilibrated: Q^T b_d = 0),
        K d = b_d,  Q^T M d = 0,   A^{-1} b = Q a + d.

    K d = b_d is solved with the body clamped at three dofs (statically determinate
    supports, whose reactions vanish for a self-equilibrated b_d), then d is made
    M-orthogonal to Q. That factorization has the conditioning of a supported body of
    the body's own stiffness, and K never multiplies a rigid motion. The other bodies'
    blocks of A (disconnected from these) are factorized as they are.

    Args:
        A: A on the free dofs (CSR) with the floating FE bodies' blocks equal to K.
        bodies: The floating FE bodies.
        backend: :class:`SparseCholesky`'s backend.
        petsc_options: :class:`SparseCholesky`'s PETSc options.
        petsc_options_prefix: :class:`SparseCholesky`'s options prefix.
    """

    def __init__(
        self,
        A: scipy.sparse.csr_matrix,
        bodies: list[FloatingBody],
        backend: Literal["auto", "mumps", "superlu"] = "auto",
        *,
        petsc_options: Mapping[str, Any] | None = None,
        petsc_options_prefix: str | None = None,
    ) -> None:
        self.shape = A.shape
        self.bodies = bodies
        clamps = np.concatenate([body.clamps for body in bodies])
        keep = np.ones(A.shape[0])
        keep[clamps] = 0.0
        diagonal = np.zeros(A.shape[0])
        for body in bodies:  # a unit of the body's own stiffness on its clamped dofs
            diagonal[body.clamps] = float(np.abs(A.diagonal()[body.dofs]).max())
        mask = scipy.sparse.diags(keep)
        clamped = (mask @ A @ mask + scipy.sparse.diags(diagonal)).tocsr()
        self.factor = SparseCholesky(
            clamped,
            backend,
            petsc_options=petsc_options,
            petsc_options_prefix=petsc_options_prefix,
        )
        self._inverse = [np.linalg.inv(body.modes.T @ body.inertia) for body in bodies]

    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return A^{-1} b (Q a + d on each floating FE body) for a vector or columns."""
        return self.solve_split(b)[0]

    def solve_split(
        self, b: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Return A^{-1} b and its deformation: d on the floating FE bodies, A^{-1} b elsewhere.

        The deformation is computed apart, so that it keeps its own accuracy; recovered
        from A^{-1} b, x - Q Q^T x, it would carry the rounding errors eps |Q a| of the
        rigid motion (times K: eps E_block times the settlement of a stiff block into a
        soft base).
        """
        rhs = np.array(b, dtype=float)
        amplitudes = []
        for body, inverse in zip(self.bodies, self._inverse, strict=True):
            a = inverse @ (body.modes.T @ rhs[body.dofs])
            rhs[body.dofs] -= body.inertia @ a
            rhs[body.clamps] = 0.0
            amplitudes.append(a)
        deformation = self.factor.solve(rhs)
        x = deformation.copy()
        for body, inverse, a in zip(self.bodies, self._inverse, amplitudes, strict=True):
            d = deformation[body.dofs]
            d -= body.modes @ (inverse @ (body.inertia.T @ d))
            deformation[body.dofs] = d
            x[body.dofs] = d + body.modes @ a
        return x, deformation
