"""The force-based condensation: the contact forces as LCP unknowns (docs/method.md, section 6).

Where the contact constraints are redundant, S = G A^{-1} C_R of the paper's condensation
(:mod:`dda_fenicsx.condensation.paper`) is singular; this condensation never inverts the
Delassus operator W = G A^{-1} G^T + D_k.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.compiled import enabled, jit
from dda_fenicsx.condensation.block_inverse import BlockDiagonalInverse, block_pattern, prepared
from dda_fenicsx.condensation.cache import CondensationCache
from dda_fenicsx.condensation.delassus import block_delassus, delassus_diagonal
from dda_fenicsx.condensation.factorization import SparseCholesky, factorize_free
from dda_fenicsx.condensation.force_matrix import force_lcp_matrix
from dda_fenicsx.condensation.paper import CondensedSystem, apply_J
from dda_fenicsx.condensation.rigid_modes import RigidModeSolver
from dda_fenicsx.contact import ContactForceElements
from dda_fenicsx.sparse_products import as_csr, matvec, select_columns, transposed

DENSE_UNKNOWNS = 100
"""A deferred system of at most this many LCP unknowns (25 pairs of the force-based LCP)
keeps W dense (``dense_delassus``), and its warm basis is solved from the dense M
(:func:`~dda_fenicsx.condensation.solve_basis`): there the operators' arrays hold a few
dozen entries and each of their calls costs more than the arithmetic. Measured
(``timeit``, the best of 9 x 300 calls on one system): a 10-block stack's 80 unknowns
214 us dense against 347 us through the operators; a 10-brick wall's 160 unknowns
221-316 us against 154-201 us (the dense arrays' work grows with the square of the
unknowns)."""


def _dense_delassus(
    G_free: scipy.sparse.csr_matrix,
    inverse: BlockDiagonalInverse,
    compliance: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """W = G A^{-1} G^T + D_k as a dense array from the dense G, symmetrized, and A^{-1} G^T.

    W is exactly symmetric, as the compiled block kernel's W is, so that the sticking
    basis of its LCP is factorized by Cholesky; the influence ``X = A^{-1} G^T`` gives
    the displacements of the pair forces (:meth:`ForceCondensedSystem.displacement`).
    """
    if enabled():
        G, blocks = as_csr(G_free), inverse.inverse
        return _compiled_dense_delassus(
            G.indptr, G.indices, G.data, G.shape[1], blocks.indptr, blocks.indices, blocks.data,
            compliance,
        )  # fmt: skip
    G = G_free.toarray()
    influence = np.asarray(inverse.inverse @ G.T)
    W = G @ influence
    W = 0.5 * (W + W.T)
    W.reshape(-1)[:: W.shape[0] + 1] += compliance  # the diagonal
    return W, influence


@jit()
def _compiled_dense_delassus(
    indptr, indices, data, columns, inverse_indptr, inverse_indices, inverse_data, compliance
):  # pragma: no cover - compiled
    """:func:`_dense_delassus` from the CSR arrays of G and of A^{-1} (block diagonal).

    ``X = A^{-1} G^T`` is read off the rows of the symmetric A^{-1} (its blocks are
    symmetrized when inverted), then ``W = G X``, symmetrized, plus the compliance.
    """
    rows = indptr.size - 1
    influence = np.zeros((columns, rows))  # X = A^-1 G^T
    for i in range(rows):
        for entry in range(indptr[i], indptr[i + 1]):
            k, g = indices[entry], data[entry]
            for block_entry in range(inverse_indptr[k], inverse_indptr[k + 1]):
                influence[inverse_indices[block_entry], i] += inverse_data[block_entry] * g
    W = np.zeros((rows, rows))
    for i in range(rows):
        for entry in range(indptr[i], indptr[i + 1]):
            k, g = indices[entry], data[entry]
            for j in range(rows):
                W[i, j] += g * influence[k, j]
    for i in range(rows):
        for j in range(i + 1, rows):
            mean = 0.5 * (W[i, j] + W[j, i])
            W[i, j] = mean
            W[j, i] = mean
        W[i, i] += compliance[i]
    return W, influence


@dataclass(eq=False)
class ForceCondensedSystem(CondensedSystem):
    """The force-based condensation: contact forces as LCP unknowns (docs/method.md, section 6).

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
        delassus: Sparse W = G A^{-1} G^T + D_k (2P x 2P), None while deferred.
        force_scale: The force unit s of the LCP unknowns.
        blocks: A^{-1} by blocks of a deferred system (W applied through it).
        cache: The condensation cache that W's patterns are kept in when it is formed.
        dense_delassus: W as a dense array (symmetrized), kept by a deferred system of at
            most ``DENSE_UNKNOWNS`` LCP unknowns (a few pairs), which applies W by it;
            else None.
        dense_influence: A^{-1} G^T (free dofs x 2P, dense) beside ``dense_delassus``:
            the displacements of the pair forces; else None.
    """

    delassus: scipy.sparse.csr_matrix | None = None
    force_scale: float = 1.0
    blocks: BlockDiagonalInverse | None = None
    cache: CondensationCache | None = field(default=None, repr=False)
    dense_delassus: npt.NDArray[np.float64] | None = field(default=None, repr=False)
    dense_influence: npt.NDArray[np.float64] | None = field(default=None, repr=False)

    condensation: ClassVar[str] = "force"
    unknowns_per_pair: ClassVar[int] = 4  # p + T l, tau_1, tau_2 and lam

    @property
    def deferred(self) -> bool:
        """True while W and M are not formed (see ``deferred`` of :func:`condense_force_based`)."""
        return self.M is None

    def lcp_matrix(self) -> scipy.sparse.csr_matrix:
        """M of the force-based LCP, formed with W (and A^{-1} G^T) if it was deferred."""
        if self.M is None:
            start = time.perf_counter()
            if self.blocks is None:
                raise ValueError("a deferred force-based system needs A^{-1} by blocks")
            influence, W, _ = _block_delassus(
                self.G_free, self.blocks, self.elements.compliance, self.cache
            )
            self.influence, self.delassus = influence, W
            self.M = self._laid_out(W, self.force_scale)
            self.timings["schur"] = self.timings.get("schur", 0.0) + time.perf_counter() - start
        return self.M

    def _laid_out(self, W: scipy.sparse.csr_matrix, force_scale: float) -> scipy.sparse.csr_matrix:
        """M = P^T s W P + E laid out from W (:func:`force_lcp_matrix`)."""
        return force_lcp_matrix(W, force_scale, self.elements.dilation, self.elements.friction)

    def apply_delassus(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """W x = G A^{-1} G^T x + D_k x: by the formed W, or by A^{-1} if W is deferred.

        A deferred system of a few pairs applies its dense W (``dense_delassus``).
        """
        if self.delassus is not None:
            return self.delassus @ x
        if self.dense_delassus is not None:
            return self.dense_delassus @ x
        if self.blocks is None:
            raise ValueError(
                "the force-based system has no Delassus operator W: build it with "
                "condense_force_based"
            )
        transpose = self._G_free_transpose
        influence = self.blocks.solve(matvec(transpose, x))
        return matvec(self.G_free, influence) + self.elements.compliance * x

    @functools.cached_property
    def _G_free_transpose(self) -> scipy.sparse.csc_matrix:
        """G_free^T, formed once (W is applied through it several times an increment).

        The CSR arrays of G_free are the CSC arrays of its transpose.
        """
        return transposed(self.G_free)

    def displacement(
        self,
        displacement_free_load: npt.NDArray[np.float64],
        R: npt.NDArray[np.float64],
        multipliers: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """Return Delta U_free = A^{-1} (F + C_R R), given A^{-1} F (16a)."""
        if self.delassus is not None:
            return super().displacement(displacement_free_load, R, multipliers)
        if self.dense_influence is not None:  # a few pairs: A^{-1} G^T kept dense
            return displacement_free_load + self.dense_influence @ apply_J(R)
        assert self.blocks is not None
        return displacement_free_load + self.blocks.solve(
            matvec(self._G_free_transpose, apply_J(R))
        )

    def _loaded_gap(
        self, free_gap: npt.NDArray[np.float64], acting: npt.NDArray[np.float64] | None
    ) -> npt.NDArray[np.float64]:
        """The gap b + W J (-T l, 0) with only p = -T l acting (b = e - W J R_0 with R_0)."""
        if acting is not None:
            free_gap = free_gap - self.apply_delassus(apply_J(acting))
        tension = self.elements.K_fc[2::3]
        if not tension.any():  # no tensile strength: no shift (W 0 adds nothing)
            return free_gap
        shift = np.zeros(free_gap.size)
        shift[0::2] = -tension
        return free_gap + self.apply_delassus(shift)

    def gap_tolerance(self, resolution: float) -> npt.NDArray[np.float64]:
        """Return the resolution of each row of q when every gap is known to ``resolution``.

        The opening and slip rows of each pair are gaps, known to ``resolution``; the
        strength row (forces, F1-F2) does not read the gap.
        """
        tolerance = np.zeros((self.elements.friction.size, 4))
        tolerance[:, :3] = resolution
        return tolerance.ravel()

    def lcp_vector(
        self,
        free_gap: npt.NDArray[np.float64],
        free_margin: npt.NDArray[np.float64] | None = None,
        acting: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """Return q of the force-based LCP for the free gap b = g0 + G (A^{-1} F).

        With ``acting`` R_0, ``free_gap`` is e = b + W J R_0 (see
        :meth:`CondensedSystem.lcp_vector`) and b = e - W J R_0.
        """
        loaded = self._loaded_gap(free_gap, acting)
        tension = self.elements.K_fc[2::3]
        cohesion = self.elements.K_fc[0::3]
        q = np.empty(self.contact_unknowns)
        q[0::4] = loaded[0::2]
        q[1::4] = -loaded[1::2]
        q[2::4] = loaded[1::2]
        q[3::4] = (cohesion - self.elements.friction * tension) / self.force_scale
        return q

    def recover(
        self,
        z: npt.NDArray[np.float64],
        free_gap: npt.NDArray[np.float64],
        acting: npt.NDArray[np.float64] | None = None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Return the flows delta (3 per pair), no multipliers, and R = (p, tau).

        The gap is b + W J R, or with ``acting`` R_0 (``free_gap`` e = b + W J R_0)
        e + W J (R - R_0).
        """
        count = self.elements.friction.size
        z = z.reshape(count, 4) * np.array([self.force_scale] * 3 + [1.0])
        R = np.empty(2 * count)
        R[0::2] = z[:, 0] - self.elements.K_fc[2::3]
        R[1::2] = z[:, 1] - z[:, 2]
        gap = free_gap + self.apply_delassus(apply_J(R if acting is None else R - acting))
        delta = np.empty((count, 3))
        delta[:, 0] = np.maximum(gap[1::2], 0.0)
        delta[:, 1] = np.maximum(-gap[1::2], 0.0)
        delta[:, 2] = np.maximum(gap[0::2] - self.elements.dilation * np.abs(gap[1::2]), 0.0)
        return delta.ravel(), np.zeros(0), R


