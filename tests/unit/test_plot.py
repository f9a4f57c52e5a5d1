"""Pictures tell the truth: scale, legend, bodies, animation frames, no X warning."""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import HEIGHT, RHO, WIDTH, G

import dda_fenicsx as dda
from dda_fenicsx import plot
from dda_fenicsx.plasticity import PlasticResults

WEIGHT = RHO * G * WIDTH * HEIGHT


def resting_block(rock, base_kind: str = "fe"):
    """A rigid block resting on a base (rigid or elastic) under gravity: model, result."""
    model = dda.geometry.block_on_base(
        block_width=WIDTH, block_height=HEIGHT, mesh_size=0.1
    ).to_model()
    model.body("base", rock, kind=base_kind, fixed="base_bottom")
    model.body("block", rock, kind="rigid")
    model.joint("block", "base", dda.Joint(friction_angle=30.0))
    model.gravity((0.0, -G))
    return model, dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]


def rgb(colour: str) -> np.ndarray:
    """RGB in [0, 1] of a ``#rrggbb`` colour (as matplotlib reads it)."""
    from matplotlib.colors import to_rgb

    return np.array(to_rgb(colour))


def with_bodies(result, model):
    """The result with the model's bodies, as the analysis passes them."""
    assert result.cell_body is not None  # the analysis passes them
    expected = np.zeros(len(result.stress.x.array) // 4, dtype=np.int32)
    for body in model.bodies.values():
        expected[body.cells] = body.tag
    np.testing.assert_array_equal(result.cell_body, expected)
    assert result.body_kinds == {b.tag: b.kind for b in model.bodies.values()}
    assert result.body_names == {b.tag: b.name for b in model.bodies.values()}
    return result


def without_bodies(result):
    """The result without the bodies of its cells (e.g. one built by hand)."""
    return dataclasses.replace(result, cell_body=None, body_kinds=None, body_names=None)


def areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = (points[triangles[:, k], :2] for k in range(3))
    return 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])


@pytest.fixture(scope="module")
def rigid_pair(rock):
    return resting_block(rock, "rigid")


@pytest.fixture(scope="module")
def on_elastic_base(rock):
    return resting_block(rock, "fe")


# -- magnification ------------------------------------------------------------------------


def test_round_off_is_drawn_at_true_scale(rigid_pair):
    """A rigid block at rest on a rigid base moves by round-off: no x1e15 toppled block."""
    model, result = rigid_pair
    u = plot.vertex_values(result.displacement)
    assert np.abs(u).max() < 1e-12  # round-off: today's default magnified it by 5e15
    picture = plot.result_picture(result)
    assert picture.scale == 1.0
    assert "true scale" in picture.text
    np.testing.assert_allclose(picture.points[:, :2], result.coordinates[:, :2], atol=1e-12)


def test_small_displacement_is_magnified_to_a_fraction_of_the_size(on_elastic_base):
    _, result = on_elastic_base
    picture = plot.result_picture(result)
    largest = np.linalg.norm(plot.vertex_values(result.displacement), axis=1).max()
    assert picture.scale == pytest.approx(0.05 * picture.size / largest, rel=1e-12)
    assert f"x{picture.scale:.3g}" in picture.text


def test_magnification_rules():
    reference = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    along = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert plot.magnification(reference, 0.5 * along) == 1.0  # visible: true scale
    assert plot.magnification(reference, 1e-12 * along) == 1.0  # round-off: true scale
    assert plot.magnification(reference, 1e-4 * along) == pytest.approx(500.0)
    assert plot.magnification(reference, 1e-8 * along) == plot.MAX_SCALE  # capped
    # the nodes flowing plastically do not set the factor
    flowing = np.array([[1e-2, 0.0], [1e-4, 0.0], [0.0, 0.0]])
    measured = np.array([False, True, True])
    assert plot.magnification(reference, flowing) == pytest.approx(5.0)
    assert plot.magnification(reference, flowing, measured=measured) == pytest.approx(500.0)


