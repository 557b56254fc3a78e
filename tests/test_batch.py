"""Batched simulation (issue 13, point 1): every member of ``simulate_batch`` is the run that
``simulate`` makes of its input, and a member that fails stops alone.

Tolerance: 1e-12 of the state's (and the torque's) scale, the issue's bound. The batch runs
Pinocchio's ABA in the WORLD convention, which ``pin.abaInParallel`` uses and the library's
single calls use too, so the ABA values are the single run's; but it evaluates each stage's
linear map as one matrix product over all members (a gemm, of the map's non-zero columns),
where the single run takes one matrix-vector product of the whole map per member (a gemv): the
same terms, summed in another order, so states differ by rounding only. Measured: at most
7e-14 of the scale over these runs (Dexter falling onto its stops, 0.6 s), most runs 1e-14 or
exactly 0. With an environment the single run integrates its free passes through
``robot.state_derivative`` instead of the fused stage maps (same RK4, another order of the sums):
the same bound holds there (measured 2e-14).
"""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control

TOL = 1e-12
#: With an environment (see the module docstring).
TOL_CONTACT = 1e-12
FLOOR = ([0.0, 0.0, 0.2], [0.0, 0.0, 1.0])


def _same(batch: ep.BatchResult, refs: list[ep.SimulationResult], tol: float = TOL) -> None:
    assert len(batch) == len(refs)
    for i, ref in enumerate(refs):
        m = batch[i]
        assert m.success == ref.success and m.x.shape == ref.x.shape, (i, m.message)
        assert np.abs(m.x - ref.x).max() <= tol * max(1.0, np.abs(ref.x).max()), i
        assert np.abs(m.u - ref.u).max() <= tol * max(1.0, np.abs(ref.u).max()), i
        assert np.array_equal(m.at_joint_limit, ref.at_joint_limit), i
        assert np.allclose(m.joint_limit_penetration, ref.joint_limit_penetration, atol=1e-12)
        assert np.allclose(m.peak_contact_force, ref.peak_contact_force, rtol=1e-9, atol=1e-9)
        assert m.step == ref.step and m.min_step == ref.min_step, i
        assert m.integrator == ref.integrator and repr(m.joint_limits) == repr(ref.joint_limits)


@pytest.fixture(scope="module")
def two_link() -> ep.ElasticJointRobot:
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot


def _pd_members(robot: ep.ElasticJointRobot, targets: np.ndarray, kp: float, kd: float) -> list:
    return [control.JointPD(robot, q, np.full(robot.n, kp), np.full(robot.n, kd)) for q in targets]


def test_two_link_members_equal_simulate_with_stops(two_link) -> None:
    """Four JointPD runs; two targets lie beyond the elbow's limit, so those members press
    into the stop (refined periods) while the others never touch it."""
    rng = np.random.default_rng(0)
    lo, hi = two_link.arm.lower_limits, two_link.arm.upper_limits
    targets = np.array([[0.3, 0.5], [-0.4, 1.0], [0.2, hi[1] + 0.4], [0.0, lo[1] - 0.3]])
    x0 = np.array([two_link.rest_state(rng.uniform(-0.3, 0.3, 2)) for _ in targets])
    members = _pd_members(two_link, targets, 80.0, 6.0)
    batch = ep.simulate_batch(two_link, members, x0, 0.5)
    refs = [ep.simulate(two_link, c, x, 0.5) for c, x in zip(members, x0, strict=True)]
    _same(batch, refs)
    assert batch.at_joint_limit[2:].any() and not batch.at_joint_limit[:2].any()
    assert batch.x.shape == (4, 501, 8) and batch.success.all()


def test_dexter_free_fall_onto_its_stops_equals_simulate() -> None:
    """Dexter released with zero torque falls onto a stop (about 0.47 s from its start
    pose); three members from nearby poses, 0.6 s, default stops."""
    robot = ep.load_robot("dexter")
    q0 = np.asarray(ep.robot_spec("dexter").start_configuration, dtype=float)
    x0 = np.array([robot.rest_state(q0 + d) for d in (0.0, 0.05, -0.05)])
    batch = ep.simulate_batch(robot, None, x0, 0.6)
    refs = [ep.simulate(robot, None, x, 0.6) for x in x0]
    _same(batch, refs)
    assert batch.at_joint_limit.any()


