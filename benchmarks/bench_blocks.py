"""Cost of block systems: static start and dynamic steps against the number of blocks.

Cases (0.4 m x 0.2 m bricks, one or two triangles each, on a rigid base fixed at its
bottom, joint friction 30 deg, density 2000 kg/m^3, gravity 9.81 m/s^2):

- ``stack10``: a stack of 10 rigid blocks (:func:`dda_fenicsx.geometry.stack`);
- ``wall10``, ``wall100``, ``wall400``, ``wall1000``, ``wall10000``: running-bond brick
  walls of rigid blocks (:func:`dda_fenicsx.geometry.brick_wall`, 4 x 2, 8 x 12, 32 x 12,
  16 x 62 and 160 x 62 rows x bricks per row: exactly 10, 100, 400, 1,000 and 10,000
  blocks, odd rows holding a half brick at each end);
- ``ddawall100``, ``ddawall400``, ``ddawall1000``: walls of 100, 408 and 1,000 DDA blocks
  (``kind="dda"``; 8 x 12, 16 x 25 and 16 x 62).

For each case it measures:

1. the first static increment under gravity (:class:`dda_fenicsx.StaticAnalysis`, load
   factor 1), its pairs and LCP unknowns, and the base reaction error against the
   total weight;
2. from that static state, dynamic steps of dt = 1e-3 s with Shi's scheme
   (``newmark="shi"``) and with ``newmark="contact-stabilized"``: the median wall time
   per step over ``--steps`` steps (``--steps-large`` for cases of 1,000 blocks or more),
   and the median of each phase: search (``result.timings["search"]``), operators
   (``"assembly"``: the UFL operators and contact force elements), condensation
   (``"factorization"`` + ``"schur"``), LCP (``"lcp"``), update (``"update"``) and
   output (``"output"``, writing results; "-" when the package has no such key);
3. with a package whose timings have no ``"search"`` key (its ``"assembly"`` then contains
   the search), the search is timed by a thin wrapper around ``search_pairs``
   monkeypatched into :mod:`dda_fenicsx.analysis.pipeline` of the child process only and
   taken out of the operators; when that module has no ``search_pairs`` either, the
   search column reads "-" and the operators contain the search (a note says so);
4. the peak resident memory of the case (``ru_maxrss``; ``VmHWM`` of a stopped case).

Each case runs in its own child process (``benchmarks/_bench_common.py``), so its peak
memory is its own and a case can be stopped: every phase (meshing and analysis setup,
the static increment, each scheme's setup, each dynamic step) has at most ``--budget``
seconds. A case whose
static increment or first dynamic step takes longer prints "over budget (first step
X s)" and skips the rest; a phase still running at the budget is stopped (its child
killed) and reported as "over budget (... stopped)", with the medians of the steps
that did finish (the steps column counts them). The growth exponent k of the dynamic
step time, time ~ blocks^k, is taken between the smallest and the largest rigid wall
that ran.

Options:

- ``--threads one`` (default) runs under ``threadpoolctl.threadpool_limits(1)`` (one
  BLAS thread); ``--threads default`` leaves the BLAS thread pools as they are;
  ``--threads both`` runs every case twice, once each way (the ``threads`` column).
- ``--repo PATH [PATH ...]`` (repeatable) also runs every case with ``PYTHONPATH=PATH``
  in the child, i.e. against the package of another checkout (a worktree of an older
  commit), side by side with the current tree in the same run. The ``code`` column
  names the code: ``current``, or the short commit of PATH (the path if it is not a git
  checkout); the line above the table gives the ``dda_fenicsx.__file__`` each child
  imported, and a warning if a child did not import it from PATH.
- ``--json PATH`` also writes the table rows, the targets and the codes as JSON.

Columns: case, code, threads, blocks, pairs, LCP unknowns, static s (first increment,
with its Lemke pivots), steps (Shi / CS: steps timed), Shi and contact-stabilized
ms/step, then the phases in ms as "Shi / contact-stabilized" medians (search,
operators, condensation, LCP, update, output), peak MB and the base reaction error. A
final "targets" table gives, per code and threads, each acceptance criterion with its
measured value and PASS/FAIL ("not run" when its case was not chosen), followed by the
reference of Shi's DDA in C (ntdda) on the same machine.

Usage::

    python benchmarks/bench_blocks.py [--cases stack10 wall10 wall100 wall400 wall1000]
        [--budget 300] [--steps 20] [--steps-large 5] [--threads one|default|both]
        [--repo PATH ...] [--json PATH] [--search-distance 0.05]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from _bench_common import commit_label, median, report, run_child

G = 9.81
DENSITY = 2000.0
DT = 1e-3
PHASES = ("search", "operators", "condensation", "lcp", "update", "output")
SCHEMES = ("shi", "contact-stabilized")
NTDDA_MS = {"stack10": 0.017, "wall100": 1.3}  # Shi's DDA in C (ntdda), same machine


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
    "wall400": Case(32, 12),
    "wall1000": Case(16, 62),
    "wall10000": Case(160, 62),
    "ddawall100": Case(8, 12, kind="dda"),
    "ddawall400": Case(16, 25, kind="dda"),
    "ddawall1000": Case(16, 62, kind="dda"),
}


# -- child process: one case ---------------------------------------------------------
def timed_search(counter: list[float]) -> bool:
    """Wrap the pipeline's contact search to add its time to counter; False if there is none."""
    try:
        from dda_fenicsx.analysis import pipeline

        search = pipeline.search_pairs
    except (ImportError, AttributeError):
        return False

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return search(*args, **kwargs)
        finally:
            counter[0] += time.perf_counter() - start

    pipeline.search_pairs = wrapper
    return True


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


