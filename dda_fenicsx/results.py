"""Per-increment results and the files ParaView opens.

Mesh fields (displacement, cell-wise stress) go to an XDMF file that is
reopened and closed at every increment, so an interrupted run keeps every
finished increment readable. Contact pairs go to a ParaView collection
(``.pvd``) of point clouds (``.vtp``), one file per increment, carrying the
pair fields (forces, stresses, state, slip, opening).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem
from dolfinx import io as dio

from dda_fenicsx.contact import PairState
from dda_fenicsx.plasticity import PlasticResults


@dataclass
class ContactResults:
    """Contact pairs at the end of an increment (arrays of length P).

    Attributes:
        position: (P, 2) pair positions.
        normal: (P, 2) unit normals n (outward of the segment body).
        normal_force: p, compression-positive (N per unit thickness).
        shear_force: tau (on the segment body, along t = (-n_y, n_x)).
        normal_stress: p / l (Pa), NaN where the pair has no tributary length.
        shear_stress: tau / l (Pa).
        state: :class:`PairState` codes (0 open, 1 stick, 2 slip).
        slip: Tangential relative displacement of the increment.
        accumulated_slip: Tangential relative displacement since the pair first appeared.
        opening: Normal gap at the end of the increment (separation-positive).
        tributary: Contact length l of each pair.
        point_body: Body tag of each pair's point.
        segment_body: Body tag of each pair's segment.
    """

    position: np.ndarray
    normal: np.ndarray
    normal_force: np.ndarray
    shear_force: np.ndarray
    normal_stress: np.ndarray
    shear_stress: np.ndarray
    state: np.ndarray
    slip: np.ndarray
    accumulated_slip: np.ndarray
    opening: np.ndarray
    tributary: np.ndarray
    point_body: np.ndarray
    segment_body: np.ndarray

    def __len__(self) -> int:
        return int(self.state.shape[0])

    def states(self) -> dict[str, int]:
        """Count of pairs per state, e.g. ``{"open": 2, "stick": 10, "slip": 0}``."""
        return {s.name.lower(): int(np.sum(self.state == s)) for s in PairState}

    def between(self, body_a: int, body_b: int) -> np.ndarray:
        """Boolean mask of the pairs joining bodies with tags ``body_a`` and ``body_b``."""
        return ((self.point_body == body_a) & (self.segment_body == body_b)) | (
            (self.point_body == body_b) & (self.segment_body == body_a)
        )

    def force_on(self, body: int) -> np.ndarray:
        """Total contact force (fx, fy) that the other bodies exert on body ``body``."""
        t = np.column_stack([-self.normal[:, 1], self.normal[:, 0]])
        on_segment = -self.normal_force[:, None] * self.normal + self.shear_force[:, None] * t
        total = np.zeros(2)
        total += on_segment[self.segment_body == body].sum(axis=0)
        total -= on_segment[self.point_body == body].sum(axis=0)
        return total


@dataclass
class IncrementResult:
    """The state of the system at the end of an accepted increment.

    Attributes:
        increment: 1-based increment number.
        load_factor: The load factor reached.
        displacement: Total displacement since the start (a DOLFINx Function).
        stress: Cell-wise stress tensor (a DOLFINx Function, tension-positive).
        contacts: The contact pairs.
        reaction: Nodal reaction forces at prescribed dofs (zero elsewhere), scalar dofs.
            A supported rigid body or DDA block gets nodal forces statically equivalent to
            its generalized reaction (their sums are its resultant).
        lcp_size: Number of LCP unknowns.
        pivots: Lemke pivots spent in the increment (all its iterations).
        lcp_error: Complementarity error of the last LCP.
        iterations: Equilibrium iterations of the static increment.
        out_of_balance: Relative out-of-balance force at acceptance, || F - f_int - K dU +
            C_R R || on the free dofs over the load scale, after the last equilibrium
            iteration (below the analysis' tolerance, or at the round-off floor or the noise
            level the iteration reached).
        timings: Seconds per phase ('assembly', 'factorization', 'schur', 'lcp', 'update').
        coordinates: Mesh geometry coordinates at the end of the increment (None when the
            analysis keeps the reference geometry).
        time: Simulated time at the end of the step (dynamic analyses).
        velocity: Velocity (a DOLFINx Function; dynamic analyses).
        energy: Energy bookkeeping of a dynamic analysis (see
            :class:`dda_fenicsx.dynamics.DynamicAnalysis`).
        plastic: The plastic state of the Mohr-Coulomb cells (None without plasticity).
        condensation: ``"paper"`` or ``"force"``: the condensation of the increment's LCP.
        cell_body: Body (cell tag value) of each local mesh cell, in cell order (None:
            unknown; pictures then take the mesh's connected parts as the bodies).
        body_kinds: Kind (``"fe"``, ``"rigid"``, ``"dda"``) of each body, by cell tag value
            (pictures colour rigid bodies by body, not by their zero stress).
        body_names: Name of each body, by cell tag value (for picture legends).
        equilibrium_residual: Relative residual of equilibrium of the accepted state (static
            analyses; None in dynamics): || f_int(sigma_new) - F - C_R R || on the free
            dofs over the load scale, f_int assembled from the updated stresses of every
            body, supported or not, after the stress update (independent of the
            iteration's own measure ``out_of_balance``; e.g. 3e-6 for an FE block 1e9 times
            stiffer than its base, whose strains its nodal displacements resolve only so
            far).
    """

    increment: int
    load_factor: float
    displacement: fem.Function
    stress: fem.Function
    contacts: ContactResults
    reaction: np.ndarray
    lcp_size: int
    pivots: int
    lcp_error: float
    iterations: int
    out_of_balance: float
    timings: dict[str, float] = field(default_factory=dict)
    coordinates: np.ndarray | None = None
    time: float | None = None
    velocity: fem.Function | None = None
    energy: dict[str, float] | None = None
    plastic: PlasticResults | None = None
    condensation: str = "paper"
    cell_body: np.ndarray | None = None
    body_kinds: dict[int, str] | None = None
    body_names: dict[int, str] | None = None
    equilibrium_residual: float | None = None

    def reaction_on(self, dofs: np.ndarray) -> np.ndarray:
        """Total reaction (Rx, Ry) over the scalar dofs ``dofs`` (e.g. a support)."""
        dofs = np.asarray(dofs)
        return np.array([self.reaction[dofs[dofs % 2 == c]].sum() for c in (0, 1)])


class ResultsWriter:
    """Write increments as they are accepted: ``<stem>.xdmf`` and ``<stem>_contacts.pvd``.

    Time values. Each increment is written at a physical time value, the same in both
    files: the simulated time ``result.time`` of a dynamic step, else the load factor
    ``result.load_factor`` of a static increment, so that ParaView's time axis reads in
    seconds or in load factor. XDMF and ParaView need strictly increasing times, which a
    load factor is not always (unloading, a repeated factor; a limit-load bisection is: only
    accepted increments are written, e.g. 0.9 then 0.95 after 1.0 failed). So the time
    value is that parameter as long as it increases; from the first increment where it
    does not, the time value becomes the length of the load (or time) path: the previous
    time value plus ``|change of the parameter|`` (at least ``1e-6 * max(1, time)`` when
    the parameter repeats). The time values written are in :attr:`times`; every contact
    file also carries ``increment``, ``load_factor``, ``time`` (NaN in statics) and
    ``time_value`` as field data.

    Args:
        path: Output stem, e.g. ``"results/pull"`` (a suffix such as ``.xdmf`` is dropped).
        mesh: The model's mesh (written once, in the reference configuration).

    Attributes:
        times: The time value of every increment written, in order.
    """

    def __init__(self, path: str | Path, mesh) -> None:
        path = Path(path)
        self.stem = path.with_suffix("") if path.suffix else path
        self.stem.parent.mkdir(parents=True, exist_ok=True)
        self.mesh_file = self.stem.with_suffix(".xdmf")
        self.contact_dir = self.stem.parent / f"{self.stem.name}_contacts"
        self.contact_dir.mkdir(exist_ok=True)
        self.collection = self.stem.parent / f"{self.stem.name}_contacts.pvd"
        self._entries: list[tuple[float, str]] = []
        self.times: list[float] = []
        self._parameter: float | None = None
        self._path_length = False
        with dio.XDMFFile(mesh.comm, str(self.mesh_file), "w") as xdmf:
            xdmf.write_mesh(mesh)
        self._mesh = mesh
        self._output_space = None
        self._stress_space = None
        self._plastic_functions: dict[str, fem.Function] | None = None

    def write(self, result: IncrementResult) -> None:
        """Append one increment to both files (each file is closed again afterwards)."""
        fields = [self._vertex_field(result.displacement)]
        if result.velocity is not None:
            fields.append(self._vertex_field(result.velocity))
        fields.append(self._stress_tensor(result.stress))
        if result.plastic is not None:
            fields.extend(self._plastic_fields(result.plastic))
        mesh = result.displacement.function_space.mesh
        time = self._time_value(result)
        with dio.XDMFFile(mesh.comm, str(self.mesh_file), "a") as xdmf:
            for function in fields:
                xdmf.write_function(function, time)
        self.times.append(time)
        self._write_contacts(result, time)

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
                step = abs(parameter - self._parameter)
                time = last + max(step, 1e-6 * max(1.0, abs(last)))
        self._parameter = parameter
        return time

    def _vertex_field(self, u: fem.Function) -> fem.Function:
        """``u`` itself if it is P1, else interpolated to P1 (XDMF writes vertex values)."""
        if u.function_space.element.basix_element.degree == 1:
            return u
        if self._output_space is None:
            self._output_space = fem.functionspace(u.function_space.mesh, ("Lagrange", 1, (2,)))
        output = fem.Function(self._output_space, name=u.name)
        output.interpolate(u)
        return output

    def _stress_tensor(self, stress: fem.Function) -> fem.Function:
        """The in-plane stress as a cell-wise 3 x 3 tensor (zz = 0), as ParaView reads it."""
        if self._stress_space is None:
            mesh = stress.function_space.mesh
            self._stress_space = fem.functionspace(mesh, ("DG", 0, (3, 3)))
            self._stress_output = fem.Function(self._stress_space, name="stress")
            points = self._stress_space.element.interpolation_points

            s = self._stress_source = fem.Function(stress.function_space)
            embedded = ufl.as_matrix(
                [[s[0, 0], s[0, 1], 0.0], [s[1, 0], s[1, 1], 0.0], [0.0, 0.0, 0.0]]
            )
            self._stress_expression = fem.Expression(embedded, points)
        self._stress_source.x.array[:] = stress.x.array
        self._stress_output.interpolate(self._stress_expression)
        return self._stress_output

    def _plastic_fields(self, plastic: PlasticResults) -> list[fem.Function]:
        """Cell fields of the plastic state (zero outside the Mohr-Coulomb bodies).

        ``plastic_strain`` (3 x 3 tensor, eps_xy = gamma_xy / 2, eps_zz = 0),
        ``equivalent_plastic_strain``, ``plastic_zone`` (0 elastic, 1 yielded earlier,
        2 yielding in this increment) and ``plastic_multiplier`` (sum over the cell's
        planes of the increment's multipliers).
        """
        if self._plastic_functions is None:
            mesh = self._mesh
            tensor = fem.functionspace(mesh, ("DG", 0, (3, 3)))
            scalar = fem.functionspace(mesh, ("DG", 0))
            self._plastic_functions = {
                "plastic_strain": fem.Function(tensor, name="plastic_strain"),
                "equivalent_plastic_strain": fem.Function(scalar, name="equivalent_plastic_strain"),
                "plastic_zone": fem.Function(scalar, name="plastic_zone"),
                "plastic_multiplier": fem.Function(scalar, name="plastic_multiplier"),
            }
        functions = self._plastic_functions
        cells = plastic.cells
        strain = plastic.plastic_strain
        tensor_values = np.zeros((len(cells), 9))
        tensor_values[:, 0] = strain[:, 0]
        tensor_values[:, 4] = strain[:, 1]
        tensor_values[:, 1] = tensor_values[:, 3] = 0.5 * strain[:, 2]
        for name, values in (
            ("plastic_strain", tensor_values),
            ("equivalent_plastic_strain", plastic.equivalent_plastic_strain[:, None]),
            ("plastic_zone", plastic.zone.astype(float)[:, None]),
            ("plastic_multiplier", plastic.multipliers.sum(axis=1)[:, None]),
        ):
            function = functions[name]
            space = function.function_space
            block = space.dofmap.bs
            dofs = space.dofmap.list[cells, 0]
            function.x.array[:] = 0.0
            function.x.array[(block * dofs[:, None] + np.arange(block)).ravel()] = values.ravel()
        return list(functions.values())

    def _write_contacts(self, result: IncrementResult, time: float) -> None:
        import pyvista

        c = result.contacts
        points = np.zeros((len(c), 3))
        points[:, :2] = c.position
        cloud = pyvista.PolyData(points)
        normal = np.zeros((len(c), 3))
        normal[:, :2] = c.normal
        for name, values in (
            ("normal", normal),
            ("normal_force", c.normal_force),
            ("shear_force", c.shear_force),
            ("normal_stress", c.normal_stress),
            ("shear_stress", c.shear_stress),
            ("state", c.state.astype(np.int32)),
            ("slip", c.slip),
            ("accumulated_slip", c.accumulated_slip),
            ("opening", c.opening),
        ):
            if len(c):  # pyvista refuses empty arrays; a model without pairs writes no fields
                cloud.point_data[name] = values
        cloud.field_data["increment"] = np.array([result.increment], dtype=np.int64)
        cloud.field_data["load_factor"] = np.array([float(result.load_factor)])
        cloud.field_data["time"] = np.array([np.nan if result.time is None else result.time])
        cloud.field_data["time_value"] = np.array([time])
        name = f"{result.increment:06d}.vtp"
        cloud.save(str(self.contact_dir / name))
        self._entries.append((time, f"{self.contact_dir.name}/{name}"))
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1">',
            "  <Collection>",
        ]
        lines += [f'    <DataSet timestep="{t!r}" part="0" file="{f}"/>' for t, f in self._entries]
        lines += ["  </Collection>", "</VTKFile>", ""]
        temporary = self.collection.with_suffix(".pvd.tmp")
        temporary.write_text("\n".join(lines))
        os.replace(temporary, self.collection)


def comparison_line(
    case: str, quantity: str, computed: float, reference: float, params: dict
) -> str:
    """The one-line JSON comparison every demo prints last.

    Args:
        case: Name of the benchmark case.
        quantity: What is compared, with its unit.
        computed: The computed value.
        reference: The analytical or published value.
        params: The physical inputs, so that anyone can recompute the reference.

    Returns:
        JSON with keys case, quantity, computed, reference, rel_error, params.
    """
    import json

    computed, reference = float(computed), float(reference)
    return json.dumps(
        {
            "case": case,
            "quantity": quantity,
            "computed": computed,
            "reference": reference,
            "rel_error": abs(computed - reference) / abs(reference),
            "params": params,
        }
    )
