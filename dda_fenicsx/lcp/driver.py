"""The public driver :func:`lemke`: checks, scaling, warm start, cold path, verdict.

:func:`lemke` checks the data, limits BLAS to one thread for moderate n
(:mod:`dda_fenicsx.lcp.blas`), builds the scaled problem (dense, or the revised sparse
method for a sparse M with ``n >= SPARSE_CROSSOVER``), tries the warm-start basis
(for a sparse M first through its own columns only, :mod:`~dda_fenicsx.lcp.direct`),
follows the cold path, polishes and repairs its end and reports an
:class:`~dda_fenicsx.lcp.types.LCPResult`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse

from dda_fenicsx.lcp.blas import _one_blas_thread
from dda_fenicsx.lcp.checks import _check_inputs, _check_resolution
from dda_fenicsx.lcp.direct import _ActiveColumns, _direct_point, _without_degenerate
from dda_fenicsx.lcp.path import (
    MISSED_TOLERANCE,
    _cold_path,
    _from_complementary,
    _PathEnd,
    _repair,
)
from dda_fenicsx.lcp.polish import _path_point, _Point, _point
from dda_fenicsx.lcp.rules import _PathRules
from dda_fenicsx.lcp.scaling import _ScaledLCP
from dda_fenicsx.lcp.sparse import _FINE_PERTURBATION, _SparseScaledLCP
from dda_fenicsx.lcp.structured import MixedLCP, _MixedScaledLCP
from dda_fenicsx.lcp.types import (
    DEFAULT_ROW_TOL,
    DEFAULT_TOL,
    LCPBasis,
    LCPResult,
    LCPStatus,
    default_max_pivots,
)

SPARSE_CROSSOVER = 500
"""Sparse ``M`` with fewer rows than this is densified and solved by the dense path."""

_WARM_PIVOTS_PER_N = 1.0  # pivoting from a warm basis stops after max(50, this * n)


def _result(
    point: _Point,
    status: LCPStatus,
    active: npt.NDArray[np.bool_],
    pivots: int,
    start: str,
    cap: int,
    **extra: Any,
) -> LCPResult:
    if status is LCPStatus.SOLVED and not point.ok:
        status = LCPStatus.NUMERICAL_FAILURE
        extra["detail"] = (
            f"complementary basis found, but {point.why_not()} (ill-conditioned basis)"
        )
    return LCPResult(
        z=point.z,
        w=point.w,
        status=status,
        pivots=pivots,
        error=point.error,
        tol=point.tol,
        row_error=point.row_error,
        row_tol=point.row_tol,
        basis=LCPBasis(active),
        start=start,
        max_pivots=cap,
        **extra,
    )


def lemke(
    M: npt.ArrayLike | scipy.sparse.sparray | scipy.sparse.spmatrix,
    q: npt.ArrayLike,
    *,
    d: npt.ArrayLike | None = None,
    basis: LCPBasis | None = None,
    tol: float | None = None,
    max_pivots: int | None = None,
    atol: npt.ArrayLike | None = None,
    cold_start: bool = True,
) -> LCPResult:
    """Solve the LCP ``w = M z + q, z >= 0, w >= 0, z^T w = 0`` by Lemke's method.

    This is docs/method.md, eq. (18), solved as in section 7. The algorithm is described
    in the modules of :mod:`dda_fenicsx.lcp`: scaling and covering vector
    (:mod:`~dda_fenicsx.lcp.scaling`), condensed tableau with BLAS rank-1 pivots
    (:mod:`~dda_fenicsx.lcp.dense`), lexicographic ratio test preferring z0
    (:mod:`~dda_fenicsx.lcp.rules`), refactorization, repair and warm start
    (:mod:`~dda_fenicsx.lcp.path`), polishing with global and per-row acceptance
    (:mod:`~dda_fenicsx.lcp.polish`), and the sparse path, the revised method with
    sparse LU and eta updates (:mod:`~dda_fenicsx.lcp.sparse`).

    Args:
        M: n x n matrix (need not be symmetric): a dense array, or any ``scipy.sparse``
            matrix or array, which is solved without forming a dense n x n array when
            ``n >= SPARSE_CROSSOVER``.
        q: Vector of length n.
        d: Covering vector of the artificial variable z0, ``w = M z + q + d z0``;
            positive. Default: all ones, or the row scales ``R^-1 e`` of the Ruiz
            equilibration when they span more than a factor 1024 (each row covered in
            its own scale).
        basis: A :class:`~dda_fenicsx.lcp.LCPBasis` from an earlier
            :class:`~dda_fenicsx.lcp.LCPResult` (or built from an active set) to
            warm-start from. Any basis of the right size is safe: a stale or unrelated
            one only costs time, never correctness. For a sparse M the given basis is
            first tried through its own columns of M only (no pivot, no n x n work:
            :mod:`~dda_fenicsx.lcp.direct`). See also
            :func:`~dda_fenicsx.lcp.contact_basis` for a start from a contact state.
        tol: Accepted error ``||min(z, w)||_2 / max(1, ||q||_2)``. Default:
            ``DEFAULT_TOL * max(1, || |M| |z| ||_2 / max(1, ||q||_2))``, i.e. 1e-12
            relative to the size of the terms in ``M z + q``. Every row must besides
            be solved to ``max(tol, DEFAULT_ROW_TOL)`` (default ``DEFAULT_ROW_TOL`` =
            1e-9) in its own scale ``s_i = max(|q_i|, (|M| z)_i, alpha / R_i)``; see
            :attr:`~dda_fenicsx.lcp.LCPResult.row_error`.
        max_pivots: Pivot cap over all phases; default
            :func:`~dda_fenicsx.lcp.default_max_pivots` (``max(10_000, 50 n)``).
        atol: The absolute resolution of each row of ``w`` (a scalar or a vector of
            length n, in the units of w; default none): how precisely the caller's q
            is known. Both acceptance tests measure ``w_i`` shrunk towards zero by
            ``atol_i``, so a violation below the data's own rounding (a gap of 1e-15 m
            between rigid blocks that abut exactly) is not counted; the result's ``w``
            is the computed one, and its ``error``/``row_error`` are those of the shrunk
            w (:mod:`~dda_fenicsx.lcp.polish`).
        cold_start: Follow the cold path when the warm start from ``basis`` fails
            (default). False reports how the warm path ended instead (its secondary ray,
            the cap of ``max(50, n)`` pivots, or a basis missing the tolerance), for a
            caller with a better fallback: a plastic increment past its limit load,
            whose warm path from the last increment ends on the collapse mechanism
            while a cold path can wander for tens of thousands of pivots.

    Returns:
        An :class:`~dda_fenicsx.lcp.LCPResult`. Its status is ``SOLVED`` only if
        ``error <= tol`` and ``row_error <= row_tol``.

    Raises:
        ValueError: non-square M, shape mismatch, NaN or inf in the data, a d that is
            not positive, a basis of the wrong size, or a non-positive tol/max_pivots.
        TypeError: a basis that is not an :class:`~dda_fenicsx.lcp.LCPBasis`, or complex
            M, q or d (the error is also a ValueError, as a complex sparse M raised
            before).

    For ``64 <= n < 1000``, and for every ``n >= 64`` on a busy machine, the solve runs
    with every BLAS limited to one thread (threadpoolctl; restored afterwards; see
    :mod:`~dda_fenicsx.lcp.blas`).
    """
    M, q, d = _check_inputs(M, q, d, basis, tol)
    n = q.size
    resolution = _check_resolution(atol, n)
    cap = default_max_pivots(n) if max_pivots is None else int(max_pivots)
    if cap < 0:
        raise ValueError(f"max_pivots must be >= 0, got {max_pivots!r}")
    if n == 0:
        empty = np.zeros(0)
        row_tol = DEFAULT_ROW_TOL if tol is None else max(tol, DEFAULT_ROW_TOL)
        tol = DEFAULT_TOL if tol is None else tol
        point = _Point(empty, empty, 0.0, tol, 0.0, row_tol)
        return _result(point, LCPStatus.SOLVED, empty.astype(bool), 0, "cold", cap)
    with _one_blas_thread(n):
        return _solve(M, q, d, basis, tol, cap, resolution, cold_start)


def _sparse_direct(
    M: scipy.sparse.csc_array | scipy.sparse.csr_array,
    q: npt.NDArray[np.float64],
    basis: LCPBasis | None,
    tol: float | None,
    cap: int,
    atol: npt.NDArray[np.float64] | None,
) -> LCPResult | None:
    """The result of a sparse M when a basis solves it without pivots, else None.

    With a basis: its basic solution (:func:`~dda_fenicsx.lcp.direct._direct_point`,
    reading only its columns of M), if it passes the acceptance test, or if it does once
    its degenerate basic variables left (a basis whose zero forces came out negative by
    rounding: clipping them spoils the other rows, see
    :func:`~dda_fenicsx.lcp.direct._without_degenerate`). Without one: ``z = 0`` if it
    passes (``q >= 0`` up to rounding: Lemke's cold start ends there with no pivot).
    """
    active = np.zeros(q.size, dtype=bool) if basis is None else basis.active
    columns = _ActiveColumns(M, q, np.flatnonzero(active), atol)
    point = _direct_point(columns, tol)
    if point is None:
        return None
    point, active, left = _without_degenerate(M, q, point, active, tol, atol, columns)
    if not point.ok:
        return None
    start = "cold" if basis is None else "warm: direct"
    return _result(point, LCPStatus.SOLVED, active, 0, start, cap, degenerate_left=left)


def _solved(
    M: scipy.sparse.csc_array | scipy.sparse.csr_array | None,
    q: npt.NDArray[np.float64],
    point: _Point,
    active: npt.NDArray[np.bool_],
    pivots: int,
    start: str,
    cap: int,
    tol: float | None,
    atol: npt.NDArray[np.float64] | None,
) -> LCPResult:
    """The result of a solution; for a sparse M after its degenerate variables left.

    See :func:`~dda_fenicsx.lcp.direct._without_degenerate` (M None: a dense M, as given).
    """
    left = 0
    if M is not None:
        point, active, left = _without_degenerate(M, q, point, active, tol, atol)
    return _result(point, LCPStatus.SOLVED, active, pivots, start, cap, degenerate_left=left)


def _warm_failure(
    prob: _ScaledLCP,
    ended: list[tuple[_PathRules, _PathEnd]],
    active: npt.NDArray[np.bool_],
    pivots: int,
    note: str,
    cap: int,
    tol: float | None,
) -> LCPResult:
    """The result of a failed warm start that is not followed by the cold path.

    Its status is how the warm path ended (a ray, the cap) or, if it ended on a basis
    that misses the tolerance or there was no path (an unusable basis), a numerical
    failure; the point is the path's last basic solution (z0 dropped).
    """
    n = prob.n
    start = f"warm only ({note})"
    if not ended:
        point = _point(prob, np.zeros(n), tol)
        return _result(point, LCPStatus.NUMERICAL_FAILURE, active, pivots, start, cap, detail=note)
    tab, end = ended[-1]
    if end.kind is LCPStatus.SOLVED:  # complementary, but missing the tolerance
        point, _ = _path_point(prob, tab, tol)
        return _result(point, LCPStatus.NUMERICAL_FAILURE, active, pivots, start, cap, detail=note)
    return _unfinished(prob, tab, end, active, pivots, start, cap, tol)


def _unfinished(
    prob: _ScaledLCP,
    tab: _PathRules,
    end: _PathEnd,
    active: npt.NDArray[np.bool_],
    pivots: int,
    start: str,
    cap: int,
    tol: float | None,
) -> LCPResult:
    """The result of a path that ended without z0 leaving (a ray, the cap, a breakdown).

    Its point is the path's last basic solution (z0 dropped, z0 reported), its ray the
    entering edge's direction in original units, scaled to a largest entry of 1.
    """
    n = prob.n
    point, z0 = _path_point(prob, tab, tol)
    ray = None
    if end.ray_scaled is not None:
        ray = prob.z_original(end.ray_scaled[n : 2 * n])
        ray /= max(float(np.abs(ray).max()), np.finfo(float).tiny)
    return _result(point, end.kind, active, pivots, start, cap, z0=z0, ray=ray, detail=end.detail)


def _solve(
    M: npt.NDArray[np.float64] | scipy.sparse.csc_array | scipy.sparse.csr_array | MixedLCP,
    q: npt.NDArray[np.float64],
    d: npt.NDArray[np.float64] | None,
    basis: LCPBasis | None,
    tol: float | None,
    cap: int,
    atol: npt.NDArray[np.float64] | None = None,
    cold_start: bool = True,
) -> LCPResult:
    """The body of :func:`lemke` for checked, non-empty data (rows' resolution ``atol``)."""
    n = q.size
    sparse = None
    if isinstance(M, MixedLCP):
        prob: _ScaledLCP = _MixedScaledLCP.build(M, q, d)
    elif not isinstance(M, np.ndarray):
        direct = _sparse_direct(M, q, basis, tol, cap, atol)
        if direct is not None:
            return direct
        M = sparse = scipy.sparse.csc_array(M)  # the full solve reads M by columns
        if n < SPARSE_CROSSOVER:
            prob = _ScaledLCP.build(M.toarray(), q, d)
        else:
            prob = _SparseScaledLCP.build(M, q, d)
    else:
        prob = _ScaledLCP.build(M, q, d)
    prob.atol = atol

    pivots = 0
    start = "cold"
    if basis is not None:
        warm_budget = min(cap, max(50, int(_WARM_PIVOTS_PER_N * n)))
        ended: list[tuple[_PathRules, _PathEnd]] = []
        point, active, used, note = _from_complementary(
            prob, basis.active, tol, warm_budget, ended=ended, block=True
        )
        pivots += used
        if point is None and note.startswith(MISSED_TOLERANCE) and pivots < cap:
            # the path from the warm basis ended on a complementary basis that misses the
            # tolerance (a degenerate row): repair it as the end of a cold path is
            point, active, _, used = _repair(prob, None, active, note, tol, cap - pivots)
            pivots += used
            note = "repaired" if point is not None else note
        if point is not None:
            return _solved(sparse, q, point, active, pivots, f"warm: {note}", cap, tol, atol)
        if not cold_start:
            return _warm_failure(prob, ended, active, pivots, note, cap, tol)
        start = f"warm: fell back to cold ({note})"

    tab, end, point, active, why_not, used = _cold_path(prob, tol, cap - pivots)
    pivots += used
    if why_not and getattr(tab, "perturbed", False) and pivots < cap:
        # A ray, a breakdown or an unrepairable end of the perturbed path may belong to
        # the perturbed problem only: confirm it on the path of a much smaller shift.
        tab, end, point, active, why_not, used = _cold_path(
            prob, tol, cap - pivots, _FINE_PERTURBATION
        )
        pivots += used
    if not why_not and point is not None:  # a solution (why_not "") has its point
        return _solved(sparse, q, point, active, pivots, start, cap, tol, atol)
    if end.kind is LCPStatus.SOLVED:
        if point is None:
            point, _ = _path_point(prob, tab, tol)
        return _result(
            point, LCPStatus.NUMERICAL_FAILURE, active, pivots, start, cap, detail=why_not
        )

    return _unfinished(prob, tab, end, active, pivots, start, cap, tol)
