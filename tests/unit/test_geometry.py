"""Geometry helpers: bodies, tags, separate nodes, (non-)conforming interfaces, areas."""

import math

from mpi4py import MPI

import dolfinx
import dolfinx.io.gmsh
import gmsh
import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph
import ufl

from dda_fenicsx import geometry
from dda_fenicsx.geometry import NONMATCHING_RATIO, Layout

TOL = 1e-10  # coordinates of coinciding nodes
APART = 1e-6  # nodes of non-matching interfaces are at least this far apart


@pytest.fixture(scope="module", autouse=True)
def _finalize_gmsh():
    yield
    if gmsh.isInitialized():
        gmsh.finalize()


def to_mesh(layout: Layout) -> dolfinx.io.gmsh.MeshData:
    gmsh.model.setCurrent(layout.name)
    return dolfinx.io.gmsh.model_to_mesh(gmsh.model, MPI.COMM_WORLD, 0, gdim=2)


def cell_bodies(data) -> np.ndarray:
    mesh = data.mesh
    n_cells = mesh.topology.index_map(2).size_local
    body = np.zeros(n_cells, dtype=np.int32)
    body[data.cell_tags.indices] = data.cell_tags.values
    return body


def body_of_boundary(layout: Layout, boundary: str) -> str:
    owners = [b for b in layout.bodies if boundary.startswith(b + "_")]
    return max(owners, key=len)


def check_layout(layout: Layout, data, areas: dict[str, float], rel_area: float = 1e-12):
    """Tags, connectivity, separation and areas common to every layout."""
    mesh = data.mesh
    m = len(layout.bodies)
    groups = data.physical_groups
    # Physical groups: bodies are surfaces 1..m, boundaries curves m+1, ...
    assert [groups[b] for b in layout.bodies] == [(2, k + 1) for k in range(m)]
    assert [groups[b] for b in layout.boundaries] == [
        (1, m + 1 + k) for k in range(len(layout.boundaries))
    ]
    assert set(groups) == set(layout.bodies) | set(layout.boundaries)
    assert layout.info["physical_tags"] == {name: tuple(g) for name, g in groups.items()}

    # Every cell tagged once, tags 1..m, each body non-empty.
    n_cells = mesh.topology.index_map(2).size_local
    assert len(data.cell_tags.indices) == n_cells
    assert len(np.unique(data.cell_tags.indices)) == n_cells
    body = cell_bodies(data)
    assert sorted(np.unique(body).tolist()) == list(range(1, m + 1))

    # No vertex shared between bodies; each body one connected component.
    mesh.topology.create_connectivity(2, 0)
    c2v = mesh.topology.connectivity(2, 0)
    cells_v = c2v.array.reshape(n_cells, -1)
    n_vertices = mesh.topology.index_map(0).size_local
    owner = np.full(n_vertices, -1)
    for tag in range(1, m + 1):
        vertices = np.unique(cells_v[body == tag])
        assert np.all(owner[vertices] == -1), f"body {tag} shares vertices with another body"
        owner[vertices] = tag
        rows = np.repeat(np.arange(np.count_nonzero(body == tag)), cells_v.shape[1])
        incidence = scipy.sparse.csr_matrix(
            (np.ones(rows.size), (rows, cells_v[body == tag].ravel())),
            shape=(np.count_nonzero(body == tag), n_vertices),
        )
        n_components, _ = scipy.sparse.csgraph.connected_components(incidence @ incidence.T)
        assert n_components == 1, f"body {layout.bodies[tag - 1]} has {n_components} components"
    assert np.all(owner >= 0)

    # Every exterior facet tagged exactly once, and only exterior facets;
    # each boundary group lies on its own body.
    mesh.topology.create_connectivity(1, 2)
    exterior = np.sort(dolfinx.mesh.exterior_facet_indices(mesh.topology))
    tagged = data.facet_tags.indices
    assert len(np.unique(tagged)) == len(tagged)
    np.testing.assert_array_equal(np.sort(tagged), exterior)
    f2c = mesh.topology.connectivity(1, 2)
    for name in layout.boundaries:
        facets = data.facet_tags.find(groups[name].tag)
        assert len(facets) > 0, f"boundary {name} is empty"
        expected = layout.bodies.index(body_of_boundary(layout, name)) + 1
        cells = np.array([f2c.links(f)[0] for f in facets])
        assert np.all(body[cells] == expected), f"boundary {name} is not on its body"

    # Areas.
    dx = ufl.Measure("dx", domain=mesh, subdomain_data=data.cell_tags)
    one = dolfinx.fem.Constant(mesh, 1.0)
    for name, area in areas.items():
        tag = groups[name].tag
        computed = dolfinx.fem.assemble_scalar(dolfinx.fem.form(one * dx(tag)))
        assert computed == pytest.approx(area, rel=rel_area), name
        assert layout.info["areas"][name] == pytest.approx(area, rel=1e-12)


