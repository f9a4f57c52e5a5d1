"""The nodal external forces of a model's loads, assembled on the reference configuration."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import ufl
from dolfinx import fem
from ufl.algorithms.analysis import extract_coefficients, extract_constants

from dda_fenicsx._checks import is_ufl
from dda_fenicsx.elements import gravity_form, grouped_measures
from dda_fenicsx.loads.values import (
    _constant,
    _expression,
    _has_ufl,
    _resolve_function,
    _SymbolicTime,
)

if TYPE_CHECKING:
    from dda_fenicsx.model import Model

__all__ = ["ExternalLoads"]


@dataclass(eq=False)
class _LinearLoad:
    """A load linear in constant components: F = sum_i c_i basis_i, c constant or c(t)."""

    kind: str
    where: str
    scaled: bool
    shape: tuple[int, ...]
    basis: list[npt.NDArray[np.float64]]
    function: Callable | None = None

    def at(self, time: float, components: Sequence[float] | None = None) -> npt.NDArray[np.float64]:
        """sum_i c_i basis_i, with c = ``components`` or the function's value at ``time``."""
        if components is None:
            assert self.function is not None
            value = self.function(time)
            components = _constant(self.kind, f"{self.where} at t = {time:.6g}", value, self.shape)
        total = np.zeros_like(self.basis[0])  # the sum from 0.0 (basis: 1 or 2 vectors)
        for c, b in zip(components, self.basis, strict=True):
            total = total + c * b
        return total


@dataclass(eq=False)
class _FormLoad:
    """A load compiled from a UFL expression, re-assembled at every evaluation."""

    label: str
    scaled: bool
    form: fem.Form


