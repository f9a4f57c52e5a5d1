"""Results files: written as the run goes, readable after an interruption (issue 4)."""

import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
import pyvista
from conftest import HEIGHT, friction_strength

import dda_fenicsx as dda
from dda_fenicsx.plot import _vertex_values, plot_result


class Interrupted(Exception):
    pass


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
    tree = ET.parse(tmp_path / "pull.xdmf")
    times = [float(t.get("Value")) for t in tree.iter("Time")]
    assert times.count(3.0) == 2 and max(times) == 3.0  # displacement and stress at step 3
    with h5py.File(tmp_path / "pull.h5", "r") as h5:
        for result in kept:
            stored = h5[f"/Function/displacement/{result.increment}"][:, :2]
            np.testing.assert_allclose(stored, _vertex_values(result.displacement), atol=1e-15)
            # a 3 x 3 cell tensor with zz = 0; compare each in-plane component as a set
            stored = h5[f"/Function/stress/{result.increment}"][:].reshape(-1, 3, 3)
            computed = result.stress.x.array.reshape(-1, 2, 2)
            for i, j in ((0, 0), (0, 1), (1, 1)):
                np.testing.assert_allclose(
                    np.sort(stored[:, i, j]), np.sort(computed[:, i, j]), rtol=1e-12, atol=1e-9
                )
            assert np.all(stored[:, 2, :] == 0) and np.all(stored[:, :, 2] == 0)

    # contact pairs: a point cloud per increment in a ParaView collection
    reader = pyvista.get_reader(str(tmp_path / "pull_contacts.pvd"))
    assert list(reader.time_values) == [1.0, 2.0, 3.0]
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
