"""Static equilibrium iteration: stiffness contrasts, graded meshes, collapse mechanisms.

No silent wrong answer: a stable model must converge (not be reported as a limit), and
an accepted increment must say how well it is in equilibrium and warn when it responds
like a collapse mechanism.
"""

import math
import warnings

import numpy as np
import pytest

import dda_fenicsx as dda

RHO, G = 2600.0, 9.81
BASE_E = 1.0e8  # a soft base (clay-like); the block is RATIO times stiffer
BLOCK_WIDTH, BLOCK_HEIGHT, BASE_WIDTH, BASE_HEIGHT = 1.0, 0.5, 3.0, 1.0
WEIGHT = RHO * G * (BLOCK_WIDTH * BLOCK_HEIGHT + BASE_WIDTH * BASE_HEIGHT)
C = 1.0e4  # cohesion of the Mohr-Coulomb soil (Pa)


def stiff_block_on_soft_base(kind: str, ratio: float):
    """A block (E = ratio * BASE_E) resting under gravity on a fixed base."""
    model = dda.geometry.block_on_base(
        block_width=BLOCK_WIDTH,
        block_height=BLOCK_HEIGHT,
        base_width=BASE_WIDTH,
        base_height=BASE_HEIGHT,
        mesh_size=0.1,
        conforming=False,
    ).to_model()
    model.body("base", dda.Elastic(E=BASE_E, nu=0.25, density=RHO), fixed="base_bottom")
    model.body("block", dda.Elastic(E=ratio * BASE_E, nu=0.25, density=RHO), kind=kind)
    model.joint("block", "base", dda.Joint(friction_angle=35.0))
    model.gravity((0.0, -G))
    return model


CASES = [(kind, ratio) for kind in ("fe", "rigid", "dda") for ratio in (1.0, 1e3, 1e6, 1e9)]


@pytest.mark.parametrize(("kind", "ratio"), CASES)
def test_stiff_block_on_soft_base_carries_its_weight(kind, ratio):
    run = dda.StaticAnalysis(stiff_block_on_soft_base(kind, ratio), verbose=False)
    results = list(run.steps([1.0]))
    assert run.limit is None
    assert len(results) == 1
    result = results[0]
    assert result.reaction[1::2].sum() == pytest.approx(WEIGHT, rel=1e-8)
    # at the tolerance: no round-off floor above it here
    assert result.out_of_balance <= run.tolerance
    if kind != "dda":  # the residual of the updated stresses agrees (DDA: 2e-8 at 1e9)
        assert result.equilibrium_residual <= 10.0 * run.tolerance


def test_graded_hertz_mesh_converges_at_the_default_tolerance():
    """Element size a / 20 at the contact, 100 times coarser away from it."""
    radius, E, nu = 0.2, 1.0e9, 0.3
    a = 0.01 * radius
    load = math.pi * E / (2.0 * (1.0 - nu**2)) * a**2 / (4.0 * radius)
    model = dda.geometry.cylinder_on_block(
        radius=radius,
        block_width=2.0 * radius,
        block_height=radius,
        mesh_size=5.0 * a,
        contact_mesh_size=a / 20.0,
        contact_zone=1.5 * a,
        grading=1.0,
    ).to_model()
    material = dda.Elastic(E=E, nu=nu)
    model.body("block", material, fixed="block_bottom")
    model.body("cylinder", material)
    model.joint("block", "cylinder", dda.Joint(friction_angle=30.0))
    model.traction("cylinder_top", (0.0, -load / (2.0 * radius)))
    run = dda.StaticAnalysis(model, search_distance=0.2 * a, verbose=False)
    results = list(run.steps([1.0]))
    assert run.limit is None
    assert len(results) == 1
    result = results[0]
    assert result.out_of_balance <= 1e-11
    assert result.equilibrium_residual <= 1e-10
    assert result.reaction[1::2].sum() == pytest.approx(load, rel=1e-9)


def footing(crossed: bool) -> dda.Model:
    """Half a Mohr-Coulomb layer (phi = 0) under a strip footing's pressure (load control)."""
    if crossed:
        layout = dda.geometry.strip_footing(
            half_width=1.0, width=4.0, depth=2.0, mesh_size=0.8, footing_mesh_size=0.25
        )
        names = ("soil_footing", "soil_bottom", "soil_side", "soil_symmetry")
    else:  # an unstructured P1 mesh, which locks
        layout = dda.geometry.polygons(
            [("soil", [(0.0, -2.0), (4.0, -2.0), (4.0, 0.0), (1.0, 0.0), (0.0, 0.0)])],
            mesh_size=0.25,
        )
        names = ("soil_side3", "soil_side0", "soil_side1", "soil_side4")
    model = layout.to_model()
    soil = dda.MohrCoulomb(E=1e8, nu=0.3, cohesion=C, friction_angle=0.0, planes=6)
    model.body("soil", soil)
    top, bottom, side, symmetry = names
    model.fix(bottom)
    model.fix(side, (0,))
    model.fix(symmetry, (0,))
    model.traction(top, (0.0, -C))  # load factor = q / c; Prandtl: 2 + pi
    return model


def test_locking_mesh_past_the_limit_warns_of_a_mechanism():
    run = dda.StaticAnalysis(footing(crossed=False), verbose=False)
    with pytest.warns(UserWarning, match="collapse mechanism") as caught:
        results = list(run.steps(np.arange(1.0, 8.0)))
    # the locking mesh carries 7 > 2 + pi: every increment is accepted, in equilibrium
    assert run.limit is None and len(results) == 7
    assert all(r.equilibrium_residual <= 1e-10 for r in results)
    message = next(str(w.message) for w in caught if "collapse mechanism" in str(w.message))
    assert "load factor 6" in message
    assert "cells flow" in message
    assert "crossed-diagonal" in message


def test_crossed_mesh_below_the_limit_does_not_warn():
    run = dda.StaticAnalysis(footing(crossed=True), verbose=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        results = list(run.steps([1.0, 2.0, 3.0, 4.0, 5.0]))
    assert run.limit is None and len(results) == 5
    assert (results[-1].plastic.zone == 2).any()
    assert all(r.equilibrium_residual <= 1e-10 for r in results)
