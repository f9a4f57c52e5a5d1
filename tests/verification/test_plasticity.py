"""Mohr-Coulomb generalized elements: yield planes, one element, coupling with contact."""

import math

from mpi4py import MPI

import basix
import numpy as np
import pytest
from dolfinx import fem
from dolfinx import mesh as dmesh

import dda_fenicsx as dda

E, NU, C = 1.0e7, 0.3, 1.0e4


def independent_planes(c, phi_deg, psi, n):
    """docs/method.md, section 3, written out again: f_k(s, t, m) and the gradient of g_k."""
    theta = (2 * np.arange(1, n + 1) - 1) * np.pi / n
    kappa, sin_phi = math.cos(math.pi / n), math.sin(math.radians(phi_deg))

    def f(stress):
        sx, sy, txy = stress
        s, t, m = (sx - sy) / 2, txy, (sx + sy) / 2
        R = c * math.cos(math.radians(phi_deg)) - m * sin_phi
        return s * np.cos(theta) + t * np.sin(theta) - kappa * R

    # dg/dsigma with ds/dsx = 1/2, ds/dsy = -1/2, dm/dsx = dm/dsy = 1/2, dt/dtxy = 1
    flow = np.column_stack(
        [
            np.cos(theta) / 2 + kappa * psi * sin_phi / 2,
            -np.cos(theta) / 2 + kappa * psi * sin_phi / 2,
            np.sin(theta),
        ]
    )
    return f, flow


def patch(material, strain_x, strain_y, degree=1, plastic_points="quadrature"):
    """A unit square of 4 crossed triangles strained homogeneously: eps = lambda (ex, ey)."""
    msh = dmesh.create_unit_square(MPI.COMM_WORLD, 1, 1, diagonal=dmesh.DiagonalType.crossed)
    cells = np.arange(msh.topology.index_map(2).size_local, dtype=np.int32)
    cell_tags = dmesh.meshtags(msh, 2, cells, np.ones_like(cells))
    sides = {
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], 1.0),
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "top": lambda x: np.isclose(x[1], 1.0),
    }
    indices, values = [], []
    for tag, where in enumerate(sides.values(), start=1):
        facets = dmesh.locate_entities_boundary(msh, 1, where)
        indices.append(facets)
        values.append(np.full(len(facets), tag))
    indices, values = np.concatenate(indices), np.concatenate(values)
    order = np.argsort(indices)
    facet_tags = dmesh.meshtags(
        msh, 1, indices[order].astype(np.int32), values[order].astype(np.int32)
    )
    names = {n: t for t, n in enumerate(sides, 1)}
    model = dda.Model.from_mesh(
        msh, cell_tags, facet_tags, {"soil": 1}, names, degree, plastic_points
    )
    model.body("soil", material)
    model.fix("left", (0,))
    model.fix("bottom", (1,))
    model.prescribe("right", (strain_x, None))
    model.prescribe("top", (None, strain_y))
    return model


def cell_average_stress(result):
    """Voigt (sx, sy, txy) per cell from the result's stress field (DG0 for P1, DG1 for P2).

    The average of a linear field over a triangle is the mean of its vertex values.
    """
    values = result.stress.x.array.reshape(-1, 4)
    cells = result.plastic.per_cell(result.plastic.zone)[0]
    dofs = result.stress.function_space.dofmap.list[cells]
    tensor = values[dofs].mean(axis=1)
    return np.column_stack([tensor[:, 0], tensor[:, 3], tensor[:, 1]])


# -- the linearized surface ---------------------------------------------------------


@pytest.mark.parametrize("n", [3, 6, 24])
def test_yield_planes_are_the_inscribed_polygon(n):
    material = dda.MohrCoulomb(E=E, nu=NU, cohesion=C, friction_angle=20.0, planes=n)
    a, b, r = material.yield_planes()
    f, flow = independent_planes(C, 20.0, 1.0, n)
    rng = np.random.default_rng(1)
    for stress in rng.normal(scale=C, size=(20, 3)):
        np.testing.assert_allclose(a @ stress - r, f(stress), atol=1e-9 * C)
    np.testing.assert_allclose(b, flow, atol=1e-15)  # associated: b = a
    # the polygon's vertices lie on the Mohr-Coulomb circle: sqrt(s^2 + t^2) = R(m)
    m = -0.3 * C
    R = C * math.cos(math.radians(20.0)) - m * math.sin(math.radians(20.0))
    for angle in 2 * np.pi * np.arange(n) / n:
        s, t = R * math.cos(angle), R * math.sin(angle)
        stress = np.array([m + s, m - s, t])
        assert abs(np.max(a @ stress - r)) < 1e-9 * C


