"""Cost per step of writing results: flat for the VTX writer, growing for the old XDMF one.

Writes ``--steps`` increments (default 2,000) of a small model (a 16 x 16 square, P1
displacement, DG0 stress, 20 contact pairs, the mesh moved at each step) and prints the
milliseconds per step around step 100 and around the last step, for

* ``new``: :class:`dda_fenicsx.results.ResultsWriter` (VTX/BP + contact collection);
* ``new+xdmf``: the same with ``xdmf=True`` (with ``--xdmf``);
* ``old``: the ResultsWriter of the last commit (``git show HEAD:dda_fenicsx/results.py``),
  when it is still an XDMF writer (skipped otherwise, or with ``--no-old``).

Run: ``.venv/bin/python benchmarks/bench_output.py [--steps N] [--no-old] [--xdmf] [--repo DIR]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np
from dolfinx import fem, mesh

from dda_fenicsx.results import ContactResults, IncrementResult, ResultsWriter

ROOT = Path(__file__).resolve().parents[1]


def small_model():
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 16, 16)
    u = fem.Function(fem.functionspace(msh, ("Lagrange", 1, (2,))), name="displacement")
    stress = fem.Function(fem.functionspace(msh, ("DG", 0, (2, 2))), name="stress")
    return msh, u, stress


def result(step: int, msh, u, stress) -> IncrementResult:
    count = 20
    zeros = np.zeros(count)
    u.x.array[:] = 1e-4 * step
    stress.x.array[:] = float(step)
    coordinates = msh.geometry.x.copy()
    coordinates[:, 0] += 1e-6 * step
    contacts = ContactResults(
        position=np.column_stack([np.linspace(0, 1, count), zeros]),
        normal=np.tile([0.0, 1.0], (count, 1)),
        normal_force=np.full(count, float(step)),
        shear_force=zeros,
        normal_stress=np.full(count, float(step)),
        shear_stress=zeros,
        state=np.ones(count, dtype=np.int32),
        slip=zeros,
        accumulated_slip=zeros,
        opening=zeros,
        tributary=np.ones(count),
        point_body=np.full(count, 2),
        segment_body=np.ones(count, dtype=np.int64),
    )
    return IncrementResult(
        increment=step,
        load_factor=1e-3 * step,
        displacement=u,
        stress=stress,
        contacts=contacts,
        reaction=np.zeros(len(u.x.array)),
        lcp_size=0,
        pivots=0,
        lcp_error=0.0,
        iterations=1,
        out_of_balance=0.0,
        coordinates=coordinates,
    )


def old_writer_class(repository: Path):
    """The ResultsWriter of the last commit, if it is still the XDMF writer (else None)."""
    try:
        source = subprocess.run(
            ["git", "-C", str(repository), "show", "HEAD:dda_fenicsx/results.py"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    if 'XDMFFile(mesh.comm, str(self.mesh_file), "a")' not in source:
        return None  # the last commit already has the new writer
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "old_results.py"
        path.write_text(source)
        spec = importlib.util.spec_from_file_location("old_results", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses look their module up
        spec.loader.exec_module(module)
    return module.ResultsWriter


def per_step_ms(make_writer, steps: int, folder: Path) -> np.ndarray:
    msh, u, stress = small_model()
    writer = make_writer(folder / "out", msh)
    seconds = np.zeros(steps)
    for step in range(1, steps + 1):
        increment = result(step, msh, u, stress)
        start = time.perf_counter()
        writer.write(increment)
        seconds[step - 1] = time.perf_counter() - start
    if hasattr(writer, "close"):
        writer.close()
    return 1e3 * seconds


def window(ms: np.ndarray, step: int, width: int = 50) -> float:
    """Median ms per step over the ``width`` steps ending at ``step``."""
    return float(np.median(ms[max(0, step - width) : step]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--no-old", action="store_true", help="skip the old XDMF writer")
    parser.add_argument("--xdmf", action="store_true", help="also time ResultsWriter(xdmf=True)")
    parser.add_argument("--repo", type=Path, default=ROOT, help="git repository of the old writer")
    args = parser.parse_args()
    writers = {"new": ResultsWriter}
    if args.xdmf:
        writers["new+xdmf"] = lambda path, msh: ResultsWriter(path, msh, xdmf=True)
    old = None if args.no_old else old_writer_class(args.repo)
    if old is not None:
        writers["old"] = old
    elif not args.no_old:
        print("old writer: not available (no git, or HEAD has the new writer)", file=sys.stderr)
    early = min(100, args.steps)
    print(f"{'writer':10s} {'ms/step @' + str(early):>14s} {'ms/step @' + str(args.steps):>14s}")
    for name, make in writers.items():
        with tempfile.TemporaryDirectory() as folder:
            ms = per_step_ms(make, args.steps, Path(folder))
        print(f"{name:10s} {window(ms, early):14.3f} {window(ms, args.steps):14.3f}", flush=True)


if __name__ == "__main__":
    main()
