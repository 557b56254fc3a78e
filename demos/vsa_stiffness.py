"""Antagonistic two-link VSA holding a pose while its joint stiffness is changed.

The bundled ``two_link_vsa`` arm has two motors per joint pulling through exponential
transmission elements (Palli et al. 2007, eqs. 37-39, 47-51). It holds the start pose q_d while
the stiffness of joint 1 follows a sine between 10 and 50 N·m/rad and joint 2 stays at
20 N·m/rad (the pattern of Palli's Fig. 4). The controller is deliberately simple (the papers'
controllers come with ``elastic_pin.control``): a PD on the motor positions around the static
preset θ_d(t) = ``motor_positions_for(q_d, S_d(t))`` plus the preset's holding torque
``rest_torque(q_d, S_d(t))``. Stiffness is set by co-contraction, so the links barely move;
the residual position error comes from the motors lagging the moving preset. The replay colours
each joint by its stiffness and shows, as a ghost, the link position the motors command without
gravity; the figures show positions, tracking errors, stiffness and stiffness errors, torques.

Run: ``elastic-pin demo vsa_stiffness`` or ``python demos/vsa_stiffness.py``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from elastic_pin.demos import Progress, single_run

import elastic_pin as ep
from elastic_pin import plots

#: Simulated time when none is given [s].
DURATION = 8.0
#: Control period [s] (1 kHz).
DT = 1e-3
#: Longest ``duration`` [s] (the record holds about 0.2 MB per simulated second).
MAX_DURATION = 600.0
#: Mean joint stiffness of the programme [N·m/rad] (joint 1 oscillates around it, joint 2
#: stays constant).
STIFFNESS_MEAN = np.array([30.0, 20.0])
STIFFNESS_AMPLITUDE = np.array([20.0, 0.0])
STIFFNESS_PERIOD = 4.0  # [s]
#: Motor PD gains [N·m/rad] and [N·m·s/rad], about 40 rad/s on a motor of 0.026 kg·m².
MOTOR_KP = 40.0
MOTOR_KD = 2.0
#: The viewer's defaults suit this demo.
VIEWER_OPTIONS: dict[str, Any] = {}
#: Time of the README snapshot [s] (joint 1 at its stiffest) and the figure shown beside it.
SNAPSHOT_TIME = 1.0
README_FIGURE = "stiffness"


def stiffness_reference(t: float) -> np.ndarray:
    """Desired joint stiffness S_d(t) in [N·m/rad], shape ``(2,)``."""
    return STIFFNESS_MEAN + STIFFNESS_AMPLITUDE * np.sin(2.0 * np.pi * t / STIFFNESS_PERIOD)


class MotorPD:
    """u = rest_torque(q_d, S_d) + K_P (θ_d − θ) − K_D θ̇ with θ_d = [α, β] of the preset.

    Args:
        robot: The antagonistic robot.
        q_d: Link positions to hold in [rad], shape ``(n,)``.
        stiffness: Desired joint stiffness as a function of time [s] → ``(n,)`` [N·m/rad].
        kp: Motor position gain in [N·m/rad].
        kd: Motor velocity gain in [N·m·s/rad].
    """

    def __init__(
        self,
        robot: ep.AntagonisticRobot,
        q_d: np.ndarray,
        stiffness: Any,
        kp: float,
        kd: float,
    ) -> None:
        self.robot = robot
        self.q_d = np.array(q_d, dtype=float)
        self.stiffness = stiffness
        self.kp = kp
        self.kd = kd

    def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
        S = self.stiffness(t)
        preset = self.robot.motor_positions_for(self.q_d, S)
        theta_d = np.concatenate((preset.alpha, preset.beta))
        dtheta = np.zeros_like(m.theta) if m.dtheta is None else m.dtheta
        u_rest = self.robot.rest_torque(self.q_d, S)
        return u_rest + self.kp * (theta_d - m.theta) - self.kd * dtheta

    def reset(self) -> None:
        """Nothing to forget: the law keeps no state between samples."""


def simulate(duration: float | None = None) -> ep.SimulationResult:
    """Hold the start pose under the stiffness programme, starting at rest on the preset."""
    t_final = DURATION if duration is None else duration
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    q_d = ep.robot_spec("two_link_vsa").start_configuration
    controller = MotorPD(robot, q_d, stiffness_reference, MOTOR_KP, MOTOR_KD)
    x0 = robot.rest_state(q_d, stiffness_reference(0.0))
    steps = max(1, round(t_final / DT))
    report = Progress(1).run("stiffness programme")
    return ep.simulate(robot, controller, x0, t_final=steps * DT, dt_control=DT, progress=report)


def write_outputs(result: ep.SimulationResult, out_dir: Path) -> list[Path]:
    """Positions, tracking and stiffness errors, torques, and the HTML replay."""
    q_d = ep.robot_spec("two_link_vsa").start_configuration
    paths = plots.save_figures(
        result, out_dir, reference=q_d, stiffness_reference=stiffness_reference
    )
    paths.append(ep.export_html(result, Path(out_dir) / "replay.html", **VIEWER_OPTIONS))
    return paths


#: Simulate, write the figures and the replay; with ``viewer`` serve the replay live.
run = single_run(simulate, write_outputs, VIEWER_OPTIONS)


if __name__ == "__main__":
    from elastic_pin.demos import script_main

    raise SystemExit(script_main("vsa_stiffness"))
