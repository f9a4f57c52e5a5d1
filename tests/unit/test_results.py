"""Results files: written as the run goes, readable after an interruption."""

import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
import pyvista
from conftest import HEIGHT, friction_strength

import dda_fenicsx as dda
from dda_fenicsx.plot import plot_result, vertex_values
from dda_fenicsx.results import ResultsWriter


class Interrupted(Exception):
    pass


def xdmf_steps(path, name: str) -> list[tuple[float, str]]:
    """(time value, HDF5 dataset path) of each step of the function ``name`` in an XDMF."""
    steps = []
    for grid in ET.parse(path).iter("Grid"):
        if grid.get("Name") == name and grid.get("GridType") == "Uniform":
            item = grid.find("Attribute/DataItem").text.strip()
            steps.append((float(grid.find("Time").get("Value")), item.split(":", 1)[1]))
    return steps


def bp_steps(path, name: str) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(time value, values of ``name``, geometry) of every step of a VTX (BP) file."""
    adios2 = pytest.importorskip("adios2", reason="reading BP files needs the adios2 package")
    steps = []
    with adios2.FileReader(str(path)) as reader:
        for index in range(reader.num_steps()):
            time = float(np.ravel(reader.read("step", step_selection=[index, 1]))[0])
            values = reader.read(name, step_selection=[index, 1])
            geometry = reader.read("geometry", step_selection=[index, 1])
            steps.append((time, values, geometry))
    return steps


def pvd_times(path) -> list[float]:
    return [float(d.get("timestep")) for d in ET.parse(path).iter("DataSet")]


def test_interrupted_run_keeps_every_finished_increment(block_on_base, tmp_path):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    model.traction("block_left", (friction_strength() / HEIGHT, 0.0))
    run = dda.StaticAnalysis(model, output=tmp_path / "pull", verbose=False)
    kept = []
    with pytest.raises(Interrupted):
        for result in run.steps([0.2, 0.4, 0.6, 0.8]):
            kept.append(result)
            if len(kept) == 3:
                raise Interrupted  # the user stops the run (or it crashes) here

    # mesh fields: one time step per finished increment, values as in the results
    displacement = bp_steps(tmp_path / "pull.bp", "displacement")
    stress = bp_steps(tmp_path / "pull_stress.bp", "stress")
    for steps in (displacement, stress):  # at the load factors of the increments
        assert [t for t, _, _ in steps] == pytest.approx([0.2, 0.4, 0.6], rel=1e-15)
    for index, result in enumerate(kept):
        # the displacement in its own space (no interpolation), on the mesh written
        stored = displacement[index][1][:, :2]
        np.testing.assert_allclose(stored.ravel(), result.displacement.x.array, atol=1e-15)
        # a 3 x 3 cell tensor with zz = 0, cell by cell as computed
        stored = stress[index][1].reshape(-1, 3, 3)
        computed = result.stress.x.array.reshape(-1, 2, 2)
        np.testing.assert_allclose(stored[:, :2, :2], computed, rtol=1e-12, atol=1e-9)
        assert np.all(stored[:, 2, :] == 0) and np.all(stored[:, :, 2] == 0)

    # contact pairs: a point cloud per increment in a ParaView collection
    reader = pyvista.get_reader(str(tmp_path / "pull_contacts.pvd"))
    assert list(reader.time_values) == [r.load_factor for r in kept]
    for index, result in enumerate(kept):
        reader.set_active_time_point(index)
        cloud = reader.read()[0]
        assert cloud.n_points == len(result.contacts)
        np.testing.assert_allclose(cloud.point_data["normal_force"], result.contacts.normal_force)
        np.testing.assert_array_equal(cloud.point_data["state"], result.contacts.state)
        for name in ("shear_force", "normal_stress", "shear_stress", "slip", "opening"):
            assert name in cloud.point_data


def test_result_holds_the_pair_fields(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    contacts = result.contacts
    assert contacts.position.shape == (len(contacts), 2)
    np.testing.assert_allclose(
        contacts.normal_stress * contacts.tributary, contacts.normal_force, rtol=1e-12
    )
    assert np.all(contacts.opening < 1e-12)
    num_dofs = 2 * model.function_space.dofmap.index_map.size_local
    assert result.displacement.x.array.shape == (num_dofs,)


def test_picture_is_written(block_on_base, tmp_path):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    path = plot_result(result, tmp_path / "state.png", title="test")
    assert path.stat().st_size > 10_000


def test_time_values_are_load_factors_and_stay_increasing(block_on_base, tmp_path):
    """Statics: the time axis is the load factor; unloading or a repeat keeps it increasing."""
    model = block_on_base(dda.Joint(friction_angle=30.0))
    run = dda.StaticAnalysis(model, output=tmp_path / "load", verbose=False)
    results = run.run([0.3, 0.6, 1.0, 0.5, 0.5])
    # loading: the load factors; then the load path length (+0.5 unloading, a repeat: +1e-6)
    expected = [0.3, 0.6, 1.0, 1.5, 1.5 + 1.5e-6]
    for path, name in (("load.bp", "displacement"), ("load_stress.bp", "stress")):
        times = [t for t, _, _ in bp_steps(tmp_path / path, name)]
        assert times == pytest.approx(expected, rel=1e-12)
        assert np.all(np.diff(times) > 0)
    assert pvd_times(tmp_path / "load_contacts.pvd") == pytest.approx(expected, rel=1e-12)
    reader = pyvista.get_reader(str(tmp_path / "load_contacts.pvd"))
    for index, result in enumerate(results):
        reader.set_active_time_point(index)
        cloud = reader.read()[0]
        assert cloud.field_data["load_factor"][0] == result.load_factor
        assert cloud.field_data["increment"][0] == result.increment
        assert cloud.field_data["time_value"][0] == pytest.approx(expected[index], rel=1e-12)


def test_dynamic_time_values_are_the_simulated_times(block_on_base, tmp_path):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    static = dda.StaticAnalysis(model, verbose=False)
    static.run([1.0])
    run = dda.DynamicAnalysis(
        model, 1e-3, newmark="shi", initial=static, output=tmp_path / "dyn", verbose=False
    )
    results = run.run(duration=3e-3)
    times = [r.time for r in results]
    assert times == pytest.approx([1e-3, 2e-3, 3e-3])
    for path, name in (("dyn.bp", "displacement"), ("dyn.bp", "velocity")):
        steps = bp_steps(tmp_path / path, name)
        assert [t for t, _, _ in steps] == times
        for (_, stored, _), result in zip(steps, results, strict=True):
            computed = getattr(result, name).x.array
            np.testing.assert_allclose(stored[:, :2].ravel(), computed, atol=1e-15)
    assert [t for t, _, _ in bp_steps(tmp_path / "dyn_stress.bp", "stress")] == times
    assert pvd_times(tmp_path / "dyn_contacts.pvd") == times


def test_mesh_is_written_in_each_increments_configuration(block_on_base, tmp_path):
    """Geometry update: every step's mesh is the result's configuration; the mesh is restored."""
    model = block_on_base(dda.Joint(friction_angle=30.0))
    model.traction("block_left", (friction_strength() / HEIGHT, 0.0))
    run = dda.StaticAnalysis(model, update_geometry=True, verbose=False)
    results = run.run([0.5, 1.0])
    current = model.mesh.geometry.x.copy()
    with ResultsWriter(tmp_path / "moved", model.mesh) as writer:
        for result in results:
            writer.write(result)
    np.testing.assert_array_equal(model.mesh.geometry.x, current)  # the analysis' mesh
    steps = bp_steps(tmp_path / "moved.bp", "displacement")
    for (_, _, geometry), result in zip(steps, results, strict=True):
        np.testing.assert_allclose(geometry[:, :2], result.coordinates[:, :2], atol=1e-14)
    assert not np.allclose(steps[0][2], steps[1][2], atol=1e-12, rtol=0)  # it moved


def test_xdmf_option_writes_vertex_values_with_an_atomic_index(block_on_base, tmp_path):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    results = dda.StaticAnalysis(model, verbose=False).run([0.5, 1.0])
    with ResultsWriter(tmp_path / "legacy", model.mesh, xdmf=True, contacts=False) as writer:
        for result in results:
            writer.write(result)
    assert writer.mesh_file == tmp_path / "legacy.xdmf" and writer.collection is None
    assert not (tmp_path / "legacy_contacts.pvd").exists()
    steps = xdmf_steps(tmp_path / "legacy.xdmf", "displacement")
    assert [t for t, _ in steps] == pytest.approx([0.5, 1.0], rel=1e-15)
    with h5py.File(tmp_path / "legacy.h5", "r") as h5:
        for (_, dataset), result in zip(steps, results, strict=True):
            np.testing.assert_allclose(
                h5[dataset][:, :2], vertex_values(result.displacement), atol=1e-15
            )
    assert not list(tmp_path.glob("*partial*"))  # no temporary file left


def test_p2_displacement_is_written_without_interpolation(tmp_path):
    from mpi4py import MPI

    from dolfinx import fem, mesh

    msh = mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    u = fem.Function(fem.functionspace(msh, ("Lagrange", 2, (2,))), name="displacement")
    u.interpolate(lambda x: np.vstack([x[0] ** 2, x[0] * x[1]]))
    stress = fem.Function(fem.functionspace(msh, ("DG", 1, (2, 2))), name="stress")
    stress.x.array[:] = np.arange(len(stress.x.array))
    contacts = dda.ContactResults(*(np.zeros((0, 2)),) * 2, *(np.zeros(0),) * 11)
    result = dda.IncrementResult(1, 1.0, u, stress, contacts, np.zeros(0), 0, 0, 0.0, 1, 0.0)
    with ResultsWriter(tmp_path / "p2", msh) as writer:
        writer.write(result)
    ((_, stored, geometry),) = bp_steps(tmp_path / "p2.bp", "displacement")
    assert stored.shape[0] == len(u.x.array) // 2  # one value per P2 node
    np.testing.assert_allclose(stored[:, 0], geometry[:, 0] ** 2, atol=1e-14)  # exact
    np.testing.assert_allclose(stored[:, 1], geometry[:, 0] * geometry[:, 1], atol=1e-14)
    ((_, cells, _),) = bp_steps(tmp_path / "p2_stress.bp", "stress")
    assert cells.reshape(-1, 9).shape[0] == len(stress.x.array) // 4  # DG1, not averaged


def test_keep_results_bounds_the_results_kept_and_output_every_thins_the_output(
    block_on_base, tmp_path
):
    from dda_fenicsx.dynamics import DynamicAnalysis

    model = block_on_base(dda.Joint(friction_angle=30.0), mesh_size=0.25)
    last_two = dda.StaticAnalysis(model, verbose=False, keep_results=2)
    yielded = list(last_two.steps([0.25, 0.5, 0.75, 1.0]))
    assert [r.load_factor for r in last_two.results] == [0.75, 1.0]
    assert last_two.results[-1] is yielded[-1] and len(yielded) == 4
    none = dda.StaticAnalysis(model, verbose=False, keep_results=False)
    assert len(list(none.steps([0.5, 1.0]))) == 2 and len(none.results) == 0
    with pytest.raises(ValueError, match="keep_results"):
        dda.StaticAnalysis(model, verbose=False, keep_results=-1)
    with DynamicAnalysis(
        model, 1e-3, verbose=False, output=tmp_path / "drop", output_every=3
    ) as run:
        run.run(7)
    times = [time for time, _, _ in bp_steps(tmp_path / "drop.bp", "displacement")]
    np.testing.assert_allclose(times, [3e-3, 6e-3], rtol=1e-12)  # steps 3 and 6 of 7
    with pytest.raises(ValueError, match="output_every"):
        DynamicAnalysis(model, 1e-3, verbose=False, output_every=0)


def test_each_result_holds_its_own_fields_as_functions(block_on_base):
    """The fields of a result are its increment's, made DOLFINx Functions when read."""
    from dolfinx import fem

    model = block_on_base(dda.Joint(friction_angle=30.0), mesh_size=0.25)
    model.body("block", dda.Elastic(E=1e8, nu=0.25, density=2000.0))  # an FE block: stress
    run = dda.DynamicAnalysis(model, 1e-3, verbose=False)
    first = next(run.steps(1))
    snapshot = {
        "displacement": run.displacement.x.array.copy(),
        "stress": run.stress.x.array.copy(),
    }
    later = list(run.steps(3))[-1]
    for name, values in snapshot.items():
        field = getattr(first, name)
        assert isinstance(field, fem.Function) and field.name == name
        assert getattr(first, name) is field  # made once
        np.testing.assert_array_equal(field.x.array, values)  # not the later state's
    assert isinstance(first.velocity, fem.Function) and first.velocity.name == "velocity"
    assert np.abs(later.displacement.x.array - first.displacement.x.array).max() > 0.0
    static = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    assert static.velocity is None and isinstance(static.stress, fem.Function)


def test_a_reaction_read_later_is_the_one_of_its_increment(block_on_base):
    """The nodal reaction is spread on the increment's own geometry whenever it is read."""
    from dolfinx import fem

    model = block_on_base(dda.Joint(friction_angle=30.0), mesh_size=0.25)
    rock = dda.Elastic(E=1e8, nu=0.25, density=2000.0)
    model.body("block", rock, kind="rigid")
    model.body("base", rock, kind="rigid", fixed="base_bottom")  # a rigid support
    at_once = dda.DynamicAnalysis(model, 1e-3, verbose=False)
    read_now = next(at_once.steps(1)).reaction.copy()
    later = dda.DynamicAnalysis(model, 1e-3, verbose=False)
    first = next(later.steps(1))
    list(later.steps(3))  # the geometry moves on
    np.testing.assert_array_equal(first.reaction, read_now)
    assert first.reaction is first.reaction  # computed once
    weight = 2000.0 * 9.81 * fem.assemble_scalar(fem.form(1.0 * model.measure()))
    error = abs(first.reaction[1::2].sum() - weight) / weight
    print(f"reaction error {error:.2e}")
    assert error <= 1e-12  # the base holds the weight
