"""Newmark dynamics: sliding, sticking, energy, step control, the soft-block limit."""

import numpy as np
import pytest
from conftest import HEIGHT, RHO, WIDTH

import dda_fenicsx as dda
from dda_fenicsx.dynamics import DynamicAnalysis, settle_on_incline

G = 9.81


def incline(rock, slope_deg, phi_deg, *, fixed_base_top=False):
    """A block on a base, the incline modelled by rotating gravity into the base's frame.

    The block first settles statically under the normal component of its weight, so
    the dynamic run starts at rest from an equilibrium normal stress state.
    """
    model = dda.geometry.block_on_base(
        block_width=WIDTH, block_height=HEIGHT, base_width=4.0, base_height=0.5, mesh_size=0.1
    ).to_model()
    model.body("base", rock, fixed=["base_bottom", "base_top"] if fixed_base_top else "base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=phi_deg))
    static = settle_on_incline(model, slope_deg, gravity=G)
    return model, static


def block_dofs(model, run):
    nodes = model.body_nodes("block")
    return run.topology.dof_of_node[nodes]


@pytest.fixture(scope="module")
def stiff_rock():
    return dda.Elastic(E=5e10, nu=0.25, density=RHO)


def test_sliding_block_follows_the_rigid_solution_with_shi(stiff_rock):
    """d(t) = g (sin a - cos a tan phi) t^2 / 2 for a stiff block (Shi's (1/2, 1))."""
    model, static = incline(stiff_rock, 30.0, 20.0)
    run = DynamicAnalysis(model, 2e-3, newmark="shi", initial=static, verbose=False)
    dofs = block_dofs(model, run)
    start = run.displacement.x.array[2 * dofs].mean()
    rows = [(r.time, r.displacement.x.array[2 * dofs].mean() - start) for r in run.steps(150)]
    t, travel = np.array(rows).T
    a = G * (np.sin(np.radians(30)) - np.cos(np.radians(30)) * np.tan(np.radians(20)))
    reference = 0.5 * a * t**2
    assert abs(travel[-1] - reference[-1]) <= 0.005 * reference[-1]
    fitted = 2 * np.polyfit(t[t > 0.05], travel[t > 0.05], 2)[0]
    assert fitted == pytest.approx(a, rel=1e-3)
    last = run.results[-1]
    assert last.contacts.states()["slip"] == len(last.contacts)
    # energy: what gravity supplied went into kinetic energy and friction
    energy = last.energy
    assert abs(energy["balance_error"]) <= 1e-3
    assert energy["friction_dissipation"] > 0


def test_frictionless_sliding_is_exact_with_the_contact_stabilized_scheme(stiff_rock):
    model, static = incline(stiff_rock, 30.0, 0.0, fixed_base_top=True)
    run = DynamicAnalysis(model, 2e-3, newmark="contact-stabilized", initial=static, verbose=False)
    block = model.body_tag("block")
    weight_normal = RHO * WIDTH * HEIGHT * G * np.cos(np.radians(30))
    normal = [r.contacts.force_on(block)[1] for r in run.steps(100)]
    np.testing.assert_allclose(normal, weight_normal, rtol=1e-8)
    assert abs(run.results[-1].energy["balance_error"]) <= 1e-9


def test_stick_case_does_not_creep(stiff_rock):
    model, static = incline(stiff_rock, 15.0, 30.0)
    run = DynamicAnalysis(model, 2e-3, newmark="shi", initial=static, verbose=False)
    block = model.body_tag("block")
    results = run.run(300)
    slip_100 = np.mean(results[99].contacts.accumulated_slip)
    slip_300 = np.mean(results[-1].contacts.accumulated_slip)
    assert abs(slip_300 - slip_100) <= 1e-9 * WIDTH
    weight_normal = RHO * WIDTH * HEIGHT * G * np.cos(np.radians(15))
    normal = np.mean([r.contacts.force_on(block)[1] for r in results[-100:]])
    assert normal == pytest.approx(weight_normal, rel=1e-6)


def test_a_step_that_moves_too_far_is_halved(stiff_rock, capsys):
    model, static = incline(stiff_rock, 30.0, 20.0)
    run = DynamicAnalysis(
        model,
        0.02,
        newmark="shi",
        initial=static,
        search_distance=0.004,
        max_halvings=4,
        progress_every=0,
    )
    results = run.run(12)
    steps = np.diff([0.0] + [r.time for r in results])
    assert steps.min() < 0.02  # some steps were halved ...
    assert results[-1].time == pytest.approx(12 * 0.02)  # ... and the run reached its end
    assert "further than the contact search distance" in capsys.readouterr().out


def test_dynamic_input_errors(rock):
    model = dda.geometry.block_on_base().to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    with pytest.raises(ValueError, match="time step dt"):
        DynamicAnalysis(model, 0.0)
    with pytest.raises(ValueError, match="unknown Newmark scheme"):
        DynamicAnalysis(model, 1e-3, newmark="leapfrog")
    with pytest.raises(ValueError, match="not unconditionally stable"):
        DynamicAnalysis(model, 1e-3, newmark=(0.1, 0.5))
    weightless = dda.geometry.block_on_base().to_model()
    weightless.body("base", dda.Elastic(E=1e9, nu=0.2), fixed="base_bottom")
    weightless.body("block", dda.Elastic(E=1e9, nu=0.2))
    weightless.joint("block", "base", dda.Joint(friction_angle=30.0))
    with pytest.raises(ValueError, match="no density"):
        DynamicAnalysis(weightless, 1e-3)


def _free_vibration(scheme, steps=1000):
    """A frictionless block, settled under its weight, then pressed by 1.5 x its weight.

    It vibrates on its base, and the contact never opens.
    """
    rock = dda.Elastic(E=1e9, nu=0.25, density=RHO)
    model = dda.geometry.block_on_base(
        block_width=WIDTH, block_height=HEIGHT, base_width=3.0, base_height=1.0, mesh_size=0.2
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=0.0))
    model.gravity((0.0, -G))
    static = dda.StaticAnalysis(model, verbose=False)
    static.run([1.0])
    model.gravity((0.0, -1.5 * G))
    run = DynamicAnalysis(model, 1e-4, newmark=scheme, initial=static, verbose=False)
    block = model.body_tag("block")
    rows = []
    for r in run.steps(steps):
        e = r.energy
        total = e["kinetic"] + e["strain"] - e["external_work"] - e["contact_work"]
        rows.append((e["kinetic"], total, r.contacts.force_on(block)[1], r.contacts.states()))
    kinetic, total, normal, states = zip(*rows, strict=True)
    return np.array(kinetic), np.array(total), np.array(normal), states


