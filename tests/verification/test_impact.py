"""Impacts in dynamics: a block dropped on a base, then lifted.

The contact-stabilized scheme (Deuflhard, Krause & Ertel 2008) projects the predicted
position onto the admissible set. Its velocity is corrected with the projection (and at
the pairs closed at the end of the step), so a block that lands stops there, the energy
of the impact is booked as ``impact_dissipation`` and the balance closes. The schemes
without a predictor (Shi's (1/2, 1) and the average acceleration (1/4, 1/2)) bounce,
with a restitution that depends on where the impact falls within the step (README).
"""

import numpy as np
import pytest

import dda_fenicsx as dda

# the dropped block starts beyond the search distance of the base: that warning is expected
pytestmark = pytest.mark.filterwarnings("ignore:the joint between:UserWarning")

RHO, G = 2600.0, 9.81
WIDTH, HEIGHT = 0.8, 0.4
MASS = RHO * WIDTH * HEIGHT
BLOCK = dda.Elastic(E=5e10, nu=0.25, density=RHO)


def drop_model(height: float, base: str = "rigid", lift: float | None = None):
    """A rigid block ``height`` above a base (rigid or elastic FE), fixed at its bottom.

    With ``lift``, a traction on the block's top pulls it up with ``lift`` times its
    weight once the load factor is 1.
    """
    layout = dda.geometry.rectangles(
        [("base", 0.0, 0.0, 1.6, 0.4), ("block", 0.4, 0.4 + height, WIDTH, HEIGHT)],
        mesh_size={"base": 0.4 if base == "rigid" else 0.1, "block": 0.4},
    )
    model = layout.to_model()
    base_rock = dda.Elastic(E=5e10 if base == "rigid" else 2e9, nu=0.25, density=RHO)
    model.body("base", base_rock, kind="rigid" if base == "rigid" else "fe", fixed="base_bottom")
    model.body("block", BLOCK, kind="rigid")
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    model.gravity((0.0, -G))
    if lift is not None:
        model.traction("block_top", (0.0, lift * MASS * G / WIDTH))
    return model


def block_velocity(run) -> np.ndarray:
    """Velocity (vx, vy) of the block's centroid (its nodal velocity field at the centroid)."""
    velocity = run.results[-1].velocity.x.array.reshape(-1, 2)
    dofs = run.topology.dof_of_node[run.model.body_nodes("block")]
    return velocity[dofs].mean(axis=0)


def fall_steps(height: float, dt: float) -> int:
    return int(np.ceil(np.sqrt(2 * height / G) / dt))


@pytest.mark.parametrize("height", [0.02, 0.0311])
def test_a_block_dropped_on_a_rigid_base_stops_and_books_the_impact(height):
    dt = 1e-3
    model = drop_model(height)
    run = dda.DynamicAnalysis(
        model, dt, newmark="contact-stabilized", search_distance=0.01, verbose=False
    )
    landed = None
    for result in run.steps(fall_steps(height, dt) + 30):
        if landed is None and result.contacts.states()["open"] < len(result.contacts):
            landed = result.increment
        if landed is not None:  # from the first contact step on, the block rests
            assert np.abs(block_velocity(run)).max() <= 1e-9
            assert result.energy["kinetic"] <= 1e-12 * MASS * G * height
    assert landed is not None
    energy = run.results[-1].energy
    mgh = MASS * G * height
    print(
        f"drop h = {height} m: impact dissipation / m g h = "
        f"{energy['impact_dissipation'] / mgh:.6f}, balance error "
        f"{energy['balance_error_absolute'] / mgh:.1e} m g h"
    )
    assert energy["impact_dissipation"] == pytest.approx(mgh, rel=0.01)
    assert abs(energy["balance_error_absolute"]) <= 1e-6 * mgh
    assert abs(run.generalized_dofs("block")[1] + height) <= 1e-9  # on the base