def test_non_associated_flow_direction():
    material = dda.MohrCoulomb(E=E, nu=NU, cohesion=C, friction_angle=30.0, dilatancy=0.0)
    _, b, _ = material.yield_planes()
    _, flow = independent_planes(C, 30.0, 0.0, 6)
    np.testing.assert_allclose(b, flow, atol=1e-15)
    np.testing.assert_allclose(b[:, 0] + b[:, 1], 0.0, atol=1e-15)  # isochoric


# -- one element, proportional loading ------------------------------------------------


@pytest.mark.parametrize(
    "psi, degree, points",
    [(0.0, 1, "cell"), (1.0, 1, "cell"), (1.0, 2, "cell"), (1.0, 2, "quadrature")],
)
def test_one_element_stops_on_the_surface_and_unloads_elastically(psi, degree, points):
    """Every plastic point stops on the surface, with the flow rule.

    The points are the cells, or the 3 Gauss points of each P2 cell. The stress is
    homogeneous (the stress of an increment is unique; its plastic strains between the
    points of a P2 cell need not be).
    """
    material = dda.MohrCoulomb(E=E, nu=NU, cohesion=C, friction_angle=30.0, dilatancy=psi, planes=6)
    model = patch(material, -1e-3, 0.6e-3, degree, points)
    run = dda.StaticAnalysis(model, verbose=False)
    f, flow = independent_planes(C, 30.0, psi, 6)
    loading = list(run.steps(np.linspace(0.25, 4.0, 16)))
    assert loading[0].plastic.points_per_cell == (3 if (degree, points) == (2, "quadrature") else 1)
    first_plastic = next(k for k, r in enumerate(loading) if (r.plastic.zone == 2).any())
    assert 0 < first_plastic < len(loading) - 3
    D = material.matrix()
    for result in loading[first_plastic:]:
        stress = cell_average_stress(result)
        assert np.allclose(stress, stress[0], rtol=1e-9, atol=1e-9 * C)  # homogeneous
        point_stress = result.plastic.cell_stress
        np.testing.assert_allclose(
            point_stress, stress[:1].repeat(len(point_stress), 0), rtol=1e-9, atol=1e-9 * C
        )
        # the stress stops on the linearized surface and stays there
        values = f(stress[0])
        assert abs(values.max()) <= 1e-10 * C
        multipliers = result.plastic.multipliers
        assert (multipliers >= 0).all() and (multipliers > 0).any()
        assert np.all(np.abs(multipliers * values) <= 1e-10 * C * multipliers.max())
    # the flow rule at every point: the plastic strain increment is sum_k dlambda_k dg_k/dsigma
    last, before = loading[-1], loading[-2]
    increment = last.plastic.plastic_strain - before.plastic.plastic_strain
    np.testing.assert_allclose(increment, last.plastic.multipliers @ flow, rtol=1e-9, atol=1e-15)
    volumetric = increment[:, 0] + increment[:, 1]
    if psi == 0.0:
        assert np.abs(volumetric).max() <= 1e-12 * np.abs(increment).max()
    else:
        kappa, sin_phi = math.cos(math.pi / 6), math.sin(math.radians(30.0))
        np.testing.assert_allclose(
            volumetric,
            kappa * sin_phi * last.plastic.multipliers.sum(axis=1),
            rtol=1e-9,
            atol=1e-15,
        )
    # unloading: the strain goes back by 0.2 of the path; the response is elastic
    unloaded = next(iter(run.steps([3.8])))
    assert (unloaded.plastic.multipliers == 0).all()
    assert (unloaded.plastic.per_cell(unloaded.plastic.zone, "max")[1] == 1).all()
    # (strains of the increment are measured on the configuration at its start)
    size = np.ptp(last.coordinates[:, :2], axis=0)
    strain_change = np.array([-1e-3 / size[0], 0.6e-3 / size[1], 0.0]) * (3.8 - 4.0)
    np.testing.assert_allclose(
        cell_average_stress(unloaded)[0] - cell_average_stress(last)[0],
        D @ strain_change,
        rtol=1e-8,
        atol=1e-8 * C,
    )
    assert f(cell_average_stress(unloaded)[0]).max() < -1e-3 * C


