"""The package's exceptions: one hierarchy under :class:`DDAError`.

Invalid input raises the standard ``ValueError`` / ``TypeError`` (with the problem and the
fix named); what goes wrong while an analysis runs raises a :class:`DDAError`:

- :class:`AnalysisError`: an increment or a step could not be solved (the cause is named);
- :class:`~dda_fenicsx.lcp.LCPError` (from :meth:`~dda_fenicsx.lcp.LCPResult.raise_for_status`):
  Lemke ended without a solution;
- :class:`~dda_fenicsx.condensation.RedundantContactError`: a condensation met redundant
  contact constraints.

``except dda.DDAError`` catches every failure of the method, and nothing else.
"""

from __future__ import annotations

__all__ = ["AnalysisError", "DDAError"]


class DDAError(RuntimeError):
    """The base of every failure raised while an analysis runs."""


class AnalysisError(DDAError):
    """An increment could not be solved; the message names the cause."""
