"""Start checks and the bounded limit search: no silent wrong answer when nothing is carried.

A body held by nothing (a forgotten ``fix``, a block floating above the base) is a clear
error of a static analysis (a dynamic one lets it fall); a body inside another is an
overlap; a first increment without equilibrium is reported as such, and the limit search
is bounded, while a real limit load is bracketed as before.
"""

import warnings

import pytest
from conftest import HEIGHT, PHI, G, friction_strength

import dda_fenicsx as dda

UNSUPPORTED = "is not supported: fix one of its boundaries, or place it in contact with a"


@pytest.fixture
def rectangles(rock):
    """Factory: rectangular FE bodies of the rock (the first one fixed on its bottom)."""

    def build(specs, *, fixed_first=True, kinds=None, mesh_size=0.25):
        model = dda.geometry.rectangles(specs, mesh_size).to_model()
        for k, (name, *_) in enumerate(specs):
            model.body(name, rock, kind=(kinds or {}).get(name, "fe"))
            if k == 0 and fixed_first:
                model.fix(f"{name}_bottom")
        model.default_joint = dda.Joint(friction_angle=PHI)
        model.gravity((0.0, -G))
        return model

    return build


BASE = ("base", -1.5, -1.0, 3.0, 1.0)
FLOATING = ("block", -0.5, 0.5, 1.0, 0.5)  # 0.5 above the base: no pair within reach


def quiet(function, *args, **kwargs):
    """Call without the warnings of the set-up (joints not yet in contact)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function(*args, **kwargs)


def test_floating_block_is_a_clear_error_of_a_static_analysis(rectangles):
    model = rectangles([BASE, FLOATING])
    with pytest.raises(ValueError, match=f"body 'block' {UNSUPPORTED} supported body"):
        quiet(dda.StaticAnalysis, model, verbose=False)


def test_floating_block_falls_freely_in_a_dynamic_analysis(rectangles):
    model = rectangles([BASE, FLOATING], kinds={"block": "rigid"})
    run = quiet(dda.DynamicAnalysis, model, 1e-2, verbose=False)
    run.run(5)
    # no contact yet: free fall, v0 = -g t^2 / 2
    assert run.generalized_dofs("block")[1] == pytest.approx(-0.5 * G * run.time**2, rel=1e-6)


def test_forgotten_fix_of_a_single_body_is_a_clear_error(rectangles):
    model = rectangles([FLOATING], fixed_first=False)
    with pytest.raises(ValueError, match=f"body 'block' {UNSUPPORTED}.*no support holds it"):
        dda.StaticAnalysis(model, verbose=False)


def test_partial_support_with_a_loaded_free_motion_is_a_clear_error(rectangles):
    """Fixed in x on its left side: the supports hold x and the rotation, gravity pulls y."""
    model = rectangles([FLOATING], fixed_first=False)
    model.fix("block_left", (0,))
    with pytest.raises(ValueError, match="leave the translation along y free"):
        dda.StaticAnalysis(model, verbose=False)


def test_partial_support_with_an_unloaded_free_motion_is_held(rectangles):
    """On rollers (fixed in y on its bottom): x is free but no load acts along it."""
    model = rectangles([FLOATING], fixed_first=False)
    model.fix("block_bottom", (1,))
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    weight = 2600.0 * G * 0.5
    assert result.reaction[1::2].sum() == pytest.approx(weight, rel=1e-8)


def test_cluster_touching_nothing_supported_names_its_bodies(rectangles):
    left, right = ("left", -0.5, 0.5, 0.5, 0.5), ("right", 0.0, 0.5, 0.5, 0.5)
    model = rectangles([BASE, left, right])
    with pytest.raises(ValueError, match="bodies 'left', 'right' are not supported"):
        quiet(dda.StaticAnalysis, model, verbose=False)


def test_block_on_a_block_on_the_fixed_base_is_held_through_contact(rectangles):
    lower, upper = ("lower", -0.5, 0.0, 1.0, 0.5), ("upper", -0.25, 0.5, 0.5, 0.5)
    model = rectangles([BASE, lower, upper])
    result = dda.StaticAnalysis(model, verbose=False).run([1.0])[-1]
    weight = 2600.0 * G * (3.0 + 0.5 + 0.25)
    assert result.reaction[1::2].sum() == pytest.approx(weight, rel=1e-8)


@pytest.mark.parametrize("analysis", ["static", "dynamic"])
def test_block_inside_another_is_an_overlap(rectangles, analysis):
    model = rectangles([BASE, ("block", -0.2, -0.7, 0.4, 0.3)])
    match = "bodies 'block' and 'base' overlap: 'block' lies entirely inside 'base'"
    with pytest.raises(ValueError, match=match):
        if analysis == "static":
            quiet(dda.StaticAnalysis, model, verbose=False)
        else:
            quiet(dda.DynamicAnalysis, model, 1e-2, verbose=False)


def test_block_in_a_notch_is_not_an_overlap(rock):
    """Inside the other body's bounding box, outside the body: no overlap."""
    notched = [(-1.5, -1), (1.5, -1), (1.5, 1), (1, 1), (1, -0.5), (-1, -0.5), (-1, 1), (-1.5, 1)]
    block = [(-0.3, 0.0), (0.3, 0.0), (0.3, 0.4), (-0.3, 0.4)]
    model = dda.geometry.polygons([("u", notched), ("block", block)], 0.25).to_model()
    model.body("u", rock, fixed="u_side0")
    model.body("block", rock, kind="rigid")
    model.gravity((0.0, -G))
    run = quiet(dda.DynamicAnalysis, model, 1e-2, verbose=False)
    run.run(3)
    # accepted, and the block falls freely towards the notch's floor 0.5 below it
    assert run.generalized_dofs("block")[1] == pytest.approx(-0.5 * G * run.time**2, rel=1e-6)


