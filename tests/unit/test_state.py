"""The explicit analysis state: runs are repeatable, start from the reference, commit atomically."""

import numpy as np
import pytest

import dda_fenicsx as dda
import dda_fenicsx.analysis.commit as commit
from dda_fenicsx.dynamics import DynamicAnalysis

PHI = 30.0


@pytest.fixture
def model(block_on_base):
    return block_on_base(dda.Joint(friction_angle=PHI), mesh_size=0.25)


def _pull(model):
    """Gravity, then a horizontal pull on the block's left side (half its friction)."""
    model.traction("block_left", (1.0e3, 0.0), scaled=True)
    return model


def _fields(result):
    return (
        result.displacement.x.array.copy(),
        result.stress.x.array.copy(),
        result.coordinates.copy(),
        result.contacts.normal_force.copy(),
    )


def test_two_identical_static_analyses_on_one_model_are_identical(model):
    _pull(model)
    reference = model.mesh.geometry.x.copy()
    first = dda.StaticAnalysis(model, verbose=False).run([0.5, 1.0])
    assert np.array_equal(model.mesh.geometry.x, reference), "the run left the mesh moved"
    second = dda.StaticAnalysis(model, verbose=False).run([0.5, 1.0])
    for a, b in zip(first, second, strict=True):
        for x, y in zip(_fields(a), _fields(b), strict=True):
            assert np.array_equal(x, y)
    # the block settled: its configuration differs from the reference by the displacement
    moved = first[-1].coordinates[:, :2] - reference[:, :2]
    assert np.abs(moved).max() > 1e-7


def test_each_result_carries_its_own_configuration(model):
    run = dda.StaticAnalysis(model, verbose=False)
    results = run.run([0.5, 1.0])
    assert not np.array_equal(results[0].coordinates, results[1].coordinates)
    assert np.array_equal(results[-1].coordinates, run.state.coordinates)


def test_dynamic_runs_repeat_and_start_from_a_given_state(model):
    static = dda.StaticAnalysis(model, verbose=False)
    static.run([1.0])
    settled = static.state.copy()
    runs = [
        DynamicAnalysis(model, 2e-3, initial=static.state, verbose=False).run(5),
        DynamicAnalysis(model, 2e-3, initial=static, verbose=False).run(5),
    ]
    for a, b in zip(*runs, strict=True):
        for x, y in zip(_fields(a), _fields(b), strict=True):
            assert np.array_equal(x, y)
    # starting from the settled state: the first step's stress is near the settled one
    first = runs[0][0].stress.x.array
    assert np.linalg.norm(first - settled.stress) < 0.1 * np.linalg.norm(settled.stress)
    # the static analysis' state is untouched by the dynamic runs started from it
    assert np.array_equal(static.state.displacement, settled.displacement)
    # without initial=, a dynamic analysis starts unstressed from the reference
    fresh = DynamicAnalysis(model, 2e-3, verbose=False)
    assert not fresh.state.stress.any()
    assert np.array_equal(fresh.state.coordinates, fresh.reference_coordinates)


def test_initial_must_be_a_state_of_the_same_model(model, block_on_base):
    other = block_on_base(dda.Joint(friction_angle=PHI), mesh_size=0.2)
    static = dda.StaticAnalysis(other, verbose=False)
    with pytest.raises(ValueError, match="same model"):
        DynamicAnalysis(model, 1e-3, initial=static, verbose=False)
    with pytest.raises(ValueError, match="another model"):
        DynamicAnalysis(model, 1e-3, initial=static.state, verbose=False)
    with pytest.raises(TypeError, match="AnalysisState"):
        DynamicAnalysis(model, 1e-3, initial="settled", verbose=False)


def test_an_interrupt_inside_an_increment_leaves_the_committed_state(model, monkeypatch):
    _pull(model)
    run = dda.StaticAnalysis(model, verbose=False)
    run.run([0.5])
    before = run.state.copy()
    reference = model.mesh.geometry.x.copy()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # after the increment's state update, before its result

    with monkeypatch.context() as patch:
        patch.setattr(commit, "IncrementResult", interrupted)
        with pytest.raises(KeyboardInterrupt):
            run.run([1.0])
    assert run.increment == 1 and run.load_factor == 0.5
    for name in ("coordinates", "generalized_displacement", "displacement", "stress"):
        assert np.array_equal(getattr(run.state, name), getattr(before, name)), name
    assert run.state.bonded == before.bonded
    assert np.array_equal(run.displacement.x.array, before.displacement)
    assert np.array_equal(model.mesh.geometry.x, reference)
    # the run goes on from the committed state as if nothing had happened
    resumed = run.run([1.0])[-1]
    uninterrupted = dda.StaticAnalysis(model, verbose=False).run([0.5, 1.0])[-1]
    for x, y in zip(_fields(resumed), _fields(uninterrupted), strict=True):
        assert np.array_equal(x, y)
