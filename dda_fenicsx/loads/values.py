"""The loads of a model: their records, the checks of their values, the methods of Model.

A load value is constants, a UFL expression or a function of time returning either (see
:mod:`dda_fenicsx.loads`); :func:`load_value` checks one when it is defined, so that a wrong
value is refused with a message naming the load before any analysis starts.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import ufl
from dolfinx import fem
from ufl.algorithms.analysis import extract_arguments, extract_constants

from dda_fenicsx._checks import finite_number, finite_vector, is_real, is_ufl

if TYPE_CHECKING:
    from dolfinx import mesh as dmesh

__all__ = ["BodyForce", "LoadDefinitions", "LoadValue", "Pressure", "Traction", "load_value"]

Name = str | int
"""A body or boundary part given by name or by tag."""

LoadValue = Any
"""A load's value: constants, a UFL expression, or a function of time returning either."""

_FUNCTION_HELP = (
    "a load function f(t) takes the time t (the load factor in a static analysis) and "
    "returns {numbers} or a UFL expression of shape {shape}; it is called once with a "
    "symbolic t (a dolfinx.fem.Constant) when it returns UFL, so build the expression from t "
    "with UFL operations (ufl.sin(t), ufl.conditional(ufl.lt(t, 1.0), a, b)), not math "
    "functions or 'if'; for a load varying in space use ufl.SpatialCoordinate(model.mesh)"
)


@dataclass(frozen=True)
class Traction:
    """A traction (Pa, force per unit length in 2D) on a tagged boundary part.

    Attributes:
        boundary: Facet tag value.
        value: Traction vector (tx, ty), a UFL vector expression, or a function of time.
        scaled: True if multiplied by the analysis' load factor.
    """

    boundary: int
    value: tuple[float, float] | LoadValue
    scaled: bool


@dataclass(frozen=True)
class BodyForce:
    """A body force (N/m^3, force per unit area of the 2D bodies) on some or all bodies.

    Attributes:
        bodies: Cell tag values of the bodies it acts on; None for all bodies.
        value: Force vector (bx, by), a UFL vector expression, or a function of time.
        scaled: True if multiplied by the analysis' load factor.
    """

    bodies: tuple[int, ...] | None
    value: tuple[float, float] | LoadValue
    scaled: bool


@dataclass(frozen=True)
class Pressure:
    """A normal pressure p on a tagged boundary part: the traction -p n (n outward).

    Attributes:
        boundary: Facet tag value.
        value: The pressure (Pa, positive pushing into the body): a number, a UFL scalar
            expression, or a function of time.
        scaled: True if multiplied by the analysis' load factor.
    """

    boundary: int
    value: float | LoadValue
    scaled: bool


class _SymbolicTime(fem.Constant):
    """The time t given to a load function that returns UFL: it refuses to become a float."""

    def __float__(self) -> float:
        raise TypeError(
            "the time t of a load function that returns a UFL expression is symbolic: use "
            "UFL operations on it (ufl.sin(t), ufl.conditional(ufl.lt(t, 1.0), a, b))"
        )

    __complex__ = __float__  # type: ignore[assignment]


def _has_ufl(value: object) -> bool:
    """True for a sequence or numpy array (not UFL itself) holding a UFL expression."""
    if isinstance(value, np.ndarray) and value.dtype == object:
        value = value.ravel().tolist()
    return (
        isinstance(value, Sequence)
        and not isinstance(value, str | bytes)
        and any(is_ufl(component) for component in value)
    )


def _spelled(shape: tuple[int, ...]) -> str:
    return "a UFL vector expression of shape (2,)" if shape else "a UFL scalar expression"


def _numbers(shape: tuple[int, ...]) -> str:
    return "a vector of 2 numbers" if shape else "a number"


def _constant(kind: str, where: str, value: object, shape: tuple[int, ...]) -> tuple[float, ...]:
    """The components of a constant load (one for a pressure), checked finite."""
    if not shape:
        if not is_real(value):
            raise TypeError(
                f"{kind} {where} must be a number, {_spelled(shape)} or a function of time, "
                f"got {type(value).__name__} {value!r}"
            )
        try:
            return (finite_number(kind, value),)
        except ValueError as error:
            raise ValueError(f"{kind} {where}: {error}") from None
    components = "(bx, by)" if kind == "body force" else "(tx, ty)"
    try:
        return finite_vector(kind, value, components=components)  # type: ignore[arg-type,return-value]
    except ValueError as error:
        raise ValueError(f"{kind} {where}: {error}") from None


