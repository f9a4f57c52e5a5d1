"""Input checks shared by materials, models and geometry: clear errors naming the input."""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt


def finite_number(name: str, value: object) -> float:
    """Return ``value`` as a float; raise ValueError naming ``name`` unless finite."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a number, got {value!r}") from error
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r} (NaN or inf)")
    return number


def positive_number(name: str, value: object) -> float:
    """Return ``value`` as a float; raise ValueError naming ``name`` unless finite and > 0."""
    try:
        number = finite_number(name, value)
    except ValueError as error:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}") from error
    if number <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return number


def is_ufl(value: object) -> bool:
    """True for a UFL expression (a form argument, a coefficient, a dolfinx Constant, ...)."""
    try:
        from ufl.core.expr import Expr
    except ImportError:  # pragma: no cover - ufl comes with dolfinx
        return False
    return isinstance(value, Expr)


def has_ufl_component(value: object) -> bool:
    """True for a sequence (not a UFL expression itself) with a UFL expression in it."""
    return (
        isinstance(value, Sequence)
        and not isinstance(value, str | bytes)
        and any(is_ufl(component) for component in value)
    )


def describe(value: object) -> str:
    """A short description of ``value`` for a message (UFL reprs are very long)."""
    if is_ufl(value):
        return f"the UFL {type(value).__name__} {value}"
    if has_ufl_component(value) and isinstance(value, Iterable):
        return "(" + ", ".join(str(v) for v in value) + ") with UFL expressions"
    return f"{type(value).__name__} {value!r}"


def finite_vector(
    name: str,
    value: Sequence[float | None],
    allow_none: bool = False,
    components: str = "(x, y)",
) -> tuple[float | None, ...]:
    """Return a 2-vector of finite floats (None allowed where ``allow_none``).

    Args:
        name: What the vector is, for the messages (e.g. ``"gravity"``).
        value: The vector: a sequence (or numpy array) of 2 numbers.
        allow_none: Accept None for a component (a free component).
        components: Its components as the messages spell them, e.g. ``"(gx, gy)"``.

    Raises:
        TypeError: If ``value`` is a single number, a UFL expression, a function or
            anything else that is not a sequence of 2 numbers.
        ValueError: If the vector does not have 2 components, or one is NaN or inf.
    """
    if is_real(value):
        raise TypeError(
            f"{name} must be a vector {components} of 2 numbers, got the single number "
            f"{value!r}: give both components, e.g. (0.0, {float(value)!r}) along y"  # type: ignore[arg-type]
        )
    if is_ufl(value):
        raise TypeError(
            f"{name} must be a constant vector {components} of 2 numbers, got {describe(value)}"
        )
    try:
        if isinstance(value, str | bytes):
            raise TypeError
        values = tuple(value)
    except TypeError:
        raise TypeError(
            f"{name} must be a vector {components} of 2 numbers, got {value!r}"
        ) from None
    if has_ufl_component(values):
        raise TypeError(
            f"{name} must be a constant vector {components} of 2 numbers, got {describe(values)}"
        )
    if len(values) != 2:
        raise ValueError(f"{name} must have 2 components {components}, got {value!r}")
    checked: list[float | None] = []
    for component in values:
        if component is None and allow_none:
            checked.append(None)
            continue
        try:
            checked.append(finite_number(name, component))
        except ValueError as error:
            raise ValueError(
                f"{name} = {value!r} contains NaN or inf or a non-number; give finite values"
            ) from error
    return tuple(checked)


def is_real(value: object) -> bool:
    """True for a real number: int, float or a numpy integer / floating scalar (not bool)."""
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real)


def positive_real(
    name: str, value: object, *, allow_none: bool = False, hint: str = ""
) -> float | None:
    """Return ``value`` as a float; raise ValueError unless it is a finite real number > 0.

    Any real number is accepted: int, float, ``np.float32``, ``np.int64``, ... (not bool
    or str).

    Args:
        name: The argument's name, for the message.
        value: The value given.
        allow_none: Return None for None (the argument's default applies).
        hint: What the number is, appended to the message (e.g. ``"the time step (s)"``).

    Raises:
        ValueError: If ``value`` is not a real number, or is NaN, inf or <= 0.
    """
    if value is None and allow_none:
        return None
    what = f"{name} must be a finite number > 0" + (f" ({hint})" if hint else "")
    if allow_none:
        what += " or None"
    if not is_real(value):
        raise ValueError(f"{what}, got {value!r} of type {type(value).__name__}")
    number = float(value)  # type: ignore[arg-type]
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{what}, got {value!r}")
    return number


def count(name: str, value: object, minimum: int, *, hint: str = "") -> int:
    """Return ``value`` as an int; raise ValueError unless it is an integer >= ``minimum``.

    Python and numpy integers are accepted (not bool, and not floats such as 2.7 or 3.0).

    Raises:
        ValueError: If ``value`` is not an integer, or is below ``minimum``.
    """
    what = f"{name} must be an integer >= {minimum}" + (f" ({hint})" if hint else "")
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{what}, got {value!r} of type {type(value).__name__}")
    if int(value) < minimum:
        raise ValueError(f"{what}, got {value!r}")
    return int(value)


def warn_if_radians(owner: str, name: str, value: float, stacklevel: int = 4) -> None:
    """Warn if an angle in degrees lies in (0, 1.6): almost always radians given by mistake.

    Args:
        owner: Who has the angle, for the message (e.g. ``"Joint"``).
        name: The angle's name (e.g. ``"friction_angle"``).
        value: The angle, in degrees.
        stacklevel: Passed to :func:`warnings.warn`; the default points at the caller of
            a dataclass ``__init__`` that calls this from ``__post_init__``.
    """
    if 0.0 < value < 1.6:
        warnings.warn(
            f"{owner} {name} = {value:g}: an angle in (0, 1.6) degrees is almost always one "
            f"in radians given by mistake; angles are in degrees: did you mean "
            f"{math.degrees(value):.1f}? ({name}=math.degrees({value:g}))",
            UserWarning,
            stacklevel=stacklevel,
        )


def tangled_cells(
    x: npt.NDArray[np.float64], cells: npt.NDArray[np.integer]
) -> npt.NDArray[np.bool_]:
    """Flag the triangles of a mesh that are inverted, folded or of zero area.

    A triangle is flagged if its area vanishes (relative to its longest edge squared), or
    if it lies on the same side of an edge as the triangle across that edge: the two
    overlap, as after a node is moved across the opposite edge of one of its cells. The
    test does not depend on the vertex order of the cells (DOLFINx keeps the order of the
    mesh generator, and its built-in meshes mix both orientations); a whole body
    mirrored, with every cell inverted, is not tangled. Vectorized over cells and edges.

    Args:
        x: Node coordinates, shape (num_nodes, >= 2).
        cells: Node indices of the cells, shape (num_cells, >= 3); the first 3 columns
            are the vertices (as in a DOLFINx geometry dofmap).

    Returns:
        A boolean mask over the cells.
    """
    vertices = np.asarray(cells)[:, :3].astype(np.int64)
    xy = np.asarray(x)[:, :2]
    num_cells = len(vertices)
    if num_cells == 0:
        return np.zeros(0, dtype=bool)
    # local edge i is opposite vertex i (DOLFINx's reference triangle)
    ends = np.array([[1, 2], [2, 0], [0, 1]])
    start = vertices[:, ends[:, 0]]
    stop = vertices[:, ends[:, 1]]
    edge = xy[stop] - xy[start]
    longest = (edge**2).sum(axis=2).max(axis=1)
    a, b, c = (xy[vertices[:, k]] for k in range(3))
    twice_area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (
        c[:, 0] - a[:, 0]
    )
    tangled = np.abs(twice_area) <= 1e-10 * longest
    # edges shared by two cells: the opposite vertices must lie on opposite sides
    low = np.minimum(start, stop).ravel()
    high = np.maximum(start, stop).ravel()
    key = low * (int(vertices.max()) + 1) + high
    order = np.argsort(key, kind="stable")
    shared = key[order[1:]] == key[order[:-1]]
    first, second = order[:-1][shared], order[1:][shared]
    if len(first):
        p, q = low[first], high[first]
        base = xy[p]
        direction = xy[q] - base

        def side(node: npt.NDArray[np.integer]) -> npt.NDArray[np.float64]:
            offset = xy[node] - base
            return np.sign(direction[:, 0] * offset[:, 1] - direction[:, 1] * offset[:, 0])

        opposite = vertices.ravel()  # flat index 3 * cell + i: the vertex opposite edge i
        folded = side(opposite[first]) * side(opposite[second]) > 0
        tangled[first[folded] // 3] = True
        tangled[second[folded] // 3] = True
    return tangled
