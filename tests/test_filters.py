"""Sampled state-variable filters (Palli §VI): discretizations, steady states, sensor model."""

from __future__ import annotations

import numpy as np
import pytest
from elastic_pin.control.filters import METHODS, filter_polynomial
from scipy.integrate import solve_ivp

import elastic_pin as ep
from elastic_pin import control

DT = 1e-3


def test_filter_polynomials() -> None:
    w = 7.0
    assert np.allclose(filter_polynomial(2, w), [w**2, np.sqrt(2) * w])
    assert np.allclose(filter_polynomial(3, w), [w**3, 2 * w**2, 2 * w])
    assert np.allclose(filter_polynomial(3, w, "binomial"), [w**3, 3 * w**2, 3 * w])
    with pytest.raises(ep.InvalidArgument, match="`poles`"):
        filter_polynomial(2, w, "chebyshev")


@pytest.mark.parametrize("method", METHODS)
def test_constant_input_gives_exact_value_and_zero_derivatives(method: str) -> None:
    f = control.StateVariableFilter(3, DT, 150.0, order=3, method=method)
    y = np.array([0.3, -1.0, 2.0])
    f.reset(y)
    for _ in range(20):
        est = f.update(y)
    assert np.allclose(est[0], y, rtol=0, atol=1e-14)
    assert np.allclose(est[1], 0.0, atol=1e-10) and np.allclose(est[2], 0.0, atol=1e-7)


@pytest.mark.parametrize("order", [2, 3, 4])
@pytest.mark.parametrize("method", METHODS)
def test_ramp_slope_and_lag(method: str, order: int) -> None:
    """On a ramp y = c t the velocity estimate is c and ŷ lags by a₁/a₀·c, exactly from the
    start for FOH and Tustin. ZOH sees the samples as a staircase: ŷ lags half a sample more
    and the sampled velocity keeps a bias of O(ω dt) (0.3 % here for order 2)."""
    c = 0.7
    f = control.StateVariableFilter(1, DT, 200.0, order=order, method=method)
    a = filter_polynomial(order, 200.0)
    lag = a[1] / a[0] * c
    f.reset([0.0], [c])
    steps = 1 if method != "zoh" else 400
    for k in range(1, steps + 1):
        est = f.update([c * k * DT])
    t = steps * DT
    if method == "zoh":
        assert abs(est[1, 0] - c) < 5e-3 * c
        assert abs(est[0, 0] - (c * t - lag - 0.5 * DT * c)) < 1e-7
    else:
        assert abs(est[1, 0] - c) < 1e-12 and abs(est[0, 0] - (c * t - lag)) < 1e-12