# -- bad input ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"friction_angle": 90.0}, "friction_angle must be in"),
        ({"friction_angle": -1.0}, "friction_angle must be in"),
        ({"cohesion": -1.0}, "cohesion must be >= 0"),
        ({"planes": 2}, "planes must be >= 3"),
        ({"planes": 6.5}, "planes must be an integer"),
        ({"dilatancy": 1.5}, "dilatancy = 1.5 > 1"),
        ({"dilatancy": -40.0}, "the flow is ill-posed"),
        ({"cohesion": 0.0, "friction_angle": 0.0}, "no strength"),
        ({"cohesion": float("nan")}, "cohesion must be finite"),
        ({"plane": "stress"}, "plane strain"),
    ],
)
def test_mohr_coulomb_bad_input(kwargs, message):
    values = {"E": E, "nu": NU, "cohesion": C, "friction_angle": 30.0} | kwargs
    with pytest.raises(ValueError, match=message):
        dda.MohrCoulomb(**values)


def test_contracting_flow_is_accepted_within_bounds():
    """a_k^T D b_k = mu + (lambda + mu) kappa^2 psi sin^2(phi), positive for psi = -1 here."""
    psi, phi = -1.0, math.radians(30.0)
    material = dda.MohrCoulomb(E=E, nu=NU, cohesion=C, friction_angle=30.0, dilatancy=psi)
    a, b, _ = material.yield_planes()
    D = material.matrix()
    mu, lam = E / (2 * (1 + NU)), E * NU / ((1 + NU) * (1 - 2 * NU))
    kappa = math.cos(math.pi / 6)
    modulus = mu + (lam + mu) * kappa**2 * psi * math.sin(phi) ** 2
    assert modulus > 0  # the plastic modulus stays positive
    np.testing.assert_allclose(np.einsum("ki,ij,kj->k", a, D, b), modulus, rtol=1e-12)


# -- the candidate set -----------------------------------------------------------------


def small_footing(planes=6, traction=None, degree=1, plastic_points="quadrature"):
    layout = dda.geometry.strip_footing(
        half_width=1.0, width=4.0, depth=2.0, mesh_size=0.8, footing_mesh_size=0.25
    )
    model = layout.to_model(degree, plastic_points)
    model.body(
        "soil", dda.MohrCoulomb(E=1e8, nu=0.3, cohesion=C, friction_angle=0.0, planes=planes)
    )
    model.fix("soil_bottom")
    model.fix("soil_side", (0,))
    model.fix("soil_symmetry", (0,))
    if traction is None:
        model.prescribe("soil_footing", (None, -1e-4))
    else:
        model.traction("soil_footing", (0.0, -traction))
    return model


def test_candidate_set_gives_the_same_answer_with_a_smaller_lcp():
    factors = [2.0, 4.0, 6.0]
    reduced = dda.StaticAnalysis(small_footing(), verbose=False)
    full = dda.StaticAnalysis(small_footing(), verbose=False)
    full.plastic.use_candidates = False
    for a, b in zip(reduced.steps(factors), full.steps(factors), strict=True):
        np.testing.assert_allclose(a.displacement.x.array, b.displacement.x.array, atol=1e-12)
        np.testing.assert_allclose(a.plastic.cell_stress, b.plastic.cell_stress, atol=1e-6 * C)
        assert b.lcp_size == b.plastic.total_planes
        assert a.lcp_size < b.lcp_size
    assert (a.plastic.zone == 2).any()


@pytest.mark.parametrize("planes, degree", [(6, 1), (24, 1), (6, 2)])
def test_structured_and_dense_plastic_lcps_give_the_same_increments(planes, degree):
    """The plastic LCP kept in its sparse blocks (MixedLCP) against the dense M = H - Y A^-1 C."""
    factors = [2.0, 4.0, 6.0, 8.0]
    structured = dda.StaticAnalysis(small_footing(planes, degree=degree), verbose=False)
    dense = dda.StaticAnalysis(
        small_footing(planes, degree=degree), verbose=False, plastic_lcp="dense"
    )
    for a, b in zip(structured.steps(factors), dense.steps(factors), strict=True):
        scale = np.abs(b.displacement.x.array).max()
        np.testing.assert_allclose(
            a.displacement.x.array, b.displacement.x.array, rtol=0, atol=1e-10 * scale
        )
        np.testing.assert_allclose(a.plastic.cell_stress, b.plastic.cell_stress, atol=1e-10 * C)
        np.testing.assert_allclose(a.reaction, b.reaction, atol=1e-10 * np.abs(b.reaction).max())
        assert a.lcp_size == b.lcp_size
    assert (b.plastic.zone == 2).any()  # the last increments flow


