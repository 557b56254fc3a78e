"""Zollo et al. 2005, §5, on the bundled Dexter arm: compliance control from motor sensors.

By default the arm is ``dexter_cable``, Dexter as the paper built it (the cable coupling N_p
of the elbow and wrist joints, gearbox friction on the trunk joints 1-2, motor torque limits,
joint stops); ``--robot dexter`` runs the uncoupled, frictionless model without saturation.
The tool moves along a 10 s straight line with a quintic time law from x₀ (tool at
[0.65, 0.45, 0.0] m) to x_d = [0.75, −0.06, 0.35] m, RPY [0, −π/4, 0]; q_d = q_d(T) comes from
pseudo-inverse inverse kinematics along the line, started at the robot's configuration. The
laws are eq. 26 (on-line gravity compensation at θ̃, K_P = diag{330,330,330,12,12,12}, the
paper's Fig. 5) and eq. 6 (constant compensation g(q_d), K_P = diag{120,120,120,12,12,12},
upward: Fig. 6; the reverse, downward move: Fig. 4), both with
K_D = diag{10,10,9,3,2.5,2,0.1,0.1}, plus the lower gain {200,200,200,6,6,6} (Fig. 7), the
variant compensating gravity at the static link estimate q̄(θ), a vertical impact on a load
cell (a horizontal elastic surface hit moving down along z from x_d) for the two K_P (Fig. 8),
and a scan of the move's length with the smooth model's closed-loop eigenvalues at the goal
(the constant compensation's self-motion is unstable there; friction on the trunk may hold it).
The figures, an HTML replay and ``summary.json`` with the measured steady errors and peak
forces go to ``out_dir``.

Run: ``elastic-pin demo zollo_dexter [--robot dexter]`` or ``python demos/zollo_dexter.py``.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from elastic_pin.demos import Progress

import elastic_pin as ep
from elastic_pin import analysis, control

#: Simulated time of each run when none is given [s], the 10 s move and 4 s to settle.
DURATION = 14.0
#: The path's duration T [s] and the controller's sampling period [s].
MOVE_TIME = 10.0
DT = 1e-3
#: Longest ``duration`` [s]: the 16 runs hold about 5 MB per simulated second each.
MAX_DURATION = 120.0
X_D = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])
KP_ONLINE = [330.0] * 3 + [12.0] * 3
KP_CONSTANT = [120.0] * 3 + [12.0] * 3
KP_LOW = [200.0] * 3 + [6.0] * 3
KD = [10.0, 10.0, 9.0, 3.0, 2.5, 2.0, 0.1, 0.1]
#: Where the load cell of the impact test stands (a horizontal surface, normal +z, padded), as
#: a fraction of the vertical move down from x_d.
WALL_FRACTION = 0.6
#: Length of the vertical move down from x_d onto the load cell [m] (Fig. 8).
DROP = 0.2
WALL_STIFFNESS = 5e3  # [N/m]
WALL_DAMPING = 20.0  # [N·s/m]
#: Fractions of the move scanned for the stability of the constant compensation.
SCAN = (0.02, 0.1, 0.3, 1.0)
VIEWER_OPTIONS: dict[str, Any] = {"deflection_scale": 20.0}
#: The robots ``--robot`` offers, the default first: the arm as the paper built it (cable
#: coupling, gearbox friction on the trunk, motor torque limits) and the uncoupled,
#: frictionless model the benchmarks use.
ROBOTS = ("dexter_cable", "dexter")
#: The ``torque_limit`` of ``ep.simulate`` per robot: the motors of ``dexter_cable`` saturate at
#: their peak torques (§5 gives saturation as the reason for the lower K_P of eq. 6);
#: ``dexter`` runs unsaturated as before.
TORQUE_LIMIT: dict[str, str | None] = {"dexter_cable": "robot", "dexter": None}
SNAPSHOT_TIME = 6.0
README_FIGURE = "errors_online_vs_constant"
README_EXTRA_FIGURES = ("contact_force", "stability_scan")
TASK = (0, 1, 2, 3, 4, 5)
#: Simulations the demo runs (six laws, two wall impacts, and two laws per scanned length).
RUNS = 8 + 2 * len(SCAN)


@dataclass
class Run:
    """One closed-loop run: its law, path and result (``None`` if it diverged).

    Attributes:
        label: Name of the run in the figures and the summary.
        law: The Cartesian compliance law that ran.
        path: The straight-line path it tracked.
        result: The simulation, or ``None`` if it diverged.
        diverged_at: Time the simulation diverged in [s], ``None`` if it did not.
    """

    label: str
    law: control.CartesianCompliance
    path: control.QuinticLine
    result: ep.SimulationResult | None
    diverged_at: float | None = None


def plan(robot: ep.ElasticJointRobot, q_start: np.ndarray, x_goal: np.ndarray):
    """The straight line from the current tool pose and q_d = q_d(T) along it (Zollo §5)."""
    path = control.QuinticLine(robot.arm.tool_pose(q_start), x_goal, MOVE_TIME)
    q_d = control.track_path(robot.arm, path, np.linspace(0.0, MOVE_TIME, 101), q_start)[-1]
    return path, q_d


def run_law(
    robot: ep.ElasticJointRobot,
    q_start: np.ndarray,
    x_goal: np.ndarray,
    gravity: str,
    K_P: list[float],
    duration: float,
    label: str,
    progress: Progress,
    environment: ep.Environment | None = None,
    torque_limit: str | None = None,
) -> Run:
    """Simulate one law from rest at q_start; a diverging run is recorded, not raised."""
    path, q_d = plan(robot, q_start, x_goal)
    law = control.CartesianCompliance(
        robot, path, K_P, KD, q_d=q_d, gravity=gravity, t_end=MOVE_TIME
    )
    steps = max(1, round(duration / DT))
    try:
        result = ep.simulate(
            robot,
            law,
            robot.rest_state(q_start),
            t_final=steps * DT,
            dt_control=DT,
            environment=environment,
            torque_limit=torque_limit,
            progress=progress.run(label),
        )
    except ep.SimulationDiverged as exc:
        return Run(label, law, path, None, diverged_at=exc.time)
    return Run(label, law, path, result)


def pose_errors(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """Norms of the position [m] and orientation (RPY) [rad] errors x_d(t) − x(q(t))."""
    assert run.result is not None
    e = np.array(
        [
            control.task_error(run.path(t), pose, TASK)
            for t, pose in zip(run.result.time, run.result.tool_pose, strict=True)
        ]
    )
    return np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)


def simulate(duration: float | None = None, robot: str = ROBOTS[0]) -> dict[str, Any]:
    """All the runs of the demo on bundled ``robot`` (one of ``ROBOTS``), by label, plus the
    stability scan."""
    t_final = DURATION if duration is None else duration
    arm = ep.load_robot(robot)
    assert isinstance(arm, ep.ElasticJointRobot)
    limit = TORQUE_LIMIT[robot]
    q0 = ep.robot_spec(robot).start_configuration
    x0 = arm.arm.tool_pose(q0)
    _, q_goal = plan(arm, q0, X_D)
    progress = Progress(RUNS)
    laws = {
        "online": (q0, X_D, "online", KP_ONLINE, "eq. 26, upward move (Fig. 5)"),
        "constant": (q0, X_D, "constant", KP_CONSTANT, "eq. 6, upward move (Fig. 6)"),
        "online_down": (q_goal, x0, "online", KP_ONLINE, "eq. 26, downward move"),
        "constant_down": (q_goal, x0, "constant", KP_CONSTANT, "eq. 6, downward move (Fig. 4)"),
        "online_low": (q0, X_D, "online", KP_LOW, "eq. 26, lower K_P (Fig. 7)"),
        "static": (q0, X_D, "static", KP_ONLINE, "g(q̄(θ)), upward"),
    }
    runs = {
        name: run_law(arm, start, goal, gravity, KP, t_final, label, progress, torque_limit=limit)
        for name, (start, goal, gravity, KP, label) in laws.items()
    }
    # Fig. 8: a vertical move down from x_d onto a horizontal surface (the load cell on an
    # obstacle), hit along z as in the paper.
    drop = X_D.copy()
    drop[2] -= DROP
    p_wall = X_D[:3] + WALL_FRACTION * (drop[:3] - X_D[:3])
    wall = ep.ElasticWall(p_wall, [0.0, 0.0, 1.0], WALL_STIFFNESS, WALL_DAMPING)
    for name, KP in (("wall_high", KP_ONLINE), ("wall_low", KP_LOW)):
        runs[name] = run_law(
            arm,
            q_goal,
            drop,
            "online",
            KP,
            t_final,
            f"eq. 26 down onto a load cell, K_P = {KP[0]:g} (Fig. 8)",
            progress,
            environment=wall,
            torque_limit=limit,
        )
    scan = stability_scan(arm, q0, x0, t_final, progress, limit)
    return {"robot": arm, "name": robot, "runs": runs, "wall": wall, "scan": scan}


def stability_scan(
    robot: ep.ElasticJointRobot,
    q0: np.ndarray,
    x0: np.ndarray,
    t_final: float,
    progress: Progress,
    torque_limit: str | None = None,
) -> list[dict[str, Any]]:
    """Final errors and the linearized closed loop at (q_d, θ_d) for moves of several lengths.

    The eigenvalues are those of the smooth model (no friction, no stops, no saturation); the
    runs have all three when the robot does.
    """
    rows = []
    for fraction in SCAN:
        goal = x0 + fraction * (X_D - x0)
        row: dict[str, Any] = {"fraction": fraction}
        for gravity, KP in (("constant", KP_CONSTANT), ("online", KP_ONLINE)):
            run = run_law(
                robot,
                q0,
                goal,
                gravity,
                KP,
                t_final,
                f"scan {fraction:.0%} of the move, {gravity}",
                progress,
                torque_limit=torque_limit,
            )
            eig = analysis.closed_loop_eigenvalues(
                robot, _regulator(run.law), robot.rest_state(run.law.q_d)
            )
            final = None
            if run.result is not None:
                pos, ori = pose_errors(run)
                final = {"position_m": float(pos[-1]), "orientation_rad": float(ori[-1])}
            row[gravity] = {
                "final_error": final,
                "joints_at_limit": sorted(
                    {c.joint for c in run.result.joint_limit_contacts} if run.result else set()
                ),
                "max_real_eigenvalue": float(eig.real.max()),
                "diverged_at": run.diverged_at,
                "self_motion_rad": _self_motion(run),
            }
        rows.append(row)
    return rows


def _self_motion(run: Run) -> float | None:
    """How far the links end from q_d, ‖q(t_end) − q_d‖ [rad] (the self-motion of eq. 6)."""
    if run.result is None:
        return None
    return float(np.linalg.norm(run.result.q[-1] - run.law.q_d))


def _regulator(law: control.CartesianCompliance) -> control.CartesianCompliance:
    """The same law with the constant target x_d(T), for the equilibrium analysis."""
    return control.CartesianCompliance(
        law.robot, law.x_d, law.K_P, law.K_D, q_d=law.q_d, gravity=law.gravity
    )


def summary(data: dict[str, Any]) -> dict[str, Any]:
    """The numbers the README quotes: steady errors, peak and steady contact forces."""
    out: dict[str, Any] = {"robot": data["name"], "runs": {}, "scan": data["scan"]}
    for name, run in data["runs"].items():
        if run.result is None:
            out["runs"][name] = {"diverged_at_s": run.diverged_at}
            continue
        pos, ori = pose_errors(run)
        force = np.linalg.norm(run.result.contact_force, axis=1)
        out["runs"][name] = {
            "joint_limit_contacts": _stop_contacts(run.result),
            "label": run.label,
            "final_position_error_mm": 1e3 * float(pos[-1]),
            "final_orientation_error_mrad": 1e3 * float(ori[-1]),
            "max_position_error_mm": 1e3 * float(pos.max()),
            "peak_contact_force_N": float(run.result.peak_contact_force.max()),
            "final_contact_force_N": float(force[-1]),
            "max_motor_torque_Nm": float(np.abs(run.result.u).max()),
        }
    return out


def _stop_contacts(result: ep.SimulationResult) -> list[dict[str, Any]]:
    """The stretches a joint spent at a position limit (its hard stop), for the summary."""
    return [
        {
            "joint": c.joint,
            "side": c.side,
            "start_s": c.start,
            "end_s": c.end,
            "max_penetration_rad": c.max_penetration,
        }
        for c in result.joint_limit_contacts
    ]


def _figures(data: dict[str, Any], out_dir: Path) -> list[Path]:
    from elastic_pin import plots

    runs: dict[str, Run] = data["runs"]
    robot_name = data["name"]

    def errors_figure(name: str, labels: list[tuple[str, str]], title: str) -> Path:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7.5, 5.0), layout="constrained")
        ax_p, ax_o = fig.subplots(2, 1, sharex=True)
        for key, text in labels:
            run = runs[key]
            if run.result is None:
                ax_p.plot([], [], label=f"{text} (diverged at {run.diverged_at:.2f} s)")
                continue
            pos, ori = pose_errors(run)
            ax_p.plot(run.result.time, 1e3 * pos, label=text)
            ax_o.plot(run.result.time, 1e3 * ori, label=text)
        ax_p.set_ylabel("position error ‖p_d − p‖ [mm]")
        ax_o.set_ylabel("orientation error ‖Δrpy‖ [mrad]")
        ax_o.set_xlabel("time [s]")
        for ax in (ax_p, ax_o):
            ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
        ax_p.legend(fontsize=8)
        fig.suptitle(title)
        return plots.save_figure(fig, out_dir / f"{name}.png")

    paths = [
        errors_figure(
            "errors_online_vs_constant",
            [
                ("online", "on-line g(θ̃), K_P = 330/12 (eq. 26, Fig. 5)"),
                ("constant", "constant g(q_d), K_P = 120/12 (eq. 6, Fig. 6)"),
            ],
            f"Zollo Figs. 5 (eq. 26) and 6 (eq. 6): upward move on {robot_name}",
        ),
        errors_figure(
            "errors_downward",
            [
                ("constant_down", "constant g(q_d), K_P = 120/12 (eq. 6, Fig. 4)"),
                ("online_down", "on-line g(θ̃), K_P = 330/12 (eq. 26)"),
            ],
            f"Zollo Fig. 4: downward move (the reverse path) on {robot_name}",
        ),
        errors_figure(
            "errors_lower_gain",
            [
                ("online", "on-line, K_P = 330/12 (Fig. 5)"),
                ("online_low", "on-line, K_P = 200/6 (Fig. 7)"),
            ],
            f"Zollo Figs. 5 and 7: lower proportional gains on {robot_name}",
        ),
        errors_figure(
            "errors_static_estimate",
            [("online", "g(θ̃), eq. 26"), ("static", "g(q̄(θ)), static link estimate")],
            f"Gravity at θ̃ against the static link estimate q̄(θ) on {robot_name} (not in Zollo)",
        ),
    ]
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 3.2), layout="constrained")
    ax = fig.subplots()
    for key in ("wall_high", "wall_low"):
        run = runs[key]
        if run.result is not None:
            ax.plot(run.result.time, run.result.contact_force[:, 2], label=run.label)
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_ylabel("contact force along z [N]")
    fig.suptitle(
        f"Zollo Fig. 8: vertical impact on a load cell, on-line law, two K_P ({robot_name})"
    )
    paths.append(plots.save_figure(fig, out_dir / "contact_force.png"))

    fig = Figure(figsize=(7.5, 3.2), layout="constrained")
    ax = fig.subplots()
    scan = data["scan"]
    fractions = [row["fraction"] for row in scan]
    for gravity, marker in (("constant", "o"), ("online", "s")):
        values = [row[gravity]["max_real_eigenvalue"] for row in scan]
        ax.plot(fractions, values, marker=marker, label=f"{gravity} compensation")
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("length of the move (fraction of x₀ → x_d)")
    ax.set_ylabel("max Re λ at (q_d, θ_d) [1/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(
        f"Smooth-model stability at the goal on {robot_name} (> 0: unstable; not in the paper)"
    )
    paths.append(plots.save_figure(fig, out_dir / "stability_scan.png"))
    return paths


def write_outputs(data: dict[str, Any], out_dir: Path) -> list[Path]:
    """Figures, the replay of the on-line run, and ``summary.json``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = _figures(data, out_dir)
    online = data["runs"]["online"]
    if online.result is not None:
        paths.append(
            ep.export_html(
                online.result, out_dir / "replay.html", target=online.path, **VIEWER_OPTIONS
            )
        )
    numbers = summary(data)
    path = out_dir / "summary.json"
    path.write_text(json.dumps(numbers, indent=2) + "\n")
    paths.append(path)
    for name, row in numbers["runs"].items():
        if "final_position_error_mm" in row:
            print(
                f"  {name:14s} final error {row['final_position_error_mm']:8.3f} mm "
                f"{row['final_orientation_error_mrad']:8.3f} mrad, "
                f"peak force {row['peak_contact_force_N']:6.2f} N",
                file=sys.stderr,
            )
            first: dict[str, float] = {}
            for c in row["joint_limit_contacts"]:
                first.setdefault(c["joint"], c["start_s"])
            if first:
                at = ", ".join(f"{joint} from {t:.2f} s" for joint, t in first.items())
                print(f"  {'':14s} at a joint limit: {at}", file=sys.stderr)
        else:
            print(f"  {name:14s} diverged at {row['diverged_at_s']:.2f} s", file=sys.stderr)
    return paths


def run(
    out_dir: Path,
    duration: float | None = None,
    viewer: bool = False,
    robot: str = ROBOTS[0],
) -> list[Path]:
    """Simulate on ``robot`` (one of ``ROBOTS``), write figures, replay and numbers to
    ``out_dir``; ``viewer`` serves it live."""
    data = simulate(duration, robot)
    paths = write_outputs(data, out_dir)
    online = data["runs"]["online"]
    if viewer and online.result is not None:
        ep.Viewer(online.result.robot, live=True, target=online.path, **VIEWER_OPTIONS).play(
            online.result
        )
    return paths


if __name__ == "__main__":
    from elastic_pin.demos import script_main

    raise SystemExit(script_main("zollo_dexter"))
