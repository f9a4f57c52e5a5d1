"""Polishing of a complementary basis, and the acceptance test of a solution.

* **Polishing** (:func:`_polish`). On the final complementary basis
  ``a = {i : z_i basic}`` the solution is recomputed from the data,
  ``M_aa z_a = -q_a`` (with up to ``_REFINE_STEPS`` = 3 steps of iterative refinement
  against the residual of the original data, while they help), ``w = M z + q`` with the
  original ``M, q``.
* **Acceptance, global and per row** (:func:`_point`). ``SOLVED`` needs both (1) the
  global error ``||min(z, w)||_2 / max(1, ||q||_2) <= tol`` and (2) every row in its own
  scale ``s_i = max(|q_i|, (|M| z)_i, alpha / R_i)``:
  ``max(-w_i / s_i, min(u_i, |w_i| / s_i)) <= row_tol`` with the share
  ``u_i = z_i max_k |M_ki| / s_k`` of z_i in the rows it enters (``row_tol`` =
  ``DEFAULT_ROW_TOL`` = 1e-9, or ``tol`` if larger). A global norm alone accepted
  row-scaled problems whose small rows were violated by up to 100 % of their own
  scale. The floor ``alpha / R_i`` is the row's unit in the equilibrated problem: it
  keeps rounding noise (a free gap of 1e-20 beside gaps of 1e-5) from being measured
  against itself. ``SOLVED`` is never returned when either test fails (reported as
  ``error``/``tol`` and ``row_error``/``row_tol``).
* **Resolution of the data** (``atol``). A caller that knows how precisely q was
  computed gives each row its absolute resolution ``atol_i`` (in the units of w): both
  tests then measure ``w_i`` shrunk towards zero by ``atol_i``,
  ``sign(w_i) max(|w_i| - atol_i, 0)``, so a violation that the data cannot resolve
  (a gap of rounding size between rigid blocks that abut exactly) is not counted. The
  returned ``w`` is the computed one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dda_fenicsx.lcp.types import DEFAULT_ROW_TOL, DEFAULT_TOL

if TYPE_CHECKING:
    from dda_fenicsx.lcp.dense import _BasisFactor
    from dda_fenicsx.lcp.rules import _PathRules
    from dda_fenicsx.lcp.scaling import _ScaledLCP
    from dda_fenicsx.lcp.sparse import _SparseBasisFactor

_SQUARES_SAFE = (1e-280, 1e280)  # a sum of squares in here lost nothing to over/underflow
_REFINE_STEPS = 3  # at most this many steps of iterative refinement in polishing
_CLIPPED_SHARE = 64 * float(np.finfo(float).eps)  # a clipping below this is rounding


@dataclass(eq=False)
class _Point:
    """A candidate solution in original units and how well it solves the LCP."""

    z: npt.NDArray[np.float64]
    w: npt.NDArray[np.float64]
    error: float
    tol: float
    row_error: float = 0.0
    row_tol: float = DEFAULT_ROW_TOL
    clipped: npt.NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    """The unknowns that came out negative and were clipped to zero, most negative first,
    if their share in the rows they enter is above ``_CLIPPED_SHARE`` (64 eps: not mere
    rounding)."""

    @property
    def ok(self) -> bool:
        """The acceptance rule: ``error <= tol`` and ``row_error <= row_tol``."""
        return self.error <= self.tol and self.row_error <= self.row_tol

    def why_not(self) -> str:
        """Which test of :attr:`ok` fails, with its numbers ("" if none)."""
        if not self.error <= self.tol:
            return f"its error {self.error:.2e} exceeds tol {self.tol:.2e}"
        if not self.row_error <= self.row_tol:
            return (
                f"a row misses its own-scale tolerance: row error {self.row_error:.2e} > "
                f"{self.row_tol:.2e}"
            )
        return ""


def _norm(x: npt.NDArray[np.float64]) -> float:
    """``||x||_2`` without overflow or underflow (scaled by ``max |x_i|`` where needed).

    The sum of squares where it is far from both limits (``numpy.linalg.norm``'s value,
    a third of its time on a short vector), else the norm of ``x`` scaled by its largest
    entry.
    """
    squares = float(np.dot(x, x))
    if _SQUARES_SAFE[0] < squares < _SQUARES_SAFE[1]:
        return math.sqrt(squares)
    big = float(np.abs(x).max(initial=0.0))
    if big == 0.0 or not np.isfinite(big):
        return big
    return big * float(np.linalg.norm(x / big))


def _row_error(
    prob: _ScaledLCP,
    z: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    scale: npt.NDArray[np.float64],
    inverse: npt.NDArray[np.float64],
) -> float:
    """Largest violation of a row of the LCP, each row measured in its own scale.

    Row i has the scale ``s_i = max(|q_i|, (|M| z)_i, alpha / R_i)``: its largest term,
    but at least its unit in the equilibrated problem (where ``max |q~| = 1`` and every
    row of ``M~`` has entries up to 1): a q_i or z_j of rounding noise (a free gap of
    1e-20 next to gaps of 1e-5) is not measured against itself, while the rows of a
    badly row-scaled problem are each measured in their own unit ``alpha / R_i``.
    ``z_i`` has the share ``u_i = z_i max_k |M_ki| / s_k`` in [0, 1] of the rows it
    enters. The violation of row i is ``max(-w_i / s_i, min(u_i, |w_i| / s_i))``:
    infeasibility of ``w_i``, or a complementarity gap where neither ``z_i`` nor ``w_i``
    is negligible. Both are invariant under positive row and column scalings of the
    LCP. A row whose terms are all zero has ``w_i = 0`` exactly. ``scale`` and
    ``inverse`` are s and 1 / s (:func:`_row_scales`).
    """
    positive = scale > 0.0
    w_rel = np.zeros(prob.n)
    np.divide(w, scale, out=w_rel, where=positive)
    w_rel[~positive & (w != 0.0)] = np.inf
    violation = float(np.max(-w_rel, initial=0.0))
    nz = np.flatnonzero(z)
    if nz.size:
        share = np.minimum(z[nz] * prob.weighted_column_max(inverse, nz), 1.0)
        violation = max(violation, float(np.max(np.minimum(share, np.abs(w_rel[nz])))))
    return violation


def _row_scales(
    prob: _ScaledLCP, terms: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Every row's scale s_i (see :func:`_row_error`) and ``1 / s_i`` (0 where s_i = 0)."""
    floor = prob.q_scale / prob.row_scale
    scale = np.maximum(np.maximum(np.abs(prob.q), terms), floor)
    inverse = np.zeros(prob.n)
    np.divide(1.0, scale, out=inverse, where=scale > 0.0)
    return scale, inverse


