"""Input checks shared by materials, models and geometry: clear errors naming the input."""

from __future__ import annotations

import math
from collections.abc import Sequence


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


def finite_vector(
    name: str, value: Sequence[float | None], allow_none: bool = False
) -> tuple[float | None, ...]:
    """Return a 2-vector of finite floats (None allowed where ``allow_none``).

    Raises:
        ValueError: If the vector does not have 2 components, or one is NaN or inf.
    """
    values = tuple(value)
    if len(values) != 2:
        raise ValueError(f"{name} must have 2 components (x, y), got {value!r}")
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
