"""Sampled-data state-variable filters: velocities from measured positions (Palli §VI).

Palli et al. 2007 measure only the joint and motor positions and estimate the velocities by
state-variable filters. A state-variable filter of order m realizes the low-pass
H(s) = a₀/(s^m + a_{m−1}s^{m−1} + … + a₀) in controllable canonical form, so that its states
are the filtered signal and its first m − 1 derivatives: ξ̇ = Aξ + B y, ξ = [ŷ, ŷ', …]. Here it
is a sampled-data filter, advanced once per controller sample dt and exactly consistent with
it: ``zoh`` is the exact discretization for inputs held between samples (ξ_k = Φξ_{k−1} +
Γy_{k−1}), ``foh`` the exact one for inputs interpolated linearly between samples, ``tustin``
the trapezoidal (bilinear) rule; all three have the form ξ_k = Φ_d ξ_{k−1} + G₀y_{k−1} +
G₁y_k. :class:`StateVariableFilter` filters any number of channels; :class:`FilteredSensors`
is a sensor model for ``ep.simulate(..., sensors=...)`` that reads the link and motor
positions (optionally quantized and noisy) and returns them with filtered velocities. Both
hold state between samples, which ``reset()`` clears before a new run.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm

from elastic_pin._validation import (
    FloatArray,
    as_vector,
    nonnegative_scalar,
    positive_scalar,
    real_number,
)
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.base import ActuatedRobot, Measurement

__all__ = ["METHODS", "POLES", "FilteredSensors", "StateVariableFilter", "filter_polynomial"]

_F64 = np.dtype(np.float64)

#: Discretization methods of :class:`StateVariableFilter`.
METHODS = ("zoh", "foh", "tustin")
#: Pole patterns of :func:`filter_polynomial`.
POLES = ("butterworth", "binomial")


def _is_int(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | np.integer)


def filter_polynomial(order: int, bandwidth: float, poles: str = "butterworth") -> FloatArray:
    """Coefficients [a₀, …, a_{m−1}] of the monic denominator s^m + a_{m−1}s^{m−1} + … + a₀.

    Args:
        order: m ≥ 1.
        bandwidth: ω in [rad/s], positive: the Butterworth cut-off, or the repeated pole −ω.
        poles: ``"butterworth"`` (poles ω·e^{iπ(2k + m − 1)/(2m)}, k = 1..m) or ``"binomial"``
            (all at −ω, no overshoot).
    """
    if not _is_int(order) or order < 1:
        raise InvalidArgument(f"`order` must be a positive integer, got {order!r}")
    omega = positive_scalar("bandwidth", bandwidth)
    if poles == "butterworth":
        k = np.arange(1, order + 1)
        roots = omega * np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    elif poles == "binomial":
        roots = np.full(order, -omega, dtype=complex)
    else:
        raise InvalidArgument(f"`poles` must be one of {POLES}, got {poles!r}")
    return np.real(np.poly(roots))[::-1][:-1].copy()


class StateVariableFilter:
    """A bank of identical sampled-data state-variable filters, one per channel.

    Each :meth:`update` with the newest sample y_k returns the estimates
    ``[ŷ, ŷ', …, ŷ^(m−1)]`` at t_k, shape ``(order, channels)``; the DC gain is one, so a
    constant input is reproduced exactly with zero derivatives, and a ramp's slope is
    recovered exactly in steady state (``zoh`` lags it by half a sample in position, ``foh``
    and ``tustin`` do not).

    Args:
        channels: Number of signals filtered.
        dt: Sampling period in [s].
        bandwidth: Filter bandwidth ω in [rad/s] (see :func:`filter_polynomial`), at most
            the Nyquist frequency π/dt.
        order: m ≥ 2 (the velocity is state 1).
        method: ``"zoh"``, ``"foh"`` or ``"tustin"`` (see the module docstring).
        poles: ``"butterworth"`` or ``"binomial"``.
    """

    def __init__(
        self,
        channels: int,
        dt: float,
        bandwidth: float,
        order: int = 2,
        method: str = "tustin",
        poles: str = "butterworth",
    ) -> None:
        if (
            isinstance(channels, bool)
            or not isinstance(channels, int | np.integer)
            or channels < 1
        ):
            raise InvalidArgument(f"`channels` must be a positive integer, got {channels!r}")
        if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 2:
            raise InvalidArgument(f"`order` must be an integer >= 2, got {order!r}")
        if method not in METHODS:
            raise InvalidArgument(f"`method` must be one of {METHODS}, got {method!r}")
        self.channels = int(channels)
        self.dt = positive_scalar("dt", dt)
        self.bandwidth = positive_scalar("bandwidth", bandwidth)
        nyquist = math.pi / self.dt
        if self.bandwidth > nyquist:
            raise InvalidArgument(
                f"`bandwidth` {self.bandwidth:g} rad/s is above the Nyquist frequency "
                f"π/dt = {nyquist:.6g} rad/s of the sampling period `dt` {self.dt:g} s: samples "
                "that far apart cannot carry it; lower the bandwidth or sample faster"
            )
        self.order = int(order)
        self.method = method
        self.poles = poles
        a = filter_polynomial(self.order, self.bandwidth, poles)
        m = self.order
        A = np.zeros((m, m))
        A[np.arange(m - 1), np.arange(1, m)] = 1.0
        A[-1] = -a
        B = np.zeros(m)
        B[-1] = a[0]
        #: Continuous realization ξ̇ = Aξ + B y (companion form, DC gain [1, 0, …]).
        self.A, self.B = A, B
        self.Phi, self.G0, self.G1 = _discretize(A, B, self.dt, method)
        self._xi: FloatArray = np.zeros((m, self.channels))
        self._y_prev: FloatArray = np.zeros(self.channels)
        self._started = False

    @property
    def started(self) -> bool:
        """Whether the filter has been initialized by :meth:`reset` or a first update."""
        return self._started

    @overload
    def reset(self) -> None: ...

    @overload
    def reset(self, y0: ArrayLike, dy0: ArrayLike | None = None) -> FloatArray: ...

    def reset(
        self, y0: ArrayLike | None = None, dy0: ArrayLike | None = None
    ) -> FloatArray | None:
        """Start on the steady state of y0 (rest) or of the ramp y0 + dy0·(t − t₀).

        On a ramp the filter's steady state is ŷ' = dy0, higher derivatives zero and
        ŷ = y0 − (a₁/a₀)·dy0 (the filter's lag); ``foh`` and ``tustin`` keep it exactly.
        Without ``y0`` the filter forgets its state and the next :meth:`update` starts at rest
        on its sample.

        Returns:
            The estimates ``[ŷ, ŷ', …]``, shape ``(order, channels)``; ``None`` without ``y0``.
        """
        if y0 is None:
            if dy0 is not None:
                raise InvalidArgument("`dy0` needs `y0`: the ramp starts at a position")
            self._xi[...] = 0.0
            self._y_prev[...] = 0.0
            self._started = False
            return None
        y = as_vector("y0", y0, self.channels)
        self._xi[...] = 0.0
        self._xi[0] = y
        if dy0 is not None:
            dy = as_vector("dy0", dy0, self.channels)
            self._xi[1] = dy
            self._xi[0] = y - dy * (self.A[-1, 1] / self.A[-1, 0])  # A[-1] = −[a₀, a₁, …]
        self._y_prev = y.copy()
        self._started = True
        return self._xi.copy()

    def update(self, y: ArrayLike) -> FloatArray:
        """Advance one sample with the new measurement y_k; returns ``(order, channels)``."""
        yk: FloatArray
        if type(y) is np.ndarray and y.dtype == _F64 and y.shape == (self.channels,):
            yk = y  # a float vector of the right size (the sensor model's): used as it is
        else:
            yk = as_vector("y", y, self.channels)
        if not self._started:
            return self.reset(yk)
        xi = self.Phi @ self._xi
        xi += np.multiply.outer(self.G0, self._y_prev)
        if self.G1 is not None:
            xi += np.multiply.outer(self.G1, yk)
        self._xi = xi
        self._y_prev = yk.copy()
        return xi.copy()

    @property
    def estimates(self) -> FloatArray:
        """The latest ``[ŷ, ŷ', …]``, shape ``(order, channels)`` (a copy)."""
        return self._xi.copy()

    def __repr__(self) -> str:
        return (
            f"StateVariableFilter(channels={self.channels}, order={self.order}, "
            f"bandwidth={self.bandwidth:g} rad/s, dt={self.dt:g} s, method={self.method!r})"
        )


def _discretize(
    A: FloatArray, B: FloatArray, dt: float, method: str
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Φ_d, G₀, G₁ of ξ_k = Φ_d ξ_{k−1} + G₀ y_{k−1} + G₁ y_k (G₁ = None for ZOH)."""
    m = A.shape[0]
    if method == "tustin":
        half = 0.5 * dt * A
        lhs = np.eye(m) - half
        Phi = np.asarray(np.linalg.solve(lhs, np.eye(m) + half), dtype=np.float64)
        G = np.asarray(np.linalg.solve(lhs, 0.5 * dt * B), dtype=np.float64)
        return Phi, G, G.copy()
    # exp([[A, B, 0], [0, 0, 1/dt], [0, 0, 0]]·dt) = [[Φ, Γ, Λ], [0, 1, 1], [0, 0, 1]] with
    # Γ = ∫₀^dt e^{A(dt−σ)}B dσ (held input) and Λ = ∫₀^dt e^{A(dt−σ)}B σ/dt dσ (ramp part).
    aug = np.zeros((m + 2, m + 2))
    aug[:m, :m] = A * dt
    aug[:m, m] = B * dt
    aug[m, m + 1] = 1.0
    E = np.asarray(expm(aug), dtype=np.float64)
    Phi, Gamma, Lam = E[:m, :m], E[:m, m], E[:m, m + 1]
    if method == "zoh":
        return Phi, Gamma.copy(), None
    return Phi, Gamma - Lam, Lam.copy()


class FilteredSensors:
    """Sensor model ``sensors(t, x) -> Measurement``: measured positions, filtered velocities.

    Reads the link positions q and the motor positions θ (for an antagonistic robot
    θ = [α, β]) from the simulated state, optionally quantizes them to ``resolution`` and adds
    Gaussian noise, and returns them with the velocities estimated by one
    :class:`StateVariableFilter` per position (the true velocities are never read). The filter
    advances once per call and the calls must come every ``dt`` (the controller's sampling
    period, as ``ep.simulate`` makes them): a call at the same time returns the same reading,
    any other time step raises. A new run (time starting again) needs :meth:`reset` first
    (``ep.simulate`` calls it at the start of every run); the filters then start at rest at the
    first measured positions.

    Args:
        robot: The simulated robot.
        dt: Sampling period in [s]; must equal ``dt_control`` of the simulation.
        bandwidth: Filter bandwidth in [rad/s], at most the Nyquist frequency π/dt.
        order: Filter order (≥ 2).
        method: ``"zoh"``, ``"foh"`` or ``"tustin"``.
        poles: ``"butterworth"`` or ``"binomial"``.
        link: Also measure the links (q and its estimated velocity); needed by feedback
            linearization.
        filter_positions: Return the filtered positions instead of the measured ones.
        resolution: Encoder quantization step in [rad] (``None``: exact).
        noise: Standard deviation of white measurement noise in [rad] (0: none).
        seed: Seed of the noise generator.
    """

    def __init__(
        self,
        robot: ActuatedRobot,
        dt: float,
        bandwidth: float,
        order: int = 2,
        method: str = "tustin",
        poles: str = "butterworth",
        *,
        link: bool = True,
        filter_positions: bool = False,
        resolution: float | None = None,
        noise: float = 0.0,
        seed: int | None = None,
    ) -> None:
        if not isinstance(robot, ActuatedRobot):
            raise InvalidArgument(
                f"`robot` must be an elastic-pin robot, got {type(robot).__name__}"
            )
        self.robot = robot
        self.link = bool(link)
        self.filter_positions = bool(filter_positions)
        n = robot.n
        self._pos_index = np.concatenate(
            (np.arange(n) if self.link else np.zeros(0, dtype=int), robot.layout.motor_positions)
        )
        self._n_link = n if self.link else 0
        self.filter = StateVariableFilter(
            self._pos_index.size, dt, bandwidth, order=order, method=method, poles=poles
        )
        self.dt = self.filter.dt
        if resolution is not None:
            resolution = positive_scalar("resolution", resolution)
        self.resolution = resolution
        self.noise = nonnegative_scalar("noise", noise)
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._t: float | None = None
        self._last: Measurement | None = None

    def reset(self) -> None:
        """Forget the filter state and restart the noise sequence (before a new run)."""
        self._t = None
        self._last = None
        self.filter.reset()
        self._rng = np.random.default_rng(self._seed)

    def measure_positions(self, x: FloatArray) -> FloatArray:
        """The position reading [q, θ] (or θ) of a state: quantized and noisy as configured."""
        y = np.asarray(x, dtype=float)[self._pos_index]
        if self.noise > 0.0:
            y = y + self._rng.normal(0.0, self.noise, y.shape)
        if self.resolution is not None:
            y = np.round(y / self.resolution) * self.resolution
        return y

    def __call__(self, t: float, x: FloatArray) -> Measurement:
        """The measurement at sample time t [s] of state x (positions and filtered velocities).

        Raises:
            InvalidArgument: ``t`` is not the previous sample time plus ``dt`` (or the same
                time again); in particular time going backwards without a :meth:`reset`.
        """
        t = t if type(t) is float else real_number("t", t)
        if self._t is not None and self._last is not None:
            step = t - self._t
            if step == 0.0:
                return self._last
            if step < 0.0:
                raise InvalidArgument(
                    f"`t` = {t:.9g} s is before the previous sample at {self._t:.9g} s: the "
                    "filters hold the state of that run; call reset() before a new one"
                )
            if abs(step - self.dt) > 1e-9 * max(1.0, self.dt):
                raise InvalidArgument(
                    f"`t` = {t:.9g} s: the filters advance by dt = {self.dt:g} s per call, but "
                    f"the previous call was at {self._t:.9g} s; use the simulation's "
                    "dt_control as `dt`"
                )
        y = self.measure_positions(x)
        est = self.filter.update(y) if self.filter.started else self.filter.reset(y)
        pos = est[0] if self.filter_positions else y
        nl = self._n_link
        m = Measurement(
            theta=pos[nl:].copy(),
            dtheta=est[1, nl:].copy(),
            q=pos[:nl].copy() if self.link else None,
            dq=est[1, :nl].copy() if self.link else None,
        )
        self._t = t
        self._last = m
        return m

    def __repr__(self) -> str:
        return f"FilteredSensors({self.robot!r}, {self.filter!r})"
