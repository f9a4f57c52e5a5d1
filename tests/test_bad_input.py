"""Bad input gets a clear error that names the problem (issue 4, acceptance 5)."""

import math
import warnings

import numpy as np
import pytest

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
