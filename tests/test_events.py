"""Hybrid events of a run (joint stops and walls as switched constraints): the located onsets
and releases give the hybrid system's own solution.

The plant is the one-link pendulum of ``tests/data`` without gravity: then one elastic joint is
linear time-invariant (M constant), and so is each mode of a linear stop, so the exact run is
piecewise e^{At}: the onset and release times are roots of closed-form signals, found here by
bisection on the matrix exponential. Everything is observed through ``ep.simulate`` and its
result.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

import elastic_pin as ep

UPPER = 0.5  # the stop of the limited pendulum [rad]: conftest.LIMITED_UPPER


def _stepper(A: np.ndarray, b: np.ndarray, h: float) -> np.ndarray:
    """The exact map of ẋ = A x + b over h [s] on [x, 1] (augmented matrix exponential)."""
    nx = len(b)
    aug = np.zeros((nx + 1, nx + 1))
    aug[:nx, :nx], aug[:nx, nx] = A * h, b * h
    return expm(aug)


def _affine(A: np.ndarray, b: np.ndarray, x: np.ndarray, t: float) -> np.ndarray:
    """The solution of ẋ = A x + b from x after t [s]."""
    return (_stepper(A, b, t) @ np.r_[x, 1.0])[: len(x)]


def _first_root(A, b, x, signal, t_max: float) -> float | None:
    """The first time in (0, t_max] where signal(x(t)) turns negative along ẋ = A x + b from
    x: on a grid of 1e-4 s (exact steps), then brentq on the exact solution."""
    h = 1e-4
    step = _stepper(A, b, h)
    z = np.r_[x, 1.0]

    def f(t: float) -> float:
        return signal(_affine(A, b, x, t))

    for j in range(1, round(t_max / h) + 1):
        z = step @ z
        if signal(z[: len(x)]) < 0.0:
            # A root on a grid point (within rounding) may fall on either side of it.
            lo = max(1e-9, (j - 1) * h) if f(max(1e-9, (j - 1) * h)) > 0.0 else (j - 2) * h
            hi = j * h if f(j * h) < 0.0 else (j + 1) * h
            return brentq(f, lo, hi, xtol=1e-15)
    return None


def _exact_bounce(
    A: np.ndarray, inertia: float, k: float, d: float, x0: np.ndarray, times: np.ndarray
) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """The exact run of the linear plant with the stop at UPPER (τ = −(k δ + d q̇) while
    engaged; onset where δ = q − UPPER turns positive, release where s = k δ + d q̇ falls to
    zero): the states at the equally spaced ``times`` and the (onset, release) times."""
    Ac = A.copy()
    Ac[1, 0] -= k / inertia
    Ac[1, 1] -= d / inertia
    bc = np.zeros(len(x0))
    bc[1] = k * UPPER / inertia
    modes = {False: (A, np.zeros(len(x0))), True: (Ac, bc)}

    def signal(y: np.ndarray, on: bool) -> float:
        delta, force = y[0] - UPPER, k * (y[0] - UPPER) + d * y[1]
        return force if on else -min(delta, force)

    pieces = []  # (start time, start state, engaged)
    contacts: list[tuple[float, float]] = []
    t, x, engaged = 0.0, x0, False
    t_end = float(times[-1])
    while t < t_end:
        pieces.append((t, x, engaged))
        M, b = modes[engaged]
        tau = _first_root(M, b, x, lambda y, on=engaged: signal(y, on), t_end - t)
        if tau is None:
            break
        x = _affine(M, b, x, tau)
        if engaged:
            contacts[-1] = (contacts[-1][0], t + tau)
        else:
            contacts.append((t + tau, math.inf))  # (release still to come)
        t, engaged = t + tau, not engaged
    spacing = float(times[1] - times[0])
    states: list[np.ndarray] = []
    for i, (t_k, x_k, on) in enumerate(pieces):
        t_next = pieces[i + 1][0] if i + 1 < len(pieces) else math.inf
        mine = [s for s in times if t_k <= s < t_next or (s == t_end and t_next == math.inf)]
        if not mine:
            continue
        M, b = modes[on]
        z = np.r_[_affine(M, b, x_k, float(mine[0]) - t_k), 1.0]
        step = _stepper(M, b, spacing)
        for _ in mine:
            states.append(z[: len(x0)])
            z = step @ z
    return np.array(states), contacts


@pytest.mark.parametrize("zeta", [0.0, 0.5])
def test_a_stop_bounce_is_the_piecewise_exact_solution(weightless_limited_arm, zeta) -> None:
    """Link and motor move together at 2 rad/s onto the upper stop (k = 2000 N·m/rad, d = 2ζ
    sqrt(k m), m = 1/12 kg·m² the rod's inertia about its joint). Onset at t = 0.115 s, between
    two samples; with ζ = 0.5 the stop releases where s = k δ + d q̇ falls to zero (before δ
    does) and the spring brings the link back for a second contact. The simulated samples are
    the exact hybrid solution within the RK4 bound T·ω(ωh)⁴/120 of the amplitude, summed over
    the free (ω = 40 rad/s, the free step) and the engaged modes (their ω, the refined step):
    both onsets and releases are located (an onset stepped across costs O(h) with the damped
    force jump, O(h²) without). The first stretch at the limit starts at the end of the period
    holding the exact onset, and the samples flagged at the limit are exactly those ending a
    period in which the exact link was beyond it. Measured: errors 3.6e-6 and 2.1e-7 (ζ = 0)
    against bounds 9.2e-5 and 5.8e-6 at step_ratio 0.1 and 0.05 (ratio 17; 16 with ζ = 0.5)."""
    robot = ep.ElasticJointRobot(weightless_limited_arm, stiffness=50.0, motor_inertia=0.05)
    inertia = float(weightless_limited_arm.mass_matrix(np.zeros(1))[0, 0])
    assert inertia == pytest.approx(1.0 / 12.0)
    k = 2e3
    d = 2.0 * zeta * math.sqrt(k * inertia)
    A = robot.linearization(np.zeros(4)).A
    x0 = robot.state([0.27], [2.0], [0.27], [2.0])
    dt, t_final = 1e-2, 0.2
    runs = [
        ep.simulate(
            robot,
            None,
            x0,
            t_final,
            dt,
            method=ep.RK4(step_ratio=r),
            joint_limits=ep.JointStops(stiffness=k, damping_ratio=zeta),
        )
        for r in (0.1, 0.05)
    ]
    exact, contacts = _exact_bounce(A, inertia, k, d, x0, runs[0].time)
    assert contacts[0][0] == pytest.approx(0.115, abs=1e-12)
    assert len(contacts) == (2 if zeta > 0 else 1)
    Ac = A.copy()
    Ac[1, 0] -= k / inertia
    Ac[1, 1] -= d / inertia
    omega_free = float(np.abs(np.linalg.eigvals(A)).max())
    omega_on = float(np.abs(np.linalg.eigvals(Ac)).max())
    amplitude = np.abs(exact).max()
    dense = np.arange(round(t_final / 1e-4) + 1) * 1e-4
    q_dense = _exact_bounce(A, inertia, k, d, x0, dense)[0][:, 0].reshape(-1)
    per_period = q_dense[1:].reshape(len(runs[0].time) - 1, -1).max(axis=1)
    beyond = np.r_[q_dense[0], per_period] > UPPER
    assert np.all(np.abs(np.r_[q_dense[0], per_period] - UPPER) > 1e-4)  # no grazing period
    errors = []
    for res in runs:
        assert res.min_step < res.step  # the engaged periods were refined
        bound = (
            t_final * omega_free * (omega_free * res.step) ** 4
            + t_final * omega_on * (omega_on * res.min_step) ** 4
        ) / 120.0
        errors.append(np.abs(res.x - exact).max())
        assert errors[-1] < bound * amplitude, (zeta, errors[-1], bound * amplitude)
        # The samples flagged at the limit: those ending a period in which the exact link
        # went beyond it (here by at least 1e-4 rad, far more than the runs' error).
        assert np.array_equal(res.at_joint_limit[:, 0] != 0, beyond)
        assert all(c.side == "upper" for c in res.joint_limit_contacts)
        assert res.joint_limit_contacts[0].start == pytest.approx(
            math.ceil(contacts[0][0] / dt) * dt, abs=1e-12
        )
    assert errors[0] / errors[1] > 10.0  # fourth order: halving the steps gains ~16 (measured)


def _ceiling_run(
    arm: ep.Arm, damping: float, step_ratio: float = 0.1
) -> tuple[ep.ElasticJointRobot, ep.ElasticWall, ep.SimulationResult]:
    """The free pendulum (no limits in reach, no gravity, no damping in the robot) swings up at
    2 rad/s into a ceiling at z = 0.25 m: its tool z = 0.5 sin q reaches it at q = π/6."""
    robot = ep.ElasticJointRobot(arm, stiffness=50.0, motor_inertia=0.05)
    ceiling = ep.ElasticWall([0.0, 0.0, 0.25], [0.0, 0.0, -1.0], 2e4, damping=damping)
    x0 = robot.state([0.27], [2.0], [0.27], [2.0])
    res = ep.simulate(robot, None, x0, 0.3, 1e-2, ceiling, method=ep.RK4(step_ratio=step_ratio))
    return robot, ceiling, res


@pytest.mark.parametrize("damping", [0.0, 40.0])
def test_a_wall_pushes_along_its_normal_and_never_pulls(weightless_one_link, damping) -> None:
    """Before the contact link and motor move rigidly (spring undeflected, no gravity):
    q(t) = 0.27 + 2t, so the tool reaches the ceiling at t* = (π/6 − 0.27)/2 = 0.1268 s. The
    force is exactly zero at every sample before the period holding t*, non-zero in that
    period's peak, along the wall's normal at every sample (frictionless: its tangential
    part is zero to rounding), and never pulls (n·f ≥ 0), also when, with damping, the
    force K_e δ − D_e ṗ·n falls to zero while the tool is still inside the plane."""
    _robot, ceiling, res = _ceiling_run(weightless_one_link, damping)
    onset = (math.pi / 6.0 - 0.27) / 2.0
    first = math.ceil(onset / 1e-2)
    assert np.all(res.peak_contact_force[:first] == 0.0)
    assert np.all(res.contact_force[:first] == 0.0)
    assert res.peak_contact_force[first] > 0.0
    normal = ceiling.normal
    along = res.contact_force @ normal
    tangential = res.contact_force - np.outer(along, normal)
    assert np.all(along >= 0.0)
    assert np.abs(tangential).max() <= 1e-12 * max(1.0, float(np.abs(along).max()))
    assert res.peak_contact_force.max() > 10.0  # a real impact, not a graze
    assert np.all(res.peak_contact_force >= np.linalg.norm(res.contact_force, axis=1))
    assert not res.contact_force[-1].any()  # it bounced off: free again at the end


def test_an_elastic_wall_returns_the_energy_it_took(weightless_one_link) -> None:
    """The robot without damping bounces off an undamped wall: the wall's spring stores and
    returns the energy, so the robot's energy after the release equals the energy before the
    onset (the located events keep RK4's order: the change shrinks ~16-fold per halving of
    step_ratio; crossing them inside a step leaves O(h²)). Measured: relative changes 1.0e-6
    and 3.1e-8 at step_ratio 0.1 and 0.05. A damped wall takes energy and never gives any."""
    changes = []
    for ratio in (0.1, 0.05):
        _robot, _wall, res = _ceiling_run(weightless_one_link, 0.0, ratio)
        free = np.flatnonzero(res.peak_contact_force == 0.0)
        before, after = free[free < 12], free[free > 12]
        assert len(before) >= 10 and len(after) >= 5  # free again well before the end
        energy = res.energy
        changes.append(abs(energy[after[-1]] - energy[0]) / energy[0])
        # Out of contact nothing exchanges energy: constant to RK4's drift.
        assert np.ptp(energy[before]) < 1e-7 * energy[0]
    assert changes[1] < 1e-6 and changes[0] / changes[1] > 8.0, changes
    _robot, _wall, damped = _ceiling_run(weightless_one_link, 40.0)
    energy = damped.energy
    free = np.flatnonzero(damped.peak_contact_force == 0.0)
    after = free[free > 12]
    assert np.all(energy[after] < 0.99 * energy[0])
    assert np.all(np.diff(energy[after]) < 1e-7 * energy[0])  # the next contacts take more
