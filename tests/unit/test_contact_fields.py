"""Contact results as DOLFINx objects: pair-state facet tags, contact stress on the boundary."""

from mpi4py import MPI

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh

from dda_fenicsx.contact import PairState
from dda_fenicsx.io.contact_fields import contact_boundary, contact_stress, pair_state_tags
from dda_fenicsx.results import ContactResults


@pytest.fixture(scope="module")
def square():
    """A 2 x 1 rectangle of 4 x 2 cells: boundary facets of length 0.5."""
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [[0.0, 0.0], [2.0, 1.0]], [4, 2])
    msh.topology.create_connectivity(1, 2)
    return msh


def bottom_facets(msh) -> np.ndarray:
    """The bottom facets (y = 0), ordered by x."""
    facets = mesh.locate_entities_boundary(msh, 1, lambda x: np.isclose(x[1], 0.0))
    midpoints = mesh.compute_midpoints(msh, 1, facets)
    return facets[np.argsort(midpoints[:, 0])]


def pairs_on(facets: np.ndarray, state, normal_force, shear_force) -> ContactResults:
    """Hand-made pairs, one per entry of ``facets`` (segment side)."""
    count = len(facets)

    def array(values):
        return np.asarray(values, dtype=float)

    return ContactResults(
        position=np.zeros((count, 2)),
        normal=np.tile([0.0, -1.0], (count, 1)),
        normal_force=array(normal_force),
        shear_force=array(shear_force),
        normal_stress=array(normal_force) / 0.5,
        shear_stress=array(shear_force) / 0.5,
        state=np.asarray(state, dtype=np.int32),
        slip=np.zeros(count),
        accumulated_slip=np.zeros(count),
        opening=np.zeros(count),
        tributary=np.full(count, 0.5),
        point_body=np.full(count, 2),
        segment_body=np.full(count, 1),
        segment_facet=np.asarray(facets, dtype=np.int32),
        point_dof=np.arange(count),
    )


def test_pair_state_tags_take_the_most_active_state_per_facet(square):
    bottom = bottom_facets(square)
    # facet 0: stick + slip -> slip; facet 1: open; facet 2: stick + open -> stick
    on = bottom[[0, 0, 1, 2, 2]]
    state = [PairState.STICK, PairState.SLIP, PairState.OPEN, PairState.STICK, PairState.OPEN]
    contacts = pairs_on(on, state, np.ones(5), np.zeros(5))
    tags = pair_state_tags(square, contacts)
    assert tags.dim == 1
    assert tags.name == "pair_state"
    np.testing.assert_array_equal(tags.indices, np.sort(bottom[:3]))
    expected = {bottom[0]: PairState.SLIP, bottom[1]: PairState.OPEN, bottom[2]: PairState.STICK}
    for facet, value in zip(tags.indices, tags.values, strict=True):
        assert value == expected[facet]
    # usable in a form: the slipping facet's length
    ds = ufl.Measure("ds", domain=square, subdomain_data=tags)
    length = fem.assemble_scalar(fem.form(1.0 * ds(int(PairState.SLIP))))
    assert length == pytest.approx(0.5, rel=1e-12)


def test_contact_stress_is_the_pair_force_per_facet_length(square):
    bottom = bottom_facets(square)
    on = bottom[[0, 0, 1, 3]]
    normal, shear = [1.0, 2.0, 4.0, 0.5], [0.1, 0.2, -0.3, 0.0]
    contacts = pairs_on(on, [PairState.STICK] * 4, normal, shear)
    boundary = contact_boundary(square)
    stress = contact_stress(contacts, boundary)
    assert stress.function_space.mesh is boundary.submesh
    assert stress.function_space.element.basix_element.degree == 0
    # the integral over the boundary is the total pair force (p, tau)
    submesh = boundary.submesh
    dx = ufl.Measure("dx", domain=submesh)
    for component, total in ((0, sum(normal)), (1, sum(shear))):
        integral = fem.assemble_scalar(fem.form(stress[component] * dx))
        assert integral == pytest.approx(total, rel=1e-12)
    # per facet: (sum of the pair forces) / 0.5
    values = stress.x.array.reshape(-1, 2)
    cells = boundary.cells_of(bottom)
    dofs = stress.function_space.dofmap.list[cells, 0]
    np.testing.assert_allclose(
        values[dofs], [[6.0, 0.6], [8.0, -0.6], [0.0, 0.0], [1.0, 0.0]], rtol=1e-12, atol=1e-14
    )
    others = np.setdiff1d(np.arange(len(values)), dofs)
    assert np.all(values[others] == 0.0)


