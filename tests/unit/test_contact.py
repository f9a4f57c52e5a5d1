"""Contact pairs and contact force elements (docs/method.md, section 4)."""

import warnings

import numpy as np
import pytest
from conftest import HEIGHT, WIDTH

import dda_fenicsx as dda
from dda_fenicsx.condensation import condense
from dda_fenicsx.contact import BoundaryTopology, contact_force_elements, search_pairs


def _pairs(model, search_distance=0.05):
    return search_pairs(model, BoundaryTopology.build(model), search_distance)


def _block_on_finer_base(rock, joint):
    """A 1 x 0.5 block on a base of finer mesh (the base gives the points)."""
    model = dda.geometry.block_on_base(
        block_width=1.0, block_height=HEIGHT, mesh_size=0.05, block_mesh_size=0.13, conforming=False
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", joint)
    return model


def _stiffness_with_pseudo_mass(model):
    """K of all bodies plus a small pseudo-mass on the floating block (own UFL forms)."""
    import ufl
    from dolfinx import fem

    V = model.function_space
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    form = sum(
        dda.elements.stiffness_form(u, v, body.material, model.measure(name))
        for name, body in model.bodies.items()
    )
    block = model.bodies["block"].material
    form += 1e-4 * block.E / (WIDTH * HEIGHT) * ufl.inner(u, v) * model.measure("block")
    return dda._compat.matrix_to_scipy(fem.assemble_matrix(fem.form(form))).tocsr()


@pytest.mark.parametrize("conforming", [True, False])
def test_block_pairs_cover_the_contact_length(block_on_base, conforming):
    model = block_on_base(dda.Joint(friction_angle=30.0), conforming=conforming)
    pairs = _pairs(model)
    loaded = pairs.tributary > 0
    # every pair lies on the interface, closed, with the base's upward normal
    assert np.all(np.abs(pairs.position[:, 1]) < 1e-12)
    assert np.all(np.abs(pairs.position[:, 0]) <= WIDTH / 2 + 1e-12)
    np.testing.assert_allclose(
        pairs.normal[loaded], np.tile([0.0, 1.0], (loaded.sum(), 1)), atol=1e-12
    )
    assert np.all(np.abs(pairs.gap) < 1e-12)
    # tributary lengths add up to the contact length exactly (cohesion c l is exact)
    assert pairs.tributary.sum() == pytest.approx(WIDTH, rel=1e-12)


def test_nodes_beside_a_block_corner_are_not_paired(rock):
    """A finer base gives the points: its nodes just outside the block make no pairs."""
    model = _block_on_finer_base(rock, dda.Joint())
    pairs = _pairs(model, search_distance=0.05)
    base = model.body_tag("base")
    from_base = pairs.point_body == base
    assert from_base.sum() > 0
    assert np.all(np.abs(pairs.position[from_base, 0]) <= 0.5 + 1e-12)
    assert pairs.tributary.sum() == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("conforming", [True, False])
def test_flush_corners_take_the_normal_of_their_facing_sides(rock, conforming):
    """A block flush with the base below it: the pairs at the coinciding corners.

    Both corners are convex; the pair there must act along the sides that face each
    other (normal (0, 1)), not along the averaged corner normal (which would couple the
    tangential direction into the normal one).
    """
    layout = dda.geometry.rectangles(
        [("base", 0.0, 0.0, 1.0, 0.5), ("block", 0.0, 0.5, 1.0, 0.5)], 0.25, conforming=conforming
    )
    model = layout.to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint())
    pairs = _pairs(model, search_distance=0.05)
    corners = np.isclose(pairs.position[:, 0], 0.0) | np.isclose(pairs.position[:, 0], 1.0)
    assert corners.sum() >= 2
    np.testing.assert_allclose(np.abs(pairs.normal[:, 1]), 1.0, atol=1e-12)
    assert pairs.tributary.sum() == pytest.approx(1.0, rel=1e-12)


def test_every_node_near_a_curved_contact_is_paired():
    """Points facing a convex arc between two facets still find the arc (smooth node)."""
    model = dda.geometry.cylinder_on_block(contact_mesh_size=0.0025, contact_zone=0.1).to_model()
    model.body("block", dda.Elastic(E=1e9, nu=0.3), fixed="block_bottom")
    model.body("cylinder", dda.Elastic(E=1e9, nu=0.3))
    model.joint("block", "cylinder", dda.Joint())
    topology = BoundaryTopology.build(model)
    pairs = search_pairs(model, topology, 0.005)
    points = pairs.point_body == pairs.point_body[0]
    x = np.sort(pairs.position[points, 0])
    spacing = np.diff(x)
    # no point is skipped: the spacing of the pairs is the mesh spacing
    assert spacing.max() < 1.5 * np.median(spacing)
    # gaps follow the arc: vertical gap R - sqrt(R^2 - x^2), measured along the arc's normal
    # (tilted by theta, cos theta = sqrt(1 - x^2) for R = 1), up to the facets' sagitta
    gap = pairs.gap[points][np.argsort(pairs.position[points, 0])]
    arc = (1.0 - np.sqrt(1.0 - x**2)) * np.sqrt(1.0 - x**2)
    sagitta = 0.0025**2 / 8.0
    assert np.all(np.abs(gap - arc) <= 2 * sagitta + 1e-12)