def boundary_nodes(data, tag: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the geometry nodes on a body's exterior facets and the facet segments."""
    mesh = data.mesh
    mesh.topology.create_connectivity(1, 2)
    exterior = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    f2c = mesh.topology.connectivity(1, 2)
    body = cell_bodies(data)
    facets = np.array([f for f in exterior if body[f2c.links(f)[0]] == tag], dtype=np.int32)
    dofs = dolfinx.mesh.entities_to_geometry(mesh, 1, facets)
    x = mesh.geometry.x[:, :2]
    # A straight facet (P1 or P2) runs between its two farthest-apart nodes.
    ends = []
    for row in x[dofs]:
        gaps = np.hypot(*(row[:, None, :] - row[None, :, :]).transpose(2, 0, 1))
        i, j = np.unravel_index(np.argmax(gaps), gaps.shape)
        ends.append((row[i], row[j]))
    return x[np.unique(dofs)], np.array(ends)


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest of the segments."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    ap = points[:, None, :] - a[None, :, :]
    t = np.clip(np.sum(ap * ab, axis=2) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.min(np.hypot(*(points[:, None, :] - nearest).transpose(2, 0, 1)), axis=1)


def interface_nodes(data, tag_a: int, tag_b: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the boundary nodes of body a lying on body b's boundary, and vice versa."""
    xa, sa = boundary_nodes(data, tag_a)
    xb, sb = boundary_nodes(data, tag_b)
    on_a = xa[point_segment_distance(xa, sb) < TOL]
    on_b = xb[point_segment_distance(xb, sa) < TOL]
    return on_a, on_b


def nearest(points: np.ndarray, others: np.ndarray) -> np.ndarray:
    return np.min(np.hypot(*(points[:, None, :] - others[None, :, :]).transpose(2, 0, 1)), axis=1)


def check_interfaces(layout: Layout, data, conforming: bool, shared_corners=None):
    """Compare the nodes of both sides of every interface listed in ``info``.

    Conforming: every interface node has a node of the other body at the same
    place. Non-matching: no node has one, except at ``shared_corners``
    (points that are corners of both bodies).
    """
    groups = data.physical_groups
    shared = np.zeros((0, 2)) if shared_corners is None else np.asarray(shared_corners, float)
    interfaces = [i for i in layout.info["interfaces"] if i[2] > 0]
    assert interfaces
    for name_a, name_b, length in interfaces:
        on_a, on_b = interface_nodes(data, groups[name_a].tag, groups[name_b].tag)
        assert len(on_a) >= 2 and len(on_b) >= 2, (name_a, name_b)
        for ours, theirs in ((on_a, on_b), (on_b, on_a)):
            extent = float(np.hypot(*np.ptp(ours, axis=0)))  # straight interfaces
            assert extent <= length * (1 + 1e-9), (name_a, name_b)
            if conforming:
                assert extent == pytest.approx(length, rel=1e-9), (name_a, name_b)
            distance = nearest(ours, theirs)
            if conforming:
                assert np.all(distance < TOL), (name_a, name_b, ours[distance >= TOL])
            else:
                allowed = nearest(ours, shared) < TOL if len(shared) else np.zeros(len(ours), bool)
                bad = (distance < APART) & ~allowed
                assert not np.any(bad), (name_a, name_b, ours[bad])
        if conforming:
            assert len(on_a) == len(on_b)


def rectangle_corners(specs) -> dict[str, np.ndarray]:
    return {
        name: np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]])
        for name, x, y, w, h in specs
    }


