"""Growth rate of the rocking of a sliding elastic block against dt and mesh size.

The sliding-block case of demos/demo_sliding_block.py (1 m x 0.5 m block on a 4 m x
0.5 m base of the same material, nu = 0.25, density 2600, fixed at the base's bottom,
phi = 20 deg, slope 30 deg by tilted gravity), with the contact-stabilized scheme and
no damping. After the release the normal force N on the block oscillates about
W cos(alpha) and the oscillation grows. Its growth rate sigma (1/s) is the slope of a
straight-line fit of log |N / (W cos alpha) - 1| at the peaks between zero crossings,
over the peaks from ``--low`` (the release transient already has a few per cent) up to
the first peak above ``--high`` (before the contact starts to open); the frequency is
that of the zero crossings in the same window. A second fit over the amplitudes 0.1 to
0.5 (after the release transient, as the first pairs at the block's edges open) is
printed beside it. Each run stops when |N / (W cos alpha) - 1| reaches 0.9.

An ill-posed frictional instability (Adams 1995; Ranjith & Rice 2001) grows the faster
the shorter the wavelengths the discretization resolves: sigma keeps rising, about in
proportion, as the mesh and the time step are refined. A resolved instability of the
model converges; a defect of the time integrator would change with the scheme. So the
script measures sigma against dt at a fixed mesh and against the mesh at a fixed dt,
cross-checks the soft block with Shi's scheme at a small time step (its numerical
damping, about omega dt / 4 of critical, is then below 1 %), and prints a markdown table
with the largest energy balance error of each run (the energy of the vibration must be
supplied by the work of gravity, not by the integrator) and a verdict line: whether
sigma still rises at the last refinement by more than ``--margin``. Run:

    .venv/bin/python benchmarks/bench_rocking.py [--quick] [--no-stiff]

About 1 min on 2 idle cores, a few on a busy machine (``--quick``: about 15 s, the soft
block, fewer points).
"""

from __future__ import annotations

import argparse
import time

from mpi4py import MPI  # noqa: F401

import numpy as np

import dda_fenicsx as dda
from dda_fenicsx.dynamics import settle_on_incline

G, RHO, NU = 9.81, 2600.0, 0.25
SLOPE, PHI = 30.0, 20.0
WIDTH, HEIGHT = 1.0, 0.5
WEIGHT_NORMAL = RHO * G * WIDTH * HEIGHT * np.cos(np.radians(SLOPE))
LATE = (0.1, 0.5)  # the second, later fit window of the amplitude
STOP = 0.9  # a run stops when |N / (W cos alpha) - 1| reaches this (or at its duration)


def slide(E: float, mesh: float, dt: float, duration: float, newmark: str) -> dict:
    """Release the undamped block; return t, N / (W cos alpha) and the energy balance."""
    rock = dda.Elastic(E=E, nu=NU, density=RHO)
    model = dda.geometry.block_on_base(
        block_width=WIDTH, block_height=HEIGHT, base_width=4.0, base_height=0.5, mesh_size=mesh
    ).to_model()
    model.body("base", rock, fixed="base_bottom")
    model.body("block", rock)
    model.joint("block", "base", dda.Joint(friction_angle=PHI))
    settled = settle_on_incline(model, SLOPE, gravity=G)
    run = dda.DynamicAnalysis(model, dt, newmark=newmark, initial=settled, verbose=False)
    block = model.body_tag("block")
    start = time.perf_counter()
    rows = []
    for result in run.steps(duration=duration):
        normal = result.contacts.force_on(block)[1]
        rows.append((result.time, normal, result.energy["balance_error"]))
        if abs(normal / WEIGHT_NORMAL - 1.0) >= STOP:  # past the growth phase
            break
    t, normal, balance = np.array(rows).T
    return {
        "t": t,
        "ratio": normal / WEIGHT_NORMAL,
        "balance": float(np.abs(balance).max()),
        "dofs": run.num_dofs,
        "wall": time.perf_counter() - start,
    }


