"""FEniCSx composability: UFL loads and terms in an analysis, PETSc options (hand checks)."""

import numpy as np
import pytest
import ufl
from dolfinx import fem

import dda_fenicsx as dda

RHO, G = 2600.0, 9.81
WIDTH = 1.0  # the block of the block_on_base fixture


@pytest.fixture
def model(block_on_base):
    return block_on_base(dda.Joint(friction_angle=30.0), mesh_size=0.25)


def _weight(model) -> float:
    """The total weight of the model, integrated on the reference mesh."""
    area = fem.assemble_scalar(fem.form(fem.Constant(model.mesh, 1.0) * ufl.dx))
    return RHO * G * area


def _vertical_reaction(result) -> float:
    return float(result.reaction[1::2].sum())


def test_a_ufl_traction_varying_in_space_and_time(model):
    """T = (0, -a x c) on the block top, c a fem.Constant changed between increments."""
    x = ufl.SpatialCoordinate(model.mesh)
    a = 2.0e4
    c = fem.Constant(model.mesh, 1.0)
    model.traction("block_top", ufl.as_vector((0.0, -a * (x[0] + 1.0) * c)), scaled=False)
    run = dda.StaticAnalysis(model, verbose=False)
    top = model.facet_tags.find(model.boundary_tag("block_top"))
    V = model.function_space
    xs = V.tabulate_dof_coordinates()[fem.locate_dofs_topological(V, 1, top), 0]
    x0, x1 = xs.min(), xs.max()  # the block top spans [x0, x1]
    resultant = a * ((x1 + 1.0) ** 2 - (x0 + 1.0) ** 2) / 2.0
    weight = _weight(model)
    for value in (1.0, 2.5):
        c.value = value
        result = run.run([run.load_factor + 1.0])[-1]
        expected = weight + value * resultant
        error = abs(_vertical_reaction(result) - expected) / expected
        print(f"c = {value}: reaction {_vertical_reaction(result):.6e}, hand {expected:.6e}, ")
        print(f"relative error {error:.1e}")
        assert error < 1e-9


def test_a_traction_given_as_a_function_of_the_load_factor(model):
    q = 3.0e4
    model.traction("block_top", lambda t: (0.0, -q * t * t), scaled=False)
    run = dda.StaticAnalysis(model, verbose=False)
    weight = _weight(model)
    for load_factor in (0.5, 1.0):
        result = run.run([load_factor])[-1]
        expected = weight + q * load_factor**2 * WIDTH
        assert abs(_vertical_reaction(result) - expected) / expected < 1e-9


def test_a_ufl_body_force_equals_gravity(block_on_base):
    joint = dda.Joint(friction_angle=30.0)
    with_gravity = block_on_base(joint, mesh_size=0.25)
    with_force = block_on_base(joint, mesh_size=0.25)
    with_force.gravity((0.0, 0.0))
    with_force.body_force(ufl.as_vector((0.0, -RHO * G)), scaled=False)
    a = dda.StaticAnalysis(with_gravity, verbose=False).run([1.0])[-1]
    b = dda.StaticAnalysis(with_force, verbose=False).run([1.0])[-1]
    scale = np.abs(a.displacement.x.array).max()
    assert np.abs(a.displacement.x.array - b.displacement.x.array).max() <= 1e-9 * scale
    assert abs(_vertical_reaction(b) - _weight(with_force)) / _weight(with_force) < 1e-9


def test_a_user_term_elastic_foundation_holds_a_frictionless_block(block_on_base):
    """An elastic foundation (a user term) holds a frictionless block: u = (b / k, 0).

    A horizontal body force b on a block on a frictionless joint, held by a foundation
    k u . v dx on the block, no gravity: the block translates without strain.
    """
    model = block_on_base(dda.Joint(friction_angle=0.0), mesh_size=0.25)
    model.gravity((0.0, 0.0))
    k, b = 1.0e9, 2.0e4
    model.add_form("block", lambda u, v, dx: k * ufl.inner(u, v) * dx)
    model.body_force((b, 0.0), bodies="block")
    run = dda.StaticAnalysis(model, verbose=False)
    result = run.run([1.0])[-1]
    nodes = model.body_nodes("block")
    u = result.displacement.x.array.reshape(-1, 2)[nodes]
    print(f"block u_x {u[:, 0].mean():.9e} (spread {np.ptp(u[:, 0]):.1e}), hand {b / k:.9e}")
    assert np.abs(u[:, 0] - b / k).max() <= 1e-9 * (b / k)
    assert np.abs(u[:, 1]).max() <= 1e-9 * (b / k)
    assert result.equilibrium_residual < 1e-9


def test_petsc_options_switch_the_factorization(model):
    default = dda.StaticAnalysis(model, verbose=False)
    reference = default.run([1.0])[-1]
    assert default.factorization == "mumps"
    other = dda.StaticAnalysis(
        model, verbose=False, petsc_options={"pc_factor_mat_solver_type": "superlu"}
    )
    result = other.run([1.0])[-1]
    assert other.factorization != default.factorization
    assert "superlu" in other.factorization
    scale = np.abs(reference.displacement.x.array).max()
    difference = np.abs(result.displacement.x.array - reference.displacement.x.array).max()
    assert difference <= 1e-8 * scale
    with pytest.raises(ValueError, match="solver"):
        dda.StaticAnalysis(
            model, verbose=False, petsc_options={"pc_factor_mat_solver_type": "nonsense"}
        )