def test_members_equal_simulate_against_a_wall(two_link) -> None:
    """The two-link arm falls onto a stiff floor from three poses; one starts far above."""
    wall = ep.ElasticWall(*FLOOR, 1e5, damping=50.0)
    q0 = np.asarray(ep.robot_spec("two_link").start_configuration, dtype=float)
    x0 = np.array([two_link.rest_state(q0 + d) for d in ([0.0, 0.0], [0.1, -0.1], [-0.3, 0.2])])
    for method in ("rk4", ep.Exponential()):  # the exponential method: all five stages checked
        batch = ep.simulate_batch(two_link, None, x0, 0.3, environment=wall, method=method)
        refs = [ep.simulate(two_link, None, x, 0.3, environment=wall, method=method) for x in x0]
        _same(batch, refs, TOL_CONTACT)
        for i, ref in enumerate(refs):
            assert np.allclose(batch.contact_force[i], ref.contact_force, rtol=1e-9, atol=1e-9)
        assert batch.peak_contact_force.max() > 1.0


def test_antagonistic_members_with_their_own_springs_equal_simulate(two_link_vsa) -> None:
    """two_link_vsa under Palli's decoupled law, members with different transmission scales
    (robot_variants), different targets, filtered velocity sensors (one copy per member)."""
    robot = two_link_vsa
    scales = [1.0, 0.9, 1.1]
    springs = [ep.ExponentialSpring(k=2000.0 * s, b=10.0) for s in scales]
    robots = ep.robot_variants(
        robot, motor_inertia=[robot.motor_inertia * s for s in scales], spring=springs
    )
    laws = []
    x0 = []
    for r, q in zip(robots, ([0.3, 0.5], [0.1, 0.2], [-0.2, 0.4]), strict=True):
        qref = control.Constant(q)
        sref = control.Constant([20.0, 12.0])
        law = control.FeedbackLinearization(r, qref, sref)
        laws.append(law)
        x0.append(law.reference_state(0.0) + 0.01)
    x0 = np.array(x0)
    sensors = [control.FilteredSensors(r, 1e-3, 300.0) for r in robots]
    batch = ep.simulate_batch(robots, laws, x0, 0.2, sensors=sensors)
    refs = [
        ep.simulate(r, law, x, 0.2, sensors=control.FilteredSensors(r, 1e-3, 300.0))
        for r, law, x in zip(robots, laws, x0, strict=True)
    ]
    _same(batch, refs)
    assert not np.array_equal(batch.x[0], batch.x[1])


def test_per_member_stiffness_and_one_shared_controller(two_link) -> None:
    """Members built by robot_variants with their own K and rotor inertia; one controller
    object is copied for each member."""
    robots = ep.robot_variants(
        two_link, stiffness=[[800.0, 500.0], [400.0, 300.0]], motor_inertia=[0.02, 0.05]
    )
    assert robots[1].joint_stiffness.tolist() == [400.0, 300.0]
    assert robots[1].motor_inertia.tolist() == [0.05, 0.05]
    law = control.JointPD(two_link, [0.3, 0.4], [60.0, 60.0], [5.0, 5.0])
    x0 = np.array([r.rest_state([0.0, 0.2]) for r in robots])
    batch = ep.simulate_batch(robots, law, x0, 0.5)
    refs = [ep.simulate(r, law, x, 0.5) for r, x in zip(robots, x0, strict=True)]
    _same(batch, refs)
    assert batch[0].step != batch[1].step or not np.array_equal(batch.x[0], batch.x[1])


