"""Block principal pivots: a better complementary basis before Lemke's path starts from it.

A warm basis that does not solve the LCP is the start of Lemke's path
(:mod:`~dda_fenicsx.lcp.path`), which exchanges one variable per pivot. In a plastic
increment of a large body the basis of the last increment misses many planes (those that
start to flow) and the path takes about one pivot for each: on a 10,000-cell footing
850-2,700 pivots per increment, each a solve with the sparse LU of the augmented basis
(docs/method.md, section 7). The block principal pivoting method of Judice and Pires
(J. J. Judice, F. M. Pires, A block principal pivoting algorithm for large-scale strictly
monotone linear complementarity problems, Computers & Operations Research 21, 1994,
587-596) exchanges all of them at once: with the basic values ``y`` of the complementary
basis (``z_i`` where i is active, else ``w_i``), every infeasible one (``y_i < 0``) swaps
with its complement,

    active <- active XOR {i : y_i < 0},

one factorization per exchange. Here, of the infeasible w of one group (the yield planes
of one plastic point, nearly dependent) only the most negative enters.

The method converges for P-matrices and is not guaranteed to on the merely monotone M of
perfect plasticity, so it is only a start for Lemke. Its exchanges go on while the number
of infeasible variables falls; ``_STALLS`` exchanges in a row that do not lower it are
allowed (Judice and Pires' safeguard, without their single-pivot fallback), and after each
of them the next exchanges take half as many of the entering unknowns, the most negative.
An exchange whose basis is singular (a mechanism) is retried with a quarter, then a
sixteenth of them. At most ``_BLOCK_EXCHANGES`` exchanges are made. A basis that solves
the LCP is returned as the solution (it passes lemke's acceptance test,
:func:`~dda_fenicsx.lcp.polish._polish`), else the basis with the fewest infeasible
variables is where Lemke's path starts: the result is Lemke's acceptance either way, only
the start differs.

Used on the structured plastic LCP (:class:`~dda_fenicsx.lcp.MixedLCP`), where a pivot
costs a sparse solve and a factorization a few dozen; a warm basis with fewer than
``_FEW`` infeasible variables goes to the path at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from dda_fenicsx.lcp.polish import _Point, _polish
from dda_fenicsx.lcp.scaling import _ScaledLCP
from dda_fenicsx.lcp.types import _SingularBasis

__all__ = ["BlockStart", "block_exchanges"]

_BLOCK_EXCHANGES = 30  # block exchanges at most (each one factorization)
_STALLS = 5  # exchanges in a row that may leave as many infeasible variables
_FEW = 16  # fewer infeasible variables than this: Lemke's path at once
_NEGATIVE = 1e-12  # y_i < -_NEGATIVE max(1, max |y|) is infeasible (scaled units)
_SHARES = (1.0, 0.25, 0.0625)  # of the entering unknowns, tried in turn on a singular basis


@dataclass(eq=False)
class BlockStart:
    """Where the block exchanges ended.

    Attributes:
        active: The complementary basis (z basic where True): the solution's, or the one
            with the fewest infeasible variables.
        factor: Its factorization (``prob.factor``), for Lemke's path.
        point: The polished solution if the basis solves the LCP, else None.
        exchanges: The block exchanges made (factorizations after the first).
        infeasible: The infeasible variables of ``active`` (0 for a solution).
    """

    active: npt.NDArray[np.bool_]
    factor: Any
    point: _Point | None
    exchanges: int
    infeasible: int


def _infeasible(
    prob: _ScaledLCP, factor: Any
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """The basic values of the complementary basis of ``factor``, and which are negative."""
    y = factor.solve(prob.qs)
    return y, y < -_NEGATIVE * max(1.0, float(np.abs(y).max(initial=0.0)))


def _exchanged(
    active: npt.NDArray[np.bool_],
    y: npt.NDArray[np.float64],
    infeasible: npt.NDArray[np.bool_],
    groups: npt.NDArray[np.intp] | None,
    share: float = 1.0,
) -> npt.NDArray[np.bool_]:
    """The basis after one block exchange.

    Every infeasible z leaves; of the infeasible w, the most negative of each group
    enters (all of them without groups), and of those the most negative ``share``. The
    unknowns of one group (the yield planes of one plastic point) are nearly
    dependent: more than three planes of a point in the basis make it singular, and
    the planes a trial stress violates at a point are usually several neighbours.
    """
    candidates = np.flatnonzero(infeasible & ~active)
    if groups is not None and candidates.size:
        order = np.lexsort((y[candidates], groups[candidates]))  # by group, most negative first
        candidates = candidates[order]
        candidates = candidates[np.r_[True, groups[candidates][1:] != groups[candidates][:-1]]]
    if share < 1.0:
        keep = max(1, int(share * candidates.size))
        candidates = candidates[np.argsort(y[candidates], kind="stable")[:keep]]
    exchanged = active & ~infeasible  # the infeasible z leave
    exchanged[candidates] = True
    return exchanged


def block_exchanges(
    prob: _ScaledLCP,
    active: npt.NDArray[np.bool_],
    factor: Any,
    tol: float | None,
) -> BlockStart:
    """Improve the complementary basis ``active`` by block principal pivots.

    Args:
        prob: The scaled LCP.
        active: A complementary basis that does not solve it (z basic where True).
        factor: Its factorization (``prob.factor(prob.complementary_codes(active),
            prob.ds)``).
        tol: Lemke's tolerance (None: its default).

    Returns:
        The :class:`BlockStart`: a solution, or the best basis for Lemke's path.
    """
    y, infeasible = _infeasible(prob, factor)
    best = BlockStart(active, factor, None, 0, int(infeasible.sum()))
    if best.infeasible < _FEW:
        return best
    stalls, damping, exchange = 0, 1.0, 0
    for _ in range(_BLOCK_EXCHANGES):
        trial = None
        for share in _SHARES:  # a singular basis (a mechanism): fewer unknowns enter
            trial = _exchanged(active, y, infeasible, prob.groups, share * damping)
            try:
                factor = prob.factor(prob.complementary_codes(trial), prob.ds)
                break
            except _SingularBasis:
                trial = None
        if trial is None:
            break
        active, exchange = trial, exchange + 1
        y, infeasible = _infeasible(prob, factor)
        count = int(infeasible.sum())
        if count == 0:  # a solution, unless it misses the tolerance (the path repairs)
            point = _polish(prob, active, tol, factor)
            if not point.ok:
                return BlockStart(active, factor, None, exchange, 0)
            # basic z at zero leave (w_i = 0 enters: the same point), so that the basis
            # kept for the next increment holds no plane that the solution does not use
            return BlockStart(active & (point.z > 0.0), factor, point, exchange, 0)
        if count < best.infeasible:
            best, stalls = BlockStart(active, factor, None, exchange, count), 0
        else:  # no better: the next exchanges take fewer of the entering unknowns
            stalls, damping = stalls + 1, max(damping / 2.0, _SHARES[-1])
            if stalls > _STALLS:
                break
    best.exchanges = exchange
    return best
