"""Baseline cost of block systems: static start and dynamic steps against the number of blocks.

Cases (0.4 m x 0.2 m bricks, one or two triangles each, on a rigid base fixed at its
bottom, joint friction 30 deg, density 2000 kg/m^3, gravity 9.81 m/s^2):

- ``stack10``: a stack of 10 rigid blocks (:func:`dda_fenicsx.geometry.stack`);
- ``wall10``, ``wall100``, ``wall1000``, ``wall10000``: running-bond brick walls of
  rigid blocks (:func:`dda_fenicsx.geometry.brick_wall`, 4 x 2, 8 x 12, 16 x 62 and
  160 x 62 rows x bricks per row: exactly 10, 100, 1,000 and 10,000 blocks);
- ``ddawall1000``: the 1,000-block wall of DDA blocks (``kind="dda"``).

For each case it measures:

1. the first static increment under gravity (:class:`dda_fenicsx.StaticAnalysis`, load
   factor 1), its pairs and LCP unknowns, and the base reaction error against the
   total weight;
2. from that static state, dynamic steps of dt = 1e-3 s with Shi's scheme
   (``newmark="shi"``) and with ``newmark="contact-stabilized"``: the median wall time
   per step over ``--steps`` steps (``--steps-large`` for cases of 1,000 blocks or more),
   and the median of each phase of ``result.timings`` (assembly, which contains the
   contact search; condensation = factorization + schur; lcp; update);
3. the contact search alone, timed by a thin wrapper around
   :func:`dda_fenicsx.contact.search_pairs` monkeypatched into the increment pipeline
   of this benchmark's process only (the package is not changed);
4. the peak resident memory of the case (``ru_maxrss``; ``VmHWM`` of a stopped case).

Each case runs in its own child process, so its peak memory is its own and a case can
be stopped: every phase (meshing and analysis setup, the static increment, each
scheme's setup, each dynamic step) has at most ``--budget`` seconds. A case whose
static increment or first dynamic step takes longer prints "over budget (first step
X s)" and skips the rest; a phase still running at the budget is stopped (its child
killed) and reported as "over budget (... stopped)", with the medians of the steps
that did finish (the steps column counts them). The growth exponent k of the dynamic
step time, time ~ blocks^k, is taken between the smallest and the largest rigid wall
that ran.

``--threads one`` (default) runs under ``threadpoolctl.threadpool_limits(1)`` (one
BLAS thread); ``--threads default`` leaves the BLAS thread pools as they are.

Usage::

    python benchmarks/bench_blocks.py [--cases stack10 wall10 wall100 wall1000]
        [--budget 300] [--steps 20] [--steps-large 5] [--threads one|default]
        [--search-distance 0.05]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import queue
import resource
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

G = 9.81
DENSITY = 2000.0
DT = 1e-3
PHASES = ("assembly", "condensation", "lcp", "update")
SCHEMES = ("shi", "contact-stabilized")
MESSAGE = "BENCH "  # prefix of the child's report lines on its stdout


@dataclass(frozen=True)
class Case:
    """One block system: a stack of ``bricks_per_row`` blocks if ``rows == 0``."""

    rows: int
    bricks_per_row: int
    kind: str = "rigid"

    @property
    def blocks(self) -> int:
        """Number of blocks (odd rows hold a half brick at each end)."""
        if self.rows == 0:
            return self.bricks_per_row
        return self.rows * self.bricks_per_row + self.rows // 2


CASES = {
    "stack10": Case(0, 10),
    "wall10": Case(4, 2),
    "wall100": Case(8, 12),
    "wall1000": Case(16, 62),
    "wall10000": Case(160, 62),
    "ddawall1000": Case(16, 62, kind="dda"),
}


# -- child process: one case ---------------------------------------------------------
def report(phase: str, **values: Any) -> None:
    """Send one progress message to the parent (with the peak memory so far, MB)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(MESSAGE + json.dumps({"phase": phase, "peak": peak, **values}), flush=True)


def timed_search(counter: list[float]) -> None:
    """Install a wrapper around the pipeline's contact search that adds its time to counter."""
    from dda_fenicsx.analysis import pipeline

    search = pipeline.search_pairs

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return search(*args, **kwargs)
        finally:
            counter[0] += time.perf_counter() - start

    pipeline.search_pairs = wrapper