def shared_corner_points(corners: dict[str, np.ndarray]) -> np.ndarray:
    """Points that are corners of two or more bodies."""
    allpoints = np.concatenate(list(corners.values()))
    owners = np.concatenate([np.full(len(c), k) for k, c in enumerate(corners.values())])
    keep = []
    for p in allpoints:
        close = np.hypot(*(allpoints - p).T) < TOL
        if len(np.unique(owners[close])) > 1:
            keep.append(p)
    return np.array(keep).reshape(-1, 2)


# --------------------------------------------------------------------------- block on base


@pytest.mark.parametrize("mesh_order", [1, 2])
@pytest.mark.parametrize("conforming", [True, False])
def test_block_on_base(conforming, mesh_order):
    layout = geometry.block_on_base(mesh_size=0.2, conforming=conforming, mesh_order=mesh_order)
    assert layout.bodies == ["base", "block"]
    assert layout.boundaries == [
        "base_bottom",
        "base_right",
        "base_top",
        "base_left",
        "block_bottom",
        "block_right",
        "block_top",
        "block_left",
    ]
    assert layout.info["contact_length"] == 1.0
    assert layout.info["interfaces"] == [("base", "block", pytest.approx(1.0))]
    expected_block = 0.2 if conforming else NONMATCHING_RATIO * 0.2
    assert layout.info["block_mesh_size"] == pytest.approx(expected_block)
    data = to_mesh(layout)
    assert data.mesh.geometry.cmaps[0].degree == mesh_order
    check_layout(layout, data, {"base": 3.0, "block": 0.5})
    check_interfaces(layout, data, conforming)  # non-matching: no coincidence at all


def test_block_on_base_conforming_with_different_sizes():
    layout = geometry.block_on_base(mesh_size=0.2, block_mesh_size=0.07, conforming=True)
    data = to_mesh(layout)
    check_layout(layout, data, {"base": 3.0, "block": 0.5})
    check_interfaces(layout, data, conforming=True)


def test_block_on_base_nonmatching_with_equal_sizes():
    # Equal sizes would give coinciding nodes; the helper shifts the node counts.
    layout = geometry.block_on_base(mesh_size=0.1, block_mesh_size=0.1, conforming=False)
    data = to_mesh(layout)
    check_interfaces(layout, data, conforming=False)


def test_bodies_share_no_gmsh_entities_or_nodes():
    geometry.block_on_base(mesh_size=0.25)
    surfaces = [tag for _, tag in gmsh.model.getEntities(2)]
    assert len(surfaces) == 2
    curves = [
        {abs(t) for _, t in gmsh.model.getBoundary([(2, s)], oriented=False)} for s in surfaces
    ]
    assert not curves[0] & curves[1]
    nodes = [set(gmsh.model.mesh.getNodes(2, s, includeBoundary=True)[0]) for s in surfaces]
    assert not nodes[0] & nodes[1]


# --------------------------------------------------------------------------- stack