def tilted_block(block_on_base):
    """Gravity at 45 degrees on a 30-degree joint: the block slides at any load factor."""
    model = block_on_base(dda.Joint(friction_angle=PHI), mesh_size=0.25)
    model.gravity((-G, -G))
    return model


def test_first_increment_without_equilibrium_is_reported_as_such(block_on_base):
    run = dda.StaticAnalysis(tilted_block(block_on_base), verbose=False)
    assert not list(run.steps([1.0], limit_tolerance=None))
    limit = run.limit
    assert limit.last_accepted is None
    assert limit.message.startswith(
        "the first increment (load factor 1) has no static equilibrium: interface base-block slides"
    )
    assert "check the supports" in limit.message and "dead loads" in limit.message
    assert ("base", "block", "slides") in limit.interfaces


def test_limit_search_without_any_equilibrium_is_bounded(block_on_base):
    """Dead loads not carried: the search stops near 0 instead of at 1e-304."""
    run = dda.StaticAnalysis(tilted_block(block_on_base), verbose=False)
    assert not list(run.steps([1.0]))
    limit = run.limit
    assert limit.last_accepted is None
    assert 1e-7 < limit.load_factor <= 1e-6
    assert "nor has any of 20 smaller load factors" in limit.message
    assert "no equilibrium even at load factor ~0" in limit.message
    assert "check the supports, the gravity and the dead loads" in limit.message


def pull(block_on_base, limit_factor):
    """The block pulled on the base: gross sliding at ``limit_factor``."""
    model = block_on_base(dda.Joint(friction_angle=PHI), mesh_size=0.25)
    model.traction("block_left", (friction_strength() / HEIGHT / limit_factor, 0.0))
    return dda.StaticAnalysis(model, verbose=False)


def test_real_limit_is_bracketed_from_a_failed_first_increment(block_on_base):
    run = pull(block_on_base, 0.63)
    accepted = [result.load_factor for result in run.steps([1.0])]
    limit = run.limit
    assert accepted[-1] == limit.last_accepted
    assert limit.last_accepted < limit.load_factor <= (1 + 1e-3) * limit.last_accepted
    assert limit.last_accepted <= 0.63 * 1.005 and limit.load_factor >= 0.63 * 0.995
    assert limit.message.startswith(f"equilibrium lost at load factor {limit.load_factor:.6g}")
    # the last accepted increment carries the pull through the joint
    carried = abs(run.results[-1].contacts.shear_force.sum())
    assert carried == pytest.approx(limit.last_accepted / 0.63 * friction_strength(), rel=1e-6)


def test_limit_search_stops_at_the_bound_of_halvings(block_on_base):
    run = pull(block_on_base, 0.63)
    list(run.steps([1.0], limit_tolerance=1e-300))
    assert run.limit.last_accepted < run.limit.load_factor
    assert "the search stopped after" in run.limit.message


@pytest.mark.parametrize("bad", [0.0, 1.0, -1e-3, float("nan"), float("inf"), "1e-3", True])
def test_invalid_limit_tolerance_is_a_clear_error(block_on_base, bad):
    run = pull(block_on_base, 0.63)
    with pytest.raises(ValueError, match="limit_tolerance must be None .* or a number in"):
        run.steps([1.0], limit_tolerance=bad)
