"""Compiled kernels of the contact search (numba), with the same arithmetic as the array code.

The narrow phase (:mod:`~dda_fenicsx.contact.narrow_phase`) evaluates every candidate
(point, segment) pair: the projection parameter xi, the distance to the segment, the normal
gap, the facing and containment tests, and per group the closest valid candidate. Written
with numpy this takes some twenty passes over the candidate arrays; this kernel does it in
two passes, with the same floating-point operations in the same order (no fast-math), so
it chooses the same segments and gives the same gaps.

The tributary lengths' coverage of a facet by the facing segments of another body
(:mod:`~dda_fenicsx.contact.tributary`) is a second kernel: it merges the few intervals of
each facet in place instead of sorting all of them.

The kernels are used when numba can be imported and
:data:`dda_fenicsx.compiled.USE_NUMBA` is True (:func:`~dda_fenicsx.compiled.enabled`);
otherwise the numpy code runs.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from dda_fenicsx.compiled import enabled, jit

__all__ = ["closest_candidates", "covered_lengths", "enabled", "within_reach"]


@functools.cache
def _compiled(function: Callable[..., Any]) -> Callable[..., Any]:
    """The function compiled by numba (at the first call of a kernel, cached on disk)."""
    return jit()(function)


def _closest_candidates(
    point_xy: npt.NDArray[np.float64],
    point_normal: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
    end: npt.NDArray[np.float64],
    facet_normal: npt.NDArray[np.float64],
    point: npt.NDArray[np.int64],
    facet: npt.NDArray[np.int64],
    group: npt.NDArray[np.int64],
    half: npt.NDArray[np.float64],
    start_smooth: npt.NDArray[np.bool_],
    end_smooth: npt.NDArray[np.bool_],
    search_distance: float,
    facing_limit: float,
    tolerance: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The closest valid candidate of each group: (its index or -1, clipped xi, gap).

    The rules of :func:`~dda_fenicsx.contact.narrow_phase.closest_facing_segments`; the
    candidates are sorted by group, then facet (the first of equal distances wins).
    """
    count = len(point)
    num_groups = group[count - 1] + 1 if count else 0
    xi = np.empty(count)
    gap = np.empty(count)
    distance = np.empty(count)
    valid = np.zeros(count, dtype=np.bool_)
    closest = np.full(num_groups, -1, dtype=np.int64)
    for c in range(count):
        p, f = point[c], facet[c]
        ax, ay = start[f, 0], start[f, 1]
        ex, ey = end[f, 0] - ax, end[f, 1] - ay
        x, y = point_xy[p, 0], point_xy[p, 1]
        t = ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)
        clipped = min(max(t, 0.0), 1.0)
        dx, dy = x - (ax + clipped * ex), y - (ay + clipped * ey)
        d = math.sqrt(dx * dx + dy * dy)
        nx, ny = facet_normal[f, 0], facet_normal[f, 1]
        g = (x - (ax + t * ex)) * nx + (y - (ay + t * ey)) * ny
        xi[c], gap[c], distance[c] = t, g, d
        facing = point_normal[p, 0] * nx + point_normal[p, 1] * ny < facing_limit
        inside = (t >= -tolerance) and (t <= 1 + tolerance)
        inside = inside or (start_smooth[c] and t < 0 and t > -0.5)
        inside = inside or (end_smooth[c] and t > 1 and t < 1.5)
        valid[c] = facing and inside and g <= search_distance and g >= -search_distance - half[c]
        k = group[c]
        if closest[k] < 0 or d < distance[closest[k]]:
            closest[k] = c
    best = np.full(num_groups, -1, dtype=np.int64)
    for c in range(count):
        if not valid[c]:
            continue
        behind = -1e-9 * max(half[c], 1e-300)
        k = group[c]
        if gap[c] < behind and gap[closest[k]] >= behind:
            continue
        if best[k] < 0 or distance[c] < distance[best[k]]:
            best[k] = c
    chosen = best[best >= 0]
    out_xi = np.empty(len(chosen))
    out_gap = np.empty(len(chosen))
    for i in range(len(chosen)):
        out_xi[i] = min(max(xi[chosen[i]], 0.0), 1.0)
        out_gap[i] = gap[chosen[i]]
    return chosen, out_xi, out_gap


