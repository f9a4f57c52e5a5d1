"""Loads as UFL (dda_fenicsx.loads): tractions, body forces and pressures, hand checks.

The nodal force vector F of a load l(v) is checked through its resultants: the force
(sum of the x and y components) and the moment about the origin sum(x_i F_yi - y_i F_xi),
which equal int t ds and int (x t_y - y t_x) ds exactly when the quadrature is exact
(Lagrange bases reproduce x and y).
"""

import math

from mpi4py import MPI

import gmsh
import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh

import dda_fenicsx as dda
from dda_fenicsx.elements import gravity_form
from dda_fenicsx.loads import ExternalLoads

RHO, G = 2600.0, 9.81
EDGES = {
    "left": lambda x: np.isclose(x[0], 0.0),
    "right": lambda x: np.isclose(x[0], 1.0),
    "bottom": lambda x: np.isclose(x[1], 0.0),
    "top": lambda x: np.isclose(x[1], 1.0),
}


def unit_square(n: int = 4, degree: int = 1) -> dda.Model:
    """The unit square, one body 'square', its edges 'left', 'right', 'bottom', 'top'."""
    square = mesh.create_unit_square(MPI.COMM_WORLD, n, n)
    cells = np.arange(square.topology.index_map(2).size_local, dtype=np.int32)
    cell_tags = mesh.meshtags(square, 2, cells, np.ones_like(cells))
    facets = [mesh.locate_entities_boundary(square, 1, marker) for marker in EDGES.values()]
    values = [np.full(len(f), tag, dtype=np.int32) for tag, f in enumerate(facets, start=1)]
    order = np.argsort(np.concatenate(facets))
    facet_tags = mesh.meshtags(
        square, 1, np.concatenate(facets)[order], np.concatenate(values)[order]
    )
    model = dda.Model.from_mesh(
        square,
        cell_tags,
        facet_tags,
        body_names={"square": 1},
        boundary_names={name: tag for tag, name in enumerate(EDGES, start=1)},
        degree=degree,
    )
    model.body("square", dda.Elastic(E=1e9, nu=0.25, density=RHO))
    return model


def resultants(model: dda.Model, force: np.ndarray) -> tuple[float, float, float]:
    """(Fx, Fy, moment about the origin) of a nodal force vector."""
    x = model.function_space.tabulate_dof_coordinates()[:, :2]
    fx, fy = force[0::2], force[1::2]
    return float(fx.sum()), float(fy.sum()), float((x[:, 0] * fy - x[:, 1] * fx).sum())


@pytest.mark.parametrize("degree", [1, 2])
def test_traction_varying_in_space_has_the_hand_resultant_and_moment(degree):
    """Traction (0, a x) on the top edge: F_y = a int_0^1 x dx = a / 2, M = a int x^2 = a / 3."""
    a = 3.0e4
    model = unit_square(degree=degree)
    x = ufl.SpatialCoordinate(model.mesh)
    model.traction("top", ufl.as_vector((0.0, a * x[0])))
    loads = ExternalLoads(model, model.function_space)
    assert not loads.time_dependent
    fx, fy, moment = resultants(model, loads.vector(1.0, 0.0))
    assert fx == pytest.approx(0.0, abs=1e-9 * a)
    assert fy == pytest.approx(a / 2, rel=1e-12)
    assert moment == pytest.approx(a / 3, rel=1e-12)
    # scaled: half of it at load factor 0.5, none in the dead part
    dead, scaled = loads.parts()
    assert np.abs(dead).max() == 0.0
    np.testing.assert_allclose(loads.vector(0.5, 0.0), 0.5 * scaled, rtol=1e-15)


def test_a_dead_load_is_assembled_on_the_reference_configuration():
    """Moving the mesh changes neither a load's forces nor the configuration the mesh is in."""
    model = unit_square()
    x = ufl.SpatialCoordinate(model.mesh)
    level = fem.Constant(model.mesh, 1.0)
    model.traction("top", ufl.as_vector((0.0, level * x[0])), scaled=False)
    loads = ExternalLoads(model, model.function_space)
    reference = loads.vector(0.0, 0.0)
    moved = 2.0 * model.reference_coordinates + 0.5
    with model.configuration(moved):
        np.testing.assert_allclose(loads.vector(0.0, 0.0), reference, rtol=1e-14)
        np.testing.assert_array_equal(model.mesh.geometry.x, moved)
    np.testing.assert_array_equal(model.mesh.geometry.x, model.reference_coordinates)


