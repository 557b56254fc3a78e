"""Batched controllers: B laws called as one on a batched measurement, through public names.

Row i of ``ControllerBatch(members)(t, m)`` must be member i's own answer to row i, and one law
given a batched measurement answers every row as it answers that row alone. The laws' batched
evaluation makes the same BLAS products as the members (``np.matmul`` over a stack with
the members' memory order calls the same kernel per slice), the same elementwise operations in
the same order, and the same Pinocchio calls (``pin.rneaInParallel`` with zero velocity and
acceleration is the gravity pass of ``pin.computeGeneralizedGravity``), so the rows agree to the
last bit on the development machine (the suite passes with a zero tolerance there). The
tolerance, 1e-12 of the row's largest torque, leaves room for a few ulps of a reordered sum of
n ≤ 8 products with cancellation, should another BLAS build pick another kernel for a stack;
it is far below any modelling effect (a change of 1e-9 in one gain shows).
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
import pytest
from test_feedback_linearization import position_reference, stiffness_reference
from test_output_dynamics import quadratic_robot

import elastic_pin as ep
from elastic_pin import analysis, control

ControllerBatch = control.ControllerBatch
HAS_PARALLEL_RNEA = hasattr(pin, "rneaInParallel") and hasattr(pin, "ModelPool")
B = 5
REL = 1e-12


def assert_rows_match(u: np.ndarray, rows: list[np.ndarray]) -> None:
    ref = np.array(rows)
    assert u.shape == ref.shape
    for i in range(len(rows)):
        scale = np.abs(ref[i]).max()
        assert np.abs(u[i] - ref[i]).max() <= REL * scale, (i, u[i] - ref[i])


def elastic(name: str, coupled: bool) -> ep.ElasticJointRobot:
    base = ep.load_robot(name)
    assert isinstance(base, ep.ElasticJointRobot)
    if not coupled:
        return base
    n = base.n
    C = np.eye(n) + np.tril(np.random.default_rng(5).uniform(-0.3, 0.3, (n, n)), -1)
    return ep.ElasticJointRobot(base.arm, base.joint_stiffness, base.motor_inertia, coupling=C)


def spd(rng: np.random.Generator, diag: np.ndarray) -> np.ndarray:
    """A full SPD gain with the given diagonal scale."""
    n = diag.size
    A = 0.2 * rng.standard_normal((n, n))
    return np.diag(diag) + A @ A.T * diag.min()


def measurements(robot: ep.ActuatedRobot, q0: np.ndarray, rng: np.random.Generator):
    n = robot.nu
    theta = np.resize(q0, n) + 0.05 * rng.standard_normal((B, n))
    dtheta = rng.standard_normal((B, n))
    return ep.Measurement(theta=theta, dtheta=dtheta)


def member_rows(members, t: float, m: ep.Measurement) -> list[np.ndarray]:
    """Each member, reset, on its own row (a fresh warm start, as the batch had)."""
    rows = []
    for i, law in enumerate(members):
        law.reset()
        rows.append(law(t, ep.Measurement(theta=m.theta[i], dtheta=m.dtheta[i])))
    return rows


GRAVITY = ("constant", "online", "static")
ELASTIC_CASES = [(r, c) for r in ("two_link", "dexter") for c in (False, True)]


@pytest.mark.parametrize("gravity", GRAVITY)
@pytest.mark.parametrize(("name", "coupled"), ELASTIC_CASES)
def test_joint_pd_batch_rows_are_the_members(name, coupled, gravity) -> None:
    robot = elastic(name, coupled)
    rng = np.random.default_rng(11)
    q0 = ep.robot_spec(name).start_configuration
    n = robot.n
    members = []
    for i in range(B):
        kp = rng.uniform(50.0, 150.0, n)
        kd = rng.uniform(1.0, 3.0, n)
        KP = spd(rng, kp) if i % 2 else kp  # full and diagonal gains in one batch
        members.append(control.JointPD(robot, q0 + 0.1 * rng.standard_normal(n), KP, kd, gravity))
    batch = ControllerBatch(members)
    assert batch.kind == "JointPD" and batch.size == B and batch.batched
    m = measurements(robot, q0, rng)
    batch.reset()
    u = batch(0.3, m)
    assert_rows_match(u, member_rows(members, 0.3, m))


def compliance_members(robot, name, gravity, rng):
    q0 = ep.robot_spec(name).start_configuration
    n = robot.n
    members = []
    for i in range(B):
        q_d = q0 + 0.05 * rng.standard_normal(n)
        x_d = robot.arm.tool_pose(q_d)
        if name == "two_link":
            x_d, kp = x_d[[0, 2]], rng.uniform(300.0, 600.0, 2)
        else:
            kp = np.r_[rng.uniform(200.0, 400.0, 3), rng.uniform(8.0, 15.0, 3)]
            if i == 1:
                x_d[5] += 2.0 * np.pi - 0.02  # the yaw error wraps
        KP = spd(rng, kp) if i == 2 else kp
        KD = rng.uniform(1.0, 5.0, n)
        if i == 3:  # a moving target x_d(t) (a path ending at x_d)
            start = x_d + 0.02
            path = control.QuinticLine(start, x_d, 1.0)
            law = control.CartesianCompliance(
                robot, path, KP, KD, q_d=q_d, gravity=gravity, t_end=1.0
            )
        else:
            law = control.CartesianCompliance(robot, x_d, KP, KD, q_d=q_d, gravity=gravity)
        members.append(law)
    return members, q0


@pytest.mark.parametrize("gravity", GRAVITY)
@pytest.mark.parametrize(("name", "coupled"), ELASTIC_CASES)
def test_compliance_batch_rows_are_the_members(name, coupled, gravity) -> None:
    robot = elastic(name, coupled)
    rng = np.random.default_rng(12)
    members, q0 = compliance_members(robot, name, gravity, rng)
    batch = ControllerBatch(members)
    assert batch.kind == "CartesianCompliance"
    m = measurements(robot, q0, rng)
    batch.reset()
    u = batch(0.4, m)
    assert_rows_match(u, member_rows(members, 0.4, m))


def vsa_members(robot: ep.AntagonisticRobot, rng):
    members = []
    for i in range(B):
        pos = -rng.uniform(6.0, 14.0, 4)
        stiff = -rng.uniform(15.0, 25.0, 2)
        gains = control.FeedbackGains.from_poles(2, pos, stiff)
        if i % 2:
            qref, sref = position_reference(i == 3), stiffness_reference(i == 3)
        else:
            qref = rng.uniform(0.2, 0.6, 2)
            sref = rng.uniform(15.0, 25.0, 2)
        members.append(control.FeedbackLinearization(robot, qref, sref, gains))
    return members


def vsa_measurement(robot, members, t, rng) -> ep.Measurement:
    states = []
    for law in members:
        x = law.reference_state(t)
        x[2:4] += rng.uniform(-0.2, 0.2, 2)
        x[:2] += rng.uniform(-0.02, 0.02, 2)
        states.append(x)
    ms = [robot.measure(x, link=True) for x in states]
    return ep.Measurement(
        *(np.array([getattr(mi, k) for mi in ms]) for k in ("theta", "dtheta", "q", "dq"))
    )


def fl_rows(members, t, m):
    return [
        law(t, ep.Measurement(m.theta[i], m.dtheta[i], m.q[i], m.dq[i]))
        for i, law in enumerate(members)
    ]


def test_feedback_linearization_batch_rows_are_the_members(two_link_vsa) -> None:
    rng = np.random.default_rng(13)
    members = vsa_members(two_link_vsa, rng)
    batch = ControllerBatch(members)
    assert batch.kind == "FeedbackLinearization"
    for t in (0.0, 0.37, 1.2):
        m = vsa_measurement(two_link_vsa, members, t, rng)
        u = batch(t, m)
        assert u.shape == (B, 4)
        assert_rows_match(u, fl_rows(members, t, m))


def test_each_law_takes_a_batched_measurement_with_its_own_gains(two_link_vsa) -> None:
    rng = np.random.default_rng(14)
    robot = elastic("dexter", True)
    q0 = ep.robot_spec("dexter").start_configuration
    m = measurements(robot, q0, rng)
    laws = [
        control.JointPD(robot, q0, spd(rng, np.full(8, 90.0)), 2.0, "online"),
        compliance_members(robot, "dexter", "online", rng)[0][3],  # a moving target
        compliance_members(robot, "dexter", "constant", rng)[0][0],
    ]
    for law in laws:
        rows = [law(0.2, ep.Measurement(m.theta[i], m.dtheta[i])) for i in range(B)]
        assert_rows_match(law(0.2, m), rows)
        assert_rows_match(law(0.2, m), rows)  # the batch kept for this B gives it again
    fl = vsa_members(two_link_vsa, rng)[1]
    mv = vsa_measurement(two_link_vsa, [fl] * B, 0.5, rng)
    assert_rows_match(fl(0.5, mv), fl_rows([fl] * B, 0.5, mv))
    static = control.JointPD(robot, q0, 90.0, 2.0, "static")
    with pytest.raises(ep.InvalidArgument, match=r"static.*ControllerBatch"):
        static(0.0, m)


def test_mixed_batches_loop_and_match() -> None:
    robot = elastic("dexter", False)
    rng = np.random.default_rng(15)
    q0 = ep.robot_spec("dexter").start_configuration
    cart, _ = compliance_members(robot, "dexter", "static", rng)

    def hold(t, m):
        return 3.0 * (q0 - m.theta) + t

    members = [
        control.JointPD(robot, q0, 80.0, 2.0, "static"),
        cart[0],
        hold,
        cart[3],
        control.JointPD(robot, q0, 70.0, 1.0, "online"),
    ]
    batch = ControllerBatch(members)
    assert batch.kind == "loop"
    m = measurements(robot, q0, rng)
    batch.reset()
    u = batch(0.25, m)
    rows = []
    for i, c in enumerate(members):
        if hasattr(c, "reset"):
            c.reset()
        rows.append(c(0.25, ep.Measurement(m.theta[i], m.dtheta[i])))
    assert np.array_equal(u, np.array(rows))  # the members' own calls: bit for bit


def test_reset_reaches_every_member() -> None:
    robot = elastic("two_link", False)
    q0 = ep.robot_spec("two_link").start_configuration

    class Counting:
        resets = 0

        def __call__(self, t, m):
            return np.zeros(2)

        def reset(self):
            self.resets += 1

    counter = Counting()
    pd = [control.JointPD(robot, q0 + 0.1 * k, 80.0, 2.0, "static") for k in range(2)]
    rng = np.random.default_rng(1)
    for members in (pd, [*pd, counter]):
        size = len(members)
        m = ep.Measurement(
            theta=q0 + 0.3 * rng.standard_normal((size, 2)), dtheta=np.zeros((size, 2))
        )
        batch = ControllerBatch(members)
        batch.reset()
        first = batch(0.0, m)
        # The static estimate starts from the last sample's q̄: the same reading gives a
        # (slightly) different answer until the warm starts are forgotten.
        assert not np.array_equal(batch(0.0, m), first)
        batch.reset()
        assert np.array_equal(batch(0.0, m), first)
    assert counter.resets == 2


def test_wrong_shapes_name_the_argument_and_shape(two_link_vsa) -> None:
    robot = elastic("dexter", False)
    q0 = ep.robot_spec("dexter").start_configuration
    batch = ControllerBatch([control.JointPD(robot, q0, 80.0, 2.0) for _ in range(B)])
    good = measurements(robot, q0, np.random.default_rng(2))
    with pytest.raises(
        ep.InvalidArgument, match=r"`measurement.theta` must have shape \(5, 8\).*\(4, 8\)"
    ):
        batch(0.0, ep.Measurement(good.theta[:4], good.dtheta))
    with pytest.raises(
        ep.InvalidArgument, match=r"`measurement.dtheta` must have shape \(5, 8\).*\(5, 7\)"
    ):
        batch(0.0, ep.Measurement(good.theta, good.dtheta[:, :7]))
    with pytest.raises(ep.InvalidArgument, match=r"`measurement.dtheta` is None"):
        batch(0.0, ep.Measurement(good.theta))
    fl = ControllerBatch(vsa_members(two_link_vsa, np.random.default_rng(3)))
    m = ep.Measurement(np.zeros((B, 4)), np.zeros((B, 4)), np.zeros((B, 3)), np.zeros((B, 2)))
    with pytest.raises(
        ep.InvalidArgument, match=r"`measurement.q` must have shape \(5, 2\).*\(5, 3\)"
    ):
        fl(0.0, m)
    loop = ControllerBatch([lambda t, m: m.theta] * 3)
    with pytest.raises(
        ep.InvalidArgument, match=r"`measurement.theta` must have shape \(3, n\).*\(2, 8\)"
    ):
        loop(0.0, ep.Measurement(np.zeros((2, 8))))
    with pytest.raises(ep.InvalidArgument, match="at least one"):
        ControllerBatch([])


def test_a_members_error_names_its_index() -> None:
    robot = quadratic_robot(1.0e5, 2.0e4)
    members = [control.FeedbackLinearization(robot, [0.3, -0.2], [30.0, 35.0]) for _ in range(4)]
    x = robot.state([0.3, -0.2], [0.0, 0.0], stiffness=[30.0, 35.0])
    X = np.tile(x, (4, 1))
    X[2, 8] = -2.0e4 / (1.0e5 * 0.02) - X[2, 4]  # Q singular at joint 1 of member 2 (eq. 46)
    ms = [robot.measure(xi, link=True) for xi in X]
    m = ep.Measurement(
        *(np.array([getattr(mi, k) for mi in ms]) for k in ("theta", "dtheta", "q", "dq"))
    )
    with pytest.raises(
        ep.SingularDecoupling, match=r"(?s)^member 2: decoupling matrix .*joint 'joint1'"
    ):
        ControllerBatch(members)(0.0, m)

    def failing(t, m):
        raise ZeroDivisionError("boom")

    loop = ControllerBatch([lambda t, m: np.zeros(2), failing])
    with pytest.raises(ZeroDivisionError) as err:
        loop(0.0, ep.Measurement(np.zeros((2, 2))))
    if sys.version_info >= (3, 11):  # exception notes (PEP 678) are new in Python 3.11
        assert "member 1" in err.value.__notes__[0]


@pytest.mark.skipif(not HAS_PARALLEL_RNEA, reason="no pin.rneaInParallel")
def test_parallel_online_gravity_equals_the_loop() -> None:
    """130 rows: two threads of 65 (one thread per 64 rows at most); the loop's values."""
    robot = elastic("dexter", False)
    q0 = ep.robot_spec("dexter").start_configuration
    rng = np.random.default_rng(4)
    size = 130
    comps = [
        control.GravityCompensation(robot, q0 + 0.1 * rng.standard_normal(8), "online")
        for _ in range(size)
    ]
    tt = q0 + 0.5 * rng.standard_normal((size, 8))
    expected = np.array([robot.arm.gravity(q) for q in tt])
    stack = control.GravityCompensation.stack
    for threads in (1, 2):
        assert np.array_equal(stack(comps, threads).torque(tt, tt), expected)
    assert np.array_equal(stack(comps[:1], 2).torque(tt[:1], tt[:1]), expected[:1])
    # One compensation for all rows (the same target for every run) gives the same gravity.
    assert np.array_equal(comps[0].torque(tt, tt), expected)


