"""The control periods of a run: the torque held from each sample to the next, samples at
exact multiples of the period, periods redone finer only where a stop or a wall acts, and a
run continued inside a wall contact.

Observed through ``ep.simulate`` and its result only. Already elsewhere, not repeated: the
sampled linear feedback against the exact zero-order-hold recursion (test_simulation), a run
far from every limit bit for bit the run without stops (test_joint_stops), continued runs
equal to one long run, on a stop, with the exponential method, with stateful laws
(test_joint_stops, test_exponential, test_continuation).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import elastic_pin as ep


def test_the_torque_is_held_from_the_sample_that_computed_it(weightless_one_link) -> None:
    """An open-loop torque that steps from 0 to 1 N·m at t_s = 12.5 ms, between the samples
    at 10 and 20 ms: the controller is asked once per sample, at t_k only, so the step acts
    from 20 ms on, and each sample's torque is held over the period after it. On the linear
    plant (no gravity) the exact run is x_{k+1} = Φ x_k + Γ u_k, Φ = e^{A dt},
    Γ = ∫₀^dt e^{As} ds B, with u_k the controller's answer at t_k: met within DOP853's
    tolerance (1e-9 of the state's scale; measured 4e-13), while a step acting from t_s (a
    torque evaluated inside the period) would move the motor velocity by 0.14 rad/s more by
    20 ms, 2e8 times the tolerance."""
    arm = weightless_one_link
    robot = ep.ElasticJointRobot(
        arm, stiffness=300.0, motor_inertia=0.05, motor_damping=0.2, link_damping=0.05
    )
    lin = robot.linearization(np.zeros(4))
    dt, t_s = 1e-2, 0.0125
    asked: list[float] = []

    def law(t: float, m: ep.Measurement) -> np.ndarray:
        asked.append(t)
        return np.array([1.0 if t >= t_s else 0.0])

    x0 = np.array([0.1, 0.0, 0.1, 0.0])
    res = ep.simulate(robot, law, x0, 0.1, dt, method=ep.Adaptive(rtol=1e-12, atol=1e-14))
    assert np.array_equal(asked, res.time)  # one call per sample, at the sample
    assert np.array_equal(res.u[:, 0], (res.time >= t_s).astype(float))
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4:] = lin.A * dt, lin.B * dt
    E = expm(aug)
    Phi, Gamma = E[:4, :4], E[:4, 4:]
    exact = [x0]
    for u in res.u[:-1]:
        exact.append(Phi @ exact[-1] + Gamma @ u)
    scale = np.abs(res.x).max()
    assert np.abs(res.x - np.array(exact)).max() < 1e-9 * scale
    # Had the step acted from t_s, the state at 20 ms would differ by the response to
    # 7.5 ms of torque: far more than the tolerance, so the test can fail.
    aug_s = np.zeros((5, 5))
    aug_s[:4, :4], aug_s[:4, 4:] = lin.A * 7.5e-3, lin.B * 7.5e-3
    early = expm(aug_s)[:4, 4:] @ np.ones(1)
    assert np.abs(early).max() > 1e6 * 1e-9 * scale


@pytest.mark.parametrize("t0", [0.0, 0.3])
def test_samples_are_at_multiples_of_the_period_without_drift(
    weightless_one_link, t0: float
) -> None:
    """10000 samples of 1 ms: every sample time is t0 + k·dt to two ulps (no accumulated
    sum: 10000 additions of 1e-3 drift by ~1e-13 s), the controller sees those very times,
    and the last sample is t_final."""
    robot = ep.ElasticJointRobot(weightless_one_link, stiffness=300.0, motor_inertia=0.05)
    seen: list[float] = []

    def law(t: float, m: ep.Measurement) -> np.ndarray:
        seen.append(t)
        return np.zeros(1)

    dt = 1e-3
    res = ep.simulate(robot, law, robot.rest_state(np.zeros(1)), t0 + 10.0, dt, t0=t0)
    k = np.arange(10001)
    assert res.time.shape == k.shape and res.dt_control == dt
    assert np.all(np.abs(res.time - (t0 + k * dt)) <= 2 * np.spacing(t0 + k * dt))
    assert np.array_equal(seen, res.time)
    assert res.time[0] == t0 and res.time[-1] == pytest.approx(t0 + 10.0, abs=1e-15)


def _contact_runs(weightless_limited_arm: ep.Arm, case: str, **method: float):
    """Link and motor moving together at 2 rad/s into the upper stop (0.5 rad) or a ceiling
    the tool reaches at q = π/6, 0.2 s at 10 ms periods; the run with the stop or wall, the
    same run without it."""
    robot = ep.ElasticJointRobot(weightless_limited_arm, stiffness=50.0, motor_inertia=0.05)
    x0 = robot.state([0.27], [2.0], [0.27], [2.0])
    kw: dict = {"method": ep.RK4(**method)}
    if case == "stop":
        hit = ep.simulate(
            robot, None, x0, 0.2, 1e-2, joint_limits=ep.JointStops(stiffness=2e3), **kw
        )
    else:
        wall = ep.ElasticWall([0.0, 0.0, 0.25], [0.0, 0.0, -1.0], 2e4, damping=20.0)
        hit = ep.simulate(robot, None, x0, 0.2, 1e-2, wall, joint_limits="ignore", **kw)
    free = ep.simulate(robot, None, x0, 0.2, 1e-2, joint_limits="ignore", **kw)
    return hit, free


@pytest.mark.parametrize("case", ["stop", "wall"])
def test_only_the_periods_where_a_stop_or_wall_acts_are_refined(
    weightless_limited_arm, case: str
) -> None:
    """The free-motion step (the plant's, 0.5/(40 rad/s) = 12.5 ms: one step per 10 ms
    period) serves every period until the first contact: those samples are the run without
    the stop or wall bit for bit; the period holding the onset (q = 0.5 at 0.115 s, or the
    tool at the ceiling at 0.127 s) is redone at a finer step (``min_step``), and the state at
    its end differs from the free run's."""
    hit, free = _contact_runs(weightless_limited_arm, case)
    assert hit.step == free.step == 1e-2
    assert hit.min_step < hit.step
    if case == "stop":
        touched = np.flatnonzero(hit.at_joint_limit[:, 0])
    else:
        touched = np.flatnonzero(hit.peak_contact_force > 0.0)
    first = int(touched[0])
    assert first == (12 if case == "stop" else 13)  # the end of the onset's period
    assert np.array_equal(hit.x[:first], free.x[:first])
    assert not np.array_equal(hit.x[first], free.x[first])


