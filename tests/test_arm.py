"""The rigid arm layer: loading, and every analytic quantity against finite differences."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from conftest import numeric_jacobian

import elastic_pin as ep
from elastic_pin.arm import rpy_rate_map

ARMS = ("two_link", "dexter", "panda", "ur5")
# Central differences with step h have truncation error ~h² |f'''| and rounding ~eps/h;
# h = 1e-6 gives about 1e-9 absolute on these O(1..100) quantities, so 1e-6 leaves margin.
H = 1e-6
FD_TOL = 1e-6


@pytest.fixture(params=ARMS)
def arm(request: pytest.FixtureRequest) -> ep.Arm:
    return ep.load_arm(request.param)


def central_difference(f, q: np.ndarray, h: float = H) -> np.ndarray:
    return numeric_jacobian(f, q, h)


def configurations(arm: ep.Arm, rng: np.random.Generator, count: int = 5):
    found = 0
    while found < count:
        q = arm.random_configuration(rng)
        # Keep away from the roll-pitch-yaw singularity, where the analytic Jacobian blows up.
        if abs(np.cos(arm.tool_pose(q)[4])) > 0.2:
            found += 1
            yield q


def test_bundled_names() -> None:
    assert {"two_link", "dexter"} <= set(ep.robot_names())


@pytest.mark.parametrize("name", ["two_link", "dexter"])
def test_bundled_urdf_parses_in_pinocchio_and_yourdfpy(name: str) -> None:
    spec = ep.robot_spec(name)
    model = pin.buildModelFromUrdf(str(spec.urdf))
    urdf = yourdfpy.URDF.load(str(spec.urdf), load_meshes=False, build_scene_graph=True)
    actuated = [j for j in urdf.robot.joints if j.type in ("revolute", "prismatic")]
    assert model.nv == len(actuated)
    assert [j.name for j in actuated] == list(model.names)[1:]
    assert model.existFrame(spec.tool_frame)
    masses = sum(i.mass for i in model.inertias)
    yourdfpy_masses = sum(link.inertial.mass for link in urdf.robot.links if link.inertial)
    assert masses == pytest.approx(yourdfpy_masses, rel=1e-12)


def test_two_link_moves_in_a_vertical_plane() -> None:
    arm = ep.load_arm("two_link")
    # Gravity acts: holding the arm horizontal takes torque at both joints.
    g = arm.gravity(np.zeros(2))
    assert np.all(np.abs(g) > 1.0)
    # The tool stays in the x-z plane and reaches l1 + l2 = 1 m when stretched.
    p = arm.tool_pose(np.array([0.3, -0.7]))[:3]
    assert p[1] == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(arm.tool_pose(np.zeros(2))[:3]) == pytest.approx(1.0, rel=1e-12)


def test_dexter_is_redundant_eight_joint_arm() -> None:
    arm = ep.load_arm("dexter")
    assert arm.nv == 8
    assert all(arm.model.joints[i].shortname().startswith("JointModelR") for i in range(1, 9))
    q0 = ep.robot_spec("dexter").start_configuration
    J = arm.geometric_jacobian(q0)
    assert np.linalg.matrix_rank(J) == 6  # 8 joints, 6-D task: redundancy 2


@pytest.mark.parametrize("name", ["panda", "ur5", "ur3"])
def test_example_robot_data_arms_reduced_to_arm_joints(name: str) -> None:
    arm = ep.load_arm(name)
    assert arm.nv == (7 if name == "panda" else 6)
    assert arm.model.nq == arm.nv


def test_mass_matrix_symmetric_positive_definite(arm: ep.Arm, rng) -> None:
    for q in configurations(arm, rng, 3):
        M = arm.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


def test_gravity_is_gradient_of_potential(arm: ep.Arm, rng) -> None:
    for q in configurations(arm, rng):
        fd = central_difference(lambda p: np.array([arm.potential_energy(p)]), q)[0]
        assert np.allclose(arm.gravity(q), fd, atol=FD_TOL * 100, rtol=FD_TOL)


def test_gravity_jacobian_against_finite_differences(arm: ep.Arm, rng) -> None:
    for q in configurations(arm, rng):
        dg = arm.gravity_jacobian(q)
        assert np.allclose(dg, central_difference(arm.gravity, q), atol=FD_TOL * 100)
        # The Hessian of U_g is symmetric (property P3 uses its eigenvalues).
        assert np.allclose(dg, dg.T, atol=1e-10)


def test_analytic_jacobian_against_finite_differences(arm: ep.Arm, rng) -> None:
    for q in configurations(arm, rng):

        def pose(p: np.ndarray, q0: np.ndarray = q) -> np.ndarray:
            x = arm.tool_pose(p)
            ref = arm.tool_pose(q0)
            # unwrap the angles around the reference so differences do not jump by 2π
            x[3:] = ref[3:] + (x[3:] - ref[3:] + np.pi) % (2 * np.pi) - np.pi
            return x

        assert np.allclose(arm.analytic_jacobian(q), central_difference(pose, q), atol=FD_TOL)


def test_geometric_jacobian_against_finite_differences(arm: ep.Arm, rng) -> None:
    for q in configurations(arm, rng):

        def velocity(i: int, q0: np.ndarray = q) -> np.ndarray:
            e = np.zeros_like(q0)
            e[i] = H
            a, b = arm.tool_placement(q0 + e), arm.tool_placement(q0 - e)
            v = (a.translation - b.translation) / (2 * H)
            w = pin.log3(a.rotation @ b.rotation.T) / (2 * H)  # world-frame angular velocity
            return np.concatenate((v, w))

        fd = np.stack([velocity(i) for i in range(q.size)], axis=1)
        assert np.allclose(arm.geometric_jacobian(q), fd, atol=FD_TOL)


def test_tool_kinematics_matches_separate_calls(arm: ep.Arm, rng) -> None:
    q = next(configurations(arm, rng, 1))
    kin = arm.tool_kinematics(q)
    # Same quantities through different Pinocchio calls: equal up to rounding.
    assert np.allclose(kin.pose, arm.tool_pose(q), rtol=0, atol=1e-13)
    assert np.allclose(kin.geometric_jacobian, arm.geometric_jacobian(q), rtol=0, atol=1e-13)
    assert np.allclose(kin.rotation, arm.tool_placement(q).rotation, rtol=0, atol=1e-13)


def test_rpy_rate_map_against_finite_differences(rng) -> None:
    """d(rpy)/dt = E⁻¹(rpy)ω for R(t) = exp(tω×)R₀ (ω in world axes), by central differences."""
    for _ in range(5):
        rpy0 = rng.uniform([-np.pi, -1.4, -np.pi], [np.pi, 1.4, np.pi])
        R0 = pin.rpy.rpyToMatrix(rpy0)
        omega = rng.standard_normal(3)
        a = pin.rpy.matrixToRpy(pin.exp3(H * omega) @ R0)
        b = pin.rpy.matrixToRpy(pin.exp3(-H * omega) @ R0)
        assert np.allclose(rpy_rate_map(rpy0) @ omega, (a - b) / (2 * H), atol=FD_TOL)
    with pytest.raises(ep.InvalidArgument, match="pitch"):
        rpy_rate_map(np.array([0.3, np.pi / 2, -0.2]))


def test_analytic_jacobian_uses_the_rate_map(arm: ep.Arm, rng) -> None:
    kin = arm.tool_kinematics(next(configurations(arm, rng, 1)))
    Ja, Jg = kin.analytic_jacobian, kin.geometric_jacobian
    assert np.array_equal(Ja[:3], Jg[:3])
    assert np.array_equal(Ja[3:], rpy_rate_map(kin.pose[3:]) @ Jg[3:])


def test_coriolis_christoffel_form(arm: ep.Arm, rng) -> None:
    for q in configurations(arm, rng, 3):
        dq = rng.uniform(-1, 1, arm.nv)
        S = arm.coriolis_matrix(q, dq)
        assert np.allclose(S @ dq, arm.coriolis(q, dq), atol=1e-10)
        # Property P2: Ṁ − 2S is skew-symmetric, with Ṁ = dM/dt along q̇ by differences.
        Mdot = (arm.mass_matrix(q + H * dq) - arm.mass_matrix(q - H * dq)) / (2 * H)
        N = Mdot - 2 * S
        assert np.allclose(N, -N.T, atol=FD_TOL * 10)


def test_forward_and_inverse_dynamics_are_inverse(arm: ep.Arm, rng) -> None:
    q = arm.random_configuration(rng)
    dq = rng.uniform(-1, 1, arm.nv)
    ddq = rng.uniform(-1, 1, arm.nv)
    tau = arm.inverse_dynamics(q, dq, ddq)
    assert np.allclose(arm.forward_dynamics(q, dq, tau), ddq, atol=1e-9)
    M = arm.mass_matrix(q)
    assert np.allclose(tau, M @ ddq + arm.coriolis(q, dq) + arm.gravity(q), atol=1e-9)


def test_returned_arrays_are_owned(arm: ep.Arm, rng) -> None:
    q = arm.random_configuration(rng)
    g1 = arm.gravity(q)
    g1_copy = g1.copy()
    arm.gravity(arm.random_configuration(rng))
    assert np.array_equal(g1, g1_copy)  # not a view into pin.Data


def test_input_arrays_are_not_mutated(arm: ep.Arm, rng) -> None:
    q = arm.random_configuration(rng)
    before = q.copy()
    arm.tool_kinematics(q)
    arm.mass_matrix(q)
    assert np.array_equal(q, before)


# -- bad input ---------------------------------------------------------------------------
def test_unknown_robot_name() -> None:
    with pytest.raises(ep.UnknownRobot, match="no_such_robot"):
        ep.load_arm("no_such_robot")


def test_unknown_tool_frame() -> None:
    with pytest.raises(ep.UnknownFrame, match="'flange'"):
        ep.load_arm("two_link", tool_frame="flange")


def test_malformed_urdf(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ep.URDFError, match=r"bad\.urdf"):
        ep.load_arm(bad)


def test_urdf_without_moving_joint(tmp_path: Path) -> None:
    f = tmp_path / "static.urdf"
    f.write_text("<robot name='s'><link name='a'/></robot>")
    with pytest.raises(ep.URDFError, match="no moving joint"):
        ep.load_arm(f)


def test_urdf_with_massless_link(tmp_path: Path, one_link_path: Path) -> None:
    text = one_link_path.read_text().replace('<mass value="1.0"/>', '<mass value="0.0"/>')
    text = (
        text.replace('iyy="0.0208333333333333"', 'iyy="0"')
        .replace('izz="0.0208333333333333"', 'izz="0"')
        .replace('ixx="1e-4"', 'ixx="0"')
    )
    f = tmp_path / "massless.urdf"
    f.write_text(text)
    with pytest.raises(ep.URDFError, match=r"joints \['joint1'\] move no inertia.*'link1'"):
        ep.load_arm(f)


def test_urdf_with_continuous_joint(tmp_path: Path, one_link_path: Path) -> None:
    """A continuous joint loads as a revolute joint without limits (see test_urdf_kinds.py)."""
    text = one_link_path.read_text().replace('type="revolute"', 'type="continuous"')
    f = tmp_path / "continuous.urdf"
    f.write_text(text)
    arm = ep.load_arm(f)
    assert arm.model.nq == arm.nv == 1
    assert (arm.lower_limits[0], arm.upper_limits[0]) == (-np.inf, np.inf)
    revolute = ep.load_arm(one_link_path)
    q = np.array([0.7])
    assert np.allclose(arm.gravity(q), revolute.gravity(q), rtol=0, atol=1e-14)


def test_unknown_joint_to_keep() -> None:
    with pytest.raises(ep.InvalidArgument, match="elbow"):
        ep.load_arm("panda", joints=["elbow"])


def test_wrong_configuration_shape() -> None:
    arm = ep.load_arm("two_link")
    with pytest.raises(ep.InvalidArgument, match=r"`q` must have shape \(2,\)"):
        arm.gravity(np.zeros(3))
    with pytest.raises(ep.InvalidArgument, match="finite"):
        arm.gravity(np.array([0.0, np.nan]))


def test_errors_form_one_family() -> None:
    for cls in (ep.UnknownRobot, ep.UnknownFrame, ep.URDFError, ep.InvalidArgument):
        assert issubclass(cls, ep.ElasticPinError)
        assert issubclass(cls, ValueError)
    assert issubclass(ep.SimulationDiverged, ep.ElasticPinError)
