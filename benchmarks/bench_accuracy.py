"""Accuracy of the simulator's integrators on an undamped series-elastic two-link arm.

The arm is the bundled ``two_link`` with K = (800, 500) N·m/rad, B = (0.02, 0.015) kg·m² and no
damping, released at rest from its start configuration with the motors 0.1 rad ahead of the
links (6.5 J in the springs). Each method simulates 2 s with no input; the table gives the
largest link-position error against DOP853 at rtol 1e-13, atol 1e-14 (the reference) and the
largest energy change relative to the elastic energy at release, the quantity that oscillates
between springs, links and motors. The README's accuracy table is this script's output
(``tests/test_accuracy.py`` checks that it stays so).

Run: ``python benchmarks/bench_accuracy.py``.
"""

from __future__ import annotations

import time

import numpy as np

import elastic_pin as ep

#: (label, simulate keywords) of the rows.
METHODS: list[tuple[str, dict[str, object]]] = [
    ("auto (default: exponential)", {}),
    ("rk4", {"method": "rk4"}),
    ("rk4, max_step=5e-4", {"method": ep.RK4(max_step=5e-4)}),
    ("rk4, max_step=2e-4", {"method": ep.RK4(max_step=2e-4)}),
    ("rk4, max_step=1e-4", {"method": ep.RK4(max_step=1e-4)}),
    ("adaptive (default tolerances)", {"method": "adaptive"}),
]


def sea_two_link() -> tuple[ep.ElasticJointRobot, np.ndarray]:
    """The undamped two-link SEA and its release state (motors 0.1 rad ahead)."""
    arm = ep.load_arm("two_link")
    robot = ep.ElasticJointRobot(arm, stiffness=[800.0, 500.0], motor_inertia=[0.02, 0.015])
    q0 = ep.robot_spec("two_link").start_configuration
    return robot, robot.state(q0, theta=q0 + 0.1)


def measure() -> list[dict[str, object]]:
    """One row per method: step [s], position error [rad], relative energy drift, wall time."""
    robot, x0 = sea_two_link()
    # The free swing passes the joint limits (±π): the table is the integrator's accuracy on
    # the smooth, conservative model, without the stops (which would dissipate energy).
    reference = ep.simulate(
        robot,
        None,
        x0,
        2.0,
        method=ep.Adaptive(rtol=1e-13, atol=1e-14),
        joint_limits="ignore",
    )
    e0 = robot.energy(x0)
    elastic0 = robot.elastic_potential(x0)
    rows = []
    for label, options in METHODS:
        start = time.perf_counter()
        result = ep.simulate(
            robot,
            None,
            x0,
            2.0,
            joint_limits="ignore",
            **options,  # type: ignore[arg-type]
        )
        wall = time.perf_counter() - start
        rows.append(
            {
                "method": label,
                "step_s": result.step,
                "position_error_rad": float(np.abs(result.q - reference.q).max()),
                "energy_drift": float(np.abs(result.energy - e0).max() / elastic0),
                "wall_s": wall,
            }
        )
    return rows


def main() -> None:
    print("| method | step | max position error | max energy drift | wall time |")
    print("|---|---|---|---|---|")
    for row in measure():
        step = "adaptive" if np.isnan(row["step_s"]) else f"{row['step_s'] * 1e3:.3g} ms"  # type: ignore[operator]
        print(
            f"| {row['method']} | {step} | {row['position_error_rad']:.1e} rad "
            f"| {row['energy_drift']:.1e} | {row['wall_s']:.2f} s |"
        )


if __name__ == "__main__":
    main()