def test_friction_adaptive_and_saturated_members_step_on_their_own(two_link) -> None:
    """Dry friction, the adaptive method and motor saturation: the members run their own
    steppers and equal simulate exactly."""
    rubbing = ep.ElasticJointRobot(
        two_link.arm,
        two_link.joint_stiffness,
        two_link.motor_inertia,
        motor_friction=ep.Friction(coulomb=0.05, static=0.08, stribeck_velocity=0.01),
    )
    rubbing.set_motor_limits(two_link.motor_torque_limit, two_link.motor_speed_limit)
    x0 = np.array([rubbing.rest_state([0.2, 0.3]), rubbing.rest_state([0.0, 0.6])])
    law = control.JointPD(rubbing, [0.4, 0.4], [300.0, 300.0], [5.0, 5.0])
    for kwargs in ({}, {"method": "adaptive", "friction": False}, {"torque_limit": "robot"}):
        batch = ep.simulate_batch(rubbing, law, x0, 0.3, **kwargs)
        refs = [ep.simulate(rubbing, law, x, 0.3, **kwargs) for x in x0]
        for i, ref in enumerate(refs):
            assert np.array_equal(batch[i].x, ref.x), kwargs
            assert np.array_equal(batch[i].u, ref.u), kwargs


def test_a_failing_member_stops_alone(two_link) -> None:
    """Member 1's gains make it diverge; member 2 passes a limit with joint_limits="error";
    member 3's controller raises. Members 0 goes on, each failure is reported by itself and
    the failed member keeps its samples up to the failure, NaN after."""
    x0 = np.array([two_link.rest_state([0.1, 0.2])] * 4)
    good = control.JointPD(two_link, [0.3, 0.4], [60.0, 60.0], [5.0, 5.0])

    def wild(t: float, m: ep.Measurement) -> np.ndarray:
        return 5e3 * m.theta  # positive feedback: the state runs away

    hi = two_link.arm.upper_limits[1]
    reach = control.JointPD(two_link, [0.3, hi + 0.5], [200.0, 200.0], [8.0, 8.0])

    def broken(t: float, m: ep.Measurement) -> np.ndarray:
        if t > 0.1:
            raise ZeroDivisionError("no")
        return np.zeros(2)

    members = [good, wild, reach, broken]
    kwargs = {"joint_limits": "error", "divergence_limit": 100.0}
    batch = ep.simulate_batch(two_link, members, x0, 1.0, **kwargs)
    assert batch.status.tolist() == ["ok", "diverged", "error", "error"], batch.message
    assert "JointLimitError" in batch.message[2] and "ControllerError" in batch.message[3]
    for i in (1, 2, 3):
        with pytest.raises(ep.ElasticPinError) as info:
            ep.simulate(two_link, members[i], x0[i], 1.0, **kwargs)
        ref = info.value.result  # type: ignore[attr-defined]
        done = batch.samples[i]
        assert done == len(ref.time) and not batch[i].success
        assert np.abs(batch[i].x - ref.x).max() <= TOL * max(1.0, np.abs(ref.x).max())
        assert np.isnan(batch.x[i, done:]).all()
    ref0 = ep.simulate(two_link, good, x0[0], 1.0, **kwargs)
    assert np.abs(batch[0].x - ref0.x).max() <= TOL


def test_a_batched_controller_is_called_once_per_sample(two_link) -> None:
    calls = []

    class Batched:
        batched = True

        def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
            calls.append(m.theta.shape)
            return -20.0 * (m.theta - 0.3) - 2.0 * m.dtheta

    x0 = np.array([two_link.rest_state([0.1, 0.2]), two_link.rest_state([0.0, 0.5])])
    batch = ep.simulate_batch(two_link, Batched(), x0, 0.1)
    assert calls == [(2, 2)] * 101

    def single(t: float, m: ep.Measurement) -> np.ndarray:
        return -20.0 * (m.theta - 0.3) - 2.0 * m.dtheta

    _same(batch, [ep.simulate(two_link, single, x, 0.1) for x in x0])


