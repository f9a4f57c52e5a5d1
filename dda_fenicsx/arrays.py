"""Array idioms shared by the vectorized stages (search, tributary lengths, bases)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["concatenated_ranges"]


def concatenated_ranges(
    begin: npt.NDArray[np.integer], counts: npt.NDArray[np.integer]
) -> npt.NDArray[np.int64]:
    """Return ``begin[k] + 0, ..., begin[k] + counts[k] - 1`` for every k, concatenated.

    The positions of the runs ``[begin[k], begin[k] + counts[k])`` of a sorted array (the
    hits of ``searchsorted`` from its left and right sides), or of the rows of a CSR
    matrix (``begin = indptr[rows]``), without a Python loop.

    Args:
        begin: First position of each run.
        counts: Length of each run (>= 0).

    Returns:
        ``counts.sum()`` positions, run by run.
    """
    counts = np.asarray(counts)
    offset = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    return offset + np.repeat(begin, counts)
