"""The Lyapunov function and its rate (elastic_pin/analysis/lyapunov_function.py, Zollo eqs. 18-22,
34-36)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import elastic_pin as ep
from elastic_pin import analysis, control


def undamped(name: str) -> ep.ElasticJointRobot:
    robot = ep.load_robot(name)
    return ep.ElasticJointRobot(robot.arm, robot.joint_stiffness, robot.motor_inertia)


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