def test_a_block_dropped_on_an_elastic_base_moves_with_it():
    """On an elastic base the block follows the base's vibration, which can throw it up.

    After the first contact its speed stays within the speed of the base's surface (the
    elastic vibration), never the impact speed kept in the velocity, and the balance closes.
    """
    height, dt = 0.02, 1e-3
    model = drop_model(height, base="fe")
    run = dda.DynamicAnalysis(
        model, dt, newmark="contact-stabilized", search_distance=0.01, verbose=False
    )
    base_dofs = run.topology.dof_of_node[model.body_nodes("base")]
    landed, block_speed, base_speed = None, 0.0, 0.0
    for result in run.steps(fall_steps(height, dt) + 40):
        if landed is None and result.contacts.states()["open"] < len(result.contacts):
            landed = result.increment
            impact_speed = np.sqrt(2 * G * height)
        elif landed is not None:
            velocity = result.velocity.x.array.reshape(-1, 2)
            block_speed = max(block_speed, float(np.abs(block_velocity(run)[1])))
            base_speed = max(base_speed, float(np.abs(velocity[base_dofs, 1]).max()))
    mgh = MASS * G * height
    energy = run.results[-1].energy
    print(
        f"elastic base: block speed {block_speed:.3f} m/s after the impact at "
        f"{impact_speed:.3f} m/s, base surface {base_speed:.3f} m/s, impact dissipation "
        f"{energy['impact_dissipation'] / mgh:.3f} m g h"
    )
    assert landed is not None
    assert block_speed <= base_speed
    assert energy["impact_dissipation"] > 0
    assert abs(energy["balance_error_absolute"]) <= 1e-6 * mgh


def rise(run, steps: int) -> np.ndarray:
    """The block's height change over ``steps`` steps from now."""
    start = run.generalized_dofs("block")[1]
    return np.array([run.generalized_dofs("block")[1] - start for _ in run.steps(steps)])


def test_a_landed_block_lifts_like_a_block_lifted_from_rest():
    """Drop, rest, then a net upward force of one weight: the rise is g t^2 / 2 in both."""
    height, dt, lifted_at = 0.02, 1e-3, 0.1

    def lift_after(t: float) -> float:
        return 0.0 if t <= lifted_at + 1e-12 else 1.0

    rises = []
    for start_height in (height, 0.0):
        model = drop_model(start_height, lift=2.0)  # traction 2 W up, weight W down
        run = dda.DynamicAnalysis(
            model,
            dt,
            newmark="contact-stabilized",
            load_factor=lift_after,
            search_distance=0.01,
            verbose=False,
        )
        run.run(round(lifted_at / dt))
        rises.append(rise(run, 40))
    dropped, from_rest = rises
    t = dt * np.arange(1, 41)
    print(f"rise after 40 ms: dropped {dropped[-1]:.6e} m, from rest {from_rest[-1]:.6e} m")
    assert dropped[-1] == pytest.approx(from_rest[-1], rel=0.01)
    # the load jumps at the start of the first lifting step; the trapezoidal mean load of
    # that step is one weight up, which gravity balances: the lift starts one step later
    assert from_rest[-1] == pytest.approx(0.5 * G * (t[-1] - dt) ** 2, rel=1e-6)


@pytest.mark.parametrize(
    ("scheme", "lowest", "highest"), [("shi", 0.2, 1.0), ("average-acceleration", 0.5, 3.0)]
)
def test_schemes_without_the_predictor_bounce(scheme, lowest, highest):
    """Shi's and the average-acceleration scheme bounce (documented in the README).

    The restitution (rebound speed / impact speed) depends on where in the step the block
    reaches the base: measured 0.26-0.94 (Shi) and 0.69-2.5 (average acceleration, which
    can gain energy at an impact) over these four drop heights.
    """
    dt = 1e-3
    restitution = []
    for height in (0.0123, 0.02, 0.0311, 0.05):
        run = dda.DynamicAnalysis(
            drop_model(height), dt, newmark=scheme, search_distance=0.01, verbose=False
        )
        speeds = [block_velocity(run)[1] for _ in run.steps(fall_steps(height, dt) + 30)]
        restitution.append(max(speeds) / -min(speeds))
    print(f"{scheme}: restitution {np.round(restitution, 3).tolist()}")
    assert lowest <= min(restitution) and max(restitution) <= highest


def test_a_traction_defined_after_the_initial_analysis_acts():
    """Settle statically, then add a lift of two weights: the block rises at g."""
    model = drop_model(0.0)
    static = dda.StaticAnalysis(model, verbose=False, search_distance=0.01)
    static.run([1.0])
    model.traction("block_top", (0.0, 2.0 * MASS * G / WIDTH))
    dt = 1e-3
    run = dda.DynamicAnalysis(
        model, dt, newmark="contact-stabilized", initial=static, search_distance=0.01, verbose=False
    )
    lifted = rise(run, 20)
    assert lifted[-1] == pytest.approx(0.5 * G * (20 * dt) ** 2, rel=1e-6)