def test_p2_stress_field_at_the_gauss_points_is_the_plastic_points_stress():
    """P2 bodies with their Gauss points as plastic points: the field meets the points.

    The linear (DG1) stress field, corrected by the plastic stress, takes each point's
    stress at that point; every point is inside its yield surface, and the increments
    are in equilibrium.
    """
    model = small_footing(degree=2)
    run = dda.StaticAnalysis(model, verbose=False)
    points, _ = basix.make_quadrature(basix.CellType.triangle, 2)
    for result in run.steps([3.0, 6.0, 7.0]):
        plastic = result.plastic
        assert plastic.points_per_cell == 3
        cells = plastic.cells[::3]
        space = result.stress.function_space
        basis = space.element.basix_element.tabulate(0, points)[0, :, :, 0]  # (points, nodes)
        nodal = result.stress.x.array.reshape(-1, 4)[space.dofmap.list[cells]]
        at_points = np.einsum("qv,cvj->cqj", basis, nodal).reshape(-1, 4)
        voigt = np.column_stack([at_points[:, 0], at_points[:, 3], at_points[:, 1]])
        np.testing.assert_allclose(voigt, plastic.cell_stress, rtol=0, atol=1e-9 * C)
        np.testing.assert_allclose(at_points[:, 1], at_points[:, 2], rtol=0, atol=1e-12 * C)
        assert plastic.yield_value.max() <= 1e-9
        assert result.equilibrium_residual < 1e-9
    assert (plastic.zone == 2).any()
    assert plastic.per_cell(plastic.zone, "max")[1].max() == 2
    # some cells flow at some of their points only: the points carry their own states
    zones = plastic.zone.reshape(-1, 3)
    assert ((zones.min(axis=1) < 2) & (zones.max(axis=1) == 2)).any()


def test_plastic_increments_record_their_pivots_for_the_next_budget():
    """The state keeps the Lemke pivots of the last plastic increment.

    They are the next increment's pivot budget without pseudo-inertia; an analysis
    started from the state carries them.
    """
    run = dda.StaticAnalysis(small_footing(), verbose=False)
    assert run.state.previous_pivots is None
    results = run.run([3.0, 6.0])
    assert results[-1].plastic is not None and (results[-1].plastic.zone == 2).any()
    assert run.state.previous_pivots is not None
    assert run.state.previous_pivots >= results[-1].pivots  # or the basis changes, if more
    again = dda.StaticAnalysis(small_footing(), verbose=False, initial=run.state)
    assert again.state.previous_pivots == run.state.previous_pivots


def test_plastic_points_option_is_checked():
    layout = dda.geometry.strip_footing(
        half_width=1.0, width=4.0, depth=2.0, mesh_size=0.8, footing_mesh_size=0.25
    )
    with pytest.raises(ValueError, match="plastic_points must be one of"):
        layout.to_model(2, "gauss")


def test_plastic_lcp_option_is_checked():
    with pytest.raises(ValueError, match="plastic_lcp must be one of"):
        dda.StaticAnalysis(small_footing(), verbose=False, plastic_lcp="structured")


@pytest.mark.slow
def test_limit_load_under_load_control_is_reported():
    run = dda.StaticAnalysis(small_footing(traction=C), verbose=False)
    accepted = list(run.steps(np.arange(1.0, 8.0, 1.0), limit_tolerance=0.05))
    assert run.limit is not None
    assert run.limit.message.startswith("limit load reached at load factor")
    assert "plastic flow in" in run.limit.message
    assert run.limit.plastic_cells > 0
    # the bracket lies between the inscribed hexagon's bound and the exact 2 + pi (coarse mesh)
    assert accepted[-1].load_factor == run.limit.last_accepted
    assert 0.8 * (2 + math.pi) < run.limit.load_factor < 1.3 * (2 + math.pi)
    assert_limit_top_fails_at_once(run)
    # and it holds the plateau of the same mesh pushed under displacement control (5.215 c)
    model = small_footing()
    pushed = dda.StaticAnalysis(model, verbose=False, update_geometry=False)
    footing = model.facet_tags.find(model.boundary_tag("soil_footing"))
    dofs = fem.locate_dofs_topological(pushed.V.sub(1), 1, footing)
    plateau = [-r.reaction[dofs].sum() / C for r in pushed.steps([10, 20, 40, 70, 100])]
    assert abs(plateau[-1] - plateau[-2]) < 1e-3 * plateau[-1]
    assert run.limit.last_accepted <= plateau[-1] <= run.limit.load_factor


