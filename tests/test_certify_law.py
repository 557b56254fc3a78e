"""certify_equilibria proves the law it is given: the equilibrium equations come from what the
law declares (task, gains, targets, gravity mode), are checked against the law's own torques,
and a law whose declaration and output disagree, or a batch of laws, is refused."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import analysis, control

# two_link at q_d = (−π/4, 0), arm stretched: the x and z rows of the tool Jacobian coincide
# (both (0.707, 0.354)), so a task read back from the Jacobian rows at q_d cannot tell x from z.
Q_D = np.array([-np.pi / 4, 0.0])
LOWER, UPPER = [-0.84, -0.735], [-0.05, 3.18]
BOGUS = np.array([-0.7854, 1.5708])  # what the row-matching certifier "proved"


@pytest.fixture(scope="module")
def two_link() -> ep.ElasticJointRobot:
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot


def _law(robot: ep.ElasticJointRobot, gravity: str, cls: type = control.CartesianCompliance):
    pose = robot.arm.tool_pose(Q_D)[[0, 2]]
    return cls(robot, pose, 300.0, 2.0, q_d=Q_D, gravity=gravity, task=(0, 2))


def _rest_imbalance(robot: ep.ElasticJointRobot, law, q: np.ndarray) -> float:
    """Max |ẋ| of the simulated system at the rest state of q under the law's own torque."""
    x = robot.rest_state(q)
    u = law(law.t_end, robot.measure(x))
    # The law's torque is the one the arm needs to rest there.
    assert np.allclose(u, robot.rest_torque(q), rtol=0, atol=1e-9)
    return float(np.max(np.abs(robot.dynamics(x, u))))


@pytest.mark.parametrize(
    ("gravity", "expected"),
    [
        ("constant", [[-0.785398, 0.0], [-0.789824, 3.129914]]),
        (
            "online",
            [
                [-0.785398, 0.0],
                [-0.765421, -0.040233],
                [-0.806143, 0.041795],
                [-0.778756, 3.153365],
            ],
        ),
    ],
)
def test_coinciding_task_rows_certify_the_declared_law(
    two_link: ep.ElasticJointRobot, gravity: str, expected: list[list[float]]
) -> None:
    law = _law(two_link, gravity)
    assert np.allclose(*two_link.arm.geometric_jacobian(Q_D)[[0, 2]])  # the hostile geometry
    result = analysis.certify_equilibria(two_link, law, LOWER, UPPER)
    assert result.complete
    # Every equilibrium the law has in the box (Newton on its own torques) is enclosed, once.
    assert len(result.roots) == len(expected)
    for q in expected:
        inside = [
            np.all((r.lower - 1e-6 <= q) & (np.asarray(q) <= r.upper + 1e-6)) for r in result.roots
        ]
        assert sum(inside) == 1, q
    for root in result.roots:
        assert np.max(root.upper - root.lower) < 1e-6
        assert np.linalg.norm(root.q - BOGUS) > 1e-2
        # The proven point is at rest under the law's own output (simulation terms).
        assert _rest_imbalance(two_link, law, root.q) < 1e-9
    # The point the old certifier claimed is far from rest under this law (80-230 N·m off).
    x = two_link.rest_state(BOGUS)
    off = law(0.0, two_link.measure(x)) - two_link.rest_torque(BOGUS)
    assert np.max(np.abs(off)) > 50.0


class OffsetCompliance(control.CartesianCompliance):
    """Declares Zollo's law but outputs it plus 0.5 N·m on every motor."""

    def __call__(self, t, m):
        return super().__call__(t, m) + 0.5


class WrongTarget(control.CartesianCompliance):
    """Outputs Zollo's law but declares another target."""

    @property
    def x_d(self) -> np.ndarray:
        return super().x_d + 0.01


class OffsetJointPD(control.JointPD):
    def __call__(self, t, m):
        return super().__call__(t, m) * 1.01