def step_record(results: list, seconds: float, wrapped: float | None) -> dict[str, Any]:
    """Phase times (s) of one step, summed over its substeps if it was halved.

    Args:
        results: The increment results of the step (more than one if it was halved).
        seconds: Wall time of the step.
        wrapped: Time in the monkeypatched search, or None if it could not be installed.
    """

    def total(key: str) -> float:
        return sum(r.timings.get(key, 0.0) for r in results)

    def present(key: str) -> bool:
        return any(key in r.timings for r in results)

    if present("search"):  # the package times the search apart from the assembly
        search, operators, source = total("search"), total("assembly"), "timings"
    elif wrapped is not None:
        search, operators, source = wrapped, total("assembly") - wrapped, "wrapper"
    else:
        search, operators, source = None, total("assembly"), "in operators"
    return {
        "time": seconds,
        "search": search,
        "operators": operators,
        "condensation": total("factorization") + total("schur"),
        "lcp": total("lcp"),
        "update": total("update"),
        "output": total("output") if present("output") else None,
        "substeps": len(results),
        "source": source,
    }


def run_case(name: str, args: argparse.Namespace) -> None:
    """Run one case in this (child) process, reporting each phase to the parent."""
    from mpi4py import MPI  # noqa: F401  (before dolfinx)

    from dolfinx import fem
    from threadpoolctl import threadpool_info, threadpool_limits

    import dda_fenicsx as dda

    report("import", package=dda.__file__)
    case = CASES[name]
    limits = threadpool_limits(1) if args.threads == "one" else contextlib.nullcontext()
    searched = [0.0]
    wrapped = timed_search(searched)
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
            pivots=result.pivots,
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
                elapsed = time.perf_counter() - start
                record = step_record(results, elapsed, searched[0] if wrapped else None)
                report(f"{scheme}-step", record=record)
                if k == 0:
                    report(f"{scheme}-first", seconds=record["time"])
                    if record["time"] > args.budget:
                        return
            report(scheme, steps=steps)
        blas = sorted({(d["internal_api"], d["num_threads"]) for d in threadpool_info()})
        report("done", blas=[f"{api} {n}" for api, n in blas])


# -- parent process: run the cases, print the table ---------------------------------
@dataclass(frozen=True)
class Code:
    """The package a child imports: the current tree (path None) or a checkout at path."""

    label: str
    path: str | None = None


def repository_code(path: str) -> Code:
    """The code of a checkout, labelled by its short commit (its path if not a git tree)."""
    return Code(commit_label(path), path)


def child_command(name: str, threads: str, code: Code, args: argparse.Namespace):
    """The command line and environment of the child running one case."""
    command = [sys.executable, os.path.abspath(__file__), "--worker", name, "--threads", threads]
    command += ["--budget", str(args.budget), "--steps", str(args.steps)]
    command += ["--steps-large", str(args.steps_large)]
    command += ["--search-distance", str(args.search_distance)]
    env = dict(os.environ)
    if code.path is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [code.path, env.get("PYTHONPATH")]))
    return command, env


