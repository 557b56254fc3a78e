"""Speed of the antagonistic (variable-stiffness) dynamics against bare Pinocchio.

Run from the repository root::

    python benchmarks/bench_antagonistic.py            # full run (about twenty seconds)
    python benchmarks/bench_antagonistic.py --quick    # CI smoke run (a few seconds)
    python benchmarks/bench_antagonistic.py --json out.json

It prints a table and writes the same numbers to JSON (default
``benchmarks/results/antagonistic.json`` beside this file).

Robots: the bundled ``two_link_vsa`` (2 joints, 4 motors, exponential elements) and an 8-joint
antagonistic Dexter-like arm, ``ep.load_arm("dexter")`` with one exponential element pair per
joint (constants below: each element carries up to k·r_j = 160 N·m, 6.5x Dexter's largest
gravity torque, so stiffness 60 N·m/rad is reachable at rest at the start pose).

Method (as ``bench_dynamics.py``): every timing is ``time.perf_counter`` around a loop of many
calls with the garbage collector paused. Each is repeated in rounds; within a round the bare
``pin.aba`` and the library calls of the same arm run back to back in a rotating order, so
both see the same machine load. The reported value is the median over rounds (the minimum is
kept in the JSON too); ratios are the median of the per-round ratios.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_ratio, paired_us, parse_args, stats, write_json
from _timing import meta as run_meta

TARGET_DYNAMICS_RATIO = 2.5  # robot.dynamics ≤ 2.5× bare pin.aba
DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "antagonistic.json"

# The 8-joint antagonistic Dexter-like arm: Dexter's kinematics and inertias, every joint with
# the two_link_vsa actuator scaled up for the heavier arm.
DEXTER_SPRING = {"k": 4000.0, "b": 10.0}  # [N], [1/m]: k r_j = 160 N·m, b r_j = 0.4
DEXTER_MOTOR_RADIUS = 0.02  # [m]
DEXTER_JOINT_RADIUS = 0.04  # [m]
DEXTER_MOTOR_INERTIA = 0.05  # [kg·m²]
DEXTER_MOTOR_DAMPING = 0.1  # [N·m·s/rad]
DEXTER_LINK_DAMPING = 0.05  # [N·m·s/rad]
DEXTER_STIFFNESS = 60.0  # [N·m/rad]


def dexter_vsa() -> ep.AntagonisticRobot:
    """The 8-joint antagonistic Dexter-like arm of this benchmark."""
    return ep.AntagonisticRobot(
        ep.load_arm("dexter"),
        spring=ep.ExponentialSpring(**DEXTER_SPRING),
        motor_radius=DEXTER_MOTOR_RADIUS,
        joint_radius=DEXTER_JOINT_RADIUS,
        motor_inertia=DEXTER_MOTOR_INERTIA,
        motor_damping=DEXTER_MOTOR_DAMPING,
        link_damping=DEXTER_LINK_DAMPING,
        name="dexter_vsa",
    )


# -- test inputs ------------------------------------------------------------------------------
def _setup(name: str) -> dict[str, Any]:
    """Robot, a generic state near its start pose, and the matching contiguous ABA arguments."""
    if name == "two_link_vsa":
        robot = ep.load_robot(name)
        assert isinstance(robot, ep.AntagonisticRobot)
        spec = ep.robot_spec(name)
        q0, stiffness = spec.start_configuration, spec.start_stiffness
    else:
        robot = dexter_vsa()
        q0, stiffness = ep.robot_spec("dexter").start_configuration, DEXTER_STIFFNESS
    n = robot.n
    rng = np.random.default_rng(12345)
    x0 = robot.rest_state(q0, stiffness)
    # A generic state (nonzero velocities, motors off their rest positions) so no code path is
    # special-cased; deflections stay inside the working range.
    x = x0 + np.concatenate(
        [
            0.05 * rng.standard_normal(n),
            0.5 * rng.standard_normal(n),
            0.05 * rng.standard_normal(n),
            0.5 * rng.standard_normal(n),
            0.05 * rng.standard_normal(n),
            0.5 * rng.standard_normal(n),
        ]
    )
    assert robot.working_range_violation(x) is None
    u = robot.rest_torque(q0, stiffness) + rng.standard_normal(robot.nu)
    w = robot.input_term(u)
    q = np.ascontiguousarray(x[:n]).copy()
    v = np.ascontiguousarray(x[n : 2 * n]).copy()
    # The torque the library hands to ABA at this state: −φ − D q̇.
    tau = -robot.joint_torque(x) - robot.link_damping * v
    model, data = robot.arm.model, robot.arm.data
    ddq = np.array(pin.aba(model, data, q, v, tau))
    # Sanity: the three calls compute the same link acceleration.
    assert np.allclose(robot.dynamics(x, u)[n : 2 * n], ddq, rtol=1e-12, atol=1e-9)
    assert np.allclose(robot.state_derivative(x, w, None)[n : 2 * n], ddq, rtol=1e-12, atol=1e-9)
    return {
        "name": robot.name,
        "robot": robot,
        "kernels": {
            "aba": (pin.aba, (model, data, q, v, tau)),
            "dynamics": (robot.dynamics, (x, u)),
            "rhs": (robot.state_derivative, (x, w, None)),
        },
    }


def bench_calls(setups: list[dict[str, Any]], repeats: int, loop_seconds: float) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for s in setups:
        robot = s["robot"]
        t = paired_us(s["kernels"], repeats, loop_seconds)
        ratio_dyn = median_ratio(t["dynamics"], t["aba"])
        out[s["name"]] = {
            "n": robot.n,
            "nx": robot.nx,
            "nu": robot.nu,
            "spring": repr(robot.spring),
            "aba_us": stats(t["aba"]),
            "dynamics_us": stats(t["dynamics"]),
            "rhs_us": stats(t["rhs"]),
            "dynamics_over_aba": ratio_dyn,
            "rhs_over_aba": median_ratio(t["rhs"], t["aba"]),
            # Ratio of the fastest rounds: the least disturbed by other load on the machine.
            "dynamics_over_aba_best": min(t["dynamics"]) / min(t["aba"]),
            "rhs_over_aba_best": min(t["rhs"]) / min(t["aba"]),
            "target_dynamics_over_aba": TARGET_DYNAMICS_RATIO,
            "meets_target": ratio_dyn <= TARGET_DYNAMICS_RATIO,
        }
    return out


# -- report ------------------------------------------------------------------------------
def _print_table(calls: dict[str, Any], meta: dict[str, Any]) -> None:
    load = "n/a" if meta["loadavg_start"] is None else f"{meta['loadavg_start'][0]:.2f}"
    print(
        f"elastic-pin {meta['elastic_pin']}, pinocchio {meta['pinocchio']}, numpy "
        f"{meta['numpy']}, Python {meta['python']}; {meta['cpu_count']} CPUs, load {load}"
    )
    print(f"median of {meta['repeats_calls']} rounds{'  [--quick]' if meta['quick'] else ''}")
    print()
    print("Cost per call in µs of the antagonistic dynamics (bare pin.aba interleaved)")
    head = (
        f"{'robot':<13} {'n':>2} {'pin.aba':>8} {'dynamics':>9} {'_rhs':>8} "
        f"{'dyn/aba':>8} {'rhs/aba':>8} {'best':>6}  target dyn/aba"
    )
    print(head)
    print("-" * len(head))
    for name, c in calls.items():
        ok = "ok" if c["meets_target"] else "MISSED"
        print(
            f"{name:<13} {c['n']:>2} {c['aba_us']['median']:>8.2f} "
            f"{c['dynamics_us']['median']:>9.2f} {c['rhs_us']['median']:>8.2f} "
            f"{c['dynamics_over_aba']:>7.2f}x {c['rhs_over_aba']:>7.2f}x "
            f"{c['dynamics_over_aba_best']:>5.2f}x  "
            f"<= {TARGET_DYNAMICS_RATIO:.1f}x {ok}"
        )
    print()
    print(
        "dynamics: the public robot.dynamics(x, u) (argument checks included); _rhs: the "
        "simulator's inner call; best: dyn/aba of the fastest rounds (least disturbed by other "
        "load). The target is judged on the median."
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    repeats, loop_seconds = (3, 0.01) if args.quick else (9, 0.2)

    setups = [_setup("two_link_vsa"), _setup("dexter_vsa")]
    calls = bench_calls(setups, repeats, loop_seconds)
    meta = run_meta(args.quick, repeats_calls=repeats)
    _print_table(calls, meta)

    write_json(args.json, {"meta": meta, "calls": calls})
    return 0


if __name__ == "__main__":
    sys.exit(main())
