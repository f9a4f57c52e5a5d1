"""Rigid bodies, DDA blocks and the force-based condensation."""

import numpy as np
import pytest
from dolfinx import fem

import dda_fenicsx as dda
from dda_fenicsx.dynamics import settle_on_incline

G = 9.81
RHO = 2600.0
ROCK = dda.Elastic(E=5e10, nu=0.25, density=RHO)


def block_on_base(base_kind: str, *, width=1.0, height=0.5, phi=30.0, base_mesh=0.5):
    """A rigid block on a base of the given kind, fixed at its bottom; one element per block."""
    model = dda.geometry.block_on_base(
        block_width=width,
        block_height=height,
        base_width=4.0,
        base_height=0.5,
        mesh_size=base_mesh,
        block_mesh_size=max(width, height),
        conforming=False,
    ).to_model()
    model.body("base", ROCK, kind=base_kind, fixed="base_bottom")
    model.body("block", ROCK, kind="rigid")
    model.joint("block", "base", dda.Joint(friction_angle=phi))
    return model


def total_weight(model) -> float:
    return RHO * G * fem.assemble_scalar(fem.form(1.0 * model.measure()))


# -- redundant contacts -----------------------------------------------------------------
def test_rigid_block_on_two_corners_of_a_fixed_base():
    model = block_on_base("rigid")
    model.gravity((0.0, -G))
    weight = total_weight(model)
    run = dda.StaticAnalysis(model, verbose=False)
    result = run.run([1.0])[-1]
    assert result.condensation == "force"  # S = G A^-1 C_R is singular here
    assert abs(result.reaction[1::2].sum() - weight) <= 1e-8 * weight
    assert abs(result.reaction[0::2].sum()) <= 1e-8 * weight
    block_weight = RHO * G * 1.0 * 0.5
    loaded = result.contacts.normal_force > 0
    assert loaded.sum() == 2  # the two corners
    assert result.contacts.normal_force.sum() == pytest.approx(block_weight, rel=1e-12)
    assert np.abs(run.generalized_dofs("block")).max() <= 1e-12


def test_paper_condensation_reports_the_redundancy():
    model = block_on_base("rigid")
    model.gravity((0.0, -G))
    run = dda.StaticAnalysis(model, verbose=False, condensation="paper")
    with pytest.raises(dda.condensation.RedundantContactError, match="force-based"):
        run.run([1.0])


def test_both_condensations_give_the_same_answer_where_both_apply():
    """A rigid block on an elastic base: S is regular, so both condensations apply."""
    answers = {}
    for condensation in ("paper", "force"):
        model = block_on_base("fe", base_mesh=0.25)
        model.gravity((0.0, -G))
        model.traction("block_left", (2e4, 0.0))  # a sideways push, below the friction limit
        run = dda.StaticAnalysis(model, verbose=False, condensation=condensation)
        result = run.run([0.5, 1.0])[-1]
        assert result.condensation == condensation
        answers[condensation] = (
            result.displacement.x.array.copy(),
            result.contacts.normal_force,
            result.contacts.shear_force,
        )
    (u_paper, p_paper, t_paper), (u_force, p_force, t_force) = answers.values()
    # displacements agree to round-off of the pseudo-inertia iteration (1e-12 of the
    # block's size, against a settlement of 1.6e-7 of it); forces to 1e-7
    displacement_difference = np.abs(u_force - u_paper).max()
    force_scale = np.abs(p_paper).max()
    force_difference = max(np.abs(p_force - p_paper).max(), np.abs(t_force - t_paper).max())
    print(
        f"paper vs force: displacement {displacement_difference:.1e} m (largest "
        f"{np.abs(u_paper).max():.2e} m), forces {force_difference / force_scale:.1e} relative"
    )
    assert displacement_difference <= 1e-12 * 1.0
    assert force_difference <= 1e-7 * force_scale


