"""Rayleigh damping of dynamic analyses: input, coefficients, decay, energy, a sliding block."""

import math

import numpy as np
import pytest

import dda_fenicsx as dda
from dda_fenicsx.dynamics import DynamicAnalysis, settle_on_incline

RHO, G = 2600.0, 9.81


# -- input and coefficients ------------------------------------------------------------
@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"ratio": -0.01, "frequency": 100.0}, "damping ratio must be >= 0"),
        ({"ratio": math.nan, "frequency": 100.0}, "damping ratio"),
        ({"ratio": 0.05, "frequency": 0.0}, "damping frequency"),
        ({"ratio": 0.05, "frequency": -5.0}, "damping frequency"),
        ({"ratio": 0.05, "frequency": 100.0, "kind": "rayleigh"}, "needs upper_frequency"),
        (
            {"ratio": 0.05, "frequency": 100.0, "kind": "rayleigh", "upper_frequency": 50.0},
            "must be above frequency",
        ),
        ({"ratio": 0.05, "frequency": 100.0, "kind": "viscous"}, "damping kind"),
    ],
)
def test_rayleigh_damping_rejects_bad_input(arguments, message):
    with pytest.raises(ValueError, match=message):
        dda.RayleighDamping(**arguments)


def test_rayleigh_coefficients_follow_the_formulas():
    zeta, f1, f2 = 0.05, 104.0, 400.0
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    stiffness = dda.RayleighDamping(ratio=zeta, frequency=f1)
    assert stiffness.kind == "stiffness"  # the default
    assert stiffness.coefficients == pytest.approx((0.0, 2 * zeta / w1), rel=1e-14)
    mass = dda.RayleighDamping(ratio=zeta, frequency=f1, kind="mass")
    assert mass.coefficients == pytest.approx((2 * zeta * w1, 0.0), rel=1e-14)
    both = dda.RayleighDamping(ratio=zeta, frequency=f1, kind="rayleigh", upper_frequency=f2)
    a_m, a_k = both.coefficients
    assert a_m == pytest.approx(2 * zeta * w1 * w2 / (w1 + w2), rel=1e-14)
    assert a_k == pytest.approx(2 * zeta / (w1 + w2), rel=1e-14)
    for damping in (stiffness, mass, both):  # zeta(omega) = a_M / (2 omega) + a_K omega / 2
        a_m, a_k = damping.coefficients
        assert a_m / (2 * w1) + a_k * w1 / 2 == pytest.approx(zeta, rel=1e-14)
    assert a_m / (2 * w2) + a_k * w2 / 2 == pytest.approx(zeta, rel=1e-14)  # rayleigh at f2
    assert dda.RayleighDamping(ratio=0.0, frequency=f1).coefficients == (0.0, 0.0)
    assert dda.RayleighDamping(ratio=zeta, frequency=f1, bodies="block").bodies == ("block",)


def column(scaled: bool = True) -> dda.Model:
    """A 1 m x 1 m elastic column fixed at its bottom, under gravity times the load factor."""
    model = dda.geometry.rectangles([("column", 0.0, 0.0, 1.0, 1.0)], 0.25).to_model()
    model.body("column", dda.Elastic(E=1e9, nu=0.25, density=RHO), fixed="column_bottom")
    model.gravity((0.0, -G), scaled=scaled)
    return model


def test_dynamic_analysis_rejects_a_damping_that_is_not_rayleigh_damping():
    for damping in ([0.05], 0.05, "stiffness"):
        with pytest.raises(TypeError, match="RayleighDamping"):
            DynamicAnalysis(column(), 1e-4, damping=damping, verbose=False)