def test_a_batch_of_one_is_its_member() -> None:
    robot = elastic("dexter", True)
    q0 = ep.robot_spec("dexter").start_configuration
    law = control.JointPD(robot, q0, 90.0, 2.0, "online")
    m = measurements(robot, q0, np.random.default_rng(6))
    one = ep.Measurement(m.theta[:1], m.dtheta[:1])
    u = ControllerBatch([law])(0.0, one)
    assert u.shape == (1, 8) and np.array_equal(
        u[0], law(0.0, ep.Measurement(m.theta[0], m.dtheta[0]))
    )


def test_threads_and_protocol(monkeypatch) -> None:
    robot = elastic("two_link", False)
    law = control.JointPD(robot, [0.1, 0.2], 80.0, 2.0)
    monkeypatch.setenv("ELASTIC_PIN_THREADS", "3")
    assert ControllerBatch([law]).threads == 3
    assert ControllerBatch([law], threads=1).threads == 1
    monkeypatch.setenv("ELASTIC_PIN_THREADS", "many")
    with pytest.raises(ep.InvalidArgument, match="ELASTIC_PIN_THREADS"):
        ControllerBatch([law])
    with pytest.raises(ep.InvalidArgument, match="`threads`"):
        ControllerBatch([law], threads=0)
    batch = ControllerBatch([law, law], threads=1)
    assert isinstance(batch, ep.BatchedLaw) and ep.is_batched(batch)
    # A law without state between samples serves a whole batch; one with a warm start per
    # run, or an undeclared function, does not.
    assert ep.is_batched(law) and law.stateless
    static = control.JointPD(robot, [0.1, 0.2], 80.0, 2.0, "static")
    assert not ep.is_batched(static) and not ep.is_batched(lambda t, m: 0.0)
    assert analysis.as_regulation_law(law) is law  # still one law for the analysis

    def mine(t, m):
        return np.zeros_like(m.theta)

    mine.batched = True  # type: ignore[attr-defined]
    assert ep.is_batched(mine)


