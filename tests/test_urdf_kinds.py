"""URDFs as users have them: continuous joints, free bases, broken trees, every file of
example-robot-data.

Each refusal is triggered by a small URDF written here, and its message is checked for the real
cause (the joint or link at fault), not Pinocchio's bookkeeping.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import elastic_pin as ep

ERD = ep.example_robot_data_dir()


BOX = '<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>'


def link(name: str, *, mass: float = 1.0, inertia: float = 0.01, com: str = "0.1 0 0") -> str:
    if mass == 0.0 and inertia == 0.0:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
        f'<inertia ixx="{inertia}" iyy="{inertia}" izz="{inertia}" ixy="0" ixz="0" iyz="0"/>'
        f"</inertial>{BOX}</link>"
    )


def joint(
    name: str,
    parent: str,
    child: str,
    kind: str = "revolute",
    *,
    axis: str | None = "0 0 1",
    limit: bool = True,
    origin: str = "0.3 0 0",
) -> str:
    limits = '<limit lower="-1" upper="1" effort="10" velocity="3"/>' if limit else ""
    axis_text = "" if axis is None else f'<axis xyz="{axis}"/>'
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{origin}"/>{axis_text}{limits}</joint>'
    )


def write(tmp_path: Path, *parts: str, name: str = "probe", robot: str = "probe") -> Path:
    path = tmp_path / f"{name}.urdf"
    header = f'<robot name="{robot}">' if robot else "<robot>"
    path.write_text(header + "\n".join(parts) + "</robot>")
    return path


# -- continuous joints ---------------------------------------------------------------------
def test_continuous_joints_become_revolute_joints_with_infinite_limits(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        link("base"),
        link("l1"),
        link("l2"),
        joint("j1", "base", "l1", "continuous", limit=False),
        joint("j2", "l1", "l2"),
    )
    arm = ep.load_arm(path)
    assert arm.model.nq == arm.model.nv == 2
    assert arm.lower_limits.tolist() == [-np.inf, -1.0]
    assert arm.upper_limits.tolist() == [np.inf, 1.0]
    # No <limit> on a continuous joint: unlimited effort and speed, as Pinocchio reads it.
    assert arm.model.effortLimit.tolist() == [np.inf, 10.0]
    assert arm.model.velocityLimit.tolist() == [np.inf, 3.0]
    assert arm.urdf_source is not None and arm.urdf_source.continuous_joints == ("j1",)
    # The angle is the coordinate itself: several turns are a valid configuration.
    q = np.array([7.5, 0.2])
    assert np.allclose(arm.tool_pose(q), arm.tool_pose(q - [2 * np.pi, 0.0]), atol=1e-12)
    rng = np.random.default_rng(0)
    samples = np.array([arm.random_configuration(rng) for _ in range(200)])
    assert np.all(np.abs(samples[:, 0]) <= np.pi) and samples[:, 0].std() > 1.0
    assert np.all(np.abs(samples[:, 1]) <= 1.0)


def to_unit_circle(pin_model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration of the same arm: (cos q, sin q) for each continuous joint."""
    out = []
    for j in range(1, pin_model.njoints):
        angle = q[pin_model.idx_vs[j]]
        out += [np.cos(angle), np.sin(angle)] if pin_model.joints[j].nq == 2 else [angle]
    return np.array(out)


