"""The vectorized contact search finds the pairs of the reference search, in the same order.

:func:`dda_fenicsx.contact.search_pairs` (a :class:`ContactSearch` over the whole model) is
compared with :func:`search_pairs_reference` (one body pair at a time) on the models of the
test suite, in their reference configuration and moved (rigid rotations and translations of
a body, a few dynamic steps): the same pairs (points, segments, weights, gaps to 1e-12,
normals, tributary lengths, joint properties, keys) in the same order, or the same error.
The Verlet reuse of the broad-phase candidates gives the pairs of a fresh search.
"""

import dataclasses

import numpy as np
import pytest

import dda_fenicsx as dda
from dda_fenicsx import compiled
from dda_fenicsx.contact import BoundaryTopology, ContactSearch, PairTable, search_pairs
from dda_fenicsx.contact.search_reference import search_pairs_reference

ROCK = dda.Elastic(E=1e9, nu=0.25, density=2600.0)
ATOL = 1e-12


@pytest.fixture(autouse=True, params=["numba", "numpy"])
def narrow_phase(request, monkeypatch):
    """Every test runs with the compiled narrow phase and with its numpy form."""
    if request.param == "numba" and not compiled.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(compiled, "USE_NUMBA", request.param == "numba")
    return request.param


def assert_same_pairs(expected, actual):
    """The two ContactPairs hold the same pairs in the same order."""
    assert len(actual) == len(expected)
    for item in dataclasses.fields(expected):
        want, got = getattr(expected, item.name), getattr(actual, item.name)
        assert got.shape == want.shape, item.name
        if want.dtype.kind == "f":
            np.testing.assert_allclose(got, want, rtol=0, atol=ATOL, err_msg=item.name)
        else:
            np.testing.assert_array_equal(got, want, err_msg=item.name)


def assert_same_search(model, search_distance, bonded=None, topology=None):
    """Both searches give the same pairs, or raise the same ValueError; return the pairs."""
    topology = topology or BoundaryTopology.build(model)
    try:
        expected = search_pairs_reference(model, topology, search_distance, bonded=bonded)
    except ValueError as error:
        with pytest.raises(ValueError) as raised:
            search_pairs(model, topology, search_distance, bonded=bonded)
        assert str(raised.value) == str(error)
        return None
    actual = search_pairs(model, topology, search_distance, bonded=bonded)
    assert_same_pairs(expected, actual)
    return actual


def body_nodes(model, name):
    cells = model.bodies[name].cells
    return np.unique(dda._compat.geometry_dofmap(model.mesh)[cells].ravel())


def move_body(model, name, angle=0.0, shift=(0.0, 0.0), pivot=None):
    """Rotate a body rigidly by ``angle``, then translate it.

    The rotation is about the body's nodes' centroid, or with ``pivot`` "left"/"right"
    about the lower left/right corner of its nodes' bounding box (it tips over it).
    """
    x = model.mesh.geometry.x
    nodes = body_nodes(model, name)
    center = x[nodes, :2].mean(axis=0)
    if pivot is not None:
        column = 0 if pivot == "left" else 1
        corner = [x[nodes, 0].min(), x[nodes, 0].max()][column]
        center = np.array([corner, x[nodes, 1].min()])
    c, s = np.cos(angle), np.sin(angle)
    relative = x[nodes, :2] - center
    x[nodes, 0] = center[0] + c * relative[:, 0] - s * relative[:, 1] + shift[0]
    x[nodes, 1] = center[1] + s * relative[:, 0] + c * relative[:, 1] + shift[1]


def fe_model(layout, joint=None, degree=1, fixed=None):
    model = layout.to_model(degree=degree)
    for k, name in enumerate(model.bodies):
        model.body(name, ROCK, fixed=fixed if k == 0 else None)
    model.default_joint = joint or dda.Joint(friction_angle=30.0)
    return model


def bonded_block_on_base():
    """A block on a base through a stiff joint with cohesion and tension (and residuals)."""
    layout = dda.geometry.block_on_base(mesh_size=0.2, block_mesh_size=0.1)
    joint = dda.Joint(
        friction_angle=35.0,
        cohesion=2e4,
        tensile_strength=1e4,
        residual_cohesion=5e3,
        residual_tensile_strength=1e3,
        normal_stiffness=1e10,
        shear_stiffness=5e9,
    )
    model = fe_model(layout, joint=None)
    model.joint("block", "base", joint)
    return model