def test_time_dependence_through_a_constant_and_through_functions_of_time():
    q = 1.0e4
    model = unit_square()
    x = ufl.SpatialCoordinate(model.mesh)
    level = fem.Constant(model.mesh, 0.0)
    model.traction("top", ufl.as_vector((level, 0.0)), scaled=False)  # F_x = level
    model.traction("bottom", lambda t: (0.0, -q * t), scaled=False)  # F_y = -q t
    # a UFL expression of t: F_y = -q t^2 int_0^1 x dx = -q t^2 / 2, scaled
    model.traction("right", lambda t: ufl.as_vector((0.0, -q * t**2 * x[1])), scaled=True)
    loads = ExternalLoads(model, model.function_space)
    assert loads.time_dependent
    for t in (0.5, 1.0):
        level.value = 3.0 * t
        fx, fy, _ = resultants(model, loads.vector(2.0, t))
        assert fx == pytest.approx(3.0 * t, rel=1e-12)
        assert fy == pytest.approx(-q * t - 2.0 * q * t**2 / 2, rel=1e-12)
        dead, scaled = loads.parts(time=t)
        assert resultants(model, dead)[1] == pytest.approx(-q * t, rel=1e-12)
        assert resultants(model, scaled)[1] == pytest.approx(-q * t**2 / 2, rel=1e-12)


def test_a_ufl_body_force_equals_gravity():
    """Body force b = (0, -rho g) on all bodies (or the named one) gives gravity's forces."""
    model = unit_square()
    model.gravity((0.0, -G))
    gravity = ExternalLoads(model, model.function_space).vector(0.0, 0.0)
    assert resultants(model, gravity)[1] == pytest.approx(-RHO * G, rel=1e-12)
    model.gravity((0.0, 0.0))
    rho = fem.Constant(model.mesh, RHO)
    model.body_force(ufl.as_vector((0.0, -rho * G)), scaled=False)
    np.testing.assert_allclose(
        ExternalLoads(model, model.function_space).vector(0.0, 0.0), gravity, rtol=1e-12
    )
    constant = unit_square()
    constant.body_force((0.0, -RHO * G), bodies="square")
    np.testing.assert_allclose(
        ExternalLoads(constant, constant.function_space).vector(1.0, 0.0), gravity, rtol=1e-12
    )


def test_pressure_on_the_edges_of_the_square():
    """-p n: zero net force and moment on the closed boundary, (0, -p) on the top edge."""
    p = 5.0e3
    model = unit_square()
    for edge in EDGES:
        model.pressure(edge, p)
    fx, fy, moment = resultants(model, ExternalLoads(model, model.function_space).vector(1, 0))
    assert max(abs(fx), abs(fy), abs(moment)) < 1e-12 * p
    top = unit_square()
    top.pressure("top", p)
    fx, fy, moment = resultants(top, ExternalLoads(top, top.function_space).vector(1.0, 0.0))
    assert fx == pytest.approx(0.0, abs=1e-12 * p)
    assert fy == pytest.approx(-p, rel=1e-12)
    assert moment == pytest.approx(-p / 2, rel=1e-12)


def test_hydrostatic_pressure_gives_the_buoyancy():
    """Pressure rho g (1 - y) on the closed boundary: -int p n ds = -int grad p dA = (0, rho g)."""
    model = unit_square()
    x = ufl.SpatialCoordinate(model.mesh)
    for edge in EDGES:
        model.pressure(edge, RHO * G * (1.0 - x[1]))
    fx, fy, _ = resultants(model, ExternalLoads(model, model.function_space).vector(1.0, 0.0))
    assert fx == pytest.approx(0.0, abs=1e-12 * RHO * G)
    assert fy == pytest.approx(RHO * G, rel=1e-12)