@pytest.mark.parametrize(
    "relative",
    [
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
        "kinova_description/robots/kinova.urdf",
    ],
)
def test_continuous_joint_dynamics_equal_pinocchios_continuous_joints(relative: str) -> None:
    """M, the nonlinear terms, ABA, the tool placement and Jacobian agree with Pinocchio's own
    unit-circle joints under q ↔ (cos q, sin q) to 1e-12 (a few ulps of the O(1..10) terms)."""
    path = ERD / relative
    arm = ep.load_arm(path)
    reference = pin.buildModelFromUrdf(str(path))
    data = reference.createData()
    assert reference.nq > reference.nv == arm.nv == arm.model.nq
    continuous = [
        reference.names[j] for j in range(1, reference.njoints) if reference.joints[j].nq == 2
    ]
    assert continuous and arm.urdf_source is not None
    assert list(arm.urdf_source.continuous_joints) == continuous
    for name in continuous:
        iv = arm.model.idx_vs[arm.model.getJointId(name)]
        assert arm.lower_limits[iv] == -np.inf and arm.upper_limits[iv] == np.inf
    frame = reference.getFrameId(arm.tool_frame)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-4.0, 4.0, arm.nv)  # beyond ±π on purpose
        dq, tau = rng.normal(size=arm.nv), rng.normal(size=arm.nv)
        qc = to_unit_circle(reference, q)
        M = pin.crba(reference, data, qc)
        assert np.allclose(arm.mass_matrix(q), np.triu(M) + np.triu(M, 1).T, rtol=0, atol=1e-12)
        assert np.allclose(
            arm.coriolis(q, dq) + arm.gravity(q),
            pin.nonLinearEffects(reference, data, qc, dq),
            rtol=0,
            atol=1e-12,
        )
        assert np.allclose(
            arm.forward_dynamics(q, dq, tau), pin.aba(reference, data, qc, dq, tau), atol=1e-10
        )
        pin.framesForwardKinematics(reference, data, qc)
        assert np.allclose(
            arm.tool_placement(q).homogeneous, data.oMf[frame].homogeneous, atol=1e-12
        )
        J = pin.computeFrameJacobian(reference, data, qc, frame, pin.LOCAL_WORLD_ALIGNED)
        assert np.allclose(arm.geometric_jacobian(q), J, atol=1e-12)


def test_continuous_joint_limits_keep_the_urdfs_effort_and_velocity() -> None:
    arm = ep.load_arm(ERD / "kinova_description/robots/kinova.urdf")
    reference = pin.buildModelFromUrdf(str(ERD / "kinova_description/robots/kinova.urdf"))
    assert arm.model.effortLimit.tolist() == reference.effortLimit.tolist()
    assert arm.model.velocityLimit.tolist() == reference.velocityLimit.tolist()


def test_continuous_joints_survive_a_reduction_and_draw(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        link("base"),
        link("l1"),
        link("l2"),
        joint("j1", "base", "l1", "continuous", limit=False),
        joint("j2", "l1", "l2", "continuous", limit=False),
    )
    arm = ep.load_arm(path, joints=["j2"])
    assert arm.joint_names == ["j2"] and arm.lower_limits.tolist() == [-np.inf]
    from elastic_pin.viz.geometry import visual_geometry

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        geom = visual_geometry(arm)
    assert geom.ngeoms == 3  # the boxes of base, l1 and l2: from the URDF, not sticks


# -- free bases ------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_floating_and_planar_joints_are_refused_by_name(tmp_path: Path, kind: str) -> None:
    parts = (
        link("world", mass=0.0, inertia=0.0),
        link("torso"),
        link("l1"),
        joint("root_joint", "world", "torso", kind, axis=None, limit=False),
        joint("j1", "torso", "l1"),
    )
    path = write(tmp_path, *parts)
    with pytest.raises(ep.URDFError, match=f"joint 'root_joint' is {kind}") as info:
        ep.load_arm(path)
    assert "fixed-base" in str(info.value) and 'type="fixed"' in str(info.value)
    assert "`model`" not in str(info.value)
    # The reduction the message offers: name the arm's joints, the base is locked.
    arm = ep.load_arm(path, joints=["j1"])
    assert arm.joint_names == ["j1"] and arm.model.nq == 1


# -- broken trees and singular inertia -------------------------------------------------------
def test_massless_body_names_the_joint_and_the_link(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        link("base"),
        link("l1"),
        link("gripper", mass=0.0, inertia=0.0),
        joint("j1", "base", "l1"),
        joint("gripper_joint", "l1", "gripper"),
    )
    with pytest.raises(ep.URDFError, match=r"joints \['gripper_joint'\] move no inertia") as info:
        ep.load_arm(path)
    assert "['gripper']" in str(info.value) and "joints=[" in str(info.value)
    assert ep.load_arm(path, joints=["j1"]).nv == 1


