"""A warm basis of the force-based LCP solved through its own rows of W (docs/method.md, section 7).

In the steady state of a block system the basis of the last increment still solves the
increment's LCP, with no pivot. Lemke's direct start (:mod:`dda_fenicsx.lcp.direct`)
verifies it from the columns ``a`` of M, but M = s P^T W P + E must first be formed whole
and equilibrated: 4P rows of about 48 entries on a brick wall, most of the step's time.
Here only the basic rows are formed,

    M_aa = s (P_a^T G) A^{-1} (P_a^T G)^T + s P_a^T D_k P_a + E_aa,

by the block Delassus kernel (:func:`~dda_fenicsx.condensation.delassus.block_delassus`)
on the |a| signed rows of G (800 of the 8,992 unknowns of a resting 400-brick wall), and
every row of ``w = M z + q`` is evaluated through the operators,

    w = s P^T (W P z) + E z + q,    W P z = G A^{-1} G^T (P z) + D_k P z,

with A^{-1} by blocks. The basic rows are refined against that w while their residual
falls, as the direct start does.

A system of a few pairs (at most
:data:`~dda_fenicsx.condensation.force_based.DENSE_UNKNOWNS` unknowns) is the exception:
there the operators' arrays hold a few dozen entries and each of their calls costs more
than the arithmetic, so the condensation forms W dense from the dense G and A^{-1} (40 x
30 and 30 x 30 on a 10-block stack), M is gathered from it and its basic block factorized
by LAPACK; the acceptance test is the same.

**Acceptance without M.** Lemke's acceptance (:mod:`dda_fenicsx.lcp.polish`) reads
``|M|`` and the equilibration of the whole M; this test reads only z, w and q. With
``atol`` the rows' resolution, ``w~`` the computed w shrunk towards zero by it, and
every row's rounding ``r_i = 64 eps max(|q_i|, |(M z)_i|, max |q|)`` (its terms, with
``max |q|`` as the floor, the unit of a row of rounding size: the force scale s makes
the Delassus rows of a block system about one in size, and the LCP's unknowns gaps):

* basic unknowns that come out negative by at most 64 eps of the largest are rounding
  of a degenerate basis, and are clipped to zero (w recomputed); any other negative
  one fails the test;
* every row outside the basis is feasible up to its rounding, ``w~_i >= -r_i``;
* every basic row holds up to its rounding, ``|w~_i| <= r_i``;
* the global error ``||min(z, w~)|| / max(1, ||q||)`` is within lemke's default
  tolerance computed with ``|M z|`` (at most the one with ``|M| z``).

The reported ``row_error`` is the largest ``|w~_i| / (r_i / (64 eps))`` of the rows that
miss exact feasibility or complementarity (at most 64 eps). A point that misses the test
is left to lemke, which forms M (None is returned).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.arrays import concatenated_ranges
from dda_fenicsx.compiled import enabled, jit
from dda_fenicsx.condensation.delassus import block_delassus
from dda_fenicsx.condensation.force_based import ForceCondensedSystem
from dda_fenicsx.condensation.force_matrix import coupling_entries, coupling_values
from dda_fenicsx.lcp import LCPBasis, LCPResult, LCPStatus, default_max_pivots
from dda_fenicsx.lcp.direct import (
    _basis_factor,
    _DenseCholesky,
    _EquilibratedLU,
    _SymmetricLDL,
)
from dda_fenicsx.lcp.kernels import _unit_diagonal
from dda_fenicsx.lcp.polish import _REFINE_STEPS, _SQUARES_SAFE, _norm
from dda_fenicsx.lcp.types import DEFAULT_ROW_TOL, DEFAULT_TOL
from dda_fenicsx.sparse_products import compressed_matrix

__all__ = ["solve_basis"]

_EPS = float(np.finfo(float).eps)
_ROUNDING = 64 * _EPS  # a basic row's residual below this is rounding
_SIGNS = np.array([1.0, -1.0, 1.0, 0.0])  # P^T: rows n, -t, t of a pair; none for lam


def solve_basis(
    system: ForceCondensedSystem,
    q: npt.NDArray[np.float64],
    basis: LCPBasis,
    atol: npt.NDArray[np.float64] | None = None,
) -> LCPResult | None:
    """Solve a deferred force-based system's LCP on ``basis``, without forming M.

    Args:
        system: A force-based system whose W and M are deferred
            (:func:`~dda_fenicsx.condensation.condense_force_based` with ``deferred``).
        q: The LCP's q (:meth:`~dda_fenicsx.condensation.ForceCondensedSystem.lcp_vector`).
        basis: The warm basis (4 unknowns per pair: p + T l, tau_1, tau_2, lam; 1 for the
            normal-force LCP, :class:`~dda_fenicsx.condensation.NormalForceCondensedSystem`).
        atol: The resolution of each row of w
            (:meth:`~dda_fenicsx.condensation.ForceCondensedSystem.gap_tolerance`).

    Returns:
        The :class:`~dda_fenicsx.lcp.LCPResult` of the basic solution, as lemke reports
        one (no pivot, start ``"warm: basic rows"``), if it passes the acceptance test of
        the module docstring; else None (the caller solves the LCP with lemke).
    """
    if (
        system.blocks is None
        or system.unknowns_per_pair not in (1, 4)
        or basis.active.size != q.size
        or q.size != system.contact_unknowns
    ):
        return None
    if atol is None:
        resolution = np.zeros(q.size)
    elif np.shape(atol) == q.shape:
        resolution = atol
    else:
        resolution = np.broadcast_to(atol, q.size)
    a = np.flatnonzero(basis.active)
    if system.dense_delassus is not None:  # a few pairs: M itself, dense, is the cheapest
        matrix = _dense_lcp_matrix(system, system.dense_delassus)

        def product_of(z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return matrix @ z

    else:
        matrix = None

        def product_of(z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return _lcp_product(system, z)

    if matrix is not None and enabled():
        solved = _compiled_dense_point(matrix, q, basis, a, resolution)
        if solved is not _NOT_DEFINITE:
            return solved  # type: ignore[return-value]
    factor: _SymmetricLDL | _DenseCholesky | _EquilibratedLU | None = None
    if a.size:
        if matrix is not None:
            factor = _dense_basis_factor(matrix[np.ix_(a, a)], q.size)
        else:
            kept = _kept_factor(a, q.size)
            if kept is not None:  # the last increment's basis: its factor, refined
                solved = _refined_point(kept, product_of, q, basis, a, resolution)
                if solved is not None:
                    return solved
            block = _basic_block(system, a)
            factor = _basis_factor(block, _unit_diagonal(block), q.size)
            if factor is not None:  # kept first, in place of a stale one of this basis
                others = [kept for kept in _KEPT_FACTORS if not np.array_equal(kept[0], a)]
                _KEPT_FACTORS[:] = [(a.copy(), q.size, factor), *others[:1]]
        if factor is None:
            return None
    return _refined_point(factor, product_of, q, basis, a, resolution)


_Factor = _SymmetricLDL | _DenseCholesky | _EquilibratedLU
_KEPT_FACTORS: list[tuple[npt.NDArray[np.intp], int, _Factor]] = []
"""The factors of the last two sparse basic blocks M_aa, with their basic unknowns a and
LCP sizes (:func:`_kept_factor`)."""


def _kept_factor(a: npt.NDArray[np.intp], n: int) -> _Factor | None:
    """A kept factor of a basic block with these basic unknowns, in an LCP of size n.

    In the steady state of a block system the basis and the pairs stay and M_aa changes
    with the geometry only slightly from one increment to the next: the last increment's
    factor of M_aa, refined against this increment's M (:func:`_refined_point`), then
    solves the basic rows without forming or factorizing the block (the 100-brick
    wall's solve_basis in 0.28 ms instead of 0.61 ms). Whether it does is judged by the
    acceptance test itself, on this M: a factor of another block only costs the
    refinement's products before the block is factorized anew.
    """
    for kept_a, kept_n, factor in _KEPT_FACTORS:
        if kept_n == n and np.array_equal(kept_a, a):
            return factor
    return None


def _refined_point(
    factor: _SymmetricLDL | _DenseCholesky | _EquilibratedLU | None,
    product_of: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]],
    q: npt.NDArray[np.float64],
    basis: LCPBasis,
    a: npt.NDArray[np.intp],
    resolution: npt.NDArray[np.float64],
) -> LCPResult | None:
    """The basic point ``z_a = -M_aa^-1 q_a`` by ``factor``, refined against ``product_of``.

    Refined while the basic rows' residual falls (at most ``_REFINE_STEPS``), then judged
    by :func:`_accepted`; ``factor`` None: nothing basic.
    """
    z = np.zeros(q.size)
    if factor is not None:
        z[a] = factor.solve(-q[a])
    product = product_of(z)
    residual = float(np.abs(product[a] + q[a]).max(initial=0.0))
    for _ in range(_REFINE_STEPS if factor is not None else 0):
        if residual == 0.0:
            break
        trial = z.copy()
        trial[a] -= factor.solve(product[a] + q[a])  # type: ignore[union-attr]
        trial_product = product_of(trial)
        trial_residual = float(np.abs(trial_product[a] + q[a]).max(initial=0.0))
        if not trial_residual < residual:
            break
        z, product, residual = trial, trial_product, trial_residual
    return _accepted(product_of, z, product, q, basis, a, resolution)


def _basic_block(system: ForceCondensedSystem, a: npt.NDArray[np.intp]) -> scipy.sparse.csc_array:
    """``M_aa = s W_aa + E_aa`` from the signed rows ``P_a^T G`` of the basic unknowns."""
    pair, kind = _pairs_and_kinds(system, a)
    G = system.G_free
    row = np.where(kind == 0, 2 * pair, 2 * pair + 1)
    sign = _SIGNS[kind]
    lengths = np.where(kind == 3, 0, np.diff(G.indptr)[row])
    entries = concatenated_ranges(G.indptr[row], lengths)
    basic_rows = compressed_matrix(
        G.data[entries] * np.repeat(sign, lengths),
        G.indices[entries],
        np.concatenate([[0], np.cumsum(lengths)]),
        (a.size, G.shape[1]),
        sorted_indices=True,  # rows of G_free, whose indices are sorted
    )
    compliance = system.elements.compliance[row] * (kind != 3)
    cache = system.cache
    assert system.blocks is not None
    W, _, _, pattern = block_delassus(
        basic_rows,
        system.blocks,
        compliance,
        cache.basic_delassus if cache is not None else None,
        influence=False,
    )
    if cache is not None:
        cache.basic_delassus = pattern
    W.data *= system.force_scale  # s W_aa (W is this call's own)
    lam = np.flatnonzero(kind == 3)
    if not lam.size and enabled():  # the compiled W is exactly symmetric, its rows sorted:
        return compressed_matrix(  # its CSR arrays are those of its CSC form
            W.data, W.indices, W.indptr, W.shape, scipy.sparse.csc_array, sorted_indices=True
        )
    # E_aa: each pair's slip multiplier couples its four rows
    block = scipy.sparse.csc_array(W + _coupling_block(system, a, pair[lam]))
    block.sort_indices()
    return block


def _dense_lcp_matrix(
    system: ForceCondensedSystem, W: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """M = s P^T W P + E (or s W_nn for the normal-force LCP) as a dense array.

    ``W`` is the system's dense, symmetric W (``dense_delassus``), so M's Delassus part is
    exactly symmetric as the compiled block kernel's is (the sticking basis is factorized
    by Cholesky). ``P^T W P`` is gathered from W: unknown k of pair i reads W's row n
    (p + T l) or t (tau_1 with sign -1, tau_2 +1).
    """
    count = W.shape[0] // 2
    if system.unknowns_per_pair == 1:
        return system.force_scale * W[0::2, 0::2]
    gather, signs, coupling = _force_layout(count)
    # E: the slip multiplier's coupling of each pair's rows (0 there before: lam's sign)
    values = coupling_values(system.elements.dilation, system.elements.friction)
    if enabled():
        return _gathered(W.reshape(-1), gather, signs, system.force_scale, coupling, values)
    matrix = W.reshape(-1)[gather]
    matrix *= system.force_scale * signs
    matrix.reshape(-1)[coupling] = values
    return matrix


@jit()
def _gathered(flat, gather, signs, scale, coupling, values):  # pragma: no cover - compiled
    """``M = scale signs flat[gather]`` with ``values`` at the flat positions ``coupling``."""
    rows, columns = gather.shape
    matrix = np.empty((rows, columns))
    for i in range(rows):
        for j in range(columns):
            matrix[i, j] = scale * signs[i, j] * flat[gather[i, j]]
    out = matrix.reshape(-1)
    for k in range(coupling.size):
        out[coupling[k]] = values[k]
    return matrix


@functools.lru_cache(maxsize=8)
def _force_layout(
    count: int,
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.float64], npt.NDArray[np.intp]]:
    """Where M's entries come from in W, their signs, and E's flat positions in M.

    Unknown k of pair i reads W's row n (p + T l) or t (tau_1 with sign -1, tau_2 +1):
    the first array holds, for each entry of the 4P x 4P matrix, its flat position in
    the 2P x 2P W, the second the product of the two unknowns' signs. E's positions are
    those of :func:`~dda_fenicsx.condensation.force_matrix.coupling_entries`, in its
    order (its values are set there).
    """
    rows = (2 * np.arange(count)[:, None] + np.array([0, 1, 1, 0])).ravel()
    gather = rows[:, None] * (2 * count) + rows[None, :]
    unknown_signs = np.tile(_SIGNS, count)
    signs = np.outer(unknown_signs, unknown_signs)
    zeros = np.zeros(count)
    coupling_rows, coupling_columns, _ = coupling_entries(np.arange(count), zeros, zeros)
    coupling = coupling_rows * (4 * count) + coupling_columns
    for kept in (gather, signs, coupling):  # shared by the calls of the cache
        kept.flags.writeable = False
    return gather, signs, coupling


def _dense_basis_factor(
    block: npt.NDArray[np.float64], n: int
) -> _DenseCholesky | _EquilibratedLU | None:
    """The factorization of a dense basis block ``M_aa`` (:func:`_basis_factor`'s tests).

    Symmetric with a positive diagonal: LAPACK's Cholesky of its unit-diagonal form;
    otherwise the LU of its sparse form. None if it is singular.
    """
    diagonal = np.diagonal(block)
    if np.all(diagonal > 0.0) and np.array_equal(block, block.T):
        scale = 1.0 / np.sqrt(diagonal)
        factor = _DenseCholesky.of(scale[:, None] * block * scale[None, :], scale, n)
        if factor is not None:
            return factor
    return _EquilibratedLU.factor(scipy.sparse.csc_array(block), n)


_NOT_DEFINITE = object()  # the compiled point's basic block is no Cholesky's (LU then)


def _compiled_dense_point(
    matrix: npt.NDArray[np.float64],
    q: npt.NDArray[np.float64],
    basis: LCPBasis,
    a: npt.NDArray[np.intp],
    resolution: npt.NDArray[np.float64],
) -> LCPResult | None | object:
    """:func:`solve_basis` on a dense M in one compiled call (:func:`_dense_point`).

    Returns its result, None if the point misses the test, or ``_NOT_DEFINITE`` if the
    basic block is not symmetric positive definite to Cholesky's test (then the caller
    takes the LU of :func:`_dense_basis_factor`).
    """
    status, z, w, error, tol, row_error = _dense_point(
        matrix, q, basis.active, np.ascontiguousarray(resolution, dtype=np.float64), _REFINE_STEPS
    )
    if status == _POINT_NOT_DEFINITE:
        return _NOT_DEFINITE
    if status != _POINT_ACCEPTED:
        return None
    return _result(z, w, error, tol, row_error, basis)


_POINT_ACCEPTED, _POINT_MISSED, _POINT_NOT_DEFINITE = 0, 1, 2


@jit()
def _dense_point(matrix, q, active, resolution, refine_steps):  # pragma: no cover - compiled
    """The basic point of a dense M and its acceptance test, as :func:`solve_basis` does.

    The basic block ``M_aa`` is factorized by Cholesky in its unit-diagonal form
    ``D M_aa D`` (``D = diag(M_aa)^-1/2``) with :class:`_DenseCholesky`'s test: a
    symmetric block with a positive diagonal whose pivots ``R_ii^2`` are positive and
    span at most ``1 / (max(10, n) eps)``; else status 2 (not definite). ``z_a`` solves
    ``M_aa z_a = -q_a`` and is refined against ``w = M z + q`` while the basic rows'
    residual falls (at most ``refine_steps``); then the test of :func:`_accepted`.

    Returns:
        (status, z, w, error, tol, row_error): status 0 accepted, 1 missed, 2 not definite.
    """
    n = q.size
    size = 0
    for i in range(n):
        if active[i]:
            size += 1
    a = np.empty(size, dtype=np.int64)
    size = 0
    for i in range(n):
        if active[i]:
            a[size] = i
            size += 1
    eps = np.finfo(np.float64).eps
    z = np.zeros(n)
    empty = np.zeros(0)
    if size:
        scale = np.empty(size)
        for i in range(size):
            d = matrix[a[i], a[i]]
            if not d > 0.0:
                return _POINT_NOT_DEFINITE, z, empty, 0.0, 0.0, 0.0
            scale[i] = 1.0 / np.sqrt(d)
        upper = np.empty((size, size))
        for i in range(size):
            for j in range(size):
                value = matrix[a[i], a[j]]
                if value != matrix[a[j], a[i]]:
                    return _POINT_NOT_DEFINITE, z, empty, 0.0, 0.0, 0.0
                upper[i, j] = scale[i] * value * scale[j]
        # R^T R = D M_aa D, R upper triangular (row i of R in row i of upper)
        largest, smallest = 0.0, np.inf
        for i in range(size):
            pivot = upper[i, i]
            for k in range(i):
                pivot -= upper[k, i] * upper[k, i]
            if not pivot > 0.0:
                return _POINT_NOT_DEFINITE, z, empty, 0.0, 0.0, 0.0
            largest, smallest = max(largest, pivot), min(smallest, pivot)
            root = np.sqrt(pivot)
            upper[i, i] = root
            for j in range(i + 1, size):
                value = upper[i, j]
                for k in range(i):
                    value -= upper[k, i] * upper[k, j]
                upper[i, j] = value / root
        if not smallest > max(10, n) * eps * largest:
            return _POINT_NOT_DEFINITE, z, empty, 0.0, 0.0, 0.0
    product = np.zeros(n)
    residual = 0.0
    if size:
        right = np.empty(size)
        for i in range(size):
            right[i] = -q[a[i]]
        _cholesky_solve(upper, scale, right)
        for i in range(size):
            z[a[i]] = right[i]
        product = matrix @ z
        for i in range(size):
            residual = max(residual, abs(product[a[i]] + q[a[i]]))
        for _ in range(refine_steps):
            if residual == 0.0:
                break
            for i in range(size):
                right[i] = product[a[i]] + q[a[i]]
            _cholesky_solve(upper, scale, right)
            trial = z.copy()
            for i in range(size):
                trial[a[i]] -= right[i]
            trial_product = matrix @ trial
            trial_residual = 0.0
            for i in range(size):
                trial_residual = max(trial_residual, abs(trial_product[a[i]] + q[a[i]]))
            if not trial_residual < residual:
                break
            z, product, residual = trial, trial_product, trial_residual
    # the acceptance test of _accepted
    rounding = _ROUNDING
    if size:
        low, high = np.inf, 0.0
        for i in range(size):
            low, high = min(low, z[a[i]]), max(high, z[a[i]])
        if low < 0.0:
            if low < -rounding * high:
                return _POINT_MISSED, z, empty, 0.0, 0.0, 0.0
            z = np.maximum(z, 0.0)
            product = matrix @ z
    w = product + q
    q_max = 0.0
    for i in range(n):
        q_max = max(q_max, abs(q[i]))
    clipped = np.empty(n)
    violation = np.empty(n)
    unit = np.empty(n)
    for i in range(n):
        if not np.isfinite(w[i]):  # (numpy's minimum below would carry the NaN)
            return _POINT_MISSED, z, w, 0.0, 0.0, 0.0
        resolved = max(abs(w[i]) - resolution[i], 0.0)
        resolved = resolved if w[i] >= 0.0 else -resolved
        unit[i] = max(max(abs(q[i]), abs(product[i])), q_max)
        violation[i] = abs(resolved) if active[i] else max(-resolved, 0.0)
        if violation[i] > rounding * unit[i]:
            return _POINT_MISSED, z, w, 0.0, 0.0, 0.0
        clipped[i] = min(z[i], resolved)
    q_norm = max(1.0, _safe_norm(q))
    error = _safe_norm(clipped) / q_norm
    tol = DEFAULT_TOL * max(1.0, _safe_norm(product) / q_norm)
    if not error <= tol:
        return _POINT_MISSED, z, w, error, tol, 0.0
    row_error = 0.0
    for i in range(n):
        if violation[i] > 0.0:
            row_error = max(row_error, violation[i] / unit[i])
    return _POINT_ACCEPTED, z, w, error, tol, row_error


@jit()
def _cholesky_solve(upper, scale, right):  # pragma: no cover - compiled
    """``right <- M_aa^-1 right = D R^-1 R^-T D right`` in place (R upper, D ``scale``)."""
    size = right.size
    for i in range(size):
        right[i] *= scale[i]
    for i in range(size):  # R^T y = D b
        value = right[i]
        for k in range(i):
            value -= upper[k, i] * right[k]
        right[i] = value / upper[i, i]
    for i in range(size - 1, -1, -1):  # R x = y
        value = right[i]
        for k in range(i + 1, size):
            value -= upper[i, k] * right[k]
        right[i] = value / upper[i, i]
    for i in range(size):
        right[i] *= scale[i]


@jit()
def _safe_norm(x):  # pragma: no cover - compiled
    """``||x||_2`` as :func:`~dda_fenicsx.lcp.polish._norm` computes it."""
    squares = 0.0
    for value in x:
        squares += value * value
    if _SQUARES_SAFE[0] < squares < _SQUARES_SAFE[1]:
        return np.sqrt(squares)
    big = 0.0
    for value in x:
        big = max(big, abs(value))
    if big == 0.0 or not np.isfinite(big):
        return big
    squares = 0.0
    for value in x:
        squares += (value / big) * (value / big)
    return big * np.sqrt(squares)


def _pairs_and_kinds(
    system: ForceCondensedSystem, a: npt.NDArray[np.intp]
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """The pair of each unknown of ``a`` and its kind: 0 p + T l, 1 tau_1, 2 tau_2, 3 lam.

    The normal-force LCP (one unknown per pair) has only the first kind.
    """
    if system.unknowns_per_pair == 1:
        return a, np.zeros_like(a)
    return a // 4, a % 4


def _coupling_block(
    system: ForceCondensedSystem, a: npt.NDArray[np.intp], pairs: npt.NDArray[np.intp]
) -> scipy.sparse.csr_matrix:
    """E restricted to the unknowns ``a``, for the pairs whose lam is basic."""
    position = np.full(system.contact_unknowns, -1, dtype=np.intp)
    position[a] = np.arange(a.size)
    rows, cols, values = coupling_entries(
        pairs, system.elements.dilation[pairs], system.elements.friction[pairs]
    )
    keep = (position[rows] >= 0) & (position[cols] >= 0)
    return scipy.sparse.csr_matrix(
        (values[keep], (position[rows[keep]], position[cols[keep]])), shape=(a.size, a.size)
    )


def _lcp_product(
    system: ForceCondensedSystem, z: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``M z = s P^T (W P z) + E z`` through A^{-1}, without M (``s W_nn z``, one per pair)."""
    per_pair = z.reshape(-1, system.unknowns_per_pair)
    force = np.zeros(2 * per_pair.shape[0])
    force[0::2] = per_pair[:, 0]
    if system.unknowns_per_pair == 1:
        return system.force_scale * system.apply_delassus(force)[0::2]
    force[1::2] = per_pair[:, 2] - per_pair[:, 1]  # P z: (p + T l, -(tau_1 - tau_2))
    gap = system.force_scale * system.apply_delassus(force)
    slip = per_pair[:, 3]
    product = np.empty_like(per_pair)
    product[:, 0] = gap[0::2] - system.elements.dilation * slip
    product[:, 1] = slip - gap[1::2]
    product[:, 2] = slip + gap[1::2]
    product[:, 3] = system.elements.friction * per_pair[:, 0] - per_pair[:, 1] - per_pair[:, 2]
    return product.ravel()


