"""Closed-form block operators and the vectorized map T against the UFL reference path."""

import functools
import operator

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
import scipy.sparse
import ufl
from dolfinx import fem

import dda_fenicsx as dda
from dda_fenicsx._compat import matrix_to_scipy
from dda_fenicsx.block_operators import BlockOperators
from dda_fenicsx.elements import gravity_form, mass_form, stiffness_form, strain
from dda_fenicsx.generalized import GeneralizedCoordinates

G = 9.81
ROCK = dda.Elastic(E=3e9, nu=0.25, density=2600.0)
SOFT = dda.Elastic(E=2e7, nu=0.3, density=1800.0, plane="stress")


def stack_model(kinds, degree=1, mesh_size=0.25):
    """A stack of blocks on a base; ``kinds`` gives the base's kind, then each block's."""
    layout = dda.geometry.stack(len(kinds) - 1, mesh_size=mesh_size, conforming=False)
    model = layout.to_model(degree=degree)
    for (name, kind), material in zip(
        zip(model.bodies, kinds, strict=True), [ROCK, SOFT] * len(kinds), strict=False
    ):
        model.body(name, material, kind=kind)
    return model


def reference_operators(model):
    """The UFL operators over all bodies (mass and gravity on the reference mesh)."""
    V = model.function_space
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    g = fem.Constant(model.mesh, np.array([0.3, -G]))
    bodies = list(model.bodies.values())
    total = functools.partial(functools.reduce, operator.add)
    stiffness = total(stiffness_form(u, v, b.material, model.measure(b.tag)) for b in bodies)
    mass = total(mass_form(u, v, b.material, model.measure(b.tag)) for b in bodies)
    load = total(gravity_form(v, b.material, g, model.measure(b.tag)) for b in bodies)
    with model.configuration(model.reference_coordinates):
        M = matrix_to_scipy(fem.assemble_matrix(fem.form(mass))).tocsr()
        F = fem.assemble_vector(fem.form(load)).array.copy()
    return fem.form(stiffness), M, F, np.array([0.3, -G])


def rotated(model, angle=0.4, shift=(0.1, -0.05), strain_of=None):
    """Coordinates with every non-base body turned about its centroid (and strained)."""
    x = model.mesh.geometry.x.copy()
    for name in list(model.bodies)[1:]:
        nodes = model.body_nodes(name)
        center = x[nodes, :2].mean(axis=0)
        cos, sin = np.cos(angle), np.sin(angle)
        F = np.array([[cos, -sin], [sin, cos]])
        if strain_of is not None:
            F = F @ (np.eye(2) + strain_of)
        x[nodes, :2] = center + np.asarray(shift) + (x[nodes, :2] - center) @ F.T
    return x


def relative_error(closed, reference):
    difference = closed - reference
    scale = abs(reference).max() if scipy.sparse.issparse(reference) else np.abs(reference).max()
    if scipy.sparse.issparse(difference):
        return abs(difference).max() / scale
    return np.abs(difference).max() / scale