def test_pressure_on_a_curved_boundary():
    """A disk of radius R: zero net force on its rim, (0, -2 p R) on the upper half."""
    radius, p = 0.5, 2.0e3
    if not gmsh.isInitialized():
        gmsh.initialize()
    gmsh.model.add("disk_for_pressure")
    geo = gmsh.model.geo
    centre, east, west = (geo.addPoint(x, 0.0, 0.0) for x in (0.0, radius, -radius))
    upper = geo.addCircleArc(east, centre, west)
    lower = geo.addCircleArc(west, centre, east)
    disk = geo.addPlaneSurface([geo.addCurveLoop([upper, lower])])
    geo.synchronize()
    gmsh.model.addPhysicalGroup(2, [disk], name="disk")
    gmsh.model.addPhysicalGroup(1, [upper], name="upper")
    gmsh.model.addPhysicalGroup(1, [lower], name="lower")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.1)
    gmsh.model.mesh.generate(2)
    model = dda.Model.from_gmsh(gmsh.model)
    gmsh.model.remove()
    model.body("disk", dda.Elastic(E=1e9, nu=0.25))
    model.pressure("upper", p)
    half = resultants(model, ExternalLoads(model, model.function_space).vector(1.0, 0.0))
    assert half[0] == pytest.approx(0.0, abs=1e-12 * p)
    assert half[1] == pytest.approx(-2.0 * p * radius, rel=1e-12)
    model.pressure("lower", lambda t: p * t, scaled=False)
    fx, fy, moment = resultants(model, ExternalLoads(model, model.function_space).vector(1, 1))
    assert max(abs(fx), abs(fy), abs(moment)) < 1e-12 * p


def test_the_constant_loads_give_exactly_the_unit_component_vectors():
    """Gravity and (tx, ty): tx F(1, 0) + ty F(0, 1) of int d . v ds, as assembled so far."""
    model = unit_square(degree=2)
    model.gravity((0.0, -G))
    model.traction("left", (2.5e3, -1.5e3))
    model.traction("top", (0.0, -4.0e3), scaled=False)
    V = model.function_space
    v = ufl.TestFunction(V)
    direction = fem.Constant(model.mesh, np.zeros(2))
    ds = ufl.Measure("ds", domain=model.mesh, subdomain_data=model.facet_tags)
    material = model.bodies["square"].material
    forms = [
        (False, model.gravity_vector, gravity_form(v, material, direction, model.measure()((1,))))
    ]
    forms += [
        (t.scaled, t.value, ufl.inner(direction, v) * ds(t.boundary)) for t in model.tractions
    ]
    expected = {False: np.zeros(2 * V.dofmap.index_map.size_local)}
    expected[True] = np.zeros_like(expected[False])
    for scaled, value, form in forms:
        compiled = fem.form(form)
        units = []
        for component in (0, 1):
            direction.value[:] = np.eye(2)[component]
            units.append(fem.assemble_vector(compiled).array.copy())
        expected[scaled] += value[0] * units[0] + value[1] * units[1]
    loads = ExternalLoads(model, V)
    dead, scaled = loads.parts()
    np.testing.assert_array_equal(dead, expected[False])
    np.testing.assert_array_equal(scaled, expected[True])
    np.testing.assert_array_equal(loads.vector(0.7, 0.0), expected[False] + 0.7 * expected[True])


