"""Compiled kernels of the contact search (numba), with the same arithmetic as the array code.

The narrow phase (:mod:`~dda_fenicsx.contact.narrow_phase`) evaluates every candidate
(point, segment) pair: the projection parameter xi, the distance to the segment, the normal
gap, the facing and containment tests, and per group the closest valid candidate. Written
with numpy this takes some twenty passes over the candidate arrays; this kernel does it in
two passes, with the same floating-point operations in the same order (no fast-math), so
it chooses the same segments and gives the same gaps.

The tributary lengths' coverage of a facet by the facing segments of another body
(:mod:`~dda_fenicsx.contact.tributary`) is a second kernel: it takes the broad phase's
candidates as they are (checking their exact radius itself) and merges the few intervals
of each facet in place instead of sorting all of them.

The boundary in the current configuration (facet ends, lengths and normals, point
normals, convex corners), the averaged node normals, the body giving the points of each
body pair, the normals and gaps of the pairs on segment end nodes (with the facing sides
there), the corner pairs coinciding with a regular point and the boundary part of each
pair's point are kernels too, each one or two passes in place of five to fifteen numpy
calls and their temporaries. With all but the last two, the search of the 400-brick
wall went from 23.7 to 14.7 ms a step (``benchmarks/bench_blocks.py``, both codes in one
run); the last two took it some 15 % further, relative to the unchanged phases.

The candidates within reach with the near body pairs, the rows each body pair keeps with
their groups, the tributary lengths' entries and shares, and the rows of the kinematic
operator G of the contact force elements (:mod:`~dda_fenicsx.contact.force_elements`) are
kernels as well: on the 10-block stack each of them replaced ten to thirty numpy calls
of a few microseconds.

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

__all__ = [
    "averaged_normals",
    "body_extents",
    "boundary_geometry",
    "chosen_rows",
    "closest_candidates",
    "coincident_corners",
    "enabled",
    "element_vectors",
    "end_normals",
    "facing_sides",
    "kinematic_rows",
    "near_pairs",
    "outside_boxes",
    "pair_order",
    "pair_signatures",
    "point_bodies",
    "scaled_properties",
    "tributary_shares",
    "within_reach",
]


_Array = npt.NDArray[np.float64]
_Boundary = tuple[_Array, _Array, _Array, _Array, _Array, _Array, npt.NDArray[np.bool_]]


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
    midpoint: npt.NDArray[np.float64],
    reach: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
    end: npt.NDArray[np.float64],
    facet_normal: npt.NDArray[np.float64],
    facing_limit: float,
) -> npt.NDArray[np.float64]:
    """The covered length of each entry's share [lower, upper] of its facet (in parameter).

    The rules of :func:`~dda_fenicsx.contact.tributary._coverage` and ``_covered``: the
    parameter intervals of the facet lying over the facing segments of its group (the
    candidate rows of the entry's code, ``code`` sorted, whose facet midpoints are within
    ``reach[segment]`` of each other), sorted, merged across gaps up to 1e-12,
    intersected with the share.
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
            dx, dy = midpoint[f, 0] - midpoint[m, 0], midpoint[f, 1] - midpoint[m, 1]
            if not dx**2 + dy**2 <= reach[m] ** 2:
                continue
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