def test_pairs_take_their_joint_scaled_by_the_tributary_length(rock):
    """tan(phi), tan(psi), c l, T l, c_r l, T_r l and 1 / (k l); debonded pairs: residual."""
    joint = dda.Joint(
        friction_angle=30.0,
        dilation_angle=10.0,
        cohesion=2e3,
        tensile_strength=1e3,
        residual_cohesion=4e2,
        residual_tensile_strength=1e2,
        normal_stiffness=1e10,
        shear_stiffness=5e9,
    )
    # a finer base gives the points; the block's corners make corner pairs
    model = _block_on_finer_base(rock, joint)
    topology = BoundaryTopology.build(model)
    pairs = search_pairs(model, topology, 0.05)
    length = pairs.tributary
    loaded = length > 0
    assert loaded.any() and not loaded.all()  # contact pairs and corner pairs
    properties = pairs.properties
    np.testing.assert_allclose(properties.friction, np.tan(np.radians(30.0)), rtol=1e-15)
    np.testing.assert_allclose(properties.dilation, np.tan(np.radians(10.0)), rtol=1e-15)
    np.testing.assert_allclose(properties.cohesion, 2e3 * length, rtol=1e-15)
    np.testing.assert_allclose(properties.tension, 1e3 * length, rtol=1e-15)
    np.testing.assert_allclose(properties.residual_cohesion, 4e2 * length, rtol=1e-15)
    np.testing.assert_allclose(properties.residual_tension, 1e2 * length, rtol=1e-15)
    np.testing.assert_allclose(properties.normal_compliance[loaded], 1e-10 / length[loaded])
    np.testing.assert_allclose(properties.shear_compliance[loaded], 2e-10 / length[loaded])
    # a corner pair (no length) is rigid: it only prevents penetration
    assert np.all(properties.normal_compliance[~loaded] == 0.0)
    assert np.all(properties.shear_compliance[~loaded] == 0.0)
    np.testing.assert_array_equal(pairs.cohesion, properties.cohesion)
    # pairs no longer bonded carry the residual strengths; missing keys stay bonded
    broken = {(int(i), int(j)): False for i, j in pairs.key[::2]}
    debonded = search_pairs(model, topology, 0.05, bonded=broken)
    np.testing.assert_array_equal(debonded.key, pairs.key)
    expected = pairs.cohesion.copy()
    expected[::2] = pairs.residual_cohesion[::2]
    np.testing.assert_array_equal(debonded.cohesion, expected)
    expected = pairs.tension.copy()
    expected[::2] = pairs.residual_tension[::2]
    np.testing.assert_array_equal(debonded.tension, expected)


def test_a_missing_joint_is_frictionless_with_one_warning_per_body_pair(rock):
    layout = dda.geometry.stack(2, mesh_size=0.25)
    model = layout.to_model()
    for name in model.body_names:
        model.body(name, rock)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pairs = _pairs(model)
    messages = sorted(str(w.message) for w in caught)
    assert messages == [
        "no joint defined between 'base' and 'block0': using a frictionless joint",
        "no joint defined between 'block0' and 'block1': using a frictionless joint",
    ]
    assert len(pairs) > 0
    assert np.all(pairs.friction == 0.0) and np.all(pairs.cohesion == 0.0)


def test_virtual_work_identity(block_on_base):
    """R . (J G dU) = (C_R R) . dU to round-off, for random dU and R."""
    model = block_on_base(dda.Joint(friction_angle=30.0), conforming=False)
    pairs = _pairs(model)
    num_dofs = 2 * model.function_space.dofmap.index_map.size_local
    elements = contact_force_elements(pairs, num_dofs)
    rng = np.random.default_rng(1)
    for _ in range(5):
        dU = rng.standard_normal(num_dofs)
        R = rng.standard_normal(2 * len(pairs))
        J_dg = elements.G @ dU
        J_dg[1::2] *= -1.0
        left, right = R @ J_dg, (elements.C_R @ R) @ dU
        assert abs(left - right) <= 1e-13 * (np.abs(R).sum() * np.abs(dU).max() * 2)


