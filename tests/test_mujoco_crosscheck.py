"""An independent simulator agrees: the elastic-joint arms rebuilt in MuJoCo.

Each link becomes a MuJoCo body with the Pinocchio model's joint placement, axis, mass, centre of
mass and inertia; each motor becomes a rotor body on its own hinge in the world frame (so, as in
Spong's reduced model, it has only its spin inertia B and no gyroscopic coupling to the links),
and each joint spring becomes a fixed tendon q_i − θ_i of stiffness K_i. Free motion from a
moving start is then integrated by MuJoCo's RK4 with a small step and compared with
``ep.simulate(method="adaptive")``. Skipped where MuJoCo is not installed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import elastic_pin as ep

mujoco = pytest.importorskip("mujoco")


def _axis(model: pin.Model, i: int) -> np.ndarray:
    joint = model.joints[i]
    name = joint.shortname()
    if "Unaligned" in name:
        return np.asarray(joint.extract().axis, dtype=float)
    return {"X": np.eye(3)[0], "Y": np.eye(3)[1], "Z": np.eye(3)[2]}[name[-1]]


def _vec(v: np.ndarray) -> str:
    return " ".join(f"{float(a):.17g}" for a in v)


def mjcf(robot: ep.ElasticJointRobot) -> str:
    """MJCF text of the robot: link chain, world-fixed rotors, tendon springs, no damping."""
    model = robot.arm.model
    n = model.nv
    assert list(model.parents)[1:] == list(range(n)), "a serial chain"
    body = ""
    for i in range(n, 0, -1):  # build from the tip inwards
        M = model.jointPlacements[i]
        inertia = model.inertias[i]
        Ic = inertia.inertia
        quat = pin.Quaternion(M.rotation)
        body = (
            f'<body name="link{i}" pos="{_vec(M.translation)}" '
            f'quat="{quat.w:.17g} {quat.x:.17g} {quat.y:.17g} {quat.z:.17g}">'
            f'<joint name="q{i}" type="hinge" axis="{_vec(_axis(model, i))}"/>'
            f'<inertial pos="{_vec(inertia.lever)}" mass="{inertia.mass:.17g}" '
            f'fullinertia="{Ic[0, 0]:.17g} {Ic[1, 1]:.17g} {Ic[2, 2]:.17g} {Ic[0, 1]:.17g} '
            f'{Ic[0, 2]:.17g} {Ic[1, 2]:.17g}"/>'
            f"{body}</body>"
        )
    rotors = "".join(
        f'<body name="rotor{i}"><joint name="r{i}" type="hinge" axis="1 0 0"/>'
        f'<inertial pos="0 0 0" mass="1e-3" diaginertia="{B:.17g} {B:.17g} {B:.17g}"/></body>'
        for i, B in enumerate(robot.motor_inertia, start=1)
    )
    tendons = "".join(
        f'<fixed name="spring{i}" stiffness="{K:.17g}" springlength="0">'
        f'<joint joint="q{i}" coef="1"/><joint joint="r{i}" coef="-1"/></fixed>'
        for i, K in enumerate(robot.joint_stiffness, start=1)
    )
    g = _vec(model.gravity.linear)
    return (
        f'<mujoco><option gravity="{g}" integrator="RK4" timestep="{{dt}}"/>'
        f"<worldbody>{body}{rotors}</worldbody><tendon>{tendons}</tendon></mujoco>"
    )


@pytest.mark.parametrize(
    ("name", "mj_step", "t_final"), [("two_link", 1e-4, 1.0), ("dexter", 1e-5, 0.3)]
)
def test_free_motion_agrees_with_mujoco(name: str, mj_step: float, t_final: float) -> None:
    base = ep.load_robot(name)
    assert isinstance(base, ep.ElasticJointRobot)
    robot = ep.ElasticJointRobot(base.arm, base.joint_stiffness, base.motor_inertia)
    n = robot.n
    x0 = robot.rest_state(ep.robot_spec(name).start_configuration)
    x0[n : 2 * n] = 0.5
    x0[3 * n :] = -0.5
    dt = 1e-2 if name == "two_link" else 1e-3
    # The MJCF joints are unlimited: the free swing passes the URDF limits, so no stops here.
    ours = ep.simulate(
        robot,
        None,
        x0,
        t_final=t_final,
        dt_control=dt,
        method=ep.Adaptive(rtol=1e-11, atol=1e-12),
        joint_limits="ignore",
    )

    m = mujoco.MjModel.from_xml_string(mjcf(robot).replace("{dt}", repr(mj_step)))
    d = mujoco.MjData(m)
    d.qpos[:] = np.concatenate((x0[:n], x0[2 * n : 3 * n]))
    d.qvel[:] = np.concatenate((x0[n : 2 * n], x0[3 * n :]))
    per_sample = round(dt / mj_step)
    q_mj = [d.qpos[:n].copy()]
    for _ in range(len(ours.time) - 1):
        for _ in range(per_sample):
            mujoco.mj_step(m, d)
        q_mj.append(d.qpos[:n].copy())
    difference = np.max(np.abs(np.array(q_mj) - ours.q))
    # Measured: 6e-11 rad (two_link), 2e-10 rad (dexter): both integrators' errors, MuJoCo's
    # RK4 at ω_max·h ≤ 0.02 and our DOP853 at rtol 1e-11. Any modelling difference (a sign, a
    # missing inertia, a wrong axis) shows up at 1e-3 rad or more.
    assert difference < 1e-8
    assert np.max(np.abs(ours.q[-1] - ours.q[0])) > 0.05  # the arm really moved
