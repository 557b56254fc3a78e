"""Contact you can trust (issue 11, point 4): the step follows the environment's stiffness
through the tool's effective mass, and the peak contact force between samples is kept."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.simulation.hybrid.contact_step import contact_frequency, peak_of_samples

#: The two-link arm released from its start pose falls under gravity onto a floor at z = 0.2 m.
FLOOR = ([0.0, 0.0, 0.2], [0.0, 0.0, 1.0])
T_FALL = 0.3  # the first impact and its rebound [s]
MEASURED: dict[float, float] = {}


@pytest.fixture(scope="module")
def falling() -> tuple[ep.ElasticJointRobot, np.ndarray]:
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot, robot.rest_state(ep.robot_spec("two_link").start_configuration)


def test_contact_frequency_is_that_of_the_tool_mass_on_the_wall(falling) -> None:
    robot, x0 = falling
    q = x0[:2]
    J = robot.arm.geometric_jacobian(q)[:3]
    n = np.array(FLOOR[1])
    inv_mass = float(n @ J @ np.linalg.solve(robot.arm.mass_matrix(q), J.T) @ n)
    wall = ep.ElasticWall(*FLOOR, 1e6)
    assert contact_frequency(robot, [wall], q) == pytest.approx(np.sqrt(1e6 * inv_mass), rel=1e-9)
    # Overdamped: the fast root ζω + sqrt(ζ²ω² − ω²) of the tool on the damper.
    damped = ep.ElasticWall(*FLOOR, 1e6, damping=1e4)
    w, c = np.sqrt(1e6 * inv_mass), 0.5 * 1e4 * inv_mass
    assert contact_frequency(robot, [damped], q) == pytest.approx(c + np.sqrt(c * c - w * w))


def test_peak_of_samples_finds_the_peak_between_samples() -> None:
    t = np.arange(-3, 4) * 0.5 + 0.21  # ω h = 0.5, the peak off the samples
    samples = np.maximum(np.cos(t), 0.0)
    assert 1.0 - samples.max() > 0.005  # the raw samples miss it
    assert peak_of_samples(samples) == pytest.approx(1.0, abs=2e-3)
    assert peak_of_samples(np.zeros(4)) == 0.0


def test_regression_wall_of_1e6_peak_force_and_path(falling) -> None:
    """Before: RK4 at the free-motion step recorded 1812 N against the adaptive 1953 N and q
    off by 0.043 rad."""
    robot, x0 = falling
    wall = ep.ElasticWall(*FLOOR, 1e6)
    rk4 = ep.simulate(robot, None, x0, T_FALL, environment=wall)
    ref = ep.simulate(robot, None, x0, T_FALL, environment=wall, method="adaptive")
    assert rk4.min_step < rk4.step  # the contact periods were refined
    peak, peak_ref = rk4.peak_contact_force.max(), ref.peak_contact_force.max()
    assert peak == pytest.approx(peak_ref, rel=0.01)
    assert np.abs(rk4.q - ref.q).max() < 0.01


def test_regression_contact_shorter_than_a_sample_is_not_lost(falling) -> None:
    """Before: with 1e10 N/m the adaptive run recorded a peak of 0 N (the bounce fell between
    samples) and RK4 diverged."""
    robot, x0 = falling
    wall = ep.ElasticWall(*FLOOR, 1e10)
    ref = ep.simulate(robot, None, x0, T_FALL, environment=wall, method="adaptive")
    rk4 = ep.simulate(robot, None, x0, T_FALL, environment=wall)
    assert np.all(ref.contact_force == 0.0)  # no sample in contact ...
    assert ref.peak_contact_force.max() > 1e5  # ... but the bounce is there
    assert rk4.peak_contact_force.max() == pytest.approx(ref.peak_contact_force.max(), rel=0.01)


@pytest.mark.parametrize("stiffness", [1e3, 1e4, 1e5, 1e6, 1e7, 1e8])
def test_default_peak_force_within_one_percent_of_the_adaptive_reference(
    falling, stiffness: float
) -> None:
    robot, x0 = falling
    wall = ep.ElasticWall(*FLOOR, stiffness)
    rk4 = ep.simulate(robot, None, x0, T_FALL, environment=wall)
    ref = ep.simulate(robot, None, x0, T_FALL, environment=wall, method="adaptive")
    peak_ref = ref.peak_contact_force.max()
    assert peak_ref > 50.0  # a real impact
    error = rk4.peak_contact_force.max() / peak_ref - 1.0
    MEASURED[stiffness] = error
    print(f"K_e = {stiffness:.0e} N/m: peak {peak_ref:.6g} N, relative error {error:+.2e}")
    assert abs(error) < 0.01


@pytest.mark.parametrize(("stiffness", "damping"), [(1e4, 50.0), (1e6, 500.0), (1e8, 5e3)])
def test_damped_wall_peak_force_within_one_percent(falling, stiffness, damping) -> None:
    """With damping (ζ ≈ 0.25) the force jumps to D_e·v at the onset: the onset is located
    within the step and its sample enters the peak (measured 6e-6, 2.2e-3, 2.5e-3; 1.9e-2 at
    1e6 N/m with the step boundaries alone)."""
    robot, x0 = falling
    wall = ep.ElasticWall(*FLOOR, stiffness, damping)
    rk4 = ep.simulate(robot, None, x0, T_FALL, environment=wall)
    ref = ep.simulate(robot, None, x0, T_FALL, environment=wall, method="adaptive")
    assert rk4.peak_contact_force.max() == pytest.approx(ref.peak_contact_force.max(), rel=0.01)
    assert np.abs(rk4.q - ref.q).max() < 1e-4


def test_peak_of_unequally_spaced_samples() -> None:
    t = np.array([0.0, 0.3, 0.5, 1.1, 1.4])
    samples = 1.0 - (t - 0.62) ** 2  # a parabola peaking between samples
    assert peak_of_samples(samples, t) == pytest.approx(1.0, rel=1e-12)


def test_contact_needing_too_many_steps_stops_with_what_to_change(falling) -> None:
    robot, x0 = falling
    wall = ep.ElasticWall(*FLOOR, 1e10)
    with pytest.raises(
        ep.StepLimitError, match=r"needs an RK4 step h <= .*`max_substeps` 50"
    ) as info:
        ep.simulate(robot, None, x0, T_FALL, environment=wall, method=ep.RK4(max_substeps=50))
    assert "stiffness 1e+10 N/m" in str(info.value)
    assert 0.0 < info.value.time < T_FALL and info.value.step < 1e-5


def test_max_substeps_is_checked() -> None:
    with pytest.raises(ep.InvalidArgument, match="`max_substeps` must be an integer >= 1"):
        ep.RK4(max_substeps=0)