def check_operators(model, coordinates=None):
    """Every closed-form operator equals its UFL-reduced counterpart, at ``coordinates``."""
    stiffness, M, F, g = reference_operators(model)
    V = model.function_space
    stress_space = fem.functionspace(model.mesh, ("DG", model.degree - 1, (2, 2)))
    stress = fem.Function(stress_space)
    rng = np.random.default_rng(3)
    stress.x.array[:] = 1e6 * rng.standard_normal(len(stress.x.array))
    internal = fem.form(ufl.inner(stress, strain(ufl.TestFunction(V))) * model.measure())
    cells = fem.functionspace(model.mesh, ("DG", 0))
    coefficient = fem.Function(cells)
    coefficient.x.array[:] = rng.uniform(1.0, 2.0, len(coefficient.x.array))
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    pseudo = fem.form(coefficient * ufl.inner(u, v) * ufl.dx)
    with model.configuration(model.mesh.geometry.x if coordinates is None else coordinates):
        generalized = GeneralizedCoordinates(model, V)
        blocks = BlockOperators(model, generalized)
        K = generalized.reduce(matrix_to_scipy(fem.assemble_matrix(stiffness)).tocsr())
        closed_K = blocks.fe_part(matrix_to_scipy(fem.assemble_matrix(stiffness))) + (
            blocks.stiffness()
        )
        area = fem.assemble_scalar(fem.form(1.0 * model.measure()))
        assert abs(closed_K - K).max() <= 1e-10 * ROCK.E * area
        closed_M = blocks.fe_part(M) + blocks.mass()
        assert relative_error(closed_M, generalized.reduce(M)) <= 1e-10
        gravity = blocks.gravity(g)
        reduced = generalized.reduce_vector(F)
        fe = generalized.fe_dofs
        gravity[: len(fe)] = F[fe]
        assert relative_error(gravity, reduced) <= 1e-10
        closed_internal = blocks.internal(stress)
        f_int = generalized.reduce_vector(fem.assemble_vector(internal).array)
        closed_internal[: len(fe)] = f_int[: len(fe)]
        scale = np.abs(stress.x.array).max() * area  # rigid bodies: f_int is round-off
        assert np.abs(closed_internal - f_int).max() <= 1e-10 * scale
        nodal_pseudo = matrix_to_scipy(fem.assemble_matrix(pseudo))
        closed_pseudo = blocks.fe_part(nodal_pseudo) + blocks.pseudo_mass(coefficient.x.array)
        assert relative_error(closed_pseudo, generalized.reduce(nodal_pseudo)) <= 1e-10
    return generalized, blocks


def test_rigid_stack_reduced_mass_is_diagonal_and_invariant_under_rotation():
    model = stack_model(["rigid", "rigid", "rigid"])
    _, blocks = check_operators(model)
    before = blocks.mass().toarray()
    generalized, blocks = check_operators(model, rotated(model))
    with model.configuration(rotated(model)):
        generalized.update()
        turned = blocks.mass().toarray()
    assert np.abs(turned - before).max() <= 1e-12 * np.abs(before).max()
    block = turned[3:6, 3:6]  # the first block: diag(m, m, J) about its centroid
    assert block[0, 0] == pytest.approx(SOFT.density * 0.5, rel=1e-12)
    assert block[2, 2] == pytest.approx(SOFT.density * 0.5 * (1.0 + 0.25) / 12.0, rel=1e-12)
    assert np.abs(block - np.diag(np.diag(block))).max() <= 1e-12 * block.max()
    assert blocks.stiffness().nnz == 0
    # without DDA blocks the mass and the empty stiffness are formed once, read-only
    assert blocks.mass() is blocks.mass() and blocks.stiffness() is blocks.stiffness()
    with pytest.raises(ValueError, match="read-only"):
        blocks.mass().data[0] = 0.0


def test_dda_blocks_in_a_strained_turned_configuration():
    model = stack_model(["rigid", "dda", "dda"])
    check_operators(model)
    strained = rotated(model, 0.3, strain_of=np.array([[0.02, 0.01], [0.0, -0.03]]))
    generalized, blocks = check_operators(model, strained)
    with model.configuration(strained):
        generalized.update()
        K = blocks.stiffness().toarray()
        area = fem.assemble_scalar(fem.form(1.0 * model.measure(model.body_tag("block0"))))
    first = generalized.reduced[1].offset + 3
    assert np.allclose(K[first : first + 3, first : first + 3], area * SOFT.matrix(), rtol=1e-12)


def test_operators_in_an_arbitrary_configuration_and_p2():
    """Not a block motion: the closed forms still equal the reduced UFL operators."""
    for degree in (1, 2):
        model = stack_model(["dda", "rigid", "dda"], degree=degree)
        x = model.mesh.geometry.x.copy()
        x[:, :2] += 0.01 * np.random.default_rng(1).standard_normal(x[:, :2].shape)
        check_operators(model, x)


