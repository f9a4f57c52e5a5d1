"""Following Lemke's path, and what is done where it ends.

* **Path following** (:func:`_follow_path`): z0 enters first, then the complement of
  each leaving variable, until z0 leaves (a complementary basis), the entering column
  has no pivot (a secondary ray), the pivot cap is reached or the basis breaks down;
  :func:`_cold_path` follows it from the cold start (all w basic) and treats its end.
* **Refactorization.** Every ``_CHECK_EVERY`` pivots the basic solution and the next
  entering column are checked against the original (scaled) data ``A`` with one
  ``n x 2`` matrix product; when they drift, and at least every ``refactor_period``
  pivots (``max(n, 50)`` for the dense tableau), the basis is rebuilt from ``A``
  through an LU factorization. A ray is only reported after such a rebuild has
  confirmed it.
* **End points** (:func:`_solution_at_end`): the complementary basis where a path ended
  is polished and verified; if the path ended with z0 still basic, both completions of
  the pair with neither member basic are tried.
* **Repair** (:func:`_repair`). A final basis that fails the acceptance is repaired by
  pivoting from it (as in a warm start, with the finer pivot tolerance
  ``_REPAIR_PIVOT_RTOL``, 1e-12: duplicated rows that only a regularization ``1e-9 I``
  tells apart end the path on entries ~1e-9 of the column maximum); on the sparse path,
  if a perturbed path's end cannot be repaired, the path of a 1000 times smaller shift
  is followed and repaired too, before a failure is reported.
* **Warm start** (:func:`_from_complementary`): a given complementary basis is tried
  directly (one LU factorization); if its solution is infeasible, Lemke's method is
  started from that basis with the covering vector ``B e`` (so the artificial column is
  all ones in the basis frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dda_fenicsx.lcp.block_pivoting import block_exchanges
from dda_fenicsx.lcp.polish import _Point, _polish
from dda_fenicsx.lcp.sparse import _FINE_PERTURBATION
from dda_fenicsx.lcp.types import LCPStatus, _SingularBasis

if TYPE_CHECKING:
    from dda_fenicsx.lcp.rules import _PathRules
    from dda_fenicsx.lcp.scaling import _ScaledLCP

_REPAIRS = 4  # repairs in turn of a repaired basis that still misses the tolerance (per shift)
_REPAIR_PIVOT_RTOL = 1e-12  # _PIVOT_RTOL of the repair path (from a fresh factorization)
_DRIFT_TOL = 1e-10  # relative residual of the tableau against A that triggers a refactor
_CHECK_EVERY = 32  # pivots between two residual checks (each reads M~ once)


@dataclass(eq=False)
class _PathEnd:
    """How one run of complementary pivoting ended."""

    kind: LCPStatus
    pivots: int
    detail: str = ""
    ray_scaled: npt.NDArray[np.float64] | None = field(default=None, repr=False)


def _follow_path(tab: _PathRules, budget: int) -> _PathEnd:
    """Lemke's complementary pivoting from the tableau's basis, with z0 entering first.

    Returns ``SOLVED`` when z0 leaves (the basis is complementary; the caller polishes
    and verifies it), ``SECONDARY_RAY``, ``MAX_PIVOTS`` or ``NUMERICAL_FAILURE``.
    """
    n = tab.n
    z0 = 2 * n
    if tab.rhs.min() >= 0.0:
        return _PathEnd(LCPStatus.SOLVED, 0)
    row = tab.first_row()
    if row is None:
        return _PathEnd(LCPStatus.NUMERICAL_FAILURE, 0, "artificial column cannot cover q")
    refactor_every = tab.refactor_period
    pivots = 0
    entering = z0
    try:
        while True:
            if pivots >= budget:
                return _PathEnd(LCPStatus.MAX_PIVOTS, pivots)
            leaving = int(tab.basic[row])
            tab.exchange(row, entering)
            pivots += 1
            if leaving == z0:
                return _PathEnd(LCPStatus.SOLVED, pivots)
            entering = leaving + n if leaving < n else leaving - n
            if tab.since_refactor >= refactor_every:
                tab.refactor()
            elif tab.since_check >= _CHECK_EVERY and tab.drift(entering) > _DRIFT_TOL:
                tab.refactor()
            row = tab.leaving_row(entering)
            if row is None and tab.since_refactor > 0:
                tab.refactor()  # never report a ray that rounding errors made
                row = tab.leaving_row(entering)
            if row is None:
                direction = tab.values(tab.column(entering))
                direction[entering] = 1.0
                return _PathEnd(LCPStatus.SECONDARY_RAY, pivots, ray_scaled=direction)
            if not np.isfinite(tab.rhs[row]):
                return _PathEnd(LCPStatus.NUMERICAL_FAILURE, pivots, "non-finite tableau")
    except _SingularBasis as exc:
        return _PathEnd(LCPStatus.NUMERICAL_FAILURE, pivots, f"refactorization failed: {exc}")


MISSED_TOLERANCE = "on the complementary basis"
"""How a path's end that is complementary but misses the tolerance is reported."""