@pytest.mark.parametrize("conforming", [True, False])
def test_stack(conforming):
    layout = geometry.stack(3, 1.0, 0.5, 0.2, conforming=conforming)
    assert layout.bodies == ["base", "block0", "block1", "block2"]
    assert "block2_top" in layout.boundaries and "block1_bottom" in layout.boundaries
    assert layout.info["n_blocks"] == 3
    assert [i[:2] for i in layout.info["interfaces"]] == [
        ("base", "block0"),
        ("block0", "block1"),
        ("block1", "block2"),
    ]
    data = to_mesh(layout)
    check_layout(
        layout, data, {"base": 1.5, "block0": 0.5, "block1": 0.5, "block2": 0.5}, rel_area=1e-12
    )
    specs = [("base", -1.5, -0.5, 3.0, 0.5)] + [
        (f"block{k}", -0.5, 0.5 * k, 1.0, 0.5) for k in range(3)
    ]
    check_interfaces(layout, data, conforming, shared_corner_points(rectangle_corners(specs)))


def test_stack_without_base():
    layout = geometry.stack(2, 0.4, 0.3, 0.1, base=False)
    assert layout.bodies == ["block0", "block1"]
    check_layout(layout, to_mesh(layout), {"block0": 0.12, "block1": 0.12})


# --------------------------------------------------------------------------- brick wall


def brick_specs(rows, per_row, bw, bh, margin, base_height):
    wall = per_row * bw
    left = -wall / 2
    specs = [("base", left - margin, -base_height, wall + 2 * margin, base_height)]
    for r in range(rows):
        if r % 2 == 0:
            edges = [left + c * bw for c in range(per_row + 1)]
        else:
            edges = [left] + [left + (c + 0.5) * bw for c in range(per_row)] + [left + wall]
        for c in range(len(edges) - 1):
            specs.append((f"brick_r{r}_c{c}", edges[c], r * bh, edges[c + 1] - edges[c], bh))
    return specs


@pytest.mark.parametrize("conforming", [True, False])
def test_brick_wall(conforming):
    layout = geometry.brick_wall(3, 2, 0.4, 0.2, 0.1, conforming=conforming)
    specs = brick_specs(3, 2, 0.4, 0.2, 0.4, 0.2)
    assert layout.bodies == [s[0] for s in specs]
    assert layout.bodies[:5] == ["base", "brick_r0_c0", "brick_r0_c1", "brick_r1_c0", "brick_r1_c1"]
    assert layout.info["n_bricks"] == 2 + 3 + 2
    data = to_mesh(layout)
    areas = {name: w * h for name, _, _, w, h in specs}
    assert areas["brick_r1_c0"] == pytest.approx(0.04)  # half brick
    check_layout(layout, data, areas, rel_area=1e-9)
    # Straight wall ends: the half bricks end where the full bricks do.
    x = data.mesh.geometry.x
    body = cell_bodies(data)
    bricks = np.unique(data.mesh.geometry.dofmaps[0][body > 1])
    assert np.min(x[bricks, 0]) == pytest.approx(-0.4) and np.max(x[bricks, 0]) == pytest.approx(
        0.4
    )
    # Running bond: 2 + 2 bricks touch the base / rows below; the joints are vertical too.
    pairs = {i[:2] for i in layout.info["interfaces"]}
    assert ("brick_r0_c0", "brick_r0_c1") in pairs and ("brick_r0_c0", "brick_r1_c1") in pairs
    check_interfaces(layout, data, conforming, shared_corner_points(rectangle_corners(specs)))


def test_brick_wall_without_base_and_one_brick_per_row():
    layout = geometry.brick_wall(2, 1, 0.4, 0.2, 0.1, base=False)
    assert layout.bodies == ["brick_r0_c0", "brick_r1_c0", "brick_r1_c1"]
    check_layout(
        layout, to_mesh(layout), {"brick_r0_c0": 0.08, "brick_r1_c0": 0.04, "brick_r1_c1": 0.04}
    )


# --------------------------------------------------------------------------- rectangles, polygons


