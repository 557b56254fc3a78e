"""Time of three equilibrium certifications against bare Pinocchio point evaluations, in one run.

Run from the repository root::

    python benchmarks/bench_certify.py            # full run (about 20 s)
    python benchmarks/bench_certify.py --quick    # CI smoke run (one round)
    python benchmarks/bench_certify.py --json out.json

Cases (the robots, laws and boxes of ``tests/test_certify.py`` and
``tests/test_certify_orientation.py``):

* ``joint_pd``: ``two_link`` under ``JointPD(q_d = (0.3, 0.5), K_P = 30, K_D = 5)`` with constant
  gravity compensation, proven unique over [−π, π]² (``assert_unique_equilibrium``);
* ``cartesian_6``: ``two_link`` under ``CartesianCompliance`` on the tool's x and z
  (K_P = 3000, K_D = 2, on-line gravity), its six equilibria in [−π, π]² all proven
  (``certify_equilibria``);
* ``ur5_6d``: ur5 with elastic joints (K = 2000 N·m/rad, B = 0.05 kg·m²) under the 6-D
  ``CartesianCompliance`` (K_P = diag(3000·I₃, 300·I₃), K_D = 20, constant gravity), proven
  unique in q_d ± 0.01 rad.

Reference: the certifier encloses, over each box, the equilibrium equations F(q) and their
Jacobian ∂F/∂q (:mod:`elastic_pin.analysis.equilibrium_residual`). The bare reference is the
Pinocchio calls that evaluate the same quantities at one point in floats, on the same model:
``pin.computeGeneralizedGravity`` and ``pin.computeGeneralizedGravityDerivatives`` at q (g and
∂g/∂q enter every F) and, for the Cartesian laws, at the gravity-biased motor position θ̃
``pin.computeJointJacobians`` with ``pin.updateFramePlacement`` (tool position and Jacobian),
plus g and ∂g/∂q at θ̃ for on-line gravity and the roll-pitch-yaw angles and the inverse of
their rate matrix (``pin.rpy.matrixToRpy``, ``pin.rpy.computeRpyJacobianInverse``) for the
angle rows. The second derivatives of the kinematics the Cartesian enclosures also carry have
no single Pinocchio call and are left out. The ratio ``search / bare`` is then the search's
time in point evaluations of F and ∂F/∂q (median of per-round ratios, see ``_timing.py``), and
``per box`` divides it by the boxes examined: what an interval box costs over a float point.

Each round runs every certification once (timed as a whole; ``result.seconds`` is the search's
own clock, which the former test bounds applied to) and a loop of the bare calls on the same
model right beside it, in an order that rotates from round to round. Before timing, each
result is checked to be what the tests prove (unique, or six roots, complete). Targets: the
former test bounds, search ≤ 5 s, ≤ 10 s and ≤ 15 s.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep
from elastic_pin import analysis, control

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import (
    calls_for,
    loop_seconds,
    median_ratio,
    meta,
    parse_args,
    rotated,
    stats,
    write_json,
)

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "certify.json"
TWO_LINK_BOX = (np.array([-np.pi, -np.pi]), np.array([np.pi, np.pi]))
TWO_LINK_Q_D = np.array([0.3, 0.5])
UR5_Q_D = np.array([0.3, -1.2, 1.4, -0.8, 1.1, 0.4])
TARGET_S = {"joint_pd": 5.0, "cartesian_6": 10.0, "ur5_6d": 15.0}


class Case:
    """One certification and the bare Pinocchio calls that evaluate its F and ∂F/∂q at a point."""

    def __init__(
        self,
        name: str,
        robot_name: str,
        robot: ep.ElasticJointRobot,
        law: Any,
        box: tuple[np.ndarray, np.ndarray],
        certify: Callable[..., Any],
        check: Callable[[Any], bool],
    ) -> None:
        self.name, self.robot_name = name, robot_name
        self.robot, self.law, self.box = robot, law, box
        self.certify, self.check = certify, check
        arm = robot.arm
        model, data, frame = arm.model, arm.model.createData(), arm.tool_frame_id
        # A point of the box off the target, and its gravity-biased motor position
        # θ̃ = q + K⁻¹(g(q) − g(q_d)).
        q = 0.5 * (box[0] + box[1]) + 0.3 * (box[1] - box[0]) / 2
        tt = q + (arm.gravity(q) - arm.gravity(law.q_d)) / robot.joint_stiffness
        cartesian = isinstance(law, control.CartesianCompliance)
        online = law.gravity == "online"
        angles = cartesian and any(k >= 3 for k in law.task)

        def bare() -> None:
            pin.computeGeneralizedGravity(model, data, q)
            pin.computeGeneralizedGravityDerivatives(model, data, q)
            if cartesian:
                pin.computeJointJacobians(model, data, tt)
                pin.updateFramePlacement(model, data, frame)
                pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            if online:
                pin.computeGeneralizedGravity(model, data, tt)
                pin.computeGeneralizedGravityDerivatives(model, data, tt)
            if angles:
                rpy = pin.rpy.matrixToRpy(data.oMf[frame].rotation)
                pin.rpy.computeRpyJacobianInverse(rpy, pin.WORLD)

        self.bare = bare

    def run(self) -> tuple[float, Any]:
        """Wall time of the whole certification call [s] and its result."""
        start = time.perf_counter()
        result = self.certify(self.robot, self.law, *self.box)
        return time.perf_counter() - start, result


def cases() -> list[Case]:
    two_link = ep.load_robot("two_link")
    assert isinstance(two_link, ep.ElasticJointRobot)
    joint = control.JointPD(two_link, TWO_LINK_Q_D, 30.0, 5.0, gravity="constant")
    pose = two_link.arm.tool_pose(TWO_LINK_Q_D)[[0, 2]]
    cart = control.CartesianCompliance(
        two_link, pose, 3000.0, 2.0, q_d=TWO_LINK_Q_D, gravity="online"
    )
    ur5 = ep.ElasticJointRobot(ep.load_arm("ur5"), stiffness=2000.0, motor_inertia=0.05)
    K_P = np.diag([3000.0] * 3 + [300.0] * 3)
    six_d = control.CartesianCompliance(
        ur5, ur5.arm.tool_pose(UR5_Q_D), K_P, 20.0, q_d=UR5_Q_D, gravity="constant"
    )
    return [
        Case(
            "joint_pd",
            "two_link",
            two_link,
            joint,
            TWO_LINK_BOX,
            analysis.assert_unique_equilibrium,
            lambda r: r.unique and r.complete and len(r.roots) == 1,
        ),
        Case(
            "cartesian_6",
            "two_link",
            two_link,
            cart,
            TWO_LINK_BOX,
            analysis.certify_equilibria,
            lambda r: r.complete and not r.unique and len(r.roots) == 6,
        ),
        Case(
            "ur5_6d",
            "ur5",
            ur5,
            six_d,
            (UR5_Q_D - 0.01, UR5_Q_D + 0.01),
            analysis.assert_unique_equilibrium,
            lambda r: r.unique and r.complete and len(r.roots) == 1,
        ),
    ]


def bench(repeats: int, seconds: float) -> dict[str, Any]:
    all_cases = cases()
    boxes: dict[str, int] = {}
    calls: dict[str, int] = {}
    for case in all_cases:
        _, result = case.run()  # warm-up, and the check that the benchmark times the proof
        if not case.check(result):
            raise RuntimeError(f"{case.name}: the certification no longer proves what it did")
        boxes[case.name] = result.boxes
        calls[case.name] = calls_for((case.bare, ()), seconds)
    wall: dict[str, list[float]] = {c.name: [] for c in all_cases}
    search: dict[str, list[float]] = {c.name: [] for c in all_cases}
    bare_us: dict[str, list[float]] = {c.name: [] for c in all_cases}
    kernels = [(c, kind) for c in all_cases for kind in ("certify", "bare")]
    for r in range(repeats):
        for case, kind in rotated(kernels, r):
            if kind == "certify":
                t, result = case.run()
                wall[case.name].append(t)
                search[case.name].append(result.seconds)
            else:
                n = calls[case.name]
                bare_us[case.name].append(1e6 * loop_seconds(case.bare, (), n) / n)
    out: dict[str, Any] = {}
    for case in all_cases:
        name = case.name
        ratio = median_ratio([1e6 * s for s in search[name]], bare_us[name])
        median_s = stats(search[name])["median"]
        out[name] = {
            "robot": case.robot_name,
            "boxes": boxes[name],
            "bare_us": stats(bare_us[name]),
            "search_s": stats(search[name]),
            "wall_s": stats(wall[name]),
            "search_over_bare": ratio,
            "per_box_over_bare": ratio / boxes[name],
            "target_s": TARGET_S[name],
            "meets_target": median_s <= TARGET_S[name],
        }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    repeats, seconds = (1, 0.02) if args.quick else (5, 0.1)
    info = meta(args.quick, repeats=repeats)
    results = bench(repeats, seconds)
    print(f"Equilibrium certification (median of {repeats} rounds)")
    head = (
        f"{'case':<12} {'boxes':>6} {'bare [µs]':>10} {'search [s]':>11} {'search/bare':>12} "
        f"{'per box':>8}  target"
    )
    print(head)
    print("-" * len(head))
    for name, r in results.items():
        ok = "ok" if r["meets_target"] else "MISSED"
        print(
            f"{name:<12} {r['boxes']:>6} {r['bare_us']['median']:>10.2f} "
            f"{r['search_s']['median']:>11.3f} {r['search_over_bare']:>11,.0f}x "
            f"{r['per_box_over_bare']:>7,.0f}x  <= {r['target_s']:.0f} s {ok}"
        )
    write_json(args.json, {"meta": info, "certify": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
