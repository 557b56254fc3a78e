"""Sharper equilibrium conditions (elastic_pin/analysis/conditions.py, gravity_bound.py's box
bound, lyapunov_function.py's Hessian; Zollo et al. 2005 eqs. 14-21, Tomei 1991)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import two_link_compliance

import elastic_pin as ep
from elastic_pin import analysis, control

ONE_LINK = Path(__file__).parent / "data" / "one_link.urdf"
KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]


@pytest.fixture(scope="module")
def dexter_q_d() -> np.ndarray:
    """q_d of Zollo §5: the end of the planned path to x_d (as the zollo_dexter demo)."""
    robot = ep.load_robot("dexter")
    q0 = ep.robot_spec("dexter").start_configuration
    path = control.QuinticLine(robot.arm.tool_pose(q0), _X_D, 10.0)
    return control.track_path(robot.arm, path, np.linspace(0, 10, 101), q0)[-1]


_X_D = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])


def _dexter_law(gravity: str, q_d: np.ndarray) -> control.CartesianCompliance:
    robot = ep.load_robot("dexter")
    KP = [120] * 3 + [12] * 3 if gravity == "constant" else [330] * 3 + [12] * 3
    return control.CartesianCompliance(robot, _X_D, KP, KD, q_d=q_d, gravity=gravity)


def test_joint_space_margin_proves_what_eq_16_cannot() -> None:
    """Pendulum, K = 10, K_P = 4 N·m/rad, α = m g₀ l/2 = 2.4525: λ_min(K̄) = 1.80 < α, but
    K_s = K K_P/(K + K_P) = 2.857 > α, and a sign scan of the rest equation over six turns
    finds one root only."""
    arm = ep.load_arm(ONE_LINK)
    robot = ep.ElasticJointRobot(arm, stiffness=10.0, motor_inertia=0.01, motor_damping=0.05)
    law = control.JointPD(robot, q_d=[0.3], K_P=4.0, K_D=0.2, gravity="constant")
    zollo = analysis.uniqueness_margin(robot, law)
    assert zollo.lambda_min == pytest.approx((24 - np.sqrt(416)) / 2, rel=1e-12)
    assert zollo.margin < 0
    sharp = analysis.joint_space_margin(robot, law)
    assert sharp.lambda_min == pytest.approx(40 / 14, rel=1e-12)
    assert sharp.alpha == pytest.approx(9.81 * 0.25, rel=1e-12)
    assert sharp.margin > 0
    q = np.linspace(-3 * np.pi, 3 * np.pi, 6001)
    g = np.array([arm.gravity([x])[0] for x in q])
    g_d = arm.gravity([0.3])[0]
    residual = 4.0 * (0.3 - (q + (g - g_d) / 10.0)) + g_d - g  # K_P(q_d − θ̃) + g(q_d) − g(q)
    assert np.count_nonzero(np.diff(np.sign(residual))) == 1
    # A softer gain breaks the condition.
    soft = control.JointPD(robot, q_d=[0.3], K_P=1.0, K_D=0.2, gravity="constant")
    assert analysis.joint_space_margin(robot, soft).margin < 0


def test_joint_space_margin_is_never_below_zollo_and_checks_the_law() -> None:
    law = two_link_compliance("constant")
    robot = law.robot
    pd = control.JointPD(robot, q_d=law.q_d, K_P=[300.0, 90.0], K_D=5.0)
    K, KP = robot.joint_stiffness, np.array([300.0, 90.0])
    sharp = analysis.joint_space_margin(robot, pd)
    assert np.allclose(np.diag(sharp.series_stiffness), K * KP / (K + KP), rtol=1e-12)
    assert sharp.lambda_min >= analysis.uniqueness_margin(robot, pd).lambda_min
    with pytest.raises(ep.InvalidArgument, match="joint-space"):
        analysis.joint_space_margin(robot, law)
    online = control.JointPD(robot, q_d=law.q_d, K_P=300.0, K_D=5.0, gravity="online")
    with pytest.raises(ep.InvalidArgument, match="constant"):
        analysis.joint_space_margin(robot, online)


@pytest.mark.parametrize("name", ["two_link", "dexter"])
def test_gravity_hessian_rate_bound_dominates_finite_differences(name: str) -> None:
    arm = ep.load_arm(name)
    T = analysis.gravity_hessian_rate_bounds(arm)
    rng = np.random.default_rng(3)
    h = 1e-6
    worst = 0.0
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, arm.nv)
        for j in range(arm.nv):
            e = np.zeros(arm.nv)
            e[j] = h
            dH = (arm.gravity_jacobian(q + e) - arm.gravity_jacobian(q - e)) / (2 * h)
            assert np.all(np.abs(dH) <= T[:, :, j] + 1e-6)
            worst = max(worst, float(np.max(np.abs(dH) / np.maximum(T[:, :, j], 1e-12))))
    assert worst > 0.3  # the bound is not vacuous


@pytest.mark.parametrize("name", ["two_link", "dexter"])
def test_box_gravity_bound_is_smaller_on_a_small_box_and_holds(name: str) -> None:
    law = two_link_compliance("constant") if name == "two_link" else None
    arm = ep.load_arm(name)
    q_c = law.q_d if law is not None else ep.robot_spec("dexter").start_configuration
    width = 0.2 if name == "two_link" else 0.05
    box = analysis.box_gravity_bound(arm, q_c - width, q_c + width, max_cells=256, samples=50)
    whole = analysis.certified_gravity_bound(arm)
    assert box.sampled <= box.certified < 0.5 * whole
    rng = np.random.default_rng(5)
    for _ in range(300):
        H = arm.gravity_jacobian(q_c + rng.uniform(-width, width, arm.nv))
        assert np.linalg.norm(H, 2) <= box.certified
    if law is not None:
        # The margin over the box is larger than over the whole space (by 12.8 − 4.3).
        local = analysis.uniqueness_margin(law.robot, law, alpha=box.certified)
        assert local.margin > analysis.uniqueness_margin(law.robot, law).margin + 8.0


def test_null_space_criterion_predicts_the_eq_6_self_motion_instability(
    dexter_q_d: np.ndarray,
) -> None:
    """NᵀGN of Dexter at q_d has eigenvalues [−6.549, +2.732]: eq. 6 leaves one self-motion
    unstable, exactly one closed-loop eigenvalue in the right half-plane (≈ +0.94 1/s)."""
    law = _dexter_law("constant", dexter_q_d)
    robot = law.robot
    ns = analysis.null_space_stiffness(robot, law)
    assert ns.basis.shape == (8, 2)
    assert np.allclose(ns.gravity_hessian, [-6.549, 2.732], atol=2e-3)
    assert ns.prediction == "unstable"
    eig = analysis.closed_loop_eigenvalues(robot, law, robot.rest_state(law.q_d))
    assert np.count_nonzero(eig.real > 1e-6) == np.count_nonzero(ns.stiffness < 0) == 1
    assert eig.real.max() == pytest.approx(0.943, abs=0.01)
    online = _dexter_law("online", dexter_q_d)
    assert analysis.null_space_stiffness(robot, online).prediction == "marginal"


def test_locking_the_trunk_removes_the_predicted_instability(dexter_q_d: np.ndarray) -> None:
    full = ep.load_robot("dexter")
    arm6 = ep.load_arm("dexter", joints=[f"joint{i}" for i in range(3, 9)])
    s = slice(2, None)
    robot = ep.ElasticJointRobot(
        arm6,
        full.joint_stiffness[s],
        full.motor_inertia[s],
        full.motor_damping[s],
        full.link_damping[s],
    )
    q_d = dexter_q_d[s]
    law = control.CartesianCompliance(
        robot, arm6.tool_pose(q_d), [120] * 3 + [12] * 3, KD[2:], q_d=q_d, gravity="constant"
    )
    assert analysis.null_space_stiffness(robot, law).prediction == "no self-motion"
    assert analysis.lyapunov_hessian(law).min_eigenvalue == pytest.approx(0.674, abs=1e-3)
    # Eq. 16 is far from proving it (λ_min(K̄) = 1.20): α = 51.4 over all joint space, 9.1 over
    # the box q_d ± 0.05 rad, a margin larger on the box but still negative.
    whole = analysis.uniqueness_margin(robot, law)
    box = analysis.box_gravity_bound(arm6, q_d - 0.05, q_d + 0.05, max_cells=256, samples=50)
    on_box = analysis.uniqueness_margin(robot, law, alpha=box.certified)
    assert whole.lambda_min == pytest.approx(1.205, abs=1e-3)
    assert whole.margin == pytest.approx(-50.19, abs=0.01)
    assert on_box.margin == pytest.approx(-7.92, abs=0.01)
    eig = analysis.closed_loop_eigenvalues(robot, law, robot.rest_state(q_d))
    assert eig.real.max() == pytest.approx(-0.462, abs=0.01)


def test_lyapunov_hessian_matches_finite_differences_on_two_link() -> None:
    law = two_link_compliance("constant")
    robot = law.robot
    hess = analysis.lyapunov_hessian(law)
    x0 = robot.state(law.q_d, np.zeros(2), law.theta_d, np.zeros(2))
    h = 1e-4
    fd = np.zeros((8, 8))
    for i in range(8):
        for j in range(8):
            ei, ej = np.eye(8)[i] * h, np.eye(8)[j] * h
            v = [analysis.lyapunov(law, x0 + a + b) for a, b in ((ei, ej), (ei, -ej), (-ei, ej))]
            fd[i, j] = (v[0] - v[1] - v[2] + analysis.lyapunov(law, x0 - ei - ej)) / (4 * h * h)
    # Truncation ~h² × 4th derivatives and rounding ~1e-13 J / h²: 1e-4 of entries up to 1851.
    assert np.allclose(fd, hess.hessian, rtol=0, atol=1e-4)
    assert hess.positive_definite and hess.min_eigenvalue == pytest.approx(121.09, abs=0.01)


def test_lyapunov_hessian_is_indefinite_on_dexter(dexter_q_d: np.ndarray) -> None:
    """V of eq. 18 is not positive definite at Dexter's q_d (−3.54), that of eq. 35 barely not
    (−0.0035): Zollo's eq. 21 assumes what only eq. 16 (m = n) would give."""
    low = {
        g: analysis.lyapunov_hessian(_dexter_law(g, dexter_q_d)) for g in ("constant", "online")
    }
    assert low["constant"].min_eigenvalue == pytest.approx(-3.5377, abs=1e-3)
    assert low["online"].min_eigenvalue == pytest.approx(-0.0035, abs=2e-4)
    assert not low["constant"].positive_definite and not low["online"].positive_definite