def _kinematic_rows(
    point_dof: npt.NDArray[np.int64],
    segment_dofs: npt.NDArray[np.int64],
    weights: npt.NDArray[np.float64],
    normal: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The CSR values and columns of G's rows n and t per pair (:func:`contact_force_elements`).

    A pair's row has the point's two dofs with coefficient 1 and each segment node's two
    dofs with ``-weight``, times the direction's x (even dof) or y (odd dof) component,
    ``t = (-n_y, n_x)``; its entries sorted by column (the columns of a row are distinct).
    """
    count, nodes = segment_dofs.shape
    width = 2 * (1 + nodes)
    values = np.empty((count, 2, width))
    columns = np.empty((count, 2, width), dtype=np.int64)
    block = np.empty(1 + nodes, dtype=np.int64)
    coefficient = np.empty(1 + nodes)
    order = np.empty(1 + nodes, dtype=np.int64)
    for i in range(count):
        block[0], coefficient[0] = point_dof[i], 1.0
        for j in range(nodes):
            block[1 + j], coefficient[1 + j] = segment_dofs[i, j], -weights[i, j]
        for j in range(1 + nodes):  # insertion sort of the dof blocks (distinct)
            k = j
            while k > 0 and block[order[k - 1]] > block[j]:
                order[k] = order[k - 1]
                k -= 1
            order[k] = j
        nx, ny = normal[i, 0], normal[i, 1]
        for j in range(1 + nodes):
            b = order[j]
            for c in range(2):
                column = 2 * j + c
                columns[i, 0, column] = columns[i, 1, column] = 2 * block[b] + c
                values[i, 0, column] = coefficient[b] * (nx if c == 0 else ny)
                values[i, 1, column] = coefficient[b] * (-ny if c == 0 else nx)
    return values.ravel(), columns.ravel()


_covered_lengths_inner = jit()(_covered_lengths)
""":func:`_covered_lengths` compiled, as :func:`_tributary_shares` calls it."""


def _tributary_shares(
    points: npt.NDArray[np.int64],
    segment_body: npt.NDArray[np.int64],
    body_pair: npt.NDArray[np.int64],
    point_facets: npt.NDArray[np.int64],
    point_position: npt.NDArray[np.float64],
    facet_nodes: npt.NDArray[np.int64],
    point_of_node: npt.NDArray[np.int64],
    facet_length: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    weight: npt.NDArray[np.float64],
    alone_rule: bool,
    num_bodies: int,
    code: npt.NDArray[np.int64],
    facet: npt.NDArray[np.int64],
    segment: npt.NDArray[np.int64],
    midpoint: npt.NDArray[np.float64],
    reach: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
    end: npt.NDArray[np.float64],
    facet_normal: npt.NDArray[np.float64],
    facing_limit: float,
) -> npt.NDArray[np.float64]:
    """The tributary lengths of :func:`~dda_fenicsx.contact.tributary.grouped_tributary_lengths`.

    Its entries (each pair's one or two facets, the point's slot 0, 1/2 or 1 on each and
    the slot's share ``[lower, upper]`` and weight; with ``alone_rule`` (P1) the whole
    facet where its other end is not paired in the same body pair), their covered
    lengths (:func:`_covered_lengths`) and the weighted sum per pair, summed in the
    order of the numpy code (the entries of the first facets, then those of the second
    ones), so that the lengths are the same.
    """
    count = len(points)
    entries = count
    for i in range(count):
        if point_facets[points[i], 1] != point_facets[points[i], 0]:
            entries += 1
    entry_pair = np.empty(entries, dtype=np.int64)
    entry_facet = np.empty(entries, dtype=np.int64)
    slot = np.empty(entries, dtype=np.int64)
    k = count
    for i in range(count):
        first, second = point_facets[points[i], 0], point_facets[points[i], 1]
        entry_pair[i], entry_facet[i] = i, first
        slot[i] = np.int64(np.rint(2.0 * point_position[points[i]]))
        if second != first:
            entry_pair[k], entry_facet[k], slot[k] = i, second, 2
            k += 1
    lo, hi, part = lower[slot], upper[slot], weight[slot]
    if alone_rule:
        num_pairs = 0
        for i in range(count):
            num_pairs = max(num_pairs, body_pair[i] + 1)
        paired = np.sort(points * num_pairs + body_pair)
        for e in range(entries):
            other_point = point_of_node[facet_nodes[entry_facet[e], 1 if slot[e] == 0 else 0]]
            alone = other_point < 0
            if not alone:
                wanted = other_point * num_pairs + body_pair[entry_pair[e]]
                where = min(np.searchsorted(paired, wanted), count - 1)
                alone = paired[where] != wanted
            if alone:
                lo[e], hi[e], part[e] = 0.0, 1.0, 1.0
    entry_code = entry_facet * num_bodies + segment_body[entry_pair]
    covered = _covered_lengths_inner(
        entry_code,
        lo,
        hi,
        code,
        facet,
        segment,
        midpoint,
        reach,
        start,
        end,
        facet_normal,
        facing_limit,
    )
    lengths = np.zeros(count)
    for e in range(entries):
        lengths[entry_pair[e]] += (
            part[e] * facet_length[entry_facet[e]] * (covered[e] / (hi[e] - lo[e]))
        )
    return lengths


def _near_pairs(
    point: npt.NDArray[np.integer],
    facet: npt.NDArray[np.integer],
    within: npt.NDArray[np.bool_],
    near: npt.NDArray[np.bool_],
    point_body: npt.NDArray[np.integer],
    facet_body: npt.NDArray[np.integer],
    num_bodies: int,
) -> tuple[npt.NDArray[np.int64], ...]:
    """The candidates within reach and the body pairs that are near (``ContactSearch``).

    Returns the kept rows' points, facets, point bodies, facet bodies and (lower,
    higher) body pair codes; the codes ``point B + body`` of the near rows (consecutive
    repeats dropped, as the rows come sorted by point), their points and bodies; and
    the sorted distinct codes of the near body pairs.
    """
    count = 0
    for i in range(len(point)):
        if within[i]:
            count += 1
    kept_point = np.empty(count, dtype=np.int64)
    kept_facet = np.empty(count, dtype=np.int64)
    kept_body = np.empty(count, dtype=np.int64)
    kept_other = np.empty(count, dtype=np.int64)
    pair_code = np.empty(count, dtype=np.int64)
    near_code = np.empty(count, dtype=np.int64)
    k = 0
    m = 0
    for i in range(len(point)):
        if not within[i]:
            continue
        p, f = point[i], facet[i]
        body, other = point_body[p], facet_body[f]
        kept_point[k], kept_facet[k], kept_body[k], kept_other[k] = p, f, body, other
        pair_code[k] = min(body, other) * num_bodies + max(body, other)
        if near[i]:
            code = p * num_bodies + other
            if m == 0 or code != near_code[m - 1]:
                near_code[m] = code
                m += 1
        k += 1
    near_code = near_code[:m]
    near_point = near_code // num_bodies
    near_other = near_code % num_bodies
    near_pair = np.empty(m, dtype=np.int64)
    for j in range(m):
        body = point_body[near_point[j]]
        near_pair[j] = min(body, near_other[j]) * num_bodies + max(body, near_other[j])
    near_pair = np.sort(near_pair)
    distinct = 0
    for j in range(m):
        if j == 0 or near_pair[j] != near_pair[j - 1]:
            near_pair[distinct] = near_pair[j]
            distinct += 1
    return (
        kept_point,
        kept_facet,
        kept_body,
        kept_other,
        pair_code,
        near_code,
        near_point,
        near_other,
        near_pair[:distinct].copy(),
    )


def _chosen_rows(
    pairs_code: npt.NDArray[np.int64],
    pair_code: npt.NDArray[np.int64],
    body: npt.NDArray[np.int64],
    point_giver: npt.NDArray[np.integer],
    convex_corner: npt.NDArray[np.bool_],
    point: npt.NDArray[np.int64],
    facet: npt.NDArray[np.int64],
    other: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.int64], ...]:
    """The rows of the body pairs in contact whose point body gives them, or corners.

    A row is kept if its body pair ``pair_code`` is one of the sorted ``pairs_code`` and
    its point's body gives that pair's points, or else its point is a convex corner.
    Returns the kept rows' points, facets and facet bodies, and their groups (one point
    against one other body, numbered in the rows' order).
    """
    keep = np.zeros(len(point), dtype=np.bool_)
    count = 0
    last = pairs_code.size - 1
    for i in range(len(point)):
        j = min(np.searchsorted(pairs_code, pair_code[i]), last)
        if pairs_code[j] == pair_code[i] and (body[i] == point_giver[j] or convex_corner[point[i]]):
            keep[i] = True
            count += 1
    chosen_point = np.empty(count, dtype=np.int64)
    chosen_facet = np.empty(count, dtype=np.int64)
    chosen_other = np.empty(count, dtype=np.int64)
    group = np.empty(count, dtype=np.int64)
    k = 0
    for i in range(len(point)):
        if keep[i]:
            chosen_point[k], chosen_facet[k], chosen_other[k] = point[i], facet[i], other[i]
            new = k == 0 or point[i] != chosen_point[k - 1] or other[i] != chosen_other[k - 1]
            group[k] = (0 if k == 0 else group[k - 1]) + (1 if new and k > 0 else 0)
            k += 1
    return chosen_point, chosen_facet, chosen_other, group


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


@jit(inline="always")
def _normal_sum(
    facet_normal: npt.NDArray[np.float64], first: int, second: int
) -> tuple[float, float]:  # pragma: no cover - compiled
    """The normalized sum of the normals of facets ``first`` and ``second``."""
    sx = facet_normal[first, 0] + facet_normal[second, 0]
    sy = facet_normal[first, 1] + facet_normal[second, 1]
    size = np.sqrt(sx * sx + sy * sy)
    return sx / size, sy / size


def _boundary_geometry(
    x: npt.NDArray[np.float64],
    facet_nodes: npt.NDArray[np.integer],
    point_facets: npt.NDArray[np.integer],
    point_position: npt.NDArray[np.float64],
    corner_angle: float,
) -> _Boundary:
    """Facet ends, lengths and normals, point coordinates and normals, convex corners.

    The formulas of :meth:`~dda_fenicsx.contact.boundary.BoundaryGeometry.build`, in one
    pass over the facets and one over the points: ``n = (t_y, -t_x) / |t|`` with
    ``t = b - a``, a point's normal the normalized sum of its two facets' normals, a
    convex corner where they turn left by more than ``corner_angle``.
    """
    facets, points = facet_nodes.shape[0], point_facets.shape[0]
    start, end = np.empty((facets, 2)), np.empty((facets, 2))
    length, normal = np.empty(facets), np.empty((facets, 2))
    for f in range(facets):
        a, b = facet_nodes[f, 0], facet_nodes[f, 1]
        start[f, 0], start[f, 1], end[f, 0], end[f, 1] = x[a, 0], x[a, 1], x[b, 0], x[b, 1]
        tx, ty = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1]
        size = np.sqrt(tx * tx + ty * ty)
        length[f], normal[f, 0], normal[f, 1] = size, ty / size, -tx / size
    coordinates, point_normal = np.empty((points, 2)), np.empty((points, 2))
    convex = np.empty(points, dtype=np.bool_)
    for p in range(points):
        first, second = point_facets[p, 0], point_facets[p, 1]
        point_normal[p, 0], point_normal[p, 1] = _normal_sum(normal, first, second)
        t = point_position[p]
        for k in range(2):
            coordinates[p, k] = start[first, k] + t * (end[first, k] - start[first, k])
        dot = normal[first, 0] * normal[second, 0] + normal[first, 1] * normal[second, 1]
        turn = np.arccos(min(max(dot, -1.0), 1.0))
        cross = normal[second, 0] * normal[first, 1] - normal[second, 1] * normal[first, 0]
        convex[p] = turn > corner_angle and cross > 0
    return start, end, length, normal, coordinates, point_normal, convex


def _averaged_normals(
    facet_normal: npt.NDArray[np.float64],
    outgoing: npt.NDArray[np.integer],
    incoming: npt.NDArray[np.integer],
    smooth_limit: float,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """The normalized sum of each node's two facet normals, and ``n_out . n_in > limit``.

    The rule of :func:`~dda_fenicsx.contact.boundary.averaged_normals` (an index -1, a
    node without that facet, is the last facet, as in numpy).
    """
    count = outgoing.shape[0]
    averaged, smooth = np.empty((count, 2)), np.empty(count, dtype=np.bool_)
    for node in range(count):
        o, i = outgoing[node], incoming[node]
        averaged[node, 0], averaged[node, 1] = _normal_sum(facet_normal, o, i)
        dot = facet_normal[o, 0] * facet_normal[i, 0] + facet_normal[o, 1] * facet_normal[i, 1]
        smooth[node] = dot > smooth_limit
    return averaged, smooth


@jit(inline="always")
def _facing_side(
    facet_normal: npt.NDArray[np.float64],
    first: int,
    second: int,
    own: int,
    mate: int,
    facing_limit: float,
) -> tuple[bool, int]:  # pragma: no cover - compiled
    """Whether facet ``first`` or ``second`` faces facet ``own`` or ``mate``, and which.

    Each side's smaller dot product with the two point sides; the side with the smaller
    one (the first on a tie) faces where it is below ``facing_limit``.
    """
    best, best_dot = first, np.inf
    for side in (first, second):
        nx, ny = facet_normal[side, 0], facet_normal[side, 1]
        dot = min(
            nx * facet_normal[own, 0] + ny * facet_normal[own, 1],
            nx * facet_normal[mate, 0] + ny * facet_normal[mate, 1],
        )
        if dot < best_dot or side == first:
            best, best_dot = side, dot
    return best_dot < facing_limit, best


def _facing_sides(
    facet_normal: npt.NDArray[np.float64],
    sides: npt.NDArray[np.integer],
    point_sides: npt.NDArray[np.integer],
    facing_limit: float,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """Whether one of the two ``sides`` faces one of the two ``point_sides``, and its normal.

    The rule of :func:`~dda_fenicsx.contact.boundary.facing_sides` (:func:`_facing_side`
    per row).
    """
    count = sides.shape[0]
    mask, chosen = np.empty(count, dtype=np.bool_), np.empty((count, 2))
    for k in range(count):
        mask[k], best = _facing_side(
            facet_normal,
            sides[k, 0],
            sides[k, 1],
            point_sides[k, 0],
            point_sides[k, 1],
            facing_limit,
        )
        chosen[k, 0], chosen[k, 1] = facet_normal[best, 0], facet_normal[best, 1]
    return mask, chosen


def _end_normals(
    xi: npt.NDArray[np.float64],
    point: npt.NDArray[np.integer],
    facet: npt.NDArray[np.integer],
    gap: npt.NDArray[np.float64],
    facet_nodes: npt.NDArray[np.integer],
    node_normal: npt.NDArray[np.float64],
    node_smooth: npt.NDArray[np.bool_],
    outgoing: npt.NDArray[np.integer],
    incoming: npt.NDArray[np.integer],
    convex_corner: npt.NDArray[np.bool_],
    point_normal: npt.NDArray[np.float64],
    point_facets: npt.NDArray[np.integer],
    facet_normal: npt.NDArray[np.float64],
    start: npt.NDArray[np.float64],
    end: npt.NDArray[np.float64],
    point_xy: npt.NDArray[np.float64],
    tolerance: float,
    facing_limit: float,
) -> npt.NDArray[np.float64]:
    """The normal of each chosen pair; at a segment end node, its gap too (in place).

    The rules of :func:`~dda_fenicsx.contact.narrow_phase.closest_facing_segments`: the
    segment's normal inside it; on an end node (``xi`` within ``tolerance`` of 0 or 1) the
    node's averaged normal if the boundary is smooth there, else minus the point's normal
    if the point is not a convex corner, else the normal of the node side facing a side
    of the point (:func:`_facing_side`), else the node's normal; the gap is then taken
    from the node along that normal.
    """
    count = xi.size
    normal = np.empty((count, 2))
    for k in range(count):
        f, p = facet[k], point[k]
        nx, ny = facet_normal[f, 0], facet_normal[f, 1]
        if tolerance < xi[k] < 1 - tolerance:
            normal[k, 0], normal[k, 1] = nx, ny
            continue
        near_start = xi[k] <= 0.5
        node = facet_nodes[f, 0] if near_start else facet_nodes[f, 1]
        nx, ny = node_normal[node, 0], node_normal[node, 1]
        if not node_smooth[node]:
            if not convex_corner[p]:
                nx, ny = -point_normal[p, 0], -point_normal[p, 1]
            else:
                aligned, side = _facing_side(
                    facet_normal,
                    outgoing[node],
                    incoming[node],
                    point_facets[p, 0],
                    point_facets[p, 1],
                    facing_limit,
                )
                if aligned:
                    nx, ny = facet_normal[side, 0], facet_normal[side, 1]
        normal[k, 0], normal[k, 1] = nx, ny
        ax, ay = (start[f, 0], start[f, 1]) if near_start else (end[f, 0], end[f, 1])
        gap[k] = (point_xy[p, 0] - ax) * nx + (point_xy[p, 1] - ay) * ny
    return normal


def _coincident_corners(
    regular: npt.NDArray[np.int64],
    corner_point: npt.NDArray[np.int64],
    corner_pair: npt.NDArray[np.int64],
    candidate_corner: npt.NDArray[np.int64],
    candidate_other: npt.NDArray[np.int64],
    point_xy: npt.NDArray[np.float64],
    threshold: npt.NDArray[np.float64],
    num_pairs: int,
) -> npt.NDArray[np.bool_]:
    """Mask of the corner pairs whose corner coincides with a regular point of the same pair.

    The rule of :meth:`~dda_fenicsx.contact.search.ContactSearch._coincides`: a corner
    pair (``corner_point``, ``corner_pair``; sorted by point) coincides if a candidate
    (corner, other) point pair has ``other`` paired regularly in that body pair (its code
    ``other * num_pairs + pair`` in the sorted ``regular``) within ``threshold[corner]``.
    """
    result = np.zeros(corner_point.size, dtype=np.bool_)
    for c in range(candidate_corner.size):
        corner, other = candidate_corner[c], candidate_other[c]
        dx = point_xy[corner, 0] - point_xy[other, 0]
        dy = point_xy[corner, 1] - point_xy[other, 1]
        if not np.sqrt(dx**2 + dy**2) <= threshold[corner]:
            continue
        first = np.searchsorted(corner_point, corner, side="left")
        last = np.searchsorted(corner_point, corner, side="right")
        for e in range(first, last):
            code = other * num_pairs + corner_pair[e]
            where = np.searchsorted(regular, code)
            if where < regular.size and regular[where] == code:
                result[e] = True
    return result


def _point_bodies(
    pairs_code: npt.NDArray[np.int64],
    near_point: npt.NDArray[np.int64],
    near_other: npt.NDArray[np.int64],
    point_body: npt.NDArray[np.integer],
    point_facets: npt.NDArray[np.integer],
    facet_length: npt.NDArray[np.float64],
    facet_count: npt.NDArray[np.integer],
    num_bodies: int,
) -> npt.NDArray[np.int64]:
    """The body giving the points of each body pair ``low * B + high`` (B bodies).

    The rule of :meth:`~dda_fenicsx.contact.search.ContactSearch._point_bodies`: the body
    whose points near the other have the smaller mean facet length (5 % apart), else the
    one with fewer facets. The lengths are summed per direction (body, other) in the
    order of the near points, as ``numpy.bincount`` does; every near direction's body
    pair is one of ``pairs_code`` (sorted).
    """
    # per body pair and side (the lower body's points near the higher, or the reverse):
    # the sum of the near points' facet lengths in their order, and their number
    total = np.zeros((pairs_code.size, 2))
    members = np.zeros((pairs_code.size, 2), dtype=np.int64)
    for i in range(near_point.size):
        p = near_point[i]
        body, other = point_body[p], near_other[i]
        low, high = min(body, other), max(body, other)
        k = np.searchsorted(pairs_code, low * num_bodies + high)
        side = 0 if body == low else 1
        total[k, side] += facet_length[point_facets[p, 0]] + facet_length[point_facets[p, 1]]
        members[k, side] += 1
    giver = np.empty(pairs_code.size, dtype=np.int64)
    for k in range(pairs_code.size):
        low, high = pairs_code[k] // num_bodies, pairs_code[k] % num_bodies
        size_low = total[k, 0] / (2.0 * members[k, 0]) if members[k, 0] else np.inf
        size_high = total[k, 1] / (2.0 * members[k, 1]) if members[k, 1] else np.inf
        if abs(size_low - size_high) > 0.05 * min(size_low, size_high):
            low_gives = size_low < size_high
        else:
            low_gives = facet_count[low] <= facet_count[high]
        giver[k] = low if low_gives else high
    return giver


def point_bodies(*args: Any) -> npt.NDArray[np.int64]:
    """The compiled :func:`_point_bodies`."""
    return _compiled(_point_bodies)(*args)


def _pair_signatures(
    point: npt.NDArray[np.integer],
    segment_facet: npt.NDArray[np.integer],
    normal: npt.NDArray[np.float64],
    point_body: npt.NDArray[np.integer],
    facet_body: npt.NDArray[np.integer],
    point_facets: npt.NDArray[np.integer],
    start: npt.NDArray[np.float64],
    end: npt.NDArray[np.float64],
    facet_tag: npt.NDArray[np.integer],
) -> npt.NDArray[np.int64]:
    """Each pair's (point body, segment body, point part, segment part), (P, 4).

    The point part is the tag of the point's facet that faces the segment (the first on
    a tie), the rule of :func:`~dda_fenicsx.contact.properties._point_tag`: of the
    point's two facets, the one whose normal ``(t_y, -t_x)`` (unnormalized) has the
    smaller dot product with the pair's normal.
    """
    signature = np.empty((point.size, 4), dtype=np.int64)
    for k in range(point.size):
        best, best_dot = 0, np.inf
        for side in range(2):
            f = point_facets[point[k], side]
            tx, ty = end[f, 0] - start[f, 0], end[f, 1] - start[f, 1]
            dot = ty * normal[k, 0] + -tx * normal[k, 1]
            if dot < best_dot or side == 0:
                best, best_dot = f, dot
        signature[k, 0] = point_body[point[k]]
        signature[k, 1] = facet_body[segment_facet[k]]
        signature[k, 2] = facet_tag[best]
        signature[k, 3] = facet_tag[segment_facet[k]]
    return signature


def pair_signatures(*args: Any) -> npt.NDArray[np.int64]:
    """The compiled :func:`_pair_signatures`."""
    return _compiled(_pair_signatures)(*args)


def _scaled_properties(
    constants: npt.NDArray[np.float64],
    tributary: npt.NDArray[np.float64],
    debonded: npt.NDArray[np.bool_],
) -> tuple[_Array, _Array, _Array, _Array, _Array, _Array, _Array, _Array]:
    """The pairs' properties from their joints' constants (``pair_properties``' rules).

    ``constants`` holds per pair tan(phi), tan(psi), c, T, c_r, T_r, k_n, k_s (NaN for a
    rigid stiffness); the strengths are scaled by the tributary length l, a debonded
    pair (``debonded``, or none if empty) takes its residual strengths, and a
    compliance is 1 / (k l) for a finite k and l > 0, else 0.
    """
    count = tributary.size
    friction, dilation = np.empty(count), np.empty(count)
    cohesion, tension = np.empty(count), np.empty(count)
    residual_cohesion, residual_tension = np.empty(count), np.empty(count)
    normal_compliance, shear_compliance = np.zeros(count), np.zeros(count)
    for k in range(count):
        length = tributary[k]
        friction[k], dilation[k] = constants[k, 0], constants[k, 1]
        residual_cohesion[k] = constants[k, 4] * length
        residual_tension[k] = constants[k, 5] * length
        if debonded.size and debonded[k]:
            cohesion[k], tension[k] = residual_cohesion[k], residual_tension[k]
        else:
            cohesion[k], tension[k] = constants[k, 2] * length, constants[k, 3] * length
        if length > 0:
            if not np.isnan(constants[k, 6]):
                normal_compliance[k] = 1.0 / (constants[k, 6] * length)
            if not np.isnan(constants[k, 7]):
                shear_compliance[k] = 1.0 / (constants[k, 7] * length)
    return (
        friction,
        dilation,
        cohesion,
        tension,
        residual_cohesion,
        residual_tension,
        normal_compliance,
        shear_compliance,
    )


def scaled_properties(
    *args: Any,
) -> tuple[_Array, _Array, _Array, _Array, _Array, _Array, _Array, _Array]:
    """The compiled :func:`_scaled_properties`."""
    return _compiled(_scaled_properties)(*args)


def boundary_geometry(*args: Any) -> _Boundary:
    """The compiled :func:`_boundary_geometry`."""
    return _compiled(_boundary_geometry)(*args)


def averaged_normals(*args: Any) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """The compiled :func:`_averaged_normals`."""
    return _compiled(_averaged_normals)(*args)


def end_normals(*args: Any) -> npt.NDArray[np.float64]:
    """The compiled :func:`_end_normals`."""
    return _compiled(_end_normals)(*args)


def facing_sides(*args: Any) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """The compiled :func:`_facing_sides`."""
    return _compiled(_facing_sides)(*args)


def coincident_corners(*args: Any) -> npt.NDArray[np.bool_]:
    """The compiled :func:`_coincident_corners`."""
    return _compiled(_coincident_corners)(*args)


def within_reach(*args: Any) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """The compiled :func:`_within_reach`."""
    return _compiled(_within_reach)(*args)


def near_pairs(*args: Any) -> tuple[npt.NDArray[np.int64], ...]:
    """The compiled :func:`_near_pairs`."""
    return _compiled(_near_pairs)(*args)


def chosen_rows(*args: Any) -> tuple[npt.NDArray[np.int64], ...]:
    """The compiled :func:`_chosen_rows`."""
    return _compiled(_chosen_rows)(*args)


def kinematic_rows(*args: Any) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The compiled :func:`_kinematic_rows`."""
    return _compiled(_kinematic_rows)(*args)


def tributary_shares(*args: Any) -> npt.NDArray[np.float64]:
    """The compiled :func:`_tributary_shares`."""
    return _compiled(_tributary_shares)(*args)


def closest_candidates(
    *args: Any,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The compiled :func:`_closest_candidates`."""
    return _compiled(_closest_candidates)(*args)


def _body_extents(
    length: npt.NDArray[np.float64],
    facet_order: npt.NDArray[np.integer],
    facet_first: npt.NDArray[np.integer],
    point_xy: npt.NDArray[np.float64],
    point_order: npt.NDArray[np.integer],
    point_first: npt.NDArray[np.integer],
    start: npt.NDArray[np.float64],
    end: npt.NDArray[np.float64],
) -> tuple[_Array, _Array, _Array, _Array, _Array]:
    """Per body half its largest and its smallest facet length and its box; facet midpoints.

    The values of ``ContactSearch``'s reductions over each body's facets (ordered by body,
    body b's from ``facet_first[b]``) and points; every body has facets and points.
    """
    bodies = facet_first.size
    half = np.empty(bodies)
    shortest = np.empty(bodies)
    lower = np.empty((bodies, 2))
    upper = np.empty((bodies, 2))
    for b in range(bodies):
        stop = facet_order.size if b + 1 == bodies else facet_first[b + 1]
        largest = smallest = length[facet_order[facet_first[b]]]
        for k in range(facet_first[b] + 1, stop):
            value = length[facet_order[k]]
            largest, smallest = max(largest, value), min(smallest, value)
        half[b], shortest[b] = 0.5 * largest, smallest
        stop = point_order.size if b + 1 == bodies else point_first[b + 1]
        first = point_order[point_first[b]]
        for axis in range(2):
            lower[b, axis] = upper[b, axis] = point_xy[first, axis]
        for k in range(point_first[b] + 1, stop):
            p = point_order[k]
            for axis in range(2):
                lower[b, axis] = min(lower[b, axis], point_xy[p, axis])
                upper[b, axis] = max(upper[b, axis], point_xy[p, axis])
    midpoint = np.empty((start.shape[0], 2))
    for f in range(start.shape[0]):
        for axis in range(2):
            midpoint[f, axis] = 0.5 * (start[f, axis] + end[f, axis])
    return half, shortest, lower, upper, midpoint


def body_extents(*args: Any) -> tuple[_Array, _Array, _Array, _Array, _Array]:
    """The compiled :func:`_body_extents`."""
    return _compiled(_body_extents)(*args)


def _outside_boxes(
    point: npt.NDArray[np.integer],
    body: npt.NDArray[np.integer],
    point_xy: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    near_code: npt.NDArray[np.int64],
    num_bodies: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The (point, body) candidates with the point inside the body's box and not near it.

    ``near_code`` holds the sorted codes ``point B + body`` of the points near a body.
    """
    keep = np.zeros(point.size, dtype=np.bool_)
    count = 0
    for i in range(point.size):
        p, b = point[i], body[i]
        x, y = point_xy[p, 0], point_xy[p, 1]
        if not (lower[b, 0] <= x <= upper[b, 0] and lower[b, 1] <= y <= upper[b, 1]):
            continue
        if near_code.size:
            code = p * num_bodies + b
            where = min(np.searchsorted(near_code, code), near_code.size - 1)
            if near_code[where] == code:
                continue
        keep[i] = True
        count += 1
    kept_point = np.empty(count, dtype=np.int64)
    kept_body = np.empty(count, dtype=np.int64)
    k = 0
    for i in range(point.size):
        if keep[i]:
            kept_point[k], kept_body[k] = point[i], body[i]
            k += 1
    return kept_point, kept_body


def outside_boxes(*args: Any) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The compiled :func:`_outside_boxes`."""
    return _compiled(_outside_boxes)(*args)


def _pair_order(
    point: npt.NDArray[np.integer],
    segment_facet: npt.NDArray[np.integer],
    point_body: npt.NDArray[np.integer],
    facet_body: npt.NDArray[np.integer],
    pairs_code: npt.NDArray[np.int64],
    point_giver: npt.NDArray[np.integer],
    num_bodies: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_], npt.NDArray[np.int64]]:
    """The body pair of each found pair, whether it is a corner pair, and a sort key.

    The body pair is its position in ``pairs_code``; a corner pair's point body does
    not give the body pair's points. The key's stable sort order is that of
    ``numpy.lexsort((point, is_corner, pair))``: by body pair, the regular pairs first,
    then by point (the sort is numpy's: numba's is 40 times slower on sorted runs).
    """
    count = point.size
    pair = np.empty(count, dtype=np.int64)
    corner = np.empty(count, dtype=np.bool_)
    key = np.empty(count, dtype=np.int64)
    points = max(int(point.max()) + 1, 1) if count else 1
    for i in range(count):
        body, other = point_body[point[i]], facet_body[segment_facet[i]]
        code = min(body, other) * num_bodies + max(body, other)
        pair[i] = np.searchsorted(pairs_code, code)
        corner[i] = body != point_giver[pair[i]]
        key[i] = (2 * pair[i] + (1 if corner[i] else 0)) * points + point[i]
    return pair, corner, key


def pair_order(
    *args: Any,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_], npt.NDArray[np.int64]]:
    """The compiled :func:`_pair_order`."""
    return _compiled(_pair_order)(*args)


def _element_vectors(
    cohesion: npt.NDArray[np.float64],
    tension: npt.NDArray[np.float64],
    normal_compliance: npt.NDArray[np.float64],
    shear_compliance: npt.NDArray[np.float64],
    gap: npt.NDArray[np.float64],
) -> tuple[_Array, _Array, _Array]:
    """The contact force elements' vectors, interleaved per pair.

    K^fc (c l, c l, T l), the compliances (normal, shear) and the gaps (g0, 0).
    """
    count = gap.size
    strengths = np.empty(3 * count)
    compliance = np.empty(2 * count)
    gaps = np.zeros(2 * count)
    for k in range(count):
        strengths[3 * k] = strengths[3 * k + 1] = cohesion[k]
        strengths[3 * k + 2] = tension[k]
        compliance[2 * k], compliance[2 * k + 1] = normal_compliance[k], shear_compliance[k]
        gaps[2 * k] = gap[k]
    return strengths, compliance, gaps


def element_vectors(*args: Any) -> tuple[_Array, _Array, _Array]:
    """The compiled :func:`_element_vectors`."""
    return _compiled(_element_vectors)(*args)