@pytest.mark.parametrize("conforming", [True, False])
def test_rectangles_partial_overlap(conforming):
    specs = [("a", 0.0, 0.0, 2.0, 1.0), ("b", 1.0, 1.0, 2.0, 0.5), ("c", 2.0, 0.0, 1.0, 1.0)]
    layout = geometry.rectangles(specs, {"a": 0.2, "b": 0.15, "c": 0.2}, conforming=conforming)
    assert layout.bodies == ["a", "b", "c"]
    assert layout.boundaries[:4] == ["a_bottom", "a_right", "a_top", "a_left"]
    assert {i[:2]: i[2] for i in layout.info["interfaces"]} == {
        ("a", "b"): pytest.approx(1.0),
        ("a", "c"): pytest.approx(1.0),
        ("b", "c"): pytest.approx(1.0),
    }
    data = to_mesh(layout)
    check_layout(layout, data, {"a": 2.0, "b": 1.0, "c": 1.0})
    check_interfaces(layout, data, conforming, shared_corner_points(rectangle_corners(specs)))


def shoelace(vertices) -> float:
    x, y = np.asarray(vertices, float).T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


SLOPE = [(0.0, 0.0), (3.0, 0.0), (0.0, 1.5)]  # incline y = 1.5 - x / 2
BLOCK = [(0.8, 1.1), (1.4, 0.8), (1.6, 1.2), (1.0, 1.5)]  # a block on the incline


@pytest.mark.parametrize("conforming", [True, False])
def test_polygons_block_on_incline(conforming):
    layout = geometry.polygons([("slope", SLOPE), ("block", BLOCK)], 0.15, conforming=conforming)
    assert layout.boundaries == [
        "slope_side0",
        "slope_side1",
        "slope_side2",
        "block_side0",
        "block_side1",
        "block_side2",
        "block_side3",
    ]
    length = math.hypot(0.6, 0.3)
    assert layout.info["interfaces"] == [("slope", "block", pytest.approx(length))]
    data = to_mesh(layout)
    check_layout(layout, data, {"slope": 2.25, "block": shoelace(BLOCK)}, rel_area=1e-9)
    check_interfaces(layout, data, conforming)
    # The contact edge of the block is "block_side0".
    groups = data.physical_groups
    facets = data.facet_tags.find(groups["block_side0"].tag)
    assert len(facets) >= 2


@pytest.mark.parametrize(
    "vertices, fragment",
    [
        ([(0, 0), (0, 1), (1, 0)], "counter-clockwise"),
        ([(0, 0), (1, 1), (1, 0), (0, 1)], "self-intersecting"),
        ([(0, 0), (1, 0), (1, 1), (0, 0)], "coincide"),
        ([(0, 0), (1, 0)], "N >= 3"),
        ([(0, 0), (1, 0), (float("nan"), 1)], "finite"),
        ([(0, 0), (2, 0), (2, 2), (1, 2), (1, -1), (0, 1)], "self-intersecting"),
    ],
)
def test_polygons_reject_bad_polygons(vertices, fragment):
    with pytest.raises(ValueError, match=fragment):
        geometry.polygons([("p", vertices)], 0.1)


# --------------------------------------------------------------------------- cylinder


