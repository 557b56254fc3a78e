"""The figures: what each plot draws (numbers, labels, units) and which files are written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import plots

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def swing() -> ep.SimulationResult:
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = ep.robot_spec("two_link").start_configuration
    return ep.simulate(robot, None, robot.state(q0, theta=q0), t_final=0.3, dt_control=1e-2)


@pytest.fixture(scope="module")
def held_vsa() -> ep.SimulationResult:
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    q, S = np.array([0.3, 0.5]), np.array([20.0, 10.0])
    u = robot.rest_torque(q, S)
    return ep.simulate(robot, lambda t, m: u, robot.rest_state(q, S), t_final=0.2, dt_control=1e-2)


def lines(ax) -> dict[str, np.ndarray]:  # type: ignore[no-untyped-def]
    return {line.get_label(): np.asarray(line.get_ydata()) for line in ax.get_lines()}


def test_positions_show_links_motors_and_deflection(swing: ep.SimulationResult) -> None:
    fig = plots.plot_positions(swing, reference=[0.3, 0.5])
    top, bottom = fig.axes
    assert bottom.get_xlabel() == "time [s]"
    assert top.get_ylabel() == "position [rad]"
    assert bottom.get_ylabel() == "deflection [rad]"
    drawn = lines(top)
    assert np.array_equal(drawn["q1 (joint1)"], swing.q[:, 0])
    assert np.array_equal(drawn["θ2 (motor side)"], swing.theta[:, 1])
    assert np.allclose(drawn["q2,d"], 0.5)
    assert np.allclose(lines(bottom)["q1 − θ1"], swing.q[:, 0] - swing.theta[:, 0])


def test_tracking_errors_are_reference_minus_position(swing: ep.SimulationResult) -> None:
    def reference(t: float) -> np.ndarray:
        return np.array([np.sin(t), 0.0])

    (ax,) = plots.plot_tracking_errors(swing, reference).axes
    assert ax.get_ylabel() == "position error [rad]"
    assert np.allclose(lines(ax)["q1,d − q1"], np.sin(swing.time) - swing.q[:, 0])
    with pytest.raises(ep.InvalidArgument, match="`reference`"):
        plots.plot_tracking_errors(swing, np.zeros((3, 2)))


def test_antagonistic_positions_and_stiffness(held_vsa: ep.SimulationResult) -> None:
    robot = held_vsa.robot
    S = plots.stiffness_history(held_vsa)
    assert np.allclose(S, [robot.stiffness(x) for x in held_vsa.x])  # type: ignore[attr-defined]
    assert np.allclose(S[0], [20.0, 10.0])
    fig = plots.plot_stiffness(held_vsa, reference=[20.0, 12.0])
    top, bottom = fig.axes
    assert top.get_ylabel() == "stiffness [N·m/rad]"
    assert bottom.get_ylabel() == "stiffness error [N·m/rad]"
    assert np.allclose(lines(bottom)["S2,d − S2"], 12.0 - S[:, 1])
    fig = plots.plot_positions(held_vsa)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "position [rad]",
        "deflection [rad]",
        "motor position [rad]",
    ]
    assert np.allclose(lines(fig.axes[2])["β1"], held_vsa.theta[:, 2])
    # The motor-side position is where the transmission torque vanishes.
    q_bar = plots.motor_side_positions(held_vsa)[0]
    x = held_vsa.x[0].copy()
    x[:2] = q_bar
    assert np.allclose(robot.joint_torque(x), 0.0, atol=1e-8)  # type: ignore[attr-defined]


def test_tool_errors_against_a_target(swing: ep.SimulationResult) -> None:
    offset = np.array([0.1, 0.0, -0.2, 0.0, 0.0, 0.0])
    dp, dr = plots.tool_errors(swing, swing.tool_pose + offset)
    assert np.allclose(dp, [0.1, 0.0, -0.2], atol=1e-12)
    assert np.allclose(dr, 0.0, atol=1e-9)
    target = swing.tool_pose[0] + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.2])  # 0.2 rad about z
    _, dr = plots.tool_errors(swing, target)
    assert np.linalg.norm(dr[0]) == pytest.approx(0.2)
    fig = plots.plot_tool_errors(swing, target)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "position error [m]",
        "orientation error [rad]",
    ]
    with pytest.raises(ep.InvalidArgument, match="`target`"):
        plots.tool_errors(swing, np.zeros(3))


def test_contact_torque_and_energy_axes(swing: ep.SimulationResult) -> None:
    (ax,) = plots.plot_contact_force(swing).axes
    assert ax.get_ylabel() == "force on the tool [N]"
    (ax,) = plots.plot_torques(swing).axes
    assert ax.get_ylabel() == "motor torque [N·m]"
    (ax,) = plots.plot_energy(swing).axes
    assert ax.get_ylabel() == "energy [J]"
    assert np.allclose(lines(ax)["kinetic + gravity + elastic"], swing.energy)


def test_save_figures_writes_the_figures_that_apply(
    swing: ep.SimulationResult, held_vsa: ep.SimulationResult, tmp_path: Path
) -> None:
    paths = plots.save_figures(swing, tmp_path / "a", energy=True)
    assert [p.name for p in paths] == ["positions.png", "energy.png"]  # no torque, no contact
    paths = plots.save_figures(
        held_vsa, tmp_path / "b", reference=[0.3, 0.5], target=held_vsa.tool_pose[0], prefix="v_"
    )
    assert [p.name for p in paths] == [
        "v_positions.png",
        "v_tracking_errors.png",
        "v_stiffness.png",
        "v_tool_errors.png",
        "v_torques.png",
    ]
    for path in paths:
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000, path


def test_save_figures_rejects_other_objects(tmp_path: Path) -> None:
    with pytest.raises(ep.InvalidArgument, match="`result`"):
        plots.save_figures(np.zeros(3), tmp_path)  # type: ignore[arg-type]


def test_missing_matplotlib_gives_a_clear_error() -> None:
    code = (
        "import sys\n"
        "sys.modules['matplotlib'] = None\n"
        "import elastic_pin as ep\n"
        "try:\n"
        "    ep.plots\n"
        "except ep.MissingDependency as exc:\n"
        "    assert \"pip install 'elastic-pin[plots]'\" in str(exc), exc\n"
        "    assert isinstance(exc, ImportError)\n"
        "else:\n"
        "    raise SystemExit('no error')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