def test_mass_on_the_axis_without_inertia_is_named(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        link("base"),
        link("l1"),
        link("point", mass=2.0, inertia=0.0, com="0 0 0"),
        joint("j1", "base", "l1"),
        joint("spin", "l1", "point", axis="1 0 0"),
    )
    with pytest.raises(ep.URDFError, match=r"joints \['spin'\] move no inertia.*\['point'\]"):
        ep.load_arm(path)


def test_two_joints_moving_the_same_inertia_are_named(tmp_path: Path) -> None:
    # j1 and j2 share one axis through a massless link: M = [[I, I], [I, I]], no zero diagonal.
    path = write(
        tmp_path,
        link("base"),
        link("hub", mass=0.0, inertia=0.0),
        link("l2"),
        joint("j1", "base", "hub"),
        joint("j2", "hub", "l2", origin="0 0 0"),
    )
    with pytest.raises(ep.URDFError, match=r"joints \['j1', 'j2'\] move the links together"):
        ep.load_arm(path)


@pytest.mark.parametrize("axis", ["0 0 0", "0 nan 1", "1 0"])
def test_zero_or_bad_axis_is_named(tmp_path: Path, axis: str) -> None:
    path = write(
        tmp_path, link("base"), link("l1"), link("l2"), joint("j1", "base", "l1"),
        joint("j2", "l1", "l2", axis=axis),
    )  # fmt: skip
    with pytest.raises(ep.URDFError, match=r"joint 'j2' has (the zero )?axis"):
        ep.load_arm(path)


def test_link_with_two_parents_is_named(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        link("base"), link("l1"), link("l2"), link("l3"),
        joint("j1", "base", "l1"), joint("j2", "base", "l2"),
        joint("j3a", "l1", "l3"), joint("j3b", "l2", "l3"),
    )  # fmt: skip
    with pytest.raises(
        ep.URDFError, match="link 'l3' is the child of two joints, 'j3a' and 'j3b'"
    ):
        ep.load_arm(path)


def test_loop_is_named(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        link("base"), link("a"), link("b"), link("c"),
        joint("j0", "base", "c"), joint("jab", "a", "b"), joint("jba", "b", "a"),
    )  # fmt: skip
    with pytest.raises(
        ep.URDFError, match=r"joints \['jba', 'jab'\] form a loop through links \['a', 'b'\]"
    ):
        ep.load_arm(path)


@pytest.mark.parametrize(
    ("parts", "match"),
    [
        ((link("base"), link("l1"), joint("j1", "base", "l9")), "child link 'l9', which is not"),
        ((link("base"), link("l1"), link("x"), joint("j1", "base", "l1")),
         r"links \['base', 'x'\] have no parent joint"),
        ((link("base"), link("l1"), joint("j1", "base", "l1", "ball")),
         "joint 'j1' has type 'ball'"),
        ((link("base"), link("base"), joint("j1", "base", "base")), r"link names \['base'\]"),
        ((link("base"), link("l1"), link("l2"), joint("j", "base", "l1"), joint("j", "l1", "l2")),
         r"joint names \['j'\] are used more than once"),
        (('<link name="base"/>', '<joint name="j1" type="revolute"><child link="base"/></joint>'),
         r"joint 'j1' has no <parent"),
        ((), "has no <link>"),
        ((link("base"),), "has no moving joint"),
    ],
)  # fmt: skip
def test_broken_trees_name_their_cause(tmp_path: Path, parts: tuple[str, ...], match: str) -> None:
    with pytest.raises(ep.URDFError, match=match) as info:
        ep.load_arm(write(tmp_path, *parts))
    assert "no body named" not in str(info.value) and "`model`" not in str(info.value)


def test_a_robot_without_a_name_takes_the_files(tmp_path: Path) -> None:
    path = write(tmp_path, link("base"), link("l1"), joint("j1", "base", "l1"), robot="")
    assert ep.load_arm(path).model.name == "probe"