def _active_set(prob: _ScaledLCP, tab: _PathRules) -> npt.NDArray[np.bool_]:
    """Where ``z_i`` is basic in the basis of ``tab``."""
    return tab.row_of[prob.n : 2 * prob.n] >= 0


def _solution_on(
    prob: _ScaledLCP, active: npt.NDArray[np.bool_], tol: float | None
) -> tuple[_Point | None, str]:
    """Polished point of the complementary basis ``active`` and why it is not a solution.

    Returns ``(point, "")`` if it solves the LCP to ``tol``; else the point (None if the
    basis is singular) and the reason.
    """
    try:
        point = _polish(prob, active, tol)
    except _SingularBasis as exc:
        return None, f"final complementary basis is singular: {exc}"
    if point.ok:
        return point, ""
    return point, f"{MISSED_TOLERANCE}: {point.why_not()}"


def _solution_at_end(
    prob: _ScaledLCP, tab: _PathRules, tol: float | None
) -> tuple[_Point | None, npt.NDArray[np.bool_], str]:
    """Polished point of the complementary basis where a path ended, if it is a solution.

    If the path ended with z0 still basic (a ray or the cap, z0 possibly ~0 there), one
    pair has neither member basic; both completions are tried. Returns the point (None
    if singular), the active set and, if it is no solution, why.
    """
    n = prob.n
    active = _active_set(prob, tab)
    options = [active]
    missing = np.flatnonzero((tab.row_of[:n] < 0) & (tab.row_of[n : 2 * n] < 0))
    if missing.size:
        with_z = active.copy()
        with_z[missing] = True
        options = [with_z, active]
    for option in options:
        point, why_not = _solution_on(prob, option, tol)
        if not why_not:
            break
    return point, option, why_not


def _from_complementary(
    prob: _ScaledLCP,
    active: npt.NDArray[np.bool_],
    tol: float | None,
    budget: int,
    perturbation: float | None = None,
    pivot_rtol: float | None = None,
    ended: list[tuple[_PathRules, _PathEnd]] | None = None,
    block: bool = False,
) -> tuple[_Point | None, npt.NDArray[np.bool_], int, str]:
    """Try a complementary basis directly, then pivot from it with cover ``B e``.

    ``perturbation`` is the shift of a degenerate start (sparse path; default
    ``_PERTURBATION``), ``pivot_rtol`` the pivot tolerance of that path (default
    ``_PIVOT_RTOL``). If ``ended`` is a list, the tableau and the end of the path
    followed (if one was) are appended to it. With ``block`` (a warm start) and a
    problem that takes them (``prob.block_pivoting``), block principal pivots improve
    the basis first (:func:`~dda_fenicsx.lcp.block_pivoting.block_exchanges`).

    Returns the verified point (or None), the final active set, the pivots spent and a
    note on what happened.
    """
    try:
        factor = prob.factor(prob.complementary_codes(active), prob.ds)
    except _SingularBasis as exc:
        return None, active, 0, f"given basis unusable: {exc}"
    polished = _polish(prob, active, tol, factor)
    if polished.ok:
        return polished, active, 0, "direct"
    note = "pivoted"
    if block and prob.block_pivoting:
        start = block_exchanges(prob, active, factor, tol)
        if start.point is not None:
            return start.point, start.active, 0, f"{start.exchanges} block exchanges"
        active, factor = start.active, start.factor
        if start.exchanges:
            note = f"pivoted after {start.exchanges} block exchanges"
    tab = prob.tableau_class.from_complementary(prob, active, factor, perturbation)
    tab.pivot_rtol = pivot_rtol
    end = _follow_path(tab, budget)
    if ended is not None:
        ended.append((tab, end))
    point, active, why_not = _solution_at_end(prob, tab, tol)
    if not why_not:
        return point, active, end.pivots, note
    if end.kind is LCPStatus.SOLVED:
        return None, active, end.pivots, why_not
    return None, active, end.pivots, f"pivoting from it ended in {end.kind.value}"