@pytest.mark.parametrize("compiled_loop", [True, False])
def test_contact_force_is_C_R_R(block_on_base, monkeypatch, compiled_loop):
    """contact_force(R) (G^T J R without C_R) is C_R R, entry for entry, in both modes."""
    from dda_fenicsx import compiled

    if compiled_loop and not compiled.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(compiled, "USE_NUMBA", compiled_loop)
    model = block_on_base(dda.Joint(friction_angle=30.0), conforming=False)
    pairs = _pairs(model)
    elements = contact_force_elements(pairs, 2 * model.function_space.dofmap.index_map.size_local)
    R = np.random.default_rng(2).standard_normal(2 * len(pairs))
    np.testing.assert_array_equal(elements.contact_force(R), elements.C_R @ R)


@pytest.mark.parametrize("degree", [1, 2])
def test_compiled_kinematic_rows_equal_the_array_code(rock, monkeypatch, degree):
    """G and C_R of the compiled kernel are those of the numpy code, entry for entry."""
    from dda_fenicsx import compiled

    if not compiled.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    model = dda.geometry.block_on_base(mesh_size=0.15, block_mesh_size=0.1, conforming=False)
    model = model.to_model(degree=degree)
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.default_joint = dda.Joint(friction_angle=30.0)
    pairs = _pairs(model)
    assert len(pairs) > 0
    num_dofs = 2 * model.function_space.dofmap.index_map.size_local
    built = {}
    for mode in (True, False):
        monkeypatch.setattr(compiled, "USE_NUMBA", mode)
        built[mode] = contact_force_elements(pairs, num_dofs)
    for name in ("G", "C_R"):
        kernel, array = getattr(built[True], name), getattr(built[False], name)
        np.testing.assert_array_equal(kernel.indptr, array.indptr, err_msg=name)
        np.testing.assert_array_equal(kernel.indices, array.indices, err_msg=name)
        np.testing.assert_array_equal(kernel.data, array.data, err_msg=name)


def test_relative_displacement_is_body_j_minus_body_i(block_on_base):
    """Moving the block up by d opens every pair by d; sliding it by s slips it by s."""
    model = block_on_base(dda.Joint(friction_angle=30.0))
    pairs = _pairs(model)
    V = model.function_space
    num_dofs = 2 * V.dofmap.index_map.size_local
    elements = contact_force_elements(pairs, num_dofs)
    block_dofs = np.unique(V.dofmap.list[model.bodies["block"].cells].ravel())
    motion = np.zeros(num_dofs)
    motion[2 * block_dofs + 1] = 1e-3  # lift the block
    motion[2 * block_dofs] = 2e-3  # and slide it along +x = -t (t = (-1, 0) for n = (0, 1))
    relative = (elements.G @ motion).reshape(-1, 2)
    np.testing.assert_allclose(relative[:, 0], 1e-3, rtol=1e-12)
    np.testing.assert_allclose(relative[:, 1], -2e-3, rtol=1e-12)


def test_associated_joint_gives_a_symmetric_lcp(block_on_base):
    """With psi = phi the paper's M = -M^c K_R H is symmetric positive semidefinite."""
    model = block_on_base(dda.Joint(friction_angle=25.0, dilation_angle=25.0))
    pairs = _pairs(model)
    V = model.function_space
    num_dofs = 2 * V.dofmap.index_map.size_local
    elements = contact_force_elements(pairs, num_dofs)
    run = dda.StaticAnalysis(model, verbose=False)
    system = condense(_stiffness_with_pseudo_mass(model), elements, run.free)
    M = system.M
    assert np.abs(M - M.T).max() <= 1e-10 * np.abs(M).max()
    assert np.linalg.eigvalsh(0.5 * (M + M.T)).min() >= -1e-9 * np.abs(M).max()


def test_sparse_cholesky_backends_agree(block_on_base):
    """MUMPS (through PETSc) and SuperLU give the same A^-1 B on a real stiffness."""
    from dda_fenicsx.condensation import SparseCholesky

    model = block_on_base(dda.Joint(friction_angle=30.0))
    run = dda.StaticAnalysis(model, verbose=False)
    A = _stiffness_with_pseudo_mass(model)[run.free][:, run.free].tocsr()
    B = np.random.default_rng(3).standard_normal((A.shape[0], 7))
    superlu = SparseCholesky(A, backend="superlu")
    X = superlu.solve(B)
    assert np.abs(A @ X - B).max() <= 1e-8 * np.abs(B).max()
    try:
        mumps = SparseCholesky(A, backend="mumps")
    except RuntimeError:
        pytest.skip("this PETSc has no MUMPS")
    np.testing.assert_allclose(mumps.solve(B), X, rtol=0, atol=1e-8 * np.abs(X).max())
    np.testing.assert_allclose(mumps.solve(B[:, 0]), X[:, 0], rtol=0, atol=1e-8 * np.abs(X).max())
    assert mumps.backend == "mumps" and superlu.backend == "superlu"