def test_mixed_model_with_an_fe_body():
    model = stack_model(["fe", "rigid", "dda", "fe"])
    check_operators(model, rotated(model, 0.2))


def test_operators_after_dynamic_steps():
    model = stack_model(["rigid", "rigid", "dda"], mesh_size=0.5)
    model.body("base", ROCK, kind="rigid", fixed="base_bottom")
    model.default_joint = dda.Joint(friction_angle=30.0)
    model.gravity((0.0, -G))
    run = dda.DynamicAnalysis(model, 2e-3, verbose=False)
    run.run(3)
    moved = run.state.coordinates
    assert np.abs(moved - model.reference_coordinates).max() > 0
    check_operators(model, moved)


def test_curved_geometry_is_refused():
    layout = dda.geometry.stack(1, mesh_size=0.5, mesh_order=2)
    model = layout.to_model(degree=2)
    for name in model.bodies:
        model.body(name, ROCK, kind="rigid")
    with pytest.raises(ValueError, match="order 1"):
        BlockOperators(model, GeneralizedCoordinates(model, model.function_space))


# -- the map T ---------------------------------------------------------------------
def test_map_is_the_block_motion_at_the_nodes():
    model = stack_model(["fe", "rigid", "dda", "rigid"], degree=2)
    V = model.function_space
    with model.configuration(rotated(model, 0.7)):
        generalized = GeneralizedCoordinates(model, V)
        x = V.tabulate_dof_coordinates()[:, :2]
        q = np.random.default_rng(5).standard_normal(generalized.num)
        expected = np.zeros(generalized.num_nodal)
        fe = generalized.fe_dofs
        expected[fe] = q[: len(fe)]
        for body in generalized.reduced:
            cells = model.bodies[body.name].cells
            area = fem.assemble_scalar(fem.form(1.0 * model.measure(body.tag)))
            nodes = np.unique(V.dofmap.list[cells])
            c = (
                np.array(
                    [
                        fem.assemble_scalar(
                            fem.form(ufl.SpatialCoordinate(model.mesh)[i] * model.measure(body.tag))
                        )
                        for i in (0, 1)
                    ]
                )
                / area
            )
            assert np.allclose(generalized.centers[generalized.reduced.index(body)], c, rtol=1e-12)
            dx, dy = (x[nodes] - c).T
            u0, v0, theta, *rest = q[body.offset : body.offset + body.count]
            ex, ey, gamma = rest if rest else (0.0, 0.0, 0.0)
            expected[2 * nodes] = u0 - theta * dy + ex * dx + 0.5 * gamma * dy
            expected[2 * nodes + 1] = v0 + theta * dx + ey * dy + 0.5 * gamma * dx
        U = generalized.expand(q)
        assert np.abs(U - expected).max() <= 1e-12 * np.abs(expected).max()
        # T^T: the work of nodal forces f on U = T q is the work of T^T f on q
        f = np.random.default_rng(6).standard_normal(generalized.num_nodal)
        assert generalized.reduce_vector(f) @ q == pytest.approx(f @ expected, rel=1e-12)
        A = scipy.sparse.random(generalized.num_nodal, generalized.num_nodal, 0.01, rng=7)
        assert generalized.reduce(A) @ q == pytest.approx(
            generalized.reduce_vector(A @ expected), rel=1e-12
        )
        assert generalized.reduce_columns(A) @ q == pytest.approx(A @ expected, rel=1e-12)
        assert (generalized.reduce_rows(A.T) @ f) == pytest.approx(
            generalized.reduce_vector(A.T @ f), rel=1e-12
        )
        # distribute: statically equivalent nodal forces, T^T f = r
        r = np.random.default_rng(8).standard_normal(generalized.num)
        assert generalized.reduce_vector(generalized.distribute(r)) == pytest.approx(r, rel=1e-10)