@pytest.mark.parametrize("scheme", ["average-acceleration", "contact-stabilized"])
def test_free_vibration_conserves_energy(scheme):
    """Total energy within 1 % over 1000 steps."""
    kinetic, total, normal, states = _free_vibration(scheme)
    assert all(s["open"] == 0 for s in states) and normal.min() > 0  # never opens
    assert np.abs(total).max() <= 0.01 * kinetic.max()
    # the vibration keeps its amplitude (no numerical damping)
    assert kinetic[-300:].max() >= 0.9 * kinetic.max()


def test_shi_scheme_damps_the_free_vibration():
    kinetic, total, normal, states = _free_vibration("shi")
    assert kinetic[-300:].max() <= 0.5 * kinetic.max()
    assert np.abs(total).max() > 0.1 * kinetic.max()  # energy is lost to numerical damping


@pytest.mark.parametrize("scheme", ["average-acceleration", "contact-stabilized"])
def test_energy_conserving_schemes_slide_steadily_without_elastic_coupling(scheme):
    """Frictional sliding of a block without Poisson coupling (nu = 0) on a rigid base.

    Both energy-conserving schemes keep the normal force within 10 % of W cos(alpha).
    (With nu = 0.25 or an elastic base the normal force of both oscillates and grows:
    see README, Known limits.)
    """
    rock = dda.Elastic(E=5e10, nu=0.0, density=RHO)
    model, static = incline(rock, 30.0, 20.0, fixed_base_top=True)
    run = DynamicAnalysis(model, 1e-3, newmark=scheme, initial=static, verbose=False)
    block = model.body_tag("block")
    normal = np.array([r.contacts.force_on(block)[1] for r in run.steps(300)])
    ratio = normal[-100:] / (RHO * WIDTH * HEIGHT * G * np.cos(np.radians(30.0)))
    assert 0.9 <= ratio.min() <= ratio.max() <= 1.1


def test_soft_block_rocking_is_converged_in_the_time_step(rock):
    """The growing normal-force oscillation of the soft block is physical, not numerical.

    E = 1 GPa, nu = 0.25 block sliding on an elastic base: with the
    contact-stabilized scheme, halving the time step gives about the same normal force
    at the same physical time, and it has grown well beyond the +/-10 % band: a
    friction-induced vibration of the model (README, Known limits).
    """
    weight_normal = RHO * WIDTH * HEIGHT * G * np.cos(np.radians(30.0))
    at_time = 0.021
    ratios = []
    for dt in (5e-4, 2.5e-4):
        model, static = incline(rock, 30.0, 20.0)
        run = DynamicAnalysis(
            model, dt, newmark="contact-stabilized", initial=static, verbose=False
        )
        block = model.body_tag("block")
        rows = [(r.time, r.contacts.force_on(block)[1]) for r in run.steps(duration=at_time + dt)]
        t, normal = np.array(rows).T
        ratios.append(float(np.interp(at_time, t, normal)) / weight_normal)
    assert min(ratios) > 1.2  # grown beyond the band, with both time steps
    assert abs(ratios[0] - ratios[1]) < 0.15  # the same at the same physical time
