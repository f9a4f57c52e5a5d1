"""Reduction of an increment to one standard LCP, and recovery (paper eq. 17-18).

The increment equations (METHOD.md section 5, without plasticity yet) are

    A Delta U - C_R R = F                                  (16a)
    G Delta U + g0 = H delta - D_k J R                     (16b, D_k: joint compliance)
    lambda^c = K^fc - M^c R >= 0,  delta >= 0,  lambda^c . delta = 0   (16c-d)

Eliminating Delta U = A^{-1} (F + C_R R) gives, with
S = G A^{-1} C_R + D_k J and K_R = S^{-1},

    R = K_R (H delta - b),   b = g0 + G A^{-1} F,

and substituting in (16c) the standard LCP (eq. 18)

    w = M z + q,  z = delta,  w = lambda^c,
    M = -M^c K_R H,   q = K^fc + M^c K_R b.

Since C_R = G^T J, S = W J with W = G A^{-1} G^T + D_k symmetric positive
definite whenever the contact constraints are independent, so K_R = J W^{-1}
is computed by a Cholesky factorization of W. For associated joints
(psi = phi) M is symmetric positive semidefinite.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from dda_fenicsx.contact import ContactForceElements


class RedundantContactError(RuntimeError):
    """Raised when S = G A^{-1} C_R is singular: the contact constraints are redundant."""


class SparseCholesky:
    """Factorization of a sparse symmetric positive definite matrix, with multi-column solves.

    Uses MUMPS (Cholesky, through petsc4py) when PETSc has it: its solves with many
    right-hand sides run at BLAS-3 speed, about 3x faster than SuperLU's on the Hertz
    meshes. Otherwise SciPy's SuperLU with a symmetric ordering and diagonal pivots.

    Args:
        A: The matrix (CSR).
        backend: ``"auto"`` (MUMPS if available), ``"mumps"`` or ``"superlu"``.
    """

    def __init__(self, A: scipy.sparse.csr_matrix, backend: str = "auto") -> None:
        if backend not in ("auto", "mumps", "superlu"):
            raise ValueError(f"backend must be 'auto', 'mumps' or 'superlu', got {backend!r}")
        self.shape = A.shape
        self._ksp = None
        mumps = False
        if backend != "superlu":
            try:
                from petsc4py import PETSc

                mumps = PETSc.Sys.hasExternalPackage("mumps")
            except ImportError:  # DOLFINx built without petsc4py
                pass
            if backend == "mumps" and not mumps:
                raise RuntimeError("MUMPS is not available in this PETSc build")
        self.backend = "mumps" if mumps else "superlu"
        if mumps:
            matrix = PETSc.Mat().createAIJ(
                A.shape,
                csr=(
                    A.indptr.astype(PETSc.IntType),
                    A.indices.astype(PETSc.IntType),
                    A.data.astype(PETSc.ScalarType),
                ),
                comm=PETSc.COMM_SELF,
            )
            matrix.setOption(PETSc.Mat.Option.SPD, True)
            ksp = PETSc.KSP().create(PETSc.COMM_SELF)
            ksp.setOperators(matrix)
            ksp.setType("preonly")
            pc = ksp.getPC()
            pc.setType("cholesky")
            pc.setFactorSolverType("mumps")
            ksp.setUp()
            self._ksp, self._matrix, self._petsc = ksp, matrix, PETSc
            self._factor = pc.getFactorMatrix()
        else:
            self._superlu = scipy.sparse.linalg.splu(
                A.tocsc(),
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Return A^{-1} b for a vector or a dense matrix of columns."""
        if self._ksp is None:
            return self._superlu.solve(b)
        PETSc = self._petsc
        if b.ndim == 1:
            rhs = PETSc.Vec().createWithArray(np.ascontiguousarray(b), comm=PETSc.COMM_SELF)
            x = rhs.duplicate()
            self._ksp.solve(rhs, x)
            result = x.getArray().copy()
            rhs.destroy()
            x.destroy()
            return result
        columns = np.asfortranarray(b, dtype=PETSc.ScalarType)
        rhs = PETSc.Mat().createDense(columns.shape, array=columns, comm=PETSc.COMM_SELF)
        x = PETSc.Mat().createDense(columns.shape, comm=PETSc.COMM_SELF)
        x.setUp()
        self._factor.matSolve(rhs, x)
        result = x.getDenseArray().copy()
        rhs.destroy()
        x.destroy()
        return result

    def __del__(self) -> None:
        if self._ksp is not None:
            self._ksp.destroy()
            self._matrix.destroy()


