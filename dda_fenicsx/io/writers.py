"""Files ParaView opens, written as the increments are accepted.

:class:`ResultsWriter` writes a time series per run that survives the run being killed at
any moment and whose cost per step does not grow with the run's length:

* ``<stem>.bp`` (ADIOS2 BP, written by :class:`dolfinx.io.VTXWriter`): the displacement
  and, in dynamics, the velocity, in their own Lagrange space (P1 or P2, no interpolation),
  on the mesh in the configuration of each increment;
* ``<stem>_stress.bp``: the stress as a 3 x 3 tensor (zz = 0) in its own discontinuous
  space (DG0 or DG1) and, with Mohr-Coulomb bodies, the plastic state (DG0; in
  ``<stem>_plastic.bp`` when the stress is not DG0, since one VTX file holds one element);
* ``<stem>_contacts.pvd`` and ``<stem>_contacts/``: the contact pairs
  (:class:`dda_fenicsx.io.contact_series.ContactPointSeries`);
* optionally ``<stem>.xdmf`` + ``<stem>.h5`` (``xdmf=True``): displacement and velocity
  interpolated to P1, cell-wise stress, on the reference mesh, as earlier versions wrote.
  Its index is replaced atomically, but its cost per step grows with the run's length
  (DOLFINx reparses and rewrites the whole index at each step).

ADIOS2 ends a BP step only when the step is complete, so a reader sees every finished step
of a killed run (the step being written may be lost).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import ufl
from dolfinx import fem
from dolfinx import io as dio
from dolfinx import mesh as dmesh

from dda_fenicsx.io.contact_series import ContactPointSeries
from dda_fenicsx.model import mesh_configuration

if TYPE_CHECKING:
    from dda_fenicsx.plasticity import PlasticResults
    from dda_fenicsx.results import IncrementResult

__all__ = ["ResultsWriter", "configuration"]

_PLASTIC_FIELDS = (
    "plastic_strain",
    "equivalent_plastic_strain",
    "plastic_zone",
    "plastic_multiplier",
)


@contextlib.contextmanager
def configuration(
    mesh: dmesh.Mesh, coordinates: npt.NDArray[np.float64] | None
) -> Iterator[dmesh.Mesh]:
    """Give ``mesh`` the geometry ``coordinates`` inside the block, and restore it after.

    The mesh is shared with the running analysis: a writer moves it to a result's
    configuration only while writing.

    Args:
        mesh: The mesh.
        coordinates: Geometry coordinates (the shape of ``mesh.geometry.x``), or None to
            keep the mesh as it is.

    Yields:
        The mesh, in that configuration.

    Raises:
        ValueError: If ``coordinates`` does not have the shape of the mesh geometry.
    """
    if coordinates is None:
        yield mesh
        return
    with mesh_configuration(mesh, coordinates):
        yield mesh


class ResultsWriter:
    """Write increments as they are accepted (see the module docstring for the files).

    Time values. Each increment is written at a physical time value, the same in every
    file: the simulated time ``result.time`` of a dynamic step, else the load factor
    ``result.load_factor`` of a static increment, so that ParaView's time axis reads in
    seconds or in load factor. ParaView needs strictly increasing times, which a load
    factor is not always (unloading, a repeated factor; a limit-load bisection is: only
    accepted increments are written, e.g. 0.9 then 0.95 after 1.0 failed). So the time
    value is that parameter as long as it increases; from the first increment where it
    does not, the time value becomes the length of the load (or time) path: the previous
    time value plus ``|change of the parameter|`` (at least ``1e-6 * max(1, time)`` when
    the parameter repeats). The time values written are in :attr:`times`; every contact
    file also carries ``increment``, ``load_factor``, ``time`` (NaN in statics) and
    ``time_value`` as field data.

    Configuration. The mesh of each step is written in the result's configuration,
    ``result.coordinates``, or, when that is None (a geometrically linear run), in the
    reference configuration: the mesh geometry when the writer was made. The mesh is moved
    to it only while writing and restored after.

    The fields written are those of the first result (a later result must carry the same:
    a velocity, a plastic state). Use the writer as a context manager, or call
    :meth:`close`; every step written stays readable if the run stops (an exception, a
    kill) before that.

    Args:
        path: Output stem, e.g. ``"results/pull"`` (a suffix such as ``.bp`` is dropped).
        mesh: The model's mesh (in its reference configuration).
        xdmf: Also write ``<stem>.xdmf`` (P1 vertex values, reference mesh).
        contacts: Write the contact pairs (``<stem>_contacts.pvd``).
        engine: ADIOS2 engine of the BP files.

    Attributes:
        stem: The output stem.
        times: The time value of every increment written, in order.
        files: The BP files written, by content (``"fields"``, ``"stress"``,
            ``"plastic"``), once the first increment is written.
        mesh_file: The XDMF file (None without ``xdmf``).
        collection: The contact collection (``.pvd``; None without ``contacts``).
    """

    def __init__(
        self,
        path: str | Path,
        mesh: dmesh.Mesh,
        *,
        xdmf: bool = False,
        contacts: bool = True,
        engine: str = "BPFile",
    ) -> None:
        path = Path(path)
        self.stem = path.with_suffix("") if path.suffix else path
        self.stem.parent.mkdir(parents=True, exist_ok=True)
        self._mesh = mesh
        self._reference = mesh.geometry.x.copy()
        self._engine = engine
        self.times: list[float] = []
        self._parameter: float | None = None
        self._path_length = False
        self.files: dict[str, Path] = {}
        self._writers: dict[str, dio.VTXWriter] = {}
        self._outputs: dict[str, fem.Function] = {}
        self._closed = False
        self._contacts = ContactPointSeries(self.stem) if contacts else None
        self.collection = self._contacts.collection if self._contacts is not None else None
        self.contact_dir = self._contacts.directory if self._contacts is not None else None
        self.mesh_file: Path | None = None
        if xdmf:
            self.mesh_file = self.stem.with_suffix(".xdmf")
            # DOLFINx names the HDF5 file after the index with its extension replaced, and
            # rewrites the index in place: it works on <stem>.xdmf-work, whose copy replaces
            # <stem>.xdmf atomically after each step.
            self._xdmf_work = self.stem.with_suffix(".xdmf-work")
            with dio.XDMFFile(mesh.comm, str(self._xdmf_work), "w") as index:
                index.write_mesh(mesh)
            self._publish_xdmf()
        self._vertex_space: fem.FunctionSpace | None = None
        self._stress_space: fem.FunctionSpace | None = None

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exception) -> None:
        self.close()

    def close(self) -> None:
        """Close the BP files (idempotent); every step written stays readable."""
        for writer in self._writers.values():
            writer.close()
        self._writers.clear()
        self._closed = True

    def write(self, result: IncrementResult) -> None:
        """Append one increment to every file.

        Args:
            result: The accepted increment.

        Raises:
            ValueError: If the writer is closed, or ``result`` carries other fields than
                the first result written.
        """
        if self._closed:
            raise ValueError("the ResultsWriter is closed; make a new one to write more")
        fields = self._fields(result)
        if not self._writers:
            self._open(result, fields)
        elif set(fields) != set(self._outputs):
            raise ValueError(
                f"this result has the fields {sorted(fields)} but the file was started with "
                f"{sorted(self._outputs)}; write results of one analysis to one writer"
            )
        for name, values in fields.items():
            self._outputs[name].x.array[:] = values
        time = self._time_value(result)
        coordinates = self._reference if result.coordinates is None else result.coordinates
        with configuration(self._mesh, coordinates):
            for writer in self._writers.values():
                writer.write(time)
        if self.mesh_file is not None:
            self._write_xdmf(result, time)
        self.times.append(time)
        if self._contacts is not None:
            self._contacts.write(
                result.contacts,
                increment=result.increment,
                load_factor=result.load_factor,
                time=result.time,
                time_value=time,
            )

    def _time_value(self, result: IncrementResult) -> float:
        """The time value of ``result``, the next to be written (see the class docstring).

        Args:
            result: The increment about to be written.

        Returns:
            Its time value (larger than every time value written before).
        """
        parameter = float(result.time if result.time is not None else result.load_factor)
        if not self.times:
            time = parameter
        else:
            last = self.times[-1]
            if not self._path_length and parameter > last:
                time = parameter
            else:  # the parameter no longer orders the increments: follow the path length
                self._path_length = True
                previous = parameter if self._parameter is None else self._parameter
                step = abs(parameter - previous)
                time = last + max(step, 1e-6 * max(1.0, abs(last)))
        self._parameter = parameter
        return time

    # -- the fields of a step ----------------------------------------------------------------

    def _fields(self, result: IncrementResult) -> dict[str, npt.NDArray[np.float64]]:
        """The dof values of every output function, by name, for ``result``."""
        fields = {"displacement": result.displacement.x.array}
        if result.velocity is not None:
            fields["velocity"] = result.velocity.x.array
        fields["stress"] = self._stress_tensor(result.stress)
        if result.plastic is not None:
            fields.update(self._plastic_fields(result.plastic))
        return fields

    def _open(self, result: IncrementResult, fields: dict[str, npt.NDArray[np.float64]]) -> None:
        """Make the output functions and their VTX writers at the first step.

        The spaces of ``result``'s functions are the spaces written; one VTX file holds
        functions of one element.
        """
        self._outputs["displacement"] = fem.Function(
            result.displacement.function_space, name="displacement"
        )
        groups: dict[str, list[str]] = {"fields": ["displacement"]}
        if "velocity" in fields and result.velocity is not None:
            velocity = fem.Function(result.velocity.function_space, name="velocity")
            self._outputs["velocity"] = velocity
            same = (
                velocity.function_space.element
                == self._outputs["displacement"].function_space.element
            )
            groups.setdefault("fields" if same else "velocity", []).append("velocity")
        self._outputs["stress"] = self._stress_output
        groups["stress"] = ["stress"]
        if "plastic_strain" in fields:
            self._outputs.update(self._plastic_functions)
            stress_degree = self._stress_output.function_space.element.basix_element.degree
            groups.setdefault("stress" if stress_degree == 0 else "plastic", []).extend(
                _PLASTIC_FIELDS
            )
        for group, names in groups.items():
            suffix = ".bp" if group == "fields" else f"_{group}.bp"
            path = self.stem.parent / f"{self.stem.name}{suffix}"
            self.files[group] = path
            self._writers[group] = dio.VTXWriter(
                self._mesh.comm,
                str(path),
                [self._outputs[name] for name in names],
                engine=self._engine,
                mesh_policy=dio.VTXMeshPolicy.update,
            )

    def _stress_tensor(self, stress: fem.Function) -> npt.NDArray[np.floating]:
        """The in-plane stress as a 3 x 3 tensor (zz = 0) in its own DG space, as dofs."""
        if self._stress_space is None:
            mesh = stress.function_space.mesh
            degree = stress.function_space.element.basix_element.degree
            self._stress_space = fem.functionspace(mesh, ("DG", degree, (3, 3)))
            self._stress_output = fem.Function(self._stress_space, name="stress")
            self._stress_work = fem.Function(self._stress_space)
            s = self._stress_source = fem.Function(stress.function_space)
            embedded = ufl.as_matrix(
                [[s[0, 0], s[0, 1], 0.0], [s[1, 0], s[1, 1], 0.0], [0.0, 0.0, 0.0]]
            )
            points = self._stress_space.element.interpolation_points
            self._stress_expression = fem.Expression(embedded, points)
        self._stress_source.x.array[:] = stress.x.array
        self._stress_work.interpolate(self._stress_expression)
        return self._stress_work.x.array

    def _plastic_fields(self, plastic: PlasticResults) -> dict[str, npt.NDArray[np.floating]]:
        """Cell fields of the plastic state (zero outside the Mohr-Coulomb bodies).

        ``plastic_strain`` (3 x 3 tensor, eps_xy = gamma_xy / 2, eps_zz = 0),
        ``equivalent_plastic_strain``, ``plastic_zone`` (0 elastic, 1 yielded earlier,
        2 yielding in this increment) and ``plastic_multiplier`` (sum over the cell's
        planes of the increment's multipliers); with several plastic points per cell,
        their mean (the zone: their largest).
        """
        if not hasattr(self, "_plastic_functions"):
            tensor = fem.functionspace(self._mesh, ("DG", 0, (3, 3)))
            scalar = fem.functionspace(self._mesh, ("DG", 0))
            self._plastic_functions = {
                name: fem.Function(tensor if name == "plastic_strain" else scalar, name=name)
                for name in _PLASTIC_FIELDS
            }
        cells, strain = plastic.per_cell(plastic.plastic_strain)
        tensor_values = np.zeros((len(cells), 9))
        tensor_values[:, 0] = strain[:, 0]
        tensor_values[:, 4] = strain[:, 1]
        tensor_values[:, 1] = tensor_values[:, 3] = 0.5 * strain[:, 2]
        values = {}
        for name, cell_values in (
            ("plastic_strain", tensor_values),
            ("equivalent_plastic_strain", plastic.per_cell(plastic.equivalent_plastic_strain)[1]),
            ("plastic_zone", plastic.per_cell(plastic.zone, "max")[1].astype(float)),
            ("plastic_multiplier", plastic.per_cell(plastic.multipliers.sum(axis=1))[1]),
        ):
            space = self._plastic_functions[name].function_space
            block = space.dofmap.bs
            dofs = space.dofmap.list[cells, 0]
            array = np.zeros_like(self._plastic_functions[name].x.array)
            array[(block * dofs[:, None] + np.arange(block)).ravel()] = cell_values.ravel()
            values[name] = array
        return values

    # -- XDMF ----------------------------------------------------------------------------------

    def _vertex_field(self, u: fem.Function, name: str) -> fem.Function:
        """``u`` interpolated to P1 (XDMF writes vertex values)."""
        if self._vertex_space is None:
            self._vertex_space = fem.functionspace(self._mesh, ("Lagrange", 1, (2,)))
        output = fem.Function(self._vertex_space, name=name)
        output.interpolate(u)
        return output

    def _write_xdmf(self, result: IncrementResult, time: float) -> None:
        """Append one step to the XDMF work index and publish it atomically."""
        functions = [self._vertex_field(self._outputs["displacement"], "displacement")]
        if "velocity" in self._outputs:
            functions.append(self._vertex_field(self._outputs["velocity"], "velocity"))
        functions.append(self._outputs["stress"])
        functions.extend(self._outputs[name] for name in _PLASTIC_FIELDS if name in self._outputs)
        with dio.XDMFFile(self._mesh.comm, str(self._xdmf_work), "a") as index:
            for function in functions:
                index.write_function(function, time)
        self._publish_xdmf()

    def _publish_xdmf(self) -> None:
        """Replace ``<stem>.xdmf`` by the work index (a temporary copy, then os.replace)."""
        if self._mesh.comm.rank != 0:
            return
        temporary = self.stem.with_suffix(".xdmf-partial")
        temporary.write_bytes(self._xdmf_work.read_bytes())
        os.replace(temporary, self.stem.with_suffix(".xdmf"))