# -- the sliding block ------------------------------------------------------------------
@pytest.mark.parametrize("newmark", ["shi", "contact-stabilized"])
def test_rigid_block_slides_as_the_rigid_solution(newmark):
    slope, phi = 30.0, 20.0
    model = block_on_base("rigid", phi=phi)
    static = settle_on_incline(model, slope, gravity=G)
    run = dda.DynamicAnalysis(model, 2e-3, newmark=newmark, initial=static, verbose=False)
    start = run.generalized_dofs("block")[0]
    rows = [(r.time, run.generalized_dofs("block")[0] - start) for r in run.steps(150)]
    t, travel = np.array(rows).T
    a = G * (np.sin(np.radians(slope)) - np.cos(np.radians(slope)) * np.tan(np.radians(phi)))
    reference = 0.5 * a * t**2
    error = abs(travel[-1] - reference[-1]) / reference[-1]
    print(f"rigid sliding block ({newmark}): travel error {error:.2e}")
    assert error <= 0.005
    assert abs(run.generalized_dofs("block")[2]) <= 1e-12  # no rotation
    last = run.results[-1]
    assert last.condensation == "force"
    assert last.contacts.states()["slip"] == len(last.contacts)
    normal = last.contacts.normal_force.sum()
    assert normal == pytest.approx(RHO * 0.5 * G * np.cos(np.radians(slope)), rel=1e-8)


def test_rigid_block_stick_case_does_not_creep():
    model = block_on_base("rigid", phi=30.0)
    static = settle_on_incline(model, 15.0, gravity=G)
    run = dda.DynamicAnalysis(model, 2e-3, newmark="shi", initial=static, verbose=False)
    run.run(300)
    assert np.abs(run.generalized_dofs("block")).max() <= 1e-12


# -- toppling ---------------------------------------------------------------------------
TOPPLING = {  # regime: (slope alpha, friction phi, width b, height h)
    "stable": (20.0, 35.0, 0.5, 0.5),
    "slides": (30.0, 20.0, 0.5, 0.5),
    "topples": (20.0, 35.0, 0.15, 0.6),
    "slides and topples": (30.0, 20.0, 0.15, 0.6),
}


@pytest.mark.parametrize("regime", list(TOPPLING))
def test_wyllie_mah_regimes_with_rigid_blocks(regime):
    slope, phi, b, h = TOPPLING[regime]
    assert (slope > phi) == ("slides" in regime)
    assert (b / h < np.tan(np.radians(slope))) == ("topples" in regime)
    model = block_on_base("rigid", width=b, height=h, phi=phi)
    settled = settle_on_incline(model, slope, gravity=G)
    run = dda.DynamicAnalysis(model, 2e-3, newmark="shi", initial=settled, verbose=False)
    nodes = model.body_nodes("block")
    x = model.mesh.geometry.x[nodes, :2]
    pivot = nodes[np.argmin(-x[:, 0] + x[:, 1])]  # the downslope bottom corner
    before = model.mesh.geometry.x[pivot, 0]
    lengths_before = np.linalg.norm(x[:, None] - x[None], axis=2)
    last = run.run(duration=0.4)[-1]
    rotation = abs(np.degrees(run.generalized_dofs("block")[2]))
    pivot_slide = last.coordinates[pivot, 0] - before
    slides, topples = pivot_slide > 1e-4 * h, rotation > 2.0
    seen = {
        (False, False): "stable",
        (True, False): "slides",
        (False, True): "topples",
        (True, True): "slides and topples",
    }[(slides, topples)]
    print(f"{regime}: rotation {rotation:.3f} deg, pivot slide {pivot_slide:.3e} m -> {seen}")
    assert seen == regime
    # the exact rotation keeps the block rigid through large rotations
    y = last.coordinates[nodes, :2]
    lengths_after = np.linalg.norm(y[:, None] - y[None], axis=2)
    assert np.abs(lengths_after - lengths_before).max() <= 1e-12 * max(b, h)


# -- walls under gravity ----------------------------------------------------------------
def rigid_wall(layout, *, phi=30.0, slope=0.0):
    model = layout.to_model()
    rock = dda.Elastic(E=1e10, nu=0.2, density=2000.0)
    for name in model.bodies:
        model.body(name, rock, kind="rigid", fixed="base_bottom" if name == "base" else None)
    model.default_joint = dda.Joint(friction_angle=phi)
    angle = np.radians(slope)
    model.gravity((G * np.sin(angle), -G * np.cos(angle)))
    return model


