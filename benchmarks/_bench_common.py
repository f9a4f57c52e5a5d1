"""A benchmark case in a child process, each of its phases within a time budget.

The child reports each phase it finishes with :func:`report`: one line on its stdout,
``BENCH {json}``, holding the phase name, the child's peak resident memory so far (MB)
and the phase's values. The parent runs the child with :func:`run_child`, which collects
those messages and kills the child when no phase finishes within the budget (seconds
since the last message), keeping the child's peak memory from ``/proc`` (``VmHWM``).
"""

from __future__ import annotations

import json
import queue
import resource
import subprocess
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

MESSAGE = "BENCH "  # prefix of the child's report lines on its stdout


def report(phase: str, **values: Any) -> None:
    """Send one progress message to the parent (with the peak memory so far, MB)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(MESSAGE + json.dumps({"phase": phase, "peak": peak, **values}), flush=True)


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


def run_child(
    name: str, command: Sequence[str], env: Mapping[str, str], budget: float
) -> dict[str, Any]:
    """Run one case in a child process, stopping it if a phase exceeds the budget.

    Args:
        name: The case, stored as ``messages["name"]``.
        command: The child's command line.
        env: The child's environment.
        budget: Seconds allowed between two messages of the child.

    Returns:
        The last message of each phase by its name, the records of the ``{scheme}-step``
        phases under ``"records"`` (a list per scheme), ``"peak"`` (MB), and ``"stopped"``
        (seconds of the phase that was stopped) or ``"error"`` (the child's last line on
        its stderr) when the child was killed or failed.
    """
    child = subprocess.Popen(
        list(command),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
        env=dict(env),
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
            line = lines.get(timeout=max(0.0, started + budget - time.perf_counter()))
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


def median(values: list[float]) -> float | None:
    """The median of a list, or None if it is empty."""
    ordered = sorted(values)
    n = len(ordered)
    return 0.5 * (ordered[(n - 1) // 2] + ordered[n // 2]) if n else None


def commit_label(path: str) -> str:
    """The short commit of the checkout at ``path`` (its path if it is not a git tree)."""
    try:
        commit = subprocess.run(
            ["git", "-C", path, "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=30,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return commit or path
