"""Certified equilibria of the Cartesian law with roll-pitch-yaw task rows: enclosures of the
tool rotation, the angles, the rate map and the angular curvature, the residual against the
law, and the branch and bound on ur5 (6 joints) and Dexter (8 joints, self-motion)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import analysis, control
from elastic_pin.analysis.equilibrium_residual import law_residual
from elastic_pin.analysis.intervals import Interval, matmul
from elastic_pin.analysis.orientation_enclosure import rate_map, rpy_angles
from elastic_pin.analysis.tool_enclosure import ToolEnclosure
from elastic_pin.arm import rpy_rate_map

UR5_Q_D = np.array([0.3, -1.2, 1.4, -0.8, 1.1, 0.4])
DEXTER_Q_D = np.array([0.1, 0.2, -0.3, 0.5, 0.2, 0.4, -0.3, 0.2])


def _ur5() -> ep.ElasticJointRobot:
    return ep.ElasticJointRobot(ep.load_arm("ur5"), stiffness=2000.0, motor_inertia=0.05)


def _dexter() -> ep.ElasticJointRobot:
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot


def _law(
    robot: ep.ElasticJointRobot, q_d: np.ndarray, gravity: str
) -> control.CartesianCompliance:
    K_P = np.diag([3000.0] * 3 + [300.0] * 3)
    pose = robot.arm.tool_pose(q_d)
    return control.CartesianCompliance(robot, pose, K_P, 20.0, q_d=q_d, gravity=gravity)


@pytest.mark.parametrize("name", ["ur5", "dexter"])
def test_rotation_angles_and_rate_map_enclosures_contain_pinocchio(name: str) -> None:
    arm = ep.load_arm(name) if name == "ur5" else ep.load_robot(name).arm
    enclosure = ToolEnclosure(arm.model, arm.tool_frame_id)
    rng = np.random.default_rng(12)
    n = enclosure.n
    centres = rng.uniform(-2.0, 2.0, (40, n))
    box = Interval(centres - 5e-3, centres + 5e-3)
    R = enclosure.rotation(box)
    rpy, ok = rpy_angles(R)
    E_inv, dp, dy = rate_map(rpy)
    _, _, axes = enclosure.tool(box)
    w_point = rng.normal(size=3)
    C = enclosure.angular_curvature(Interval.point(np.tile(w_point, (40, 1))), axes)
    Jw = Interval(np.stack([a.lo for a in axes], -1), np.stack([a.hi for a in axes], -1))
    JA = matmul(E_inv, Jw)
    assert ok.sum() >= 30  # most random boxes are away from the wrap and the singularity
    h = 1e-6
    for i in range(40):
        q = rng.uniform(box.lo[i], box.hi[i])
        kin = arm.tool_kinematics(q)
        # Rotation entries are O(1): Pinocchio's rounding is ~1e-15, 1e-12 is far above it.
        assert np.all((R.lo[i] - 1e-12 <= kin.rotation) & (kin.rotation <= R.hi[i] + 1e-12))
        # ∂(J_ωᵀw)/∂q by central differences: error ~h² + 1e-16/h ≈ 1e-10.
        d = [
            arm.geometric_jacobian(q + h * e) - arm.geometric_jacobian(q - h * e)
            for e in np.eye(n)
        ]
        Cq = np.column_stack([w_point @ dj[3:] / (2 * h) for dj in d])
        assert np.all((C.lo[i] - 1e-8 <= Cq) & (Cq <= C.hi[i] + 1e-8))
        if not ok[i]:
            continue
        angles = kin.pose[3:]
        assert np.all((rpy.lo[i] <= angles) & (angles <= rpy.hi[i]))
        E = rpy_rate_map(angles)
        assert np.all((E_inv.lo[i] - 1e-12 <= E) & (E_inv.hi[i] + 1e-12 >= E))
        Ja = kin.analytic_jacobian[3:]
        assert np.all((JA.lo[i] - 1e-12 <= Ja) & (Ja <= JA.hi[i] + 1e-12))
        # ∂E⁻¹/∂p, ∂E⁻¹/∂y against central differences of rpy_rate_map (error ~1e-10).
        for k, dk in ((1, dp), (2, dy)):
            step = h * np.eye(3)[k]
            fd = (rpy_rate_map(angles + step) - rpy_rate_map(angles - step)) / (2 * h)
            assert np.all((dk.lo[i] - 1e-8 <= fd) & (fd <= dk.hi[i] + 1e-8))
    # 0.01 rad boxes: the chain of 6-8 rotations widens R about tenfold, atan2 near the pitch
    # bound more (1/cos p).
    assert R.width.max() < 0.1 and rpy.width[ok].max() < 0.5


@pytest.mark.parametrize(
    ("name", "gravity"), [("ur5", "constant"), ("ur5", "online"), ("dexter", "online")]
)
def test_residual_with_angle_rows_is_the_laws_rest_equation(name: str, gravity: str) -> None:
    robot = _ur5() if name == "ur5" else _dexter()
    q_d = UR5_Q_D if name == "ur5" else DEXTER_Q_D
    law = _law(robot, q_d, gravity)
    res = law_residual(robot, law)
    n = robot.n
    arm = robot.arm
    assert np.max(np.abs(res.value(q_d))) < 1e-9
    kinv = 1.0 / robot.joint_stiffness
    h = 1e-6
    for q in q_d + np.random.default_rng(5).uniform(-0.3, 0.3, (3, n)):
        value = res.value(q)
        # The rest equation written out: J_A(θ̃)ᵀK_P(x_d − x(θ̃)) + g_c − g(q).
        tt = q + kinv * (arm.gravity(q) - law.g_d)
        kin = arm.tool_kinematics(tt)
        gc = law.g_d if gravity == "constant" else arm.gravity(tt)
        rest = kin.analytic_jacobian.T @ law.K_P @ (law.x_d - kin.pose) + gc - arm.gravity(q)
        scale = float(np.abs(rest).max())
        assert np.allclose(value, rest, rtol=0.0, atol=1e-12 * max(scale, 1.0) * 10)
        F, dF = res.enclose(Interval.point(q[None, :]))
        assert dF is not None
        # The law's float value (~1e-13 N·m rounding) inside the enclosure, which is thin.
        assert np.all((F.lo[0] - 1e-10 <= value) & (value <= F.hi[0] + 1e-10))
        assert np.max(F.width) < 1e-11 * max(scale, 1.0)
        fd = np.column_stack(
            [(res.value(q + h * e) - res.value(q - h * e)) / (2 * h) for e in np.eye(n)]
        )
        # Central differences of F (~2000 N·m/rad): truncation ~h² |F'''| and rounding 1e-13/h.
        jscale = float(np.abs(fd).max())
        assert np.allclose(dF.mid[0], fd, rtol=0, atol=1e-7 * jscale)
        assert np.max(dF.width) < 1e-9 * jscale


def test_ur5_six_d_law_is_proven_unique_near_its_target() -> None:
    robot = _ur5()
    law = _law(robot, UR5_Q_D, "constant")
    result = analysis.assert_unique_equilibrium(robot, law, UR5_Q_D - 0.01, UR5_Q_D + 0.01)
    root = result.roots[0]
    assert np.all((root.lower <= UR5_Q_D) & (root.upper >= UR5_Q_D)) and root.stable


def test_ur5_over_a_wider_box_reports_its_undecided_volume() -> None:
    # Over ±0.1 rad the proof takes 131,000 boxes (60-80 s; 20,000 boxes leave 15 % of the
    # volume undecided, 60,000 leave 2.6 %): with 1,500 boxes the result says undecided and
    # claims no proof.
    robot = _ur5()
    law = _law(robot, UR5_Q_D, "constant")
    result = analysis.certify_equilibria(robot, law, UR5_Q_D - 0.1, UR5_Q_D + 0.1, max_boxes=1500)
    assert not result.unique and not result.complete
    assert 0.0 < result.undecided_fraction < 1.0 and result.excluded > 0
    with pytest.raises(AssertionError, match="undecided boxes"):
        analysis.assert_unique_equilibrium(
            robot, law, UR5_Q_D - 0.1, UR5_Q_D + 0.1, max_boxes=1500
        )


def test_dexter_six_d_task_is_undecided_not_proven() -> None:
    # 8 joints, 6 task rows: a two-dimensional self-motion. ∂F/∂q at q_d has singular values
    # 6.8e3 … 2.8 and then 1.8e-3, 6.9e-4 N·m/rad (condition 1e7): Krawczyk fails even on
    # a ±1e-5 rad box, so the honest answer is undecided. No proof is claimed.
    robot = _dexter()
    law = _law(robot, DEXTER_Q_D, "online")
    res = law_residual(robot, law)
    result = analysis.certify_equilibria(
        robot, law, DEXTER_Q_D - 0.02, DEXTER_Q_D + 0.02, max_boxes=1000
    )
    assert not result.unique and not result.complete
    assert result.undecided_fraction > 0.1
    for root in result.roots:  # any root it does prove is a root of the law
        assert np.max(np.abs(res.value(root.q))) < 1e-8