@pytest.mark.parametrize(
    "layout",
    [
        lambda: dda.geometry.stack(10, width=0.4, height=0.2, mesh_size=0.4),
        lambda: dda.geometry.brick_wall(10, 5, brick_width=0.4, brick_height=0.2, mesh_size=0.4),
    ],
    ids=["stack of 10", "brick wall of 55"],
)
def test_rigid_walls_stand_under_gravity(layout):
    """The base carries the weight; the LCP starts from the closed pairs sticking.

    The contacts are redundant, so the start keeps an independent part of them
    (:func:`dda_fenicsx.condensation.sticking_basis`), which is the solution: no pivot
    (the cold start took 21 and 510 pivots).
    """
    model = rigid_wall(layout())
    blocks = len(model.bodies) - 1
    assert blocks >= 10
    run = dda.StaticAnalysis(model, verbose=False)
    result = run.run([1.0])[-1]
    weight = 2000.0 * G * fem.assemble_scalar(fem.form(1.0 * model.measure()))
    error = abs(result.reaction[1::2].sum() - weight) / weight
    print(f"{blocks} rigid blocks: reaction / weight - 1 = {error:.1e}, {result.pivots} pivots")
    assert error <= 1e-8
    assert result.pivots == 0
    assert abs(result.reaction[0::2].sum()) <= 1e-8 * weight
    assert result.contacts.states()["slip"] == 0
    motion = max(np.abs(run.generalized_dofs(name)).max() for name in model.bodies)
    assert motion <= 1e-12


def test_dda_wall_stands_under_gravity():
    """Deformable blocks: the base carries the weight, and the start leaves the strain free.

    The closed-and-sticking start holds each DDA block on three directions (its rigid
    modes, :func:`dda_fenicsx.condensation.sticking_basis`); held on all six dofs a block
    could not deform, its contact forces would need tension, and Lemke's path from that
    start took 254 pivots on this wall of 10 blocks (178 now).
    """
    model = dda.geometry.brick_wall(3, 3, brick_width=0.4, brick_height=0.2, mesh_size=0.4)
    model = model.to_model()
    rock = dda.Elastic(E=1e10, nu=0.2, density=2000.0)
    for name in model.bodies:
        base = name == "base"
        model.body(
            name, rock, kind="rigid" if base else "dda", fixed="base_bottom" if base else None
        )
    model.default_joint = dda.Joint(friction_angle=30.0)
    model.gravity((0.0, -G))
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    weight = 2000.0 * G * fem.assemble_scalar(fem.form(1.0 * model.measure()))
    blocks = len(model.bodies) - 1
    error = abs(result.reaction[1::2].sum() - weight) / weight
    print(f"{blocks} DDA blocks: reaction / weight - 1 = {error:.1e}, {result.pivots} pivots")
    assert blocks == 10
    assert error <= 1e-8
    assert abs(result.reaction[0::2].sum()) <= 1e-8 * weight
    assert result.contacts.normal_force.min() >= 0.0
    assert result.pivots <= 200


def test_wall_on_a_base_tilted_beyond_the_friction_angle_slides():
    """The wall slides on its base as one body: a = g (sin alpha - cos alpha tan phi)."""
    slope, phi = 35.0, 30.0
    layout = dda.geometry.brick_wall(3, 3, brick_width=0.4, brick_height=0.2, mesh_size=0.4)
    model = rigid_wall(layout, phi=phi, slope=slope)
    static = dda.StaticAnalysis(model, verbose=False)
    assert not list(static.steps([1.0], limit_tolerance=None))
    assert static.limit is not None and "slides" in static.limit.message
    assert any(a == "base" or b == "base" for a, b, _ in static.limit.interfaces)

    model = rigid_wall(layout, phi=phi)
    settled = settle_on_incline(model, slope, gravity=G)
    run = dda.DynamicAnalysis(
        model, 2e-3, newmark="shi", initial=settled, verbose=False, search_distance=0.05
    )
    bricks = [name for name in model.bodies if name != "base"]
    start = {name: run.generalized_dofs(name)[0] for name in bricks}
    run.run(100)
    a = G * (np.sin(np.radians(slope)) - np.cos(np.radians(slope)) * np.tan(np.radians(phi)))
    reference = 0.5 * a * run.time**2
    travel = np.array([run.generalized_dofs(name)[0] - start[name] for name in bricks])
    print(f"tilted wall: travel {travel.mean():.4e} m, reference {reference:.4e} m")
    assert np.abs(travel - reference).max() <= 0.005 * reference


