"""Checkpoint and restart: a run split by a checkpoint reproduces the uninterrupted run."""

import json

from mpi4py import MPI

import numpy as np
import pytest
from dolfinx import fem, io

import dda_fenicsx as dda
from dda_fenicsx.analysis.checkpoint import read_checkpoint, read_metadata, write_checkpoint

# the dropped block starts beyond the search distance of the base: that warning is expected
pytestmark = pytest.mark.filterwarnings("ignore:the joint between:UserWarning")

RHO, C = 2600.0, 1.0e4
DT = 1e-3


def drop_model(height: float = 3e-4):
    """A rigid block ``height`` above a rigid base; tilted gravity makes it slide on landing."""
    layout = dda.geometry.rectangles(
        [("base", 0.0, 0.0, 1.6, 0.4), ("block", 0.4, 0.4 + height, 0.8, 0.4)],
        mesh_size={"base": 0.4, "block": 0.4},
    )
    model = layout.to_model()
    rock = dda.Elastic(E=5e10, nu=0.25, density=RHO)
    model.body("base", rock, kind="rigid", fixed="base_bottom")
    model.body("block", rock, kind="rigid")
    model.joint("block", "base", dda.Joint(friction_angle=10.0))
    model.gravity((3.0, -9.81))
    return model


def dynamic(model, newmark="shi"):
    return dda.DynamicAnalysis(model, DT, newmark=newmark, search_distance=0.01, verbose=False)


def punch_model():
    """An elastic block pressed into a Mohr-Coulomb base through a frictional joint."""
    layout = dda.geometry.block_on_base(
        block_width=1.0, block_height=0.5, base_width=3.0, base_height=1.0, mesh_size=0.3
    )
    model = layout.to_model()
    soil = dda.MohrCoulomb(E=1e8, nu=0.3, cohesion=C, friction_angle=20.0, planes=6)
    model.body("base", soil, fixed="base_bottom")
    model.body("block", dda.Elastic(E=1e10, nu=0.2))
    model.joint("block", "base", dda.Joint(friction_angle=25.0, cohesion=0.2 * C))
    model.traction("block_top", (0.15 * C, -C))
    return model


def assert_close(actual, expected, what):
    scale = max(float(np.abs(expected).max(initial=0.0)), 1e-300)
    np.testing.assert_allclose(actual, expected, rtol=1e-12, atol=1e-12 * scale, err_msg=what)


def assert_same_state(restarted, uninterrupted):
    a, b = restarted.state, uninterrupted.state
    assert a.increment == b.increment
    for name in ("displacement", "generalized_displacement", "stress", "contact_force"):
        assert_close(getattr(a, name), getattr(b, name), name)
    assert_close(
        restarted.results[-1].contacts.normal_force,
        uninterrupted.results[-1].contacts.normal_force,
        "normal force",
    )


@pytest.mark.parametrize("newmark, steps", [("shi", 9), ("contact-stabilized", 10)])
def test_dynamic_restart_reproduces_the_uninterrupted_run(tmp_path, newmark, steps):
    model = drop_model()
    uninterrupted = dynamic(model, newmark)
    uninterrupted.run(2 * steps)
    first = dynamic(model, newmark)
    first.run(steps)
    assert np.any(first.contact_force) and np.any(first.velocity)  # landed, moving
    path = first.checkpoint(tmp_path / "drop")
    restarted = dda.DynamicAnalysis.restart(path, model, verbose=False)
    assert restarted.time == first.time and restarted.scheme == first.scheme
    restarted.run(steps)
    assert_same_state(restarted, uninterrupted)
    assert restarted.time == pytest.approx(uninterrupted.time, rel=1e-15)
    assert_close(restarted.velocity, uninterrupted.velocity, "velocity")
    assert_close(restarted.acceleration, uninterrupted.acceleration, "acceleration")
    energies = uninterrupted.energy
    assert restarted.energy.keys() == energies.keys()
    scale = max(abs(value) for value in energies.values())
    for key, value in energies.items():
        assert restarted.energy[key] == pytest.approx(value, rel=1e-12, abs=1e-12 * scale), key


def test_restart_on_the_model_built_again(tmp_path):
    """As a restart in a new process: the same model built anew reads the checkpoint."""
    uninterrupted = dynamic(drop_model())
    uninterrupted.run(12)
    first = dynamic(drop_model())
    first.run(8)
    first.checkpoint(tmp_path / "drop")
    restarted = dda.DynamicAnalysis.restart(tmp_path / "drop", drop_model(), verbose=False)
    restarted.run(4)
    assert_same_state(restarted, uninterrupted)
    assert_close(restarted.velocity, uninterrupted.velocity, "velocity")


