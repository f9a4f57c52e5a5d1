"""Static analysis: block on block and the pull ramp."""

import numpy as np
import pytest
from conftest import HEIGHT, PHI, WEIGHT, WIDTH, friction_strength

import dda_fenicsx as dda

RAMP = np.concatenate([np.linspace(0.1, 0.9, 5), [0.97, 0.995, 1.005, 1.05]])


@pytest.mark.parametrize("conforming", [True, False], ids=["conforming", "non-matching"])
def test_block_on_block_carries_its_weight(block_on_base, conforming):
    model = block_on_base(dda.Joint(friction_angle=35.0), conforming=conforming)
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    contacts = result.contacts
    assert abs(contacts.normal_force.sum() - WEIGHT) <= 1e-8 * WEIGHT
    assert abs(contacts.shear_force.sum()) <= 1e-10 * WEIGHT
    assert contacts.states() == {"open": 0, "stick": len(contacts), "slip": 0}
    # the base's support carries the weight of both bodies (base 3 m x 1 m)
    base_support = result.reaction[1::2].sum()
    assert base_support == pytest.approx(WEIGHT * (1.0 + 3.0 / (WIDTH * HEIGHT)), rel=1e-8)


def _pull(block_on_base, joint, conforming):
    strength = joint.cohesion * WIDTH + friction_strength()
    model = block_on_base(joint, conforming=conforming)
    model.traction("block_left", (strength / HEIGHT, 0.0))  # P = strength at load factor 1
    run = dda.StaticAnalysis(model, verbose=False)
    block = model.body_tag("block")
    results = run.run(RAMP)
    return strength, run, results, block


JOINTS = {
    "c=0": dda.Joint(friction_angle=PHI),
    "ductile": dda.Joint(
        friction_angle=PHI,
        cohesion=4e3,
        tensile_strength=4e3,
        residual_cohesion=4e3,
        residual_tensile_strength=4e3,
    ),
}


@pytest.mark.parametrize("conforming", [True, False], ids=["conforming", "non-matching"])
@pytest.mark.parametrize("name", sorted(JOINTS))
def test_pull_ramp_sticks_then_slides_at_the_strength(block_on_base, name, conforming):
    strength, run, results, block = _pull(block_on_base, JOINTS[name], conforming)
    # static equilibrium at every accepted increment: total shear = P
    for result in results:
        pull = result.load_factor * strength
        shear = -result.contacts.force_on(block)[0]
        assert abs(shear - pull) <= 1e-8 * pull
        assert result.contacts.force_on(block)[1] == pytest.approx(WEIGHT, rel=1e-8)
    # partial slip before gross sliding is reported (edge pairs slip first)
    partial = [r for r in results if 0 < r.contacts.states()["slip"] < len(r.contacts)]
    assert partial, "no partial slip reported below the strength"
    # gross sliding begins within 1 % of c l + W tan(phi), as a named limit
    limit = run.limit
    assert limit is not None
    assert 0.99 <= limit.last_accepted < limit.load_factor <= 1.01
    assert limit.message.startswith(f"equilibrium lost at load factor {limit.load_factor:.6g}")
    assert ("base", "block", "slides") in limit.interfaces
    # no increment past the limit was accepted; the earlier ones are kept
    assert max(r.load_factor for r in results) == limit.last_accepted
    assert run.results == results


def test_gross_sliding_slips_every_pair(block_on_base):
    strength, run, results, block = _pull(block_on_base, JOINTS["c=0"], True)
    message = run.limit.message
    count = len(results[-1].contacts)
    assert f"({count} of {count} pairs)" in message


def test_stick_phase_has_no_relative_tangential_displacement(block_on_base):
    strength, run, results, block = _pull(block_on_base, JOINTS["ductile"], True)
    first = results[0]
    assert first.contacts.states()["slip"] == 0
    stick = first.contacts.state == dda.PairState.STICK
    # zero to round-off: 1e-12 m against elastic displacements of order 1e-6 m
    assert np.abs(first.contacts.slip[stick]).max() <= 1e-12 * WIDTH