@dataclass
class CondensedSystem:
    """The factorized operators of one increment (everything that does not depend on F).

    Attributes:
        free: Indices of the free (not prescribed) scalar dofs.
        factor: Sparse LU factorization of A restricted to the free dofs.
        G: Contact kinematic operator on all dofs.
        G_free: Its columns of the free dofs.
        influence: Dense A^{-1} G_free^T (free dofs x 2P).
        K_R: Dense S^{-1} (2P x 2P).
        M: The LCP matrix -M^c K_R H (3P x 3P).
        timings: Seconds spent in 'factorization' and 'schur'.
    """

    free: np.ndarray
    factor: SparseCholesky
    G: scipy.sparse.csr_matrix
    G_free: scipy.sparse.csr_matrix
    influence: np.ndarray
    K_R: np.ndarray
    M: np.ndarray
    elements: ContactForceElements
    timings: dict[str, float] = field(default_factory=dict)

    def solve(self, force_free: np.ndarray) -> np.ndarray:
        """Return A^{-1} f on the free dofs."""
        return self.factor.solve(force_free)

    def lcp_vector(self, free_gap: np.ndarray) -> np.ndarray:
        """Return q = K^fc + M^c K_R b for the free gap b = g0 + G (A^{-1} F) (eq. 18)."""
        return self.elements.K_fc + self.elements.M_c @ (self.K_R @ free_gap)

    def contact_forces(self, delta: np.ndarray, free_gap: np.ndarray) -> np.ndarray:
        """Return the pair forces R = K_R (H delta - b), as (p, tau) per pair (eq. 17)."""
        return self.K_R @ (self.elements.H @ delta - free_gap)

    def displacement(self, displacement_free_load: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Return Delta U_free = A^{-1} F + A^{-1} C_R R, given A^{-1} F (eq. 16a)."""
        J_R = R.copy()
        J_R[1::2] *= -1.0
        return displacement_free_load + self.influence @ J_R


def condense(
    A: scipy.sparse.spmatrix, elements: ContactForceElements, free: np.ndarray
) -> CondensedSystem:
    """Factorize A, form S = G A^{-1} C_R and the LCP matrix of eq. (18).

    Args:
        A: The increment's (pseudo-)dynamic stiffness on all dofs.
        elements: The contact force elements.
        free: Free scalar dofs.

    Returns:
        The condensed system.

    Raises:
        RedundantContactError: If S is singular (redundant constraints, e.g. a rigid body
            on more contacts than its degrees of freedom).
    """
    timings = {}
    start = time.perf_counter()
    factor = SparseCholesky(A[free][:, free].tocsr())
    timings["factorization"] = time.perf_counter() - start

    start = time.perf_counter()
    G = elements.G
    G_free = G[:, free].tocsr()
    count = G.shape[0]
    if count:
        influence = factor.solve(np.asarray(G_free.T.todense()))
        W = np.asarray(G_free @ influence) + np.diag(elements.compliance)
        W = 0.5 * (W + W.T)
        try:
            cholesky = scipy.linalg.cho_factor(W, lower=False, check_finite=False)
            pivots = np.abs(np.diag(cholesky[0]))
            if pivots.min() < 1e-7 * pivots.max():  # condition number of W above 1e14
                raise np.linalg.LinAlgError("W is numerically singular")
        except np.linalg.LinAlgError as error:
            raise RedundantContactError(
                "the contact constraints are redundant (S = G A^-1 C_R is singular): two pairs "
                "constrain the same motion; this needs the force-based condensation"
            ) from error
        W_inverse = scipy.linalg.cho_solve(cholesky, np.eye(count), check_finite=False)
        K_R = W_inverse.copy()
        K_R[1::2, :] *= -1.0  # K_R = J W^{-1}
        M = -np.asarray(elements.M_c @ (K_R @ elements.H.toarray()))
    else:
        influence = np.zeros((len(free), 0))
        K_R = np.zeros((0, 0))
        M = np.zeros((0, 0))
    timings["schur"] = time.perf_counter() - start
    return CondensedSystem(free, factor, G, G_free, influence, K_R, M, elements, timings)
