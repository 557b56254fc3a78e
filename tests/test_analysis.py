"""Equilibrium uniqueness, gravity bound, Lyapunov rate and force accommodation (Zollo §§3-4)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import elastic_pin as ep
from elastic_pin import analysis, control

ONE_LINK = Path(__file__).parent / "data" / "one_link.urdf"


def undamped(name: str) -> ep.ElasticJointRobot:
    robot = ep.load_robot(name)
    assert isinstance(robot, ep.ElasticJointRobot)
    return ep.ElasticJointRobot(robot.arm, robot.joint_stiffness, robot.motor_inertia)


# -- property P3 -------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["two_link", "dexter", "panda", "ur5", str(ONE_LINK)])
def test_certified_gravity_bound_is_never_below_sampled(name: str) -> None:
    arm = ep.load_arm(name)
    bound = analysis.gravity_lipschitz(arm, samples=300)
    assert bound.sampled > 0.0
    assert bound.certified >= bound.sampled * (1 - 1e-12)


def test_gravity_bound_of_a_pendulum_is_m_g_l_over_2() -> None:
    # g(q) = m g₀ (l/2) cos q, so ∂g/∂q = −m g₀ (l/2) sin q and α = m g₀ l/2 exactly.
    bound = analysis.gravity_lipschitz(ep.load_arm(ONE_LINK), samples=2000)
    assert bound.certified == pytest.approx(1.0 * 9.81 * 0.25, rel=1e-12)
    assert bound.sampled == pytest.approx(1.0 * 9.81 * 0.25, rel=1e-5)


# -- uniqueness of the equilibrium ---------------------------------------------------------------
def two_link_compliance(gravity: str, KP: float = 3000.0) -> control.CartesianCompliance:
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    q_d = np.array([-0.37, 1.67])
    return control.CartesianCompliance(
        robot, robot.arm.tool_pose(q_d)[[0, 2]], KP, 5.0, q_d=q_d, gravity=gravity
    )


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
    assert isinstance(robot, ep.ElasticJointRobot)
    q_d = ep.robot_spec("dexter").start_configuration
    law = control.CartesianCompliance(robot, robot.arm.tool_pose(q_d), 1e4, 1.0, q_d=q_d)
    margin = analysis.uniqueness_margin(robot, law)
    assert margin.redundant
    assert margin.lambda_min == pytest.approx(0.0, abs=1e-6)
    assert margin.margin < 0.0
    assert "null" in margin.note and "cannot hold" in margin.note


# -- Lyapunov function -------------------------------------------------------------------------
def closed_loop(robot: ep.ElasticJointRobot, law, x0: np.ndarray, t_final: float, n: int):
    """The continuous-time closed loop of the theorem (no sampling), integrated tightly."""

    def f(t: float, x: np.ndarray) -> np.ndarray:
        return robot.dynamics(x, law(t, robot.measure(x)))

    t = np.linspace(0.0, t_final, n)
    sol = solve_ivp(f, (0.0, t_final), x0, t_eval=t, method="DOP853", rtol=1e-11, atol=1e-12)
    assert sol.success
    return t, sol.y.T, f


@pytest.mark.parametrize("gravity", ["constant", "online"])
@pytest.mark.parametrize("kind", ["cartesian", "joint"])
def test_lyapunov_rate_is_minus_motor_damping(gravity: str, kind: str) -> None:
    robot = undamped("two_link")
    q_d = np.array([-0.37, 1.67])
    if kind == "cartesian":
        law = control.CartesianCompliance(
            robot, robot.arm.tool_pose(q_d)[[0, 2]], 3000.0, [3.0, 1.0], q_d=q_d, gravity=gravity
        )
    else:
        law = control.JointPD(robot, q_d, [300.0, 200.0], [3.0, 1.0], gravity=gravity)
    assert analysis.lyapunov(law, robot.rest_state(q_d)) == pytest.approx(0.0, abs=1e-12)
    x0 = robot.rest_state(q_d + np.array([0.3, -0.4]))
    t, xs, f = closed_loop(robot, law, x0, 1.5, 3001)
    V = np.array([analysis.lyapunov(law, x) for x in xs])
    assert V[0] > 0.1
    # Non-increasing, up to the integrator's error (rtol 1e-11 on states of size ~1).
    assert np.all(np.diff(V) < 1e-8)
    assert V[-1] < 0.5 * V[0]
    # dV/dt = ∇V·f against −θ̇ᵀK_Dθ̇ at every sample (V differentiated along f by central
    # differences, h = 1e-7: error ~1e-7 relative to the rate's scale).
    h = 1e-7
    for tk, x in zip(t[::100], xs[::100], strict=True):
        dx = f(tk, x)
        rate = (analysis.lyapunov(law, x + h * dx) - analysis.lyapunov(law, x - h * dx)) / (2 * h)
        dtheta = x[6:8]
        expected = -float(dtheta @ law.K_D @ dtheta)
        assert rate == pytest.approx(expected, abs=1e-6 * max(1.0, abs(expected)))
    # And the sampled trajectory's own V(t) has that slope (central differences in time,
    # error ~Δt²·|V'''| ≈ 1e-5 · 1e2).
    dt = t[1] - t[0]
    slope = (V[2:] - V[:-2]) / (2 * dt)
    expected = -np.einsum("ij,jk,ik->i", xs[1:-1, 6:8], law.K_D, xs[1:-1, 6:8])
    assert np.max(np.abs(slope - expected)) < 1e-2 * max(1.0, np.max(np.abs(expected)))


def test_lyapunov_refuses_static_estimate_law() -> None:
    robot = undamped("two_link")
    law = control.JointPD(robot, [0.1, 0.2], 100.0, 1.0, gravity="static")
    with pytest.raises(ep.InvalidArgument, match="static"):
        analysis.lyapunov(law, robot.rest_state([0.1, 0.2]))


def test_constant_compensation_is_unstable_on_redundant_dexter() -> None:
    """The README's finding: on the 8-joint arm the law of eq. 6 leaves the self-motion under
    uncompensated gravity (unstable, Re λ ≈ +0.9 1/s), the law of eq. 26 does not (≈ 0)."""
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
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