@pytest.mark.parametrize("conforming", [True, False])
@pytest.mark.parametrize("degree", [1, 2])
def test_block_on_base_same_pairs_placed_and_moved(conforming, degree):
    layout = dda.geometry.block_on_base(mesh_size=0.15, block_mesh_size=0.1, conforming=conforming)
    model = fe_model(layout, degree=degree)
    assert len(assert_same_search(model, 0.05)) > 0
    moves = [(-0.01, (0.0, 0.0), "right"), (0.02, (0.03, 0.0005), "left"), (0.0, (0.4, 0.01), None)]
    for angle, shift, pivot in moves:
        move_body(model, "block", angle, shift, pivot)
        assert len(assert_same_search(model, 0.05)) > 0


def test_bonded_joint_with_cohesion_and_tension_same_properties():
    model = bonded_block_on_base()
    pairs = assert_same_search(model, 0.05)
    assert np.all(pairs.cohesion > 0)
    broken = {(int(dof), int(body)): False for dof, body in pairs.key[::2]}
    debonded = assert_same_search(model, 0.05, bonded=broken)
    np.testing.assert_allclose(debonded.cohesion[::2], pairs.residual_cohesion[::2])
    np.testing.assert_allclose(debonded.cohesion[1::2], pairs.cohesion[1::2])
    # the analysis state's table of bonds: the same look-up, vectorized
    table = PairTable(np.array(list(broken)), np.array(list(broken.values())))
    topology = BoundaryTopology.build(model)
    assert_same_pairs(debonded, search_pairs(model, topology, 0.05, bonded=table))


def test_compiled_and_numpy_searches_give_the_same_pairs_and_properties(monkeypatch):
    """A stiff, bonded joint, partly debonded: the kernels' pairs are the numpy form's.

    Signatures, strengths scaled by the tributary lengths, residual strengths of the
    debonded pairs and compliances 1 / (k l), entry for entry.
    """
    if not compiled.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    model = bonded_block_on_base()
    topology = BoundaryTopology.build(model)
    found = {}
    for mode in (False, True):
        monkeypatch.setattr(compiled, "USE_NUMBA", mode)
        pairs = search_pairs(model, topology, 0.05)
        broken = PairTable(pairs.key[::2], np.zeros(len(pairs.key[::2]), dtype=bool))
        found[mode] = (pairs, search_pairs(model, topology, 0.05, bonded=broken))
    for numpy_form, kernels in zip(found[False], found[True], strict=True):
        assert_same_pairs(numpy_form, kernels)
    assert np.all(found[True][0].normal_compliance > 0)
    assert np.any(found[True][1].cohesion != found[True][0].cohesion)


def test_stack_and_brick_wall_same_pairs_placed_and_tipped():
    for layout in [
        lambda: dda.geometry.stack(4, mesh_size=0.5),
        lambda: dda.geometry.brick_wall(3, 3, mesh_size=0.4),
    ]:
        model = fe_model(layout())
        assert len(assert_same_search(model, 0.1)) > 0
        x = model.mesh.geometry.x
        # the top right body tips over its lower right corner (nothing beside it there)
        corner = {name: x[body_nodes(model, name), :2].max(axis=0).sum() for name in model.bodies}
        top_right = max(corner, key=corner.get)
        move_body(model, top_right, -0.01, (0.0, 0.0), "right")
        assert len(assert_same_search(model, 0.1)) > 0
        move_body(model, top_right, -0.02, (0.001, 0.001), "right")
        assert len(assert_same_search(model, 0.1)) > 0
        move_body(model, top_right, 0.0, (0.0, -0.01))  # into the body below: overlap
        assert assert_same_search(model, 0.1) is None


def test_blocks_on_incline_same_pairs_placed_and_slid():
    model = fe_model(dda.geometry.blocks_on_incline(slope=30.0, n_blocks=2, mesh_size=0.2))
    assert len(assert_same_search(model, 0.05)) > 0
    slope = np.radians(30.0)
    for name in list(model.bodies)[1:]:
        move_body(model, name, 0.0, (0.05 * np.cos(slope), 0.05 * np.sin(slope) + 0.001))
    assert_same_search(model, 0.05)


@pytest.mark.parametrize("degree", [1, 2])
def test_cylinder_on_block_same_pairs_placed_and_rolled(degree):
    layout = dda.geometry.cylinder_on_block(mesh_size=1.0, contact_mesh_size=0.02, contact_zone=0.2)
    model = fe_model(layout, degree=degree)
    assert len(assert_same_search(model, 0.01)) > 0
    cylinder = [name for name in model.bodies if "cyl" in name][0]
    move_body(model, cylinder, 0.01, (0.005, 0.0005))
    assert_same_search(model, 0.01)


