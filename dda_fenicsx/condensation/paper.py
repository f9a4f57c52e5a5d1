"""Reduction of an increment to one standard LCP, and recovery (paper eq. 17-18).

The increment equations (docs/method.md, section 5) are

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
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.sparse

from dda_fenicsx.condensation.block_inverse import BlockDiagonalInverse
from dda_fenicsx.condensation.cache import CondensationCache
from dda_fenicsx.condensation.factorization import (
    FactorizationReport,
    SparseCholesky,
    factorize_free,
)
from dda_fenicsx.condensation.rigid_modes import RigidModeSolver
from dda_fenicsx.contact import ContactForceElements
from dda_fenicsx.errors import DDAError
from dda_fenicsx.lcp import MixedLCP
from dda_fenicsx.plasticity import PlasticOperators

PLASTIC_LCPS = ("auto", "dense")
"""The forms of the LCP of the plastic multipliers (``plastic_lcp`` of :func:`condense`)."""


def apply_J(R: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Return J R, J = diag(1, -1) per pair (C_R = G^T J): the tangential parts change sign."""
    J_R = np.array(R, dtype=float)
    J_R[1::2] *= -1.0
    return J_R


class RedundantContactError(DDAError):
    """Raised when S = G A^{-1} C_R is singular: the contact constraints are redundant."""


