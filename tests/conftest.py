"""Shared fixtures: the block-on-base models of the static benchmarks."""

import numpy as np
import pytest

import dda_fenicsx as dda

RHO, G = 2600.0, 9.81
WIDTH, HEIGHT = 1.0, 0.5
WEIGHT = RHO * G * WIDTH * HEIGHT
PHI = 30.0


@pytest.fixture(scope="session")
def rock() -> dda.Elastic:
    return dda.Elastic(E=1.0e9, nu=0.25, density=RHO)


@pytest.fixture
def block_on_base(rock):
    """Factory: a block on a fixed base under gravity, with the given joint."""

    def build(joint: dda.Joint, conforming: bool = True, mesh_size: float = 0.1) -> dda.Model:
        model = dda.geometry.block_on_base(
            block_width=WIDTH, block_height=HEIGHT, mesh_size=mesh_size, conforming=conforming
        ).to_model()
        model.body("base", rock, fixed="base_bottom")
        model.body("block", rock)
        model.joint("block", "base", joint)
        model.gravity((0.0, -G))
        return model

    return build


def friction_strength() -> float:
    """W tan(phi) of the block of the fixtures."""
    return WEIGHT * np.tan(np.radians(PHI))