# -- damped free vibration ---------------------------------------------------------------
def free_vibration(scheme: str, damping: dda.RayleighDamping, steps: int = 150):
    """The column released under gravity switched on after t = 0: axial free vibration.

    The load factor is 0 at t = 0 and 1 after, so the start (at rest, unloaded) is an
    equilibrium and the load jumps within the first step. Returns the times, the column's
    mean vertical displacement and the energies.
    """
    model = column()
    run = DynamicAnalysis(
        model,
        1.6e-4,
        newmark=scheme,
        load_factor=lambda t: 1.0 if t > 0 else 0.0,
        damping=damping,
        verbose=False,
    )
    dofs = run.topology.dof_of_node[model.body_nodes("column")]
    rows, energies = [], []
    for result in run.steps(steps):
        rows.append((result.time, result.displacement.x.array[2 * dofs + 1].mean()))
        energies.append(result.energy)
    t, y = np.array(rows).T
    return t, y, energies


def decay(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Decay rate (1/s) of the half peak-to-peak amplitudes, and the frequency (Hz)."""
    slope = np.diff(y)
    extrema = np.flatnonzero(np.sign(slope[1:]) != np.sign(slope[:-1])) + 1
    amplitude = np.abs(np.diff(y[extrema])) / 2
    middle = 0.5 * (t[extrema][1:] + t[extrema][:-1])
    rate = -np.polyfit(middle, np.log(amplitude), 1)[0]
    return float(rate), float(1.0 / (2.0 * np.diff(t[extrema]).mean()))


@pytest.mark.parametrize("kind", ["stiffness", "mass"])
@pytest.mark.parametrize("scheme", ["contact-stabilized", "average-acceleration"])
def test_damped_free_vibration_decays_as_exp_minus_zeta_omega_t(scheme, kind):
    """The axial mode decays at zeta(omega) omega, and the energy balance closes.

    The first axial mode dominates the response (about 160 Hz; the higher modes, excited
    less, are damped faster by stiffness-proportional damping, and as fast by
    mass-proportional damping). Measured: within 1 % of
    a_M / 2 + a_K omega^2 / 2 with omega of the zero crossings, for both schemes.
    """
    damping = dda.RayleighDamping(ratio=0.05, frequency=150.0, kind=kind)
    t, y, energies = free_vibration(scheme, damping)
    rate, frequency = decay(t, y)
    a_m, a_k = damping.coefficients
    omega = 2 * math.pi * frequency
    expected = a_m / 2 + a_k * omega**2 / 2
    print(
        f"{scheme}, {kind}: f = {frequency:.1f} Hz, decay {rate:.2f} 1/s (expected {expected:.2f})"
    )
    assert 140.0 < frequency < 180.0
    assert rate == pytest.approx(expected, rel=0.05)
    assert max(abs(e["balance_error"]) for e in energies) <= 1e-9
    assert energies[-1]["viscous_dissipation"] > 0
    assert all(
        b["viscous_dissipation"] >= a["viscous_dissipation"]
        for a, b in zip(energies, energies[1:], strict=False)
    )


def test_zero_damping_ratio_is_the_undamped_vibration():
    t, y, energies = free_vibration("contact-stabilized", dda.RayleighDamping(0.0, 150.0))
    rate, _ = decay(t, y)
    assert abs(rate) < 1.0  # 1/s, against 55 1/s with 5 % damping
    assert all(e["viscous_dissipation"] == 0.0 for e in energies)
    assert max(abs(e["balance_error"]) for e in energies) <= 1e-9


@pytest.mark.parametrize("scheme", ["contact-stabilized", "average-acceleration"])
def test_damped_block_pressed_on_its_base_closes_the_energy_balance(scheme):
    """A frictionless block on an elastic base, pressed by a sudden extra load of W / 2.

    The traction on the block's top is scaled by the load factor, 0 at t = 0 (the block
    settled under its weight) and 1 after; the contact stays closed while the block
    vibrates on the base. With 5 % stiffness-proportional damping at 150 Hz the energy
    balance closes with the viscous dissipation, and the oscillation of the normal force
    decays.
    """
    width, height = 1.0, 0.5
    weight = RHO * G * width * height
    model = dda.geometry.block_on_base(
        block_width=width, block_height=height, base_width=3.0, base_height=1.0, mesh_size=0.2
    ).to_model()
    rock = dda.Elastic(E=1e9, nu=0.25, density=RHO)
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=0.0))
    model.gravity((0.0, -G))
    model.traction("block_top", (0.0, -0.5 * weight / width))  # scaled by the load factor
    static = dda.StaticAnalysis(model, verbose=False)
    static.run([0.0])
    run = DynamicAnalysis(
        model,
        1e-4,
        newmark=scheme,
        initial=static,
        load_factor=lambda t: 1.0 if t > 0 else 0.0,
        damping=dda.RayleighDamping(ratio=0.05, frequency=150.0),
        verbose=False,
    )
    block = model.body_tag("block")
    rows = [
        (r.contacts.force_on(block)[1], r.contacts.states()["open"], r.energy)
        for r in run.steps(200)
    ]
    normal = np.array([row[0] for row in rows]) / weight
    assert max(row[1] for row in rows) == 0  # never opens
    assert max(abs(row[2]["balance_error"]) for row in rows) <= 1e-9
    assert rows[-1][2]["viscous_dissipation"] > 0
    swing = np.abs(normal - 1.5)  # about the new equilibrium, N = 1.5 W
    print(
        f"{scheme}: swing of N / W {swing[:50].max():.3f} -> {swing[-50:].max():.3f}, "
        f"balance error {max(abs(row[2]['balance_error']) for row in rows):.1e}"
    )
    assert swing[-50:].max() < 0.5 * swing[:50].max()  # decays
    assert abs(normal[-50:].mean() - 1.5) < 0.1


# -- the soft sliding block --------------------------------------------------------------
def soft_slide(damping, duration: float):
    """The 1 GPa block sliding down a 30 deg incline (phi = 20 deg) on an elastic base."""
    rock = dda.Elastic(E=1e9, nu=0.25, density=RHO)
    model = dda.geometry.block_on_base(
        block_width=1.0, block_height=0.5, base_width=4.0, base_height=0.5, mesh_size=0.1
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=20.0))
    settled = settle_on_incline(model, 30.0, gravity=G)
    run = DynamicAnalysis(
        model, 1e-3, newmark="contact-stabilized", initial=settled, damping=damping, verbose=False
    )
    block = model.body_tag("block")
    rows = [(r.time, r.contacts.force_on(block)[1]) for r in run.steps(duration=duration)]
    t, normal = np.array(rows).T
    weight_normal = RHO * G * 1.0 * 0.5 * math.cos(math.radians(30.0))
    return t, normal / weight_normal, run.results[-1].energy


def test_damping_keeps_the_sliding_soft_block_steady():
    """Damping keeps N within 10 % of W cos(alpha); undamped, the rocking grows out of it.

    5 % stiffness-proportional damping at 104 Hz (the block's first rocking mode, tied to
    the base), contact-stabilized, dt = 1e-3: N / (W cos alpha) in [0.944, 1.056] after
    0.2 s (measured). Undamped, the rocking leaves the band within 0.03 s.
    """
    t, ratio, energy = soft_slide(dda.RayleighDamping(ratio=0.05, frequency=104.0), 0.3)
    late = ratio[t > 0.2]
    print(f"damped: N / (W cos alpha) in [{late.min():.3f}, {late.max():.3f}] after 0.2 s")
    assert 0.9 <= late.min() <= late.max() <= 1.1
    assert energy["viscous_dissipation"] > 0
    assert abs(energy["balance_error"]) <= 1e-9
    t, ratio, energy = soft_slide(None, 0.03)
    print(f"undamped: N / (W cos alpha) in [{ratio.min():.3f}, {ratio.max():.3f}] by 0.03 s")
    assert ratio.min() < 0.9 or ratio.max() > 1.1
    assert energy["viscous_dissipation"] == 0.0