@pytest.mark.parametrize("one_full", [False, True])
def test_diagonal_gains_give_each_members_own_products(one_full) -> None:
    """Diagonal gains are applied as diagonal × vector, full ones as stacked products; both
    give each member's ``K @ x`` exactly (the off-diagonal terms of a diagonal K are exact
    zeros), and one full matrix in the batch selects the stacked products: the rows are the
    members' own answers, bit for bit, and the law's equation u = K_P(q_d − θ) − K_D θ̇ + g(q_d)
    to rounding."""
    robot = elastic("dexter", False)
    q0 = ep.robot_spec("dexter").start_configuration
    rng = np.random.default_rng(11)
    gains = [rng.uniform(1.0, 9.0, 8) for _ in range(B)]
    KP = [np.diag(k) for k in gains]
    if one_full:
        KP[3] = spd(rng, rng.uniform(1.0, 9.0, 8))
    members = [control.JointPD(robot, q0, K, 2.0, "constant") for K in KP]
    m = measurements(robot, q0, rng)
    u = ControllerBatch(members)(0.0, m)
    assert np.array_equal(u, np.array(member_rows(members, 0.0, m)))
    for i, law in enumerate(members):
        theta_tilde = m.theta[i] - law.compensation.bias
        expect = KP[i] @ (q0 - theta_tilde) - 2.0 * m.dtheta[i] + law.g_d
        assert np.allclose(u[i], expect, rtol=1e-12, atol=1e-12)


