"""The displacement factor of a picture: magnify what is too small to see, nothing else."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

ROUND_OFF = 1e-9
"""Largest displacement, relative to the model size, that is taken as round-off."""

MAX_SCALE = 1e5
"""Largest displacement magnification chosen by default."""


def magnification(
    reference: npt.NDArray,
    displacement: npt.NDArray,
    triangles: npt.NDArray | None = None,
    *,
    measured: npt.NDArray | None = None,
    fraction: float = 0.05,
    max_scale: float = MAX_SCALE,
    round_off: float = ROUND_OFF,
    keep_area: float = 0.5,
) -> float:
    """The displacement factor of a picture: magnify what is too small to see, nothing else.

    * 1 (true scale) when the largest displacement is round-off: at most ``round_off``
      times the model size (the largest extent of ``reference``);
    * otherwise the factor that draws the largest displacement of the ``measured`` nodes
      as ``fraction`` of the model size, but at most ``max_scale``, and at most the factor
      at which a triangle of ``triangles`` would shrink below ``keep_area`` of its area
      (a magnified localized displacement, such as the flow at a footing corner, would
      otherwise fold elements over);
    * never less than 1: a displacement that is already visible is drawn at true scale.

    Args:
        reference: (N, 2 or 3) node positions of the undeformed picture.
        displacement: (N, 2) displacement of the nodes.
        triangles: (C, 3) node indices of the cells checked for folding (None: no check).
        measured: Boolean mask (N,) of the nodes whose displacement sets the factor, e.g.
            the nodes outside cells flowing plastically (None or none set: all nodes).
        fraction: Drawn size of the largest measured displacement, relative to the model.
        max_scale: Largest factor.
        round_off: Relative displacement below which the picture is drawn at true scale.
        keep_area: Smallest drawn area of a cell, relative to its true area.

    Returns:
        The factor (>= 1).
    """
    reference = np.asarray(reference, dtype=float)[:, :2]
    displacement = np.asarray(displacement, dtype=float)[:, :2]
    if not len(reference):
        return 1.0
    size = float(np.ptp(reference, axis=0).max()) or 1.0
    length = np.linalg.norm(displacement, axis=1)
    largest = float(length.max())
    if largest <= round_off * size:
        return 1.0
    if measured is not None and np.any(measured):
        largest_measured = float(length[np.asarray(measured, dtype=bool)].max())
        if largest_measured > round_off * size:
            largest = largest_measured
    scale = min(fraction * size / largest, max_scale)
    if triangles is not None and len(triangles):
        scale = min(scale, fold_limit(reference, displacement, triangles, keep_area=keep_area))
    return max(1.0, float(scale))


def fold_limit(
    reference: npt.NDArray,
    displacement: npt.NDArray,
    triangles: npt.NDArray,
    *,
    keep_area: float = 0.5,
) -> float:
    """The largest factor s that keeps every triangle from shrinking below ``keep_area``.

    The triangles are drawn at ``reference + s * displacement``; ``inf`` if no factor
    shrinks one that much.

    Args:
        reference: (N, 2 or 3) node positions.
        displacement: (N, 2) node displacements.
        triangles: (C, 3) node indices.
        keep_area: Smallest area kept, relative to the reference area.

    Returns:
        The factor.
    """
    x = np.asarray(reference, dtype=float)[:, :2]
    u = np.asarray(displacement, dtype=float)[:, :2]
    t = np.asarray(triangles)[:, :3]
    e1, e2 = x[t[:, 1]] - x[t[:, 0]], x[t[:, 2]] - x[t[:, 0]]
    d1, d2 = u[t[:, 1]] - u[t[:, 0]], u[t[:, 2]] - u[t[:, 0]]

    def cross(a, b):
        return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

    a0 = cross(e1, e2)
    valid = np.abs(a0) > 0
    a0 = np.where(valid, a0, 1.0)
    # area(s) / area(0) = 1 + q1 s + q2 s^2; find the first s > 0 where it is keep_area
    q1 = (cross(e1, d2) + cross(d1, e2)) / a0
    q2 = cross(d1, d2) / a0
    q0 = 1.0 - keep_area
    roots = np.full(len(t), np.inf)
    tiny = np.abs(q2) <= 1e-300
    linear = tiny & (q1 < 0)
    roots[linear] = -q0 / q1[linear]
    quadratic = ~tiny
    disc = q1**2 - 4.0 * q2 * q0
    real = quadratic & (disc >= 0)
    sq = np.sqrt(np.where(real, disc, 0.0))
    for sign in (-1.0, 1.0):
        r = np.where(real, (-q1 + sign * sq) / np.where(quadratic, 2.0 * q2, 1.0), np.inf)
        roots = np.where(real & (r > 0) & (r < roots), r, roots)
    roots[~valid] = np.inf
    return float(roots.min()) if len(roots) else float("inf")