def test_non_matching_meshes_and_toppling_block_same_pairs():
    specs = [
        ("base", -1.0, -0.5, 2.0, 0.5),
        ("tall", -0.1, 0.0, 0.2, 0.8),
        ("side", 0.1, 0.0, 0.3, 0.3),
    ]
    model = fe_model(dda.geometry.rectangles(specs, {"base": 0.3, "tall": 0.07, "side": 0.11}))
    assert len(assert_same_search(model, 0.04)) > 0
    for angle in (0.02, 0.05, 0.1):  # the tall block tips over its corner
        x = model.mesh.geometry.x
        nodes = body_nodes(model, "tall")
        pivot = np.array([-0.1, 0.0])
        relative = x[nodes, :2] - pivot
        c, s = np.cos(angle), np.sin(angle)
        rotated = np.column_stack(
            [c * relative[:, 0] - s * relative[:, 1], s * relative[:, 0] + c * relative[:, 1]]
        )
        x[nodes, :2] = pivot + rotated + np.array([0.0, 1e-4])
        assert_same_search(model, 0.04)


def test_body_in_a_notch_same_pairs():
    notched = [(-1.5, -1), (1.5, -1), (1.5, 1), (1, 1), (1, -0.5), (-1, -0.5), (-1, 1), (-1.5, 1)]
    block = [(-0.98, -0.5), (0.98, -0.5), (0.98, 0.5), (-0.98, 0.5)]
    model = fe_model(dda.geometry.polygons([("u", notched), ("block", block)], 0.25))
    assert len(assert_same_search(model, 0.05)) > 0
    move_body(model, "block", 0.005, (0.01, 0.3))
    assert_same_search(model, 0.05)


def test_overlaps_raise_the_same_error():
    layout = dda.geometry.block_on_base(mesh_size=0.2, block_mesh_size=0.1)
    model = fe_model(layout)
    move_body(model, "block", 0.0, (0.0, -0.02))  # 2 cm into the base
    with pytest.raises(ValueError, match="overlap by 0.02"):
        search_pairs(model, BoundaryTopology.build(model), 0.05)
    assert_same_search(model, 0.05)
    inside = fe_model(
        dda.geometry.rectangles(
            [("base", -1.5, -1.0, 3.0, 1.0), ("block", -0.2, -0.7, 0.4, 0.3)], 0.25
        )
    )
    with pytest.raises(ValueError, match="'block' lies entirely inside 'base'"):
        search_pairs(inside, BoundaryTopology.build(inside), 0.05)
    assert_same_search(inside, 0.05)


def test_after_dynamic_steps_same_pairs():
    model = dda.geometry.stack(3, mesh_size=0.5).to_model()
    for name in model.bodies:
        model.body(name, ROCK, kind="rigid", fixed="base_bottom" if name == "base" else None)
    model.default_joint = dda.Joint(friction_angle=30.0)
    model.gravity((0.3, -9.81))
    run = dda.DynamicAnalysis(model, 1e-2, verbose=False)
    run.run(5)
    pairs = assert_same_search(model, run.search_distance, topology=run.topology)
    assert len(pairs) > 0


def test_verlet_reuse_equals_a_fresh_search_and_large_motion_rebuilds():
    # the block 0.06 above the base: no pair within the search distance 0.05
    specs = [("base", -1.0, -0.5, 2.0, 0.5), ("block", -0.3, 0.06, 0.6, 0.3)]
    model = fe_model(dda.geometry.rectangles(specs, 0.1))
    topology = BoundaryTopology.build(model)
    search = ContactSearch(model, topology, 0.05, margin=0.04)
    assert len(search(model.mesh.geometry.x)) == 0
    assert search.rebuilds == 1
    for _ in range(3):  # down by 0.006 each (< margin / 2 in all): pairs appear
        move_body(model, "block", 0.001, (0.0, -0.006))
        reused = search(model.mesh.geometry.x)
        assert_same_pairs(search_pairs(model, topology, 0.05), reused)
    assert len(reused) > 0
    assert search.rebuilds == 1
    move_body(model, "block", 0.0, (0.03, 0.0))  # beyond half the margin: found afresh
    moved = search(model.mesh.geometry.x)
    assert search.rebuilds == 2
    assert_same_pairs(search_pairs(model, topology, 0.05), moved)
    assert_same_pairs(search_pairs_reference(model, topology, 0.05), moved)
