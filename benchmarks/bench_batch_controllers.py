"""Per-member cost of a batched controller step against one scalar step and its Pinocchio calls.

Run from the repository root::

    python benchmarks/bench_batch_controllers.py            # full run (about a minute)
    python benchmarks/bench_batch_controllers.py --quick    # CI smoke run
    python benchmarks/bench_batch_controllers.py --json out.json

For B = 1, 16 and 256 members (each with its own gains and target), one step of
``control.ControllerBatch(members)(t, m)`` on a batched measurement, divided by B, is set
beside one law called as is on the whole batched measurement (``as is``: every row with that
law's gains, the call ``ep.simulate_batch`` makes for one stateless law), one call of a single
member on its own row (``scalar``) and the bare Pinocchio calls that scalar step needs, with
the same arguments (``bare``): ``pin.computeGeneralizedGravity`` for
``JointPD`` with on-line gravity (the constant-gravity law needs none); for
``CartesianCompliance`` on Dexter ``pin.computeFrameJacobian`` (with its forward kinematics),
``pin.rpy.matrixToRpy``, ``pin.rpy.computeRpyJacobianInverse`` and the gravity; for
``FeedbackLinearization`` on ``two_link_vsa`` ``pin.computeRNEADerivatives`` and two
``pin.aba`` (what the Lie derivatives call). Kernels run in rounds in rotating order (see
``_timing.py``); values are medians over rounds, ratios medians of per-round ratios. The
thread count of the batched gravity is ``ELASTIC_PIN_THREADS`` (default: all cores).

A second table runs ``ep.simulate_batch`` of Dexter under ``JointPD`` (constant gravity) at
1 kHz for B = 256 members, in rotating rounds: one law given as is (the simulator calls it
once per sample for all members, since it keeps no state), ``ControllerBatch([law] * B)`` (the
same law in every row) and ``ControllerBatch(members)`` (one law per member); Dexter-s/s is
members × simulated time / wall time, and ``as is / batch`` the per-round ratio to the first
ControllerBatch (target: ≥ 0.9).
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep
from elastic_pin import control

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import loop_seconds, meta, parse_args, rotated, write_json

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "batch_controllers.json"
SIZES = (1, 16, 256)
KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]


def _calls(fn: Callable[..., Any], args: tuple[Any, ...], seconds: float) -> int:
    loop_seconds(fn, args, 3)  # warm caches
    per_call = loop_seconds(fn, args, 5) / 5
    return max(5, int(seconds / per_call))


def _elastic_case(law_kind: str, gravity: str, size: int, rng: np.random.Generator):
    robot = ep.load_robot("dexter")
    q0 = ep.robot_spec("dexter").start_configuration
    members: list[Any] = []
    for _ in range(size):
        q_d = q0 + 0.05 * rng.standard_normal(8)
        if law_kind == "JointPD":
            kp = rng.uniform(60.0, 120.0, 8)
            members.append(control.JointPD(robot, q_d, kp, KD, gravity))
        else:
            kp = np.r_[rng.uniform(200.0, 400.0, 3), rng.uniform(8.0, 15.0, 3)]
            x_d = robot.arm.tool_pose(q_d)
            members.append(
                control.CartesianCompliance(robot, x_d, kp, KD, q_d=q_d, gravity=gravity)
            )
    theta = q0 + 0.02 * rng.standard_normal((size, 8))
    m = ep.Measurement(theta=theta, dtheta=rng.standard_normal((size, 8)))
    law = members[0]
    row = ep.Measurement(theta=theta[0].copy(), dtheta=m.dtheta[0].copy())
    model, data, frame = robot.arm.model, robot.arm.model.createData(), robot.arm.tool_frame_id
    tt = law.gravity_biased_motor_position(row.theta)

    def bare() -> None:
        if law_kind == "CartesianCompliance":
            pin.computeFrameJacobian(model, data, tt, frame, pin.LOCAL_WORLD_ALIGNED)
            rpy = pin.rpy.matrixToRpy(data.oMf[frame].rotation)
            pin.rpy.computeRpyJacobianInverse(rpy, pin.WORLD)
        if gravity == "online":
            pin.computeGeneralizedGravity(model, data, tt)

    needs_bare = law_kind == "CartesianCompliance" or gravity == "online"
    return members, m, (law, row), bare if needs_bare else None


def _feedback_case(size: int, rng: np.random.Generator):
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    q0 = ep.robot_spec("two_link_vsa").start_configuration
    members, rows = [], []
    for _ in range(size):
        qref = control.FilteredSteps(q0, [0.2], [q0 + 0.1], bandwidth=8.0, order=5)
        qref = qref + control.Sinusoid(rng.uniform(0.02, 0.08, 2), 0.5)
        sref = control.Constant(rng.uniform(15.0, 25.0, 2)) + control.Sinusoid([4.0, 4.0], 0.5)
        gains = control.FeedbackGains.from_poles(
            2, -rng.uniform(8, 12, 4), -rng.uniform(15, 25, 2)
        )
        law = control.FeedbackLinearization(robot, qref, sref, gains)
        x = law.reference_state(0.6)
        x[2:4] += 0.05
        members.append(law)
        rows.append(robot.measure(x, link=True))
    m = ep.Measurement(
        *(np.array([getattr(r, k) for r in rows]) for k in ("theta", "dtheta", "q", "dq"))
    )
    model, data = robot.arm.model, robot.arm.model.createData()
    x0 = members[0].state_from_measurement(rows[0])
    q, v = x0[:2].copy(), x0[2:4].copy()
    a = np.ones(2)

    def bare() -> None:
        pin.aba(model, data, q, v, a)
        pin.computeRNEADerivatives(model, data, q, v, a)
        pin.aba(model, data, q, v, a)

    return members, m, (members[0], rows[0]), bare


def bench(repeats: int, seconds: float) -> dict[str, Any]:
    rng = np.random.default_rng(3)
    cases: dict[str, Callable[[int], Any]] = {
        "JointPD constant (dexter)": lambda B: _elastic_case("JointPD", "constant", B, rng),
        "JointPD online (dexter)": lambda B: _elastic_case("JointPD", "online", B, rng),
        "CartesianCompliance online (dexter)": lambda B: _elastic_case(
            "CartesianCompliance", "online", B, rng
        ),
        "FeedbackLinearization (two_link_vsa)": lambda B: _feedback_case(B, rng),
    }
    t = 0.6
    out: dict[str, Any] = {}
    for name, make in cases.items():
        out[name] = {}
        for size in SIZES:
            members, m, (law, row), bare = make(size)
            batch = control.ControllerBatch(members)
            u = batch(t, m)
            assert np.array_equal(u[0], law(t, row)), name  # the rows are the members' own
            assert np.array_equal(law(t, m)[0], law(t, row)), name  # one law, batched
            kernels: dict[str, tuple[Callable[..., Any], tuple[Any, ...], int]] = {
                "batch": (batch, (t, m), size),
                "as is": (law, (t, m), size),
                "scalar": (law, (t, row), 1),
            }
            if bare is not None:
                kernels["bare"] = (bare, (), 1)
            calls = {k: _calls(fn, args, seconds) for k, (fn, args, _) in kernels.items()}
            us: dict[str, list[float]] = {k: [] for k in kernels}
            for r in range(repeats):
                for k in rotated(list(kernels), r):
                    fn, args, per = kernels[k]
                    us[k].append(1e6 * loop_seconds(fn, args, calls[k]) / calls[k] / per)
            row_out = {k: statistics.median(v) for k, v in us.items()}
            row_out["as_is_over_batch"] = statistics.median(
                a / b for a, b in zip(us["as is"], us["batch"], strict=True)
            )
            row_out["batch_over_scalar"] = statistics.median(
                b / s for b, s in zip(us["batch"], us["scalar"], strict=True)
            )
            if "bare" in us:
                row_out["batch_over_bare"] = statistics.median(
                    b / s for b, s in zip(us["batch"], us["bare"], strict=True)
                )
                row_out["scalar_over_bare"] = statistics.median(
                    b / s for b, s in zip(us["scalar"], us["bare"], strict=True)
                )
            out[name][str(size)] = row_out
    return out


def bench_simulate(rounds: int, t_final: float, size: int = 256) -> dict[str, Any]:
    """Dexter-s/s of simulate_batch with one law as is and with ControllerBatch, interleaved."""
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = np.asarray(ep.robot_spec("dexter").start_configuration, dtype=float)
    rng = np.random.default_rng(7)
    n = robot.n
    x0 = np.array([robot.rest_state(q0 + 0.05 * rng.standard_normal(n)) for _ in range(size)])
    law = control.JointPD(robot, q0 + 0.1, np.full(n, 400.0), np.full(n, 20.0))
    members = [
        control.JointPD(robot, q0 + 0.1 * rng.standard_normal(n), law.K_P, law.K_D)
        for _ in range(size)
    ]
    cases: dict[str, Any] = {
        "one JointPD given as is": law,
        "ControllerBatch([law] * B)": control.ControllerBatch([law] * size),
        "ControllerBatch(members)": control.ControllerBatch(members),
    }
    walls: dict[str, list[float]] = {k: [] for k in cases}
    for r in range(rounds):
        for k in rotated(list(cases), r):
            start = time.perf_counter()
            ep.simulate_batch(robot, cases[k], x0, t_final, 1e-3)
            walls[k].append(time.perf_counter() - start)
    base = walls["ControllerBatch([law] * B)"]
    out: dict[str, Any] = {"members": size, "t_final": t_final}
    for k, w in walls.items():
        out[k] = {
            "dexter_s_per_wall_s": size * t_final / statistics.median(w),
            "best": size * t_final / min(w),
            "over_batch": statistics.median(a / b for a, b in zip(base, w, strict=True)),
        }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    repeats, seconds = (3, 0.01) if args.quick else (5, 0.08)
    info = meta(args.quick, repeats=repeats, threads=control.ControllerBatch([print]).threads)
    results = bench(repeats, seconds)
    print("Batched controller step: µs per member (median of rounds)")
    head = (
        f"{'law':<38} {'B':>4} {'batch':>8} {'as is':>8} {'scalar':>8} {'bare':>7}"
        f" {'batch/scalar':>13} {'batch/bare':>11}"
    )
    print(head)
    print("-" * len(head))
    for name, by_size in results.items():
        for size, r in by_size.items():
            bare = f"{r['bare']:>7.2f}" if "bare" in r else f"{'-':>7}"
            ratio = f"{r['batch_over_bare']:>10.2f}x" if "bare" in r else f"{'-':>11}"
            print(
                f"{name:<38} {size:>4} {r['batch']:>8.2f} {r['as is']:>8.2f} {r['scalar']:>8.2f}"
                f" {bare} "
                f"{r['batch_over_scalar']:>12.2f}x {ratio}"
            )
    sim = bench_simulate(3, 0.1 if args.quick else 1.0)
    print()
    print(
        f"ep.simulate_batch, Dexter under JointPD at 1 kHz, B = {sim['members']}, "
        f"T = {sim['t_final']} s: Dexter-s/s (median of rounds, best)"
    )
    for k in ("one JointPD given as is", "ControllerBatch([law] * B)", "ControllerBatch(members)"):
        r = sim[k]
        ok = "ok" if r["over_batch"] >= 0.9 else "MISSED"
        mark = f"  {r['over_batch']:.2f}x the batch, target >= 0.9: {ok}" if "as is" in k else ""
        print(f"  {k:<28} {r['dexter_s_per_wall_s']:>7.1f} {r['best']:>7.1f}{mark}")
    write_json(args.json, {"meta": info, "batch_controllers": results, "simulate_batch": sim})
    return 0


if __name__ == "__main__":
    sys.exit(main())
