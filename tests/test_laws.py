"""The protocol through which the analysis takes control laws (elastic_pin/analysis/laws.py),
and the analysis's independence from the controllers."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import analysis, control

ANALYSIS = Path(analysis.__file__).parent


def test_importing_the_analysis_does_not_import_the_controllers() -> None:
    probe = (
        "import sys\n"
        "import elastic_pin.analysis\n"
        "print(sorted(m for m in sys.modules if m.startswith('elastic_pin.control')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]", out


def test_no_analysis_module_imports_an_upper_layer() -> None:
    """Not even lazily inside a function: every import statement of the package is checked."""
    upper = ("elastic_pin.control", "elastic_pin.demos", "elastic_pin.viz", "elastic_pin.plots")
    files = sorted(ANALYSIS.glob("*.py"))
    assert {f.name for f in files} >= {"laws.py", "uniqueness.py", "lyapunov_function.py"}
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                # Resolve relative imports against the package elastic_pin.analysis.
                base = ["elastic_pin", "analysis"][: 3 - node.level] if node.level else []
                module = ".".join([*base, *([node.module] if node.module else [])])
                names = [module] + [f"{module}.{alias.name}" for alias in node.names]
            else:
                continue
            for name in names:
                assert not name.startswith(upper), f"{path.name} imports {name}"


def laws(robot: ep.ElasticJointRobot, q_d: np.ndarray):
    task = list(control.default_task(robot.arm))
    for gravity in ("constant", "online", "static"):
        yield control.CartesianCompliance(
            robot, robot.arm.tool_pose(q_d)[task], 300.0, 2.0, q_d=q_d, gravity=gravity
        )
        yield control.JointPD(robot, q_d, 50.0, 2.0, gravity=gravity)


@pytest.mark.parametrize("name", ["two_link", "dexter"])
def test_the_controllers_satisfy_the_regulation_law_protocol(name: str) -> None:
    robot = ep.load_robot(name)
    n = robot.n
    q_d = robot.arm.random_configuration(np.random.default_rng(8)) * 0.5
    for law in laws(robot, q_d):
        assert isinstance(law, analysis.RegulationLaw)
        assert analysis.as_regulation_law(law) is law
        assert law.robot is robot and law.gravity in analysis.GRAVITY_MODES
        assert np.array_equal(law.q_d, q_d) and law.t_end == 0.0
        assert np.array_equal(law.g_d, robot.arm.gravity(q_d))
        assert np.allclose(law.theta_d, q_d + law.g_d / robot.joint_stiffness, rtol=1e-15)
        theta = q_d + 0.1
        assert np.allclose(
            law.gravity_biased_motor_position(theta), theta - law.g_d / robot.joint_stiffness
        )
        e, J = law.task_error(0.0, q_d)
        m = law.K_P.shape[0]
        assert e.shape == (m,) and J.shape == (m, n) and law.K_D.shape == (n, n)
        assert np.allclose(e, 0.0, atol=1e-9)  # the target is reached at q_d
        u = law(0.0, robot.measure(robot.rest_state(q_d)))
        assert np.asarray(u).shape == (robot.nu,)


class TomeiLaw:
    """Tomei's joint PD with constant gravity compensation, written without elastic_pin.control:
    u = K_P(q_d − θ̃) − K_D θ̇ + g(q_d)."""

    gravity = "constant"
    t_end = 0.0

    def __init__(self, robot: ep.ElasticJointRobot, q_d, kp: float, kd: float) -> None:
        self.robot = robot
        self.q_d = np.asarray(q_d, dtype=float)
        self.K_P = kp * np.eye(robot.n)
        self.K_D = kd * np.eye(robot.n)
        self.g_d = robot.arm.gravity(self.q_d)
        self.theta_d = self.q_d + self.g_d / robot.joint_stiffness

    def gravity_biased_motor_position(self, theta_joint):
        return theta_joint - self.g_d / self.robot.joint_stiffness

    def task_error(self, t, q):
        return self.q_d - q, np.eye(self.robot.n)

    def __call__(self, t, m):
        e = self.q_d - self.gravity_biased_motor_position(m.theta)
        return self.K_P @ e - self.K_D @ m.dtheta + self.g_d


def test_a_law_of_ones_own_is_analysed_like_the_librarys() -> None:
    robot = ep.load_robot("two_link")
    q_d = np.array([0.3, 0.6])
    mine = TomeiLaw(robot, q_d, 80.0, 2.0)
    theirs = control.JointPD(robot, q_d, 80.0, 2.0, gravity="constant")
    assert isinstance(mine, analysis.RegulationLaw)
    assert analysis.uniqueness_margin(robot, mine) == analysis.uniqueness_margin(robot, theirs)
    x = robot.rest_state(q_d + np.array([0.2, -0.1]))
    assert analysis.lyapunov(mine, x) == pytest.approx(analysis.lyapunov(theirs, x), rel=1e-12)
    (eq_mine,) = analysis.find_equilibria(robot, mine, [-0.5, 0.0], [1.0, 1.5], starts=5)
    (eq_theirs,) = analysis.find_equilibria(robot, theirs, [-0.5, 0.0], [1.0, 1.5], starts=5)
    assert np.allclose(eq_mine.q, eq_theirs.q, rtol=0, atol=1e-12) and eq_mine.stable


def test_anything_else_is_refused_with_the_missing_members() -> None:
    robot = ep.load_robot("two_link")
    with pytest.raises(ep.InvalidArgument, match=r"`controller` must be a regulation law.*'K_P'"):
        analysis.uniqueness_margin(robot, lambda t, m: np.zeros(2))  # type: ignore[arg-type]
    vsa_law = TomeiLaw(robot, [0.0, 0.0], 1.0, 1.0)
    vsa_law.robot = ep.load_robot("two_link_vsa")  # type: ignore[assignment]
    with pytest.raises(ep.InvalidArgument, match="ElasticJointRobot"):
        analysis.lyapunov(vsa_law, np.zeros(12))
