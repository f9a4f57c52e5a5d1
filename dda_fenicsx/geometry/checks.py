"""Input checks of the layout builders, and the shared handling of renamed keywords."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Literal, ParamSpec, TypeVar

import numpy as np
import numpy.typing as npt

from dda_fenicsx._checks import positive_number

_Parameters = ParamSpec("_Parameters")
_Returned = TypeVar("_Returned")


def _check_mesh_order(mesh_order: int) -> Literal[1, 2]:
    """Return ``mesh_order`` if it is 1 or 2, else raise ValueError."""
    if mesh_order not in (1, 2) or isinstance(mesh_order, bool):
        raise ValueError(
            f"mesh_order must be 1 (P1 triangles) or 2 (P2 triangles), got {mesh_order!r}"
        )
    return 1 if int(mesh_order) == 1 else 2


def _renamed_keyword(
    old: str, new: str, note: str = ""
) -> Callable[[Callable[_Parameters, _Returned]], Callable[_Parameters, _Returned]]:
    """Let a function take the keyword ``old`` as ``new`` for one release, with a warning.

    Args:
        old: The keyword's former name.
        new: Its new name, a parameter of the decorated function.
        note: Appended to the warning, e.g. why the name changed.

    Returns:
        A decorator. The decorated function, called with ``old=value``, issues a
        :class:`DeprecationWarning` naming ``new`` and runs as if called with
        ``new=value``; called with both it raises TypeError.
    """

    def decorate(function: Callable[_Parameters, _Returned]) -> Callable[_Parameters, _Returned]:
        @functools.wraps(function)
        def wrapper(*args: _Parameters.args, **kwargs: _Parameters.kwargs) -> _Returned:
            if old in kwargs:
                if new in kwargs:
                    raise TypeError(
                        f"{function.__name__}() got both {old}= and {new}=; pass only {new}="
                    )
                warnings.warn(
                    f"{function.__name__}({old}=...) is deprecated and will be removed in the "
                    f"next release: use {function.__name__}({new}=...)" + note,
                    DeprecationWarning,
                    stacklevel=2,
                )
                kwargs[new] = kwargs.pop(old)
            return function(*args, **kwargs)

        return wrapper

    return decorate


_mesh_order_keyword = _renamed_keyword(
    "degree",
    "mesh_order",
    " (the order of the mesh's triangles; degree is the displacement's Lagrange degree, "
    "chosen in Layout.to_model(degree=...))",
)
"""Decorator of the builders: their former keyword ``degree`` is now ``mesh_order``."""


def _check_count(name: str, value: int, minimum: int = 1) -> int:
    """Return ``value`` if it is an integer >= ``minimum``, else raise ValueError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_name(name: object) -> str:
    """Return a body name, or raise ValueError for an empty or non-string name."""
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"body names must be non-empty strings, got {name!r}")
    return name


def _body_sizes(
    mesh_size: float | Sequence[float] | Mapping[str, float], names: list[str]
) -> list[float]:
    """Return one positive mesh size per body from a scalar, sequence or mapping."""
    if isinstance(mesh_size, Mapping):
        missing = [name for name in names if name not in mesh_size]
        if missing:
            raise ValueError(f"mesh_size has no entry for bodies {missing}")
        return [positive_number(f"mesh_size[{name!r}]", mesh_size[name]) for name in names]
    if isinstance(mesh_size, Sequence) and not isinstance(mesh_size, str):
        if len(mesh_size) != len(names):
            raise ValueError(
                f"mesh_size has {len(mesh_size)} entries for {len(names)} bodies; "
                "give one size, one per body, or a mapping name -> size"
            )
        return [positive_number(f"mesh_size[{i}]", size) for i, size in enumerate(mesh_size)]
    return [positive_number("mesh_size", mesh_size)] * len(names)


def _segments_cross(
    p: npt.NDArray[np.float64],
    q: npt.NDArray[np.float64],
    r: npt.NDArray[np.float64],
    s: npt.NDArray[np.float64],
) -> bool:
    """Return whether closed segments pq and rs intersect (touching counts)."""

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_segment(a, b, c):
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(
            a[1], b[1]
        )

    d1, d2 = orient(r, s, p), orient(r, s, q)
    d3, d4 = orient(p, q, r), orient(p, q, s)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and (
        (d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)
    ):
        return True
    return (
        (d1 == 0 and on_segment(r, s, p))
        or (d2 == 0 and on_segment(r, s, q))
        or (d3 == 0 and on_segment(p, q, r))
        or (d4 == 0 and on_segment(p, q, s))
    )


def _check_polygon(name: str, vertices: object) -> npt.NDArray[np.float64]:
    """Return the vertices of a simple counter-clockwise polygon as an (N, 2) array."""
    try:
        points = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"polygon {name!r}: vertices must be an N x 2 array of numbers") from error
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 3:
        raise ValueError(
            f"polygon {name!r}: vertices must be an N x 2 array with N >= 3, got shape "
            f"{points.shape}"
        )
    if not np.all(np.isfinite(points)):
        raise ValueError(f"polygon {name!r}: vertices must be finite")
    n = points.shape[0]
    nxt = np.roll(points, -1, axis=0)
    edge_lengths = np.hypot(*(nxt - points).T)
    scale = float(np.max(np.ptp(points, axis=0)))
    if np.any(edge_lengths <= 1e-12 * max(scale, 1.0)):
        k = int(np.argmin(edge_lengths))
        raise ValueError(
            f"polygon {name!r}: vertices {k} and {(k + 1) % n} coincide (zero-length edge); "
            "do not repeat the first vertex at the end"
        )
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbouring edges share a vertex
            if _segments_cross(points[i], nxt[i], points[j], nxt[j]):
                raise ValueError(
                    f"polygon {name!r} is self-intersecting: edge {i} crosses edge {j}"
                )
    for i in range(n):  # neighbouring edges folding back onto each other
        a, b, c = points[i - 1], points[i], nxt[i]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if abs(cross) <= 1e-12 * scale * scale and np.dot(b - a, c - b) < 0.0:
            raise ValueError(
                f"polygon {name!r} is self-intersecting: edges fold back at vertex {i}"
            )
    area = 0.5 * float(np.sum(points[:, 0] * nxt[:, 1] - nxt[:, 0] * points[:, 1]))
    if area <= 0.0:
        raise ValueError(
            f"polygon {name!r}: vertices must be counter-clockwise (signed area {area:.6g} <= 0); "
            "reverse their order"
        )
    return points