def test_static_plastic_restart_reproduces_the_uninterrupted_run(tmp_path):
    model = punch_model()
    factors = np.linspace(2.0, 4.0, 5)
    uninterrupted = dda.StaticAnalysis(model, verbose=False)
    uninterrupted.run(factors)
    first = dda.StaticAnalysis(model, verbose=False)
    first.run(factors[:3])
    assert first.state.plastic.yielded.any()  # the checkpoint carries plastic flow
    path = first.checkpoint(tmp_path / "punch")
    restarted = dda.StaticAnalysis.restart(path, model, verbose=False)
    assert restarted.load_factor == first.load_factor
    restarted.run(factors[3:])
    assert_same_state(restarted, uninterrupted)
    plastic, expected = restarted.state.plastic, uninterrupted.state.plastic
    assert_close(plastic.cell_stress, expected.cell_stress, "cell stress")
    assert_close(plastic.plastic_strain, expected.plastic_strain, "plastic strain")
    np.testing.assert_array_equal(plastic.yielded, expected.yielded)
    assert (plastic.yielded & ~first.state.plastic.yielded).any()  # flow went on after it
    assert_close(
        restarted.results[-1].plastic.multipliers,
        uninterrupted.results[-1].plastic.multipliers,
        "plastic multipliers",
    )


def _drop_state_field(path, name):
    """Rewrite a checkpoint's state file without the state field ``name`` (an older file)."""
    entry = path / (path / "current").read_text().strip()
    with np.load(entry / "state.npz", allow_pickle=True) as stored:
        arrays = dict(stored)
    metadata = json.loads(str(arrays["__metadata__"]))
    del metadata["layout"][name]
    arrays = {key: value for key, value in arrays.items() if key.split(".")[0] != name}
    arrays["__metadata__"] = np.array(json.dumps(metadata))
    with open(entry / "state.npz", "wb") as stream:
        np.savez(stream, allow_pickle=True, **arrays)


def test_a_checkpoint_without_a_field_added_later_reads_its_default(tmp_path):
    """A checkpoint without previous_pivots (added after the format) reads it as None.

    Any other missing field is refused.
    """
    run = dda.StaticAnalysis(punch_model(), verbose=False)
    run.run([2.0, 3.0])
    assert run.state.previous_pivots is not None
    path = run.checkpoint(tmp_path / "punch")
    _drop_state_field(path, "previous_pivots")
    restarted = dda.StaticAnalysis.restart(path, punch_model(), verbose=False)
    assert restarted.state.previous_pivots is None
    assert restarted.load_factor == run.load_factor
    _drop_state_field(path, "plastic")
    with pytest.raises(ValueError, match="lacks the state fields"):
        dda.StaticAnalysis.restart(path, punch_model(), verbose=False)


def test_a_checkpoint_of_another_model_or_kind_is_refused(tmp_path):
    run = dynamic(drop_model())
    run.run(2)
    path = write_checkpoint(tmp_path / "drop", run)
    metadata = read_metadata(path)
    assert metadata["analysis"] == "dynamic"
    assert metadata["options"]["dt"] == DT and metadata["options"]["scheme"] == "shi"
    with pytest.raises(ValueError, match="another model or kind.*: mesh_hash [^;]*$"):
        read_checkpoint(path, dynamic(drop_model(height=5e-4)))
    with pytest.raises(ValueError, match="analysis 'dynamic' \\(this analysis: 'static'\\)"):
        read_checkpoint(path, dda.StaticAnalysis(drop_model(height=0.0), verbose=False))
    with pytest.raises(ValueError, match="generalized_dofs 6 \\(this analysis: \\d+\\)"):
        read_checkpoint(path, fe_block_run())
    with pytest.raises(ValueError, match="holds no checkpoint"):
        read_checkpoint(tmp_path / "nothing", run)


def fe_block_run():
    """The drop model with a finite-element block (other generalized dofs)."""
    model = drop_model()
    model.body("block", dda.Elastic(E=5e10, nu=0.25, density=RHO), kind="fe")
    return dynamic(model)


def test_an_interrupted_write_leaves_the_previous_checkpoint_readable(tmp_path, monkeypatch):
    run = dynamic(drop_model())
    run.run(2)
    path = write_checkpoint(tmp_path / "drop", run)
    run.run(1)

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(np, "savez", killed)
        with pytest.raises(KeyboardInterrupt):
            write_checkpoint(path, run)
    killed_writer = path / "increment-000003-deadbeef.partial"  # what a SIGKILL leaves
    (killed_writer / "fields.bp").mkdir(parents=True)
    assert read_checkpoint(path, dynamic(drop_model())).increment == 2
    write_checkpoint(path, run)
    assert read_checkpoint(path, dynamic(drop_model())).increment == 3
    assert not killed_writer.exists()


def test_checkpoints_and_vtx_output_share_one_process(tmp_path):
    """adios2's wheel and DOLFINx's own ADIOS2 (VTXWriter) work side by side."""
    run = dynamic(drop_model())
    run.run(1)
    write_checkpoint(tmp_path / "drop", run)
    velocity = fem.Function(run.V, name="v")
    with io.VTXWriter(MPI.COMM_WORLD, tmp_path / "out.bp", [velocity], engine="BP4") as out:
        out.write(0.0)
    assert (tmp_path / "out.bp").is_dir()
    assert read_checkpoint(tmp_path / "drop", run).increment == 1