def test_a_law_whose_output_is_not_its_declaration_is_refused(
    two_link: ep.ElasticJointRobot,
) -> None:
    for cls in (OffsetCompliance, WrongTarget):
        law = _law(two_link, "constant", cls)
        with pytest.raises(ep.InvalidArgument, match="`controller` does not output the law"):
            analysis.certify_equilibria(two_link, law, LOWER, UPPER)
    joint = OffsetJointPD(two_link, [0.3, 0.5], 30.0, 5.0, gravity="constant")
    with pytest.raises(ep.InvalidArgument, match="`controller` does not output the law"):
        analysis.certify_equilibria(two_link, joint, [-np.pi] * 2, [np.pi] * 2)
    # A law designed for another robot (other stiffness) does not describe this one's rest.
    stiff = ep.ElasticJointRobot(
        two_link.arm, 2.0 * two_link.joint_stiffness, two_link.motor_inertia
    )
    other = control.JointPD(stiff, [0.3, 0.5], 30.0, 5.0, gravity="constant")
    with pytest.raises(ep.InvalidArgument, match="`controller` does not output the law"):
        analysis.certify_equilibria(two_link, other, [-np.pi] * 2, [np.pi] * 2)
    # The consistent laws pass the same check.
    assert analysis.certify_equilibria(two_link, _law(two_link, "constant"), LOWER, UPPER).complete


def test_one_law_only(two_link: ep.ElasticJointRobot) -> None:
    law = _law(two_link, "constant")
    batch = control.ControllerBatch([law, law])
    with pytest.raises(ep.InvalidArgument, match=r"must be one law.*batched"):
        analysis.certify_equilibria(two_link, batch, LOWER, UPPER)  # type: ignore[arg-type]

    class BatchedGains(control.JointPD):
        @property
        def K_P(self) -> np.ndarray:
            return np.stack([super().K_P, 2.0 * super().K_P])

    batched = BatchedGains(two_link, [0.3, 0.5], 30.0, 5.0, gravity="constant")
    with pytest.raises(ep.InvalidArgument, match=r"`controller`.K_P.*batched gains or targets"):
        analysis.certify_equilibria(two_link, batched, [-np.pi] * 2, [np.pi] * 2)


class BareTomei:
    """A protocol law that does not declare its task map and target."""

    gravity = "constant"
    t_end = 0.0

    def __init__(self, robot: ep.ElasticJointRobot) -> None:
        self.robot = robot
        self.q_d = np.array([0.3, 0.5])
        self.K_P, self.K_D = 30.0 * np.eye(2), 5.0 * np.eye(2)
        self.g_d = robot.arm.gravity(self.q_d)
        self.theta_d = self.q_d + self.g_d / robot.joint_stiffness

    def gravity_biased_motor_position(self, theta_joint):
        return theta_joint - self.g_d / self.robot.joint_stiffness

    def task_error(self, t, q):
        return self.q_d - q, np.eye(2)

    def __call__(self, t, m):
        e = self.q_d - self.gravity_biased_motor_position(m.theta)
        return self.K_P @ e - self.K_D @ m.dtheta + self.g_d


def test_a_law_must_declare_its_task_and_target(two_link: ep.ElasticJointRobot) -> None:
    bare = BareTomei(two_link)
    assert isinstance(bare, analysis.RegulationLaw)  # enough for the other analyses
    with pytest.raises(ep.InvalidArgument, match=r"`task`, `x_d`.*\['task', 'x_d'\]"):
        analysis.certify_equilibria(two_link, bare, [-np.pi] * 2, [np.pi] * 2)  # type: ignore[arg-type]
    bare.task, bare.x_d = None, bare.q_d  # type: ignore[attr-defined]
    result = analysis.assert_unique_equilibrium(two_link, bare, [-np.pi] * 2, [np.pi] * 2)  # type: ignore[arg-type]
    assert np.all((result.roots[0].lower <= bare.q_d) & (bare.q_d <= result.roots[0].upper))
