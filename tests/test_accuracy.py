"""The README's accuracy table is what the integrators give (benchmarks/bench_accuracy.py).

Each row's position error and energy drift are recomputed and compared with the printed values,
which carry two significant digits: they agree within 6 % (half a unit of the second digit is
at most 5 % of the value, plus rounding of the reference itself). A change that makes the
default less accurate (or more) fails here until the README says so.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import elastic_pin as ep

README = Path(__file__).resolve().parent.parent / "README.md"
ROWS = {
    '`"auto"` (default: exponential)': {},
    "`rk4`": {"method": "rk4"},
    "`rk4`, `max_step=5e-4`": {"method": ep.RK4(max_step=5e-4)},
    "`rk4`, `max_step=2e-4`": {"method": ep.RK4(max_step=2e-4)},
    "`rk4`, `max_step=1e-4`": {"method": ep.RK4(max_step=1e-4)},
    '`method="adaptive"`': {"method": "adaptive"},
}


def printed_rows() -> dict[str, tuple[float, float]]:
    section = README.read_text().split("### Accuracy of the default integrator")[1]
    rows = {}
    for line in section.splitlines():
        m = re.match(r"\| (.+?) \| .+? \| ([0-9.e+-]+) rad \| ([0-9.e+-]+) \|$", line)
        if m:
            rows[m.group(1)] = (float(m.group(2)), float(m.group(3)))
    return rows


@pytest.mark.skipif(not README.is_file(), reason="README.md is not beside the tests")
def test_the_readme_accuracy_table_is_current() -> None:
    printed = printed_rows()
    assert set(printed) == set(ROWS)
    arm = ep.load_arm("two_link")
    robot = ep.ElasticJointRobot(arm, stiffness=[800.0, 500.0], motor_inertia=[0.02, 0.015])
    q0 = ep.robot_spec("two_link").start_configuration
    x0 = robot.state(q0, theta=q0 + 0.1)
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
    e0, elastic0 = robot.energy(x0), robot.elastic_potential(x0)
    assert elastic0 == pytest.approx(6.5, rel=1e-3)
    for label, options in ROWS.items():
        result = ep.simulate(
            robot,
            None,
            x0,
            2.0,
            joint_limits="ignore",
            **options,  # type: ignore[arg-type]
        )
        error = float(np.abs(result.q - reference.q).max())
        drift = float(np.abs(result.energy - e0).max() / elastic0)
        assert error == pytest.approx(printed[label][0], rel=0.06), label
        assert drift == pytest.approx(printed[label][1], rel=0.06), label