# -- joint limits and inertias ---------------------------------------------------------------
def body(name: str, mass: str = "1", **inertia: str) -> str:
    """A link whose <inertial> has ``mass`` and the given entries (the others zero)."""
    entries = " ".join(
        f'{k}="{inertia.get(k, "0")}"' for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    )
    return (
        f'<link name="{name}"><inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/>'
        f"<inertia {entries}/></inertial>{BOX}</link>"
    )


def test_joint_limits_lower_above_upper_are_named(tmp_path: Path) -> None:
    limits = '<limit lower="1.5" upper="-1.5" effort="10" velocity="3"/>'
    path = write(
        tmp_path, link("base"), link("l1"), link("l2"), joint("j1", "base", "l1"),
        joint("elbow", "l1", "l2", "prismatic").replace(
            '<limit lower="-1" upper="1" effort="10" velocity="3"/>', limits
        ),
    )  # fmt: skip
    with pytest.raises(ep.URDFError, match=r"joint 'elbow'.*lower='1.5' upper='-1.5'.*above"):
        ep.load_arm(path)
    path.write_text(path.read_text().replace('lower="1.5"', 'lower="nan"'))
    with pytest.raises(ep.URDFError, match=r"joint 'elbow' has <limit lower='nan'>"):
        ep.load_arm(path)
    # Equal limits are a joint held in place (example-robot-data has them): accepted.
    path.write_text(path.read_text().replace('lower="nan"', 'lower="-1.5"'))
    assert ep.load_arm(path).nv == 2


@pytest.mark.parametrize(
    ("inertial", "match"),
    [
        (body("l1", "-2", ixx="0.01", iyy="0.01", izz="0.01"), r"link 'l1' has <mass value='-2'>"),
        (body("l1", "nan", ixx="0.01", iyy="0.01", izz="0.01"), r"<mass value='nan'>"),
        (body("l1", "1", ixx="0.01", iyy="inf", izz="0.01"), r"link 'l1' has <inertia iyy='inf'>"),
        (body("l1", "1", ixx="-0.01", iyy="0.01", izz="0.01"),
         r"joint 'j1' moves \(links \['l1'\]\) has principal moments of inertia "
         r"\[-0.01, 0.01, 0.01\] kg·m².*-0.01 is negative"),
        (body("l1", "1", ixx="0.001", iyy="0.001", izz="0.01"),
         r"\['l1'\].*\[0.001, 0.001, 0.01\].*0.01 exceeds the sum of the other two, 0.002"),
        # Off-diagonal terms too large for the diagonal: a negative principal moment.
        (body("l1", "1", ixx="0.01", iyy="0.01", izz="0.01", ixy="0.02"), "is negative"),
    ],
)  # fmt: skip
def test_impossible_masses_and_inertias_are_named(
    tmp_path: Path, inertial: str, match: str
) -> None:
    path = write(tmp_path, link("base"), inertial, joint("j1", "base", "l1"))
    with pytest.raises(ep.URDFError, match=match) as info:
        ep.load_arm(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "moments",
    [
        # A thin disc at the bound, as a file with 6 significant digits writes it.
        {"ixx": "0.00333333", "iyy": "0.00333333", "izz": "0.00666667"},
        # A point mass with round-off: moments of 1e-20 kg·m², one slightly negative.
        {"ixx": "-1e-20", "iyy": "1e-20", "izz": "1e-20"},
    ],
)
def test_inertias_at_a_bound_within_rounding_load(tmp_path: Path, moments: dict[str, str]) -> None:
    path = write(tmp_path, link("base"), body("l1", "2", **moments), joint("j1", "base", "l1"))
    assert ep.load_arm(path).nv == 1


