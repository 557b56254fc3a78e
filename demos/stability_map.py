"""Stability map of Zollo et al. 2005's compliance laws on Dexter: move length × proportional gain.

Zollo §5 reports that the Cartesian compliance law with constant gravity compensation g(q_d)
(eq. 6) is stable for small displacements and unstable for large ones, and that the on-line
compensation g(θ̃) (eq. 26) removes the problem. This demo maps both laws on ``dexter_cable``
(the arm as built: cable coupling, trunk gearbox friction, motor torque limits, joint stops)
and ``dexter`` (uncoupled, frictionless, unsaturated) over the length of the move (fractions
``FRACTIONS`` of the §5 move from x₀ to x_d, along the same 10 s quintic straight line, q_d from
inverse kinematics, the setup of :mod:`elastic_pin.demos.zollo_dexter`) and a scale of the
paper's K_P (``KP_SCALES``, log-spaced around K_P = diag{120, 120, 120, 12, 12, 12} for eq. 6
and diag{330, 330, 330, 12, 12, 12} for eq. 26; K_D as in the paper). Each point is simulated
for ``DURATION`` (the move and 4 s to settle) and classified: ``diverged`` (the simulation
diverged, or the tool still moves more than ``MOVING`` in the last ``WINDOW`` without its error
shrinking), ``settling`` (it still moves that much, but mostly towards the goal: the error fell
by at least half the distance moved in the window; a slow, stable approach), ``joint_limit`` (a
joint on its stop in that window) or ``converged``; its steady error is the tool position
error ‖p_d − p(t_end)‖ [m]. ``converged`` and ``settling`` count as stable. The points run
through :func:`elastic_pin.sweep`, one sweep per (robot, law), on local processes or, with
``--client tcp://host:8786``, on a Dask cluster.

Outputs in ``out_dir``: ``stability_map.png`` (four panels, robot × law, colour log10 of the
steady error, marks for diverged and joint-limit points), ``stability_map.nc`` (the dataset)
and ``summary.json`` (per panel the largest stable move per K_P scale, and the paper's
statements as read off the map).

Run: ``elastic-pin demo stability_map [--client tcp://host:8786]`` or
``python demos/stability_map.py``.
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from elastic_pin.demos import zollo_dexter as zollo

import elastic_pin as ep
from elastic_pin import control
from elastic_pin.errors import InvalidArgument

#: Simulated time of each point [s], the 10 s move and 4 s to settle (as zollo_dexter).
DURATION = 14.0
DT = zollo.DT
#: Longest ``duration`` [s] (a point keeps one run in memory at a time, about 5 MB per second).
MAX_DURATION = 120.0
#: Lengths of the move, as fractions of the §5 move x₀ → x_d.
FRACTIONS = (0.02, 0.1, 0.3, 1.0)
#: Scales of the paper's K_P of each law.
KP_SCALES = (0.25, 0.5, 1.0, 2.0, 4.0)
#: The robots and laws of the four panels (law → the paper's K_P).
PANEL_ROBOTS = ("dexter_cable", "dexter")
LAWS: dict[str, list[float]] = {"constant": zollo.KP_CONSTANT, "online": zollo.KP_ONLINE}
LAW_LABELS = {"constant": "eq. 6, constant g(q_d)", "online": "eq. 26, on-line g(θ̃)"}
#: A point whose tool moves more than this in the last ``WINDOW`` is still moving [m].
MOVING = 1e-3
#: The end window of a run in which motion and joint stops are looked at [s] (a quarter of
#: the run when that is shorter).
WINDOW = 1.0
#: The classes of a point, in the dataset's ``outcome``.
OUTCOMES = ("converged", "settling", "joint_limit", "diverged")
#: The classes counted as stable.
STABLE = ("converged", "settling")
VIEWER_OPTIONS: dict[str, Any] = {}
SNAPSHOT_TIME = 0.0
README_FIGURE = "stability_map"
#: The demo writes no HTML replay (``docs/make_images.py`` takes its figure only).
REPLAY = False
#: The demo runs sweeps, ``--client`` reaches ``run(..., client=ADDRESS)``.
SWEEP = True


@functools.cache
def _setup(robot: str) -> tuple[ep.ElasticJointRobot, np.ndarray, np.ndarray]:
    """The robot, its start configuration and start tool pose (once per worker process)."""
    arm = ep.load_robot(robot)
    assert isinstance(arm, ep.ElasticJointRobot)
    q0 = ep.robot_spec(robot).start_configuration
    return arm, q0, arm.arm.tool_pose(q0)


def point(robot: str, law: str, duration: float, fraction: float, kp_scale: float) -> dict:
    """Simulate one point of the map and classify it.

    Args:
        robot: ``dexter_cable`` or ``dexter``.
        law: ``constant`` (eq. 6) or ``online`` (eq. 26).
        duration: Simulated time [s].
        fraction: Length of the move, a fraction of x₀ → x_d.
        kp_scale: Scale of the paper's K_P of the law.

    Returns:
        ``outcome`` (one of ``OUTCOMES``), ``position_error`` [m] and ``orientation_error``
        [rad] at the end (NaN when the run diverged), ``drift`` (tool motion in the end window
        [m]), ``error_change`` (change of the position error over that window [m]),
        ``at_joint_limit`` (a joint on its stop in the end window), ``diverged_at``
        (time of a divergence [s], NaN if none).
    """
    arm, q0, x0 = _setup(robot)
    goal = x0 + fraction * (zollo.X_D - x0)
    path, q_d = zollo.plan(arm, q0, goal)
    K_P = [kp_scale * k for k in LAWS[law]]
    compliance = control.CartesianCompliance(
        arm, path, K_P, zollo.KD, q_d=q_d, gravity=law, t_end=zollo.MOVE_TIME
    )
    steps = max(1, round(duration / DT))
    nan = float("nan")
    try:
        result = ep.simulate(
            arm,
            compliance,
            arm.rest_state(q0),
            t_final=steps * DT,
            dt_control=DT,
            torque_limit=zollo.TORQUE_LIMIT[robot],
        )
    except ep.SimulationDiverged as exc:
        return {
            "outcome": "diverged",
            "position_error": nan,
            "orientation_error": nan,
            "drift": nan,
            "error_change": nan,
            "at_joint_limit": False,
            "diverged_at": float(exc.time),
        }
    return {**classify(arm, result, goal), "diverged_at": nan}


def classify(
    arm: ep.ElasticJointRobot, result: ep.SimulationResult, goal: np.ndarray
) -> dict[str, Any]:
    """Steady errors and the class of a finished run (see the module docstring)."""
    t_end = float(result.time[-1])
    window = min(WINDOW, 0.25 * t_end)
    start = int(np.searchsorted(result.time, t_end - window))
    p_end = arm.arm.tool_pose(result.q[-1])
    p_start = arm.arm.tool_pose(result.q[start])
    e = control.task_error(goal, p_end, zollo.TASK)
    error = float(np.linalg.norm(e[:3]))
    change = error - float(np.linalg.norm(goal[:3] - p_start[:3]))
    drift = float(np.linalg.norm(p_end[:3] - p_start[:3]))
    assert result.at_joint_limit is not None
    at_limit = bool(np.any(result.at_joint_limit[start:] != 0))
    if not result.success:
        outcome = "diverged"
    elif drift > MOVING:
        outcome = "settling" if -change >= 0.5 * drift and not at_limit else "diverged"
    elif at_limit:
        outcome = "joint_limit"
    else:
        outcome = "converged"
    return {
        "outcome": outcome,
        "position_error": error,
        "orientation_error": float(np.linalg.norm(e[3:])),
        "drift": drift,
        "error_change": change,
        "at_joint_limit": at_limit,
    }


def simulate(
    duration: float | None = None,
    client: str | None = None,
    fractions: tuple[float, ...] = FRACTIONS,
    kp_scales: tuple[float, ...] = KP_SCALES,
    workers: int | None = None,
    store: Path | None = None,
) -> Any:
    """The map: one :func:`elastic_pin.sweep` per (robot, law), combined into one dataset with
    dims ``robot``, ``law``, ``fraction`` and ``kp_scale``; with ``store`` (a folder) each panel
    keeps its finished points in ``store/ROBOT_LAW.zarr`` and a rerun skips them."""
    import xarray as xr

    t_final = DURATION if duration is None else duration
    grid = {"fraction": list(fractions), "kp_scale": list(kp_scales)}
    rows = []
    for robot in PANEL_ROBOTS:
        panels = []
        for law in LAWS:
            print(f"{robot}, {LAW_LABELS[law]}:", file=sys.stderr, flush=True)
            run = functools.partial(point, robot, law, t_final)
            options: dict[str, Any] = {"client": client} if client else {"workers": workers}
            if store is not None:
                options["store"] = Path(store) / f"{robot}_{law}.zarr"
            panels.append(ep.sweep(run, grid, **options))
        rows.append(xr.concat(panels, dim=xr.DataArray(list(LAWS), dims="law")))
    data = xr.concat(rows, dim=xr.DataArray(list(PANEL_ROBOTS), dims="robot"))
    data.attrs = {"duration_s": t_final, "moving_m": MOVING, "window_s": WINDOW}
    return data


def summary(data: Any) -> dict[str, Any]:
    """Per panel: the largest stable (converged or settling) move per K_P scale, and the
    paper's claims read off the map."""
    out: dict[str, Any] = {"duration_s": float(data.attrs["duration_s"]), "panels": {}}
    fractions = data["fraction"].values.tolist()
    for robot in data["robot"].values.tolist():
        for law in data["law"].values.tolist():
            panel = data.sel(robot=robot, law=law)
            per_scale: dict[str, dict[str, Any]] = {}
            for scale in panel["kp_scale"].values.tolist():
                column = panel.sel(kp_scale=scale)
                stable = [
                    o in STABLE and s == "ok"
                    for o, s in zip(column["outcome"].values, column["status"].values, strict=True)
                ]
                up_to = None
                for f, ok in zip(fractions, stable, strict=True):
                    if not ok:
                        break
                    up_to = f
                per_scale[f"{scale:g}"] = {
                    "largest_stable_fraction": max(
                        (f for f, ok in zip(fractions, stable, strict=True) if ok), default=None
                    ),
                    "stable_up_to_fraction": up_to,
                    "outcomes": [str(o) for o in column["outcome"].values],
                    "position_error_m": [_number(e) for e in column["position_error"].values],
                }
            outcome = panel["outcome"].values
            entry: dict[str, Any] = {
                "fractions": fractions,
                "counts": {o: int((outcome == o).sum()) for o in OUTCOMES},
                "errors": int((panel["status"].values != "ok").sum()),
                "per_kp_scale": per_scale,
            }
            if law == "constant":
                holds = {
                    k: v["outcomes"][0] in STABLE and v["outcomes"][-1] not in STABLE
                    for k, v in per_scale.items()
                }
                entry["paper_statement"] = "stable for small displacements, unstable for large"
                entry["statement_holds_per_kp_scale"] = holds
                entry["statement_holds_at_paper_gain"] = holds.get("1")
            else:
                entry["paper_statement"] = "stable over the whole range"
                entry["statement_holds"] = bool(np.isin(outcome, STABLE).all())
            out["panels"][f"{robot}/{law}"] = entry
    return out