def build_model(case: Case):
    """Mesh the case and define its bodies, joint and gravity."""
    import dda_fenicsx as dda

    if case.rows == 0:
        layout = dda.geometry.stack(case.bricks_per_row, width=0.4, height=0.2, mesh_size=0.4)
    else:
        layout = dda.geometry.brick_wall(
            case.rows, case.bricks_per_row, brick_width=0.4, brick_height=0.2, mesh_size=0.4
        )
    model = layout.to_model()
    rock = dda.Elastic(E=1e10, nu=0.2, density=DENSITY)
    for name in model.bodies:
        if name == "base":
            model.body(name, rock, kind="rigid", fixed="base_bottom")
        else:
            model.body(name, rock, kind=case.kind)
    model.default_joint = dda.Joint(friction_angle=30.0)
    model.gravity((0.0, -G))
    return model


def step_record(results: list, seconds: float, search: float) -> dict[str, float]:
    """Phase times (s) of one step, summed over its substeps if it was halved."""
    total = {
        key: sum(r.timings.get(key, 0.0) for r in results)
        for key in ("assembly", "factorization", "schur", "lcp", "update")
    }
    return {
        "time": seconds,
        "search": search,
        "assembly": total["assembly"],
        "condensation": total["factorization"] + total["schur"],
        "lcp": total["lcp"],
        "update": total["update"],
        "substeps": len(results),
    }


def run_case(name: str, args: argparse.Namespace) -> None:
    """Run one case in this (child) process, reporting each phase to the parent."""
    from mpi4py import MPI  # noqa: F401  (before dolfinx)

    from dolfinx import fem
    from threadpoolctl import threadpool_info, threadpool_limits

    import dda_fenicsx as dda

    case = CASES[name]
    limits = threadpool_limits(1) if args.threads == "one" else contextlib.nullcontext()
    searched = [0.0]
    timed_search(searched)
    with limits:
        start = time.perf_counter()
        model = build_model(case)
        static = dda.StaticAnalysis(model, verbose=False, search_distance=args.search_distance)
        report("setup", seconds=time.perf_counter() - start)

        start = time.perf_counter()
        result = static.run([1.0])[-1]
        elapsed = time.perf_counter() - start
        weight = DENSITY * G * fem.assemble_scalar(fem.form(1.0 * model.measure()))
        report(
            "static",
            seconds=elapsed,
            blocks=len(model.bodies) - 1,
            pairs=len(result.contacts),
            unknowns=result.lcp_size,
            error=abs(result.reaction[1::2].sum() - weight) / weight,
        )
        if elapsed > args.budget:
            return
        steps = args.steps_large if case.blocks >= 1000 else args.steps
        for scheme in SCHEMES:
            start = time.perf_counter()
            run = dda.DynamicAnalysis(
                model,
                DT,
                newmark=scheme,
                initial=static.state,
                verbose=False,
                search_distance=args.search_distance,
            )
            report(f"{scheme}-setup", seconds=time.perf_counter() - start)
            for k in range(steps):
                searched[0] = 0.0
                start = time.perf_counter()
                results = list(run.steps(1))
                record = step_record(results, time.perf_counter() - start, searched[0])
                report(f"{scheme}-step", record=record)
                if k == 0:
                    report(f"{scheme}-first", seconds=record["time"])
                    if record["time"] > args.budget:
                        return
            report(scheme, steps=steps)
        blas = sorted({(d["internal_api"], d["num_threads"]) for d in threadpool_info()})
        report("done", blas=[f"{api} {n}" for api, n in blas])