def _expression(
    kind: str, where: str, value: object, mesh: dmesh.Mesh, shape: tuple[int, ...]
) -> ufl.core.expr.Expr:
    """The UFL expression of a load, checked: its shape, its mesh, finite constants."""
    if not is_ufl(value):
        value = ufl.as_vector(list(np.asarray(value, dtype=object).ravel()))
    expression: ufl.core.expr.Expr = value  # type: ignore[assignment]
    if expression.ufl_shape != shape or expression.ufl_free_indices:
        raise ValueError(
            f"{kind} {where} must be {_spelled(shape)}, got a UFL expression of shape "
            f"{expression.ufl_shape}"
            + (" with free indices" if expression.ufl_free_indices else "")
        )
    if extract_arguments(expression):
        raise ValueError(
            f"{kind} {where} must not contain test or trial functions (it is a given load)"
        )
    domain = mesh.ufl_domain()
    if any(d != domain for d in ufl.domain.extract_domains(expression)):
        raise ValueError(
            f"{kind} {where} is defined on another mesh: build it on model.mesh (e.g. "
            "ufl.SpatialCoordinate(model.mesh), dolfinx.fem.Constant(model.mesh, ...))"
        )
    for constant in extract_constants(expression):
        if not np.all(np.isfinite(getattr(constant, "value", 0.0))):
            raise ValueError(f"{kind} {where} holds a Constant with NaN or inf: give finite values")
    return expression


def _resolve_function(
    kind: str,
    where: str,
    function: Callable,
    time: fem.Constant,
    mesh: dmesh.Mesh,
    shape: tuple[int, ...],
) -> ufl.core.expr.Expr | None:
    """Classify a load function: None if it returns numbers, else its UFL expression of t.

    Raises:
        TypeError: If it fails, or returns UFL only when given a float.
        ValueError: If it returns a non-finite value or a UFL expression of the wrong shape.
    """
    help_text = _FUNCTION_HELP.format(numbers=_numbers(shape), shape=shape)
    failure: Exception | None = None
    try:
        value = function(0.0)
    except Exception as error:  # noqa: BLE001 - the user's function: report its error
        failure = error
    else:
        if not (is_ufl(value) or _has_ufl(value)):
            _constant(kind, f"{where} at t = 0", value, shape)
            return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # UFL warns when asked for a float of t
            symbolic = function(time)
    except Exception as error:  # noqa: BLE001
        raise TypeError(f"{kind} {where}: the load function failed ({error!r}); {help_text}") from (
            failure or error
        )
    if not (is_ufl(symbolic) or _has_ufl(symbolic)):
        raise TypeError(
            f"{kind} {where}: the load function failed at t = 0 ({failure!r}); {help_text}"
        ) from failure
    return _expression(kind, where, symbolic, mesh, shape)


def load_value(
    kind: str, where: str, value: object, mesh: dmesh.Mesh, shape: tuple[int, ...]
) -> LoadValue:
    """Check a load's value and return it as stored: constants as floats, UFL, or a function.

    Args:
        kind: What the load is, for the messages: ``"traction"``, ``"body force"``, ...
        where: Where it acts, for the messages, e.g. ``"on 'top'"``.
        value: The value given.
        mesh: The model's mesh (UFL expressions must be defined on it).
        shape: ``(2,)`` for a vector load, ``()`` for a pressure.

    Returns:
        A tuple of finite floats (a float for a pressure), a UFL expression (a sequence
        with UFL components becomes ``ufl.as_vector``), or the function itself.

    Raises:
        TypeError: If the value is of the wrong kind (e.g. a single number for a vector
            load, or a function that fails).
        ValueError: If a constant is NaN or inf, or a UFL expression has the wrong shape.
    """
    if is_ufl(value) or _has_ufl(value):
        return _expression(kind, where, value, mesh, shape)
    if callable(value):
        _resolve_function(kind, where, value, _SymbolicTime(mesh, np.float64(0.0)), mesh, shape)
        return value
    components = _constant(kind, where, value, shape)
    return components if shape else components[0]