def _accepted(
    product_of: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]],
    z: npt.NDArray[np.float64],
    product: npt.NDArray[np.float64],
    q: npt.NDArray[np.float64],
    basis: LCPBasis,
    a: npt.NDArray[np.intp],
    resolution: npt.NDArray[np.float64],
) -> LCPResult | None:
    """The result of the basic point ``z`` if it passes the test of the module docstring.

    ``product_of(z)`` is ``M z``.
    """
    basic = z[a]
    if basic.size and basic.min() < 0.0:
        if basic.min() < -_ROUNDING * basic.max(initial=0.0):
            return None
        z = np.maximum(z, 0.0)  # rounding of a degenerate basis
        product = product_of(z)
    w = product + q
    resolved = np.copysign(np.maximum(np.abs(w) - resolution, 0.0), w)
    q_max = float(np.abs(q).max(initial=0.0))
    unit = np.maximum(np.maximum(np.abs(q), np.abs(product)), q_max)
    outside = np.ones(q.size, dtype=bool)
    outside[a] = False
    violation = np.where(outside, np.maximum(-resolved, 0.0), np.abs(resolved))
    if np.any(violation > _ROUNDING * unit):
        return None
    q_norm = max(1.0, _norm(q))
    error = _norm(np.minimum(z, resolved)) / q_norm
    tol = DEFAULT_TOL * max(1.0, _norm(product) / q_norm)
    if not error <= tol:
        return None
    missed = violation > 0.0
    row_error = float((violation[missed] / unit[missed]).max(initial=0.0))
    return _result(z, w, error, tol, row_error, basis)


def _result(
    z: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    error: float,
    tol: float,
    row_error: float,
    basis: LCPBasis,
) -> LCPResult:
    """The :class:`~dda_fenicsx.lcp.LCPResult` of an accepted basic point (no pivot)."""
    return LCPResult(
        z=z,
        w=w,
        status=LCPStatus.SOLVED,
        pivots=0,
        error=error,
        tol=tol,
        basis=LCPBasis(basis.active.copy()),
        start="warm: basic rows",
        max_pivots=default_max_pivots(z.size),
        row_error=row_error,
        row_tol=DEFAULT_ROW_TOL,
    )
