"""Model set-up for many bodies: the reader of gmsh models and the name look-ups."""

from mpi4py import MPI

import dolfinx.io.gmsh
import gmsh
import numpy as np
import pytest

import dda_fenicsx as dda
from dda_fenicsx._compat import geometry_dofmap


@pytest.fixture(scope="module", autouse=True)
def _finalize_gmsh():
    yield
    if gmsh.isInitialized():
        gmsh.finalize()


def _midpoint_tags(mesh, tags):
    """(midpoint x, midpoint y, tag value) of the tagged entities, sorted."""
    dim = tags.dim
    mesh.topology.create_connectivity(dim, 0)
    vertices = dolfinx.mesh.entities_to_geometry(mesh, dim, tags.indices)
    centre = mesh.geometry.x[vertices, :2].mean(axis=1)
    rows = np.column_stack([np.round(centre, 12), tags.values])
    return rows[np.lexsort(rows.T[::-1])]


@pytest.mark.parametrize(
    "build",
    [
        lambda: dda.geometry.brick_wall(3, 4, 0.4, 0.2, 0.1),
        lambda: dda.geometry.brick_wall(2, 3, 0.4, 0.2, 0.1, conforming=False),
        lambda: dda.geometry.stack(3, 1.0, 0.5, 0.2, mesh_order=2),
        lambda: dda.geometry.voussoir_arch(5, mesh_size=0.2),
    ],
)
def test_from_gmsh_gives_the_mesh_and_tags_of_dolfinx(build):
    layout = build()
    data = dolfinx.io.gmsh.model_to_mesh(gmsh.model, MPI.COMM_WORLD, 0, gdim=2)
    model = layout.to_model()
    assert np.array_equal(model.mesh.geometry.x, data.mesh.geometry.x)
    assert np.array_equal(geometry_dofmap(model.mesh), geometry_dofmap(data.mesh))
    for ours, theirs in ((model.cell_tags, data.cell_tags), (model.facet_tags, data.facet_tags)):
        assert np.array_equal(_midpoint_tags(model.mesh, ours), _midpoint_tags(data.mesh, theirs))
    groups = data.physical_groups
    assert model.body_names == {n: g.tag for n, g in groups.items() if g.dim == 2}
    assert model.boundary_names == {n: g.tag for n, g in groups.items() if g.dim == 1}
    assert list(model.body_names) == layout.bodies


def test_body_lookups_by_name_and_tag():
    model = dda.geometry.brick_wall(2, 3, 0.4, 0.2, 0.2).to_model()
    for tag, name in enumerate(model.body_names, start=1):
        assert model.body_tag(name) == tag
        assert model.body_tag(tag) == tag
        assert model.body_name(tag) == name
        assert np.array_equal(model.bodies[name].cells, model.cell_tags.find(tag))
    with pytest.raises(ValueError, match="no body has cell tag"):
        model.body_name(10_000)
    with pytest.raises(ValueError, match="unknown body"):
        model.body_tag(10_000)
    assert model.boundary_tag("base_bottom") == model.boundary_names["base_bottom"]


def test_bodies_sharing_nodes_are_named():
    dda.geometry.stack(1, 1.0, 0.5, 0.25)
    data = dolfinx.io.gmsh.model_to_mesh(gmsh.model, MPI.COMM_WORLD, 0, gdim=2)
    mesh = data.mesh
    # relabel one cell of the block as the base: it shares nodes with both bodies
    values = data.cell_tags.values.copy()
    block = data.cell_tags.indices[values == 2]
    values[np.searchsorted(data.cell_tags.indices, block[0])] = 1
    tags = dolfinx.mesh.meshtags(mesh, 2, data.cell_tags.indices, values)
    model = dda.Model.from_mesh(mesh, tags, body_names={"base": 1, "block": 2})
    rock = dda.Elastic(E=1e9, nu=0.2, density=2000.0)
    model.body("base", rock)
    model.body("block", rock)
    with pytest.raises(ValueError, match="bodies 'base' and 'block' share .* mesh nodes"):
        model.check()
