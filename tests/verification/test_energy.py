"""The energy diagnostic of dynamic analyses: a reference that cannot vanish, supports' work."""

import math

import numpy as np
import pytest

import dda_fenicsx as dda

RHO, G = 2600.0, 9.81


def test_a_stack_started_from_rest_reads_no_false_balance_error():
    """At rest every energy is round-off: the relative error must not divide round-off by it."""
    model = dda.geometry.stack(3, width=0.4, height=0.2, mesh_size=0.4, conforming=False)
    model = model.to_model()
    rock = dda.Elastic(E=1e10, nu=0.2, density=2000.0)
    for name in model.bodies:
        model.body(name, rock, kind="rigid", fixed="base_bottom" if name == "base" else None)
    model.default_joint = dda.Joint(friction_angle=30.0)
    model.gravity((0.0, -G))
    run = dda.DynamicAnalysis(model, 1e-3, newmark="shi", verbose=False, search_distance=0.05)
    for result in run.steps(3):
        energy = result.energy
        print(
            f"step {result.increment}: balance error {energy['balance_error']:.1e} "
            f"({energy['balance_error_absolute']:.1e} J/m)"
        )
        assert abs(energy["balance_error"]) <= 1e-9
        assert abs(energy["balance_error_absolute"]) <= 1e-9  # J per unit thickness


def shaken_base(scheme: str, motion, steps: int = 120) -> list[dict[str, float]]:
    """A block resting on an elastic base whose bottom is moved horizontally by ``motion``."""
    model = dda.geometry.block_on_base(
        block_width=0.8, block_height=0.4, base_width=2.0, base_height=0.5, mesh_size=0.2
    ).to_model()
    rock = dda.Elastic(E=1e9, nu=0.25, density=RHO)
    model.body("base", rock)
    model.body("block", rock)
    model.fix("base_bottom", (1,))
    model.prescribe("base_bottom", (1e-3, None))  # ux = 1 mm times the load factor
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    model.gravity((0.0, -G))
    static = dda.StaticAnalysis(model, verbose=False)
    static.run([0.0])
    run = dda.DynamicAnalysis(
        model, 1e-3, newmark=scheme, load_factor=motion, initial=static, verbose=False
    )
    return [result.energy for result in run.steps(steps)]


OMEGA = 2 * math.pi * 5.0


def smooth(t: float) -> float:
    return 0.5 * (1.0 - math.cos(OMEGA * t))


def sine(t: float) -> float:
    return math.sin(OMEGA * t)


@pytest.mark.parametrize(
    ("scheme", "motion"),
    [
        ("contact-stabilized", smooth),
        ("contact-stabilized", sine),
        ("average-acceleration", smooth),
    ],
)
def test_the_work_of_a_shaken_base_closes_the_balance(scheme, motion):
    energies = shaken_base(scheme, motion)
    worst = max(abs(e["balance_error"]) for e in energies)
    worst_absolute = max(abs(e["balance_error_absolute"]) for e in energies)
    last = energies[-1]
    print(
        f"{scheme}, {motion.__name__} input: worst balance error {worst:.1e} "
        f"({worst_absolute:.1e} J/m); support work {last['support_work']:.3e} J/m, "
        f"kinetic {last['kinetic']:.3e} J/m"
    )
    assert last["support_work"] > 0  # the shaking does work on the model
    assert worst <= 1e-6
    # also against the work of the supports alone (not only the m g L floor)
    assert worst_absolute <= 1e-6 * max(abs(e["support_work"]) for e in energies)


def test_balance_reference_includes_every_work():
    """The relative error is the absolute one over a reference no smaller than any energy."""
    energies = shaken_base("contact-stabilized", sine, steps=30)
    checked = 0
    for e in energies:
        if e["balance_error"] != 0.0:
            reference = e["balance_error_absolute"] / e["balance_error"]
            assert reference >= max(e["kinetic"], abs(e["support_work"]), abs(e["strain"]))
            checked += 1
    assert checked > 0, "every balance error was exactly 0: the reference went unchecked"
    assert np.isfinite([e["balance_error"] for e in energies]).all()