def assert_limit_top_fails_at_once(run):
    """The top of a limit bracket fails from the last accepted state when solved at once."""
    top = dda.StaticAnalysis(small_footing(traction=C), verbose=False, initial=run.state)
    assert top.load_factor == run.limit.last_accepted
    assert not list(top.steps([run.limit.load_factor], limit_tolerance=None))
    assert top.limit is not None and top.limit.load_factor == run.limit.load_factor


@pytest.mark.slow
def test_undecided_trials_below_the_limit_are_accepted_when_decided(monkeypatch):
    """A trial whose retry runs out of pivots is decided when the bracket closes on it.

    With a budget of one pivot (for the LCP without pseudo-inertia and for the retry with
    it), nearly every plastic trial is left undecided at first: the search halves below
    it, and when the bracket closes on a trial that has an equilibrium, the trial is
    accepted and the search goes on above it (a load factor of the ramp accepted after
    trials below it). The bracket's ends check.
    """
    from dda_fenicsx.analysis import static

    monkeypatch.setattr(static, "PLASTIC_PIVOT_BUDGET", 0.0)
    monkeypatch.setattr(static, "PLASTIC_PIVOT_MINIMUM", 1)
    factors = [2.0, 4.0, 6.0]
    run = dda.StaticAnalysis(small_footing(traction=C), verbose=False)
    accepted = [r.load_factor for r in run.steps(factors, limit_tolerance=0.05)]
    assert run.limit is not None and accepted[-1] == run.limit.last_accepted
    decided_later = [
        f
        for f in factors
        if f in accepted
        and accepted.index(f) > 0
        and accepted[accepted.index(f) - 1] not in factors
    ]
    print(f"accepted {accepted}; bracket [{run.limit.last_accepted}, {run.limit.load_factor}]")
    assert decided_later  # accepted after the search went below it
    assert 0.8 * (2 + math.pi) < run.limit.last_accepted < 1.3 * (2 + math.pi)
    assert_limit_top_fails_at_once(run)


@pytest.mark.parametrize("degree", [1, 2])
def test_plastic_fields_are_written(tmp_path, degree):
    """The plastic state of every increment is in the BP output, with the result's values.

    For P2, one value per cell: the zone the largest of its points', the rest their mean.
    """
    adios2 = pytest.importorskip("adios2", reason="reading BP files needs the adios2 package")
    run = dda.StaticAnalysis(
        small_footing(degree=degree), output=tmp_path / "footing", verbose=False
    )
    results = run.run([3.0, 6.0])
    # in the stress file when the stress is DG0 (P1), else in a file of its own
    path = tmp_path / "footing_plastic.bp"
    if not path.exists():
        path = tmp_path / "footing_stress.bp"
    with adios2.FileReader(str(path)) as reader:
        names = set(reader.available_variables())
        steps = reader.num_steps()
        zone = reader.read("plastic_zone", step_selection=[steps - 1, 1]).ravel()
        multiplier = reader.read("plastic_multiplier", step_selection=[steps - 1, 1]).ravel()
    assert {
        "plastic_strain",
        "equivalent_plastic_strain",
        "plastic_zone",
        "plastic_multiplier",
    } <= names
    assert steps == 2
    last = results[-1].plastic
    cell_zone = last.per_cell(last.zone, "max")[1]
    assert np.count_nonzero(zone == 2) == np.count_nonzero(cell_zone == 2) > 0
    assert multiplier.sum() == pytest.approx(
        last.multipliers.sum() / last.points_per_cell, rel=1e-12
    )


# -- plasticity and contact in one LCP ----------------------------------------------------