def test_a_localized_displacement_does_not_fold_the_picture(on_elastic_base):
    """A large displacement at one node (a footing corner) is not magnified into a fold."""
    _, result = on_elastic_base
    picture = plot.result_picture(result)
    reference = picture.points.copy()
    reference[:, :2] -= picture.scale * plot.vertex_values(result.displacement)
    # every node but one moves little; the one (inside the base) moves much more
    u = np.tile([0.0, -1e-6], (len(reference), 1))
    corner = int(np.argmin(np.linalg.norm(reference[:, :2] - [0.3, -0.2], axis=1)))
    u[corner] = [0.0, -2e-3]
    triangles = picture.triangles
    unchecked = plot.magnification(reference, u, measured=np.arange(len(u)) != corner)
    assert areas(reference[:, :2] + unchecked * u, triangles).min() < 0  # it would fold
    scale = plot.magnification(reference, u, triangles, measured=np.arange(len(u)) != corner)
    assert scale > 1.0
    drawn = areas(reference[:, :2] + scale * u, triangles)
    assert np.all(drawn >= 0.5 * areas(reference, triangles) - 1e-12)


# -- legend, bodies, forces ------------------------------------------------------------------


def test_every_pair_state_is_in_the_legend_and_visible(on_elastic_base, tmp_path):
    model, result = on_elastic_base
    picture = plot.result_picture(result)
    counts = result.contacts.states()
    for name in ("open", "stick", "slip"):
        entry = [colour for text, colour in picture.legend if text == f"{name} ({counts[name]})"]
        assert len(entry) == 1
        assert np.all(rgb(entry[0]) < 0.9)  # not white on white
    state_colours = [plot.STATE_COLOURS[code] for code in (0, 1, 2)]
    assert len(set(state_colours)) == 3

    # the picture shows every state's colour (legend glyph and text), on white
    from PIL import Image

    path = plot.plot_result(with_bodies(result, model), tmp_path / "states.png")
    pixels = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    for colour in state_colours:
        near = np.linalg.norm(pixels - 255 * rgb(colour), axis=2) < 12
        assert near.sum() > 15, colour


def test_rigid_bodies_are_coloured_by_body_and_forces_drawn(rigid_pair, on_elastic_base):
    # without the model's bodies: the mesh's parts, zero stress means coloured by body
    model, result = rigid_pair
    picture = plot.result_picture(without_bodies(result))
    assert not picture.scalar_cells.any() and picture.label == ""  # no 0.00 ... 0.00 bar
    colours = [np.unique(picture.cell_colours[picture.cell_body == b], axis=0) for b in (0, 1)]
    assert all(len(c) == 1 for c in colours) and not np.allclose(colours[0], colours[1])

    # a rigid block on an elastic base, with the bodies the analysis passes
    model, result = on_elastic_base
    result = with_bodies(result, model)
    picture = plot.result_picture(result)
    block, base = model.bodies["block"], model.bodies["base"]
    assert not picture.scalar_cells[block.cells].any()
    assert picture.scalar_cells[base.cells].all()
    assert np.isfinite(picture.cell_values[base.cells]).all()
    assert any(text == "block (rigid)" for text, _ in picture.legend)

    # contact-force arrows: along the force on each pair's point body, longest 8 % of size
    contacts = result.contacts
    force = plot.point_body_force(contacts)
    arrows = picture.force_vectors
    assert arrows is not None
    scale = np.linalg.norm(force, axis=1).max() / (0.08 * picture.size)
    np.testing.assert_allclose(arrows[:, :2] * scale, force, rtol=1e-12, atol=1e-9)
    # the arrows on the block balance its weight
    on_block = force[contacts.point_body == block.tag].sum(axis=0) - force[
        contacts.segment_body == block.tag
    ].sum(axis=0)
    np.testing.assert_allclose(on_block, [0.0, WEIGHT], rtol=1e-6, atol=1e-6 * WEIGHT)
    assert plot.result_picture(result, forces=False).force_vectors is None