def _resolved(
    w: npt.NDArray[np.float64], atol: npt.NDArray[np.float64] | None
) -> npt.NDArray[np.float64]:
    """``w`` shrunk towards zero by the resolution ``atol`` of each row (None: ``w``)."""
    if atol is None:
        return w
    return np.copysign(np.maximum(np.abs(w) - atol, 0.0), w)


def _point(prob: _ScaledLCP, z: npt.NDArray[np.float64], tol: float | None) -> _Point:
    """Clip z to z >= 0, recompute ``w = M z + q`` from the original data, and judge it.

    The global error is ``||min(z, w)||_2 / max(1, ||q||_2)``; its default tolerance is
    ``DEFAULT_TOL * max(1, || |M| |z| ||_2 / max(1, ||q||_2))``: relative to the size of
    the terms of ``w = M z + q``, below which rounding makes the error unresolvable.
    Every row must besides pass its own-scale check (:func:`_row_error`) with the
    tolerance ``max(tol, DEFAULT_ROW_TOL)``: a global norm alone lets rows of a small
    scale be violated by most of their size when row scales span many decades.
    ``DEFAULT_ROW_TOL`` is looser than ``DEFAULT_TOL`` because the global error is
    absolute for ``||q|| < 1`` (the analysis' LCPs have ``||q|| ~ 1e-6``), while the
    row check is scale-invariant: there the perturbed paths of degenerate walls end on
    bases that are accurate to about 1e-10 in each row's own scale. Both tests read w
    shrunk by the problem's resolution ``prob.atol`` (see the module docstring).
    """
    clipped = np.flatnonzero(z < 0.0)
    clipped = clipped[np.argsort(z[clipped], kind="stable")]  # most negative first
    negative = -z[clipped]
    z = np.maximum(z, 0.0)
    w = prob.original_matvec(z) + prob.q
    resolved = _resolved(w, prob.atol)
    q_norm = max(1.0, _norm(prob.q))
    error = _norm(np.minimum(z, resolved)) / q_norm
    terms = prob.abs_terms(z)
    if tol is None:
        tol = DEFAULT_TOL * max(1.0, _norm(terms) / q_norm)
        row_tol = DEFAULT_ROW_TOL
    else:
        row_tol = max(tol, DEFAULT_ROW_TOL)
    scale, inverse = _row_scales(prob, terms)
    if clipped.size:  # keep those whose share in the rows they enter is above rounding
        share = negative * prob.weighted_column_max(inverse, clipped)
        clipped = clipped[share > _CLIPPED_SHARE]
    row_error = _row_error(prob, z, resolved, scale, inverse)
    return _Point(z, w, error, tol, row_error, row_tol, clipped)