def _covered_lengths(
    entry_code: npt.NDArray[np.int64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    code: npt.NDArray[np.int64],
    facet: npt.NDArray[np.int64],
    segment: npt.NDArray[np.int64],
    start: npt.NDArray[np.float64],
    end: npt.NDArray[np.float64],
    facet_normal: npt.NDArray[np.float64],
    facing_limit: float,
) -> npt.NDArray[np.float64]:
    """The covered length of each entry's share [lower, upper] of its facet (in parameter).

    The rules of :func:`~dda_fenicsx.contact.tributary._coverage` and ``_covered``: the
    parameter intervals of the facet lying over the facing segments of its group (the
    candidate rows of the entry's code; ``code`` sorted), sorted, merged across gaps up to
    1e-12, intersected with the share.
    """
    count = len(entry_code)
    covered = np.zeros(count)
    largest = 0
    run = 0
    for r in range(len(code)):
        run = run + 1 if r > 0 and code[r] == code[r - 1] else 1
        largest = max(largest, run)
    begins = np.empty(largest)
    finishes = np.empty(largest)
    for e in range(count):
        first = np.searchsorted(code, entry_code[e], side="left")
        last = np.searchsorted(code, entry_code[e], side="right")
        size = 0
        for r in range(first, last):
            f, m = facet[r], segment[r]
            dot = facet_normal[m, 0] * facet_normal[f, 0] + facet_normal[m, 1] * facet_normal[f, 1]
            if not dot < facing_limit:
                continue
            ex, ey = end[m, 0] - start[m, 0], end[m, 1] - start[m, 1]
            length2 = ex * ex + ey * ey
            s0 = ((start[f, 0] - start[m, 0]) * ex + (start[f, 1] - start[m, 1]) * ey) / length2
            s1 = ((end[f, 0] - start[m, 0]) * ex + (end[f, 1] - start[m, 1]) * ey) / length2
            spread = s1 - s0
            if abs(spread) < 1e-14:
                continue
            t0, t1 = (0.0 - s0) / spread, (1.0 - s0) / spread
            begin, finish = max(min(t0, t1), 0.0), min(max(t0, t1), 1.0)
            if not finish > begin:
                continue
            # insert, keeping (begin, finish) sorted
            k = size
            while k > 0 and (
                begins[k - 1] > begin or (begins[k - 1] == begin and finishes[k - 1] > finish)
            ):
                begins[k], finishes[k] = begins[k - 1], finishes[k - 1]
                k -= 1
            begins[k], finishes[k] = begin, finish
            size += 1
        total = 0.0
        k = 0
        while k < size:
            run_begin, run_end = begins[k], finishes[k]
            k += 1
            while k < size and begins[k] <= run_end + 1e-12:
                run_end = max(run_end, finishes[k])
                k += 1
            total += max(0.0, min(upper[e], run_end) - max(lower[e], run_begin))
        covered[e] = total
    return covered


def _within_reach(
    point: npt.NDArray[np.int64],
    facet: npt.NDArray[np.int64],
    point_xy: npt.NDArray[np.float64],
    midpoint: npt.NDArray[np.float64],
    reach: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Masks of the candidate (point, facet) pairs within reach (+1e-12), and strictly within.

    The squared distance point to facet midpoint against the squared reach of the facet.
    """
    count = len(point)
    within = np.empty(count, dtype=np.bool_)
    near = np.empty(count, dtype=np.bool_)
    for c in range(count):
        p, f = point[c], facet[c]
        dx, dy = point_xy[p, 0] - midpoint[f, 0], point_xy[p, 1] - midpoint[f, 1]
        squared = dx**2 + dy**2
        r = reach[f]
        within[c] = squared <= (r + 1e-12) ** 2
        near[c] = squared < r**2
    return within, near


def within_reach(*args: Any) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """The compiled :func:`_within_reach`."""
    return _compiled(_within_reach)(*args)


def covered_lengths(*args: Any) -> npt.NDArray[np.float64]:
    """The compiled :func:`_covered_lengths`."""
    return _compiled(_covered_lengths)(*args)


def closest_candidates(
    *args: Any,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The compiled :func:`_closest_candidates`."""
    return _compiled(_closest_candidates)(*args)
