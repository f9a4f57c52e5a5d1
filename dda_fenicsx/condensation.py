"""Reduction of an increment to one standard LCP, and recovery (paper eq. 17-18).

The increment equations (METHOD.md section 5) are

    A Delta U - C_p Delta lambda - C_R R = F                              (16a)
    G Delta U + g0 = H delta - D_k J R           (16b, D_k: joint compliance)
    lambda^c = K^fc - M^c R >= 0,  delta >= 0,  lambda^c . delta = 0       (16c-d)
    w_p = r - a.sigma_t - Y Delta U + H_p Delta lambda >= 0,
    Delta lambda >= 0,  w_p . Delta lambda = 0                             (16e-f)

(the plastic rows only for Mohr-Coulomb bodies, :mod:`dda_fenicsx.plasticity`).
Eliminating Delta U = A^{-1} (F + C_p Delta lambda + C_R R) gives, with
S = G A^{-1} C_R + D_k J and K_R = S^{-1},

    R = K_R (H delta - b - G Phi Delta lambda),   b = g0 + G A^{-1} F,  Phi = A^{-1} C_p,

and substituting in (16c) and (16e) the standard LCP (eq. 18)
w = M z + q, z = (delta, Delta lambda), w = (lambda^c, w_p), with

    M = [[ -M^c K_R H,          M^c K_R G Phi                       ],
         [ -Y A^{-1} G^T W^{-1} H,  H_p - Y Phi + Y A^{-1} G^T W^{-1} G Phi ]]
    q = [ K^fc + M^c K_R b ;  m + Y A^{-1} G^T W^{-1} b ],

m = r - a.sigma_t - Y A^{-1} F the yield margins of the elastic trial. Since
C_R = G^T J, S = W J with W = G A^{-1} G^T + D_k symmetric positive definite
whenever the contact constraints are independent, so K_R = J W^{-1} is
computed by a Cholesky factorization of W. For associated joints (psi = phi)
and associated flow the matrix is positive semidefinite (after scaling the
plastic rows by the cell areas).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from dda_fenicsx.contact import ContactForceElements
from dda_fenicsx.plasticity import PlasticOperators

CONDENSATIONS = ("auto", "paper", "force")
"""The condensations an analysis can use (see :class:`~dda_fenicsx.StaticAnalysis`)."""


def apply_J(R: np.ndarray) -> np.ndarray:
    """Return J R, J = diag(1, -1) per pair (C_R = G^T J): the tangential parts change sign."""
    J_R = np.array(R, dtype=float)
    J_R[1::2] *= -1.0
    return J_R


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
class FloatingBody:
    """A floating FE body whose pseudo-inertia acts on its rigid modes only.

    Attributes:
        dofs: Its dofs among the free dofs (2n,).
        modes: Q, an orthonormal basis of its rigid motions (2n x 3).
        inertia: c M Q, its pseudo-mass times its rigid modes (2n x 3).
        clamps: Three of ``dofs`` (two components of a node and one of another) that
            hold its rigid motions statically determinately.
    """

    dofs: np.ndarray
    modes: np.ndarray
    inertia: np.ndarray
    clamps: np.ndarray


class RigidModeSolver:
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
    """

    def __init__(
        self,
        A: scipy.sparse.csr_matrix,
        bodies: list[FloatingBody],
        backend: str = "auto",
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
        self.factor = SparseCholesky(clamped, backend)
        self.backend = self.factor.backend
        self._inverse = [np.linalg.inv(body.modes.T @ body.inertia) for body in bodies]

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Return A^{-1} b (Q a + d on each floating FE body) for a vector or columns."""
        return self.solve_split(b)[0]

    def solve_split(self, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


@dataclass
class CondensedSystem:
    """The factorized operators of one increment (everything that does not depend on F).

    Attributes:
        free: Indices of the free (not prescribed) scalar dofs.
        factor: Sparse Cholesky factorization of A restricted to the free dofs.
        G: Contact kinematic operator on all dofs.
        G_free: Its columns of the free dofs.
        influence: Dense A^{-1} G_free^T (free dofs x 2P).
        K_R: Dense S^{-1} (2P x 2P).
        M: The LCP matrix of eq. (18), (3P + m) x (3P + m).
        elements: The contact force elements.
        plastic: The candidate yield planes' operators, or None.
        plastic_influence: Dense Phi = A^{-1} C_p on the free dofs (free dofs x m).
        gap_influence: Dense G Phi (2P x m).
        yield_influence: Dense Y A^{-1} G^T (m x 2P).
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
    plastic: PlasticOperators | None = None
    plastic_influence: np.ndarray | None = None
    gap_influence: np.ndarray | None = None
    yield_influence: np.ndarray | None = None
    timings: dict[str, float] = field(default_factory=dict)

    condensation: ClassVar[str] = "paper"
    """The condensation's name (eq. 17-18)."""
    unknowns_per_pair: ClassVar[int] = 3
    """LCP unknowns per contact pair: the three flows delta."""

    @property
    def contact_unknowns(self) -> int:
        """Number of contact unknowns (the first entries of z): 3P, or 4P force-based."""
        return self.unknowns_per_pair * int(self.elements.friction.size)

    @property
    def planes(self) -> np.ndarray:
        """Global ids of the candidate yield planes (the last entries of z)."""
        return self.plastic.planes if self.plastic is not None else np.zeros(0, dtype=np.int64)

    def solve(self, force_free: np.ndarray) -> np.ndarray:
        """Return A^{-1} f on the free dofs."""
        return self.factor.solve(force_free)

    def solve_split(self, force_free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return A^{-1} f and its deformation (see :meth:`RigidModeSolver.solve_split`).

        Without floating FE bodies split by a :class:`RigidModeSolver`, both are A^{-1} f.
        """
        if isinstance(self.factor, RigidModeSolver):
            return self.factor.solve_split(force_free)
        x = self.factor.solve(force_free)
        return x, x

    def free_margin(self, increment: np.ndarray, displacement_load: np.ndarray) -> np.ndarray:
        """Return m = r - a.sigma_t - Y (increment + A^{-1} F): the elastic trial's margins."""
        if self.plastic is None:
            return np.zeros(0)
        Y = self.plastic.Y
        return self.plastic.margin - Y @ increment - Y[:, self.free] @ displacement_load

    def lcp_vector(
        self,
        free_gap: np.ndarray,
        free_margin: np.ndarray | None = None,
        acting: np.ndarray | None = None,
    ) -> np.ndarray:
        """Return q of eq. (18) for the free gap b = g0 + G (A^{-1} F) and margins m.

        With ``acting`` forces R_0, ``free_gap`` is e = b + W J R_0, the gap with R_0
        acting (F and m then include C_R R_0), and K_R b = K_R e - R_0: the part R_0 of
        the contact forces is carried exactly, not recomputed through W^{-1}, whose
        relative error eps cond(W) it would otherwise get in every iteration.
        """
        K_R_b = self.K_R @ free_gap
        if acting is not None:
            K_R_b = K_R_b - acting
        contact = self.elements.K_fc + self.elements.M_c @ K_R_b
        if self.plastic is None:
            return contact
        W_inverse_b = apply_J(self.K_R @ free_gap)  # W^-1 e = J K_R e (m has Y A^-1 C_R R_0)
        plastic = free_margin + self.yield_influence @ W_inverse_b
        return np.concatenate([contact, plastic])

    def recover(
        self, z: np.ndarray, free_gap: np.ndarray, acting: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the flows delta, the plastic multipliers and R (eq. 17) from the LCP's z.

        ``acting``: see :meth:`lcp_vector`.
        """
        delta, multipliers = self.split(z)
        return delta, multipliers, self.contact_forces(delta, free_gap, multipliers, acting)

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Split the LCP unknowns into the contact flows delta and the multipliers."""
        count = self.contact_unknowns
        return z[:count], z[count:]

    def contact_forces(
        self,
        delta: np.ndarray,
        free_gap: np.ndarray,
        multipliers: np.ndarray | None = None,
        acting: np.ndarray | None = None,
    ) -> np.ndarray:
        """Return the pair forces R = K_R (H delta - b - G Phi Delta lambda) (eq. 17).

        With ``acting`` R_0 (``free_gap`` then e = b + W J R_0, see :meth:`lcp_vector`):
        R = R_0 + K_R (H delta - e - G Phi Delta lambda).
        """
        target = self.elements.H @ delta - free_gap
        if multipliers is not None and multipliers.size:
            target = target - self.gap_influence @ multipliers
        if acting is not None:
            return acting + self.K_R @ target
        return self.K_R @ target

    def displacement(
        self,
        displacement_free_load: np.ndarray,
        R: np.ndarray,
        multipliers: np.ndarray | None = None,
    ) -> np.ndarray:
        """Return Delta U_free = A^{-1} (F + C_R R + C_p Delta lambda), given A^{-1} F (16a)."""
        result = displacement_free_load + self.influence @ apply_J(R)
        if multipliers is not None and multipliers.size:
            result = result + self.plastic_influence @ multipliers
        return result


def condense(
    A: scipy.sparse.spmatrix,
    elements: ContactForceElements,
    free: np.ndarray,
    plastic: PlasticOperators | None = None,
    *,
    factor: SparseCholesky | None = None,
) -> CondensedSystem:
    """Factorize A, form S = G A^{-1} C_R and the LCP matrix of eq. (18).

    Args:
        A: The increment's (pseudo-)dynamic stiffness on all dofs.
        elements: The contact force elements.
        free: Free scalar dofs.
        plastic: Operators of the candidate yield planes, or None (no plasticity).
        factor: A factorization of A on the free dofs to reuse (e.g. when the candidate
            set of yield planes grows within an increment).

    Returns:
        The condensed system.

    Raises:
        RedundantContactError: If S is singular (redundant constraints, e.g. a rigid body
            on more contacts than its degrees of freedom).
    """
    timings = {"factorization": 0.0}
    start = time.perf_counter()
    if factor is None:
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
            # the Cholesky diagonal spans more than 1e4 (cond(W) above about 1e8): nearly
            # redundant pairs (e.g. a rigid block's corner pair beside a node pair) make
            # K_R = W^-1 lose the accuracy the LCP needs (measured: Lemke ends on a false
            # ray at a span of 3e4); the force-based condensation does not invert W
            if pivots.min() < 1e-4 * pivots.max():
                raise np.linalg.LinAlgError("W is numerically singular")
        except np.linalg.LinAlgError as error:
            raise RedundantContactError(
                "the contact constraints are redundant (S = G A^-1 C_R is singular): two pairs "
                "constrain the same motion; this needs the force-based condensation"
            ) from error
        W_inverse = scipy.linalg.cho_solve(cholesky, np.eye(count), check_finite=False)
        K_R = W_inverse.copy()
        K_R[1::2, :] *= -1.0  # K_R = J W^{-1}
        H = elements.H.toarray()
        M = -np.asarray(elements.M_c @ (K_R @ H))
    else:
        influence = np.zeros((len(free), 0))
        W_inverse = K_R = np.zeros((0, 0))
        H = np.zeros((0, 0))
        M = np.zeros((0, 0))
    system = CondensedSystem(free, factor, G, G_free, influence, K_R, M, elements)
    if plastic is not None and len(plastic):
        C_p_free = plastic.C_p[free]
        phi = factor.solve(np.asarray(C_p_free.todense()))
        Y_free = plastic.Y[:, free]
        gap_influence = np.asarray(G_free @ phi)  # G Phi (2P x m)
        yield_influence = np.asarray(Y_free @ influence)  # Y A^{-1} G^T (m x 2P)
        coupled = yield_influence @ W_inverse  # Y A^{-1} G^T W^{-1}
        plastic_block = plastic.H_p.toarray() - np.asarray(Y_free @ phi) + coupled @ gap_influence
        M = np.block(
            [
                [M, np.asarray(elements.M_c @ (K_R @ gap_influence))],
                [-coupled @ H, plastic_block],
            ]
        )
        system.M = M
        system.plastic = plastic
        system.plastic_influence = phi
        system.gap_influence = gap_influence
        system.yield_influence = yield_influence
    timings["schur"] = time.perf_counter() - start
    system.timings = timings
    return system


@dataclass
class ForceCondensedSystem(CondensedSystem):
    """The force-based condensation: contact forces as LCP unknowns (METHOD.md section 6).

    With the Delassus operator W = G A^{-1} G^T + D_k (positive semidefinite, singular
    when contact constraints are redundant), a pair's local relative displacement is
    g = b + W J R, b = g0 + G A^{-1} F. Friction goes through the two tangent directions
    (Stewart & Trinkle 1996, in 2D): tau = tau_1 - tau_2, with a slip magnitude lam.
    Per pair the unknowns are z = (p + T l, tau_1, tau_2, lam) and

        w = g_n - tan(psi) lam              >= 0  _|_  p + T l >= 0   (F3, the opening)
        w = lam - g_t                       >= 0  _|_  tau_1   >= 0
        w = lam + g_t                       >= 0  _|_  tau_2   >= 0
        w = p tan(phi) + c l - tau_1 - tau_2 >= 0  _|_  lam     >= 0   (F1, F2)

    that is the paper's interface law (eq. 16b-d), with the flows recovered as
    delta_1 = max(g_t, 0), delta_2 = max(-g_t, 0), delta_3 = g_n - tan(psi) |g_t|. In
    matrix form M = P^T W P + E with J R = P z - (T l, 0) and E the constant coupling of
    the four rows. W couples only pairs that share a body, so M is sparse.

    The forces are LCP unknowns in units of ``force_scale`` s = 1 / median diag(W) (and
    the slip rows divided by s), so that the Delassus block and the unit coupling of
    the friction rows have one scale: W is about 1 / (c m) for rigid bodies under the
    static pseudo-inertia, and without this scaling Lemke's pivot tolerances drop its
    entries (a false secondary ray).

    Attributes:
        delassus: Sparse W = G A^{-1} G^T + D_k (2P x 2P).
        force_scale: The force unit s of the LCP unknowns.
    """

    delassus: scipy.sparse.csr_matrix | None = None
    force_scale: float = 1.0

    condensation: ClassVar[str] = "force"
    unknowns_per_pair: ClassVar[int] = 4  # p + T l, tau_1, tau_2 and lam

    def lcp_vector(
        self,
        free_gap: np.ndarray,
        free_margin: np.ndarray | None = None,
        acting: np.ndarray | None = None,
    ) -> np.ndarray:
        """Return q of the force-based LCP for the free gap b = g0 + G (A^{-1} F).

        With ``acting`` R_0, ``free_gap`` is e = b + W J R_0 (see
        :meth:`CondensedSystem.lcp_vector`) and b = e - W J R_0.
        """
        if acting is not None:
            free_gap = free_gap - self.delassus @ apply_J(acting)
        tension = self.elements.K_fc[2::3]
        shift = np.zeros(free_gap.size)
        shift[0::2] = -tension  # the gap with only p = -T l acting
        loaded = free_gap + self.delassus @ shift
        cohesion = self.elements.K_fc[0::3]
        q = np.empty(self.contact_unknowns)
        q[0::4] = loaded[0::2]
        q[1::4] = -loaded[1::2]
        q[2::4] = loaded[1::2]
        q[3::4] = (cohesion - self.elements.friction * tension) / self.force_scale
        return q

    def recover(
        self, z: np.ndarray, free_gap: np.ndarray, acting: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the flows delta (3 per pair), no multipliers, and R = (p, tau).

        The gap is b + W J R, or with ``acting`` R_0 (``free_gap`` e = b + W J R_0)
        e + W J (R - R_0).
        """
        count = self.elements.friction.size
        z = z.reshape(count, 4) * np.array([self.force_scale] * 3 + [1.0])
        R = np.empty(2 * count)
        R[0::2] = z[:, 0] - self.elements.K_fc[2::3]
        R[1::2] = z[:, 1] - z[:, 2]
        gap = free_gap + self.delassus @ apply_J(R if acting is None else R - acting)
        delta = np.empty((count, 3))
        delta[:, 0] = np.maximum(gap[1::2], 0.0)
        delta[:, 1] = np.maximum(-gap[1::2], 0.0)
        delta[:, 2] = np.maximum(gap[0::2] - self.elements.dilation * np.abs(gap[1::2]), 0.0)
        return delta.ravel(), np.zeros(0), R


def condense_force_based(
    A: scipy.sparse.spmatrix,
    elements: ContactForceElements,
    free: np.ndarray,
    *,
    factor: SparseCholesky | None = None,
    dof_body: np.ndarray | None = None,
    pair_bodies: np.ndarray | None = None,
) -> ForceCondensedSystem:
    """Factorize A and form the Delassus operator W and the force-based LCP matrix.

    The bodies are disconnected, so A is block diagonal by body and A^{-1} G^T has
    nonzeros only on the dofs of each pair's two bodies: given ``dof_body`` and
    ``pair_bodies`` the influence and W are kept sparse (W couples only pairs that
    share a body).

    Args:
        A: The increment's (pseudo-)dynamic stiffness on all dofs.
        elements: The contact force elements.
        free: Free scalar dofs.
        factor: A factorization of A on the free dofs to reuse.
        dof_body: Body tag of each free dof.
        pair_bodies: (P, 2) body tags of each pair's point and segment.

    Returns:
        The condensed system (see :class:`ForceCondensedSystem`), with a sparse M
        (:func:`~dda_fenicsx.lcp.lemke` densifies small ones itself).
    """
    timings = {"factorization": 0.0}
    start = time.perf_counter()
    if factor is None:
        factor = SparseCholesky(A[free][:, free].tocsr())
        timings["factorization"] = time.perf_counter() - start
    start = time.perf_counter()
    G_free = elements.G[:, free].tocsr()
    count = elements.friction.size
    influence = factor.solve(np.asarray(G_free.T.todense())) if count else np.zeros((len(free), 0))
    if count and dof_body is not None and pair_bodies is not None:
        column_bodies = np.repeat(pair_bodies, 2, axis=0)  # (2P, 2)
        keep = (dof_body[:, None] == column_bodies[:, 0]) | (
            dof_body[:, None] == column_bodies[:, 1]
        )
        influence = scipy.sparse.csc_matrix(np.where(keep, influence, 0.0))
    else:
        influence = scipy.sparse.csc_matrix(influence)
    W = (G_free @ influence).tocsr() + scipy.sparse.diags(elements.compliance)
    W = (0.5 * (W + W.T)).tocsr()
    diagonal = np.abs(W.diagonal())
    force_scale = 1.0 / float(np.median(diagonal[diagonal > 0])) if (diagonal > 0).any() else 1.0
    pairs = np.arange(count)
    P = scipy.sparse.csr_matrix(
        (
            np.tile([1.0, -1.0, 1.0], count),
            (
                np.column_stack([2 * pairs, 2 * pairs + 1, 2 * pairs + 1]).ravel(),
                np.column_stack([4 * pairs, 4 * pairs + 1, 4 * pairs + 2]).ravel(),
            ),
        ),
        shape=(2 * count, 4 * count),
    )
    ones = np.ones(count)
    E = scipy.sparse.csr_matrix(
        (
            np.column_stack(
                [-elements.dilation, ones, ones, elements.friction, -ones, -ones]
            ).ravel(),
            (
                np.column_stack(
                    [4 * pairs, 4 * pairs + 1, 4 * pairs + 2] + [4 * pairs + 3] * 3
                ).ravel(),
                np.column_stack(
                    [4 * pairs + 3] * 3 + [4 * pairs, 4 * pairs + 1, 4 * pairs + 2]
                ).ravel(),
            ),
        ),
        shape=(4 * count, 4 * count),
    )
    M = (P.T @ (force_scale * W) @ P + E).tocsr()  # Lemke takes it sparse (lcp.py)
    timings["schur"] = time.perf_counter() - start
    return ForceCondensedSystem(
        free,
        factor,
        elements.G,
        G_free,
        influence,
        np.zeros((0, 0)),
        M,
        elements,
        timings=timings,
        delassus=W,
        force_scale=force_scale,
    )