def growth_rate(t: np.ndarray, ratio: np.ndarray, low: float, high: float) -> dict:
    """Exponential growth rate and frequency of the oscillation of ratio about 1.

    The peaks of |ratio - 1| between successive zero crossings of ratio - 1 are fitted by
    log(peak) = log(a_0) + sigma t, from the first peak >= ``low`` to the first peak
    >= ``high`` (inclusive).

    Returns:
        sigma (1/s), whether the amplitude reached ``high``, the frequency (Hz), the window
        (t_0, t_1), its amplitudes and the number of fitted peaks; sigma is NaN if fewer
        than three peaks are in the window.
    """
    deviation = ratio - 1.0
    crossings = np.flatnonzero(np.sign(deviation[1:]) != np.sign(deviation[:-1])) + 1
    peaks = np.array(
        [
            a + int(np.argmax(np.abs(deviation[a:b])))
            for a, b in zip(crossings[:-1], crossings[1:], strict=True)
        ],
        dtype=int,
    )
    empty = {
        "sigma": np.nan,
        "reached": False,
        "frequency": np.nan,
        "window": (np.nan, np.nan),
        "peaks": 0,
    }
    if len(peaks) < 3:
        return empty | {"amplitudes": (np.nan, np.nan)}
    amplitude = np.abs(deviation[peaks])
    above = np.flatnonzero(amplitude >= low)
    if len(above) == 0:
        return empty | {"amplitudes": (np.nan, np.nan)}
    first = int(above[0])
    beyond = np.flatnonzero(amplitude >= high)
    last = int(beyond[0]) if len(beyond) else len(peaks) - 1
    chosen = slice(first, last + 1)
    times, values = t[peaks[chosen]], amplitude[chosen]
    if len(times) < 3:
        return empty | {"amplitudes": (float(values[0]), float(values[-1]))}
    sigma = float(np.polyfit(times, np.log(values), 1)[0])
    inside = crossings[(crossings >= peaks[first]) & (crossings <= peaks[last])]
    frequency = (len(inside) - 1) / (2.0 * (t[inside[-1]] - t[inside[0]]))
    return {
        "sigma": sigma,
        "reached": bool(values[-1] >= high),
        "frequency": float(frequency),
        "window": (float(times[0]), float(times[-1])),
        "amplitudes": (float(values[0]), float(values[-1])),
        "peaks": len(times),
    }


def measure(
    E: float,
    mesh: float,
    dt: float,
    duration: float,
    low: float,
    high: float,
    newmark: str = "contact-stabilized",
) -> float:
    """One run and its growth rate, printed as a table row; returns sigma, balance error.

    A growth rate marked * is from a window that did not reach its upper amplitude.
    """
    run = slide(E, mesh, dt, duration, newmark)
    fit = growth_rate(run["t"], run["ratio"], low, high)
    late = growth_rate(run["t"], run["ratio"], *LATE)
    window = fit["window"]
    mark = {True: "", False: "*"}
    print(
        f"| {newmark} | {E / 1e9:g} | {mesh:g} | {run['dofs']} | {dt:g} | {fit['sigma']:.0f}"
        f"{mark[fit['reached']]} | {late['sigma']:.0f}{mark[late['reached']]} | "
        f"{fit['frequency']:.0f} | {fit['sigma'] / (2 * np.pi * fit['frequency']):.3f} | "
        f"{window[0] * 1e3:.1f} - {window[1] * 1e3:.1f} | {fit['amplitudes'][0]:.3f} - "
        f"{fit['amplitudes'][1]:.3f} | {fit['peaks']} | "
        f"[{run['ratio'].min():.2f}, {run['ratio'].max():.2f}] | {run['balance']:.0e} | "
        f"{run['wall']:.0f} |",
        flush=True,
    )
    return fit["sigma"], run["balance"]