@pytest.mark.parametrize("half, mesh_order", [(True, 1), (False, 1), (True, 2)])
def test_cylinder_on_block(half, mesh_order):
    hc = 0.05
    layout = geometry.cylinder_on_block(
        mesh_size=0.3, contact_mesh_size=hc, contact_zone=0.25, half=half, mesh_order=mesh_order
    )
    assert layout.bodies == ["block", "cylinder"]
    expected = ["block_bottom", "block_right", "block_top", "block_left"]
    expected += ["cylinder_top", "cylinder_arc"] if half else ["cylinder_arc"]
    assert layout.boundaries == expected
    data = to_mesh(layout)
    area = math.pi / (2 if half else 1)
    check_layout(layout, data, {"block": 32.0}, rel_area=1e-12)
    # P1 chords cut the arc, so the P1 cylinder is a little smaller than the disk.
    dx = ufl.Measure("dx", domain=data.mesh, subdomain_data=data.cell_tags)
    one = dolfinx.fem.Constant(data.mesh, 1.0)
    computed = dolfinx.fem.assemble_scalar(dolfinx.fem.form(one * dx(2)))
    assert computed == pytest.approx(area, rel=2e-2 if mesh_order == 1 else 1e-4)
    if mesh_order == 1:
        assert computed < area

    # A node exactly at the origin in each body, and they are distinct.
    body = cell_bodies(data)
    x = data.mesh.geometry.x[:, :2]
    for tag in (1, 2):
        nodes = np.unique(data.mesh.geometry.dofmaps[0][body == tag])
        at_origin = nodes[np.hypot(*x[nodes].T) < 1e-14]
        assert len(at_origin) == 1, f"body {tag} has {len(at_origin)} nodes at (0, 0)"
    # Refined near the contact point: block-top facets within the zone are short.
    facets = data.facet_tags.find(data.physical_groups["block_top"].tag)
    dofs = dolfinx.mesh.entities_to_geometry(data.mesh, 1, facets)[:, :2]
    ends = x[dofs]
    lengths = np.hypot(*(ends[:, 1] - ends[:, 0]).T)
    middle = np.abs(ends.mean(axis=1)[:, 0])
    assert np.max(lengths[middle < 0.2]) < 1.5 * hc
    assert np.max(lengths) > 0.2  # and coarse far away
    # The cylinder touches the block top only at the origin.
    cyl = np.unique(data.mesh.geometry.dofmaps[0][body == 2])
    assert np.min(x[cyl, 1]) == pytest.approx(0.0, abs=1e-14)
    assert np.count_nonzero(x[cyl, 1] < 1e-12) == 1


# --------------------------------------------------------------------------- write, errors


@pytest.mark.parametrize("symmetric, block", [(True, False), (True, True), (False, True)])
def test_strip_footing_is_crossed_diagonal(symmetric, block):
    layout = geometry.strip_footing(
        half_width=1.0,
        width=4.0,
        depth=2.0,
        mesh_size=0.8,
        footing_mesh_size=0.2,
        footing_height=0.5 if block else None,
        symmetric=symmetric,
    )
    data = to_mesh(layout)
    left = 0.0 if symmetric else -4.0
    areas = {"soil": (4.0 - left) * 2.0} | ({"footing": (1.0 - left / 4.0) * 0.5} if block else {})
    check_layout(layout, data, areas)
    assert ("soil_symmetry" in layout.boundaries) == symmetric
    assert ("footing_bottom" in layout.boundaries) == block
    # every quadrilateral was split into four triangles meeting where its diagonals cross
    mesh = data.mesh
    cells = mesh.geometry.dofmaps[0]
    counts = np.bincount(cells.ravel(), minlength=mesh.geometry.x.shape[0])
    body = cell_bodies(data)
    soil = cells[body == 1]
    assert len(soil) % 4 == 0
    x = mesh.geometry.x[:, :2]
    centres = np.unique(soil.ravel()[counts[soil.ravel()] == 4])
    interior = [c for c in centres if 0 < x[c, 1] + 2.0 < 2.0]
    assert len(interior) >= len(soil) // 4 * 0.9
    # the refinement sits at the footing edge
    lengths = np.linalg.norm(x[soil[:, 0]] - x[soil[:, 1]], axis=1)
    near = np.linalg.norm(x[soil[:, 0]] - [1.0, 0.0], axis=1) < 0.3
    assert lengths[near].mean() < 0.5 * lengths[~near].mean()