def summarize(messages: dict[str, Any], budget: float) -> dict[str, Any]:
    """The table row of one case: its numbers, and a text for each column that is missing.

    The phases are walked in order; the first one that went over the budget, was stopped
    or raised gives its column the reason, and the columns after it read "skipped".
    """
    row: dict[str, Any] = {"name": messages["name"], "blocks": CASES[messages["name"]].blocks}
    row["peak"] = messages.get("peak")
    row["blas"] = messages.get("done", {}).get("blas")
    row["package"] = messages.get("import", {}).get("package")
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
        row["static_pivots"] = static.get("pivots")
        row["static"] = static["seconds"]
    sources = set()
    for scheme in SCHEMES:
        records = messages.get("records", {}).get(scheme)
        if records:
            row[scheme] = {
                key: median([r[key] for r in records if r[key] is not None])
                for key in ("time", *PHASES)
            }
            row.setdefault("steps", []).append(str(len(records)))
            row["halved"] = row.get("halved", 0) + sum(r["substeps"] > 1 for r in records)
            sources |= {r["source"] for r in records}
    row["search_source"] = sorted(sources)
    return row


def print_table(rows: list[dict[str, Any]]) -> None:
    """Print the markdown table of the cases."""
    print(
        "| case | code | threads | blocks | pairs | LCP unknowns | static s | steps (Shi / CS) "
        "| Shi ms/step | contact-stabilized ms/step | search ms | operators ms "
        "| condensation ms | LCP ms | update ms | output ms | peak MB | reaction error |"
    )
    print("|" + "---|" * 18)
    for row in rows:
        missing = row["missing"]
        cells = [row["name"], row["code"], row["threads"], str(row["blocks"])]
        cells += [str(row.get(key, "-")) for key in ("pairs", "unknowns")]
        pivots = row.get("static_pivots")
        static_text = f"{row['static']:.2f}" if "static" in row else ""
        if static_text and pivots is not None:
            static_text += f" ({pivots} pivots)"
        cells.append(missing.get("static") or static_text)
        cells.append(" / ".join(row.get("steps", ["-"])))
        for scheme in SCHEMES:
            text = f"{1e3 * row[scheme]['time']:.1f}" if scheme in row else ""
            if scheme in missing:
                text = f"{text}, then {missing[scheme]}" if text else missing[scheme]
            cells.append(text)
        ran = [scheme for scheme in SCHEMES if scheme in row]
        for key in PHASES:
            values = [row[scheme][key] if scheme in row else None for scheme in SCHEMES]
            text = " / ".join("-" if v is None else f"{1e3 * v:.2f}" for v in values)
            cells.append(text if ran else "-")
        cells.append(f"{row['peak']:.0f}" if row.get("peak") is not None else "-")
        cells.append(f"{row['error']:.1e}" if "error" in row else "-")
        print("| " + " | ".join(cells) + " |", flush=True)


def exponent(small: dict[str, Any], large: dict[str, Any], scheme: str) -> float:
    """The growth exponent k of the step time between two cases, time ~ blocks^k."""
    ratio = large[scheme]["time"] / small[scheme]["time"]
    return math.log(ratio) / math.log(large["blocks"] / small["blocks"])


def growth(variant: str, rows: list[dict[str, Any]]) -> None:
    """Print the growth exponent of the dynamic step time between the extreme rigid walls."""
    walls = [r for r in rows if r["name"].startswith("wall")]
    for scheme in SCHEMES:
        ran = sorted((r for r in walls if scheme in r), key=lambda r: r["blocks"])
        if len(ran) < 2 or ran[0]["blocks"] == ran[-1]["blocks"]:
            print(f"growth exponent ({variant}, {scheme}): needs two rigid walls that ran")
            continue
        small, large = ran[0], ran[-1]
        print(
            f"growth exponent ({variant}) of the {scheme} step time, time ~ blocks^k: "
            f"k = {exponent(small, large, scheme):.2f} ({small['name']} to {large['name']})"
        )


def shi_ms(by_name: dict[str, dict[str, Any]], name: str) -> float | None:
    """The median Shi step time (ms) of a case, or None if it has none."""
    row = by_name.get(name, {})
    return 1e3 * row["shi"]["time"] if "shi" in row else None


def worst_error(by_name: dict[str, dict[str, Any]]) -> tuple[float, str] | None:
    """The largest base reaction error over the cases and its case; None if one has none."""
    if any("error" not in row for row in by_name.values()):
        return None
    return max((row["error"], name) for name, row in by_name.items())