# -- DDA blocks -------------------------------------------------------------------------
def test_dda_block_under_uniform_compression_has_the_exact_constant_strain():
    """A DDA block pressed on a frictionless rigid base: eps = plane-strain uniaxial strain."""
    model = dda.geometry.block_on_base(
        block_width=1.0, block_height=0.5, mesh_size=0.5, block_mesh_size=0.25
    ).to_model()
    material = dda.Elastic(E=1e9, nu=0.25, density=0.0)
    model.body("base", material, kind="rigid", fixed="base_bottom")
    model.body("block", material, kind="dda")
    model.joint("block", "base", dda.Joint(friction_angle=0.0))
    pressure = 1e6
    model.traction("block_top", (0.0, -pressure))
    run = dda.StaticAnalysis(model, verbose=False)
    run.run([1.0])
    u0, v0, theta, eps_x, eps_y, gamma = run.generalized_dofs("block")
    nu, E = material.nu, material.E
    expected_y = -pressure * (1 - nu**2) / E
    expected_x = pressure * nu * (1 + nu) / E
    assert eps_y == pytest.approx(expected_y, rel=1e-9)
    assert eps_x == pytest.approx(expected_x, rel=1e-9)
    assert abs(gamma) <= 1e-9 * abs(expected_y)
    assert abs(theta) <= 1e-9 * abs(expected_y)


# -- input checks ---------------------------------------------------------------------------
def test_body_kind_input_checks():
    model = dda.geometry.block_on_base(mesh_size=0.5).to_model()
    with pytest.raises(ValueError, match="unknown body kind"):
        model.body("block", ROCK, kind="brick")
    soil = dda.MohrCoulomb(E=1e8, nu=0.3, cohesion=1e4, friction_angle=20.0)
    with pytest.raises(ValueError, match="finite-element body"):
        model.body("block", soil, kind="rigid")
    model.body("base", ROCK, kind="rigid")
    model.body("block", ROCK, kind="rigid")
    model.fix("base_bottom", components=(1,))  # leaves the base free to slide
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    with pytest.raises(ValueError, match="fix 2 of its 3"):
        dda.StaticAnalysis(model, verbose=False)
    with pytest.raises(ValueError, match="condensation"):
        dda.StaticAnalysis(block_on_base("rigid"), verbose=False, condensation="penalty")
    plastic = dda.geometry.block_on_base(mesh_size=0.5).to_model()
    plastic.body("base", soil, fixed="base_bottom")
    plastic.body("block", ROCK, kind="rigid")
    plastic.joint("block", "base", dda.Joint(friction_angle=30.0))
    with pytest.raises(ValueError, match="Mohr-Coulomb"):
        dda.StaticAnalysis(plastic, verbose=False, condensation="force")
    fe = dda.geometry.block_on_base(mesh_size=0.5).to_model()
    fe.body("base", ROCK, fixed="base_bottom")
    fe.body("block", ROCK)
    run = dda.StaticAnalysis(fe, verbose=False)
    with pytest.raises(ValueError, match="finite-element body"):
        run.generalized_dofs("block")


# -- one body of each kind --------------------------------------------------------------
def mixed_model():
    layout = dda.geometry.rectangles(
        [("soil", -2.0, -0.6, 4.0, 0.6)]
        + [(name, x0, 0.0, 0.5, 0.5) for name, x0 in (("elastic", -1.3), ("dda", -0.25))]
        + [("rigid", 0.8, 0.0, 0.5, 0.5)],
        mesh_size={"soil": 0.2, "elastic": 0.25, "dda": 0.25, "rigid": 0.5},
        conforming=False,
    )
    model = layout.to_model()
    soil = dda.MohrCoulomb(
        E=2e7, nu=0.3, cohesion=5e3, friction_angle=20.0, dilatancy=0.0, density=1800.0
    )
    rock = dda.Elastic(E=1e9, nu=0.25, density=5000.0)
    model.body("soil", soil, fixed="soil_bottom")
    for name, kind in (("elastic", "fe"), ("dda", "dda"), ("rigid", "rigid")):
        model.body(name, rock, kind=kind)
        model.joint(name, "soil", dda.Joint(friction_angle=30.0))
    model.gravity((0.0, -G), scaled=True)
    weight = sum(
        body.material.density * G * fem.assemble_scalar(fem.form(1.0 * model.measure(name)))
        for name, body in model.bodies.items()
    )
    return model, weight


def test_mixed_model_runs_statically_and_dynamically():
    model, weight = mixed_model()
    run = dda.StaticAnalysis(model, verbose=False)
    result = run.run([0.5, 1.0])[-1]
    error = abs(result.reaction[1::2].sum() - weight) / weight
    print(f"mixed model: static base reaction error {error:.1e}")
    assert error <= 1e-8
    assert (result.plastic.zone > 0).sum() > 0  # the soil yields under the block edges
    for name in ("elastic", "dda", "rigid"):
        force = result.contacts.force_on(model.body_tag(name))
        assert force[1] == pytest.approx(5000.0 * G * 0.25, rel=1e-8)
    assert abs(run.generalized_dofs("rigid")[1]) > 0 and run.generalized_dofs("dda")[4] < 0

    model, _ = mixed_model()
    dynamic = dda.DynamicAnalysis(model, 2e-3, newmark="contact-stabilized", verbose=False)
    last = dynamic.run(20)[-1]
    energy = last.energy
    print(f"mixed model: dynamic energy balance error {energy['balance_error']:.1e}")
    assert abs(energy["balance_error"]) <= 1e-3
    assert energy["plastic_dissipation"] > 0 and energy["kinetic"] > 0
    assert dynamic.generalized_dofs("rigid")[1] < 0  # the blocks drop onto the soil