def _number(value: float) -> float | None:
    return None if not np.isfinite(value) else float(value)


def figure(data: Any, out_dir: Path) -> Path:
    """The four panels: colour log10 steady error (its value in mm written in each cell),
    marks for diverged, joint-limit and failed points."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from elastic_pin import plots

    fractions = data["fraction"].values
    scales = data["kp_scale"].values
    error = data["position_error"].values.astype(float)
    finite = error[np.isfinite(error) & (error > 0)]
    low, high = (np.log10(finite.min()), np.log10(finite.max())) if finite.size else (-4, 0)
    fig = Figure(figsize=(9.5, 7.5), layout="constrained")
    axes = fig.subplots(len(data["robot"]), len(data["law"]), squeeze=False)
    mesh = None
    for r, robot in enumerate(data["robot"].values):
        for c, law in enumerate(data["law"].values):
            ax = axes[r, c]
            panel = data.sel(robot=robot, law=law)
            err = panel["position_error"].values.astype(float)
            values = np.log10(np.where(err > 0, err, np.nan))
            mesh = ax.pcolormesh(
                np.arange(len(fractions) + 1) - 0.5,
                np.arange(len(scales) + 1) - 0.5,
                values.T,
                vmin=low,
                vmax=high,
                cmap="viridis",
            )
            for (i, j), e in np.ndenumerate(err):
                if np.isfinite(e):
                    light = np.log10(max(e, 1e-300)) > 0.5 * (low + high)
                    ax.text(
                        i + 0.3,
                        j - 0.3,
                        f"{1e3 * e:.3g}",
                        ha="right",
                        va="bottom",
                        fontsize=7,
                        color="black" if light else "white",
                    )
            outcome = panel["outcome"].values
            i, j = np.nonzero(outcome == "settling")
            ax.scatter(i, j, marker="v", s=60, color="orange", label="still settling")
            i, j = np.nonzero(outcome == "diverged")
            ax.scatter(i, j, marker="x", s=90, color="red", linewidths=2, label="diverged")
            i, j = np.nonzero(outcome == "joint_limit")
            ax.scatter(
                i,
                j,
                marker="o",
                s=70,
                facecolors="white",
                edgecolors="black",
                linewidths=1.5,
                label="at a joint limit",
            )
            i, j = np.nonzero(panel["status"].values != "ok")
            ax.scatter(i, j, marker="$?$", s=90, color="magenta", label="run failed")
            ax.set_xticks(range(len(fractions)), [f"{f:g}" for f in fractions])
            ax.set_yticks(range(len(scales)), [f"{s:g}" for s in scales])
            ax.set_xlabel("move length (fraction of x₀ → x_d)")
            ax.set_ylabel("K_P scale (× paper's gain)")
            ax.set_title(f"{robot}: {LAW_LABELS[str(law)]}", fontsize=10)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles.append(Line2D([], [], linestyle="none"))
    labels.append("no mark: converged; numbers: steady error [mm]")
    fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8)
    if mesh is not None:
        fig.colorbar(mesh, ax=axes, label="log10 steady position error [m]", shrink=0.8)
    fig.suptitle(
        f"Zollo 2005 compliance laws on Dexter after {float(data.attrs['duration_s']):g} s"
    )
    return plots.save_figure(fig, out_dir / "stability_map.png")


def write_outputs(data: Any, out_dir: Path) -> list[Path]:
    """The figure, the dataset (netCDF) and ``summary.json``; prints the numbers on stderr."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [figure(data, out_dir)]
    dataset = out_dir / "stability_map.nc"
    data.to_netcdf(dataset, engine="scipy")
    paths.append(dataset)
    numbers = summary(data)
    path = out_dir / "summary.json"
    path.write_text(json.dumps(numbers, indent=2) + "\n")
    paths.append(path)
    for name, panel in numbers["panels"].items():
        counts = ", ".join(f"{n} {k}" for k, n in panel["counts"].items())
        largest = {k: v["largest_stable_fraction"] for k, v in panel["per_kp_scale"].items()}
        verdict = panel.get("statement_holds_per_kp_scale", panel.get("statement_holds"))
        print(
            f"  {name:22s} {counts}; largest stable move per K_P scale {largest}; "
            f"the paper's statement ({panel['paper_statement']}) holds: {verdict}",
            file=sys.stderr,
        )
    print(f"  written to {out_dir}", file=sys.stderr)
    return paths


