"""Cost of one controller step against the bare Pinocchio calls it needs, timed in one run.

Run from the repository root::

    python benchmarks/bench_control.py            # full run
    python benchmarks/bench_control.py --quick    # CI smoke run
    python benchmarks/bench_control.py --json out.json

Zollo's compliance law on Dexter needs, at the gravity-biased motor position θ̃: the tool
placement and Jacobian (``pin.computeFrameJacobian``, which runs the forward kinematics), the
roll-pitch-yaw angles and the inverse of their rate matrix, and, for on-line compensation, the
gravity vector. Those calls, with the same arguments, are the bare reference; the ratio is
the law's step over them (median of per-round ratios, see ``_timing.py``).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep
from elastic_pin import control

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_ratio, meta, paired_us, parse_args, stats, write_json

TARGET_RATIO = 2.0
DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "control.json"
XD = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])
KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]


def _bare_calls(model: pin.Model, data: pin.Data, frame: int, q: np.ndarray, gravity: bool):
    def run() -> None:
        pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        rpy = pin.rpy.matrixToRpy(data.oMf[frame].rotation)
        pin.rpy.computeRpyJacobianInverse(rpy, pin.WORLD)
        if gravity:
            pin.computeGeneralizedGravity(model, data, q)

    return run


def bench(repeats: int, seconds: float) -> dict[str, Any]:
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = ep.robot_spec("dexter").start_configuration
    rng = np.random.default_rng(7)
    x = robot.rest_state(q0)
    x[16:] += 0.01 * rng.standard_normal(16)
    m = robot.measure(x)
    out: dict[str, Any] = {}
    for gravity, KP in (
        ("online", [330, 330, 330, 12, 12, 12]),
        ("constant", [120] * 3 + [12] * 3),
    ):
        law = control.CartesianCompliance(robot, XD, KP, KD, q_guess=q0, gravity=gravity)
        theta_tilde = law.gravity_biased_motor_position(m.theta)
        data = robot.arm.model.createData()
        bare = _bare_calls(
            robot.arm.model, data, robot.arm.tool_frame_id, theta_tilde, gravity == "online"
        )
        us = paired_us({"bare": (bare, ()), "step": (law, (0.0, m))}, repeats, seconds)
        ratio = median_ratio(us["step"], us["bare"])
        out[gravity] = {
            "bare_us": stats(us["bare"]),
            "step_us": stats(us["step"]),
            "step_over_bare": ratio,
            "target": TARGET_RATIO,
            "meets_target": ratio <= TARGET_RATIO,
        }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    repeats, seconds = (3, 0.02) if args.quick else (7, 0.2)
    info = meta(args.quick, repeats=repeats)
    results = bench(repeats, seconds)
    print("CartesianCompliance step on dexter (µs, median of rounds)")
    head = f"{'gravity':<9} {'bare calls':>10} {'step':>8} {'ratio':>7}  target"
    print(head)
    print("-" * len(head))
    for gravity, r in results.items():
        ok = "ok" if r["meets_target"] else "MISSED"
        print(
            f"{gravity:<9} {r['bare_us']['median']:>10.2f} {r['step_us']['median']:>8.2f} "
            f"{r['step_over_bare']:>6.2f}x  <= {TARGET_RATIO:.0f}x {ok}"
        )
    write_json(args.json, {"meta": info, "cartesian_compliance": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