def test_interrupt_keeps_the_batch_so_far(two_link) -> None:
    def progress(t: float, t_final: float) -> None:
        if t >= 0.05:
            raise KeyboardInterrupt

    x0 = np.array([two_link.rest_state([0.1, 0.2])] * 2)
    with pytest.raises(ep.SimulationInterrupted) as info:
        ep.simulate_batch(two_link, None, x0, 0.2, progress=progress)
    partial = info.value.result
    assert isinstance(partial, ep.BatchResult)
    assert partial.status.tolist() == ["interrupted"] * 2
    assert partial.samples.tolist() == [50, 50] and len(partial[0].time) == 50


def test_batch_argument_checks(two_link, two_link_vsa, monkeypatch) -> None:
    x0 = np.array([two_link.rest_state([0.0, 0.0])] * 2)
    with pytest.raises(ep.InvalidArgument, match=r"`x0` must have shape \(B, nx\)"):
        ep.simulate_batch(two_link, None, x0[0], 0.1)
    with pytest.raises(ep.InvalidArgument, match="holds 1 robots for 2 members"):
        ep.simulate_batch([two_link], None, x0, 0.1)
    with pytest.raises(ep.InvalidArgument, match=r"`robot\[1\]`"):
        ep.simulate_batch([two_link, two_link_vsa], None, x0, 0.1)
    with pytest.raises(ep.InvalidArgument, match="`controller` holds 3 entries"):
        ep.simulate_batch(two_link, [None] * 3, x0, 0.1)
    with pytest.raises(ep.InvalidArgument, match="`threads`"):
        ep.simulate_batch(two_link, None, x0, 0.1, threads=0)
    with pytest.raises(ep.InvalidArgument, match=r"x0\[1\]"):
        ep.simulate_batch(two_link, None, np.vstack((x0[0], np.full(8, np.nan))), 0.1)
    monkeypatch.setenv("ELASTIC_PIN_THREADS", "two")
    with pytest.raises(ep.InvalidArgument, match="ELASTIC_PIN_THREADS"):
        ep.simulate_batch(two_link, None, x0, 0.1)
    monkeypatch.setenv("ELASTIC_PIN_THREADS", "1")
    assert ep.simulate_batch(two_link, None, x0, 0.01).threads == 1
    with pytest.raises(ep.InvalidArgument, match="member 2 is out of range"):
        ep.simulate_batch(two_link, None, x0, 0.01)[2]


def test_robot_variants_checks(two_link) -> None:
    with pytest.raises(ep.InvalidArgument, match="not drive constants"):
        ep.robot_variants(two_link, coupling=[1.0])
    with pytest.raises(ep.InvalidArgument, match="one member count"):
        ep.robot_variants(two_link, stiffness=[1.0, 2.0], motor_inertia=[1.0])
    with pytest.raises(ep.InvalidArgument, match="stiffness"):
        ep.robot_variants(two_link, stiffness=[-1.0])


@pytest.mark.parametrize("law", ["joint_pd_online", "cartesian"])
def test_a_controller_batch_equals_the_members_run_alone(law) -> None:
    """Dexter under a ControllerBatch (one vectorized call per sample) of laws with their own
    targets: each member equals its own law simulated alone (the batched controller's rows
    equal the members' calls, tests/test_batch_controllers.py)."""
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = np.asarray(ep.robot_spec("dexter").start_configuration, dtype=float)
    rng = np.random.default_rng(4)
    targets = [q0 + 0.1 * rng.standard_normal(robot.n) for _ in range(3)]
    if law == "cartesian":
        kp = np.r_[np.full(3, 2000.0), np.full(3, 50.0)]
        laws = [
            control.CartesianCompliance(
                robot, robot.arm.tool_pose(q), kp, np.full(robot.n, 15.0), q_d=q
            )
            for q in targets
        ]
    else:
        gains = np.full(robot.n, 300.0), np.full(robot.n, 15.0)
        laws = [control.JointPD(robot, q, *gains, gravity="online") for q in targets]
    x0 = np.array([robot.rest_state(q0) for _ in targets])
    batch = ep.simulate_batch(robot, control.ControllerBatch(laws), x0, 0.3)
    _same(batch, [ep.simulate(robot, c, x, 0.3) for c, x in zip(laws, x0, strict=True)])


