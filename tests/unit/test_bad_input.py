"""Bad input gets a clear error that names the problem."""

import math
import warnings

import numpy as np
import pytest
from conftest import WEIGHT

import dda_fenicsx as dda


def test_unknown_body_and_boundary_tags_are_named(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    with pytest.raises(ValueError, match=r"unknown body 'wall'.*\['base', 'block'\]"):
        model.body("wall", dda.Elastic(E=1e9, nu=0.2))
    with pytest.raises(ValueError, match=r"unknown boundary 'top'.*block_top"):
        model.fix("top")
    with pytest.raises(ValueError, match="unknown body or boundary 'slab'"):
        model.joint("slab", "base", dda.Joint())


def test_plane_strain_poisson_half_and_non_positive_modulus():
    with pytest.raises(ValueError, match="plane-strain"):
        dda.Elastic(E=1e9, nu=0.5)
    with pytest.raises(ValueError, match="E must be > 0"):
        dda.Elastic(E=0.0, nu=0.3)


def test_joint_constants_are_checked():
    with pytest.raises(ValueError, match="friction_angle"):
        dda.Joint(friction_angle=95.0)
    with pytest.raises(ValueError, match="cohesion"):
        dda.Joint(friction_angle=30.0, cohesion=-1.0)
    with pytest.raises(ValueError, match="residual_cohesion"):
        dda.Joint(friction_angle=30.0, cohesion=1.0, residual_cohesion=2.0)
    with pytest.raises(ValueError, match="normal_stiffness"):
        dda.Joint(normal_stiffness=0.0)


def test_overlapping_bodies_at_the_start_are_refused(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    x = model.mesh.geometry.x
    block_nodes = np.unique(
        dda._compat.geometry_dofmap(model.mesh)[model.bodies["block"].cells].ravel()
    )
    x[block_nodes, 1] -= 0.02  # push the block 2 cm into the base
    with pytest.raises(ValueError, match=r"'(block|base)' and '(block|base)' overlap by 0.02"):
        dda.StaticAnalysis(model, verbose=False)


def test_body_with_no_cells_is_named():
    from mpi4py import MPI

    from dolfinx import mesh

    square = mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    cells = np.arange(square.topology.index_map(2).size_local, dtype=np.int32)
    tags = mesh.meshtags(square, 2, cells, np.ones_like(cells))
    with pytest.raises(ValueError, match=r"body 'ghost' \(cell tag 7\) has no cells"):
        dda.Model.from_mesh(square, tags, body_names={"solid": 1, "ghost": 7})


def test_bodies_sharing_nodes_are_refused():
    from mpi4py import MPI

    from dolfinx import mesh

    square = mesh.create_unit_square(MPI.COMM_WORLD, 4, 4)
    midpoints = mesh.compute_midpoints(square, 2, np.arange(32, dtype=np.int32))
    values = np.where(midpoints[:, 0] < 0.5, 1, 2).astype(np.int32)
    tags = mesh.meshtags(square, 2, np.arange(32, dtype=np.int32), values)
    model = dda.Model.from_mesh(square, tags, body_names={"left": 1, "right": 2})
    model.body("left", dda.Elastic(E=1e9, nu=0.2))
    model.body("right", dda.Elastic(E=1e9, nu=0.2))
    with pytest.raises(ValueError, match="share 5 mesh nodes"):
        model.check()


def test_body_without_material_is_named(block_on_base):
    model = dda.geometry.block_on_base().to_model()
    model.body("base", dda.Elastic(E=1e9, nu=0.2))
    with pytest.raises(ValueError, match=r"bodies \['block'\] have no material"):
        dda.StaticAnalysis(model)


def test_joint_between_bodies_that_never_meet_warns(rock):
    model = dda.geometry.stack(3).to_model()
    for name in model.body_names:
        model.body(name, rock)
    model.fix("base_bottom")
    model.joint("base", "block2", dda.Joint(friction_angle=30.0))
    model.joint("base", "block0", dda.Joint(friction_angle=30.0))
    with pytest.warns(UserWarning, match="joint between 'base' and 'block2'"):
        dda.StaticAnalysis(model, verbose=False)


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_nan_loads_are_refused(block_on_base, value):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    with pytest.raises(ValueError, match="NaN or inf"):
        model.traction("block_left", (value, 0.0))
    with pytest.raises(ValueError, match="NaN or inf"):
        model.gravity((0.0, value))
    with pytest.raises(ValueError, match="NaN or inf"):
        model.prescribe("block_left", (value, None))
    run = dda.StaticAnalysis(model, verbose=False)
    with pytest.raises(ValueError, match="load factor nan is not finite|load factor inf"):
        run.run([value])


def test_nan_density_is_refused():
    with pytest.raises(ValueError, match="density must be finite"):
        dda.Elastic(E=1e9, nu=0.2, density=math.nan)


def test_no_warning_for_a_well_defined_model(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        results = dda.StaticAnalysis(model, verbose=False).run([1.0])
    assert len(results) == 1
    # and the answer is the right one: the contacts carry the block's weight
    assert results[0].contacts.normal_force.sum() == pytest.approx(WEIGHT, rel=1e-8)


# -- geometry and input that must not be accepted silently ---------------------------------
RIGID_ROCK = dda.Elastic(E=5e10, nu=0.25, density=2600.0)


def rigid_block_on_base() -> dda.Model:
    """A rigid block on a rigid base, one element per block: a fast dynamic model."""
    model = dda.geometry.block_on_base(
        base_width=4.0, base_height=0.5, mesh_size=0.5, block_mesh_size=1.0, conforming=False
    ).to_model()
    model.body("base", RIGID_ROCK, kind="rigid", fixed="base_bottom")
    model.body("block", RIGID_ROCK, kind="rigid")
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    model.gravity((0.0, -9.81))
    return model


def fold_a_cell(mesh, cells: np.ndarray, mode: str) -> None:
    """Move a node across ("fold") or onto ("flatten") the opposite edge of a cell.

    The node is the one of ``cells`` nearest their centre, and the cell one of its cells.
    """
    dofmap = dda._compat.geometry_dofmap(mesh)[:, :3]
    x = mesh.geometry.x
    nodes = np.unique(dofmap[cells])
    centre = x[nodes, :2].mean(axis=0)
    node = nodes[np.argmin(np.linalg.norm(x[nodes, :2] - centre, axis=1))]
    cell = cells[np.flatnonzero((dofmap[cells] == node).any(axis=1))[0]]
    a, b = (x[n, :2] for n in dofmap[cell] if n != node)
    along = (b - a) / np.linalg.norm(b - a)
    foot = a + np.dot(x[node, :2] - a, along) * along
    x[node, :2] = foot if mode == "flatten" else 2.0 * foot - x[node, :2]


@pytest.mark.parametrize("mode", ["fold", "flatten"])
def test_folded_or_flat_cells_are_refused(block_on_base, mode):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    fold_a_cell(model.mesh, model.bodies["block"].cells, mode)
    message = r"body 'block' has \d+ inverted, folded or zero-area cells \(e\.g\. cell \d+ near"
    with pytest.raises(ValueError, match=message):
        model.check()
    with pytest.raises(ValueError, match=message):
        dda.StaticAnalysis(model, verbose=False)


def test_a_folded_mesh_is_refused_when_the_model_is_made():
    from mpi4py import MPI

    from dolfinx import mesh

    square = mesh.create_unit_square(MPI.COMM_WORLD, 4, 4)
    cells = np.arange(square.topology.index_map(2).size_local, dtype=np.int32)
    fold_a_cell(square, cells, "fold")
    tags = mesh.meshtags(square, 2, cells, np.ones_like(cells))
    with pytest.raises(ValueError, match=r"body 'solid' has \d+ inverted, folded or zero-area"):
        dda.Model.from_mesh(square, tags, body_names={"solid": 1})


@pytest.mark.parametrize("diagonal", ["right", "left", "crossed", "right_left"])
@pytest.mark.parametrize("mirrored", [False, True], ids=["as-built", "mirrored"])
def test_valid_meshes_of_either_cell_orientation_are_accepted(diagonal, mirrored):
    """DOLFINx's built-in meshes mix both vertex orders; a mirrored body is not folded."""
    from mpi4py import MPI

    from dolfinx import mesh

    square = mesh.create_unit_square(
        MPI.COMM_WORLD, 3, 3, diagonal=getattr(mesh.DiagonalType, diagonal)
    )
    if mirrored:
        square.geometry.x[:, 0] *= -1.0
    cells = np.arange(square.topology.index_map(2).size_local, dtype=np.int32)
    tags = mesh.meshtags(square, 2, cells, np.ones_like(cells))
    model = dda.Model.from_mesh(square, tags, body_names={"solid": 1})
    model.body("solid", dda.Elastic(E=1e9, nu=0.2))
    model.check()


def test_a_single_number_for_gravity_or_traction_is_refused(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    with pytest.raises(TypeError, match=r"gravity must be a vector \(gx, gy\).*-9\.81"):
        model.gravity(-9.81)
    with pytest.raises(TypeError, match=r"traction must be a vector \(tx, ty\).*-10000\.0"):
        model.traction("block_left", -1e4)
    assert model.tractions == []


def test_a_traction_function_of_the_point_is_refused_with_the_ufl_way(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    with pytest.raises(TypeError, match=r"load function f\(t\).*SpatialCoordinate"):
        model.traction("block_left", lambda point: (0.0, -1e4 * point[1]))
    assert model.tractions == []


def test_numpy_scalars_are_accepted_wherever_a_number_is_expected():
    model = rigid_block_on_base()
    model.gravity(np.array([0.0, np.float32(-9.81)]))
    model.traction("block_left", (np.float64(0.0), np.int64(0)))
    static = dda.StaticAnalysis(
        model, verbose=False, tolerance=np.float32(1e-11), max_iterations=np.int64(30)
    )
    static_results = static.run([np.float32(1.0)])
    assert len(static_results) == 1
    # the default 1 m x 0.5 m block, under the float32 gravity given above
    block_weight = 2600.0 * float(np.float32(9.81)) * 1.0 * 0.5
    assert static_results[0].contacts.normal_force.sum() == pytest.approx(block_weight, rel=1e-8)
    run = dda.DynamicAnalysis(
        rigid_block_on_base(),
        np.float32(1e-3),
        verbose=False,
        max_halvings=np.int64(2),
        progress_every=np.int64(0),
        penetration_tolerance=np.float32(1e-4),
    )
    assert len(run.run(np.int64(1))) == 1
    assert len(run.run(duration=np.float32(2e-3))) == 2
    assert run.time == pytest.approx(3e-3)


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"tolerance": -1.0}, r"tolerance must be a finite number > 0 .*got -1\.0"),
        ({"tolerance": math.nan}, "tolerance must be a finite number > 0 .*got nan"),
        ({"tolerance": "1e-11"}, "tolerance must be a finite number > 0 .*type str"),
        ({"max_iterations": 0}, "max_iterations must be an integer >= 1 .*got 0"),
        ({"max_iterations": 2.5}, r"max_iterations must be an integer >= 1 .*got 2\.5"),
    ],
    ids=["tolerance<0", "tolerance=nan", "tolerance=str", "max_iterations=0", "max_iterations=2.5"],
)
def test_bad_static_settings_are_refused(settings, message):
    with pytest.raises(ValueError, match=message):
        dda.StaticAnalysis(rigid_block_on_base(), verbose=False, **settings)


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"dt": -1e-3}, "the time step dt must be a finite number > 0"),
        ({"dt": math.nan}, "the time step dt must be a finite number > 0"),
        ({"max_halvings": -1}, "max_halvings must be an integer >= 0, got -1"),
        ({"max_halvings": 1.5}, "max_halvings must be an integer >= 0"),
        ({"progress_every": -1}, "progress_every must be an integer >= 0"),
        ({"penetration_tolerance": -1e-3}, "penetration_tolerance must be a finite number > 0"),
        ({"penetration_tolerance": 0.0}, "penetration_tolerance must be a finite number > 0"),
        ({"penetration_tolerance": math.inf}, "penetration_tolerance must be a finite number"),
    ],
    ids=[
        "dt<0",
        "dt=nan",
        "max_halvings<0",
        "max_halvings=1.5",
        "progress_every<0",
        "penetration_tolerance<0",
        "penetration_tolerance=0",
        "penetration_tolerance=inf",
    ],
)
def test_bad_dynamic_settings_are_refused(settings, message):
    settings = {"dt": 1e-3} | settings
    with pytest.raises(ValueError, match=message):
        dda.DynamicAnalysis(rigid_block_on_base(), verbose=False, **settings)


