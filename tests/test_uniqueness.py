"""The uniqueness condition λ_min(K̄) > α (elastic_pin/analysis/uniqueness.py, Zollo eqs.
15-17): when it holds there is one equilibrium, when it fails there may be several."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import two_link_compliance
from scipy.optimize import brentq, root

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


def _brute_force_equilibria(law: control.CartesianCompliance, per_axis: int) -> list[np.ndarray]:
    """Newton (scipy hybr) from every point of a per_axis² grid in [−π, π]², roots deduplicated:
    independent of find_equilibria's random starts."""
    robot = law.robot
    zero = np.zeros(2)

    def residual(q: np.ndarray) -> np.ndarray:
        theta = robot.rest_motor_position(q)
        u = np.asarray(law(0.0, ep.Measurement(theta=theta, dtheta=zero)))
        return u - robot.rest_torque(q)

    grid = np.linspace(-np.pi, np.pi, per_axis, endpoint=False) + np.pi / per_axis
    roots: list[np.ndarray] = []
    for a in grid:
        for b in grid:
            sol = root(residual, [a, b], method="hybr", tol=1e-13)
            q = (np.asarray(sol.x) + np.pi) % (2 * np.pi) - np.pi
            if np.max(np.abs(residual(q))) < 1e-9 and not any(
                np.max(np.abs(q - p)) < 1e-6 for p in roots
            ):
                roots.append(q)
    return roots


def test_positive_margin_of_the_cartesian_law_is_only_local() -> None:
    """Margin +108 on two_link with the Cartesian law, yet six equilibria in [−π, π]², two of
    them stable: q_d and the other elbow branch (uniqueness_margin's docstring).

    The brute-force grid search stands in for a certified search (analysis.certify_equilibria,
    written separately); find_equilibria must find the same six."""
    law = two_link_compliance("constant")
    margin = analysis.uniqueness_margin(law.robot, law)
    assert margin.margin == pytest.approx(108.12, abs=0.01)
    assert margin.scope == "local"
    roots = _brute_force_equilibria(law, 40)
    assert len(roots) == 6
    stable = []
    for q in roots:
        eig = analysis.closed_loop_eigenvalues(law.robot, law, law.robot.rest_state(q))
        if eig.real.max() < 0:
            stable.append(q)
    assert len(stable) == 2
    assert any(np.allclose(q, law.q_d, atol=1e-9) for q in stable)
    other = next(q for q in stable if not np.allclose(q, law.q_d, atol=1e-9))
    assert other[1] < 0 < law.q_d[1]  # the other elbow branch
    eqs = analysis.find_equilibria(law.robot, law, starts=200)
    assert len(eqs) == 6
    for q in roots:
        assert any(np.max(np.abs(e.q - q)) < 1e-8 for e in eqs)


def test_positive_margin_of_a_joint_space_law_is_global() -> None:
    law = two_link_compliance("constant")
    pd = control.JointPD(law.robot, q_d=law.q_d, K_P=300.0, K_D=5.0, gravity="online")
    margin = analysis.uniqueness_margin(pd.robot, pd)
    assert margin.scope == "global" and margin.margin > 0
    eqs = analysis.find_equilibria(pd.robot, pd, lower=[-6.0, -6.0], upper=[6.0, 6.0], starts=60)
    assert len(eqs) == 1 and np.allclose(eqs[0].q, pd.q_d, atol=1e-9)


def test_a_box_bound_proves_the_on_line_law_unique_only_near_q_d() -> None:
    # With a box's α the mean-value argument bounds g(θ̃) − g(q_d) only while θ̃ stays in the
    # box, which q in the box does not guarantee: on-line compensation gets "local"; constant
    # compensation (no θ̃ in the argument) keeps "in that box", read as "global".
    robot = ep.load_robot("two_link")
    q_d = np.array([0.3, 0.5])
    box = analysis.box_gravity_bound(robot.arm, q_d - 0.2, q_d + 0.2, max_cells=64, samples=10)
    whole = analysis.certified_gravity_bound(robot.arm)
    assert box.certified < whole
    online = control.JointPD(robot, q_d, 30.0, 5.0, gravity="online")
    constant = control.JointPD(robot, q_d, 30.0, 5.0, gravity="constant")
    assert analysis.uniqueness_margin(robot, online).scope == "global"
    assert analysis.uniqueness_margin(robot, online, alpha=box.certified).scope == "local"
    assert analysis.uniqueness_margin(robot, online, alpha=whole).scope == "global"
    assert analysis.uniqueness_margin(robot, constant, alpha=box.certified).scope == "global"