def _continuous(f: control.StateVariableFilter, u, t_end: float) -> np.ndarray:
    """The continuous filter's states at the samples for the input u(k, t) of sample interval k.

    Integrated one sample interval at a time, so that the solver never steps across the
    input's jumps (ZOH) or kinks (FOH); a single solve across them fails its step-size
    control at these tolerances on scipy 1.17.
    """
    steps = round(t_end / DT)
    xi = np.zeros(f.order)
    out = [xi]
    for k in range(steps):
        sol = solve_ivp(
            lambda t, z, k=k: f.A @ z + f.B * u(k, t),
            (k * DT, (k + 1) * DT),
            xi,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        assert sol.success, sol.message
        xi = sol.y[:, -1]
        out.append(xi)
    return np.array(out).T


@pytest.mark.parametrize("method", ["zoh", "foh"])
def test_zoh_and_foh_are_exact_for_their_hold(method: str) -> None:
    """ZOH equals the continuous filter driven by the held samples, FOH by their linear
    interpolation (the definition of each discretization)."""
    f = control.StateVariableFilter(1, DT, 300.0, order=3, method=method)
    samples = np.sin(17.0 * DT * np.arange(201))

    def held(k: int, t: float) -> float:
        del t
        return samples[k]

    def linear(k: int, t: float) -> float:
        return samples[k] + (t / DT - k) * (samples[k + 1] - samples[k])

    ref = _continuous(f, held if method == "zoh" else linear, 0.2)
    f.reset([0.0])
    est = np.array([f.estimates[:, 0]] + [f.update([y])[:, 0] for y in samples[1:]])
    scale = np.abs(ref).max(axis=1)
    assert np.allclose(est.T, ref, rtol=0, atol=1e-9 * scale[:, None])


def test_velocity_of_a_sinusoid_follows_the_filter_frequency_response() -> None:
    """In steady state ŷ' = Re(jω H(jω) A e^{jωt}) up to the O(dt²) discretization error."""
    w, wc = 12.0, 250.0
    a = filter_polynomial(2, wc)
    H = a[0] / ((1j * w) ** 2 + a[1] * 1j * w + a[0])
    for method in ("foh", "tustin"):
        f = control.StateVariableFilter(1, DT, wc, method=method)
        f.reset([0.0], [w])
        ks = np.arange(1, 2001)
        est = np.array([f.update([np.sin(w * k * DT)])[1, 0] for k in ks])
        t = ks * DT
        want = np.real(1j * w * H * np.exp(1j * (w * t - np.pi / 2)))
        assert np.abs(est[1000:] - want[1000:]).max() < 1e-4 * w
        # ... and the true velocity within the filter's phase lag.
        assert np.abs(est[1000:] - w * np.cos(w * t[1000:])).max() < 0.1 * w


def test_filter_argument_checks() -> None:
    with pytest.raises(ep.InvalidArgument, match="`order`"):
        control.StateVariableFilter(1, DT, 100.0, order=1)
    with pytest.raises(ep.InvalidArgument, match="`method`"):
        control.StateVariableFilter(1, DT, 100.0, method="euler")
    with pytest.raises(ep.InvalidArgument, match="`dt`"):
        control.StateVariableFilter(1, 0.0, 100.0)
    with pytest.raises(ep.InvalidArgument, match="`y`"):
        control.StateVariableFilter(2, DT, 100.0).update([1.0, 2.0, 3.0])


@pytest.fixture(scope="module")
def vsa() -> ep.AntagonisticRobot:
    return ep.load_robot("two_link_vsa")


def test_sensors_never_read_velocities_and_follow_the_sample_clock(vsa) -> None:
    sensors = control.FilteredSensors(vsa, DT, 200.0)
    x = vsa.rest_state([0.3, 0.5], [20.0, 10.0])
    x_fast = x.copy()
    x_fast[[2, 3, 6, 7, 10, 11]] = 1e6  # true velocities are never read
    m0 = sensors(0.0, x_fast)
    assert np.array_equal(m0.q, x[:2]) and np.array_equal(m0.theta, x[[4, 5, 8, 9]])
    assert np.array_equal(m0.dq, [0.0, 0.0]) and np.array_equal(m0.dtheta, np.zeros(4))
    assert sensors(0.0, x) is m0  # the same sample again
    x1 = x.copy()
    x1[0] += 1e-3  # the link moved 1 mrad in one sample
    m1 = sensors(DT, x1)
    assert m1.dq[0] > 0.0 and m1.dq[1] == 0.0
    with pytest.raises(ep.InvalidArgument, match="dt_control"):
        sensors(3.5 * DT, x1)
    with pytest.raises(ep.InvalidArgument, match=r"before the previous sample.*reset\(\)"):
        sensors(0.0, x)  # time went back without a reset: refused, the state is kept
    assert sensors(DT, x1) is m1
    sensors.reset()
    m_new = sensors(0.0, x)  # after reset() a new run starts at rest
    assert np.array_equal(m_new.dq, [0.0, 0.0]) and np.array_equal(m_new.q, x[:2])


def test_sensor_quantization_and_noise(vsa) -> None:
    x = vsa.rest_state([0.3, 0.5], [20.0, 10.0])
    coarse = control.FilteredSensors(vsa, DT, 200.0, resolution=1e-3)
    m = coarse(0.0, x)
    reading = np.concatenate((m.q, m.theta))
    assert np.allclose(reading, np.round(reading / 1e-3) * 1e-3, rtol=0, atol=1e-15)
    assert np.abs(reading - x[[0, 1, 4, 5, 8, 9]]).max() <= 0.5e-3 + 1e-15
    noisy = [control.FilteredSensors(vsa, DT, 200.0, noise=1e-4, seed=3) for _ in range(2)]
    a, b = (s(0.0, x).q for s in noisy)
    assert np.array_equal(a, b) and not np.array_equal(a, x[:2])
    assert np.abs(a - x[:2]).max() < 1e-3
    no_link = control.FilteredSensors(vsa, DT, 200.0, link=False)
    m = no_link(0.0, x)
    assert m.q is None and m.dq is None and m.theta.shape == (4,)
    with pytest.raises(ep.InvalidArgument, match="`noise`"):
        control.FilteredSensors(vsa, DT, 200.0, noise=-1.0)


def test_sensors_drive_a_simulation(vsa) -> None:
    """In ep.simulate the filter advances once per control sample (a holding PD on α, β)."""
    x0 = vsa.rest_state([0.3, 0.5], [20.0, 10.0])
    theta_d = x0[[4, 5, 8, 9]]
    u_hold = vsa.rest_torque([0.3, 0.5], [20.0, 10.0])
    seen: list[float] = []

    def pd(t: float, m: ep.Measurement) -> np.ndarray:
        seen.append(t)
        return u_hold + 30.0 * (theta_d - m.theta) - 1.5 * m.dtheta

    sensors = control.FilteredSensors(vsa, DT, 200.0)
    res = ep.simulate(vsa, pd, x0, 0.2, DT, sensors=sensors)
    assert np.allclose(np.diff(seen), DT)
    assert np.abs(res.q - [0.3, 0.5]).max() < 0.05


def test_filter_reset_without_a_sample_forgets_the_state() -> None:
    f = control.StateVariableFilter(2, DT, 100.0)
    f.update([1.0, 2.0])
    moving = f.update([1.1, 2.3])
    assert f.started and moving[1, 0] > 0.0
    assert f.reset() is None and not f.started
    est = f.update([5.0, -1.0])  # starts at rest on its first sample again
    assert np.array_equal(est, [[5.0, -1.0], [0.0, 0.0]])
    with pytest.raises(ep.InvalidArgument, match="`dy0`"):
        f.reset(dy0=[1.0, 1.0])


def test_sensors_after_reset_repeat_the_run_exactly(vsa) -> None:
    """One FilteredSensors for several simulations: reset() between them restarts the filters
    and the noise sequence, so each run repeats the first; ep.simulate calls it unless told
    to continue (reset=False), and continuing from time 0 again is refused."""
    x0 = vsa.rest_state([0.3, 0.5], [20.0, 10.0])
    u_hold = vsa.rest_torque([0.3, 0.5], [20.0, 10.0])

    def pd(t: float, m: ep.Measurement) -> np.ndarray:
        return u_hold + 30.0 * (x0[[4, 5, 8, 9]] - m.theta) - 1.5 * m.dtheta

    sensors = control.FilteredSensors(vsa, DT, 200.0, noise=1e-5, seed=1)
    first = ep.simulate(vsa, pd, x0, 0.05, DT, sensors=sensors)
    with pytest.raises(ep.ControllerError, match="reset") as err:
        ep.simulate(vsa, pd, x0, 0.05, DT, sensors=sensors, reset=False)
    assert isinstance(err.value.__cause__, ep.InvalidArgument)
    sensors.reset()
    second = ep.simulate(vsa, pd, x0, 0.05, DT, sensors=sensors, reset=False)
    third = ep.simulate(vsa, pd, x0, 0.05, DT, sensors=sensors)  # simulate resets
    for run in (second, third):
        assert np.array_equal(first.x, run.x) and np.array_equal(first.u, run.u)
