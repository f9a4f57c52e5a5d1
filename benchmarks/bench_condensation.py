"""The force-based condensation of rigid brick walls: a baseline version against this one.

For each case of :mod:`bench_blocks` (running-bond walls of rigid bricks on a fixed rigid
base: ``wall100``, ``wall1000``, ``wall10000``) the inputs of the first condensation of a
static increment under gravity (A on all generalized dofs, the contact force elements, the
free dofs and the bodies of the dofs and pairs) are captured once, by a wrapper around
:func:`dda_fenicsx.condensation.condense_force_based` in the increment pipeline of a child
process (the increment is stopped there, before its LCP). With ``--reference`` they are
built instead on the pairs of the reference configuration
(:func:`dda_fenicsx.contact.search_pairs`) with A = T^T (K + c M) T. ``wall10000`` is by
default 10 disjoint copies of ``wall1000``'s inputs (``--tiled``): the mesh of the
10,000-block wall alone takes more than 7 GB to build; list it after ``wall1000``.

Each version then condenses these inputs in its own child process, under
``threadpoolctl.threadpool_limits(1)``: the baseline (``--baseline DIR``, a checkout of
the earlier version, put first on ``PYTHONPATH``) and this tree, the latter also with a
:class:`~dda_fenicsx.condensation.CondensationCache` holding the patterns of the previous
condensation of the same pairs (an equilibrium iteration, a step whose pairs did not
change). The table gives ms per condensation (the minimum and median of ``--repeats``),
the factorization and Schur parts, and the peak memory of one condensation (tracemalloc,
MB) with the nonzeros of W and M. The baseline forms A^{-1} G^T dense (N x 2P): it is
skipped above ``--baseline-max-blocks`` blocks (10,000 blocks: 30,000 x 250,000 doubles).

Usage::

    git worktree add /tmp/baseline HEAD        # the version to compare with
    python benchmarks/bench_condensation.py --baseline /tmp/baseline
        [--cases wall100 wall1000 wall10000] [--repeats 5] [--inputs /tmp/inputs]
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

ELEMENT_FIELDS = ("G", "C_R", "H", "M_c", "K_fc", "compliance", "gap", "friction", "dilation")
MESSAGE = "BENCH "


class _Captured(Exception):
    """Stops the increment once the condensation's inputs are captured."""


def _store(path: Path, A, elements, free, dof_body, pair_bodies) -> None:
    """Pickle the inputs as plain arrays (any version's classes can be rebuilt from them)."""
    fields = {name: getattr(elements, name) for name in ELEMENT_FIELDS}
    with path.open("wb") as file:
        pickle.dump((A.tocsr(), fields, free, dof_body, pair_bodies), file)


def capture(name: str, path: Path, reference: bool) -> None:
    """Capture the inputs of the first condensation of a static increment of ``name``."""
    from mpi4py import MPI  # noqa: F401  (before dolfinx)

    from bench_blocks import CASES, build_model
    from threadpoolctl import threadpool_limits

    import dda_fenicsx as dda
    from dda_fenicsx.analysis import pipeline

    with threadpool_limits(1):
        start = time.perf_counter()
        model = build_model(CASES[name])
        run = dda.StaticAnalysis(model, verbose=False)
        if reference:
            _store(path, *_reference_inputs(model, run))
        else:

            def wrapper(A, elements, free, **options):
                _store(path, A, elements, free, options.get("dof_body"), options.get("pair_bodies"))
                raise _Captured

            pipeline.condense_force_based = wrapper
            try:
                run.run([1.0])
            except _Captured:
                pass
        print(f"{name}: inputs captured in {time.perf_counter() - start:.1f} s", flush=True)


def tile(source: Path, path: Path, copies: int) -> None:
    """Store ``copies`` disjoint copies of the inputs of ``source`` as one system.

    A, G, C_R, H and M_c become block diagonal, the vectors repeat, and the dofs and
    bodies of each copy are shifted: the condensation of ``copies`` walls side by side.
    """
    import numpy as np
    import scipy.sparse

    with source.open("rb") as file:
        A, fields, free, dof_body, pair_bodies = pickle.load(file)
    dofs = A.shape[0]
    bodies = int(max(dof_body.max(), pair_bodies.max())) + 1

    def diagonal(matrix):
        return scipy.sparse.block_diag([matrix] * copies, format="csr")

    shifts = np.arange(copies)
    tiled = {
        name: diagonal(value) if scipy.sparse.issparse(value) else np.tile(value, copies)
        for name, value in fields.items()
    }
    with path.open("wb") as file:
        pickle.dump(
            (
                diagonal(A),
                tiled,
                (free[None, :] + dofs * shifts[:, None]).ravel(),
                (dof_body[None, :] + bodies * shifts[:, None]).ravel(),
                np.concatenate([pair_bodies + bodies * shift for shift in shifts]),
            ),
            file,
        )


