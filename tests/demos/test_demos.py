"""Demos run as plain Python and end with a JSON line that matches their reference."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

DEMOS = Path(__file__).resolve().parents[2] / "demos"

# demo file -> largest relative error accepted against its analytical reference
CASES = {
    "demo_elastic_column.py": 1e-10,
    "demo_block_on_block.py": 1e-8,  # total normal force = weight
    "demo_block_pull.py": 0.01,  # gross sliding within 1 % of c l + W tan(phi)
    "demo_hertz.py": 0.03,  # p0 within 3 % on the finest mesh
    "demo_sliding_block.py": 0.005,  # travel within 0.5 % over about 1 m
    "demo_toppling.py": 0.0,  # all four Wyllie & Mah regimes
    # Prandtl with the inscribed hexagon: 0.85 to 1.03 of 5.14 c
    "demo_strip_footing.py": 0.15,
    "demo_rough_footing.py": 0.15,  # plasticity and a frictional joint in one LCP
    "demo_masonry_wall.py": 1e-8,  # base reaction = weight of 55 rigid bricks
    "demo_mixed_bodies.py": 1e-8,  # rigid, DDA, elastic and plastic bodies
}


def _run(name: str) -> tuple[dict, tuple[str, ...]]:
    """Run a demo in a fresh folder; return its JSON line and the pictures it wrote."""
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="demo-"))
    env = dict(os.environ, MPLBACKEND="Agg")
    result = subprocess.run(
        [sys.executable, str(DEMOS / name)],
        cwd=folder,
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    last = json.loads(result.stdout.strip().splitlines()[-1])
    return last, tuple(str(p) for p in folder.glob("output/*.png"))


# the demo each test without a ``name`` parameter reads
DEMO_OF_TEST = {
    "test_hertz_half_width_and_convergence": "demo_hertz.py",
    "test_pull_demo_frictional_and_brittle_cases": "demo_block_pull.py",
    "test_sliding_demo_error_against_dt_and_steady_normal_force": "demo_sliding_block.py",
    "test_sliding_demo_damped_soft_block_slides_steadily": "demo_sliding_block.py",
}

_RUNS: dict = {}
_POOL: list = []


def start_demos(items: list, workers: int) -> None:
    """Start the demos the selected tests need, in the background (tests/conftest.py).

    Called when the collection is finished: the demo tests run last, and their demos
    run meanwhile in processes of their own, ``workers`` at a time (one beside the other
    tests, two when only demo tests run), the longest first.
    """
    from concurrent.futures import ThreadPoolExecutor

    needed = set()
    for item in items:
        callspec = getattr(item, "callspec", None)
        if callspec is not None and "name" in callspec.params:
            needed.add(callspec.params["name"])
        elif item.originalname in DEMO_OF_TEST:
            needed.add(DEMO_OF_TEST[item.originalname])
    longest_first = ("demo_rough_footing.py", "demo_mixed_bodies.py", "demo_sliding_block.py")
    order = sorted(needed, key=lambda name: (name not in longest_first, name))
    pool = ThreadPoolExecutor(max_workers=workers)
    _POOL.append(pool)
    _RUNS.update({name: pool.submit(_run, name) for name in order})


def stop_demos() -> None:
    """Wait for the demos started and forget them (at the end of the session)."""
    for pool in _POOL:
        pool.shutdown(wait=True, cancel_futures=True)
    _POOL.clear()
    _RUNS.clear()


def run_demo(name: str) -> tuple[dict, tuple[str, ...]]:
    """The JSON line and pictures of a demo (run once per test session)."""
    return _RUNS[name].result()


@pytest.mark.parametrize("name, tolerance", sorted(CASES.items()))
def test_demo_matches_reference(name, tolerance):
    last, pictures = run_demo(name)
    assert set(last) >= {"case", "quantity", "computed", "reference", "rel_error", "params"}
    assert abs(last["computed"] - last["reference"]) <= tolerance * abs(last["reference"])
    assert last["rel_error"] <= tolerance
    assert pictures, "the demo wrote no picture"


def test_hertz_half_width_and_convergence():
    """Hertz: a within 3 % too, and both errors fall under refinement."""
    params = run_demo("demo_hertz.py")[0]["params"]
    assert len(params["contact_sizes"]) >= 3
    assert params["half_width_rel_error"] <= 0.03
    for errors in (params["p0_rel_errors"], params["half_width_rel_errors"]):
        assert all(fine < coarse for coarse, fine in zip(errors, errors[1:], strict=False))


def test_pull_demo_frictional_and_brittle_cases():
    """Pull ramp: c = 0 limit within 1 %; brittle residual W tan(phi) within 1 %."""
    params = run_demo("demo_block_pull.py")[0]["params"]
    frictional = params["frictional_limit_N"] / params["frictional_reference_N"]
    assert abs(frictional - 1.0) <= 0.01
    residual = params["brittle_residual_N"] / params["brittle_residual_reference_N"]
    assert abs(residual - 1.0) <= 0.01
    assert params["brittle_peak_N"] > params["brittle_residual_N"]
    assert params["max_equilibrium_error"] <= 1e-8


def test_sliding_demo_error_against_dt_and_steady_normal_force():
    """Sliding block, Shi's scheme: travel within 0.5 % for every time step; N steady."""
    params = run_demo("demo_sliding_block.py")[0]["params"]
    assert len(params["shi_errors_vs_dt"]) >= 3
    assert all(error <= 0.005 for error in params["shi_errors_vs_dt"].values())
    assert params["largest_error_beyond_0.1m"] <= 0.005
    low, high = params["soft_block_normal_force_range"]["shi"]
    assert 0.9 <= low <= high <= 1.1


def test_sliding_demo_damped_soft_block_slides_steadily():
    """5 % stiffness-proportional damping at 104 Hz: N within 10 %, travel within 0.5 %."""
    params = run_demo("demo_sliding_block.py")[0]["params"]
    assert params["damping"]["kind"] == "stiffness"
    low, high = params["damped_normal_force_range_after_0.3s"]
    assert 0.9 <= low <= high <= 1.1
    assert params["damped_travel_error"] <= 0.005
    assert params["damped_viscous_dissipation"] > 0


@pytest.mark.parametrize("name", ["demo_strip_footing.py", "demo_rough_footing.py"])
def test_footing_limits_are_within_the_hexagon_bounds(name):
    """Prandtl: 0.85 <= q / (2 + pi) c <= 1.03 with six planes, on a reached plateau."""
    params = run_demo(name)[0]["params"]
    assert 0.85 <= params["ratio"] <= 1.03
    if "last_step_change" in params:
        assert params["last_step_change"] < 1e-3
    if "contact_force_balance" in params:  # the joint carries the whole footing load
        assert params["contact_force_balance"] < 1e-9