def test_bad_step_counts_and_durations_are_refused():
    run = dda.DynamicAnalysis(rigid_block_on_base(), 1e-3, verbose=False)
    for duration in (-1.0, 0.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="duration must be a finite number > 0"):
            run.run(duration=duration)
    for n_steps in (-5, 0, 2.7, True):
        with pytest.raises(ValueError, match="n_steps must be an integer >= 1"):
            run.run(n_steps)
    assert run.time == 0.0


def test_a_joint_in_radians_warns_once_however_often_it_is_used(block_on_base):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        joint = dda.Joint(friction_angle=math.radians(30.0))
        model = block_on_base(joint)
        model.joint("block_bottom", "base_top", joint)
        model.default_joint = joint
        model.check()
    radians = [w for w in caught if "did you mean 30.0?" in str(w.message)]
    assert len(radians) == 1


def test_a_mesh_of_quadrilaterals_is_refused():
    from mpi4py import MPI

    from dolfinx import mesh

    square = mesh.create_unit_square(MPI.COMM_WORLD, 2, 2, cell_type=mesh.CellType.quadrilateral)
    cells = np.arange(square.topology.index_map(2).size_local, dtype=np.int32)
    tags = mesh.meshtags(square, 2, cells, np.ones_like(cells))
    with pytest.raises(ValueError, match="need a mesh of triangles, got quadrilateral cells"):
        dda.Model.from_mesh(square, tags)
