"""Checkpoint and restart: an analysis' committed state on disk, read back exactly.

A checkpoint is a directory::

    path/
        current              the name of the entry that holds the checkpoint
        <entry>/fields.bp    adios4dolfinx: the mesh (reference configuration, input order)
                             and the functions displacement, stress and (dynamics) velocity
        <entry>/state.npz    every AnalysisState field, the pair-keyed dictionaries
                             flattened to arrays of keys and values, and the metadata

A restart takes ``state.npz``, bit for bit. The functions of ``fields.bp`` are read back
through adios4dolfinx onto the analysis' function spaces and must equal its dof arrays (the
check that the mesh numbers cells and dofs as the one that wrote it); they also let DOLFINx
tools read the checkpoint. ADIOS2 attributes (``adios4dolfinx.write_attributes``) cannot
hold the state: they refuse boolean arrays and return an empty array as one garbage value.

Writing is atomic: a new entry is written beside the current one, renamed into place, then
``current`` is replaced (``os.replace``) and older entries removed; a kill at any moment
leaves the previous checkpoint readable.

ADIOS2: the PyPI wheel ``adios2`` is built without MPI, which adios4dolfinx refuses; in a
serial run it is used through a shim that drops the communicator. DOLFINx's wheel carries
its own ADIOS2 libraries (for ``dolfinx.io.VTXWriter``) with the same shared-library names:
DOLFINx must be imported before ``adios2`` (the wheel's libraries loaded first make
``import dolfinx`` fail: undefined symbol), as importing ``dda_fenicsx`` does.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import sys
import types
import uuid
import warnings
from collections.abc import Iterator
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mpi4py import MPI

import numpy as np
import numpy.typing as npt
from dolfinx import fem  # DOLFINx before adios2: see the module docstring

from dda_fenicsx._compat import geometry_dofmap
from dda_fenicsx.contact.pair_table import PairTable
from dda_fenicsx.plasticity import PlasticState

from .state import AnalysisState

if TYPE_CHECKING:
    from .pipeline import IncrementalAnalysis

__all__ = ["FORMAT_VERSION", "read_checkpoint", "read_metadata", "write_checkpoint"]

FORMAT_VERSION = 1
"""The version of the checkpoint layout written by :func:`write_checkpoint`."""

_FORMAT = "dda-fenicsx checkpoint"
_POINTER = "current"
_FIELDS = "fields.bp"
_STATE = "state.npz"
_METADATA = "__metadata__"
_OPTIONS: tuple[str, ...] = (
    "dt",
    "scheme",
    "alpha",
    "beta",
    "search_distance",
    "penetration_tolerance",
)
_OPTIONS += ("max_halvings", "tolerance", "max_iterations", "update_geometry", "condensation")
_OPTIONS += ("plastic_lcp",)
_ADDED_FIELDS = ("previous_pivots",)
"""State fields added after checkpoints of this format were first written: one missing
from a checkpoint reads as None (its default); any other missing field is an error."""


def write_checkpoint(path: str | os.PathLike, analysis: IncrementalAnalysis) -> Path:
    """Write the committed state of an analysis as a checkpoint (atomically).

    Args:
        path: The checkpoint directory (created if needed; a checkpoint already there is
            replaced, and stays readable until the new one is complete).
        analysis: A :class:`~dda_fenicsx.StaticAnalysis` or
            :class:`~dda_fenicsx.DynamicAnalysis`, between increments.

    Returns:
        The checkpoint directory. Raises ValueError if ``path`` is a file.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"checkpoint path {path} exists and is not a directory: give a new path")
    path.mkdir(parents=True, exist_ok=True)
    state = analysis.state
    entry = f"increment-{state.increment:06d}-{uuid.uuid4().hex[:8]}"
    staging = path / f"{entry}.partial"
    staging.mkdir()
    try:
        _write_fields(staging / _FIELDS, analysis)
        arrays, layout = _encode(state)
        metadata = {"format": _FORMAT, "version": FORMAT_VERSION, **_fingerprint(analysis)}
        metadata["options"] = {n: getattr(analysis, n) for n in _OPTIONS if hasattr(analysis, n)}
        arrays[_METADATA] = np.array(json.dumps({**metadata, "layout": layout}))
        with open(staging / _STATE, "wb") as stream:
            np.savez(stream, allow_pickle=True, **arrays)  # numpy's default, named
        _sync_tree(staging)
    except BaseException:  # an error or an interrupt: the current checkpoint stays
        shutil.rmtree(staging, ignore_errors=True)
        raise
    os.replace(staging, path / entry)
    pointer = path / f"{_POINTER}.{entry}.tmp"
    pointer.write_text(entry + "\n")
    _sync_tree(pointer)
    os.replace(pointer, path / _POINTER)
    for stale in path.iterdir():  # earlier entries, and what killed writers left
        if stale.name != entry and stale.name.startswith(("increment-", f"{_POINTER}.")):
            shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    return path