def test_exponential_members_equal_simulate() -> None:
    """The exponential method (five ABA stages per step) in the batch: Dexter members under
    JointPD from nearby poses, and falling onto a stop with zero torque."""
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = np.asarray(ep.robot_spec("dexter").start_configuration, dtype=float)
    x0 = np.array([robot.rest_state(q0 + d) for d in (0.0, 0.05, -0.05)])
    method = ep.Exponential(step_ratio=2.5)
    law = control.JointPD(robot, q0 + 0.1, np.full(robot.n, 300.0), np.full(robot.n, 15.0))
    for controller, t_final in ((law, 0.3), (None, 0.6)):
        batch = ep.simulate_batch(robot, controller, x0, t_final, method=method)
        refs = [ep.simulate(robot, controller, x, t_final, method=method) for x in x0]
        _same(batch, refs)
        assert batch[0].method == "exponential"
    assert batch.at_joint_limit.any()


def test_antagonistic_members_against_a_wall_and_a_stop(two_link_vsa) -> None:
    """two_link_vsa with zero torque for 0.1 s (before its unheld cables go slack): one
    member starts with its tool 2 mm into a floor, one past its elbow's upper limit (the stop
    pushes it back until a cable slackens, in both runs), one starts near the first."""
    robot = two_link_vsa
    q0 = np.array([0.3, 0.5])
    hi = robot.arm.upper_limits[1]
    x0 = np.array([robot.rest_state(q, 20.0) for q in (q0, [0.3, hi + 0.02], [0.32, 0.52])])
    tool_z = robot.arm.tool_pose(q0)[2]
    wall = ep.ElasticWall([0.0, 0.0, tool_z + 0.002], [0.0, 0.0, 1.0], 1e4, damping=20.0)
    batch = ep.simulate_batch(robot, None, x0, 0.1, environment=wall)
    refs = []
    for x in x0:
        try:
            refs.append(ep.simulate(robot, None, x, 0.1, environment=wall))
        except ep.WorkingRangeError as exc:  # the member pushed off its stop slackens a cable
            refs.append(exc.result)  # type: ignore[attr-defined]
    _same(batch, refs, TOL_CONTACT)
    assert batch.at_joint_limit[1].any() and np.nanmax(batch.peak_contact_force[0]) > 0.0
    assert batch.status[0] == "ok" and batch.status[2] == "ok"


@pytest.mark.parametrize("method", ["rk4", "exponential"])
def test_many_distinct_members_use_stacked_maps(two_link, method) -> None:
    """Ten members with ten stiffnesses and two step sizes: more groups than the batch
    multiplies one by one, the case where it stacks their stage maps (one product over all
    members, the q and q̇ rows, which the stiffness does not enter, kept once per step size);
    the members are still simulate's runs, each with its own step."""
    stiffness = np.linspace(300.0, 1200.0, 10)[:, None] * np.array([1.0, 0.6])
    if method == "rk4":  # two step sizes (1 and 2 steps per period) among the members
        stiffness[::2] *= 16.0
    robots = ep.robot_variants(two_link, stiffness=stiffness)
    x0 = np.array([r.rest_state([0.2, 0.4]) for r in robots])
    law = control.JointPD(two_link, [0.4, 0.2], [80.0, 80.0], [4.0, 4.0])
    batch = ep.simulate_batch(robots, law, x0, 0.3, method=method)
    refs = [ep.simulate(r, law, x, 0.3, method=method) for r, x in zip(robots, x0, strict=True)]
    _same(batch, refs)  # each member's step is its single run's
    assert len({ref.step for ref in refs}) == (2 if method == "rk4" else 1)
    # The stiffnesses make ten different runs (not one run ten times).
    assert len({batch.x[i, -1].tobytes() for i in range(10)}) == 10
