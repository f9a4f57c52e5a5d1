"""The README's code examples run as written (the README must stay honest)."""

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


@pytest.mark.slow
def test_readme_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 3, "the README lost its examples"
    with tempfile.TemporaryDirectory(prefix="readme-") as folder:
        script = Path(folder) / "examples.py"
        script.write_text("\n\n".join(blocks))
        result = subprocess.run(
            [sys.executable, str(script)],
            cwd=folder,
            capture_output=True,
            text=True,
            env=dict(os.environ, MPLBACKEND="Agg"),
            timeout=600,
        )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "cells yielding" in result.stdout