def _repair(
    prob: _ScaledLCP,
    point: _Point | None,
    active: npt.NDArray[np.bool_],
    why_not: str,
    tol: float | None,
    budget: int,
) -> tuple[_Point | None, npt.NDArray[np.bool_], str, int]:
    """Pivot from a complementary basis that misses the tolerance, as from a warm start.

    Tie tolerances, or the shift of a perturbed path (its basis solves the shifted q,
    and may miss the tolerance on q by about the shift times the condition number of
    the basis), may leave the final basis slightly infeasible. The repair pivots from
    it with a shift far below the one that made the basis (``_FINE_PERTURBATION``) and
    with the pivot tolerance ``_REPAIR_PIVOT_RTOL``: entries of the entering columns far
    below ``_PIVOT_RTOL`` may be what decides the end of the path (e.g. a duplicated row
    made distinct by a regularization 1e-9 I), and the repair starts from a fresh
    factorization, so it may pivot on them. A repair that ends on another complementary
    basis missing the tolerance is repaired in turn: a long perturbed path on redundant,
    ill-conditioned contacts can end far from its solution, and each repair from a fresh
    factorization brings it closer (the first static increment of a wall of 100 DDA
    blocks, from a start that held each block on all six dofs: errors 9.6e-3 at the warm
    path's end, then 5.9e-6 and 3.0e-11, then a solution, 2,421 pivots; with one repair
    and then the cold path, 7,017). Where the shifted repairs end without a solution
    (``_REPAIRS`` of them, or one that made no progress: no pivot, its basis solving the
    shifted q but not q; a ray; a breakdown), as many repairs follow on q itself, with
    the lexicographic rule alone, from the last basis a repair started from (not for the
    plastic LCPs of :mod:`~dda_fenicsx.lcp.structured`: ``repair_on_q``).
    On a wall of 200 DDA blocks the shifted repairs ended on a basis whose basic w were
    -4.5e-12 against a q of 1e-2 (the basic solution's own values: refinement with
    residuals in extended precision kept them; the basis' condition number is 1e10), on
    one of 408 blocks on a ray: their first static increments took 9,199 and 31,124
    pivots through the cold path, 4,328 and 9,543 with the repairs on q itself. (Every
    repair without the shift was slower on the dynamic steps of the 100-block DDA wall:
    7 of its 14 warm starts fell back to the cold path.) Each repair takes at most
    ``max(50, n)`` pivots.

    Returns the (point, active set, reason) of the repaired basis if it is a solution,
    else those given, and the pivots spent.
    """
    used = 0
    start = active
    shifts = (_FINE_PERTURBATION, 0.0) if prob.repair_on_q else (_FINE_PERTURBATION,)
    for shift in shifts:  # shifted, then on q itself
        for _ in range(_REPAIRS):
            repaired, end_active, spent, reason = _from_complementary(
                prob,
                start,
                tol,
                min(budget - used, max(50, prob.n)),
                shift,
                _REPAIR_PIVOT_RTOL,
            )
            used += spent
            if repaired is not None:
                return repaired, end_active, "", used
            if not reason.startswith(MISSED_TOLERANCE) or not spent or used >= budget:
                break
            start = end_active  # closer: repaired in turn
        if used >= budget:
            break
    return point, active, why_not, used


def _cold_path(
    prob: _ScaledLCP, tol: float | None, budget: int, perturbation: float | None = None
) -> tuple[_PathRules, _PathEnd, _Point | None, npt.NDArray[np.bool_], str, int]:
    """Follow Lemke's path from the cold start, polish its end and repair it if needed.

    The end is polished even after a ray or the cap: this only helps if z0 is ~0 there,
    but it is verified like any other candidate, so it is safe to try. A complementary
    end that misses the tolerance is repaired (:func:`_repair`) with what is left of
    ``budget``. ``perturbation`` is the shift of a degenerate start (sparse path;
    default ``_PERTURBATION``).

    Returns the tableau, how its path ended, the polished point (None if singular), the
    active set, why it is no solution ("" if it is) and the pivots spent.
    """
    tab = prob.tableau_class.cold(prob, perturbation)
    end = _follow_path(tab, budget)
    used = end.pivots
    point, active, why_not = _solution_at_end(prob, tab, tol)
    if why_not and end.kind is LCPStatus.SOLVED and budget > used:
        point, active, why_not, repaired = _repair(prob, point, active, why_not, tol, budget - used)
        used += repaired
    return tab, end, point, active, why_not, used
