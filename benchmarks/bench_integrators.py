"""RK4 against the exponential integrator: ABA calls, accuracy, energy and wall time per second.

Two free-motion runs at 1 ms control periods, zero torque, ``joint_limits="ignore"``:

- ``two_link`` SEA, undamped (K = 800, 500 N·m/rad; B = 0.02, 0.015 kg·m²), released with the
  motors 0.1 rad ahead of the links, 2 s (the setup of ``bench_accuracy.py``);
- ``dexter`` (bundled, Zollo Table 1 stiffness, its damping) falling from its rest state
  without the holding torque, 1 s (the setup of ``bench_dynamics.py``'s accuracy column).

Per method: steps per control period, right-hand sides (ABA calls) per simulated second, the
largest link-position error against DOP853 at rtol 1e-13, atol 1e-14, the largest energy error
against the reference's energy at the same samples (Dexter is damped, so its energy is not
constant), and the wall time per simulated second, also as a ratio to that many bare
``pin.aba`` calls on the same arm timed in the same rounds (the rounds rotate the order of the
runs; the value is the median over rounds, the JSON keeps the fastest round too).

Run: ``python benchmarks/bench_integrators.py [--quick] [--json PATH]``.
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
from _timing import calls_for, loop_seconds, meta, parse_args, rotated, write_json

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "integrators.json"
DT = 1e-3
#: (label, method, ABA calls per step) of the rows.
METHODS: list[tuple[str, object, int]] = [
    ("rk4 (0.5)", ep.RK4(), 4),
    ("rk4, step_ratio=1.1", ep.RK4(step_ratio=1.1), 4),
    ("exponential, 0.4", ep.Exponential(step_ratio=0.4), 5),
    ("exponential (0.8)", ep.Exponential(), 5),
    ("exponential, 1.6 (method='auto')", ep.Exponential(step_ratio=1.6), 5),
    ("exponential, 2.5", ep.Exponential(step_ratio=2.5), 5),
    ("exponential krogstad (0.8)", ep.Exponential(scheme="krogstad"), 4),
    ("exponential krogstad, 1.6", ep.Exponential(step_ratio=1.6, scheme="krogstad"), 4),
]


def cases() -> list[tuple[str, ep.ElasticJointRobot, np.ndarray, float]]:
    """(name, robot, start state, simulated time [s]) of the two runs."""
    arm = ep.load_arm("two_link")
    sea = ep.ElasticJointRobot(arm, stiffness=[800.0, 500.0], motor_inertia=[0.02, 0.015])
    q0 = ep.robot_spec("two_link").start_configuration
    dexter = ep.load_robot("dexter")
    assert isinstance(dexter, ep.ElasticJointRobot)
    x_dexter = dexter.rest_state(ep.robot_spec("dexter").start_configuration)
    return [
        ("two_link SEA", sea, sea.state(q0, theta=q0 + 0.1), 2.0),
        ("dexter", dexter, x_dexter, 1.0),
    ]


def _run(robot: ep.ElasticJointRobot, x0: np.ndarray, t: float, method: object) -> Any:
    start = time.perf_counter()
    res = ep.simulate(robot, None, x0, t, DT, method=method, joint_limits="ignore")  # type: ignore[arg-type]
    return time.perf_counter() - start, res


def measure(quick: bool) -> dict[str, Any]:
    """Every row's numbers (see the module docstring)."""
    rounds = 1 if quick else 5
    out: dict[str, Any] = {}
    for name, robot, x0, t_final in cases():
        t = 0.2 if quick else t_final
        exact = ep.Adaptive(rtol=1e-13, atol=1e-14)
        ref = ep.simulate(robot, None, x0, t, DT, method=exact, joint_limits="ignore")
        e_ref = np.array([robot.energy(x) for x in ref.x])
        n = robot.n
        q = np.ascontiguousarray(x0[:n]).copy()
        v = np.full(n, 0.1)
        tau = np.ascontiguousarray(robot.linear_part()[n : 2 * n] @ x0)
        model, data = robot.arm.model, robot.arm.data
        kernel = (pin.aba, (model, data, q, v, tau))
        aba_calls = calls_for(kernel, 0.05)
        walls: dict[str, list[float]] = {label: [] for label, _, _ in METHODS}
        aba_us: list[float] = []
        rows: dict[str, dict[str, Any]] = {}
        for label, method, per_step in METHODS:  # the accuracy (and a warm-up)
            _, res = _run(robot, x0, t, method)
            steps = round(DT / res.step)
            e = np.array([robot.energy(x) for x in res.x])
            rows[label] = {
                "steps_per_period": steps,
                "rhs_per_s": per_step * steps / DT,
                "position_error_rad": float(np.abs(res.q - ref.q).max()),
                "energy_error_J": float(np.abs(e - e_ref).max()),
            }
        for r in range(rounds):
            for label, method, _ in rotated(METHODS, r):
                wall, _ = _run(robot, x0, t, method)
                walls[label].append(wall / t)
            aba_us.append(1e6 * loop_seconds(*kernel, aba_calls) / aba_calls)
        aba = statistics.median(aba_us)
        for label, row in rows.items():
            per_s = statistics.median(walls[label])
            row["wall_ms_per_s"] = 1e3 * per_s
            row["wall_ms_per_s_min"] = 1e3 * min(walls[label])
            row["wall_over_bare_aba"] = per_s / (row["rhs_per_s"] * aba * 1e-6)
        out[name] = {
            "t_final": t,
            "omega_max": robot.highest_frequency(x0),
            "omega_link": ep.simulation.stepping.exponential.link_frequency(robot, x0),
            "elastic_energy_J": robot.elastic_potential(x0),
            "aba_us": aba,
            "rows": rows,
        }
    return out


def main(argv: Sequence[str] | None = None) -> None:
    """Measure, print the table, write the JSON."""
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    results = measure(args.quick)
    print(
        "| robot | method | steps/ms | RHS/s | max link error | max energy error "
        "| wall/s | wall / bare ABA |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, case in results.items():
        for label, row in case["rows"].items():
            print(
                f"| {name} | {label} | {row['steps_per_period']} | {row['rhs_per_s']:.0f} "
                f"| {row['position_error_rad']:.1e} rad | {row['energy_error_J']:.1e} J "
                f"| {row['wall_ms_per_s']:.0f} ms | {row['wall_over_bare_aba']:.2f} |"
            )
    for name, case in results.items():
        print(
            f"{name}: {case['t_final']:g} s, ω_max {case['omega_max']:.0f} rad/s, ω_L "
            f"{case['omega_link']:.0f} rad/s, elastic energy at the start "
            f"{case['elastic_energy_J']:.3g} J, bare pin.aba {case['aba_us']:.2f} µs"
        )
    write_json(args.json, {"meta": meta(args.quick), "results": results})


if __name__ == "__main__":
    main()