def _badness(point: _Point) -> float:
    """How far a point is from acceptance: ``max(error / tol, row_error / row_tol)``."""
    return max(point.error / point.tol, point.row_error / point.row_tol)


def _basic_residual(point: _Point, active: npt.NDArray[np.intp] | npt.NDArray[np.bool_]) -> float:
    """``max |w_a|``: how far the basic rows are from their equations ``w_a = 0``.

    Read on the computed w, not shrunk by the rows' resolution: the acceptance does not
    see a residual below the resolution, but an analysis integrates it (a resting wall's
    joints closing by 1e-15 m every step), so the refinement goes on while it falls.
    """
    basic = point.w[active]
    return float(np.abs(basic).max()) if basic.size else 0.0


def _refines(
    refined: _Point, best: _Point, active: npt.NDArray[np.intp] | npt.NDArray[np.bool_]
) -> bool:
    """True if a refinement step helped.

    It did if it brought the point closer to acceptance, or kept it as close with a
    smaller basic residual (:func:`_basic_residual`).
    """
    closer = _badness(refined) < _badness(best)
    as_close = _badness(refined) <= _badness(best)
    return closer or (as_close and _basic_residual(refined, active) < _basic_residual(best, active))


def _polish(
    prob: _ScaledLCP,
    active: npt.NDArray[np.bool_],
    tol: float | None,
    factor: _BasisFactor | _SparseBasisFactor | None = None,
) -> _Point:
    """Solve ``M_aa z_a = -q_a`` on the complementary basis, refine, recompute w.

    Iterative refinement in working precision (Skeel): ``-M~_aa dz~ = w~_a`` with the
    residual ``w = M z + q`` recomputed from the original data, at most
    ``_REFINE_STEPS`` times while it brings the point closer to acceptance
    (:func:`_badness`). (The direct warm start of sparse LCPs refines further, while the
    basic rows' residual falls: :func:`_refines`; the steps of an analysis are solved
    there.) ``factor`` (made if None) factors the complementary basis in
    pair order, whose structural block is ``-M~_aa``.

    Raises:
        _SingularBasis: if ``M_aa`` is singular to working precision.
    """
    if factor is None:
        factor = prob.factor(prob.complementary_codes(active), prob.ds)
    y = factor.solve(prob.qs)
    best = _point(prob, prob.z_original(np.where(active, y, 0.0)), tol)
    for _ in range(_REFINE_STEPS if active.any() else 0):
        if best.error == 0.0 and best.row_error == 0.0:
            break
        residual = np.zeros(prob.n)
        residual[active] = prob.w_scaled(best.w)[active]  # -M~_aa dz~ = w~_a
        dz = factor.solve(residual)
        refined = _point(prob, best.z + prob.z_original(np.where(active, dz, 0.0)), tol)
        if not _badness(refined) < _badness(best):
            break
        best = refined
    return best


def _path_point(prob: _ScaledLCP, tab: _PathRules, tol: float | None) -> tuple[_Point, float]:
    """The current basic solution (artificial z0 dropped) and z0 in original units."""
    x = tab.values(tab.rhs)
    z0 = float(x[2 * prob.n]) * prob.q_scale / prob.d_scale
    return _point(prob, prob.z_original(x[prob.n : 2 * prob.n]), tol), z0