def _reference_inputs(model, run):
    """A = T^T (K + c M) T and the contact elements of the reference configuration's pairs."""
    from dataclasses import replace

    import numpy as np
    import ufl
    from dolfinx import fem

    from dda_fenicsx._compat import matrix_to_scipy
    from dda_fenicsx.contact import BoundaryTopology, contact_force_elements, search_pairs
    from dda_fenicsx.elements import mass_form, stiffness_form

    V = model.function_space
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    form = sum(
        stiffness_form(u, v, body.material, model.measure(name))
        + body.material.E * mass_form(u, v, body.material, model.measure(name))
        for name, body in model.bodies.items()
    )
    generalized = run.generalized
    A = generalized.reduce(matrix_to_scipy(fem.assemble_matrix(fem.form(form))).tocsr())
    pairs = search_pairs(model, BoundaryTopology.build(model), run.search_distance)
    nodal = contact_force_elements(pairs, 2 * V.dofmap.index_map.size_local)
    elements = replace(
        nodal, G=generalized.reduce_columns(nodal.G), C_R=generalized.reduce_rows(nodal.C_R)
    )
    pair_bodies = np.column_stack([pairs.point_body, pairs.segment_body])
    return A, elements, run.free, generalized.body_of_dof[run.free], pair_bodies


def time_condensation(path: Path, repeats: int) -> None:
    """Condense the stored inputs with the importable version; print one JSON line."""
    from threadpoolctl import threadpool_limits

    import dda_fenicsx
    from dda_fenicsx.condensation import condense_force_based
    from dda_fenicsx.contact import ContactForceElements

    with path.open("rb") as file:
        A, fields, free, dof_body, pair_bodies = pickle.load(file)
    elements = ContactForceElements(**fields)
    options = {"dof_body": dof_body, "pair_bodies": pair_bodies}
    try:
        from dda_fenicsx.condensation import CondensationCache
    except ImportError:
        CondensationCache = None  # noqa: N806  (the baseline has none)
    with threadpool_limits(1):
        system = condense_force_based(A, elements, free, **options)  # compiles, warms up
        seconds, processor, parts = [], [], []
        for _ in range(repeats):
            start, cpu = time.perf_counter(), time.process_time()
            system = condense_force_based(A, elements, free, **options)
            seconds.append(time.perf_counter() - start)
            processor.append(time.process_time() - cpu)
            parts.append(system.timings)
        cached = []
        if CondensationCache is not None:
            cache = CondensationCache()
            condense_force_based(A, elements, free, cache=cache, **options)
            for _ in range(repeats):
                start = time.perf_counter()
                condense_force_based(A, elements, free, cache=cache, **options)
                cached.append(time.perf_counter() - start)
        del system
        tracemalloc.start()
        system = condense_force_based(A, elements, free, **options)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    best = min(range(repeats), key=seconds.__getitem__)
    result = {
        "package": dda_fenicsx.__file__,
        "solver": system.solver_type,
        "min": 1e3 * min(seconds),
        "median": 1e3 * statistics.median(seconds),
        "cpu": 1e3 * min(processor),
        "factorization": 1e3 * parts[best]["factorization"],
        "schur": 1e3 * parts[best]["schur"],
        "cached": 1e3 * min(cached) if cached else None,
        "peak": peak,
        "dofs": len(free),
        "pairs": int(elements.friction.size),
        "W": int(system.delassus.nnz),
        "M": int(system.M.nnz),
    }
    print(MESSAGE + json.dumps(result), flush=True)


def _child(arguments: list[str], pythonpath: str | None) -> dict[str, Any] | None:
    """Run this script in a child process; return its JSON report (None if it failed)."""
    environment = dict(os.environ)
    if pythonpath is not None:
        environment["PYTHONPATH"] = os.pathsep.join(
            [pythonpath, *filter(None, [environment.get("PYTHONPATH")])]
        )
    done = subprocess.run(
        [sys.executable, __file__, *arguments],
        env=environment,
        capture_output=True,
        text=True,
        check=False,
    )
    for line in done.stdout.splitlines():
        if line.startswith(MESSAGE):
            return json.loads(line.removeprefix(MESSAGE))
        print(line)
    print(done.stderr[-2000:], file=sys.stderr)
    return None