@pytest.mark.parametrize("case", ["stop", "wall"])
def test_a_refined_run_agrees_with_one_at_the_refined_step_throughout(
    weightless_limited_arm, case
) -> None:
    """Refining only the contact periods costs only the free periods' accuracy: the run at
    the default step agrees with one whose free step is capped at the refined step
    (``RK4(max_step=min_step)``: every period runs at least that fine) within RK4's error
    of the free motion, T·ω(ωh)⁴/120 of the amplitude (ω = 40 rad/s, h = 10 ms: 3.4e-3;
    measured 8.1e-4 for the stop, 7.1e-4 for the wall), and the run refined further
    (step_ratio halved) agrees with the capped one within that bound too (measured 9e-5,
    6e-5)."""
    coarse, _ = _contact_runs(weightless_limited_arm, case)
    fine, _ = _contact_runs(weightless_limited_arm, case, max_step=coarse.min_step)
    assert fine.step == pytest.approx(coarse.min_step) and fine.min_step <= coarse.min_step
    omega = 40.0
    amplitude = float(np.abs(coarse.x).max())
    bound = 0.2 * omega * (omega * coarse.step) ** 4 / 120.0 * amplitude
    difference = np.abs(coarse.x - fine.x).max()
    assert 1e-3 * bound < difference < bound, (difference, bound)
    finer, _ = _contact_runs(weightless_limited_arm, case, step_ratio=0.25)
    assert np.abs(finer.x - fine.x).max() < bound


@pytest.mark.parametrize("method", ["rk4", "adaptive"])
def test_a_run_continued_inside_a_wall_contact_repeats_the_long_run(
    weightless_one_link, method: str
) -> None:
    """A refined period is a function of its start alone, so the run into the ceiling
    stopped at 0.13 s (inside the contact that starts at 0.127 s) and continued, with
    ``continue_simulation`` and with ``simulate(t0=..., reset=False)`` from its last
    sample, repeats the 0.2 s run bit for bit (the adaptive method restarts at every sample
    anyway), contact force and its peaks included."""
    robot = ep.ElasticJointRobot(weightless_one_link, stiffness=50.0, motor_inertia=0.05)
    wall = ep.ElasticWall([0.0, 0.0, 0.25], [0.0, 0.0, -1.0], 2e4, damping=20.0)
    x0 = robot.state([0.27], [2.0], [0.27], [2.0])
    long = ep.simulate(robot, None, x0, 0.2, 1e-2, wall, method=method)
    first = ep.simulate(robot, None, x0, 0.13, 1e-2, wall, method=method)
    assert first.peak_contact_force[-1] > 0.0  # stopped inside the contact
    joined = ep.continue_simulation(first, None, 0.2, wall)
    for field in ("time", "x", "u", "contact_force", "peak_contact_force"):
        assert np.array_equal(getattr(joined, field), getattr(long, field)), field
    rest = ep.simulate(
        robot, None, first.x[-1], 0.2, 1e-2, wall, method=first.integrator, t0=0.13, reset=False
    )
    assert np.array_equal(rest.x, long.x[13:]) and np.array_equal(rest.time, long.time[13:])