class LoadDefinitions:
    """The load methods of :class:`dda_fenicsx.Model` (gravity, tractions, body forces, pressures).

    Every load is a dead load: assembled on the model's reference configuration by
    :class:`dda_fenicsx.loads.ExternalLoads`, multiplied by the load factor if ``scaled``.
    The methods use the model's names (``boundary_tag``, ``body_tag``), mesh and load lists:
    declared here (annotations only, for the type checker), defined by the model.
    """

    mesh: dmesh.Mesh
    tractions: list[Traction]
    body_forces: list[BodyForce]
    pressures: list[Pressure]

    if TYPE_CHECKING:

        def body_tag(self, name: Name) -> int:
            """The cell tag of a body given by name or tag (:meth:`dda_fenicsx.Model.body_tag`)."""
            ...

        def body_name(self, tag: int) -> str:
            """The name of the body with cell tag ``tag``."""
            ...

        def boundary_tag(self, name: Name) -> int:
            """The facet tag of a boundary part given by name or tag."""
            ...

    def gravity(self, vector: Sequence[float] = (0.0, -9.81), *, scaled: bool = False) -> None:
        """Set the gravitational acceleration (m/s^2) acting on every body's density.

        Args:
            vector: (gx, gy), a vector of 2 numbers (not a single number).
            scaled: Multiply by the load factor (default: a dead load, always full).

        Raises:
            TypeError: If ``vector`` is not a vector of 2 numbers (e.g. a single number).
            ValueError: If a component is NaN or inf.
        """
        self.gravity_vector = finite_vector("gravity", vector, components="(gx, gy)")
        self.gravity_scaled = scaled

    def traction(self, boundary: Name, value: LoadValue, *, scaled: bool = True) -> None:
        """Apply a traction t (force per unit length) on a boundary part: l(v) = int t . v ds.

        A dead load on the reference configuration (:mod:`dda_fenicsx.loads`).

        Args:
            boundary: Boundary-part name or facet tag.
            value: (tx, ty) in Pa, a vector of 2 numbers; or a UFL vector expression of
                shape (2,), e.g. ``ufl.as_vector((0.0, -q * x[0]))`` with
                ``x = ufl.SpatialCoordinate(model.mesh)``, possibly holding
                ``dolfinx.fem.Constant`` s changed between increments; or a function of
                time ``f(t)`` returning either (see :mod:`dda_fenicsx.loads`).
            scaled: Multiply by the analysis' load factor (default True).

        Raises:
            TypeError: If ``value`` is a single number, or a function that fails.
            ValueError: If a component is NaN or inf, or a UFL expression is not of shape (2,).
        """
        tag = self.boundary_tag(boundary)
        checked = load_value("traction", f"on {boundary!r}", value, self.mesh, (2,))
        self.tractions.append(Traction(tag, checked, scaled))

    def body_force(
        self,
        value: LoadValue,
        *,
        bodies: Name | Sequence[Name] | None = None,
        scaled: bool = True,
    ) -> None:
        """Apply a body force b (force per unit area) on bodies: l(v) = int b . v dx.

        A dead load on the reference configuration; gravity is :meth:`gravity`.

        Args:
            value: (bx, by) in N/m^3, a UFL vector expression of shape (2,) or a function
                of time returning either, as for :meth:`traction`.
            bodies: The body name(s) or tag(s) it acts on; None (default) for all bodies.
            scaled: Multiply by the analysis' load factor (default True).

        Raises:
            TypeError: If ``value`` is a single number, or a function that fails.
            ValueError: If a body is unknown, a component is NaN or inf, or a UFL
                expression is not of shape (2,).
        """
        if bodies is None:
            tags, where = None, "on all bodies"
        else:
            names = [bodies] if isinstance(bodies, str | int | np.integer) else list(bodies)
            tags = tuple(sorted({self.body_tag(name) for name in names}))
            where = f"on {[self.body_name(tag) for tag in tags]}"
        checked = load_value("body force", where, value, self.mesh, (2,))
        self.body_forces.append(BodyForce(tags, checked, scaled))

    def pressure(self, boundary: Name, p: LoadValue, *, scaled: bool = True) -> None:
        """Apply a normal pressure p on a boundary part: the traction t = -p n.

        n is the outward unit normal (``ufl.FacetNormal``) of the reference configuration,
        so p > 0 pushes into the body; any tagged boundary, curved too (one form per call).

        Args:
            boundary: Boundary-part name or facet tag.
            p: The pressure in Pa: a number, a UFL scalar expression, or a function of time
                returning either (see :meth:`traction`).
            scaled: Multiply by the analysis' load factor (default True).

        Raises:
            TypeError: If ``p`` is not a number, UFL scalar or function.
            ValueError: If ``p`` is NaN or inf, or a UFL expression is not a scalar.
        """
        tag = self.boundary_tag(boundary)
        checked = load_value("pressure", f"on {boundary!r}", p, self.mesh, ())
        self.pressures.append(Pressure(tag, checked, scaled))