def test_gains_and_targets_are_fixed_at_construction(two_link_vsa) -> None:
    """A law's gains and targets cannot change after it is built: the law and the batches built
    from it (also the one a batched call keeps) precompute from them, so a change could reach
    one and not the other. The caller's arrays stay the caller's."""
    robot = elastic("two_link", False)
    q0 = np.asarray(ep.robot_spec("two_link").start_configuration)
    kp, q_d = np.array([[90.0, 5.0], [5.0, 60.0]]), q0 + 0.1
    x_d = robot.arm.tool_pose(q_d)[[0, 2]]
    laws = [
        control.JointPD(robot, q_d, kp, 2.0, "online"),
        control.CartesianCompliance(robot, x_d, [400.0, 300.0], 2.0, q_d=q_d),
    ]
    for law in laws:
        for name in ("K_P", "K_D", "q_d"):
            with pytest.raises(AttributeError):
                setattr(law, name, getattr(law, name) * 2.0)
            with pytest.raises(ValueError, match="read-only"):
                getattr(law, name)[0] = 1.0  # in place: the row of a matrix, an entry of q_d
        for name in ("g_d", "theta_d"):
            with pytest.raises(ValueError, match="read-only"):
                getattr(law, name)[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        laws[1].x_d[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        laws[1].target(0.0)[0] = 1.0
    m = ep.Measurement(theta=q_d + 0.01, dtheta=np.zeros(2))
    before = laws[0](0.0, m)
    kp[0, 0], q_d[0] = 1e4, 0.0  # the caller's arrays are copies the law does not see
    assert kp.flags.writeable and q_d.flags.writeable
    assert np.array_equal(laws[0](0.0, m), before)
    fl = vsa_members(two_link_vsa, np.random.default_rng(16))[0]
    for name in ("gains", "position_reference", "stiffness_reference"):
        with pytest.raises(AttributeError):
            setattr(fl, name, getattr(fl, name))
    for gains in (fl.gains.position, fl.gains.stiffness):
        with pytest.raises(ValueError, match="read-only"):
            gains[0, 0] = 1.0


class CountingPD(control.JointPD):
    """A JointPD that counts its calls and the rows of each (a user's subclass)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.rows: list[int] = []

    def __call__(self, t, m):
        self.rows.append(m.theta.shape[0] if m.theta.ndim == 2 else 0)
        return super().__call__(t, m)


def same_run(member: ep.SimulationResult, ref: ep.SimulationResult) -> bool:
    """A batch member equals its single run to the batch's tolerance (1e-12 of the largest
    value: the batch's stage products are stacked, tests/test_batch.py)."""
    return all(
        np.abs(a - b).max() <= REL * max(1.0, np.abs(b).max())
        for a, b in ((member.x, ref.x), (member.u, ref.u))
    )


def test_one_stateless_law_serves_the_whole_batch(two_link_robot) -> None:
    """One JointPD given as is to simulate_batch: called once per sample for all B members
    (not copied); the runs are those of one copy per member bit for bit (the law's batched
    rows are its single answers) and each member equals its single run."""
    two_link = two_link_robot
    size, t_final, dt = 4, 0.05, 1e-3
    law = CountingPD(two_link, [0.3, 0.4], [60.0, 60.0], [5.0, 5.0], "online")
    x0 = np.array([two_link.rest_state([0.1 * k, 0.2]) for k in range(size)])
    batch = ep.simulate_batch(two_link, law, x0, t_final, dt)
    samples = len(batch.time)
    assert law.rows == [size] * samples  # one batched call per sample, on this object
    copies = [control.JointPD(two_link, law.q_d, law.K_P, law.K_D, "online") for _ in x0]
    apart = ep.simulate_batch(two_link, copies, x0, t_final, dt)
    assert np.array_equal(batch.x, apart.x) and np.array_equal(batch.u, apart.u)
    for i in range(size):
        assert same_run(batch[i], ep.simulate(two_link, law, x0[i], t_final, dt))


def test_a_law_with_state_gets_a_copy_per_member(two_link_robot) -> None:
    """gravity='static' keeps a warm start per run: each member gets its own copy (the object
    given is never called), and each member equals its single run."""
    two_link = two_link_robot
    size = 3
    law = CountingPD(two_link, [0.3, 0.4], [60.0, 60.0], [5.0, 5.0], "static")
    assert not law.stateless and not ep.is_batched(law)
    x0 = np.array([two_link.rest_state([0.1 * k, 0.2]) for k in range(size)])
    batch = ep.simulate_batch(two_link, law, x0, 0.05)
    assert law.rows == []
    for i in range(size):
        assert same_run(batch[i], ep.simulate(two_link, law, x0[i], 0.05))
    assert set(law.rows) == {0}  # the single runs called it on single measurements


def test_the_other_laws_given_as_is_equal_their_single_runs(two_link_robot, two_link_vsa) -> None:
    """CartesianCompliance (a moving target) and FeedbackLinearization, one object each for
    the whole batch: the runs are those of one law per member, bit for bit, and each member
    equals its single run."""
    two_link = two_link_robot
    q_d = np.array([0.3, 0.5])
    x_d = two_link.arm.tool_pose(q_d)[[0, 2]]
    path = control.QuinticLine(x_d + 0.02, x_d, 0.05)
    cart = control.CartesianCompliance(two_link, path, [400.0, 300.0], 3.0, q_d=q_d, t_end=0.05)
    fl = control.FeedbackLinearization(two_link_vsa, position_reference(True), [20.0, 12.0])
    cases = [
        (two_link, cart, [two_link.rest_state([0.1 * k, 0.4]) for k in range(3)], {}),
        (
            two_link_vsa,
            fl,
            [fl.reference_state(0.0) + 0.01 * k for k in range(3)],
            {"sensors": ("theta", "dtheta", "q", "dq")},
        ),
    ]
    for robot, law, x0, kwargs in cases:
        assert ep.is_batched(law)
        batch = ep.simulate_batch(robot, law, np.array(x0), 0.05, **kwargs)
        apart = ep.simulate_batch(robot, [law] * len(x0), np.array(x0), 0.05, **kwargs)
        assert np.array_equal(batch.x, apart.x), type(law).__name__
        for i, x in enumerate(x0):
            assert same_run(batch[i], ep.simulate(robot, law, x, 0.05, **kwargs))


def test_the_protocols_former_name_warns() -> None:
    with pytest.warns(DeprecationWarning, match="renamed `BatchedLaw`"):
        assert ep.BatchController is ep.BatchedLaw
    with pytest.warns(DeprecationWarning, match="renamed `BatchedLaw`"):
        assert ep.simulation.BatchController is ep.BatchedLaw
    with pytest.raises(AttributeError, match="BatchControllers"):
        ep.simulation.BatchControllers  # noqa: B018


def test_members_of_a_batched_law() -> None:
    """What a simulator calls run by run when a batched call raises: a ControllerBatch's
    members, a stateless law for every run, nothing for a law that says nothing."""
    robot = elastic("two_link", False)
    law = control.JointPD(robot, [0.1, 0.2], 80.0, 2.0)
    other = control.JointPD(robot, [0.2, 0.2], 80.0, 2.0)
    assert ep.simulation.protocols.members_of(control.ControllerBatch([law, other]), 2) == [
        law,
        other,
    ]
    assert ep.simulation.protocols.members_of(control.ControllerBatch([law, other]), 3) is None
    assert ep.simulation.protocols.members_of(law, 3) == [law, law, law]

    def mine(t, m):
        return np.zeros_like(m.theta)

    mine.batched = True  # type: ignore[attr-defined]
    assert ep.simulation.protocols.members_of(mine, 2) is None


class Picky(control.JointPD):
    """A stateless law that refuses motor positions beyond 0.3 rad on joint 1."""

    def __call__(self, t, m):
        if (np.atleast_2d(m.theta)[:, 0] > 0.3).any():
            raise ep.InvalidArgument("joint 1 beyond 0.3 rad")
        return super().__call__(t, m)


def test_a_stateless_law_failing_on_one_row_stops_that_member_alone(two_link_robot) -> None:
    two_link = two_link_robot
    law = Picky(two_link, [0.2, 0.4], [60.0, 60.0], [5.0, 5.0])
    x0 = np.array([two_link.rest_state([q, 0.2]) for q in (0.0, 0.1, 0.4)])
    batch = ep.simulate_batch(two_link, law, x0, 0.05)
    assert batch.status.tolist() == ["ok", "ok", "error"], batch.message


def test_the_controllers_import_in_one_order() -> None:
    """The laws, their batched evaluation and ControllerBatch form no import cycle: every
    import of ``elastic_pin.control``'s modules is at module level (none inside a function to
    break a cycle), and the graph of their relative imports is acyclic."""
    import ast
    from pathlib import Path

    folder = Path(next(iter(control.__path__)))
    graph: dict[str, set[str]] = {}
    for path in folder.glob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                inner = [n for n in ast.walk(node) if isinstance(n, ast.Import | ast.ImportFrom)]
                assert not inner, f"{path.name}: an import inside {node.name}()"
        graph[path.stem] = {
            (node.module or "").split(".")[0]
            for node in tree.body
            if isinstance(node, ast.ImportFrom) and node.level == 1
        }
    done: set[str] = set()
    while len(done) < len(graph):  # peel off modules whose imports are all done
        ready = {m for m, deps in graph.items() if m not in done and deps - {""} <= done}
        assert ready, f"an import cycle among {sorted(set(graph) - done)}"
        done |= ready
