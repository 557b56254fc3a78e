"""Speed of the elastic-joint dynamics and of the fixed-step simulator, against bare Pinocchio.

Run from the repository root::

    python benchmarks/bench_dynamics.py            # full run (about half a minute)
    python benchmarks/bench_dynamics.py --quick    # CI smoke run (a few seconds)
    python benchmarks/bench_dynamics.py --json out.json

It prints a table and writes the same numbers to JSON (default ``benchmarks/results/dynamics.json``
beside this file). See ``benchmarks/README.md`` for what each line means.

Method: every timing is ``time.perf_counter`` around a loop of many calls (micro-benchmarks, with
the garbage collector paused as ``timeit`` does) or around one whole ``ep.simulate`` call. Each is
repeated in rounds; within a round the bare ``pin.aba`` and the library calls of the same arm are
run back to back in a rotating order, so both see the same machine load. The reported value is
the median over rounds (the minimum is kept in the JSON too); ratios are the median of the
per-round ratios (paired, which cancels slow drifts of the machine's load).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep
from elastic_pin.simulation.stepping.exponential_maps import scheme_stages

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import calls_for as _calls_for
from _timing import loop_seconds as _loop_seconds
from _timing import parse_args, write_json
from _timing import rotated as _rotated
from _timing import stats as _stats

ROBOTS = ("two_link", "dexter")
DT_CONTROL = 1e-3
#: The runs of table 2: (method, step ratio). The exponential method at 1.6 is what simulate's
#: default (``method="auto"``) picks for these robots (two steps per ms on Dexter); RK4 at 0.5
#: was the default before it; RK4 at 1.1 takes two steps per ms on Dexter; the exponential
#: method at 2.5 one step per ms (5 ABA calls, ``bench_integrators.py``).
RUNS = (("exponential", 1.6), ("rk4", 0.5), ("rk4", 1.1), ("exponential", 2.5))
#: Right-hand sides (ABA calls) per step of each method.
RHS_PER_STEP = {"rk4": 4, "exponential": scheme_stages("hochbruck-ostermann")}
TARGET_DYNAMICS_RATIO = 2.0  # robot.dynamics ≤ 2× bare pin.aba
TARGET_RTF = {"dexter": 20.0}  # simulated seconds per wall second, at no worse accuracy
#: The accuracy the RTF target holds at: the issue's bound for today's default, in [rad] after 1 s.
ACCURACY_BOUND = 2.9e-4
#: Bare ``pin.aba`` on Dexter when the RTF target was set [µs]: the shared machine's speed
#: changes within minutes, so the RTF is also given at that cost (paired per round).
ISSUE_ABA_US = 3.0
DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "dynamics.json"
#: The zero-torque run falls onto the joint limits (Dexter's joint 2 at 0.47 s, then rests on
#: stops); the table times the free-motion stepper, the same physics as before the stops.
JOINT_LIMITS = "ignore"
#: Simulated time of the accuracy check against the adaptive reference [s].
ACCURACY_TIME = 1.0


# -- test inputs ------------------------------------------------------------------------------
def _setup(name: str) -> dict[str, Any]:
    """Robot, a generic state near the start pose, and the matching contiguous ABA arguments."""
    robot = ep.load_robot(name)
    assert isinstance(robot, ep.ElasticJointRobot)  # both benchmarked robots are
    spec = ep.robot_spec(name)
    n, nx = robot.n, robot.nx
    rng = np.random.default_rng(12345)
    x0 = robot.rest_state(spec.start_configuration)
    # A generic state (nonzero velocities, deflections, torques) so no code path is special-cased.
    x = x0 + np.concatenate(
        (
            0.05 * rng.standard_normal(n),
            0.5 * rng.standard_normal(n),
            0.05 * rng.standard_normal(n),
            0.5 * rng.standard_normal(n),
        )
    )
    assert x.shape == (nx,)
    u = robot.rest_torque(x[:n]) + rng.standard_normal(robot.nu)
    w = robot.input_term(u)
    q = np.ascontiguousarray(x[:n]).copy()
    v = np.ascontiguousarray(x[n : 2 * n]).copy()
    # The torque the library hands to ABA at this state: the τ block of L x.
    tau = np.ascontiguousarray((robot._L @ x + w)[n : 2 * n]).copy()
    # Sanity: the three calls compute the same link acceleration.
    model, data = robot.arm.model, robot.arm.data
    ddq = np.array(pin.aba(model, data, q, v, tau))
    assert np.allclose(robot.dynamics(x, u)[n : 2 * n], ddq, rtol=1e-12, atol=1e-9)
    assert np.allclose(robot.state_derivative(x, w, None)[n : 2 * n], ddq, rtol=1e-12, atol=1e-9)
    return {
        "name": name,
        "robot": robot,
        "x0": x0,
        "kernels": {
            "aba": (pin.aba, (model, data, q, v, tau)),
            "dynamics": (robot.dynamics, (x, u)),
            "rhs": (robot.state_derivative, (x, w, None)),
        },
    }


# -- 1. per-call cost ------------------------------------------------------------------------
def bench_calls(setups: list[dict[str, Any]], repeats: int, loop_seconds: float) -> dict[str, Any]:
    kernel_names = ("aba", "dynamics", "rhs")
    calls = {
        s["name"]: {k: _calls_for(s["kernels"][k], loop_seconds) for k in kernel_names}
        for s in setups
    }
    us: dict[str, dict[str, list[float]]] = {
        s["name"]: {k: [] for k in kernel_names} for s in setups
    }
    for r in range(repeats):
        for s in _rotated(setups, r):
            for k in _rotated(kernel_names, r):
                fn, args = s["kernels"][k]
                n_calls = calls[s["name"]][k]
                us[s["name"]][k].append(1e6 * _loop_seconds(fn, args, n_calls) / n_calls)
    out: dict[str, Any] = {}
    for s in setups:
        name, robot = s["name"], s["robot"]
        t = us[name]
        ratio_dyn = [d / a for d, a in zip(t["dynamics"], t["aba"], strict=True)]
        ratio_rhs = [d / a for d, a in zip(t["rhs"], t["aba"], strict=True)]
        out[name] = {
            "n": robot.n,
            "nx": robot.nx,
            "calls_per_loop": calls[name],
            "aba_us": _stats(t["aba"]),
            "dynamics_us": _stats(t["dynamics"]),
            "rhs_us": _stats(t["rhs"]),
            "dynamics_over_aba": statistics.median(ratio_dyn),
            "rhs_over_aba": statistics.median(ratio_rhs),
            "target_dynamics_over_aba": TARGET_DYNAMICS_RATIO,
            "meets_target": statistics.median(ratio_dyn) <= TARGET_DYNAMICS_RATIO,
        }
    return out


# -- 2. simulation throughput ---------------------------------------------------------------
def _simulate(robot: ep.ActuatedRobot, x0: np.ndarray, t_final: float, run: tuple[str, float]):
    method, ratio = run
    integrator = ep.RK4(step_ratio=ratio) if method == "rk4" else ep.Exponential(step_ratio=ratio)
    start = time.perf_counter()
    result = ep.simulate(
        robot,
        None,
        x0,
        t_final=t_final,
        dt_control=DT_CONTROL,
        method=integrator,
        joint_limits=JOINT_LIMITS,
    )
    return time.perf_counter() - start, result


def bench_simulation(
    setups: list[dict[str, Any]], repeats: int, t_final: float, loop_seconds: float
) -> dict[str, Any]:
    cases = [(s, run) for s in setups for run in RUNS]
    walls: dict[tuple[str, tuple[str, float]], list[float]] = {
        (s["name"], r): [] for s, r in cases
    }
    aba_us: dict[str, list[float]] = {s["name"]: [] for s in setups}
    aba_after: dict[tuple[str, tuple[str, float]], list[float]] = {k: [] for k in walls}
    aba_calls = {s["name"]: _calls_for(s["kernels"]["aba"], loop_seconds) for s in setups}
    info: dict[tuple[str, tuple[str, float]], dict[str, Any]] = {}
    references = {
        s["name"]: ep.simulate(
            s["robot"],
            None,
            s["x0"],
            t_final=ACCURACY_TIME,
            dt_control=DT_CONTROL,
            method="adaptive",
            joint_limits=JOINT_LIMITS,
        ).q[-1]
        for s in setups
    }
    for s, run in cases:  # warm-up run; records the step and the accuracy it gives
        _, result = _simulate(s["robot"], s["x0"], ACCURACY_TIME, run)
        info[(s["name"], run)] = {
            "step": result.step,
            "substeps": round(DT_CONTROL / result.step),
            "omega_max": s["robot"].highest_frequency(s["x0"]),
            "link_error_at_1s": float(np.max(np.abs(result.q[-1] - references[s["name"]]))),
        }
    for r in range(repeats):
        for s, run in _rotated(cases, r):
            wall, result = _simulate(s["robot"], s["x0"], t_final, run)
            assert result.step == info[(s["name"], run)]["step"]
            walls[(s["name"], run)].append(wall)
            # Bare ABA of the same arm right after, under the same load: the floor below.
            fn, args = s["kernels"]["aba"]
            n_calls = aba_calls[s["name"]]
            aba_us[s["name"]].append(1e6 * _loop_seconds(fn, args, n_calls) / n_calls)
            aba_after[(s["name"], run)].append(aba_us[s["name"]][-1])
    n_samples = round(t_final / DT_CONTROL)
    out: dict[str, Any] = {}
    for s in setups:
        name = s["name"]
        aba = statistics.median(aba_us[name])
        runs = []
        for run in RUNS:
            method, ratio = run
            w = walls[(name, run)]
            wall = statistics.median(w)
            substeps = info[(name, run)]["substeps"]
            rhs_calls = RHS_PER_STEP[method] * substeps
            error = info[(name, run)]["link_error_at_1s"]
            runs.append(
                {
                    "method": method,
                    "step_ratio": ratio,
                    "default": run == RUNS[0],
                    "step": info[(name, run)]["step"],
                    "substeps": substeps,
                    "max_link_error_at_1s_rad": error,
                    "wall_s": _stats(w),
                    "real_time_factor": t_final / wall,
                    "real_time_factor_best": t_final / min(w),
                    "real_time_factor_at_issue_aba": statistics.median(
                        t_final / wall_r * aba_r / ISSUE_ABA_US
                        for wall_r, aba_r in zip(w, aba_after[(name, run)], strict=True)
                    ),
                    "us_per_control_step": 1e6 * wall / n_samples,
                    "rhs_calls_per_control_step": rhs_calls,
                    # What the same steps would cost if each RHS were exactly one bare pin.aba
                    # and nothing else ran: the ceiling any Python-side tuning can approach.
                    "aba_floor_us_per_control_step": rhs_calls * aba,
                    "aba_floor_real_time_factor": 1e6 * DT_CONTROL / (rhs_calls * aba),
                    "target_real_time_factor": (
                        TARGET_RTF.get(name) if run == RUNS[0] or error <= ACCURACY_BOUND else None
                    ),
                }
            )
        out[name] = {
            "t_final": t_final,
            "dt_control": DT_CONTROL,
            "omega_max": info[(name, RUNS[0])]["omega_max"],
            "aba_us": _stats(aba_us[name]),
            "runs": runs,
        }
    return out


# -- report ------------------------------------------------------------------------------
def _meta(
    args: argparse.Namespace, repeats: int, sim_repeats: int, t_final: float
) -> dict[str, Any]:
    try:
        load = os.getloadavg()
    except OSError:  # not on every platform
        load = None
    return {
        "quick": args.quick,
        "statistic": "median over rounds (min also recorded); ratios: median of per-round ratios",
        "repeats_calls": repeats,
        "repeats_simulation": sim_repeats,
        "t_final": t_final,
        "dt_control": DT_CONTROL,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "elastic_pin": ep.__version__,
        "machine": platform.machine(),
        "processor": platform.processor() or None,
        "cpu_count": os.cpu_count(),
        "loadavg_start": load,
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def _print_tables(calls: dict[str, Any], sim: dict[str, Any], meta: dict[str, Any]) -> None:
    load = "n/a" if meta["loadavg_start"] is None else f"{meta['loadavg_start'][0]:.2f}"
    print(
        f"elastic-pin {meta['elastic_pin']}, pinocchio {meta['pinocchio']}, numpy "
        f"{meta['numpy']}, Python {meta['python']}; {meta['cpu_count']} CPUs, load {load}"
    )
    print(
        f"median of {meta['repeats_calls']} rounds (calls) / {meta['repeats_simulation']} rounds "
        f"(simulation){'  [--quick]' if meta['quick'] else ''}"
    )
    print()
    print("1. Cost per call in µs (bare pin.aba interleaved with the library calls)")
    head = (
        f"{'robot':<9} {'n':>2} {'pin.aba':>8} {'dynamics':>9} {'_rhs':>8} "
        f"{'dyn/aba':>8} {'rhs/aba':>8}  target dyn/aba"
    )
    print(head)
    print("-" * len(head))
    for name, c in calls.items():
        ok = "ok" if c["meets_target"] else "MISSED"
        print(
            f"{name:<9} {c['n']:>2} {c['aba_us']['median']:>8.2f} "
            f"{c['dynamics_us']['median']:>9.2f} {c['rhs_us']['median']:>8.2f} "
            f"{c['dynamics_over_aba']:>7.2f}x {c['rhs_over_aba']:>7.2f}x  "
            f"<= {TARGET_DYNAMICS_RATIO:.0f}x {ok}"
        )
    print()
    t_final = meta["t_final"]
    print(
        f"2. ep.simulate(robot, None, x0, t_final={t_final:g}, dt_control={DT_CONTROL:g}), "
        "per method; RTF = simulated s per wall s"
    )
    head = (
        f"{'robot':<9} {'method':<11} {'ratio':>5} {'steps':>5} {'step [s]':>9} {'wall [s]':>8} "
        f"{'µs/ctrl':>8} {'RTF':>7} {'aba-floor':>9} {'|Δq| 1 s':>9}  target RTF"
    )
    print(head)
    print("-" * len(head))
    for name, s in sim.items():
        for run in s["runs"]:
            target = run["target_real_time_factor"]
            if target is None:
                tgt = "-" if run["default"] else "(extra line)"
            else:
                tgt = f">= {target:.0f}x {'ok' if run['real_time_factor'] >= target else 'MISSED'}"
                tgt += "" if run["default"] else " (at no worse accuracy)"
            print(
                f"{name:<9} {run['method']:<11} {run['step_ratio']:>5.1f} {run['substeps']:>5d} "
                f"{run['step']:>9.3g} {run['wall_s']['median']:>8.3f} "
                f"{run['us_per_control_step']:>8.1f} {run['real_time_factor']:>6.1f}x "
                f"{run['aba_floor_real_time_factor']:>8.1f}x "
                f"{run['max_link_error_at_1s_rad']:>9.1e}  {tgt}"
            )
    print()
    aba = sim["dexter"]["aba_us"]["median"] if "dexter" in sim else None
    for run in sim.get("dexter", {}).get("runs", []):
        if run["target_real_time_factor"] is not None:
            print(
                f"dexter {run['method']} {run['step_ratio']}: RTF {run['real_time_factor']:.1f}x "
                f"with bare pin.aba at {aba:.2f} µs in this run; at the {ISSUE_ABA_US:.1f} µs "
                f"the target was set at: {run['real_time_factor_at_issue_aba']:.1f}x"
            )
    print()
    print(
        "steps: steps per control period. aba-floor: RTF if each of the RHS calls per control "
        "step (4 per RK4 step, 5 per exponential step) cost exactly one bare pin.aba and "
        "nothing else ran. |Δq| 1 s: largest link-position difference [rad] after 1 s from the "
        f"adaptive DOP853 reference (rtol 1e-10). The RTF target holds at |Δq| <= "
        f"{ACCURACY_BOUND:.1e}."
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)

    if args.quick:
        repeats, sim_repeats, t_final, loop_seconds = 3, 3, 1.0, 0.01
    else:
        repeats, sim_repeats, t_final, loop_seconds = 7, 5, 10.0, 0.1

    setups = [_setup(name) for name in ROBOTS]
    calls = bench_calls(setups, repeats, loop_seconds)
    sim = bench_simulation(setups, sim_repeats, t_final, loop_seconds / 2)
    meta = _meta(args, repeats, sim_repeats, t_final)
    _print_tables(calls, sim, meta)

    write_json(args.json, {"meta": meta, "calls": calls, "simulation": sim})
    return 0


if __name__ == "__main__":
    sys.exit(main())
