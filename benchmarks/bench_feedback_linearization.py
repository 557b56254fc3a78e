"""Cost of one feedback-linearization control step (Palli eqs. 23, 30-31) on 2 and 8 joints.

Run from the repository root::

    python benchmarks/bench_feedback_linearization.py            # full run (about 20 s)
    python benchmarks/bench_feedback_linearization.py --quick    # CI smoke run
    python benchmarks/bench_feedback_linearization.py --json out.json

Robots: the bundled ``two_link_vsa`` and the 8-joint antagonistic Dexter-like arm of
``bench_antagonistic.py``. The state is the law's reference state at t = 0.6 s (links and
motors moving, the references of the ``palli_two_link`` demo's kind: a filtered step plus a
sinusoid for the links, a sinusoid for the stiffness) with the link velocities perturbed.

Kernels, timed in the same rounds (see ``_timing.py``): ``step`` is the whole control step
``controller(t, measurement)`` (state from the measurement, Lie derivatives, references, the
outer law, Q⁻¹ joint by joint); ``lie`` the Lie derivatives and Q factors alone; ``rigid`` the
jerk/snap pass of the rigid arm (τ̇, τ̈ through ``pin.computeRNEADerivatives`` and the world-frame
recursion); ``aba`` one bare ``pin.aba`` on the same arm, for scale. Targets: step ≤ 50 µs for
two links, ≤ 200 µs for eight, and their ratio ≤ 5.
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
from bench_antagonistic import DEXTER_STIFFNESS, dexter_vsa

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "feedback_linearization.json"
TARGET_US = {"two_link_vsa": 50.0, "dexter_vsa": 200.0}
TARGET_RATIO = 5.0
T_EVAL = 0.6  # [s]


def _setup(robot: ep.AntagonisticRobot, q0: np.ndarray, stiffness: float) -> dict[str, Any]:
    n = robot.n
    qref = control.FilteredSteps(q0, [0.2], [q0 + 0.1], bandwidth=8.0, order=5) + control.Sinusoid(
        np.full(n, 0.05), 0.5
    )
    sref = control.Constant(np.full(n, stiffness)) + control.Sinusoid(
        np.full(n, 0.2 * stiffness), 0.5
    )
    law = control.FeedbackLinearization(robot, qref, sref)
    x = law.reference_state(T_EVAL)
    x[n : 2 * n] += 0.05
    m = robot.measure(x, link=True)
    u = law(T_EVAL, m)
    assert np.all(np.isfinite(u))
    outputs = law.outputs
    ho = outputs.dynamics
    lie = outputs.lie_derivatives(x)

    def rigid() -> None:
        ho.prepare(x[:n], x[n : 2 * n], lie.ddq)
        ho.second_derivative(lie.dddq)

    model, data = robot.arm.model, robot.arm.model.createData()
    q, v, tau = x[:n].copy(), x[n : 2 * n].copy(), np.ones(n)
    return {
        "step": (law, (T_EVAL, m)),
        "lie": (outputs.evaluate, (x,)),
        "rigid": (rigid, ()),
        "aba": (pin.aba, (model, data, q, v, tau)),
    }


def bench(repeats: int, seconds: float) -> dict[str, Any]:
    two = ep.load_robot("two_link_vsa")
    assert isinstance(two, ep.AntagonisticRobot)
    dexter = dexter_vsa()
    setups = {
        "two_link_vsa": _setup(two, ep.robot_spec("two_link_vsa").start_configuration, 20.0),
        "dexter_vsa": _setup(
            dexter, ep.robot_spec("dexter").start_configuration, DEXTER_STIFFNESS
        ),
    }
    kernels = {f"{robot} {k}": kern for robot, s in setups.items() for k, kern in s.items()}
    us = paired_us(kernels, repeats, seconds)
    out: dict[str, Any] = {}
    for robot in setups:
        out[robot] = {k: stats(us[f"{robot} {k}"]) for k in setups[robot]}
        out[robot]["step_over_aba"] = median_ratio(us[f"{robot} step"], us[f"{robot} aba"])
        out[robot]["target_us"] = TARGET_US[robot]
        out[robot]["meets_target"] = out[robot]["step"]["median"] <= TARGET_US[robot]
    ratio = median_ratio(us["dexter_vsa step"], us["two_link_vsa step"])
    out["ratio_8_over_2"] = {
        "step": ratio,
        "rigid": median_ratio(us["dexter_vsa rigid"], us["two_link_vsa rigid"]),
        "target": TARGET_RATIO,
        "meets_target": ratio <= TARGET_RATIO,
    }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    repeats, seconds = (3, 0.02) if args.quick else (7, 0.2)
    info = meta(args.quick, repeats=repeats)
    results = bench(repeats, seconds)
    print("Feedback linearization: µs per call (median of rounds)")
    head = f"{'robot':<13} {'step':>8} {'lie':>8} {'rigid':>8} {'aba':>6} {'step/aba':>9}  target"
    print(head)
    print("-" * len(head))
    for robot in ("two_link_vsa", "dexter_vsa"):
        r = results[robot]
        ok = "ok" if r["meets_target"] else "MISSED"
        print(
            f"{robot:<13} {r['step']['median']:>8.1f} {r['lie']['median']:>8.1f} "
            f"{r['rigid']['median']:>8.1f} {r['aba']['median']:>6.2f} {r['step_over_aba']:>8.0f}x"
            f"  <= {r['target_us']:.0f} µs {ok}"
        )
    ratio = results["ratio_8_over_2"]
    ok = "ok" if ratio["meets_target"] else "MISSED"
    print(
        f"\n8 joints / 2 joints: step {ratio['step']:.2f}x, rigid pass {ratio['rigid']:.2f}x"
        f"  (target step <= {TARGET_RATIO:.0f}x {ok})"
    )
    write_json(args.json, {"meta": info, "feedback_linearization": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