@pytest.mark.parametrize("conforming", [True, False])
def test_voussoir_arch(conforming):
    layout = geometry.voussoir_arch(
        n_voussoirs=5, inner_radius=2.0, thickness=0.4, mesh_size=0.2, conforming=conforming
    )
    assert layout.bodies == ["base"] + [f"voussoir{i}" for i in range(5)]
    # radial joints of the ring's thickness, and the two springings on the base
    interfaces = layout.info["interfaces"]
    assert len(interfaces) == 6
    assert all(length == pytest.approx(0.4) for _, _, length in interfaces)
    assert {frozenset((a, b)) for a, b, _ in interfaces} >= {
        frozenset(("base", "voussoir0")),
        frozenset(("base", "voussoir4")),
    }
    np.testing.assert_allclose(layout.info["joint_angles"], np.linspace(0.0, 180.0, 6))
    # each voussoir: the annular sector with its arcs replaced by 2 chords each
    half = math.pi / 5 / 4  # half the angle of one chord
    chords = 4 * 0.5 * (2.4**2 - 2.0**2) * math.sin(half) * math.cos(half)
    areas = {"base": 2 * 2.9 * 0.5} | {f"voussoir{i}": chords for i in range(5)}
    data = to_mesh(layout)
    check_layout(layout, data, areas, rel_area=1e-9)
    # neighbouring voussoirs share the corners of their joint
    angles = np.radians(layout.info["joint_angles"])
    corners = [(r * np.cos(a), r * np.sin(a)) for a in angles for r in (2.0, 2.4)]
    check_interfaces(layout, data, conforming, shared_corners=corners)


def test_blocks_on_incline():
    layout = geometry.blocks_on_incline(30.0, 3, 1.0, 0.5, 0.2, spacing=0.2)
    assert layout.bodies == ["base", "block0", "block1", "block2"]
    assert layout.info["positions"] == pytest.approx([1.0, 2.2, 3.4])
    assert [i[2] for i in layout.info["interfaces"]] == pytest.approx([1.0, 1.0, 1.0])
    data = to_mesh(layout)
    length = 3 * 1.0 + 2 * 0.2 + 2.0
    base = 0.5 * length**2 * math.sin(math.radians(60)) * math.sin(math.radians(30))
    base += length * math.cos(math.radians(30)) * 0.5
    check_layout(layout, data, {"base": base} | {f"block{i}": 0.5 for i in range(3)}, rel_area=1e-9)
    # a block's side0 rests on the slope
    x = data.mesh.geometry.x
    facets = data.facet_tags.find(data.physical_groups["block1_side0"].tag)
    data.mesh.topology.create_connectivity(1, 0)
    nodes = np.unique(data.mesh.topology.connectivity(1, 0).array.reshape(-1, 2)[facets])
    np.testing.assert_allclose(x[nodes, 1], x[nodes, 0] * math.tan(math.radians(30)), atol=1e-12)


def test_write_and_read_back(tmp_path):
    layout = geometry.stack(2, 1.0, 0.5, 0.25)
    path = layout.write(tmp_path / "sub" / "stack.msh")
    assert path.exists() and path.stat().st_size > 0
    geometry.block_on_base(mesh_size=0.5)  # clears gmsh: the stack model is gone
    with pytest.raises(RuntimeError, match="no longer holds"):
        layout.write(tmp_path / "again.msh")
    data = dolfinx.io.gmsh.read_from_msh(path, MPI.COMM_WORLD, 0, gdim=2)  # finalizes gmsh
    assert {name: tuple(g) for name, g in data.physical_groups.items()} == layout.info[
        "physical_tags"
    ]
    check_layout(layout, data, {"base": 1.5, "block0": 0.5, "block1": 0.5})
    # The helpers start gmsh again after that.
    assert geometry.block_on_base(mesh_size=0.5).bodies == ["base", "block"]