def test_brittle_joint_debonds_then_carries_friction(block_on_base):
    """Displacement control: peak below c l + W tan(phi), then W tan(phi) within 1 %."""
    cohesion = 4e3
    joint = dda.Joint(friction_angle=PHI, cohesion=cohesion, tensile_strength=cohesion)
    model = block_on_base(joint)
    model.prescribe("block_left", (1e-4, None))
    run = dda.StaticAnalysis(model, verbose=False)
    block = model.body_tag("block")
    shear = np.array([-r.contacts.force_on(block)[0] for r in run.steps(np.linspace(0.05, 1, 20))])
    peak, residual = shear.max(), shear[-3:].mean()
    assert friction_strength() < peak <= cohesion * WIDTH + friction_strength() * (1 + 1e-9)
    assert abs(residual - friction_strength()) <= 0.01 * friction_strength()
    assert run.results[-1].contacts.states()["slip"] == len(run.results[-1].contacts)
    # the reaction at the prescribed face balances the interface shear
    left_face = run.fixed[np.isin(run.fixed, _face_dofs(model, "block_left"))]
    assert run.results[-1].reaction_on(left_face)[0] == pytest.approx(shear[-1], rel=1e-8)


def _face_dofs(model, boundary):
    from dolfinx import fem

    facets = model.facet_tags.find(model.boundary_tag(boundary))
    return fem.locate_dofs_topological(model.function_space.sub(0), 1, facets)


def test_warm_start_reuses_the_previous_basis(block_on_base):
    strength, run, results, block = _pull(block_on_base, JOINTS["c=0"], True)
    assert run.state.basis, "no basis carried to the next increment"
    # increments with an unchanged contact state need no pivots from the warm basis
    assert min(r.pivots for r in results[1:]) == 0


def test_brittle_joint_under_load_control_fails_progressively(block_on_base):
    """Debonding pairs shed load to their neighbours at constant load.

    The run stops only when no equilibrium is left, with every pair slipping.
    """
    cohesion = 5e3
    joint = dda.Joint(friction_angle=PHI, cohesion=cohesion)  # residual cohesion 0
    strength = cohesion * WIDTH + friction_strength()
    model = block_on_base(joint)
    model.traction("block_left", (strength / HEIGHT, 0.0))
    run = dda.StaticAnalysis(model, verbose=False)
    results = run.run(np.linspace(0.1, 1.0, 10))
    count = len(results[-1].contacts)
    assert f"({count} of {count} pairs)" in run.limit.message
    # the peak lies between the residual strength W tan(phi) and the peak c l + W tan(phi)
    assert friction_strength() < run.limit.last_accepted * strength < strength
    debonded = [r for r in results if 0 < r.contacts.states()["slip"] < count]
    assert debonded, "no progressive debonding was seen"


def test_voussoir_arch_stands_on_its_base():
    """An arch of elastic voussoirs with frictional radial joints carries its weight."""
    layout = dda.geometry.voussoir_arch(n_voussoirs=7, mesh_size=0.15)
    model = layout.to_model()
    rock = dda.Elastic(E=1e9, nu=0.2, density=2500.0)
    for body in layout.bodies:
        model.body(body, rock, fixed="base_side0" if body == "base" else None)
    for a, b, _ in layout.info["interfaces"]:
        model.joint(a, b, dda.Joint(friction_angle=35.0))
    model.gravity((0.0, -9.81))
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    weight = 2500.0 * 9.81 * sum(layout.info["areas"][f"voussoir{i}"] for i in range(7))
    force = result.contacts.force_on(model.body_tag("base"))
    assert force[1] == pytest.approx(-weight, rel=1e-8)
    assert abs(force[0]) <= 1e-8 * weight
