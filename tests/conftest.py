"""Shared fixtures: the bundled arms, a one-link pendulum with closed forms, random states,
the two-link compliance law of the analysis tests."""

from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control

DATA = Path(__file__).parent / "data"
BUNDLED_ELASTIC = ("two_link", "dexter", "dexter_cable")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "browser: needs headless Chromium")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20070410)


@pytest.fixture(params=BUNDLED_ELASTIC)
def robot(request: pytest.FixtureRequest) -> ep.ElasticJointRobot:
    r = ep.load_robot(request.param)
    assert isinstance(r, ep.ElasticJointRobot)
    return r


@pytest.fixture
def one_link_path() -> Path:
    return DATA / "one_link.urdf"


#: The stops of the limited one-link pendulum [rad].
LIMITED_UPPER = 0.5


def _limited_urdf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    text = (DATA / "one_link.urdf").read_text()
    text = text.replace(
        'lower="-3.14159" upper="3.14159"', f'lower="-{LIMITED_UPPER}" upper="{LIMITED_UPPER}"'
    )
    path = tmp_path_factory.mktemp("urdf") / "limited.urdf"
    path.write_text(text)
    return path


def _weightless(arm: ep.Arm) -> ep.Arm:
    arm.model.gravity.linear = np.zeros(3)  # the test's own model: no gravity, so LTI
    return arm


@pytest.fixture(scope="module")
def limited_arm(tmp_path_factory: pytest.TempPathFactory) -> ep.Arm:
    """The one-link pendulum of tests/data with limits ±0.5 rad."""
    return ep.load_arm(_limited_urdf(tmp_path_factory))


@pytest.fixture(scope="module")
def weightless_limited_arm(tmp_path_factory: pytest.TempPathFactory) -> ep.Arm:
    """The one-link pendulum with limits ±0.5 rad and no gravity (a linear plant)."""
    return _weightless(ep.load_arm(_limited_urdf(tmp_path_factory)))


@pytest.fixture
def weightless_one_link() -> ep.Arm:
    """The one-link pendulum of tests/data without gravity (a linear plant), a fresh arm."""
    return _weightless(ep.load_arm(DATA / "one_link.urdf"))


@pytest.fixture(scope="module")
def two_link_robot() -> ep.ElasticJointRobot:
    """The bundled two-link elastic-joint arm."""
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot


@pytest.fixture(scope="module")
def two_link_swing(two_link_robot: ep.ElasticJointRobot) -> ep.SimulationResult:
    """0.5 s of the two-link arm swinging freely from its start configuration, unloaded."""
    q0 = ep.robot_spec("two_link").start_configuration
    x0 = two_link_robot.state(q0, theta=q0)
    return ep.simulate(two_link_robot, None, x0, t_final=0.5, dt_control=1e-2)


@pytest.fixture(scope="module")
def two_link_vsa() -> ep.AntagonisticRobot:
    """The bundled two-link arm with antagonistic joints."""
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    return robot


def numeric_jacobian(f, x: np.ndarray, h: float) -> np.ndarray:
    """Central-difference Jacobian of ``f`` at ``x`` with step ``h`` (columns: ∂f/∂x_i)."""
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(cols, axis=-1)


def random_state(robot: ep.ActuatedRobot, rng: np.random.Generator) -> np.ndarray:
    """A random state: configuration within limits, moderate velocities and deflections."""
    n = robot.n
    q = robot.arm.random_configuration(rng)
    x = np.asarray(robot.rest_state(q), dtype=float).copy()
    x[n : 2 * n] = rng.uniform(-1.0, 1.0, n)
    x[2 * n : 3 * n] += rng.uniform(-0.01, 0.01, n)
    x[3 * n : 4 * n] = rng.uniform(-1.0, 1.0, n)
    return x


def chromium_or_skip() -> str:
    """The Chromium executable, or skip the test where there is none."""
    from elastic_pin.viz.chromium import find_chromium

    exe = find_chromium()
    if exe is None:
        pytest.skip(
            "no Chromium on this machine: .ci/run installs Debian's `chromium` package; "
            "elsewhere install it or set $ELASTIC_PIN_CHROMIUM"
        )
    return exe


def built_meshes(page: Path, time_budget_ms: int = 1500) -> int:
    """How many three.js meshes an exported page builds under elastic-pin's root in Chromium."""
    from elastic_pin.viz.chromium import chromium_command

    chromium = chromium_or_skip()
    with tempfile.TemporaryDirectory() as profile:
        cmd = chromium_command(
            chromium, profile, width=400, height=300, time_budget_ms=time_budget_ms
        )
        out = subprocess.run(
            [*cmd, "--dump-dom", page.resolve().as_uri()],
            capture_output=True,
            text=True,
            timeout=180,
            check=True,
        ).stdout
    match = re.search(r'data-elastic-pin-meshes="(\d+)"', out)
    assert match, "the page's script did not finish"
    return int(match.group(1))


def two_link_compliance(gravity: str, KP: float = 3000.0) -> control.CartesianCompliance:
    """Zollo's Cartesian law on the two-link arm, x and z of the tool at q_d = (−0.37, 1.67)."""
    robot = ep.load_robot("two_link")
    q_d = np.array([-0.37, 1.67])
    return control.CartesianCompliance(
        robot, robot.arm.tool_pose(q_d)[[0, 2]], KP, 5.0, q_d=q_d, gravity=gravity
    )