def test_plastic_zone_is_categorical(on_elastic_base):
    model, result = on_elastic_base
    base = model.bodies["base"].cells
    zone = np.arange(len(base)) % 3  # cells in each zone
    n = len(base)
    plastic = PlasticResults(
        cells=base,
        multipliers=np.zeros((n, 6)),
        plastic_strain=np.zeros((n, 3)),
        equivalent_plastic_strain=np.zeros(n),
        zone=zone,
        cell_stress=np.zeros((n, 3)),
        yield_value=np.zeros(n),
        candidate_planes=0,
        total_planes=6 * n,
    )
    picture = plot.result_picture(
        dataclasses.replace(with_bodies(result, model), plastic=plastic), component="plastic_zone"
    )
    assert picture.label == "" and not picture.scalar_cells.any()  # no continuous bar
    for code, name in ((0, "elastic"), (1, "yielded earlier"), (2, "yielding now")):
        count = int(np.sum(zone == code))
        assert (f"{name} ({count} cells)", plot.ZONE_COLOURS[code]) in picture.legend
        np.testing.assert_allclose(
            picture.cell_colours[base[zone == code]],
            np.tile(rgb(plot.ZONE_COLOURS[code]), (count, 1)),
        )


def test_plastic_zone_of_a_cell_is_the_largest_of_its_points(on_elastic_base):
    """A cell shows the largest zone of its plastic points and their mean strain.

    Three plastic points per cell, as for P2 bodies with Gauss points.
    """
    model, result = on_elastic_base
    base = model.bodies["base"].cells
    n = 3 * len(base)
    zone = np.zeros(n, dtype=np.int8)
    zone[1::6] = 2  # the second point of every other cell flows now
    strain = np.arange(n, dtype=float)
    plastic = PlasticResults(
        cells=np.repeat(base, 3),
        multipliers=np.zeros((n, 6)),
        plastic_strain=np.zeros((n, 3)),
        equivalent_plastic_strain=strain,
        zone=zone,
        cell_stress=np.zeros((n, 3)),
        yield_value=np.zeros(n),
        candidate_planes=0,
        total_planes=6 * n,
        points_per_cell=3,
    )
    shown = dataclasses.replace(with_bodies(result, model), plastic=plastic)
    picture = plot.result_picture(shown, component="plastic_zone")
    flowing = base[::2]
    assert (f"yielding now ({len(flowing)} cells)", plot.ZONE_COLOURS[2]) in picture.legend
    np.testing.assert_allclose(
        picture.cell_colours[flowing], np.tile(rgb(plot.ZONE_COLOURS[2]), (len(flowing), 1))
    )
    picture = plot.result_picture(shown, component="equivalent_plastic_strain")
    np.testing.assert_allclose(picture.cell_values[base], strain.reshape(-1, 3).mean(axis=1))


# -- animation -------------------------------------------------------------------------------


def test_animation_frames_rotate_the_pairs_and_share_one_colour_range(block_on_base):
    model = block_on_base(dda.Joint(friction_angle=30.0))
    run = dda.StaticAnalysis(model, verbose=False, update_geometry=True)
    results = run.run([0.5, 1.0])
    animation = plot.animation_frames(results, rotation=-20.0)
    largest = max(np.linalg.norm(plot.vertex_values(r.displacement), axis=1).max() for r in results)
    assert animation.clim == (0.0, largest)
    for frame, result in zip(animation.frames, results, strict=True):
        # a pair sits on a mesh node of its body: in the drawing too, not un-rotated
        gaps = np.linalg.norm(
            frame.contact_points[:, None, :2] - frame.points[None, :, :2], axis=2
        ).min(axis=1)
        true_gaps = np.linalg.norm(
            result.contacts.position[:, None] - result.coordinates[None, :, :2], axis=2
        ).min(axis=1)
        np.testing.assert_allclose(gaps, true_gaps, atol=1e-12)
        assert len(frame.contact_points) == len(result.contacts)


# -- the VTK window ------------------------------------------------------------------------


def test_a_picture_prints_no_x_server_warning(tmp_path):
    script = (
        "from mpi4py import MPI\n"
        "import dolfinx, dda_fenicsx.plot as p\n"
        "mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)\n"
        "V = dolfinx.fem.functionspace(mesh, ('Lagrange', 1, (2,)))\n"
        "u = dolfinx.fem.Function(V); u.x.array[::2] = 0.01\n"
        f"p.plot_deformed(u, {str(tmp_path / 'u.png')!r})\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "bad X server" not in done.stderr + done.stdout
    assert "WARN" not in done.stderr
    assert (tmp_path / "u.png").stat().st_size > 1000