def test_contact_stress_in_p1_keeps_the_total_force(square):
    bottom = bottom_facets(square)
    contacts = pairs_on(bottom[[1, 2]], [PairState.SLIP] * 2, [3.0, 3.0], [1.0, -1.0])
    stress = contact_stress(contacts, square, degree=1)
    assert stress.function_space.element.basix_element.degree == 1
    dx = ufl.Measure("dx", domain=stress.function_space.mesh)
    # the lumped projection of a DG0 field keeps its integral
    assert fem.assemble_scalar(fem.form(stress[0] * dx)) == pytest.approx(6.0, rel=1e-12)
    assert fem.assemble_scalar(fem.form(stress[1] * dx)) == pytest.approx(0.0, abs=1e-12)
    # the vertex between the two loaded facets has their value, 3 / 0.5
    assert stress.x.array.reshape(-1, 2)[:, 0].max() == pytest.approx(6.0, rel=1e-12)


def test_contact_fields_need_the_segment_facets(square):
    bottom = bottom_facets(square)
    contacts = pairs_on(bottom[:1], [PairState.STICK], [1.0], [0.0])
    missing = ContactResults(**{**contacts.__dict__, "segment_facet": None})
    with pytest.raises(ValueError, match="segment_facet is None"):
        pair_state_tags(square, missing)
    with pytest.raises(ValueError, match="segment_facet is None"):
        contact_stress(missing, square)
    square.topology.create_entities(1)
    interior = np.setdiff1d(
        np.arange(square.topology.index_map(1).size_local),
        mesh.exterior_facet_indices(square.topology),
    )[:1]
    inside = ContactResults(**{**contacts.__dict__, "segment_facet": interior.astype(np.int32)})
    with pytest.raises(ValueError, match="not an exterior"):
        contact_stress(inside, square)
    with pytest.raises(ValueError, match="degree"):
        contact_stress(contacts, square, degree=2)
    with pytest.raises(TypeError, match="Mesh or a dda_fenicsx.Model"):
        pair_state_tags(object(), contacts)


def test_an_analysis_gives_contact_fields_that_carry_the_weight(block_on_base):
    """A resting block: its contact stress integrates to its weight, its facets stick."""
    import dda_fenicsx as dda

    model = block_on_base(dda.Joint(friction_angle=30.0), mesh_size=0.25)
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    boundary = contact_boundary(model)
    stress = contact_stress(result.contacts, boundary)
    normal = fem.assemble_scalar(fem.form(stress[0] * ufl.dx(domain=boundary.submesh)))
    weight = float(result.contacts.normal_force.sum())
    block_weight = 2600.0 * 9.81 * 1.0 * 0.5  # rho g (width x height) of the fixture's block
    print(f"contact stress resultant {normal:.6e}, block weight {block_weight:.6e}")
    assert abs(normal - weight) <= 1e-9 * weight
    assert abs(normal - block_weight) <= 1e-9 * block_weight
    tags = pair_state_tags(model, result.contacts)
    assert len(tags.indices) > 0
    assert set(np.unique(tags.values)) == {int(PairState.STICK)}
    assert np.isin(tags.indices, boundary.facets).all()
