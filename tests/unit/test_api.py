"""The public API: what ``import dda_fenicsx`` offers, its errors and its value objects."""

import dataclasses
import importlib
import inspect
import pkgutil

import numpy as np

import dda_fenicsx as dda

PUBLIC = {
    "StaticAnalysis",
    "DynamicAnalysis",
    "RayleighDamping",
    "AnalysisState",
    "LimitReached",
    "Model",
    "Elastic",
    "MohrCoulomb",
    "Joint",
    "Layout",
    "IncrementResult",
    "ContactResults",
    "PairState",
    "plot_result",
    "search_pairs",
    "contact_force_elements",
    "lemke",
    "LCPResult",
    "LCPStatus",
    "read_siconos",
    "DDAError",
    "AnalysisError",
    "LCPFailure",
    "LCPError",
    "RedundantContactError",
}


def _modules():
    """Every module of the package (imported)."""
    yield dda
    for info in pkgutil.walk_packages(dda.__path__, prefix="dda_fenicsx."):
        yield importlib.import_module(info.name)


def test_the_top_level_exports_the_documented_api():
    names = set(dda.__all__)
    modules = {name for name in names if inspect.ismodule(getattr(dda, name))}
    assert names - modules == PUBLIC
    for name in names:
        assert not name.startswith("_")
        value = getattr(dda, name)
        assert inspect.getdoc(value), f"dda.{name} has no docstring"


def test_every_module_lists_only_names_it_has():
    for module in _modules():
        for name in getattr(module, "__all__", []):
            assert hasattr(module, name), f"{module.__name__}.__all__ names missing {name!r}"


def test_every_failure_of_the_method_is_a_dda_error():
    """Exceptions defined in the package derive from DDAError, or are input errors."""
    for module in _modules():
        for _, value in inspect.getmembers(module, inspect.isclass):
            if value.__module__ != module.__name__ or not issubclass(value, BaseException):
                continue
            if value.__name__.startswith("_"):
                continue
            assert issubclass(value, dda.DDAError | ValueError | TypeError), value
    assert issubclass(dda.DDAError, RuntimeError)
    for error in (dda.AnalysisError, dda.LCPFailure, dda.LCPError, dda.RedundantContactError):
        assert issubclass(error, dda.DDAError)


def test_value_objects_holding_arrays_compare_by_identity():
    """Dataclasses with array fields use eq=False: == never raises on arrays."""
    for module in _modules():
        for _, value in inspect.getmembers(module, dataclasses.is_dataclass):
            if not isinstance(value, type) or value.__module__ != module.__name__:
                continue
            annotations = " ".join(str(field.type) for field in dataclasses.fields(value))
            if "ndarray" in annotations or "NDArray" in annotations:
                assert value.__eq__ is object.__eq__, f"{value.__qualname__} compares arrays"


def test_bodies_and_models_compare_without_error(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0), mesh_size=0.25)
    block, base = model.bodies["block"], model.bodies["base"]
    assert block == block and block != base
    assert model == model
    state = dda.StaticAnalysis(model, verbose=False).state
    copy = state.copy()
    assert copy != state and np.array_equal(copy.displacement, state.displacement)