def growth_target(by_name: dict[str, dict[str, Any]]) -> float | None:
    """The Shi growth exponent from wall100 to wall10000, or None."""
    small, large = by_name.get("wall100", {}), by_name.get("wall10000", {})
    return exponent(small, large, "shi") if "shi" in small and "shi" in large else None


# criterion, cases it needs, "<=" or ">=", target, measure, format of the value
TARGETS: tuple[tuple[str, tuple[str, ...], str, float, Callable, str], ...] = (
    ("stack10 Shi steps/s", ("stack10",), ">=", 1000.0,
     lambda b: 1e3 / v if (v := shi_ms(b, "stack10")) else None, "{:.0f}"),
    ("wall100 Shi ms/step", ("wall100",), "<=", 5.0, lambda b: shi_ms(b, "wall100"), "{:.2f}"),
    ("wall400 Shi ms/step", ("wall400",), "<=", 20.0, lambda b: shi_ms(b, "wall400"), "{:.2f}"),
    ("wall10000 Shi ms/step", ("wall10000",), "<=", 1000.0,
     lambda b: shi_ms(b, "wall10000"), "{:.0f}"),
    ("wall10000 static first increment s", ("wall10000",), "<=", 30.0,
     lambda b: b["wall10000"].get("static"), "{:.1f}"),
    ("wall10000 peak memory MB", ("wall10000",), "<=", 4096.0,
     lambda b: b["wall10000"].get("peak"), "{:.0f}"),
    ("growth exponent of Shi step, wall100 to wall10000", ("wall100", "wall10000"), "<=", 1.2,
     growth_target, "{:.2f}"),
    ("base reaction error, every case", (), "<=", 1e-8, worst_error, "{:.1e}"),
)  # fmt: skip


def target_cell(by_name: dict[str, dict[str, Any]], target: tuple) -> tuple[str, Any]:
    """The measured value of one criterion with PASS/FAIL (or "not run"), and the value."""
    _, needs, sense, bound, measure, form = target
    if not all(name in by_name for name in needs) or not by_name:
        return "not run", None
    needs = needs or tuple(by_name)  # the criteria on every case
    value = measure(by_name)
    where = ""
    if isinstance(value, tuple):  # (value, case)
        value, where = value[0], f" ({value[1]})"
    if value is None:
        reasons = [  # the first reason of each case, not the "skipped" that follow it
            next((r for r in by_name[name]["missing"].values() if r != "skipped"), "skipped")
            for name in needs
            if by_name[name]["missing"]
        ]
        return f"FAIL ({'; '.join(dict.fromkeys(reasons)) or 'no value'})", None
    passed = value >= bound if sense == ">=" else value <= bound
    return f"{form.format(value)}{where} {'PASS' if passed else 'FAIL'}", value


def print_targets(variants: dict[str, dict[str, dict[str, Any]]]) -> list[dict[str, Any]]:
    """Print the acceptance targets per code and threads, and ntdda's reference numbers."""
    print("\ntargets")
    print("| criterion | target | " + " | ".join(variants) + " |")
    print("|" + "---|" * (2 + len(variants)))
    table = []
    for target in TARGETS:
        criterion, _, sense, bound = target[:4]
        cells = {variant: target_cell(by_name, target) for variant, by_name in variants.items()}
        values = " | ".join(cell for cell, _ in cells.values())
        print(f"| {criterion} | {sense} {bound:g} | {values} |")
        table.append(
            {"criterion": criterion, "target": f"{sense} {bound:g}"}
            | {variant: {"cell": c, "value": v} for variant, (c, v) in cells.items()}
        )
    ratios = []
    for variant, by_name in variants.items():
        measured = {name: shi_ms(by_name, name) for name in NTDDA_MS}
        text = ", ".join(f"{n} x{v / NTDDA_MS[n]:.1f}" for n, v in measured.items() if v)
        ratios.append(f"{variant}: {text}" if text else f"{variant}: -")
    print(
        "ntdda (Shi's DDA in C, same machine): "
        + ", ".join(f"{name} {ms:g} ms/step" for name, ms in NTDDA_MS.items())
        + f"; Shi ms/step here / ntdda: {'; '.join(ratios)}"
    )
    return table


