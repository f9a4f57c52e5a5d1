"""A uniform-grid spatial index of axis-aligned boxes, for the layout computations.

Every box is entered into the cells of a uniform grid it covers; two boxes can overlap
only if they share a cell, and a point can lie in a box only if the box covers the
point's cell. The cell size starts at the median box extent and doubles until the
grid holds at most a few entries per box, so the index costs O(n log n) for the boxes
of a layout of n segments (no all-pairs arrays), whatever the spread of their sizes.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dda_fenicsx.arrays import concatenated_ranges

_ENTRIES_PER_BOX = 8  # grid entries per box allowed before the cells are made coarser


def _grid(
    lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], float, npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Return the grid origin, cell size and each box's first and last cell (ix, iy)."""
    origin = lo.min(axis=0)
    extent = np.max(hi - lo, axis=1)
    positive = extent[extent > 0.0]
    span = float(np.max(hi.max(axis=0) - origin))
    cell = float(np.median(positive)) if len(positive) else max(span, 1.0)
    if not cell > 0.0:
        cell = 1.0
    while True:
        first = np.floor((lo - origin) / cell).astype(np.int64)
        last = np.floor((hi - origin) / cell).astype(np.int64)
        entries = int(np.prod(last - first + 1, axis=1).sum())
        if entries <= _ENTRIES_PER_BOX * len(lo) + 64 or cell > 2.0 * span:
            return origin, cell, first, last
        cell *= 2.0


def _cell_entries(
    first: npt.NDArray[np.int64], last: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Return (box, ix, iy) of every grid cell each box covers."""
    nx = last[:, 0] - first[:, 0] + 1
    ny = last[:, 1] - first[:, 1] + 1
    counts = nx * ny
    box = np.repeat(np.arange(len(first)), counts)
    start = np.concatenate(([0], np.cumsum(counts)[:-1]))
    local = np.arange(int(counts.sum())) - np.repeat(start, counts)
    ix = first[box, 0] + local // ny[box]
    iy = first[box, 1] + local % ny[box]
    return box, ix, iy


def overlapping_boxes(
    lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Return the pairs ``i < j`` of closed boxes ``[lo, hi]`` that overlap, sorted by (i, j).

    Args:
        lo: Lower corners, shape (n, 2).
        hi: Upper corners, shape (n, 2).

    Returns:
        The arrays ``i`` and ``j`` of the pairs with ``lo_i <= hi_j`` and ``lo_j <= hi_i``
        in both coordinates, in lexicographic order.
    """
    n = len(lo)
    if n < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    _, _, first, last = _grid(lo, hi)
    box, ix, iy = _cell_entries(first, last)
    key = ix * np.int64(int(last[:, 1].max()) + 1) + iy
    order = np.argsort(key, kind="stable")
    key, box = key[order], box[order]
    starts = np.flatnonzero(np.concatenate(([True], key[1:] != key[:-1])))
    ends = np.append(starts[1:], len(key))
    group_end = np.repeat(ends, ends - starts)
    partners = group_end - np.arange(len(key)) - 1  # later entries of the same cell
    a = np.repeat(np.arange(len(key)), partners)
    offset = np.arange(len(a)) - np.repeat(np.cumsum(partners) - partners, partners)
    b = a + 1 + offset
    i, j = np.minimum(box[a], box[b]), np.maximum(box[a], box[b])
    keep = (i != j) & np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
    pair = np.unique(i[keep] * np.int64(n) + j[keep])
    return pair // n, pair % n


def points_in_boxes(
    points: npt.NDArray[np.float64], lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Return the pairs (box, point) of the points lying in closed boxes ``[lo, hi]``.

    Args:
        points: Points, shape (m, 2).
        lo: Lower box corners, shape (n, 2).
        hi: Upper box corners, shape (n, 2).

    Returns:
        The arrays ``box`` and ``point`` of the pairs with ``lo <= point <= hi``, sorted
        by (box, point).
    """
    if len(lo) == 0 or len(points) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    origin, cell, first, last = _grid(lo, hi)
    box, ix, iy = _cell_entries(first, last)
    point_cell = np.floor((points - origin) / cell).astype(np.int64)
    inside = np.all((point_cell >= first.min(axis=0)) & (point_cell <= last.max(axis=0)), axis=1)
    height = np.int64(int(last[:, 1].max()) + 1)
    key = ix * height + iy
    order = np.argsort(key, kind="stable")
    key, box = key[order], box[order]
    candidates = np.flatnonzero(inside)
    point_key = point_cell[candidates, 0] * height + point_cell[candidates, 1]
    begin = np.searchsorted(key, point_key, side="left")
    end = np.searchsorted(key, point_key, side="right")
    counts = end - begin
    point = np.repeat(candidates, counts)
    box = box[concatenated_ranges(begin, counts)]
    keep = np.all((lo[box] <= points[point]) & (points[point] <= hi[box]), axis=1)
    pair = np.unique(box[keep] * np.int64(len(points)) + point[keep])
    return pair // len(points), pair % len(points)