def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """Return a checkpoint's metadata: analysis kind, model fingerprint, options (dt, ...)."""
    return _load(Path(path))[2]


def read_checkpoint(path: str | os.PathLike, analysis: IncrementalAnalysis) -> AnalysisState:
    """Read a checkpoint back into a full :class:`~dda_fenicsx.AnalysisState`.

    The state is exactly the one written (arrays bit for bit); assign it to an analysis of
    the same model and kind (``run.state = state``) to continue from it.

    Args:
        path: The checkpoint directory (see :func:`write_checkpoint`).
        analysis: An analysis of the model and kind that wrote the checkpoint.

    Raises:
        ValueError: If ``path`` holds no checkpoint, or one of another model or analysis
            kind (the message names the mismatch).
    """
    path = Path(path)
    entry, arrays, metadata = _load(path)
    expected = {"format": _FORMAT, "version": FORMAT_VERSION, **_fingerprint(analysis)}
    mismatches = [
        f"{name} {metadata.get(name)!r} (this analysis: {value!r})"
        for name, value in expected.items()
        if metadata.get(name) != value
    ]
    if mismatches:
        raise ValueError(
            f"checkpoint {path} was written by an analysis of another model or kind, or in "
            "another format: "
            + "; ".join(mismatches)
            + ". Read it with an analysis of the same kind of the model that wrote it"
        )
    state = _decode(arrays, metadata["layout"])
    _check_fields(entry / _FIELDS, analysis, state)
    return state