# -- parent process: run the cases, print the table ---------------------------------
def high_water_mark(pid: int) -> float | None:
    """Peak resident memory (MB) of a running process, from /proc (Linux), or None."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def run_child(name: str, args: argparse.Namespace) -> dict[str, Any]:
    """Run one case in a child process, stopping it if a phase exceeds the budget."""
    command = [sys.executable, __file__, "--worker", name, "--threads", args.threads]
    command += ["--budget", str(args.budget), "--steps", str(args.steps)]
    command += ["--steps-large", str(args.steps_large)]
    command += ["--search-distance", str(args.search_distance)]
    child = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1
    )
    lines: queue.Queue[str | None] = queue.Queue()
    errors: list[str] = []

    def pump(stream, sink: Callable[[str], None], end: bool) -> None:
        for line in stream:
            sink(line)
        if end:
            lines.put(None)

    threading.Thread(target=pump, args=(child.stdout, lines.put, True), daemon=True).start()
    threading.Thread(target=pump, args=(child.stderr, errors.append, False), daemon=True).start()
    messages: dict[str, Any] = {"name": name}
    started = time.perf_counter()
    while True:
        try:
            line = lines.get(timeout=max(0.0, started + args.budget - time.perf_counter()))
        except queue.Empty:
            messages["peak"] = high_water_mark(child.pid) or messages.get("peak")
            child.kill()
            child.wait()
            messages["stopped"] = time.perf_counter() - started
            break
        if line is None:
            break
        if line.startswith(MESSAGE):
            message = json.loads(line[len(MESSAGE) :])
            if message["phase"].endswith("-step"):
                scheme = message["phase"].removesuffix("-step")
                messages.setdefault("records", {}).setdefault(scheme, []).append(message["record"])
            messages[message["phase"]] = message
            messages["peak"] = message["peak"]
            started = time.perf_counter()
    child.wait()
    if child.returncode not in (0, None) and "stopped" not in messages:
        last = [line.strip() for line in errors if line.strip()]
        messages["error"] = last[-1] if last else f"exit code {child.returncode}"
    return messages


def median(values: list[float]) -> float:
    """The median of a non-empty list."""
    ordered = sorted(values)
    n = len(ordered)
    return 0.5 * (ordered[(n - 1) // 2] + ordered[n // 2])


def summarize(messages: dict[str, Any], budget: float) -> dict[str, Any]:
    """The table row of one case: its numbers, and a text for each column that is missing.

    The phases are walked in order; the first one that went over the budget, was stopped
    or raised gives its column the reason, and the columns after it read "skipped".
    """
    row: dict[str, Any] = {"name": messages["name"], "blocks": CASES[messages["name"]].blocks}
    row["peak"] = messages.get("peak")
    row["blas"] = messages.get("done", {}).get("blas")
    columns = {"setup": "static", "static": "static"}
    for scheme in SCHEMES:
        columns |= {f"{scheme}-setup": scheme, f"{scheme}-first": scheme, scheme: scheme}
    first_steps = ("static", *(f"{scheme}-first" for scheme in SCHEMES))
    missing: dict[str, str] = {}
    reason = None
    for phase, column in columns.items():
        message = messages.get(phase)
        if reason is not None:
            missing.setdefault(column, "skipped")
        elif message is None:
            done = len(messages.get("records", {}).get(column, []))
            if "stopped" in messages and phase in SCHEMES:
                reason = f"over budget (step {done + 1} > {budget:g} s, stopped)"
            elif "stopped" in messages:
                reason = f"over budget (> {budget:g} s in {phase}, stopped)"
            else:
                reason = "error (below)" if "error" in messages else "skipped"
            missing[column] = reason
        elif phase in first_steps and message["seconds"] > budget:
            reason = f"over budget (first step {message['seconds']:.1f} s)"
            missing[column] = reason
    row["missing"] = missing
    static = messages.get("static")
    if static:
        row.update({key: static[key] for key in ("blocks", "pairs", "unknowns", "error")})
        row["static"] = static["seconds"]
    for scheme in SCHEMES:
        records = messages.get("records", {}).get(scheme)
        if records:
            row[scheme] = {
                key: median([r[key] for r in records]) for key in ("time", "search", *PHASES)
            }
            row.setdefault("steps", []).append(str(len(records)))
            row["halved"] = row.get("halved", 0) + sum(r["substeps"] > 1 for r in records)
    return row


def print_table(rows: list[dict[str, Any]]) -> None:
    """Print the markdown table of the cases."""
    print(
        "| case | blocks | pairs | LCP unknowns | static s | steps (Shi / CS) | Shi ms/step "
        "| contact-stabilized ms/step | search ms | assembly ms | condensation ms | LCP ms "
        "| update ms | peak MB | reaction error |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        missing = row["missing"]
        cells = [row["name"], str(row["blocks"])]
        cells += [str(row.get(key, "-")) for key in ("pairs", "unknowns")]
        cells.append(missing.get("static") or f"{row['static']:.2f}")
        cells.append(" / ".join(row.get("steps", ["-"])))
        for scheme in SCHEMES:
            text = f"{1e3 * row[scheme]['time']:.1f}" if scheme in row else ""
            if scheme in missing:
                text = f"{text}, then {missing[scheme]}" if text else missing[scheme]
            cells.append(text)
        ran = [scheme for scheme in SCHEMES if scheme in row]
        for key in ("search", *PHASES):
            values = [row[scheme][key] if scheme in row else None for scheme in SCHEMES]
            text = " / ".join("-" if v is None else f"{1e3 * v:.1f}" for v in values)
            cells.append(text if ran else "-")
        cells.append(f"{row['peak']:.0f}" if row.get("peak") is not None else "-")
        cells.append(f"{row['error']:.1e}" if "error" in row else "-")
        print("| " + " | ".join(cells) + " |", flush=True)


def growth(rows: list[dict[str, Any]]) -> None:
    """Print the growth exponent of the dynamic step time between the extreme rigid walls."""
    walls = [r for r in rows if r["name"].startswith("wall") and "shi" in r]
    for scheme in SCHEMES:
        ran = sorted((r for r in walls if scheme in r), key=lambda r: r["blocks"])
        if len(ran) < 2 or ran[0]["blocks"] == ran[-1]["blocks"]:
            print(f"growth exponent ({scheme}): needs two rigid walls that ran")
            continue
        small, large = ran[0], ran[-1]
        k = math.log(large[scheme]["time"] / small[scheme]["time"]) / math.log(
            large["blocks"] / small["blocks"]
        )
        print(
            f"growth exponent of the {scheme} step time, time ~ blocks^k: k = {k:.2f} "
            f"({small['name']} to {large['name']})"
        )


def main() -> None:
    """Run the chosen cases (or, with --worker, one case in this process)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--budget", type=float, default=300.0, help="seconds per phase")
    parser.add_argument("--steps", type=int, default=20, help="dynamic steps per scheme")
    parser.add_argument(
        "--steps-large", type=int, default=5, help="steps for cases of >= 1,000 blocks"
    )
    parser.add_argument("--threads", choices=["one", "default"], default="one")
    parser.add_argument("--search-distance", type=float, default=0.05)
    parser.add_argument("--worker", choices=list(CASES), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        try:
            run_case(args.worker, args)
        except Exception as error:
            traceback.print_exc()
            print(f"{type(error).__name__}: {error}", file=sys.stderr, flush=True)
            raise SystemExit(1) from None
        return
    rows = []
    failures = []
    start = time.perf_counter()
    for name in args.cases:
        messages = run_child(name, args)
        print(f"{name}: done after {time.perf_counter() - start:.0f} s", file=sys.stderr)
        rows.append(summarize(messages, args.budget))
        if "error" in messages:
            failures.append(f"{name}: {messages['error']}")
    print_table(rows)
    growth(rows)
    blas = next((r["blas"] for r in rows if r["blas"]), None)
    threads = "one BLAS thread (threadpool_limits(1))" if args.threads == "one" else "default"
    print(
        f"threads: {threads}; BLAS pools seen: {', '.join(blas or ['-'])}. Steps: dt = {DT} s "
        f"from the static state, median over the steps column; phase cells are "
        f"'shi / contact-stabilized' medians (assembly contains the search; condensation = "
        f"factorization + schur). Budget {args.budget:g} s per phase; total "
        f"{time.perf_counter() - start:.0f} s."
    )
    halved = [f"{r['name']} {r['halved']}" for r in rows if r.get("halved")]
    if halved:
        print(f"steps that were halved: {', '.join(halved)}")
    for failure in failures:
        print(f"error in {failure}")


if __name__ == "__main__":
    main()