def mesh_arrays(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    data = to_mesh(layout)
    return data.mesh.geometry.x.copy(), data.mesh.geometry.dofmaps[0].copy()


@pytest.mark.parametrize(
    "build",
    [
        lambda **order: geometry.block_on_base(mesh_size=0.25, conforming=False, **order),
        lambda **order: geometry.voussoir_arch(3, mesh_size=0.3, **order),
        lambda **order: geometry.cylinder_on_block(
            mesh_size=1.0, contact_mesh_size=0.2, contact_zone=0.5, **order
        ),
    ],
)
def test_the_former_mesh_order_keyword_warns_and_gives_the_same_mesh(build):
    layout = build(mesh_order=2)
    assert layout.info["mesh_order"] == 2
    x, cells = mesh_arrays(layout)
    assert cells.shape[1] == 6
    with pytest.warns(DeprecationWarning, match=r"degree=.*deprecated.*mesh_order="):
        former = build(degree=2)
    assert former.info["mesh_order"] == 2
    former_x, former_cells = mesh_arrays(former)
    np.testing.assert_array_equal(former_x, x)
    np.testing.assert_array_equal(former_cells, cells)


def test_the_former_and_the_new_mesh_order_keyword_together_are_refused():
    with pytest.raises(TypeError, match="pass only mesh_order="):
        geometry.block_on_base(mesh_order=1, degree=1)


@pytest.mark.parametrize(
    "call, fragment",
    [
        (lambda: geometry.block_on_base(mesh_size=0.0), "mesh_size"),
        (lambda: geometry.block_on_base(block_width=-1.0), "block_width"),
        (lambda: geometry.block_on_base(block_mesh_size=float("nan")), "block_mesh_size"),
        (lambda: geometry.block_on_base(mesh_order=3), "mesh_order"),
        (lambda: geometry.stack(0, 1.0, 0.5, 0.1), "n_blocks"),
        (lambda: geometry.stack(2.5, 1.0, 0.5, 0.1), "n_blocks"),
        (lambda: geometry.stack(2, 1.0, 0.0, 0.1), "height"),
        (lambda: geometry.brick_wall(0, 2), "rows"),
        (lambda: geometry.brick_wall(2, 0), "bricks_per_row"),
        (lambda: geometry.brick_wall(2, 2, mesh_size=-0.1), "mesh_size"),
        (lambda: geometry.rectangles([], 0.1), "at least one"),
        (lambda: geometry.rectangles([("a", 0, 0, 1, 1), ("a", 1, 0, 1, 1)], 0.1), "unique"),
        (lambda: geometry.rectangles([("a", 0, 0, 0, 1)], 0.1), "width"),
        (lambda: geometry.rectangles([("a", 0, 0, 1, 1)], [0.1, 0.2]), "entries"),
        (lambda: geometry.rectangles([("a", 0, 0, 1, 1)], {"b": 0.1}), "no entry"),
        (lambda: geometry.cylinder_on_block(contact_mesh_size=1.0), "contact_mesh_size"),
        (lambda: geometry.cylinder_on_block(contact_zone=2.0), "contact_zone"),
        (lambda: geometry.cylinder_on_block(radius=0.0), "radius"),
        (lambda: geometry.strip_footing(half_width=2.0, width=1.0), "must exceed"),
        (lambda: geometry.strip_footing(footing_mesh_size=2.0, mesh_size=1.0), "<= mesh_size"),
        (lambda: geometry.strip_footing(footing_height=0.0), "footing_height"),
        (lambda: geometry.voussoir_arch(n_voussoirs=0), "n_voussoirs"),
        (lambda: geometry.voussoir_arch(span_angle=200.0), "span_angle"),
        (lambda: geometry.voussoir_arch(thickness=-0.1), "thickness"),
        (lambda: geometry.blocks_on_incline(slope=90.0), "slope"),
        (lambda: geometry.blocks_on_incline(spacing=-1.0), "spacing"),
        (lambda: geometry.blocks_on_incline(n_blocks=3, base_length=1.0), "shorter"),
    ],
)
def test_bad_arguments(call, fragment):
    with pytest.raises(ValueError, match=fragment):
        call()