def _cell(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", nargs="+", default=["wall100", "wall1000", "wall10000"])
    parser.add_argument("--baseline", help="a checkout of the version to compare with")
    parser.add_argument("--baseline-max-blocks", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--inputs", help="directory of captured inputs (kept, reused)")
    parser.add_argument(
        "--reference",
        action="store_true",
        help="build the inputs on the reference configuration's pairs (no static set-up)",
    )
    parser.add_argument(
        "--tiled",
        nargs="*",
        default=["wall10000=wall1000x10"],
        help="cases condensed as copies of a smaller case's inputs, e.g. wall10000=wall1000x10 "
        "(the 10,000-block wall's mesh alone takes over 7 GB); none: capture them",
    )
    parser.add_argument("--capture", help=argparse.SUPPRESS)
    parser.add_argument("--time", help=argparse.SUPPRESS)
    parser.add_argument("--path", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.capture:
        capture(args.capture, Path(args.path), args.reference)
        return
    if args.time:
        time_condensation(Path(args.time), args.repeats)
        return

    from bench_blocks import CASES

    tiled = {}
    for entry in args.tiled:
        name, _, source = entry.partition("=")
        base, _, copies = source.partition("x")
        tiled[name] = (base, int(copies))
    args.tiled = tiled
    directory = Path(args.inputs or tempfile.mkdtemp(prefix="bench_condensation_"))
    directory.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.cases:
        path = directory / f"{name}{'_reference' if args.reference else ''}.pkl"
        if name in args.tiled and not path.exists():
            source, copies = args.tiled[name]
            source_path = directory / f"{source}{'_reference' if args.reference else ''}.pkl"
            if source_path.exists():
                tile(source_path, path, copies)
                print(f"{name}: {copies} copies of the inputs of {source}")
        if not path.exists():
            capture_args = ["--capture", name, "--path", str(path)]
            done = subprocess.run(
                [sys.executable, __file__, *capture_args, *(["--reference"] * args.reference)],
                check=False,
            )
            if done.returncode or not path.exists():
                print(f"{name}: the inputs could not be captured", file=sys.stderr)
                continue
        timing = ["--time", str(path), "--repeats", str(args.repeats)]
        new = _child(timing, None)
        old = None
        if args.baseline and CASES[name].blocks <= args.baseline_max_blocks:
            old = _child(timing, str(Path(args.baseline).resolve()))
        rows.append((name, CASES[name].blocks, old, new))
    print()
    print(
        "ms per condensation (wall, min of the repeats; factorization + schur of that run; "
        "cpu: process time, min), peak MB of one condensation (tracemalloc)"
    )
    header = (
        f"{'case':10} {'blocks':>6} {'dofs':>6} {'pairs':>6} {'nnz W':>9} {'nnz M':>9} | "
        f"{'old ms':>8} {'old cpu':>8} {'old MB':>7} | {'new ms':>7} {'(f + s)':>13} "
        f"{'median':>7} {'cpu':>7} {'cached':>7} {'new MB':>7} | {'speed-up':>8}"
    )
    print(header)
    print("-" * len(header))
    for name, blocks, old, new in rows:
        if new is None:
            print(f"{name:10} {blocks:6d}  (the new version failed)")
            continue
        split = f"{new['factorization']:.1f} + {new['schur']:.1f}"
        speedup = f"{old['min'] / new['min']:.0f}x" if old else "-"
        print(
            f"{name:10} {blocks:6d} {new['dofs']:6d} {new['pairs']:6d} {new['W']:9d} "
            f"{new['M']:9d} | {_cell(old and old['min']):>8} {_cell(old and old['cpu']):>8} "
            f"{_cell(old and old['peak']):>7} | {new['min']:7.1f} {split:>13} "
            f"{new['median']:7.1f} {new['cpu']:7.1f} {_cell(new['cached']):>7} "
            f"{new['peak']:7.1f} | {speedup:>8}"
        )
    print(
        f"\nsolver: {rows[-1][3]['solver'] if rows and rows[-1][3] else '-'}; inputs: {directory}"
    )


if __name__ == "__main__":
    main()