def trend(sigmas: list[float], margin: float) -> str:
    """How sigma changes at the last refinement: 'rises', 'falls' or 'converged'.

    An ill-posed instability keeps rising (about doubling when the resolved wavenumber
    doubles); a resolved physical instability changes by less than ``margin``.
    """
    change = sigmas[-1] / sigmas[-2] - 1.0
    if change > margin:
        return "rises"
    if change < -margin:
        return "falls"
    return "converged"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="soft block, fewer points")
    parser.add_argument("--no-stiff", action="store_true", help="skip the 20 GPa block")
    parser.add_argument("--low", type=float, default=0.03, help="first fitted amplitude")
    parser.add_argument("--high", type=float, default=0.3, help="last fitted amplitude")
    parser.add_argument(
        "--margin", type=float, default=0.2, help="relative change counted as a trend"
    )
    args = parser.parse_args()
    quick = args.quick
    # E, fixed mesh, time steps at that mesh, fixed dt, meshes at that dt, duration (s),
    # and the time step of the cross-check with Shi's scheme (numerical damping ~ omega dt)
    cases = [
        (
            1e9,
            0.1,
            (1e-3, 5e-4, 2.5e-4) if quick else (1e-3, 5e-4, 2.5e-4, 1.25e-4),
            2.5e-4,
            (0.2, 0.1) if quick else (0.2, 0.1, 0.05, 0.025),
            0.04,
            None if quick else 3.125e-5,
        )
    ]
    if not (quick or args.no_stiff):
        cases.append(
            (
                2e10,
                0.1,
                (5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5),
                6.25e-5,
                (0.2, 0.1, 0.05),
                0.012,
                None,
            )
        )
    print(
        f"| scheme | E (GPa) | mesh | dofs | dt (s) | sigma (1/s) | sigma, {LATE[0]:g} - "
        f"{LATE[1]:g} (1/s) | f (Hz) | sigma / omega | "
        "fit window (ms) | amplitude | peaks | N / (W cos alpha) | max balance error | "
        "wall (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    verdicts, balances = [], []

    def sigma(*arguments, **keywords) -> float:
        rate, balance = measure(*arguments, **keywords)
        balances.append(balance)
        return rate

    for E, mesh, steps, dt_fixed, meshes, duration, shi_dt in cases:
        by_dt = {dt: sigma(E, mesh, dt, duration, args.low, args.high) for dt in steps}
        by_mesh = {mesh: by_dt[dt_fixed]} if dt_fixed in by_dt else {}
        for size in meshes:
            if size not in by_mesh:
                by_mesh[size] = sigma(E, size, dt_fixed, duration, args.low, args.high)
        shi = None
        if shi_dt is not None:
            shi = sigma(E, mesh, shi_dt, duration, args.low, args.high, newmark="shi")
        dt_trend = trend([by_dt[dt] for dt in steps], args.margin)
        mesh_trend = trend([by_mesh[size] for size in sorted(by_mesh, reverse=True)], args.margin)
        finest = by_dt[steps[-1]]
        other = None if shi is None else abs(shi / finest - 1.0) <= args.margin
        verdicts.append((E, dt_trend, mesh_trend, other))
    print()
    for E, dt_trend, mesh_trend, other in verdicts:
        line = (
            f"E = {E / 1e9:g} GPa, at the last refinement: sigma {dt_trend} as dt shrinks "
            f"(mesh fixed), {mesh_trend} as the mesh is refined (dt fixed), margin "
            f"{args.margin:.0%}"
        )
        if other is not None:
            line += "; Shi's scheme at small dt: " + ("the same" if other else "different")
        print(line)
    print(f"largest energy balance error of all runs: {max(balances):.1e}")
    if all(mesh_trend == "rises" or dt_trend == "rises" for _, dt_trend, mesh_trend, _ in verdicts):
        print("verdict: growth rate increases with resolution (ill-posed frictional instability)")
    elif max(balances) <= 1e-6 and all(
        dt_trend == mesh_trend == "converged" and other is not False
        for _, dt_trend, mesh_trend, other in verdicts
    ):
        checked = any(other for *_, other in verdicts)
        print(
            "verdict: growth rate does not increase with resolution: converged in dt and mesh"
            + (", the same with Shi's scheme" if checked else "")
            + ", energy balance closed (not an ill-posed instability"
            + (" and not a defect of the scheme" if checked else "")
            + ": a resolved self-excited instability of the model)"
        )
    else:
        print("verdict: growth rate does not increase with resolution (a numerical defect)")


if __name__ == "__main__":
    main()