@pytest.mark.parametrize("kind", ["rigid", "dda"])
def test_p2_rigid_and_dda_blocks_carry_their_weight(kind):
    """The map T also reduces P2 spaces (midside dofs follow the block's motion)."""
    layout = dda.geometry.block_on_base(
        block_width=1.0, block_height=0.5, base_width=3.0, mesh_size=0.5, conforming=False
    )
    model = layout.to_model(degree=2)
    model.body("base", ROCK, kind="rigid", fixed="base_bottom")
    model.body("block", ROCK, kind=kind)
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    model.gravity((0.0, -G))
    weight = total_weight(model)  # on the reference configuration
    run = dda.StaticAnalysis(model, verbose=False)
    result = run.run([1.0])[-1]
    block_weight = RHO * G * 0.5
    assert result.contacts.normal_force.sum() == pytest.approx(block_weight, rel=1e-12)
    assert abs(result.reaction[1::2].sum() - weight) <= 1e-8 * weight
    q = np.zeros(6)
    q[: 3 if kind == "rigid" else 6] = run.generalized_dofs("block")
    u0, v0, theta, eps_x, eps_y, gamma = q
    # every node of the block (vertices and midsides) moved by the block's map T q
    nodes = np.unique(run.V.dofmap.list[model.bodies["block"].cells].ravel())
    moved = result.displacement.x.array.reshape(-1, 2)[nodes]
    x = run.V.tabulate_dof_coordinates()[nodes, :2]  # the mesh stays at the reference
    dx, dy = (x - x.mean(axis=0)).T  # the block's centroid (a symmetric mesh)
    expected = np.column_stack(
        [
            u0 - theta * dy + eps_x * dx + 0.5 * gamma * dy,
            v0 + theta * dx + eps_y * dy + 0.5 * gamma * dx,
        ]
    )
    assert np.abs(moved - expected).max() <= 1e-9 * np.abs(moved).max()
    assert np.abs(moved).max() > 0


def voussoir_arch(thickness: float):
    layout = dda.geometry.voussoir_arch(
        n_voussoirs=9, inner_radius=2.0, thickness=thickness, mesh_size=1.0
    )
    model = layout.to_model()
    rock = dda.Elastic(E=1e10, nu=0.2, density=2500.0)
    for body in layout.bodies:
        model.body(body, rock, kind="rigid", fixed="base_side0" if body == "base" else None)
    model.default_joint = dda.Joint(friction_angle=35.0)
    model.gravity((0.0, -G))
    return layout, model


def test_rigid_voussoir_arch_stands_above_heymans_thickness_and_collapses_below():
    """Heyman: a semicircular arch needs t / R >= 0.1075 (R the mean radius)."""
    layout, model = voussoir_arch(0.4)  # t / R = 0.18
    run = dda.StaticAnalysis(model, verbose=False, search_distance=0.02)
    result = run.run([1.0])[-1]
    weight = 2500.0 * G * sum(layout.info["areas"][f"voussoir{i}"] for i in range(9))
    force = result.contacts.force_on(model.body_tag("base"))
    assert force[1] == pytest.approx(-weight, rel=1e-8)
    assert abs(force[0]) <= 1e-8 * weight

    layout, model = voussoir_arch(0.1)  # t / R = 0.049, half of Heyman's minimum
    run = dda.StaticAnalysis(model, verbose=False, search_distance=0.02)
    assert not list(run.steps([1.0], limit_tolerance=None))
    assert run.limit is not None and "hinges" in run.limit.message


