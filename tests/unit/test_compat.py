"""DOLFINx version gate: missing, too old, supported."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from dda_fenicsx import _compat

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("version", ["0.10.0", "0.11.0.post0", "0.12.0.dev0", "1.0"])
def test_supported_versions_pass(version):
    _compat.check_dolfinx_version(version)


@pytest.mark.parametrize("version", ["0.5.2", "0.9.0", "0.9.99", "garbage"])
def test_old_version_names_version_and_fix(version):
    with pytest.raises(ImportError) as info:
        _compat.check_dolfinx_version(version)
    message = str(info.value)
    assert f"DOLFINx {version} is installed" in message
    assert "pip install" in message and "conda install" in message
    assert "\n" not in message  # one paragraph


def test_missing_dolfinx_says_none_found():
    with pytest.raises(ImportError, match=r"found: none"):
        _compat.check_dolfinx_version(None)


def test_parse_version():
    assert _compat.parse_version("0.11.0.post0") == (0, 11, 0)
    assert _compat.parse_version("v0.10") == (0, 10)
    with pytest.raises(ValueError):
        _compat.parse_version("dev")


def _import_with_fake_dolfinx(tmp_path, init_source):
    """Import dda_fenicsx in a fresh interpreter that finds a fake dolfinx first."""
    fake = tmp_path / "dolfinx"
    fake.mkdir()
    (fake / "__init__.py").write_text(textwrap.dedent(init_source))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(REPO)]))
    return subprocess.run(
        [sys.executable, "-c", "import dda_fenicsx"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def test_package_import_refuses_debian_12_dolfinx(tmp_path):
    result = _import_with_fake_dolfinx(tmp_path, '__version__ = "0.5.2"\n')
    assert result.returncode != 0
    assert "DOLFINx 0.5.2 is installed" in result.stderr
    assert "dolfinx-solver-real" in result.stderr


def test_package_import_without_dolfinx(tmp_path):
    result = _import_with_fake_dolfinx(tmp_path, 'raise ImportError("No module named dolfinx")\n')
    assert result.returncode != 0
    assert "no DOLFINx could be imported (found: none)" in result.stderr


def test_mpi4py_is_imported_before_dolfinx(tmp_path):
    # The fake dolfinx fails unless mpi4py is already imported.
    source = """
        import sys
        if "mpi4py.MPI" not in sys.modules:
            raise RuntimeError("dolfinx imported before mpi4py.MPI")
        __version__ = "0.4.0"
    """
    result = _import_with_fake_dolfinx(tmp_path, source)
    assert "dolfinx imported before mpi4py" not in result.stderr
    assert "DOLFINx 0.4.0 is installed" in result.stderr