def test_bad_loads_are_refused_with_a_clear_message():
    model = unit_square()
    x = ufl.SpatialCoordinate(model.mesh)
    with pytest.raises(ValueError, match=r"unknown boundary 'lid'.*\['bottom', 'left'"):
        model.traction("lid", (0.0, 1.0))
    with pytest.raises(ValueError, match=r"unknown body 'wall'"):
        model.body_force((0.0, 1.0), bodies=["wall"])
    with pytest.raises(ValueError, match=r"traction on 'top'.*NaN or inf"):
        model.traction("top", (math.nan, 0.0))
    with pytest.raises(ValueError, match=r"pressure on 'top'.*finite"):
        model.pressure("top", math.inf)
    with pytest.raises(ValueError, match=r"traction on 'top' must be a UFL vector .*\(2,\)"):
        model.traction("top", x[0])
    with pytest.raises(ValueError, match=r"body force on all bodies must be a UFL vector"):
        model.body_force(ufl.grad(x))
    with pytest.raises(ValueError, match=r"pressure on 'left' must be a UFL scalar"):
        model.pressure("left", x)
    with pytest.raises(TypeError, match=r"pressure on 'left' must be a number"):
        model.pressure("left", (1.0, 0.0))
    with pytest.raises(ValueError, match=r"Constant with NaN or inf"):
        model.traction("top", fem.Constant(model.mesh, (0.0, math.nan)))
    # a function of position is not a function of time
    with pytest.raises(TypeError, match=r"load function f\(t\).*SpatialCoordinate"):
        model.traction("top", lambda point: (0.0, -1e4 * point[1]))
    # math on the symbolic time of a function that returns UFL
    with pytest.raises(TypeError, match=r"UFL operations"):
        model.traction("top", lambda t: ufl.as_vector((0.0, math.sin(t) * x[0])))
    with pytest.raises(ValueError, match=r"traction on 'top' at t = 0.*NaN or inf"):
        model.traction("top", lambda t: (0.0, math.nan))
    assert model.tractions == [] and model.pressures == [] and model.body_forces == []
    # a load that becomes NaN while the analysis runs is named
    level = fem.Constant(model.mesh, 1.0)
    model.pressure("right", level * x[1])
    model.traction("left", lambda t: (0.0, math.nan if t > 0.5 else 1.0))
    loads = ExternalLoads(model, model.function_space)
    level.value = math.nan
    with pytest.raises(ValueError, match=r"pressure on 'right' is NaN or inf at t = 0"):
        loads.vector(1.0, 0.0)
    level.value = 1.0
    with pytest.raises(ValueError, match=r"traction on 'left' at t = 1.*NaN or inf"):
        loads.vector(1.0, 1.0)


def test_user_stiffness_terms():
    """An elastic foundation k u . v dx: 1^T K e_x = k * area, on the body's cells only."""
    k = 2.0e6
    model = unit_square()
    V = model.function_space
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    assert model.user_stiffness_form(u, v) is None
    model.add_form("square", lambda u, v, dx: k * ufl.inner(u, v) * dx)
    model.add_form(1, lambda u, v, dx: 0.5 * k * u[1] * v[1] * dx)
    matrix = fem.assemble_matrix(fem.form(model.user_stiffness_form(u, v))).to_dense()
    along_x = np.tile([1.0, 0.0], len(matrix) // 2)
    along_y = np.tile([0.0, 1.0], len(matrix) // 2)
    assert np.ones(len(matrix)) @ matrix @ along_x == pytest.approx(k, rel=1e-12)
    assert np.ones(len(matrix)) @ matrix @ along_y == pytest.approx(1.5 * k, rel=1e-12)
    with pytest.raises(TypeError, match="term must be a function"):
        model.add_form("square", k)
    with pytest.raises(TypeError, match="not a UFL form"):
        model.add_form("square", lambda u, v, dx: k * ufl.inner(u, v))
    with pytest.raises(ValueError, match="must be bilinear"):
        model.add_form("square", lambda u, v, dx: v[0] * dx)
    with pytest.raises(ValueError, match="unknown body 'slab'"):
        model.add_form("slab", lambda u, v, dx: k * ufl.inner(u, v) * dx)
    assert len(model.stiffness_terms) == 2


def test_configurations_and_the_reference():
    model = unit_square()
    reference = model.reference_coordinates
    with pytest.raises(ValueError, match="read-only"):
        reference[0, 0] = 1.0
    shifted = reference[:, :2] + 0.25
    with pytest.raises(RuntimeError, match="inside"):
        with model.configuration(shifted):
            np.testing.assert_array_equal(model.mesh.geometry.x[:, :2], shifted)
            raise RuntimeError("inside")
    np.testing.assert_array_equal(model.mesh.geometry.x, reference)
    with pytest.raises(ValueError, match="shape"):
        with model.configuration(reference[:3]):
            pass
