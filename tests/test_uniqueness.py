"""The uniqueness condition λ_min(K̄) > α (elastic_pin/analysis/uniqueness.py, Zollo eqs.
15-17): when it holds there is one equilibrium, when it fails there may be several."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import two_link_compliance
from scipy.optimize import brentq

import elastic_pin as ep
from elastic_pin import analysis, control

ONE_LINK = Path(__file__).parent / "data" / "one_link.urdf"


@pytest.mark.parametrize("gravity", ["constant", "online"])
def test_positive_margin_gives_exactly_one_stable_equilibrium(gravity: str) -> None:
    law = two_link_compliance(gravity)
    margin = analysis.uniqueness_margin(law.robot, law)
    assert not margin.redundant
    assert margin.margin > 0.0
    # One inverse-kinematics branch (elbow q₂ > 0, away from the singular q₂ = 0, π): the
    # paper's uniqueness region.
    eqs = analysis.find_equilibria(
        law.robot, law, lower=[-np.pi, 0.1], upper=[np.pi, 3.0], starts=60
    )
    assert len(eqs) == 1
    assert np.allclose(eqs[0].q, law.q_d, atol=1e-9)
    assert eqs[0].stable and eqs[0].residual < 1e-9


def test_violated_condition_several_equilibria_all_found() -> None:
    """A pendulum with K = 1 N·m/rad < α = m g₀ l/2 ≈ 2.45 under the on-line joint PD.

    The equilibria solve one scalar equation f(q) = 0; bracketing every sign change of f on a
    fine grid finds all its roots independently of the multi-start solver.
    """
    arm = ep.load_arm(ONE_LINK)
    robot = ep.ElasticJointRobot(
        arm, stiffness=1.0, motor_inertia=0.01, motor_damping=0.05, link_damping=0.01
    )
    # With θ̃ = q + K⁻¹(g(q) − g(q_d)) far from q, f(q) = K_P(q_d − θ̃) + g(θ̃) − g(q)
    # winds several times through zero.
    law = control.JointPD(robot, q_d=[0.3], K_P=0.2, K_D=0.2, gravity="online")
    margin = analysis.uniqueness_margin(robot, law)
    assert margin.margin < 0.0

    def f(q: float) -> float:
        qv = np.array([q])
        theta = robot.rest_motor_position(qv)
        return float(
            law(0.0, ep.Measurement(theta=theta, dtheta=np.zeros(1)))[0] - robot.rest_torque(qv)[0]
        )

    grid = np.linspace(-np.pi, np.pi, 20000)  # no grid point falls on a root
    values = np.array([f(q) for q in grid])
    roots = [
        brentq(f, a, b, xtol=1e-14)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True)
        if fa * fb < 0
    ]
    assert len(roots) >= 3

    eqs = analysis.find_equilibria(robot, law, lower=[-np.pi], upper=[np.pi], starts=80)
    found = sorted(e.q[0] for e in eqs)
    assert np.allclose(found, sorted(roots), atol=1e-9)
    # The desired one is among them, and at least one other equilibrium is unstable.
    assert any(abs(q - 0.3) < 1e-9 for q in found)
    assert any(not e.stable for e in eqs)


def test_redundant_arm_margin_says_why() -> None:
    robot = ep.load_robot("dexter")
    q_d = ep.robot_spec("dexter").start_configuration
    law = control.CartesianCompliance(robot, robot.arm.tool_pose(q_d), 1e4, 1.0, q_d=q_d)
    margin = analysis.uniqueness_margin(robot, law)
    assert margin.redundant
    assert margin.lambda_min == pytest.approx(0.0, abs=1e-6)
    assert margin.margin < 0.0
    assert "null" in margin.note and "cannot hold" in margin.note


@pytest.mark.parametrize("alpha", [-1.0, float("nan"), "2", True])
def test_gravity_bound_argument_is_checked(alpha: object) -> None:
    law = two_link_compliance("constant")
    with pytest.raises(ep.InvalidArgument, match="`alpha`"):
        analysis.uniqueness_margin(law.robot, law, alpha=alpha)  # type: ignore[arg-type]


@pytest.mark.parametrize("starts", [-5, 2.5, True, "10"])
def test_number_of_starts_is_checked(starts: object) -> None:
    law = two_link_compliance("constant")
    with pytest.raises(ep.InvalidArgument, match="`starts` must be an integer >= 0"):
        analysis.find_equilibria(
            law.robot,
            law,
            lower=[-np.pi, 0.1],
            upper=[np.pi, 3.0],
            starts=starts,  # type: ignore[arg-type]
        )
