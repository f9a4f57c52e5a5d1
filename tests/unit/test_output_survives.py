"""Results files survive a SIGKILL: every finished step stays readable, the cost stays flat.

A child process writes the increments of a small model in a loop and prints each finished
step; the parent kills it with SIGKILL at a random moment and reads the BP files (with the
``adios2`` Python package, next to DOLFINx's own ADIOS2) and the contact collection back.
Repeated 20 times with seeded random kill times. The children are processes of their own
(``subprocess``): a ``fork`` of a process that has initialized MPI deadlocks in the child
(MPICH's threads); two start at a time, since a start (importing DOLFINx) takes ~1 s.
"""

import os
import random
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest
from dolfinx import fem, mesh

from dda_fenicsx.results import ContactResults, IncrementResult, ResultsWriter

KILLS = 20
CONCURRENT = 2


def small_model(degree: int = 1):
    """A unit square of 4 x 4 cells, its displacement and cell-wise stress functions."""
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 4, 4)
    displacement = fem.Function(
        fem.functionspace(msh, ("Lagrange", degree, (2,))), name="displacement"
    )
    stress = fem.Function(fem.functionspace(msh, ("DG", degree - 1, (2, 2))), name="stress")
    return msh, displacement, stress


def contacts(count: int, step: int) -> ContactResults:
    """``count`` hand-made pairs whose normal force is the step number."""
    zeros = np.zeros(count)
    return ContactResults(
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


def increment(step: int, msh, displacement, stress) -> IncrementResult:
    """The result of increment ``step``: every dof value is ``step``; the mesh moved by it."""
    displacement.x.array[:] = float(step)
    stress.x.array[:] = float(step)
    coordinates = msh.geometry.x.copy()
    coordinates[:, 0] += 1e-3 * step
    return IncrementResult(
        increment=step,
        load_factor=0.01 * step,
        displacement=displacement,
        stress=stress,
        contacts=contacts(3, step),
        reaction=np.zeros(len(displacement.x.array)),
        lcp_size=0,
        pivots=0,
        lcp_error=0.0,
        iterations=1,
        out_of_balance=0.0,
        coordinates=coordinates,
    )


def write_until_killed(stem: str) -> None:
    """The child: write steps 1, 2, ... forever, printing each finished one's number."""
    msh, displacement, stress = small_model()
    writer = ResultsWriter(stem, msh)
    step = 0
    while True:
        step += 1
        writer.write(increment(step, msh, displacement, stress))
        sys.stdout.write(f"{step}\n")
        sys.stdout.flush()


def start_writer(stem) -> subprocess.Popen:
    """A child process running :func:`write_until_killed` on ``stem``."""
    import dda_fenicsx

    env = dict(os.environ)
    package_root = str(Path(dda_fenicsx.__file__).parents[1])
    env["PYTHONPATH"] = os.pathsep.join([package_root, env.get("PYTHONPATH", "")])
    return subprocess.Popen(
        [sys.executable, __file__, str(stem)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )


def reported_steps(child: subprocess.Popen, *, first: bool) -> int:
    """The last step number the child printed: after its first step, or all of them."""
    if first:
        line = child.stdout.readline()
        if not line:
            raise AssertionError(f"the writer wrote no step: {child.stderr.read().decode()}")
        return int(line)
    numbers = child.stdout.read().split()  # the child is dead: read to the end
    return int(numbers[-1]) if numbers else 0


def kill_while_writing(children: list[subprocess.Popen], delays: list[float]) -> list[int]:
    """Kill each child ``delay`` s after its first step; the last step each one finished."""
    finished = []
    for child, delay in zip(children, delays, strict=True):
        first = reported_steps(child, first=True)
        time.sleep(delay)
        child.send_signal(signal.SIGKILL)
        child.wait()
        finished.append(max(first, reported_steps(child, first=False)))
        child.stdout.close()
        child.stderr.close()
    return finished


def bp_steps(path, name: str = "displacement") -> list[tuple[float, float, float]]:
    """(time value, first value of ``name``, smallest geometry x) of every readable step."""
    adios2 = pytest.importorskip("adios2", reason="reading BP files needs the adios2 package")
    steps = []
    with adios2.FileReader(str(path)) as reader:
        for index in range(reader.num_steps()):
            time_value = float(np.ravel(reader.read("step", step_selection=[index, 1]))[0])
            field = reader.read(name, step_selection=[index, 1])
            geometry = reader.read("geometry", step_selection=[index, 1])
            steps.append((time_value, float(field.ravel()[0]), float(geometry[:, 0].min())))
    return steps


@pytest.mark.slow
def test_bp_and_contact_files_survive_sigkill(tmp_path):
    pyvista = pytest.importorskip("pyvista")
    rng = random.Random(20261215)
    stems = [tmp_path / f"run{run}" / "out" for run in range(KILLS)]
    finished = []
    for batch in range(0, KILLS, CONCURRENT):  # children start (import DOLFINx) in parallel
        chosen = stems[batch : batch + CONCURRENT]
        children = [start_writer(stem) for stem in chosen]
        finished += kill_while_writing(children, [rng.uniform(0.0, 0.1) for _ in chosen])
    for run, stem in enumerate(stems):
        # every finished step but possibly the last is readable, with its own values
        steps = bp_steps(stem.with_suffix(".bp"))
        assert len(steps) >= finished[run] - 1, (run, finished[run], len(steps))
        for number, (time_value, value, left) in enumerate(steps, start=1):
            assert time_value == pytest.approx(0.01 * number, rel=1e-12)
            assert value == number
            assert left == pytest.approx(1e-3 * number, abs=1e-12)  # the moved mesh
        assert len(bp_steps(stem.parent / "out_stress.bp", "stress")) >= finished[run] - 1
        # the contact collection is a complete file listing readable point clouds
        entries = list(ET.parse(stem.parent / "out_contacts.pvd").iter("DataSet"))
        assert len(entries) >= finished[run] - 1
        for number, entry in enumerate(entries, start=1):
            cloud = pyvista.read(stem.parent / entry.get("file"))
            np.testing.assert_array_equal(cloud.point_data["normal_force"], float(number))


def test_steps_stay_readable_when_the_analysis_raises(tmp_path):
    msh, displacement, stress = small_model(degree=2)
    x = msh.geometry.x.copy()
    with pytest.raises(RuntimeError, match="diverged"):
        with ResultsWriter(tmp_path / "out", msh) as writer:
            for step in (1, 2, 3):
                writer.write(increment(step, msh, displacement, stress))
                # the mesh is the analysis' again after every write
                np.testing.assert_array_equal(msh.geometry.x, x)
            raise RuntimeError("diverged")
    steps = bp_steps(tmp_path / "out.bp")
    assert [s[:2] for s in steps] == [(0.01, 1.0), (0.02, 2.0), (0.03, 3.0)]
    with pytest.raises(ValueError, match="closed"):
        writer.write(increment(4, msh, displacement, stress))


if __name__ == "__main__":
    write_until_killed(sys.argv[1])