@dataclass(eq=False)
class CondensedSystem(FactorizationReport):
    """The factorized operators of one increment (everything that does not depend on F).

    Attributes:
        free: Indices of the free (not prescribed) scalar dofs.
        factor: The factorization of A restricted to the free dofs.
        G: Contact kinematic operator on all dofs.
        G_free: Its columns of the free dofs.
        influence: A^{-1} G_free^T (free dofs x 2P): dense, or sparse in the
            force-based condensation (None while it is deferred).
        K_R: Dense S^{-1} (2P x 2P).
        M: The LCP matrix of eq. (18), (3P + m) x (3P + m) (sparse in the force-based
            condensation; None while it is deferred: read it by :meth:`lcp_matrix`).
        elements: The contact force elements.
        plastic: The candidate yield planes' operators, or None.
        plastic_influence: Dense Phi = A^{-1} C_p on the free dofs (free dofs x m); None
            in the structured form (``M`` a :class:`~dda_fenicsx.lcp.MixedLCP`).
        gap_influence: Dense G Phi (2P x m).
        yield_influence: Dense Y A^{-1} G^T (m x 2P).
        timings: Seconds spent in 'factorization' and 'schur'.
    """

    free: npt.NDArray[np.int64]
    factor: SparseCholesky | RigidModeSolver | BlockDiagonalInverse
    G: scipy.sparse.csr_matrix
    G_free: scipy.sparse.csr_matrix
    influence: Any
    K_R: npt.NDArray[np.float64]
    M: Any
    elements: ContactForceElements
    plastic: PlasticOperators | None = None
    plastic_influence: npt.NDArray[np.float64] | None = None
    gap_influence: npt.NDArray[np.float64] | None = None
    yield_influence: npt.NDArray[np.float64] | None = None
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
    def planes(self) -> npt.NDArray[np.integer]:
        """Global ids of the candidate yield planes (the last entries of z)."""
        return self.plastic.planes if self.plastic is not None else np.zeros(0, dtype=np.int64)

    def lcp_matrix(self) -> Any:
        """M of the increment's LCP (eq. 18), formed by the condensation."""
        return self.M

    def solve(self, force_free: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Return A^{-1} f on the free dofs."""
        return self.factor.solve(force_free)

    def solve_split(
        self, force_free: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Return A^{-1} f and its deformation (see :meth:`RigidModeSolver.solve_split`).

        Without floating FE bodies split by a :class:`RigidModeSolver`, both are A^{-1} f.
        """
        if isinstance(self.factor, RigidModeSolver):
            return self.factor.solve_split(force_free)
        x = self.factor.solve(force_free)
        return x, x

    def free_margin(
        self, increment: npt.NDArray[np.float64], displacement_load: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """Return m = r - a.sigma_t - Y (increment + A^{-1} F): the elastic trial's margins."""
        if self.plastic is None:
            return np.zeros(0)
        Y = self.plastic.Y
        return self.plastic.margin - Y @ increment - Y[:, self.free] @ displacement_load

    def gap_tolerance(self, resolution: float) -> npt.NDArray[np.float64]:
        """Return the resolution of each row of q when every gap is known to ``resolution``.

        q of eq. (18) is affine in the gap b: its rows are K_fc + M_c K_R b and
        m + Y A^-1 C_R K_R b, so a rounding of ``resolution`` in every entry of b moves
        them by at most ``|M_c| |K_R| r e`` and ``|Y A^-1 G^T J| |K_R| r e``: the
        ``atol`` of :func:`~dda_fenicsx.lcp.lemke`.
        """
        spread = np.abs(self.K_R) @ np.full(self.K_R.shape[1], float(resolution))
        contact = abs(self.elements.M_c) @ spread
        if self.plastic is None:
            return contact
        plastic = np.abs(_plastic_operator(self.yield_influence)) @ spread
        return np.concatenate([contact, plastic])

    def lcp_vector(
        self,
        free_gap: npt.NDArray[np.float64],
        free_margin: npt.NDArray[np.float64] | None = None,
        acting: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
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
        if free_margin is None:
            raise ValueError("with candidate yield planes, q needs free_margin (see free_margin)")
        W_inverse_b = apply_J(self.K_R @ free_gap)  # W^-1 e = J K_R e (m has Y A^-1 C_R R_0)
        plastic = free_margin + _plastic_operator(self.yield_influence) @ W_inverse_b
        return np.concatenate([contact, plastic])

    def recover(
        self,
        z: npt.NDArray[np.float64],
        free_gap: npt.NDArray[np.float64],
        acting: npt.NDArray[np.float64] | None = None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Return the flows delta, the plastic multipliers and R (eq. 17) from the LCP's z.

        ``acting``: see :meth:`lcp_vector`.
        """
        delta, multipliers = self.split(z)
        return delta, multipliers, self.contact_forces(delta, free_gap, multipliers, acting)

    def split(
        self, z: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Split the LCP unknowns into the contact flows delta and the multipliers."""
        count = self.contact_unknowns
        return z[:count], z[count:]

    def contact_forces(
        self,
        delta: npt.NDArray[np.float64],
        free_gap: npt.NDArray[np.float64],
        multipliers: npt.NDArray[np.float64] | None = None,
        acting: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """Return the pair forces R = K_R (H delta - b - G Phi Delta lambda) (eq. 17).

        With ``acting`` R_0 (``free_gap`` then e = b + W J R_0, see :meth:`lcp_vector`):
        R = R_0 + K_R (H delta - e - G Phi Delta lambda).
        """
        target = self.elements.H @ delta - free_gap
        if multipliers is not None and multipliers.size:
            target = target - _plastic_operator(self.gap_influence) @ multipliers
        if acting is not None:
            return acting + self.K_R @ target
        return self.K_R @ target

    def displacement(
        self,
        displacement_free_load: npt.NDArray[np.float64],
        R: npt.NDArray[np.float64],
        multipliers: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """Return Delta U_free = A^{-1} (F + C_R R + C_p Delta lambda), given A^{-1} F (16a)."""
        result = displacement_free_load + self.influence @ apply_J(R)
        if multipliers is not None and multipliers.size:
            if isinstance(self.M, MixedLCP):  # the structured form: one solve
                return result + self.M.solve(self.M.C @ multipliers)
            result = result + _plastic_operator(self.plastic_influence) @ multipliers
        return result


def _structured(
    plastic_lcp: str,
    contact_rows: int,
    factor: SparseCholesky | RigidModeSolver | BlockDiagonalInverse,
) -> bool:
    """True if the plastic LCP is kept structured (see ``plastic_lcp`` of :func:`condense`)."""
    return plastic_lcp != "dense" and not contact_rows and isinstance(factor, SparseCholesky)


def _plastic_operator(operator: npt.NDArray[np.float64] | None) -> npt.NDArray[np.float64]:
    """An operator of the candidate yield planes, which :func:`condense` sets with them.

    Raises:
        ValueError: If the system was condensed without yield planes.
    """
    if operator is None:
        raise ValueError(
            "the system was condensed without candidate yield planes: it has no plastic "
            "operators (pass plastic= to condense)"
        )
    return operator


def condense(
    A: scipy.sparse.spmatrix,
    elements: ContactForceElements,
    free: npt.NDArray[np.int64],
    plastic: PlasticOperators | None = None,
    *,
    factor: SparseCholesky | RigidModeSolver | BlockDiagonalInverse | None = None,
    petsc_options: Mapping[str, Any] | None = None,
    petsc_options_prefix: str | None = None,
    dof_body: npt.NDArray[np.int64] | None = None,
    cache: CondensationCache | None = None,
    plastic_lcp: str = "auto",
) -> CondensedSystem:
    """Factorize A, form S = G A^{-1} C_R and the LCP matrix of eq. (18).

    Args:
        A: The increment's (pseudo-)dynamic stiffness on all dofs.
        elements: The contact force elements.
        free: Free scalar dofs.
        plastic: Operators of the candidate yield planes, or None (no plasticity).
        factor: A factorization of A on the free dofs to reuse (e.g. when the candidate
            set of yield planes grows within an increment).
        petsc_options: The PETSc options of the factorization of A when ``factor`` is
            None (:class:`~dda_fenicsx.condensation.SparseCholesky`; None: MUMPS Cholesky).
        petsc_options_prefix: Their options prefix (None: a prefix of its own).
        dof_body: Body tag of each free dof (None: A's blocks are its connected parts).
        cache: Patterns and the FE bodies' factorization kept from the previous
            condensation and reused while unchanged (:class:`CondensationCache`), or None.
        plastic_lcp: The form of the LCP of the plastic multipliers: ``"dense"`` forms
            M = H_p - Y A^{-1} C_p (one solve per candidate plane); ``"auto"`` (default)
            keeps it in its sparse blocks (:class:`~dda_fenicsx.lcp.MixedLCP`: one solve
            per product, no dense matrix) where that applies, an increment without
            contact pairs with A factorized as it is (a :class:`SparseCholesky`), and
            forms it densely elsewhere.

    Where A has small blocks (rigid bodies, DDA blocks) its factorization is a
    :class:`BlockDiagonalInverse` and A^{-1} G^T is formed by blocks, sparse, before W
    (dense here, as K_R = W^{-1} is).

    Returns:
        The condensed system.

    Raises:
        RedundantContactError: If S is singular (redundant constraints, e.g. a rigid body
            on more contacts than its degrees of freedom).
    """
    factor, seconds = factorize_free(
        A, free, factor, petsc_options, petsc_options_prefix, dof_body=dof_body, cache=cache
    )
    timings = {"factorization": seconds}
    start = time.perf_counter()
    G = elements.G
    G_free = G[:, free].tocsr()
    count = G.shape[0]
    if count:
        if isinstance(factor, BlockDiagonalInverse):
            influence = factor.solve_sparse(G_free.T).toarray()
        else:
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
    if plastic_lcp not in PLASTIC_LCPS:
        raise ValueError(f"plastic_lcp must be one of {list(PLASTIC_LCPS)}, got {plastic_lcp!r}")
    if plastic is not None and len(plastic) and _structured(plastic_lcp, count, factor):
        # M = H_p - Y A^-1 C_p in its sparse blocks (count == 0: no contact rows)
        A_free = scipy.sparse.csr_matrix(A)[free][:, free]
        system.M = MixedLCP(
            A_free,
            plastic.C_p[free],
            plastic.Y[:, free],
            plastic.H_p,
            factor.solve,
            groups=plastic.points,  # a point's planes enter block exchanges one at a time
        )
        system.plastic = plastic
        system.gap_influence = np.zeros((0, len(plastic)))
        system.yield_influence = np.zeros((len(plastic), 0))
    elif plastic is not None and len(plastic):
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
    if cache is not None:
        cache.hold(system)
    return system