def test_an_impossible_inertia_absorbed_by_a_fixed_joint_loads(tmp_path: Path) -> None:
    # A sensor with a placeholder inertia, fixed to a heavier link: the body the joint moves
    # is physical, and so are the dynamics (example-robot-data's pr2 and tiago have such).
    sensor = body("sensor", "0.01", ixx="0.001", iyy="0.001", izz="0.01")
    path = write(
        tmp_path, link("base"), link("l1", mass=5.0, inertia=0.5), sensor,
        joint("j1", "base", "l1"), joint("mount", "l1", "sensor", "fixed", limit=False),
    )  # fmt: skip
    assert ep.load_arm(path).nv == 1
    # Moving the sensor on its own joint makes its inertia that of a body the arm moves.
    path = write(
        tmp_path, link("base"), link("l1", mass=5.0, inertia=0.5), sensor,
        joint("j1", "base", "l1"), joint("pan", "l1", "sensor"),
    )  # fmt: skip
    with pytest.raises(ep.URDFError, match=r"joint 'pan' moves \(links \['sensor'\]\)"):
        ep.load_arm(path)


# -- example-robot-data ----------------------------------------------------------------------
# The files that do not load, and why: none of them describes a fixed-base arm that could be
# simulated as written.
NOT_ARMS = {
    "ur_description/urdf/ur3.urdf": "has no <link>",  # an empty <robot>, left by xacro
    "hector_description/robots/quadrotor_base.urdf": "has no moving joint",  # a rigid drone
    "iris_description/robots/iris_simple.urdf": "has no moving joint",  # a rigid drone
    # Massless finger and gripper links on moving joints: M(q) is singular. The message names
    # the joints; without them (joints=...) the robots load.
    "romeo_description/urdf/romeo.urdf": "move no inertia",
    "romeo_description/urdf/romeo_laas_small.urdf": "move no inertia",
    # Two right-arm links whose largest principal moment of inertia is five times the sum of
    # the other two: no rigid body has that inertia.
    "romeo_description/urdf/romeo_small.urdf": "RShoulderYaw.*exceeds the sum of the other two",
}
FILES = sorted(str(p.relative_to(ERD)) for p in ERD.rglob("*.urdf"))


def test_example_robot_data_has_the_files_this_test_lists() -> None:
    assert len(FILES) == 69 and set(NOT_ARMS) <= set(FILES)


def test_every_well_formed_example_robot_data_urdf_loads() -> None:
    """63 of the 69 files load as written (57 before continuous joints were read), in ~1.5 s
    with their meshes resolved; the other six fail with the reason listed above."""
    start = time.perf_counter()
    loaded = []
    for relative in FILES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ep.MeshFallbackWarning)
            if relative in NOT_ARMS:
                with pytest.raises(ep.URDFError, match=NOT_ARMS[relative]):
                    ep.load_arm(ERD / relative)
                continue
            arm = ep.load_arm(ERD / relative)
        assert arm.model.nq == arm.nv > 0
        loaded.append(relative)
    assert len(loaded) == 63
    assert time.perf_counter() - start < 20.0


@pytest.mark.filterwarnings("ignore::elastic_pin.MeshFallbackWarning")
def test_romeo_names_its_massless_fingers_then_its_impossible_inertias() -> None:
    path = ERD / "romeo_description/urdf/romeo_laas_small.urdf"
    with pytest.raises(ep.URDFError) as info:
        ep.load_arm(path)
    assert "['l_gripper_joint', 'r_gripper_joint']" in str(info.value)
    assert "['l_gripper', 'r_gripper']" in str(info.value)
    names = list(pin.buildModelFromUrdf(str(path)).names)[1:]
    keep = [n for n in names if n not in ("l_gripper_joint", "r_gripper_joint")]
    # Without the fingers, the legs and the left arm carry inertias no rigid body has (a
    # negative principal moment in the hips); the right arm's are physical and it loads.
    with pytest.raises(ep.URDFError, match=r"'LHipPitch_joint'.*-0\.00272042 is negative"):
        ep.load_arm(path, joints=keep)
    right_arm = [n for n in names if n.startswith(("RShoulder", "RElbow", "RWrist"))]
    assert ep.load_arm(path, joints=right_arm).nv == 7