class ExternalLoads:
    """The nodal external forces of a model's loads: F = F_dead + load_factor F_scaled.

    The forms are compiled and the constant loads assembled once, at construction, on the
    reference configuration (dead loads). Constant loads
    (gravity, ``(tx, ty)`` tractions, ...) are assembled for unit components; a UFL load
    without coefficients once; a UFL load with ``fem.Constant``/``Function`` coefficients
    and loads given as functions of time at every evaluation. Without those, an
    evaluation only adds two cached vectors. Loads added to the model after construction
    are not seen; gravity is read from the model at every evaluation.

    Args:
        model: The model whose gravity, tractions, body forces and pressures are applied.
        V: The displacement space (``model.function_space``).
    """

    def __init__(self, model: Model, V: fem.FunctionSpace) -> None:
        self.model = model
        self.V = V
        mesh = model.mesh
        self.time = _SymbolicTime(mesh, np.float64(0.0))
        """The symbolic time of the load functions that return UFL (set per evaluation)."""
        index_map = V.dofmap.index_map
        self.size = (index_map.size_local + index_map.num_ghosts) * V.dofmap.index_map_bs
        v = ufl.TestFunction(V)
        direction = fem.Constant(mesh, np.zeros(2))
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=model.facet_tags)
        normal = ufl.FacetNormal(mesh)
        self._linear: list[_LinearLoad] = []
        self._varying: list[_FormLoad] = []
        self._constant: list[tuple[bool, npt.NDArray[np.float64]]] = []  # (scaled, F)
        self._gravity: tuple[npt.NDArray[np.float64], ...] | None = None
        self._cache: tuple[object, tuple[npt.NDArray, npt.NDArray]] | None = None
        with model.configuration(model.reference_coordinates):
            gravity = self._gravity_load(v, direction)
            if gravity is not None:
                self._gravity = tuple(self._unit_vectors(gravity, direction))
            for traction in model.tractions:
                where = f"on {self._boundary_name(traction.boundary)!r}"
                measure = ds(traction.boundary)
                self._add("traction", where, traction, lambda g, m=measure: ufl.inner(g, v) * m)
            for force in model.body_forces:
                if force.bodies is None:
                    where, measure = "on all bodies", model.measure()
                else:
                    names = [model.body_name(tag) for tag in force.bodies]
                    where, measure = f"on {names}", model.measure()(force.bodies)
                self._add("body force", where, force, lambda b, m=measure: ufl.inner(b, v) * m)
            for pressure in model.pressures:
                where = f"on {self._boundary_name(pressure.boundary)!r}"
                measure = ds(pressure.boundary)
                self._add(
                    "pressure", where, pressure, lambda p, m=measure: -p * ufl.inner(normal, v) * m
                )

    # -- construction -------------------------------------------------------
    def _boundary_name(self, tag: int) -> str | int:
        names = [n for n, t in (self.model.boundary_names or {}).items() if t == tag]
        return names[0] if names else tag

    def _gravity_load(self, v: ufl.Argument, direction: fem.Constant) -> ufl.Form | None:
        """The gravity load int rho g . v dx over the bodies with a density, one per material."""
        groups: dict[int, tuple[Any, list[npt.NDArray[np.integer]]]] = {}
        for body in self.model.bodies.values():
            if body.material is not None and body.material.density > 0.0:
                groups.setdefault(id(body.material), (body.material, []))[1].append(body.cells)
        measures = grouped_measures(
            self.model.mesh, [np.concatenate(cells) for _, cells in groups.values()]
        )
        form = 0
        for (material, _), measure in zip(groups.values(), measures, strict=True):
            form += gravity_form(v, material, direction, measure)
        return form if isinstance(form, ufl.Form) and not form.empty() else None

    def _unit_vectors(self, form: ufl.Form, direction: fem.Constant) -> list[npt.NDArray]:
        compiled = fem.form(form)
        vectors = []
        for component in (0, 1):
            direction.value[:] = np.eye(2)[component]
            vectors.append(fem.assemble_vector(compiled).array.copy())
        return vectors

    def _add(self, kind: str, where: str, load: Any, integral: Callable) -> None:
        """Compile one load: unit components if linear in constants, else a UFL form.

        Args:
            kind: ``"traction"``, ``"body force"`` or ``"pressure"`` (a scalar load).
            where: Where it acts, for the messages.
            load: Its record (:class:`Traction`, :class:`BodyForce`, :class:`Pressure`).
            integral: The linear form of a value, l(value; v).
        """
        shape = () if kind == "pressure" else (2,)
        label = f"{kind} {where}"
        value = load.value
        expression = None
        if is_ufl(value) or _has_ufl(value):
            expression = _expression(kind, where, value, self.model.mesh, shape)
        elif callable(value):
            expression = _resolve_function(kind, where, value, self.time, self.model.mesh, shape)
        if expression is None:  # constants, or a function returning numbers
            if shape:
                unit = fem.Constant(self.model.mesh, np.zeros(2))
                basis = self._unit_vectors(integral(unit), unit)
            else:
                basis = [fem.assemble_vector(fem.form(integral(1.0))).array.copy()]
            if callable(value):
                self._linear.append(_LinearLoad(kind, where, load.scaled, shape, basis, value))
            else:
                components = value if shape else (value,)
                vector = _LinearLoad(kind, where, load.scaled, shape, basis).at(0.0, components)
                self._constant.append((load.scaled, vector))
            return
        linear_form = integral(expression)
        form = fem.form(linear_form)
        if extract_constants(linear_form) or extract_coefficients(linear_form):
            self._varying.append(_FormLoad(label, load.scaled, form))
            return
        vector = fem.assemble_vector(form).array.copy()
        if not np.all(np.isfinite(vector)):
            raise ValueError(f"the {label} is NaN or inf somewhere: check its expression")
        self._constant.append((load.scaled, vector))

    # -- evaluation ---------------------------------------------------------
    @property
    def time_dependent(self) -> bool:
        """True if a load is a function of time or holds coefficients (re-assembled)."""
        return bool(self._linear or self._varying)

    def _constant_parts(self) -> tuple[npt.NDArray, npt.NDArray]:
        """The cached (dead, scaled) parts of gravity and the constant loads (do not modify).

        Summed in the order gravity, tractions, body forces, pressures; rebuilt when the
        model's gravity changes.
        """
        model = self.model
        key = (tuple(model.gravity_vector), bool(model.gravity_scaled))
        if self._cache is None or self._cache[0] != key:
            dead, scaled = np.zeros(self.size), np.zeros(self.size)
            if self._gravity is not None:
                g = model.gravity_vector
                part = scaled if model.gravity_scaled else dead
                part += g[0] * self._gravity[0] + g[1] * self._gravity[1]
            for is_scaled, vector in self._constant:
                (scaled if is_scaled else dead)[:] += vector
            self._cache = (key, (dead, scaled))
        return self._cache[1]

    def _parts(self, time: float) -> tuple[npt.NDArray, npt.NDArray]:
        dead, scaled = self._constant_parts()
        if not self.time_dependent:
            return dead, scaled
        dead, scaled = dead.copy(), scaled.copy()
        for load in self._linear:
            (scaled if load.scaled else dead)[:] += load.at(time)
        if self._varying:
            self.time.value = np.asarray(time)  # the setter takes an array (np.asarray)
            with self.model.configuration(self.model.reference_coordinates):
                for varying in self._varying:
                    vector = fem.assemble_vector(varying.form).array
                    if not np.all(np.isfinite(vector)):
                        raise ValueError(
                            f"the {varying.label} is NaN or inf at t = {time:.6g}: check its "
                            "expression, its Constants and its function of time"
                        )
                    (scaled if varying.scaled else dead)[:] += vector
        return dead, scaled

    def parts(self, time: float = 0.0) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The nodal external forces at ``time``: (the dead part, the scaled part at factor 1).

        Args:
            time: The time at which load functions are evaluated (a static analysis passes
                its load factor).

        Returns:
            New arrays (F_dead, F_scaled) on the nodal dofs of ``V``.
        """
        dead, scaled = self._parts(float(time))
        return dead.copy(), scaled.copy()

    def vector(self, load_factor: float, time: float) -> npt.NDArray[np.float64]:
        """The nodal external force F = F_dead(t) + load_factor F_scaled(t).

        Args:
            load_factor: The analysis' load factor (multiplies the loads with ``scaled=True``).
            time: The time of a dynamic analysis; a static analysis passes time = load
                factor, so a load function f(t) is then a function of the load factor (give
                such loads ``scaled=False`` unless the product load_factor f(load_factor) is
                meant).

        Returns:
            A new array on the nodal dofs of ``V`` (reduce it by T for generalized dofs).

        Raises:
            ValueError: If a load is NaN or inf at ``time`` (it is named).
        """
        dead, scaled = self._parts(float(time))
        return dead + float(load_factor) * scaled
