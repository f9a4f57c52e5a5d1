"""Starting bases of the force-based contact LCP built from a contact state.

The force-based condensation (:mod:`dda_fenicsx.condensation.force_based`) has four
unknowns per pair, in this order: ``z = (p + T l, tau_1, tau_2, lam)`` with the
complementary rows ``(w_n, lam - g_t, lam + g_t, p tan(phi) + c l - tau_1 - tau_2)``.
:func:`contact_basis` gives the complementary basis of one contact state for every
pair, to start :func:`~dda_fenicsx.lcp.lemke` from when no earlier basis is known.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from dda_fenicsx.lcp.types import LCPBasis

ContactState = Literal["stick", "closed", "open"]

_PATTERNS: dict[str, tuple[bool, bool, bool, bool]] = {
    # basic z among (p + T l, tau_1, tau_2, lam)
    "stick": (True, True, False, False),
    "closed": (True, False, False, False),
    "open": (False, False, False, False),
}


def contact_basis(count: int, state: ContactState = "stick") -> LCPBasis:
    """The force-based LCP basis in which every one of ``count`` pairs has one state.

    Per pair (unknowns ``p + T l, tau_1, tau_2, lam``; see
    :mod:`dda_fenicsx.condensation.force_based`):

    * ``"stick"``: closed and sticking: ``p + T l`` and ``tau_1`` basic (normal gap and
      slip ``g_t`` zero), ``w`` basic in the rows of ``tau_2`` and ``lam`` (no slip,
      friction inside its cone). ``tau_1 - tau_2`` is the friction force; only one of
      the two can be basic (their columns are opposite), and a negative ``tau_1``
      costs one exchange.
    * ``"closed"``: closed without friction force: only ``p + T l`` basic.
    * ``"open"``: every ``w`` basic (z = 0): the basis of Lemke's cold start, taken
      with the covering vector of a warm start (``B e``, all ones in the
      equilibrated problem).

    Which one to start from: with joint compliance (``D_k > 0``) every closed state is
    a nonsingular basis, and ``"stick"`` is the state of most pairs of a loaded block
    system. Where contacts are redundant (rigid or DDA blocks without joint
    compliance: about ten pairs per block against three or six degrees of freedom)
    the Delassus operator is singular, and so are ``"stick"`` and ``"closed"``:
    :func:`~dda_fenicsx.lcp.lemke` then reports ``"warm: fell back to cold (given
    basis unusable ...)"`` and solves from the cold start. For such systems the
    analyses start from the independent part of ``"stick"``, chosen from the pairs'
    kinematics (:func:`~dda_fenicsx.condensation.sticking_basis`: no pivot on the
    first static increment of a resting wall); of the patterns here, ``"open"`` is the
    better start: on the first static increment of the 1,000-block rigid wall (49,724
    unknowns) Lemke's path from it took 4,330 pivots against 9,370 from the cold start
    (``benchmarks/bench_lcp_warm.py``), because its covering vector is all ones in the
    equilibrated problem.

    Args:
        count: Number of contact pairs; the basis has ``4 * count`` entries.
        state: The state of every pair.

    Returns:
        An :class:`~dda_fenicsx.lcp.LCPBasis` to pass as ``basis=`` to
        :func:`~dda_fenicsx.lcp.lemke`.

    Raises:
        ValueError: if ``count`` is negative or ``state`` is not one of the above.
        TypeError: if ``count`` is not an integer.
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer):
        raise TypeError(f"count must be an integer number of pairs, got {count!r}")
    if count < 0:
        raise ValueError(f"count must be >= 0 (number of contact pairs), got {count}")
    if state not in _PATTERNS:
        raise ValueError(f"state must be one of {sorted(_PATTERNS)}, got {state!r}")
    return LCPBasis(np.tile(np.array(_PATTERNS[state], dtype=bool), int(count)))