def test_motion_turns_the_nodes_exactly():
    model = stack_model(["rigid", "rigid", "dda"])
    V = model.function_space
    generalized = GeneralizedCoordinates(model, V)
    x = V.tabulate_dof_coordinates()[:, :2]
    q = np.zeros(generalized.num)
    body = generalized.reduced[1]
    q[body.offset : body.offset + 3] = (0.1, -0.2, 0.5)
    moved = generalized.motion(q).reshape(-1, 2)
    nodes = np.unique(V.dofmap.list[model.bodies[body.name].cells])
    c = generalized.centers[1]
    R = np.array([[np.cos(0.5), -np.sin(0.5)], [np.sin(0.5), np.cos(0.5)]])
    expected = (0.1, -0.2) + (x[nodes] - c) @ R.T - (x[nodes] - c)
    assert np.abs(moved[nodes] - expected).max() <= 1e-14
    others = np.setdiff1d(np.arange(len(moved)), nodes)
    assert np.abs(moved[others]).max() == 0.0


@pytest.mark.parametrize("degree", [1, 2])
def test_compiled_body_centroids_equal_the_array_code(monkeypatch, degree):
    """The compiled centroids are the numpy code's, bit for bit, on a moved geometry."""
    from dda_fenicsx import compiled

    if not compiled.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    model = stack_model(["rigid", "rigid", "dda", "fe"], degree=degree)
    generalized = GeneralizedCoordinates(model, model.function_space)
    x = model.mesh.geometry.x.copy()
    x[:, :2] += 1e-3 * np.random.default_rng(3).standard_normal(x[:, :2].shape)
    centers = {}
    for mode in (True, False):
        monkeypatch.setattr(compiled, "USE_NUMBA", mode)
        centers[mode] = generalized.body_centroids(x)
    assert centers[True].shape == (3, 2)
    np.testing.assert_array_equal(centers[True], centers[False])


@pytest.mark.parametrize("degree", [1, 2])
@pytest.mark.parametrize("kernels", [True, False])
def test_the_map_holds_the_lever_arms_of_the_dof_coordinates(degree, kernels, monkeypatch):
    """T on a moved geometry: the lever arms ``x - c`` of the dofs' own coordinates.

    Each reduced node's rows of T are (1, 0, -dy, [dx, 0, dy / 2]) and (0, 1, dx, [0, dy,
    dx / 2]) with (dx, dy) its dof coordinates (``tabulate_dof_coordinates``) less its
    body's centroid, exactly.
    """
    from dda_fenicsx import compiled

    monkeypatch.setattr(compiled, "USE_NUMBA", kernels and compiled.HAVE_NUMBA)
    model = stack_model(["rigid", "dda", "rigid"], degree=degree)
    x = model.mesh.geometry.x.copy()
    x[:, :2] += 0.01 * np.random.default_rng(2).standard_normal(x[:, :2].shape)
    generalized = GeneralizedCoordinates(model, model.function_space)
    with model.configuration(x):
        generalized.update()
        coordinates = model.function_space.tabulate_dof_coordinates()[:, :2]
        T = generalized.T.toarray()
        equal = np.testing.assert_array_equal
        for index, body in enumerate(generalized.reduced):
            dx, dy = (coordinates[body.blocks] - generalized.centers[index]).T
            ux, uy, column = 2 * body.blocks, 2 * body.blocks + 1, body.offset
            equal(T[ux, column], 1.0)
            equal(T[uy, column + 1], 1.0)
            equal(T[ux, column + 2], -dy)
            equal(T[uy, column + 2], dx)
            if body.kind == "dda":
                equal(T[ux, column + 3], dx)
                equal(T[uy, column + 4], dy)
                equal(T[ux, column + 5], 0.5 * dy)
                equal(T[uy, column + 5], 0.5 * dx)
