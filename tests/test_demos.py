"""Demos run as plain Python and end with a JSON line that matches their reference."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

DEMOS = Path(__file__).resolve().parents[1] / "demos"

# demo file -> largest relative error accepted against its analytical reference
CASES = {
    "demo_elastic_column.py": 1e-10,
}


@pytest.mark.parametrize("name, tolerance", sorted(CASES.items()))
def test_demo_matches_reference(name, tolerance, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    result = subprocess.run(
        [sys.executable, str(DEMOS / name)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    last = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(last) >= {"case", "quantity", "computed", "reference", "rel_error", "params"}
    assert abs(last["computed"] - last["reference"]) <= tolerance * abs(last["reference"])
    assert last["rel_error"] <= tolerance
    assert list(tmp_path.glob("output/*.png")), "the demo wrote no picture"