def test_tall_rigid_wall_on_a_tilted_base_steps_without_lemke_failures():
    """Degenerate LCPs (every bed joint at its friction limit, redundant contacts)."""
    layout = dda.geometry.brick_wall(10, 5, brick_width=0.4, brick_height=0.2, mesh_size=0.4)
    model = rigid_wall(layout, phi=30.0)
    settled = settle_on_incline(model, 35.0, gravity=G)
    run = dda.DynamicAnalysis(
        model,
        2e-3,
        newmark="contact-stabilized",
        initial=settled,
        verbose=False,
        search_distance=0.05,
        max_halvings=0,  # any Lemke failure fails the test
    )
    results = run.run(10)
    assert len(results) == 10
    assert max(r.lcp_error for r in results) <= 1e-12
    balance = results[-1].energy["balance_error"]
    print(f"tall wall: energy balance error {balance:.1e} after 10 steps")
    assert abs(balance) <= 1e-6


def resting_wall(rows: int, bricks_per_row: int):
    """A rigid brick wall in its static state, and a Shi analysis from it (no halvings)."""
    layout = dda.geometry.brick_wall(
        rows, bricks_per_row, brick_width=0.4, brick_height=0.2, mesh_size=0.4
    )
    model = rigid_wall(layout)
    static = dda.StaticAnalysis(model, verbose=False, search_distance=0.05)
    static.run([1.0])
    run = dda.DynamicAnalysis(
        model, 1e-3, newmark="shi", initial=static.state, verbose=False,
        search_distance=0.05, max_halvings=0,
    )  # fmt: skip
    return model, run


def test_tall_rigid_wall_at_rest_stays_at_rest_with_shi():
    """A 16-row wall of 72 rigid bricks, 100 Shi steps from its static state.

    Its LCPs are degenerate (redundant corner contacts, sticking pairs without shear)
    and their gaps are roundings of the coordinates. Without the rows' resolution and
    the degenerate variables leaving the basis the LCP failed at t = 0.022 s; with the
    resolution alone, the clipped basic variables put a torque of 1e-9 of the load on
    the bricks every step: their speed grew 20-fold in 80 steps and penetrations grew
    to 1.7e-13 m. Now every step is solved from the last basis without a pivot, the
    speed stays at its first step's (rounding) value and penetrations stay at the
    coordinates' rounding.
    """
    model, run = resting_wall(16, 4)
    first = list(run.steps(1))[-1]
    speed_first = float(np.abs(run.state.velocity).max())
    results = list(run.steps(99))
    speed_last = float(np.abs(run.state.velocity).max())
    height = float(np.abs(model.mesh.geometry.x).max())
    rounding = 16 * np.finfo(float).eps * height  # a few roundings of the coordinates
    penetration = -min(r.contacts.opening.min() for r in [first, *results])
    pivots = sum(r.pivots for r in results)
    print(
        f"wall at rest, 100 Shi steps: speed {speed_first:.1e} -> {speed_last:.1e} m/s, "
        f"largest penetration {penetration:.1e} m (rounding {rounding:.1e}), "
        f"{pivots} pivots after the first step"
    )
    assert pivots == 0
    assert speed_last <= 2.0 * speed_first + 1e-15
    assert penetration <= rounding


def test_400_brick_wall_at_rest_steps_within_the_gap_resolution():
    """32 rows of 12 rigid bricks (400 blocks), 30 Shi steps from the static state.

    The joints' gaps are roundings of the coordinates (+-1e-15 m, 1e-9 of the rows'
    scale in the LCP). Measured as given, they made the warm basis fail from step 6 on
    and Lemke stall on step 14 (a secondary ray after thousands of pivots); given the
    resolution of the gaps (:func:`dda_fenicsx.contact.gap_resolution`) every step is
    solved from the last basis without a pivot. The basic rows are refined to their
    rounding although the acceptance does not see below the resolution: a residual left
    there closed the joints by 1.9e-15 m every step (5.7e-14 m after 30 steps, 1.5e-12 m,
    the resolution, after 800, when Lemke stalled again); now no joint penetrates by
    more than a few roundings of the coordinates.
    """
    model, run = resting_wall(32, 12)
    results = list(run.steps(30))
    resolution = dda.contact.gap_resolution(run.state.coordinates)
    height = float(np.abs(model.mesh.geometry.x).max())
    rounding = 16 * np.finfo(float).eps * height
    penetration = -min(r.contacts.opening.min() for r in results)
    pivots = sum(r.pivots for r in results[1:])
    print(
        f"400-brick wall, 30 Shi steps: largest penetration {penetration:.1e} m (rounding "
        f"{rounding:.1e} m, gap resolution {resolution:.1e} m), {pivots} pivots after the "
        "first step"
    )
    assert len(results) == 30 and pivots == 0
    assert penetration <= rounding < resolution
