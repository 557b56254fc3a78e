"""A model kind defined outside the package runs everywhere through the model contract.

:class:`CubicSpringRobot` is an elastic joint whose spring stiffens with its deflection,
τ_s = k δ + c δ³ with δ = q − θ (one motor per joint, Spong's reduced model otherwise). It is
written here with public names only: the contract of ``ep.ActuatedRobot`` and what its kind
declares (``elastic_pin.models.ModelKind``): a record name and its constructor's arguments, the
constants a parameter study may vary, its motor-to-joint map, and a batched right-hand side that
leaves the link accelerations to the batch (``BatchDerivative(..., link_torques=True)``: the
batch then evaluates every member's spring in one call per stage and their accelerations in one
parallel ABA call). Its single-run ``state_derivative`` is the same vectorized function on one
row, so the batch's members are their single runs bit for bit (1e-12 is what is asserted, the
bound of tests/test_batch.py). The batch's use of the fast form is observed through the
contract: the batched function sees all members of a robot at once and ``state_derivative`` is
not called. Its cost against the bundled kinds is a line of benchmarks/bench_batch.py.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.models import BatchDerivative, Linearization

TOL = 1e-12


class CubicSpringRobot(ep.ActuatedRobot):
    """An arm with one motor per joint behind a cubic spring τ_s = k δ + c δ³, δ = q − θ.

    Args:
        arm: The rigid arm.
        stiffness: Linear stiffness k [N·m/rad], scalar or ``(n,)``.
        cubic_stiffness: Cubic coefficient c [N·m/rad³], scalar or ``(n,)``.
        motor_inertia: Rotor inertia B [kg·m²], scalar or ``(n,)``.
        name: Label of the robot.
        joint_friction: Dry friction of the joints, or ``None``.
        motor_friction: Dry friction of the motors, or ``None``.
    """

    record_kind = "tests.CubicSpringRobot"
    variant_parameters = ("stiffness", "cubic_stiffness", "motor_inertia")
    variable_stiffness = True

    def __init__(
        self,
        arm: ep.Arm,
        stiffness: Any,
        cubic_stiffness: Any,
        motor_inertia: Any,
        *,
        name: str | None = None,
        joint_friction: ep.Friction | None = None,
        motor_friction: ep.Friction | None = None,
    ) -> None:
        self.attach(arm, name, ("q", "dq", "theta", "dtheta"), ("theta",))
        self.attach_friction(joint_friction, motor_friction)
        n = arm.nv
        self.k = np.broadcast_to(np.asarray(stiffness, dtype=float), (n,)).copy()
        self.c = np.broadcast_to(np.asarray(cubic_stiffness, dtype=float), (n,)).copy()
        self.motor_inertia = np.broadcast_to(np.asarray(motor_inertia, dtype=float), (n,)).copy()
        if not (np.all(self.k > 0) and np.all(self.c >= 0) and np.all(self.motor_inertia > 0)):
            raise ep.InvalidArgument("`stiffness` and `motor_inertia` must be positive")
        self.state_derivative_calls = 0
        self.batch_rows: list[int] = []

    # -- what the kind declares --------------------------------------------------------------
    def model_parameters(self) -> dict[str, Any]:
        return {
            "stiffness": self.k,
            "cubic_stiffness": self.c,
            "motor_inertia": self.motor_inertia,
        }

    @property
    def motor_to_joint_matrix(self) -> np.ndarray:
        return np.eye(self.n)

    def batch_derivative(self) -> BatchDerivative:
        def evaluate(xs: np.ndarray, ws: np.ndarray, out: np.ndarray) -> None:
            self.batch_rows.append(xs.shape[0])
            self._before_aba(xs, ws, out)

        return BatchDerivative(evaluate, link_torques=True)

    # -- the dynamics ---------------------------------------------------------------------------
    def _before_aba(self, xs: np.ndarray, ws: np.ndarray, out: np.ndarray) -> None:
        """ẋ of states ``xs`` (B, 4n) with the link rows holding the joint torque −τ_s + w."""
        n = self.n
        d = xs[:, :n] - xs[:, 2 * n : 3 * n]
        spring = (self.k + self.c * d * d) * d
        out[:, :n] = xs[:, n : 2 * n]
        out[:, n : 2 * n] = -spring
        out[:, 2 * n : 3 * n] = xs[:, 3 * n :]
        out[:, 3 * n :] = spring / self.motor_inertia
        out += ws

    def state_derivative(
        self, x: np.ndarray, w: np.ndarray, tau_ext: np.ndarray | None = None
    ) -> np.ndarray:
        self.state_derivative_calls += 1
        n = self.n
        dx = np.empty((1, self.nx))
        self._before_aba(x[None], w[None], dx)
        dx = dx[0]
        tau = dx[n : 2 * n] if tau_ext is None else dx[n : 2 * n] + tau_ext
        dx[n : 2 * n] = self.arm.forward_dynamics(x[:n], x[n : 2 * n], tau)
        return dx

    def _deflection(self, x: Any) -> np.ndarray:
        xv = self.check_state(x)
        return xv[: self.n] - xv[2 * self.n : 3 * self.n]

    def joint_torque(self, x: Any) -> np.ndarray:
        d = self._deflection(x)
        return (self.k + self.c * d * d) * d

    def stiffness(self, x: Any) -> np.ndarray:
        d = self._deflection(x)
        return self.k + 3.0 * self.c * d * d

    def commanded_link_position(self, x: Any) -> np.ndarray:
        return np.array(self.check_state(x)[2 * self.n : 3 * self.n])

    def elastic_potential(self, x: Any) -> float:
        d = self._deflection(x)
        return float(np.sum(0.5 * self.k * d**2 + 0.25 * self.c * d**4))

    def linearize(self, x: Any, u: Any = None) -> Linearization:
        xv, n = self.check_state(x), self.n
        self.check_input(u)
        S = self.stiffness(xv)
        tau = -self.joint_torque(xv)
        aba = self.aba_derivatives(xv[:n], xv[n : 2 * n], tau)
        A = np.zeros((self.nx, self.nx))
        A[:n, n : 2 * n] = np.eye(n)
        A[n : 2 * n, :n] = aba.ddq_dq - aba.Minv * S
        A[n : 2 * n, n : 2 * n] = aba.ddq_dv
        A[n : 2 * n, 2 * n : 3 * n] = aba.Minv * S
        A[2 * n : 3 * n, 3 * n :] = np.eye(n)
        A[3 * n :, :n] = np.diag(S / self.motor_inertia)
        A[3 * n :, 2 * n : 3 * n] = -np.diag(S / self.motor_inertia)
        B = np.zeros((self.nx, self.nu))
        B[3 * n :] = np.diag(1.0 / self.motor_inertia)
        return Linearization(A=A, B=B)


class MotorPD:
    """A motor-side PD law toward a motor target (a plain callable law)."""

    def __init__(self, target: np.ndarray, kp: float = 30.0, kd: float = 2.0) -> None:
        self.target, self.kp, self.kd = np.asarray(target, dtype=float), kp, kd

    def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
        assert m.dtheta is not None
        return self.kp * (self.target - m.theta) - self.kd * m.dtheta

    def reset(self) -> None:
        pass


def _robot() -> CubicSpringRobot:
    return CubicSpringRobot(ep.load_arm("two_link"), [400.0, 250.0], 3000.0, 0.05)


def _starts(robot: ep.ActuatedRobot, poses: list[list[float]]) -> np.ndarray:
    """States at rest-free poses: links at q, motors 0.02 rad ahead, velocities zero."""
    n = robot.n
    x0 = np.zeros((len(poses), robot.nx))
    for i, q in enumerate(poses):
        x0[i, :n] = q
        x0[i, 2 * n : 3 * n] = np.asarray(q) + 0.02
    return x0


def _same(batch: ep.BatchResult, refs: list[ep.SimulationResult]) -> None:
    for i, ref in enumerate(refs):
        m = batch[i]
        assert m.success and ref.success, (i, m.message)
        assert m.x.shape == ref.x.shape
        assert np.abs(m.x - ref.x).max() <= TOL * max(1.0, np.abs(ref.x).max()), i
        assert np.abs(m.u - ref.u).max() <= TOL * max(1.0, np.abs(ref.u).max()), i
        assert m.step == ref.step


POSES = [[0.3, 0.5], [0.1, 0.2], [-0.2, 0.4], [0.25, -0.3]]


def test_the_kind_follows_the_contract() -> None:
    """Its linearization is the derivative of its dynamics, its batched form its single one."""
    robot = _robot()
    rng = np.random.default_rng(5)
    x = _starts(robot, [POSES[0]])[0] + rng.uniform(-0.05, 0.05, robot.nx)
    u = rng.normal(size=robot.nu)
    lin = robot.linearize(x, u)
    h = 1e-6
    A = np.column_stack(
        [
            (robot.dynamics(x + h * e, u) - robot.dynamics(x - h * e, u)) / (2 * h)
            for e in np.eye(robot.nx)
        ]
    )
    np.testing.assert_allclose(lin.A, A, rtol=1e-5, atol=1e-5)
    out = np.empty((1, robot.nx))
    form = robot.batch_derivative()
    form.evaluate(x[None], robot.input_term(u)[None], out)
    assert form.link_torques and np.array_equal(out[0, :2], robot.dynamics(x, u)[:2])


def test_the_batch_runs_a_new_kind_on_its_fast_form_as_simulate_does() -> None:
    """Four members on one robot under their own motor PD laws: each is its single run, the
    batch evaluated the spring of all four at once (never member by member)."""
    robot = _robot()
    x0 = _starts(robot, POSES)
    laws = [MotorPD(x[2 * robot.n : 3 * robot.n] + 0.1) for x in x0]
    refs = [ep.simulate(robot, law, x, 0.2) for law, x in zip(laws, x0, strict=True)]
    robot.state_derivative_calls, robot.batch_rows = 0, []
    batch = ep.simulate_batch(robot, laws, x0, 0.2)
    _same(batch, refs)
    assert not batch.at_joint_limit.any()  # free motion: the batch's own passes throughout
    assert robot.state_derivative_calls == 0
    assert robot.batch_rows and set(robot.batch_rows) == {len(x0)}


def test_parameter_studies_vary_what_the_kind_declares() -> None:
    robot = _robot()
    members = ep.robot_variants(robot, cubic_stiffness=[0.0, 3000.0, 9000.0])
    assert [type(m) for m in members] == [CubicSpringRobot] * 3
    assert members[2].c.tolist() == [9000.0, 9000.0] and members[2].k.tolist() == [400.0, 250.0]
    x0 = _starts(robot, POSES[:3])
    law = MotorPD(np.array([0.4, 0.6]))
    batch = ep.simulate_batch(members, law, x0, 0.2)
    _same(batch, [ep.simulate(m, law, x, 0.2) for m, x in zip(members, x0, strict=True)])
    assert not np.array_equal(batch.x[0, -1], batch.x[2, -1])
    with pytest.raises(ep.InvalidArgument, match="not drive constants of a CubicSpringRobot"):
        ep.robot_variants(robot, coupling=[np.eye(2)])


def test_a_new_kind_is_saved_and_loaded(tmp_path: Path) -> None:
    robot = _robot()
    x0 = _starts(robot, POSES[:2])
    law = MotorPD(np.array([0.4, 0.6]))
    res = ep.simulate(robot, law, x0[0], 0.05, torque_limit="urdf")
    back = ep.load_result(res.save(tmp_path / "cubic.npz"))
    assert type(back.robot) is CubicSpringRobot and back.robot is not robot
    assert back.robot.c.tolist() == robot.c.tolist() and back.robot.name == robot.name
    for name in ("time", "x", "u"):
        assert np.array_equal(getattr(back, name), getattr(res, name)), name
    x, u = res.x[-1], res.u[-1]
    assert np.array_equal(back.robot.dynamics(x, u), robot.dynamics(x, u))
    member = ep.simulate_batch(robot, law, x0, 0.05)[1]
    again = ep.load_result(member.save(tmp_path / "member.npz"))
    assert np.array_equal(again.x, member.x) and type(again.robot) is CubicSpringRobot
    other = CubicSpringRobot(robot.arm, [400.0, 250.0], 3001.0, 0.05)
    with pytest.raises(ep.InvalidArgument, match=r"`cubic_stiffness` is \[3001.0, 3001.0\]"):
        ep.load_result(tmp_path / "cubic.npz", robot=other)


def test_a_kind_that_declares_no_record_is_refused_on_save(tmp_path: Path) -> None:
    """A subclass does not inherit its parent's record (its dynamics may differ): saving says
    what to declare, instead of writing a file that no load could read."""

    class Unrecorded(CubicSpringRobot):
        pass

    robot = Unrecorded(ep.load_arm("two_link"), 400.0, 3000.0, 0.05)
    res = ep.simulate(robot, None, _starts(robot, POSES[:1])[0], 0.01)
    with pytest.raises(ep.InvalidArgument, match=r"cannot be saved.*declares no `record_kind`"):
        res.save(tmp_path / "unrecorded.npz")
    assert not (tmp_path / "unrecorded.npz").exists()


def test_a_subclass_that_changes_the_dynamics_gets_the_general_batch_form() -> None:
    """A subclass redefining ``state_derivative`` does not inherit its parent's batched form:
    the batch falls back to member-by-member calls, slower but its single runs still."""

    class Softer(CubicSpringRobot):
        def state_derivative(
            self, x: np.ndarray, w: np.ndarray, tau_ext: np.ndarray | None = None
        ) -> np.ndarray:
            dx = super().state_derivative(x, w, tau_ext)
            dx[3 * self.n :] *= 0.5  # (not a physical model: a different one)
            return dx

    robot = Softer(ep.load_arm("two_link"), 400.0, 3000.0, 0.05)
    assert robot.batch_derivative().link_torques is False
    x0 = _starts(robot, POSES[:2])
    batch = ep.simulate_batch(robot, None, x0, 0.1)
    _same(batch, [ep.simulate(robot, None, x, 0.1) for x in x0])


def test_what_a_kind_may_declare_is_checked_when_it_is_defined() -> None:
    with pytest.raises(ep.ElasticPinError, match="already the kind of"):

        class Impostor(CubicSpringRobot):
            record_kind = "ElasticJointRobot"

    with pytest.raises(ep.ElasticPinError, match=r"not model_parameters\(\)"):

        class Unrebuildable(ep.ActuatedRobot):
            record_kind = "tests.Unrebuildable"

    assert "tests.Unrebuildable" not in ep.models.robot_kinds()
    assert ep.models.robot_kinds()["tests.CubicSpringRobot"] is CubicSpringRobot


def test_the_exponential_method_still_needs_a_linear_part() -> None:
    robot = _robot()
    x0 = _starts(robot, POSES[:2])
    for run in (
        lambda: ep.simulate(robot, None, x0[0], 0.01, method="exponential"),
        lambda: ep.simulate_batch(robot, None, x0, 0.01, method="exponential"),
    ):
        with pytest.raises(ep.InvalidArgument, match="linear"):
            run()