# -- the parts of a checkpoint ----------------------------------------------------------
def _load(path: Path) -> tuple[Path, dict[str, npt.NDArray], dict[str, Any]]:
    """The entry that ``path/current`` names, its state arrays and its metadata."""
    try:
        entry = path / (path / _POINTER).read_text().strip()
        with np.load(entry / _STATE, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (FileNotFoundError, NotADirectoryError):
        raise ValueError(f"{path} holds no checkpoint (see write_checkpoint)") from None
    return entry, arrays, json.loads(str(arrays.pop(_METADATA)))


def _fingerprint(analysis: IncrementalAnalysis) -> dict[str, Any]:
    """What must agree between the analysis that wrote a checkpoint and the one reading it."""
    from .dynamic import DynamicAnalysis

    model, state = analysis.model, analysis.state
    cells = np.ascontiguousarray(geometry_dofmap(model.mesh), dtype=np.int64)
    digest = hashlib.sha256(np.ascontiguousarray(analysis.reference_coordinates).tobytes())
    digest.update(cells.tobytes())
    return {
        "analysis": "dynamic" if isinstance(analysis, DynamicAnalysis) else "static",
        "nodes": int(analysis.reference_coordinates.shape[0]),
        "cells": int(cells.shape[0]),
        "generalized_dofs": int(len(state.generalized_displacement)),
        "nodal_dofs": int(len(state.displacement)),
        "stress_dofs": int(len(state.stress)),
        "bodies": [[body.name, body.kind] for body in model.bodies.values()],
        "plastic_cells": None if state.plastic is None else int(len(state.plastic.yielded)),
        "mesh_hash": digest.hexdigest(),
    }


def _functions(analysis: IncrementalAnalysis, state: AnalysisState) -> list[fem.Function]:
    """The state's finite element functions (velocity: nodal T v, for post-processing)."""
    values = [(analysis.V, "displacement", state.displacement)]
    values.append((analysis.stress_space, "stress", state.stress))
    if np.any(state.velocity):
        values.append((analysis.V, "velocity", analysis.generalized.expand(state.velocity)))
    functions = [fem.Function(space, name=name) for space, name, _ in values]
    for function, (_, _, array) in zip(functions, values, strict=True):
        function.x.array[:] = array
    return functions


def _write_fields(filename: Path, analysis: IncrementalAnalysis) -> None:
    """Write the mesh in its reference configuration and the functions (input order)."""
    adios4dolfinx = _adios4dolfinx(analysis.model.mesh.comm)
    mesh = analysis.model.mesh
    x = mesh.geometry.x
    configuration = x.copy()
    x[:] = analysis.reference_coordinates
    try:
        with _quiet():
            adios4dolfinx.write_mesh_input_order(filename, mesh)
            for function in _functions(analysis, analysis.state):
                adios4dolfinx.write_function_on_input_mesh(filename, function)
    finally:
        x[:] = configuration


def _check_fields(filename: Path, analysis: IncrementalAnalysis, state: AnalysisState) -> None:
    """Read the functions onto the analysis' spaces; they must equal the state's dof arrays."""
    adios4dolfinx = _adios4dolfinx(analysis.model.mesh.comm)
    for written in _functions(analysis, state)[:2]:
        read = fem.Function(written.function_space, name=written.name)
        with _quiet():
            adios4dolfinx.read_function(filename, read)
        if not np.array_equal(read.x.array, written.x.array):
            raise ValueError(
                f"the {written.name} of checkpoint {filename.parent.parent} read onto this "
                "model's mesh differs from its dof array: the mesh numbers its cells or dofs "
                "otherwise than the one that wrote it"
            )


def _sync_tree(root: Path) -> None:
    """Flush the file ``root``, or every file under it, to disk (before renaming it)."""
    files = [root] if root.is_file() else [Path(d) / n for d, _, ns in os.walk(root) for n in ns]
    for name in files:
        with open(name, "rb") as stream:
            os.fsync(stream.fileno())


# -- AnalysisState <-> arrays -------------------------------------------------------------
def _encode(state: AnalysisState) -> tuple[dict[str, npt.NDArray], dict[str, str]]:
    """Flatten every state field to named arrays, with the layout that rebuilds it.

    A pair table becomes ``name.keys`` ((n, 2) pair keys (point dof, segment body)) and
    ``name.values`` (one row per key). A dictionary becomes ``name.keys`` ((n,) plane ids or
    names) and ``name.values`` (arrays concatenated, cut at ``name.offsets``).
    """
    arrays: dict[str, npt.NDArray] = {}
    layout: dict[str, str] = {}
    for item in fields(state):
        name, value = item.name, getattr(state, item.name)
        if value is None:
            layout[name] = "none"
        elif isinstance(value, np.ndarray):
            layout[name], arrays[name] = "array", value
        elif isinstance(value, bool | int | float | np.number | np.bool_):
            layout[name], arrays[name] = "scalar", np.array(value)
        elif isinstance(value, PlasticState):
            layout[name] = "plastic"
            for part, array in vars(value).items():
                arrays[f"{name}.{part}"] = np.asarray(array)
        elif isinstance(value, PairTable):
            layout[name] = "pair table"
            arrays[f"{name}.keys"], arrays[f"{name}.values"] = value.keys_array, value.values_array
        elif isinstance(value, dict):
            keys, values = list(value), list(value.values())
            arrays[f"{name}.keys"] = np.array(keys) if keys else np.zeros(0, np.int64)
            ragged = bool(values) and all(isinstance(v, np.ndarray) for v in values)
            layout[name] = "dict of arrays" if ragged else "dict"
            stored: list[Any] | npt.NDArray[Any] = values
            if ragged:
                arrays[f"{name}.offsets"] = np.cumsum([0] + [v.size for v in values])
                stored = np.concatenate([v.ravel() for v in values])
            arrays[f"{name}.values"] = np.array(stored) if len(stored) else np.zeros(0)
        else:
            raise TypeError(f"checkpoints cannot store AnalysisState.{name}: {value!r}")
    return arrays, layout


def _decode(arrays: dict[str, npt.NDArray], layout: dict[str, str]) -> AnalysisState:
    """Rebuild the state from the arrays and layout of :func:`_encode`."""
    names = [item.name for item in fields(AnalysisState)]
    missing = sorted(set(names) - set(layout) - set(_ADDED_FIELDS))
    if missing:
        raise ValueError(f"the checkpoint lacks the state fields {missing}")
    values: dict[str, Any] = {}
    for name in names:
        kind = layout.get(name, "none")
        if kind == "none":
            values[name] = None
        elif kind == "array":
            values[name] = arrays[name]
        elif kind == "scalar":
            values[name] = arrays[name].item()
        elif kind == "plastic":
            parts = [item.name for item in fields(PlasticState)]
            values[name] = PlasticState(**{part: arrays[f"{name}.{part}"] for part in parts})
        elif kind == "pair table":
            values[name] = PairTable(arrays[f"{name}.keys"], arrays[f"{name}.values"])
        else:
            stored_keys = arrays[f"{name}.keys"]
            keys = (
                [tuple(row) for row in stored_keys.tolist()]
                if stored_keys.ndim == 2
                else stored_keys.tolist()
            )
            stored = arrays[f"{name}.values"]
            entries = stored.tolist()
            if kind == "dict of arrays":
                entries = [v.copy() for v in np.split(stored, arrays[f"{name}.offsets"][1:-1])]
            values[name] = dict(zip(keys, entries, strict=True))
    return AnalysisState(**values)


# -- adios4dolfinx ------------------------------------------------------------------------
@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence adios4dolfinx 0.11's use of deprecated ``geometry.cmap`` and ``dofmap``."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "(cmap|dofmap) is deprecated", DeprecationWarning)
        yield


def _adios4dolfinx(comm: MPI.Comm) -> types.ModuleType:
    """Import adios4dolfinx; with ADIOS2's serial wheel (serial runs only) through a shim.

    adios4dolfinx asks for ADIOS2 bindings built with MPI, which the PyPI wheel is not; in
    a serial run it gets the serial ones as ``adios2.bindings``, ``ADIOS(comm)`` dropping
    the communicator. Raises ImportError without adios2 or adios4dolfinx, or in parallel.
    """
    if "adios4dolfinx" in sys.modules:
        return sys.modules["adios4dolfinx"]
    hint = "checkpoints need adios2 and adios4dolfinx (pip install --no-deps adios4dolfinx)"
    try:
        import adios2
    except ImportError as error:
        raise ImportError(hint) from error
    bindings = getattr(adios2, "bindings", adios2)
    if bindings.is_built_with_mpi:
        import adios4dolfinx

        return adios4dolfinx
    if comm.size > 1:
        raise ImportError(
            "the adios2 Python bindings are built without MPI: checkpoints of a parallel run "
            "need ADIOS2 built with MPI (e.g. conda-forge's adios2)"
        )

    serial = types.SimpleNamespace(**{n: getattr(bindings, n) for n in dir(bindings)})
    serial.is_built_with_mpi = True
    serial.ADIOS = lambda comm=None, *args: bindings.ADIOS(*args)  # serial: no communicator
    shim = types.ModuleType("adios2")
    shim.__dict__["bindings"] = serial
    sys.modules["adios2"] = shim
    try:
        import adios4dolfinx
    except ImportError as error:
        raise ImportError(hint) from error
    finally:
        sys.modules["adios2"] = adios2
    return adios4dolfinx
