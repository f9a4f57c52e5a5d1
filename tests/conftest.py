"""Shared fixtures (the block-on-base models of the static benchmarks) and the test order.

The demo tests (tests/demos/test_demos.py) run last; their demos start in the background as
soon as the tests are collected, so that they run beside the other tests.
"""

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


def _is_demo_test(item) -> bool:
    return item.path.name == "test_demos.py"


def pytest_collection_modifyitems(session, config, items):
    """Run the demo tests last (their demos run in the background meanwhile)."""
    items.sort(key=_is_demo_test)  # stable: the other tests keep their order


def pytest_collection_finish(session):
    """Start the demos that the selected demo tests need, in the background."""
    demo_items = [item for item in session.items if _is_demo_test(item)]
    if demo_items and not session.config.option.collectonly:
        workers = 2 if len(demo_items) == len(session.items) else 1
        demo_items[0].module.start_demos(demo_items, workers)


def pytest_sessionfinish(session, exitstatus):
    """Stop the background demos (waiting for the ones running)."""
    for item in getattr(session, "items", []):
        if _is_demo_test(item):
            item.module.stop_demos()
            return
