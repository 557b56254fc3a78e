"""Digital-control simulation of an actuated robot.

The controller is sampled every ``dt_control`` and its torque held constant in between (zero-order
hold), as on a real digital controller. Between samples the continuous plant ẋ = f(x, u, h) is
integrated either by classical fourth-order Runge-Kutta with a fixed step chosen from the
stiffest mode of the linearized plant (``method="rk4"``, the default: h ≤ ``step_ratio``/ω_max,
so that RK4's per-step energy error (ω h)⁶/72 of that mode stays small), or by scipy's adaptive
DOP853 (``method="adaptive"``) for reference accuracy. The controller sees only a
:class:`~elastic_pin.models.base.Measurement` (by default motor positions and velocities). An
environment adds the tool force h (Zollo eq. 40) and is recorded like a load cell.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from ._validation import FloatArray, per_joint, positive_scalar
from .environment import Environment, as_environments
from .errors import ControllerError, InvalidArgument, SimulationDiverged, WorkingRangeError
from .models.base import ActuatedRobot, Measurement

__all__ = ["Controller", "SimulationResult", "simulate"]

Controller = Callable[[float, Measurement], ArrayLike]
SensorModel = Callable[[float, FloatArray], Measurement]

_SENSOR_NAMES = frozenset({"theta", "dtheta", "q", "dq"})


@dataclass(frozen=True)
class SimulationResult:
    """Samples of a simulation at the control instants t_k = k·dt_control.

    Attributes:
        robot: The simulated robot.
        time: Sample times in [s], shape ``(N,)``.
        x: States, shape ``(N, nx)``.
        u: Motor torques applied from each sample on in [N·m], shape ``(N, nu)``.
        contact_force: Force of the environment on the tool in [N], world frame, ``(N, 3)``.
        method: ``"rk4"`` or ``"adaptive"``.
        step: Integration step in [s] (``nan`` for the adaptive method).
    """

    robot: ActuatedRobot
    time: FloatArray
    x: FloatArray
    u: FloatArray
    contact_force: FloatArray
    method: str
    step: float

    @property
    def q(self) -> FloatArray:
        """Link positions, shape ``(N, n)``."""
        return self.x[:, : self.robot.n]

    @property
    def dq(self) -> FloatArray:
        """Link velocities, shape ``(N, n)``."""
        n = self.robot.n
        return self.x[:, n : 2 * n]

    @property
    def theta(self) -> FloatArray:
        """Motor positions, shape ``(N, nu)``."""
        return self.x[:, self.robot._motor_position_index]

    @property
    def dtheta(self) -> FloatArray:
        """Motor velocities, shape ``(N, nu)``."""
        return self.x[:, self.robot._motor_velocity_index]

    @cached_property
    def tool_pose(self) -> FloatArray:
        """Tool pose ``[p, rpy]`` at each sample, shape ``(N, 6)``."""
        arm = self.robot.arm
        return np.array([arm.tool_pose(q) for q in self.q])

    @cached_property
    def energy(self) -> FloatArray:
        """Total energy at each sample in [J], shape ``(N,)``."""
        return np.array([self.robot.energy(x) for x in self.x])


def simulate(
    robot: ActuatedRobot,
    controller: Controller | None,
    x0: ArrayLike,
    t_final: float,
    dt_control: float = 1e-3,
    environment: Environment | Iterable[Environment] | None = None,
    *,
    method: str = "rk4",
    step_ratio: float = 0.5,
    max_step: float | None = None,
    sensors: Iterable[str] | SensorModel = ("theta", "dtheta"),
    torque_limit: ArrayLike | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    divergence_limit: float = 1e6,
    on_range_violation: str = "error",
    progress: bool | Callable[[float, float], None] = False,
) -> SimulationResult:
    """Simulate ``robot`` under a sampled controller.

    Args:
        robot: The plant.
        controller: ``controller(t, measurement) -> u`` with u of shape ``(nu,)`` in [N·m], or
            ``None`` for zero torque.
        x0: Initial state, shape ``(nx,)``.
        t_final: Duration in [s].
        dt_control: Sampling period of the controller in [s].
        environment: An :class:`~elastic_pin.environment.Environment` (or several) pushing on
            the tool.
        method: ``"rk4"`` (fixed step) or ``"adaptive"`` (DOP853 with ``rtol``/``atol``).
        step_ratio: RK4 step bound h ≤ step_ratio/ω_max, with ω_max the largest eigenvalue
            modulus of the plant linearized at ``x0`` (the default 0.5 gives at least 12.6
            steps per period of the stiffest mode; RK4 is stable up to 2.83, and 1.1 halves the
            cost on Dexter for a ~1e-5 rad deviation after 1 s, see ``benchmarks/``).
        max_step: Optional upper bound on the RK4 step in [s].
        sensors: Which signals the controller receives (``"theta"``, ``"dtheta"``, ``"q"``,
            ``"dq"``), or a sensor model ``sensors(t, x) -> Measurement`` (e.g. a filter).
        torque_limit: Motor torque saturation in [N·m], scalar or ``(nu,)``.
        rtol: Relative tolerance of the adaptive method.
        atol: Absolute tolerance of the adaptive method.
        divergence_limit: A state entry beyond this magnitude counts as divergence.
        on_range_violation: ``"error"`` or ``"warn"`` when a transmission leaves its working
            range.
        progress: Print progress to stderr (``True``) or call ``progress(t, t_final)``.

    Raises:
        SimulationDiverged: The state became non-finite or ran away (time and state given).
        ControllerError: The controller returned a wrong shape or non-finite torques.
        WorkingRangeError: A transmission left its working range (``on_range_violation``).
    """
    if not isinstance(robot, ActuatedRobot):
        raise InvalidArgument(f"`robot` must be an elastic-pin robot, got {type(robot).__name__}")
    x = robot.check_state(x0, "x0")
    t_final = positive_scalar("t_final", t_final)
    dt = positive_scalar("dt_control", dt_control)
    if method not in ("rk4", "adaptive"):
        raise InvalidArgument(f"`method` must be 'rk4' or 'adaptive', got {method!r}")
    if on_range_violation not in ("error", "warn"):
        raise InvalidArgument(
            f"`on_range_violation` must be 'error' or 'warn', got {on_range_violation!r}"
        )
    n_samples = round(t_final / dt)
    if n_samples < 1 or abs(n_samples * dt - t_final) > 1e-9 * max(1.0, t_final):
        raise InvalidArgument(
            f"`t_final` {t_final} must be a positive multiple of `dt_control` {dt}"
        )
    sense = _sensor_model(robot, sensors)
    limit = (
        None
        if torque_limit is None
        else per_joint("torque_limit", torque_limit, robot.nu, positive=True)
    )
    envs = as_environments(environment)
    external = _external_torque(robot, envs)
    report = _progress(progress)

    if method == "rk4":
        omega = robot.highest_frequency(x)
        h_max = positive_scalar("step_ratio", step_ratio) / omega if omega > 0 else dt
        if max_step is not None:
            h_max = min(h_max, positive_scalar("max_step", max_step))
        substeps = max(1, math.ceil(dt / h_max - 1e-9))
        step = dt / substeps
    else:
        substeps, step = 0, float("nan")

    times: FloatArray = dt * np.arange(n_samples + 1, dtype=float)
    xs = np.empty((n_samples + 1, robot.nx))
    us = np.empty((n_samples + 1, robot.nu))
    forces = np.zeros((n_samples + 1, 3))
    rhs = robot._rhs
    stepper = robot._rk4_stepper(step, substeps) if method == "rk4" and external is None else None
    u_zero = np.zeros(robot.nu)
    w_zero = robot._input_term(u_zero)
    warned = False

    for k in range(n_samples + 1):
        t = k * dt  # == times[k]
        violation = robot.working_range_violation(x)
        if violation is not None:
            message = f"at t = {t:.6g} s: {violation}"
            if on_range_violation == "error":
                raise WorkingRangeError(message)
            if not warned:
                warnings.warn(message, RuntimeWarning, stacklevel=2)
                warned = True
        # With no controller nothing reads the measurement: skip building it.
        u = u_zero if controller is None else _command(controller, t, sense(t, x), robot.nu)
        if limit is not None:
            u = np.clip(u, -limit, limit)
        xs[k] = x
        us[k] = u
        if envs:
            forces[k] = _contact_force(robot, envs, x)
        if k == n_samples:
            break
        w = w_zero if u is u_zero else robot._input_term(u)
        if stepper is not None:
            x = stepper(x, w)
        elif method == "rk4":
            x = _rk4(rhs, external, x, w, step, substeps)
        else:
            x = _adaptive(rhs, external, x, w, t, dt, rtol, atol)
        # One reduction: NaN fails the comparison, inf exceeds any limit.
        if not float(np.abs(x).max()) <= divergence_limit:
            raise SimulationDiverged(
                f"simulation diverged at t = {t + dt:.6g} s: state "
                f"{np.array2string(x, precision=4)} (limit {divergence_limit:g}); check gains, "
                "torque limits or the step",
                time=t + dt,
                state=x,
            )
        if report is not None:
            report(t + dt, t_final)

    return SimulationResult(
        robot=robot, time=times, x=xs, u=us, contact_force=forces, method=method, step=step
    )


# -- integration ----------------------------------------------------------------------------
ExternalTorque = Callable[[FloatArray], "FloatArray | None"]


def _rk4(
    rhs: Callable[[FloatArray, FloatArray, FloatArray | None], FloatArray],
    external: ExternalTorque | None,
    x: FloatArray,
    u: FloatArray,
    h: float,
    substeps: int,
) -> FloatArray:
    half = 0.5 * h
    sixth = h / 6.0
    if external is None:
        for _ in range(substeps):
            k1 = rhs(x, u, None)
            k2 = rhs(x + half * k1, u, None)
            k3 = rhs(x + half * k2, u, None)
            k4 = rhs(x + h * k3, u, None)
            x = x + sixth * (k1 + 2.0 * (k2 + k3) + k4)
        return x
    for _ in range(substeps):
        k1 = rhs(x, u, external(x))
        x2 = x + half * k1
        k2 = rhs(x2, u, external(x2))
        x3 = x + half * k2
        k3 = rhs(x3, u, external(x3))
        x4 = x + h * k3
        k4 = rhs(x4, u, external(x4))
        x = x + sixth * (k1 + 2.0 * (k2 + k3) + k4)
    return x


def _adaptive(
    rhs: Callable[[FloatArray, FloatArray, FloatArray | None], FloatArray],
    external: ExternalTorque | None,
    x: FloatArray,
    u: FloatArray,
    t: float,
    dt: float,
    rtol: float,
    atol: float,
) -> FloatArray:
    def f(_t: float, y: FloatArray) -> FloatArray:
        return rhs(y, u, None if external is None else external(y))

    sol = solve_ivp(f, (t, t + dt), x, method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:
        raise SimulationDiverged(
            f"adaptive integration failed after t = {t:.6g} s: {sol.message}", time=t, state=x
        )
    return np.array(sol.y[:, -1])


# -- helpers -------------------------------------------------------------------------------
def _sensor_model(robot: ActuatedRobot, sensors: Iterable[str] | SensorModel) -> SensorModel:
    if callable(sensors):
        return sensors
    names = set(sensors)
    unknown = names - _SENSOR_NAMES
    if unknown or "theta" not in names:
        raise InvalidArgument(
            f"`sensors` must name a subset of {sorted(_SENSOR_NAMES)} including 'theta', "
            f"got {sorted(names)}"
        )
    velocity = "dtheta" in names
    link = "q" in names
    link_velocity = "dq" in names

    def sense(_t: float, x: FloatArray) -> Measurement:
        m = robot.measure(x, motor_velocity=velocity, link=link or link_velocity)
        if link and not link_velocity:
            return Measurement(theta=m.theta, dtheta=m.dtheta, q=m.q, dq=None)
        if link_velocity and not link:
            return Measurement(theta=m.theta, dtheta=m.dtheta, q=None, dq=m.dq)
        return m

    return sense


def _command(controller: Controller | None, t: float, m: Measurement, nu: int) -> FloatArray:
    if controller is None:
        return np.zeros(nu)
    raw = controller(t, m)
    try:
        u = np.array(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ControllerError(
            f"controller returned a non-numeric command at t = {t:.6g} s"
        ) from exc
    if u.shape != (nu,):
        raise ControllerError(
            f"controller returned shape {u.shape} at t = {t:.6g} s, expected ({nu},)"
        )
    if not np.all(np.isfinite(u)):
        raise ControllerError(f"controller returned non-finite torques {u} at t = {t:.6g} s")
    return u


def _tool_position_velocity(
    robot: ActuatedRobot, x: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    arm = robot.arm
    n = robot.n
    J = pin.computeFrameJacobian(
        arm.model, arm.data, x[:n], arm.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
    ).reshape(6, n)[:3]
    p = arm.data.oMf[arm.tool_frame_id].translation
    return np.array(p), J @ x[n : 2 * n], np.array(J)


def _contact_force(robot: ActuatedRobot, envs: list[Environment], x: FloatArray) -> FloatArray:
    p, v, _ = _tool_position_velocity(robot, x)
    return sum((e.force(p, v) for e in envs), np.zeros(3))


def _external_torque(robot: ActuatedRobot, envs: list[Environment]) -> ExternalTorque | None:
    if not envs:
        return None
    arm = robot.arm
    n = robot.n
    fid = arm.tool_frame_id

    def torque(x: FloatArray) -> FloatArray | None:
        pin.forwardKinematics(arm.model, arm.data, x[:n])
        p = pin.updateFramePlacement(arm.model, arm.data, fid).translation
        if not any(e.in_contact(p) for e in envs):
            return None
        p, v, J = _tool_position_velocity(robot, x)
        f = sum((e.force(p, v) for e in envs), np.zeros(3))
        return J.T @ f

    return torque


def _progress(progress: bool | Callable[[float, float], None]) -> Callable[[float, float], None]:
    if callable(progress):
        return progress
    if not progress:
        return None  # type: ignore[return-value]
    state = {"next": 0.1}

    def report(t: float, t_final: float) -> None:
        if t >= state["next"] * t_final - 1e-12:
            print(f"\r  simulated {t:7.3f} / {t_final:.3f} s", end="", file=sys.stderr)
            state["next"] += 0.1
            if t >= t_final - 1e-12:
                print(file=sys.stderr)

    return report
