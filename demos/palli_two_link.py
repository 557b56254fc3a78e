"""Palli et al. 2007, §VI, Figs. 3-4: decoupled position and stiffness control of a two-link arm.

The bundled ``two_link_vsa`` (two motors per joint, exponential elements, eqs. 47-52) runs the
static feedback linearization of eq. 23 with the outer law of eqs. 30-31, gains from the CARE
with diagonal weights. As in the paper only positions are measured (links and motors); the
velocities come from sampled second-order state-variable filters (Butterworth, 300 rad/s,
Tustin, advanced once per 1 ms control sample). The joint references combine filtered steps
(joint 1), a sinusoid (joint 2) and a coordinated move of both joints; the stiffness of joint 1
follows a sinusoid between 15 and 45 N·m/rad while joint 2 stays at 15 N·m/rad. The same
references also run with the exact state, and with a constant stiffness reference, to measure
what the filters cost and how little the stiffness programme moves the links. Figures: Fig. 3
(positions and tracking errors), Fig. 4 (stiffnesses and stiffness errors), positions with
the motor side, torques; an HTML replay in which the joints' stiffness discs change; and
``summary.json`` with the numbers quoted in the README.

Run: ``elastic-pin demo palli_two_link`` or ``python demos/palli_two_link.py``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from elastic_pin.demos import Progress

import elastic_pin as ep
from elastic_pin import control

#: Simulated time when none is given [s].
DURATION = 10.0
#: Control period [s] (1 kHz), also the filters' sampling period.
DT = 1e-3
#: Longest ``duration`` [s]: the three runs hold about 0.4 MB per simulated second each.
MAX_DURATION = 600.0
#: Start pose [rad] (the bundled start configuration).
Q0 = np.array([0.3, 0.5])
#: CARE weights of the chains [e, ė, ë, e⁽³⁾] and [e_S, ė_S] (input weight 1).
POSITION_WEIGHTS = [1e8, 1e6, 1e3, 1.0]
STIFFNESS_WEIGHTS = [1e5, 10.0]
#: Options of the state-variable filters (order, bandwidth [rad/s], discretization).
FILTER: dict[str, Any] = {"order": 2, "bandwidth": 300.0, "method": "tustin"}
#: The viewer's defaults suit this demo (stiffness discs on the joints).
VIEWER_OPTIONS: dict[str, Any] = {}
#: Time of the README snapshot [s] (joint 1 at its stiffest) and the figures shown.
SNAPSHOT_TIME = 6.0
README_FIGURE = "stiffness"
README_EXTRA_FIGURES = ("fig3_positions",)


def position_reference() -> control.Reference:
    """q_d(t) [rad]: joint-1 steps at 1 s and 4.5 s (filter ω = 6 rad/s, order 5, C⁴), a
    0.4 Hz cosine of 0.3 rad on joint 2, and from 7 s to 8.5 s a coordinated move of both
    joints by (+0.4, −0.5) rad (degree-9 rest-to-rest law, C⁴)."""
    steps = control.FilteredSteps(Q0, [1.0, 4.5], [[0.8, 0.5], [0.2, 0.5]], bandwidth=6.0, order=5)
    wave = control.Sinusoid([0.0, 0.3], 0.4, phase=np.pi / 2, offset=[0.0, -0.3])
    move = control.PolynomialSegments([7.0, 8.5], [[0.0, 0.0], [0.4, -0.5]], continuity=4)
    return steps + wave + move


def stiffness_reference(varying: bool = True) -> control.Reference:
    """S_d(t) [N·m/rad]: joint 1 30 − 15 cos(2πt/4) (15 … 45), joint 2 constant 15."""
    if not varying:
        return control.Constant([30.0, 15.0])
    return control.Constant([30.0, 15.0]) + control.Sinusoid([15.0, 0.0], 0.25, phase=-np.pi / 2)


def make_law(robot: ep.AntagonisticRobot, varying: bool = True) -> control.FeedbackLinearization:
    """The feedback-linearizing law of the demo, with gains from the CARE weights above.

    Args:
        robot: The antagonistic two-link arm.
        varying: Track the varying stiffness reference (else a constant one).

    Returns:
        The law tracking :func:`position_reference` and :func:`stiffness_reference`.
    """
    gains = control.FeedbackGains.from_care(robot.n, POSITION_WEIGHTS, STIFFNESS_WEIGHTS)
    return control.FeedbackLinearization(
        robot, position_reference(), stiffness_reference(varying), gains
    )


def _run(
    robot: ep.AntagonisticRobot,
    law: control.FeedbackLinearization,
    t_final: float,
    filters: bool,
    progress: Callable[[float, float], None],
) -> ep.SimulationResult:
    sensors: Any = (
        control.FilteredSensors(robot, DT, **FILTER) if filters else ("theta", "dtheta", "q", "dq")
    )
    steps = max(1, round(t_final / DT))
    # Start on the reference (zero tracking errors, links and motors at rest).
    x0 = law.reference_state(0.0)
    return ep.simulate(
        robot, law, x0, t_final=steps * DT, dt_control=DT, sensors=sensors, progress=progress
    )


def simulate(duration: float | None = None) -> dict[str, Any]:
    """The filtered run (the paper's set-up), the exact-state run, the constant-stiffness run."""
    t_final = DURATION if duration is None else duration
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    law = make_law(robot)
    progress = Progress(3)
    filtered = _run(robot, law, t_final, True, progress.run("state-variable filters (Palli §VI)"))
    exact = _run(robot, law, t_final, False, progress.run("exact state"))
    constant = _run(
        robot,
        make_law(robot, varying=False),
        t_final,
        True,
        progress.run("filters, constant stiffness reference"),
    )
    return {"robot": robot, "law": law, "filtered": filtered, "exact": exact, "constant": constant}


def _errors(
    law: control.FeedbackLinearization, result: ep.SimulationResult
) -> tuple[np.ndarray, np.ndarray]:
    robot = result.robot
    assert isinstance(robot, ep.AntagonisticRobot)
    qd = np.array([law.position_reference(t) for t in result.time])
    Sd = np.array([law.stiffness_reference(t) for t in result.time])
    S = np.array([robot.stiffness(x) for x in result.x])
    return qd - result.q, Sd - S


def summary(data: dict[str, Any]) -> dict[str, Any]:
    """The numbers the README quotes (maxima over the run, per joint)."""
    law = data["law"]
    out: dict[str, Any] = {
        "gains": {
            "position_poles": [str(p) for p in np.round(law.gains.position_poles[0], 3)],
            "stiffness_poles": [str(p) for p in np.round(law.gains.stiffness_poles[0], 3)],
        },
        "filter": FILTER,
        "dt_control_s": DT,
    }
    for name in ("filtered", "exact"):
        eq, es = _errors(law, data[name])
        out[name] = {
            "max_position_error_rad": np.abs(eq).max(axis=0).tolist(),
            "rms_position_error_rad": np.sqrt((eq**2).mean(axis=0)).tolist(),
            "max_stiffness_error_Nm_per_rad": np.abs(es).max(axis=0).tolist(),
            "max_motor_torque_Nm": float(np.abs(data[name].u).max()),
        }
    moved = np.abs(data["filtered"].q - data["constant"].q).max(axis=0)
    out["links_moved_by_the_stiffness_programme_rad"] = moved.tolist()
    return out


def _fig3(data: dict[str, Any], out_dir: Path) -> Path:
    from matplotlib.figure import Figure

    from elastic_pin import plots

    law, result = data["law"], data["filtered"]
    eq, _ = _errors(law, result)
    qd = np.array([law.position_reference(t) for t in result.time])
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax_q, ax_e = fig.subplots(2, 1, sharex=True)
    for i, colour in enumerate(("tab:blue", "tab:orange")):
        ax_q.plot(result.time, result.q[:, i], color=colour, label=f"q{i + 1}")
        ax_q.plot(result.time, qd[:, i], color=colour, linestyle=":", label=f"q{i + 1},d")
        ax_e.plot(result.time, 1e3 * eq[:, i], color=colour, label=f"q{i + 1},d − q{i + 1}")
    ax_q.set_ylabel("joint position [rad]")
    ax_e.set_ylabel("tracking error [mrad]")
    ax_e.set_xlabel("time [s]")
    for ax in (ax_q, ax_e):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    fig.suptitle("Palli Fig. 3: joint positions and tracking errors (state-variable filters)")
    return plots.save_figure(fig, out_dir / "fig3_positions.png")


def write_outputs(data: dict[str, Any], out_dir: Path) -> list[Path]:
    """Figs. 3-4, the library's standard figures, the replay and ``summary.json``."""
    from elastic_pin import plots

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    law, result = data["law"], data["filtered"]
    paths = [_fig3(data, out_dir)]
    paths += plots.save_figures(
        result,
        out_dir,
        reference=law.position_reference,
        stiffness_reference=law.stiffness_reference,
    )
    paths.append(ep.export_html(result, out_dir / "replay.html", **VIEWER_OPTIONS))
    numbers = summary(data)
    path = out_dir / "summary.json"
    path.write_text(json.dumps(numbers, indent=2) + "\n")
    paths.append(path)
    for name in ("filtered", "exact"):
        row = numbers[name]
        print(
            f"  {name:9s} max |q_d - q| {np.max(row['max_position_error_rad']):.2e} rad, "
            f"max |S_d - S| {np.max(row['max_stiffness_error_Nm_per_rad']):.3f} N·m/rad",
            file=sys.stderr,
        )
    moved = np.max(numbers["links_moved_by_the_stiffness_programme_rad"])
    print(f"  the stiffness programme moves the links by {moved:.2e} rad", file=sys.stderr)
    return paths


def run(out_dir: Path, duration: float | None = None, viewer: bool = False) -> list[Path]:
    """Simulate, write figures, replay and numbers to ``out_dir``; ``viewer`` serves it live."""
    data = simulate(duration)
    paths = write_outputs(data, out_dir)
    if viewer:
        ep.Viewer(data["filtered"].robot, live=True, **VIEWER_OPTIONS).play(data["filtered"])
    return paths


if __name__ == "__main__":
    from elastic_pin.demos import script_main

    raise SystemExit(script_main("palli_two_link"))