def punch_model():
    """An elastic block pressed into a Mohr-Coulomb base through a frictional joint."""
    layout = dda.geometry.block_on_base(
        block_width=1.0, block_height=0.5, base_width=3.0, base_height=1.0, mesh_size=0.15
    )
    model = layout.to_model()
    soil = dda.MohrCoulomb(E=1e8, nu=0.3, cohesion=C, friction_angle=20.0, planes=6)
    model.body("base", soil, fixed="base_bottom")
    model.body("block", dda.Elastic(E=1e10, nu=0.2))
    model.joint("block", "base", dda.Joint(friction_angle=25.0, cohesion=0.2 * C))
    model.traction("block_top", (0.15 * C, -C))
    return model


def test_plasticity_and_contact_satisfy_every_complementarity_condition():
    model = punch_model()
    run = dda.StaticAnalysis(model, verbose=False)
    soil = model.bodies["base"].material
    f, _ = independent_planes(soil.cohesion, soil.friction_angle, soil.dilatancy, soil.planes)
    tan_phi = math.tan(math.radians(25.0))
    yielded = False
    for result in run.steps(np.linspace(0.5, 4.0, 8)):
        # every cell inside its yield surface; multipliers >= 0 and complementary
        stress = cell_average_stress(result)
        values = np.array([f(s) for s in stress])
        scale = C
        assert values.max() <= 1e-9 * scale
        multipliers = result.plastic.multipliers[:, : soil.planes]
        assert (multipliers >= 0).all()
        flowing = multipliers > 1e-12 * max(multipliers.max(), 1e-300)
        assert np.all(np.abs(values[flowing]) <= 1e-8 * scale)
        yielded |= bool(flowing.any())
        # interface strength on every pair; slip only where it is reached
        c = result.contacts
        length = c.tributary
        cohesion = np.where(c.state == dda.PairState.STICK, 0.2 * C, 0.0)
        strength = c.normal_force * tan_phi + cohesion * length
        force_scale = C * length
        closed = c.state != dda.PairState.OPEN
        assert np.all(np.abs(c.shear_force) <= strength + 1e-8 * force_scale)
        assert np.all(c.normal_force[closed] >= -1e-8 * force_scale[closed])
        slipping = c.state == dda.PairState.SLIP
        np.testing.assert_allclose(
            np.abs(c.shear_force[slipping]),
            c.normal_force[slipping] * tan_phi,
            atol=1e-8 * C * length.max(),
        )
        opened = c.state == dda.PairState.OPEN
        assert np.all(np.abs(c.normal_force[opened]) <= 1e-8 * force_scale[opened])
        sticking = c.state == dda.PairState.STICK
        assert np.all(np.abs(c.slip[sticking]) <= 1e-9)
        # equilibrium of the block: the contact forces carry the traction
        load = np.array([0.15 * C, -C]) * result.load_factor * 1.0
        np.testing.assert_allclose(
            c.force_on(model.body_tag("block")), -load, rtol=1e-7, atol=1e-7 * C
        )
    assert yielded, "the base must yield under the punch"


def dynamic_patch(material):
    run = dda.DynamicAnalysis(
        patch(material, -1e-3, 0.6e-3),
        1e-3,
        newmark="average-acceleration",
        load_factor=lambda t: 100.0 * t,
        verbose=False,
    )
    return run.run(40)[-1]


def test_dynamic_plastic_steps_keep_the_energy_balance():
    """Plastic dissipation closes the trapezoidal energy balance of the plastic patch.

    The balance of the same patch kept elastic is the reference: its error (2e-5) comes
    from the geometry update at 0.4 % strain, and plasticity must not add to it.
    """
    plastic = dda.MohrCoulomb(
        E=E, nu=NU, density=2000.0, cohesion=C, friction_angle=30.0, dilatancy=1.0
    )
    last = dynamic_patch(plastic)
    elastic = dynamic_patch(dda.Elastic(E=E, nu=NU, density=2000.0))
    f, _ = independent_planes(C, 30.0, 1.0, 6)
    assert (last.plastic.zone == 2).any()
    assert f(cell_average_stress(last)[0]).max() <= 1e-9 * C
    energy = last.energy
    assert energy["plastic_dissipation"] > 0.1 * energy["strain"]
    assert abs(energy["balance_error"]) <= 2.0 * abs(elastic.energy["balance_error"]) + 1e-9
    assert abs(elastic.energy["balance_error"]) < 1e-4
