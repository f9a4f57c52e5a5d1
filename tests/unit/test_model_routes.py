"""Every model route, joint options and the serial guard."""

import shutil
import subprocess
import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest
from conftest import HEIGHT, PHI, WEIGHT, WIDTH, friction_strength

import dda_fenicsx as dda
from dda_fenicsx._compat import gmsh_io

MESHES = Path(__file__).resolve().parents[2] / "meshes"


def _rest(model, rock, plane_joint=None):
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", plane_joint or dda.Joint(friction_angle=35.0))
    model.gravity((0.0, -9.81))
    return dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]


@pytest.mark.parametrize("name", ["block_on_base_conforming.msh", "block_on_base_nonmatching.msh"])
def test_model_from_msh_file(rock, name):
    result = _rest(dda.Model.from_gmsh(MESHES / name), rock)
    assert result.contacts.normal_force.sum() == pytest.approx(WEIGHT, rel=1e-8)


def test_model_from_a_users_dolfinx_mesh(rock):
    """A user's own mesh with cell and facet tags (e.g. from dolfinx.io.gmsh)."""
    layout = dda.geometry.block_on_base(block_width=WIDTH, block_height=HEIGHT)
    import gmsh

    data = gmsh_io().model_to_mesh(gmsh.model, MPI.COMM_WORLD, 0, gdim=2)
    tags = {name: group.tag for name, group in data.physical_groups.items()}
    model = dda.Model.from_mesh(
        data.mesh,
        data.cell_tags,
        data.facet_tags,
        body_names={"base": tags["base"], "block": tags["block"]},
        boundary_names={n: t for n, t in tags.items() if n in layout.boundaries},
    )
    result = _rest(model, rock)
    assert result.contacts.normal_force.sum() == pytest.approx(WEIGHT, rel=1e-8)


def test_missing_mesh_file_is_named():
    with pytest.raises(FileNotFoundError, match="no such mesh file"):
        dda.Model.from_gmsh("meshes/none.msh")


def test_plane_stress_and_quadratic_elements(block_on_base):
    rock = dda.Elastic(E=1e9, nu=0.25, density=2600.0, plane="stress")
    model = dda.geometry.block_on_base(block_width=WIDTH, block_height=HEIGHT).to_model(degree=2)
    result = _rest(model, rock)
    assert result.contacts.normal_force.sum() == pytest.approx(WEIGHT, rel=1e-8)
    assert result.contacts.states()["slip"] == 0


def test_finite_joint_stiffness_closes_by_p_over_kn(block_on_base):
    """G = R / k + sum(delta h): the joint closes by p / (kn l) and shears by tau / (ks l)."""
    kn, ks = 1e9, 5e8
    joint = dda.Joint(friction_angle=PHI, normal_stiffness=kn, shear_stiffness=ks)
    model = block_on_base(joint)
    pull = 0.5 * friction_strength()
    model.traction("block_left", (pull / HEIGHT, 0.0))
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    c = result.contacts
    assert c.states()["slip"] == 0
    # the flow relation holds to round-off of the condensed solve: 1e-8 of the displacement
    roundoff = 1e-8 * np.abs(result.displacement.x.array).max()
    np.testing.assert_allclose(
        c.opening, -c.normal_force / (kn * c.tributary), rtol=0, atol=roundoff
    )
    np.testing.assert_allclose(c.slip, c.shear_force / (ks * c.tributary), rtol=0, atol=roundoff)
    assert (c.opening * c.tributary).sum() == pytest.approx(-WEIGHT / kn, rel=1e-6)


def test_dilatant_joint_opens_by_tan_psi_times_slip(block_on_base):
    psi = 10.0
    model = block_on_base(dda.Joint(friction_angle=PHI, dilation_angle=psi))
    model.prescribe("block_left", (1e-4, None))
    run = dda.StaticAnalysis(model, verbose=False)
    result = run.run([1.0])[-1]
    c = result.contacts
    sliding = c.state == dda.PairState.SLIP
    assert sliding.all()
    roundoff = 1e-8 * np.abs(result.displacement.x.array).max()
    np.testing.assert_allclose(
        c.opening, np.tan(np.radians(psi)) * np.abs(c.slip), rtol=0, atol=roundoff
    )
    assert np.abs(c.slip).min() > 1e3 * roundoff


def test_more_than_one_rank_stops_with_a_clear_message(tmp_path):
    mpiexec = Path(sys.executable).parent / "mpiexec"
    if not mpiexec.exists():
        mpiexec = shutil.which("mpiexec")
    if mpiexec is None:
        pytest.skip("no mpiexec next to this Python")
    script = tmp_path / "parallel.py"
    script.write_text(
        "from mpi4py import MPI\nimport dda_fenicsx as dda\n"
        "dda.geometry.block_on_base().to_model()\n"
    )
    result = subprocess.run(
        [str(mpiexec), "-n", "2", sys.executable, str(script)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode != 0
    assert "runs in serial for now" in result.stderr


def test_joint_between_boundary_parts_takes_precedence(rock):
    """A joint given for two facet tags overrides the joint of their bodies."""
    model = dda.geometry.block_on_base(block_width=WIDTH, block_height=HEIGHT).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=40.0))
    model.joint("block_bottom", "base_top", dda.Joint(friction_angle=10.0))
    model.gravity((0.0, -9.81))
    strength = WEIGHT * np.tan(np.radians(10.0))
    model.traction("block_left", (strength / HEIGHT, 0.0))
    run = dda.StaticAnalysis(model, verbose=False)
    run.run([0.5, 0.9, 0.99, 1.01, 1.1])
    assert 0.99 <= run.limit.last_accepted < run.limit.load_factor <= 1.01


def _tagged(domain_mesh):
    from dolfinx import mesh

    tdim = domain_mesh.topology.dim
    cells = np.arange(domain_mesh.topology.index_map(tdim).size_local, dtype=np.int32)
    return mesh.meshtags(domain_mesh, tdim, cells, np.ones_like(cells))


def test_meshes_that_are_not_planar_triangles_are_refused():
    """A 3D mesh and a surface of triangles in 3D (geometric dimension 3) are both refused."""
    import basix.ufl
    import ufl
    from dolfinx import mesh

    cube = mesh.create_unit_cube(MPI.COMM_WORLD, 1, 1, 1)
    with pytest.raises(ValueError, match=r"models are 2D.*got 3 and 3"):
        dda.Model.from_mesh(cube, _tagged(cube))
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]])
    element = basix.ufl.element("Lagrange", "triangle", 1, shape=(3,))
    surface = mesh.create_mesh(
        MPI.COMM_WORLD, np.array([[0, 1, 2]], dtype=np.int64), ufl.Mesh(element), points
    )
    with pytest.raises(ValueError, match=r"models are 2D.*got 3 and 2"):
        dda.Model.from_mesh(surface, _tagged(surface))


def test_models_and_bodies_compare_without_raising():
    """Bodies hold arrays: == is identity (it raised on the cell arrays before)."""
    from dolfinx import mesh

    square = mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    model = dda.Model.from_mesh(square, _tagged(square), body_names={"square": 1})
    body = model.bodies["square"]
    copy = dda.model.Body(body.name, body.tag, body.material, body.cells.copy())
    assert body == body and body != copy
    assert model == model and model != dda.Model.from_mesh(square, _tagged(square))
    assert len({model, body.name}) == 2  # a model is hashable (a key of a cache)
