"""Dexter falling onto its joint stops and lying on them: the cost of the exact stops.

10 s of ``dexter`` at 1 kHz under zero torque from the zero state (it falls onto its stops within
the first second and lies on them, bouncing off and back as its springs ring), with the default
settings (``method="auto"``: the exponential method at step ratio 1.6) and with RK4, each with
``joint_limits="ignore"`` (the links fall through the limits), the default exact stops, and the
former compliant stops (``ep.JointStops(stiffness_ratio=25)``). Per run: the wall time, the
real-time factor (simulated over wall seconds) as measured and stated at 3 µs per bare
``pin.aba`` call (the factor times the bare call's µs measured in the same round, over 3: the
machine's speed varies by half within a day), the ratio of each stopped run to its method's
``"ignore"`` run in the same round, the stop contacts and the largest distance past a limit.
The value of each is the median over rounds (the order rotates from round to round).

Run: ``python benchmarks/bench_stops.py [--quick] [--json PATH]``.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import loop_seconds, meta, parse_args, rotated, write_json

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "stops.json"
DT = 1e-3
#: The bare ``pin.aba`` time [µs] the real-time factors are stated at.
ABA_US = 3.0
#: (label, method, joint_limits) of the runs.
RUNS: list[tuple[str, object, object]] = [
    ("auto, ignore", "auto", "ignore"),
    ("auto, exact stops (default)", "auto", "stop"),
    ("auto, compliant stops", "auto", ep.JointStops(stiffness_ratio=25.0)),
    ("rk4, ignore", "rk4", "ignore"),
    ("rk4, exact stops", "rk4", "stop"),
    ("rk4, compliant stops", "rk4", ep.JointStops(stiffness_ratio=25.0)),
]


def bare_aba_us(robot: ep.ActuatedRobot) -> float:
    """µs per bare ``pin.aba`` call on the robot's arm (contiguous, preallocated arguments)."""
    model, data = robot.arm.model, robot.arm.data
    n = robot.n
    q, v, tau = np.full(n, 0.1), np.full(n, 0.2), np.full(n, 0.3)
    calls = 20000
    loop_seconds(pin.aba, (model, data, q, v, tau), 2000)
    return loop_seconds(pin.aba, (model, data, q, v, tau), calls) / calls * 1e6


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    quick = bool(args.quick)
    duration = 2.0 if quick else 10.0
    rounds = 1 if quick else 3
    robot = ep.load_robot("dexter")
    x0 = np.zeros(robot.nx)
    samples: dict[str, list[dict[str, float]]] = {label: [] for label, _, _ in RUNS}
    for r in range(rounds):
        aba = bare_aba_us(robot)
        for label, method, limits in rotated(RUNS, r):
            start = time.perf_counter()
            res = ep.simulate(robot, None, x0, duration, DT, method=method, joint_limits=limits)  # type: ignore[arg-type]
            wall = time.perf_counter() - start
            lo, hi = robot.arm.lower_limits, robot.arm.upper_limits
            past = float(np.max(np.maximum(res.q - hi, lo - res.q)))
            samples[label].append(
                {
                    "wall_s": wall,
                    "aba_us": aba,
                    "real_time": duration / wall,
                    "real_time_at_3us": duration / wall * aba / ABA_US,
                    "contacts": len(res.joint_limit_contacts),
                    "past_limit_rad": past,
                }
            )
    rows = []
    for label, method, _ in RUNS:
        base = f"{method}, ignore"
        ratio = statistics.median(
            a["wall_s"] / b["wall_s"] for a, b in zip(samples[label], samples[base], strict=True)
        )
        median = {k: statistics.median(s[k] for s in samples[label]) for k in samples[label][0]}
        rows.append({"run": label, "ratio_to_ignore": ratio, **median})
    print(f"Dexter, {duration:g} s at 1 kHz, zero torque from the zero state ({rounds} rounds)")
    print(
        f"{'run':30s} {'wall [s]':>9s} {'x real time':>12s} {'at 3 µs':>8s} "
        f"{'/ ignore':>9s} {'contacts':>9s} {'past [rad]':>11s}"
    )
    for row in rows:
        print(
            f"{row['run']:30s} {row['wall_s']:9.3f} {row['real_time']:12.1f} "
            f"{row['real_time_at_3us']:8.1f} {row['ratio_to_ignore']:9.2f} "
            f"{row['contacts']:9.0f} {row['past_limit_rad']:11.2e}"
        )
    out = {"meta": meta(quick, duration=duration, rounds=rounds), "rows": rows, "samples": samples}
    write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