def main() -> None:
    """Run the chosen cases (or, with --worker, one case in this process)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--budget", type=float, default=300.0, help="seconds per phase")
    parser.add_argument("--steps", type=int, default=20, help="dynamic steps per scheme")
    parser.add_argument(
        "--steps-large", type=int, default=5, help="steps for cases of >= 1,000 blocks"
    )
    parser.add_argument("--threads", choices=["one", "default", "both"], default="one")
    parser.add_argument(
        "--repo",
        nargs="+",
        action="extend",
        default=[],
        metavar="PATH",
        help="also run the cases with PYTHONPATH=PATH (a checkout of another commit)",
    )
    parser.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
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
    codes = [Code("current")]
    for path in map(os.path.abspath, args.repo):
        if not os.path.isfile(os.path.join(path, "dda_fenicsx", "__init__.py")):
            parser.error(f"--repo {path}: no dda_fenicsx/__init__.py there; give a checkout")
        code = repository_code(path)
        codes.append(code if all(c.label != code.label for c in codes) else Code(path, path))
    thread_modes = ["one", "default"] if args.threads == "both" else [args.threads]
    rows = []
    failures = []
    start = time.perf_counter()
    for name in args.cases:
        for code in codes:
            for threads in thread_modes:
                command, env = child_command(name, threads, code, args)
                messages = run_child(name, command, env, args.budget)
                where = f"{name} [{code.label}, threads {threads}]"
                print(f"{where}: done after {time.perf_counter() - start:.0f} s", file=sys.stderr)
                rows.append(summarize(messages, args.budget) | {"code": code.label})
                rows[-1]["threads"] = threads
                if "error" in messages:
                    failures.append(f"{where}: {messages['error']}")
    packages: dict[str, dict[str, Any]] = {}
    for code in codes:
        seen = sorted({r["package"] for r in rows if r["code"] == code.label and r["package"]})
        packages[code.label] = {"path": code.path, "package": seen}
        origin = "this tree" if code.path is None else f"PYTHONPATH={code.path}"
        print(f"code {code.label} ({origin}): dda_fenicsx from {', '.join(seen) or '-'}")
        if code.path is not None and any(not p.startswith(code.path + os.sep) for p in seen):
            print(f"WARNING: code {code.label} did not import dda_fenicsx from {code.path}")
    print()
    print_table(rows)
    variants: dict[str, dict[str, dict[str, Any]]] = {}
    for row in rows:
        variants.setdefault(f"{row['code']}, threads {row['threads']}", {})[row["name"]] = row
    for variant, by_name in variants.items():
        growth(variant, list(by_name.values()))
    pools: dict[str, list[str] | None] = {}
    for row in rows:
        pools[row["threads"]] = pools.get(row["threads"]) or row["blas"]
    seen_pools = "; ".join(f"{t}: {', '.join(b or ['-'])}" for t, b in pools.items())
    print(
        f"threads: one = one BLAS thread (threadpool_limits(1)), default = pools as they are; "
        f"BLAS pools seen: {seen_pools}. Steps: dt = {DT} s from the static state, median "
        f"over the steps column; phase cells are 'shi / contact-stabilized' medians "
        f"(operators = assembly without the search; condensation = factorization + schur; "
        f"output '-' when the package does not time it). Budget {args.budget:g} s per "
        f"phase; total {time.perf_counter() - start:.0f} s."
    )
    for source, text in (
        ("wrapper", "search timed by the search_pairs wrapper (no timings['search'])"),
        ("in operators", "search not timed apart: it is inside operators (no timings['search'] "
         "and no dda_fenicsx.analysis.pipeline.search_pairs to wrap)"),
    ):  # fmt: skip
        names = [f"{r['name']} [{r['code']}]" for r in rows if source in r["search_source"]]
        if names:
            print(f"{text}: {', '.join(dict.fromkeys(names))}")
    halved = [f"{r['name']} [{r['code']}] {r['halved']}" for r in rows if r.get("halved")]
    if halved:
        print(f"steps that were halved: {', '.join(halved)}")
    for failure in failures:
        print(f"error in {failure}")
    targets = print_targets(variants)
    if args.json:
        settings = {key: getattr(args, key) for key in ("budget", "steps", "steps_large")}
        settings |= {"threads": thread_modes, "dt": DT, "search_distance": args.search_distance}
        document = {"settings": settings, "codes": packages, "rows": rows, "targets": targets}
        document["ntdda_ms_per_step"] = NTDDA_MS
        with open(args.json, "w") as stream:
            json.dump(document, stream, indent=1)
        print(f"rows written to {args.json}")


if __name__ == "__main__":
    main()