def run(
    out_dir: Path,
    duration: float | None = None,
    viewer: bool = False,
    client: str | None = None,
    fractions: tuple[float, ...] = FRACTIONS,
    kp_scales: tuple[float, ...] = KP_SCALES,
    workers: int | None = None,
    store: Path | None = None,
) -> list[Path]:
    """Map the two laws on the two robots and write figure, dataset and numbers to ``out_dir``.

    Args:
        out_dir: Output folder.
        duration: Simulated time of each point [s] (default ``DURATION``).
        viewer: Refused: the map has no replay to serve.
        client: A Dask scheduler address (``tcp://host:8786``), or ``None`` for local processes.
        fractions: Move lengths of the map.
        kp_scales: K_P scales of the map.
        workers: Local worker processes (default: the cores).
        store: Folder of the panels' stores of finished points (see :func:`simulate`), or
            ``None``.

    Returns:
        The written paths.

    Raises:
        InvalidArgument: ``viewer`` is set.
    """
    if viewer:
        raise InvalidArgument("`--viewer`: stability_map writes no replay to serve")
    data = simulate(duration, client, tuple(fractions), tuple(kp_scales), workers, store)
    return write_outputs(data, out_dir)


if __name__ == "__main__":
    from elastic_pin.demos import script_main

    raise SystemExit(script_main("stability_map"))
