"""Closed-loop equilibria and their stability (elastic_pin/analysis/equilibria.py, Zollo
eqs. 8-9, 27-28)."""

from __future__ import annotations

import numpy as np
from conftest import two_link_compliance

import elastic_pin as ep
from elastic_pin import analysis, control


def test_whole_joint_space_holds_the_other_elbow_branch_too() -> None:
    law = two_link_compliance("online")
    eqs = analysis.find_equilibria(law.robot, law, starts=120)
    tools = [law.robot.arm.tool_pose(e.q)[[0, 2]] for e in eqs]
    # The other elbow branch settles near x_d, off by a few mm: the bias K⁻¹g(q_d) of eq. 7
    # is q_d's, not that branch's (deflections ~K⁻¹g ≈ 0.02 rad on a 0.5 m link).
    near = [e for e, x in zip(eqs, tools, strict=True) if np.allclose(x, law.x_d, atol=1e-2)]
    assert len(near) == 2
    assert all(e.stable for e in near)
    assert np.allclose(tools[0], law.x_d, atol=1e-12)  # sorted: q_d itself first


def test_constant_compensation_is_unstable_on_redundant_dexter() -> None:
    """The README's finding: on the 8-joint arm the law of eq. 6 leaves the self-motion under
    uncompensated gravity (unstable, Re λ ≈ +0.9 1/s), the law of eq. 26 does not (≈ 0)."""
    robot = ep.load_robot("dexter")
    q0 = ep.robot_spec("dexter").start_configuration
    x_d = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])
    path = control.QuinticLine(robot.arm.tool_pose(q0), x_d, 10.0)
    q_d = control.track_path(robot.arm, path, np.linspace(0, 10, 101), q0)[-1]
    KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]
    rates = {}
    for gravity, KP in (("constant", [120] * 3 + [12] * 3), ("online", [330] * 3 + [12] * 3)):
        law = control.CartesianCompliance(robot, x_d, KP, KD, q_d=q_d, gravity=gravity)
        eig = analysis.closed_loop_eigenvalues(robot, law, robot.rest_state(q_d))
        rates[gravity] = float(eig.real.max())
    assert rates["constant"] > 0.5
    assert abs(rates["online"]) < 0.01