@dataclass(eq=False)
class NormalForceCondensedSystem(ForceCondensedSystem):
    """The force-based condensation of frictionless pairs: the normal forces alone.

    With no friction, cohesion or dilation the shear forces vanish (tau_1 + tau_2 <= 0)
    and the LCP of :class:`ForceCondensedSystem` reduces to its normal rows: per pair the
    unknown z = p + T l and

        w = g_n = (b + W J R)_n >= 0  _|_  p + T l >= 0,

    M = s W_nn (the normal rows and columns of W). It is a quarter of the size and free
    of the degenerate tangential rows (tau_1 = w_1 = 0 at every pair), which is what the
    contact-stabilized scheme's projections solve every step.
    """

    unknowns_per_pair: ClassVar[int] = 1  # p + T l

    def _laid_out(self, W: scipy.sparse.csr_matrix, force_scale: float) -> scipy.sparse.csr_matrix:
        """M = s W_nn: the normal rows and columns of s W."""
        return (force_scale * W[0::2][:, 0::2]).tocsr()

    def gap_tolerance(self, resolution: float) -> npt.NDArray[np.float64]:
        """Return the resolution of each row of q: every row is a normal gap."""
        return np.full(self.elements.friction.size, float(resolution))

    def lcp_vector(
        self,
        free_gap: npt.NDArray[np.float64],
        free_margin: npt.NDArray[np.float64] | None = None,
        acting: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """Return q = (b + W J (-T l, 0))_n of the normal-force LCP (see the parent class)."""
        return self._loaded_gap(free_gap, acting)[0::2]

    def recover(
        self,
        z: npt.NDArray[np.float64],
        free_gap: npt.NDArray[np.float64],
        acting: npt.NDArray[np.float64] | None = None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Return the flows delta (3 per pair), no multipliers, and R = (p, 0)."""
        expanded = np.zeros((z.size, 4))
        expanded[:, 0] = z
        return super().recover(expanded.ravel(), free_gap, acting)


def _force_scale(diagonal: npt.NDArray[np.float64]) -> float:
    """The force scale ``s = 1 / median |diag W|`` over its nonzero entries (1 if none).

    The median of ``np.median`` (the mean of the two middle values of an even count),
    from one ``np.partition``: ``np.median``'s own checks cost some 30 us a step on a
    small block system.
    """
    positive = np.abs(diagonal)
    positive = positive[positive > 0]
    count = positive.size
    if not count:
        return 1.0
    middle = count // 2
    if count % 2:
        return 1.0 / float(np.partition(positive, middle)[middle])
    lower, upper = np.partition(positive, (middle - 1, middle))[middle - 1 : middle + 1]
    return 1.0 / float((lower + upper) / 2.0)


def condense_force_based(
    A: scipy.sparse.spmatrix,
    elements: ContactForceElements,
    free: npt.NDArray[np.int64],
    *,
    factor: SparseCholesky | RigidModeSolver | BlockDiagonalInverse | None = None,
    petsc_options: Mapping[str, Any] | None = None,
    petsc_options_prefix: str | None = None,
    dof_body: npt.NDArray[np.int64] | None = None,
    pair_bodies: npt.NDArray[np.int64] | None = None,
    cache: CondensationCache | None = None,
    normal_only: bool = False,
    deferred: bool = False,
) -> ForceCondensedSystem:
    """Factorize A and form the Delassus operator W and the force-based LCP matrix.

    The bodies are disconnected, so A is block diagonal by body and A^{-1} G^T has
    nonzeros only on the dofs of each pair's two bodies. Where A has small blocks (rigid
    bodies, DDA blocks) they are inverted all at once (:class:`BlockDiagonalInverse`),
    W = G A^{-1} G^T + D_k is summed over the blocks the pairs share
    (:func:`~dda_fenicsx.condensation.delassus.block_delassus`) and the FE bodies' part
    is solved only for the pairs that touch them: everything stays sparse. With FE
    bodies only, A^{-1} G^T is solved for all pairs and, given ``dof_body`` and
    ``pair_bodies``, kept on each pair's bodies. M = P^T s W P + E is laid out from W
    (:func:`~dda_fenicsx.condensation.force_matrix.force_lcp_matrix`).

    Args:
        A: The increment's (pseudo-)dynamic stiffness on all dofs.
        elements: The contact force elements.
        free: Free scalar dofs.
        factor: A factorization of A on the free dofs to reuse.
        petsc_options: The PETSc options of the factorization of A when ``factor`` is
            None (:class:`~dda_fenicsx.condensation.SparseCholesky`; None: MUMPS Cholesky).
        petsc_options_prefix: Their options prefix (None: a prefix of its own).
        dof_body: Body tag of each free dof (None: A's blocks are its connected parts).
        pair_bodies: (P, 2) body tags of each pair's point and segment.
        cache: Patterns and the FE bodies' factorization kept from the previous
            condensation and reused while unchanged (:class:`CondensationCache`), or None.
        normal_only: Frictionless pairs (no friction, cohesion or dilation): the LCP of
            the normal forces alone (:class:`NormalForceCondensedSystem`).
        deferred: Where A has small blocks only (rigid bodies and DDA blocks), form
            neither W nor M (of either LCP, ``normal_only`` or not): the system applies
            W through A^{-1} and forms both at its first
            :meth:`~ForceCondensedSystem.lcp_matrix`, so that a warm basis can be
            solved through its own rows of W alone
            (:func:`~dda_fenicsx.condensation.solve_basis`). The force scale s comes
            from diag(W) = diag(G A^{-1} G^T) + D_k, formed without W, except for a
            system of at most ``DENSE_UNKNOWNS`` LCP unknowns, which keeps W dense
            (``dense_delassus``).

    Returns:
        The condensed system (see :class:`ForceCondensedSystem`), with a sparse M
        (:func:`~dda_fenicsx.lcp.lemke` densifies small ones itself).
    """
    factor, seconds = factorize_free(
        A, free, factor, petsc_options, petsc_options_prefix, dof_body=dof_body, cache=cache
    )
    timings = {"factorization": seconds}
    start = time.perf_counter()
    G_free = select_columns(elements.G, free)
    count = elements.friction.size
    inverse = factor if isinstance(factor, BlockDiagonalInverse) else None
    if not isinstance(factor, BlockDiagonalInverse) and count:
        inverse = _given_blocks(A, free, factor, dof_body, cache)  # its small blocks from A
    if normal_only and (
        np.any(elements.friction) or np.any(elements.dilation) or np.any(elements.K_fc[0::3])
    ):
        raise ValueError(
            "normal_only=True takes frictionless pairs only (no friction, cohesion or "
            "dilation): use the full force-based LCP"
        )
    kind = NormalForceCondensedSystem if normal_only else ForceCondensedSystem
    small_only = isinstance(inverse, BlockDiagonalInverse) and not inverse.pattern.large.size
    if deferred and count and small_only:
        assert inverse is not None
        dense = influence = None
        if kind.unknowns_per_pair * count <= DENSE_UNKNOWNS:
            dense, influence = _dense_delassus(G_free, inverse, elements.compliance)
            diagonal = np.diagonal(dense).copy()
        else:
            diagonal = delassus_diagonal(G_free, inverse, elements.compliance)
        system = kind(
            free,
            factor,
            elements.G,
            G_free,
            None,
            np.zeros((0, 0)),
            None,
            elements,
            timings={**timings, "schur": time.perf_counter() - start},
            force_scale=_force_scale(diagonal),
            blocks=inverse,
            cache=cache,
            dense_delassus=dense,
            dense_influence=influence,
        )
        if cache is not None:
            cache.hold(system)
        return system
    if not count:
        influence = scipy.sparse.csc_matrix((len(free), 0))
        W = scipy.sparse.csr_matrix((0, 0))
        diagonal = np.zeros(0)
    elif inverse is not None:
        influence, W, diagonal = _block_delassus(G_free, inverse, elements.compliance, cache)
    else:
        influence, W = _solved_delassus(G_free, factor, elements, dof_body, pair_bodies)
        diagonal = W.diagonal()
    force_scale = _force_scale(diagonal)
    system = kind(
        free,
        factor,
        elements.G,
        G_free,
        influence,
        np.zeros((0, 0)),
        None,
        elements,
        timings=timings,
        delassus=W,
        force_scale=force_scale,
    )
    system.M = system._laid_out(W, force_scale)
    timings["schur"] = time.perf_counter() - start
    if cache is not None:
        cache.hold(system)
    return system


def _given_blocks(
    A: scipy.sparse.spmatrix,
    free: npt.NDArray[np.int64],
    factor: SparseCholesky | RigidModeSolver,
    dof_body: npt.NDArray[np.int64] | None,
    cache: CondensationCache | None,
) -> BlockDiagonalInverse | None:
    """A^{-1} by blocks for a given factorization: small blocks from A, the rest by it.

    The factorization is of A on the free dofs, or (a :class:`RigidModeSolver`) equal to
    it but on its floating FE bodies, which it solves itself. None if A has no small
    block (the factorization solves for all the pairs).
    """
    A_free = prepared(A[free][:, free])
    if isinstance(factor, RigidModeSolver) and factor.bodies:
        # its floating FE bodies are solved with K + c Pi, not with their blocks of A
        held = np.concatenate([body.dofs for body in factor.bodies])
        pattern = block_pattern(A_free, dof_body, large=held)
    else:
        previous = cache.blocks if cache is not None else None
        matched = previous is not None and previous.matches(A_free)
        pattern = previous if matched and previous else block_pattern(A_free, dof_body)
        if cache is not None:
            cache.blocks = pattern
    if not pattern.groups:
        return None
    return BlockDiagonalInverse(A_free, dof_body, factor=factor, pattern=pattern)


def _block_delassus(
    G_free: scipy.sparse.csr_matrix,
    inverse: BlockDiagonalInverse,
    compliance: npt.NDArray[np.float64],
    cache: CondensationCache | None,
) -> tuple[scipy.sparse.csc_matrix, scipy.sparse.csr_matrix, npt.NDArray[np.float64]]:
    """A^{-1} G^T, W and its diagonal by blocks: small blocks' terms, FE bodies' product."""
    W, diagonal, small, pattern = block_delassus(
        G_free, inverse, compliance, cache.delassus if cache is not None else None
    )
    if cache is not None:
        cache.delassus = pattern
    large = inverse.pattern.large
    if not large.size:
        assert small is not None
        return small, W, diagonal
    influence = inverse.solve_sparse(G_free.T)
    part = (G_free[:, large] @ influence[large]).tocsr()
    W = (W + 0.5 * (part + part.T)).tocsr()
    W.sort_indices()
    return influence, W, W.diagonal()


def _solved_delassus(
    G_free: scipy.sparse.csr_matrix,
    factor: SparseCholesky | RigidModeSolver | BlockDiagonalInverse,
    elements: ContactForceElements,
    dof_body: npt.NDArray[np.int64] | None,
    pair_bodies: npt.NDArray[np.int64] | None,
) -> tuple[scipy.sparse.csc_matrix, scipy.sparse.csr_matrix]:
    """A^{-1} G^T solved for all the pairs (FE bodies), kept on the pairs' bodies, and W."""
    influence = factor.solve(np.asarray(G_free.T.todense()))
    if dof_body is not None and pair_bodies is not None:
        column_bodies = np.repeat(pair_bodies, 2, axis=0)  # (2P, 2)
        keep = (dof_body[:, None] == column_bodies[:, 0]) | (
            dof_body[:, None] == column_bodies[:, 1]
        )
        influence = np.where(keep, influence, 0.0)
    sparse_influence = scipy.sparse.csc_matrix(influence)
    W = (G_free @ sparse_influence).tocsr() + scipy.sparse.diags(elements.compliance)
    return sparse_influence, (0.5 * (W + W.T)).tocsr()
