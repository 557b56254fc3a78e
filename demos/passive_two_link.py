"""Passive elastic two-link arm released under gravity.

The bundled ``two_link`` arm (vertical x-z plane, one series-elastic actuator per joint, Zollo
eqs. 1-2) starts at rest in its start configuration with unloaded springs (θ = q) and no motor
torque. Gravity pulls the links down; the springs deflect and drag the motors along, and the
motor and link damping of the parameter file slowly take the energy out. The replay shows the
motor-side ghost with the deflection exaggerated twenty times (it is below 0.01 rad: the free
motors only load the springs with their own inertia); the figures show q, θ, q − θ and the
energy.

Run: ``elastic-pin demo passive_two_link`` or ``python demos/passive_two_link.py``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from elastic_pin.demos import Progress, single_run

import elastic_pin as ep
from elastic_pin import plots

#: Simulated time when none is given [s].
DURATION = 5.0
#: Sampling period of the (empty) controller and of the recorded result [s].
DT = 2e-3
#: Longest ``duration`` [s] (the record holds about 60 kB per simulated second).
MAX_DURATION = 600.0
#: Options of the viewer (the spring deflection is small, so it is drawn 20 times larger).
VIEWER_OPTIONS: dict[str, Any] = {"deflection_scale": 20.0}
#: Time of the README snapshot [s] and the figure shown beside it.
SNAPSHOT_TIME = 0.45
README_FIGURE = "positions"


def simulate(duration: float | None = None) -> ep.SimulationResult:
    """Release the arm from rest with unloaded springs and no motor torque."""
    t_final = DURATION if duration is None else duration
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = ep.robot_spec("two_link").start_configuration
    x0 = robot.state(q0, theta=q0)  # θ = q: the springs carry nothing yet
    steps = max(1, round(t_final / DT))
    report = Progress(1).run("passive release")
    return ep.simulate(robot, None, x0, t_final=steps * DT, dt_control=DT, progress=report)


def write_outputs(result: ep.SimulationResult, out_dir: Path) -> list[Path]:
    """The figures (positions, energy) and the HTML replay."""
    paths = plots.save_figures(result, out_dir, energy=True)
    paths.append(ep.export_html(result, Path(out_dir) / "replay.html", **VIEWER_OPTIONS))
    return paths


#: Simulate, write the figures and the replay; with ``viewer`` serve the replay live.
run = single_run(simulate, write_outputs, VIEWER_OPTIONS)


if __name__ == "__main__":
    from elastic_pin.demos import script_main

    raise SystemExit(script_main("passive_two_link"))
