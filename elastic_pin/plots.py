"""Figures of a simulation: positions, tracking errors, stiffness, tool errors, contact force.

Each function turns a :class:`~elastic_pin.simulation.SimulationResult` into a matplotlib
``Figure`` with labelled axes and units, built without pyplot (so it works headless and keeps
no global state): link positions q beside the motor-side positions (θ_j = Cθ for elastic joints,
Zollo eqs. 1-2; for antagonistic joints the link position q̄ the motors command, φ(q̄; α, β) = 0,
and the motor positions α, β, Palli eqs. 37-39) with the deflection between them; the tracking
error q_d − q against a reference; the joint stiffness S (Palli eq. 5) and S_d − S; the tool
position error p_d − p and orientation error log(R_d Rᵀ) against a target pose; the contact
force of the environment (Zollo eq. 40); motor torques and energy. :func:`save_figures` writes
the ones that apply as PNG files. Needs the ``plots`` extra (``pip install 'elastic-pin[plots]'``).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ._validation import FloatArray
from .errors import InvalidArgument, MissingDependency
from .regular_files import make_parent, output_path
from .simulation import SimulationResult
from .viz.robot_quantities import (
    has_variable_stiffness,
    joint_stiffness,
    motor_side_configuration,
)

try:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
except ImportError as exc:  # pragma: no cover - exercised only without matplotlib
    raise MissingDependency(
        "elastic_pin.plots needs matplotlib: pip install 'elastic-pin[plots]'"
    ) from exc

__all__ = [
    "motor_side_positions",
    "plot_contact_force",
    "plot_energy",
    "plot_positions",
    "plot_stiffness",
    "plot_tool_errors",
    "plot_torques",
    "plot_tracking_errors",
    "save_figure",
    "save_figures",
    "stiffness_history",
    "tool_errors",
]

Reference = ArrayLike | Callable[[float], ArrayLike]

_WIDTH = 7.5  # [in]
_ROW = 2.4  # height of one panel [in]


def _check_result(result: object) -> SimulationResult:
    if not isinstance(result, SimulationResult):
        raise InvalidArgument(f"`result` must be a SimulationResult, got {type(result).__name__}")
    return result


def _is_antagonistic(result: SimulationResult) -> bool:
    return has_variable_stiffness(result.robot)


def _sampled(name: str, reference: Reference, time: FloatArray, size: int) -> FloatArray:
    """A reference as an ``(N, size)`` array at the sample times.

    ``reference`` is a constant ``(size,)``, an ``(N, size)`` array at ``time``, or a function
    of time returning ``(size,)``.
    """
    N = len(time)
    if callable(reference):
        try:
            rows = [np.asarray(reference(float(t)), dtype=float).reshape(size) for t in time]
        except ValueError as exc:
            raise InvalidArgument(f"`{name}` must return shape ({size},): {exc}") from exc
        arr = np.array(rows)
    else:
        arr = np.asarray(reference, dtype=float)
        if arr.shape == (size,):
            arr = np.broadcast_to(arr, (N, size)).copy()
        elif arr.shape != (N, size):
            raise InvalidArgument(
                f"`{name}` must have shape ({size},) or ({N}, {size}) (one row per sample), got "
                f"shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite")
    return arr


def motor_side_positions(result: SimulationResult) -> FloatArray:
    """Motor-side link positions at each sample in [rad], shape ``(N, n)``.

    θ_j = Cθ for elastic joints; for antagonistic joints the link position q̄ the motors
    command (the root of φ(q̄; α, β) = 0), as drawn by the viewer's ghost.
    """
    result = _check_result(result)
    return np.array([motor_side_configuration(result.robot, x) for x in result.x])


def stiffness_history(result: SimulationResult) -> FloatArray:
    """Joint stiffness at each sample in [N·m/rad], shape ``(N, n)`` (constant K if elastic)."""
    result = _check_result(result)
    return np.array([joint_stiffness(result.robot, x) for x in result.x])


def _figure(rows: int, title: str | None) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(_WIDTH, max(3.4, 0.8 + _ROW * rows)), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    if title:
        fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return fig, list(axes)


def _joint_colour(i: int) -> str:
    return f"C{i % 10}"


def _joint_names(result: SimulationResult) -> list[str]:
    return list(result.robot.arm.joint_names)


def _legend(ax: Axes, entries: int) -> None:
    ax.legend(loc="best", fontsize="small", ncol=2 if entries > 4 else 1, framealpha=0.8)


def plot_positions(
    result: SimulationResult, reference: Reference | None = None, *, title: str | None = None
) -> Figure:
    """Link and motor-side positions, and the deflection between them.

    Args:
        result: The simulation.
        reference: Desired link positions q_d in [rad] (constant ``(n,)``, ``(N, n)`` or a
            function of time), drawn dotted.
        title: Figure title; default from the robot's name.

    Returns:
        Panels: positions q (solid) and motor side (dashed) [rad]; deflection q − motor side
        [rad]; for antagonistic robots also the motor positions α, β [rad].
    """
    result = _check_result(result)
    t, q = result.time, result.q
    n = q.shape[1]
    qm = motor_side_positions(result)
    antagonistic = _is_antagonistic(result)
    names = _joint_names(result)
    fig, axes = _figure(3 if antagonistic else 2, _title(result, "joint positions", title))
    side, meaning = ("q̄", "motors, φ = 0") if antagonistic else ("θ", "motor side")
    for i in range(n):
        c = _joint_colour(i)
        axes[0].plot(t, q[:, i], color=c, label=f"q{i + 1} ({names[i]})")
        axes[0].plot(t, qm[:, i], color=c, linestyle="--", label=f"{side}{i + 1} ({meaning})")
        axes[1].plot(t, q[:, i] - qm[:, i], color=c, label=f"q{i + 1} − {side}{i + 1}")
    if reference is not None:
        qd = _sampled("reference", reference, t, n)
        for i in range(n):
            axes[0].plot(t, qd[:, i], color=_joint_colour(i), linestyle=":", label=f"q{i + 1},d")
    axes[0].set_ylabel("position [rad]")
    axes[1].set_ylabel("deflection [rad]")
    _legend(axes[0], 2 * n)
    _legend(axes[1], n)
    if antagonistic:
        theta = result.theta
        for i in range(n):
            c = _joint_colour(i)
            axes[2].plot(t, theta[:, i], color=c, label=f"α{i + 1}")
            axes[2].plot(t, theta[:, n + i], color=c, linestyle="--", label=f"β{i + 1}")
        axes[2].set_ylabel("motor position [rad]")
        _legend(axes[2], 2 * n)
    return fig


def plot_tracking_errors(
    result: SimulationResult, reference: Reference, *, title: str | None = None
) -> Figure:
    """Link position tracking errors e = q_d − q in [rad] against a reference.

    Args:
        result: The simulation.
        reference: Desired link positions q_d in [rad]: constant ``(n,)``, ``(N, n)`` at the
            samples, or a function of time.
        title: Figure title.
    """
    result = _check_result(result)
    t, q = result.time, result.q
    n = q.shape[1]
    e = _sampled("reference", reference, t, n) - q
    fig, (ax,) = _figure(1, _title(result, "tracking errors", title))
    for i in range(n):
        ax.plot(t, e[:, i], color=_joint_colour(i), label=f"q{i + 1},d − q{i + 1}")
    ax.set_ylabel("position error [rad]")
    _legend(ax, n)
    return fig


def plot_stiffness(
    result: SimulationResult, reference: Reference | None = None, *, title: str | None = None
) -> Figure:
    """Joint stiffness S(t) (Palli eq. 5) and, given a reference S_d, the error S_d − S.

    Args:
        result: The simulation.
        reference: Desired stiffness in [N·m/rad]: constant ``(n,)``, ``(N, n)`` or a function
            of time.
        title: Figure title.
    """
    result = _check_result(result)
    t = result.time
    S = stiffness_history(result)
    n = S.shape[1]
    rows = 1 if reference is None else 2
    fig, axes = _figure(rows, _title(result, "joint stiffness", title))
    for i in range(n):
        axes[0].plot(t, S[:, i], color=_joint_colour(i), label=f"S{i + 1}")
    if reference is not None:
        Sd = _sampled("reference", reference, t, n)
        for i in range(n):
            c = _joint_colour(i)
            axes[0].plot(t, Sd[:, i], color=c, linestyle=":", label=f"S{i + 1},d")
            axes[1].plot(t, Sd[:, i] - S[:, i], color=c, label=f"S{i + 1},d − S{i + 1}")
        axes[1].set_ylabel("stiffness error [N·m/rad]")
        _legend(axes[1], n)
    axes[0].set_ylabel("stiffness [N·m/rad]")
    _legend(axes[0], 2 * n if reference is not None else n)
    return fig


def tool_errors(result: SimulationResult, target: Reference) -> tuple[FloatArray, FloatArray]:
    """Tool position error p_d − p in [m] and orientation error log(R_d Rᵀ) in [rad].

    Args:
        result: The simulation.
        target: Target pose ``[x, y, z, roll, pitch, yaw]`` (constant ``(6,)``, ``(N, 6)`` or a
            function of time).

    Returns:
        Position and orientation errors, each shape ``(N, 3)``, in world axes.
    """
    result = _check_result(result)
    xd = _sampled("target", target, result.time, 6)
    arm = result.robot.arm
    dp = np.empty((len(result.time), 3))
    dr = np.empty((len(result.time), 3))
    for k, q in enumerate(result.q):
        oMf = arm.tool_placement(q)
        dp[k] = xd[k, :3] - np.array(oMf.translation)
        Rd = pin.rpy.rpyToMatrix(xd[k, 3:])
        dr[k] = pin.log3(Rd @ np.array(oMf.rotation).T)
    return dp, dr


def plot_tool_errors(
    result: SimulationResult, target: Reference, *, title: str | None = None
) -> Figure:
    """Tool position error p_d − p [m] and orientation error log(R_d Rᵀ) [rad] (world axes).

    Args:
        result: The simulation.
        target: Target pose ``[x, y, z, roll, pitch, yaw]`` in [m] and [rad]: constant
            ``(6,)``, ``(N, 6)`` or a function of time.
        title: Figure title.
    """
    result = _check_result(result)
    t = result.time
    dp, dr = tool_errors(result, target)
    fig, axes = _figure(2, _title(result, "tool pose errors", title))
    for a, label in enumerate("xyz"):
        axes[0].plot(t, dp[:, a], color=f"C{a}", label=f"{label}")
        axes[1].plot(t, dr[:, a], color=f"C{a}", label=f"about {label}")
    axes[0].plot(t, np.linalg.norm(dp, axis=1), color="k", linestyle="--", label="norm")
    axes[1].plot(t, np.linalg.norm(dr, axis=1), color="k", linestyle="--", label="angle")
    axes[0].set_ylabel("position error [m]")
    axes[1].set_ylabel("orientation error [rad]")
    _legend(axes[0], 4)
    _legend(axes[1], 4)
    return fig


def plot_contact_force(result: SimulationResult, *, title: str | None = None) -> Figure:
    """Force of the environment on the tool in [N], world axes, and its magnitude."""
    result = _check_result(result)
    t, f = result.time, result.contact_force
    fig, (ax,) = _figure(1, _title(result, "contact force", title))
    for a, label in enumerate("xyz"):
        ax.plot(t, f[:, a], color=f"C{a}", label=f"f_{label}")
    ax.plot(t, np.linalg.norm(f, axis=1), color="k", linestyle="--", label="|f|")
    ax.set_ylabel("force on the tool [N]")
    _legend(ax, 4)
    return fig


def plot_torques(result: SimulationResult, *, title: str | None = None) -> Figure:
    """Motor torques u in [N·m] (held over each control period)."""
    result = _check_result(result)
    t, u = result.time, result.u
    n = result.robot.n
    fig, (ax,) = _figure(1, _title(result, "motor torques", title))
    antagonistic = u.shape[1] == 2 * n
    for m in range(u.shape[1]):
        if antagonistic:
            joint, label = m % n, ("τ_α" if m < n else "τ_β") + f"{m % n + 1}"
            style = "-" if m < n else "--"
        else:
            joint, label, style = m, f"u{m + 1}", "-"
        ax.step(t, u[:, m], where="post", color=_joint_colour(joint), linestyle=style, label=label)
    ax.set_ylabel("motor torque [N·m]")
    _legend(ax, u.shape[1])
    return fig


def plot_energy(result: SimulationResult, *, title: str | None = None) -> Figure:
    """Total energy (kinetic + gravity + elastic) in [J]."""
    result = _check_result(result)
    fig, (ax,) = _figure(1, _title(result, "energy", title))
    ax.plot(result.time, result.energy, color="k", label="kinetic + gravity + elastic")
    ax.set_ylabel("energy [J]")
    _legend(ax, 1)
    return fig


def _title(result: SimulationResult, what: str, title: str | None) -> str:
    if title is not None:
        return title
    name = result.robot.name
    return f"{name}: {what}"


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 120) -> Path:
    """Write ``fig`` as PNG (missing folders are made); returns the path.

    Raises:
        InvalidArgument: ``path`` is a folder, a device or FIFO, or lies under a file
            (:func:`~elastic_pin.regular_files.output_path`).
    """
    out = output_path(path, example="figure.png")
    make_parent(out)
    fig.savefig(out, dpi=dpi, format="png")
    return out


def save_figures(
    result: SimulationResult,
    out_dir: str | os.PathLike[str],
    *,
    reference: Reference | None = None,
    stiffness_reference: Reference | None = None,
    target: Reference | None = None,
    energy: bool = False,
    prefix: str = "",
    dpi: int = 120,
) -> list[Path]:
    """Write the figures that apply to ``result`` as PNG files in ``out_dir``.

    In this order: ``positions.png`` always; ``tracking_errors.png`` with a ``reference``;
    ``stiffness.png`` for variable-stiffness robots or with a ``stiffness_reference`` (errors
    included then); ``tool_errors.png`` with a ``target``; ``contact_force.png`` when the
    environment pushed; ``torques.png`` unless no torque was applied; ``energy.png`` if asked.

    Args:
        result: The simulation.
        out_dir: Folder for the files (created).
        reference: Desired link positions (see :func:`plot_tracking_errors`).
        stiffness_reference: Desired joint stiffness (see :func:`plot_stiffness`).
        target: Target tool pose (see :func:`plot_tool_errors`).
        energy: Also plot the energy.
        prefix: Prepended to each file name.
        dpi: Resolution of the PNG files.

    Returns:
        The paths written, in the order above.
    """
    result = _check_result(result)
    folder = Path(out_dir)
    figures: list[tuple[str, Any]] = [("positions", plot_positions(result, reference))]
    if reference is not None:
        figures.append(("tracking_errors", plot_tracking_errors(result, reference)))
    if _is_antagonistic(result) or stiffness_reference is not None:
        figures.append(("stiffness", plot_stiffness(result, stiffness_reference)))
    if target is not None:
        figures.append(("tool_errors", plot_tool_errors(result, target)))
    if np.any(result.contact_force != 0.0):
        figures.append(("contact_force", plot_contact_force(result)))
    if np.any(result.u != 0.0):
        figures.append(("torques", plot_torques(result)))
    if energy:
        figures.append(("energy", plot_energy(result)))
    return [save_figure(fig, folder / f"{prefix}{name}.png", dpi=dpi) for name, fig in figures]
