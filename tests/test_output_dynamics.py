"""Antagonistic output dynamics (:mod:`elastic_pin.models.output_dynamics`, Palli §III, V).

The Lie derivatives are checked against finite differences of the simulated flow on the two-link
VSA and an 8-joint antagonistic Dexter-like arm, the decoupling matrix against Palli's eqs. 45
and 52, its singularities against eqs. 45-46, and the inverse of the linearizing coordinates
against the state it came from.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_higher_order import FD8

import elastic_pin as ep
from elastic_pin.models.output_dynamics import (
    AntagonisticOutputDynamics,
    OutputEvaluation,
    lie_derivatives,
)


def dexter_vsa() -> ep.AntagonisticRobot:
    """Dexter's kinematics and inertias with the two_link_vsa actuator scaled up (the same
    constants as benchmarks/bench_antagonistic.py): k r_j = 160 N·m, b r_j = 0.4."""
    return ep.AntagonisticRobot(
        ep.load_arm("dexter"),
        spring=ep.ExponentialSpring(k=4000.0, b=10.0),
        motor_radius=0.02,
        joint_radius=0.04,
        motor_inertia=0.05,
        motor_damping=0.1,
        link_damping=0.05,
        name="dexter_vsa",
    )


def random_vsa_state(robot: ep.AntagonisticRobot, rng: np.random.Generator) -> np.ndarray:
    n = robot.n
    if robot.name == "two_link_vsa":
        q = rng.uniform(-1.0, 1.0, n)
        stiffness = rng.uniform(10.0, 40.0, n)
    else:
        q = ep.robot_spec("dexter").start_configuration + rng.uniform(-0.3, 0.3, n)
        stiffness = rng.uniform(20.0, 80.0, n)
    x = robot.rest_state(q, stiffness)
    x[n : 2 * n] = rng.uniform(-1.0, 1.0, n)
    x[2 * n : 3 * n] += rng.uniform(-0.03, 0.03, n)
    x[3 * n : 4 * n] = rng.uniform(-2.0, 2.0, n)
    x[4 * n : 5 * n] += rng.uniform(-0.03, 0.03, n)
    x[5 * n : 6 * n] = rng.uniform(-2.0, 2.0, n)
    return x


VSA = ("two_link_vsa", "dexter_vsa")


@pytest.fixture(scope="module", params=VSA)
def vsa(request: pytest.FixtureRequest) -> ep.AntagonisticRobot:
    if request.param == "dexter_vsa":
        return dexter_vsa()
    robot = ep.load_robot(request.param)
    assert isinstance(robot, ep.AntagonisticRobot)
    return robot


def test_lie_derivatives_match_finite_differences_of_simulated_flow(
    vsa: ep.AntagonisticRobot,
) -> None:
    """d/dt L_fᵏh(x(t)) = L_fᵏ⁺¹h + L_g L_fᵏh u along the flow of ẋ = f(x) + g(x)u, for every k.

    The flow is integrated by DOP853 (rtol 1e-13) to nine instants −4h … 4h, h = 0.05/ω_max
    (ω_max the stiffest mode at x₀), and differenced by the 8th-order central formula;
    q⁽⁴⁾ and S̈ compare with drift + Q u. Measured agreement: ≤ 1e-10 of each quantity's size.
    """
    rng = np.random.default_rng(8)
    od = AntagonisticOutputDynamics(vsa)
    n = vsa.n
    for _ in range(2):
        x0 = random_vsa_state(vsa, rng)
        u = vsa.motor_loads(x0)
        u = np.concatenate(u) + rng.uniform(-2.0, 2.0, 2 * n)
        lie = od.lie_derivatives(x0)
        h = 0.05 / vsa.highest_frequency(x0)

        def rhs(_t: float, y: np.ndarray, u: np.ndarray = u) -> np.ndarray:
            return vsa.dynamics(y, u)

        nodes = []
        for k in range(-4, 5):
            if k == 0:
                nodes.append(lie)
                continue
            sol = solve_ivp(rhs, (0.0, k * h), x0, method="DOP853", rtol=1e-13, atol=1e-13)
            nodes.append(od.lie_derivatives(sol.y[:, -1]))

        def rate(field: str, nodes: list = nodes, h: float = h) -> np.ndarray:
            return sum(w * getattr(m, field) for w, m in zip(FD8, nodes, strict=True)) / h

        with_input = lie.drift + lie.decoupling @ u
        pairs = {
            "q": lie.dq,
            "dq": lie.ddq,
            "ddq": lie.dddq,
            "dddq": with_input[:n],
            "stiffness": lie.stiffness_rate,
            "stiffness_rate": with_input[n:],
        }
        for field, want in pairs.items():
            got = rate(field)
            scale = np.abs(want).max()
            assert np.allclose(got, want, rtol=0, atol=1e-9 * scale), (field, got, want)
        assert np.allclose(lie.ddq, vsa.dynamics(x0)[n : 2 * n], rtol=1e-12, atol=1e-12)
        assert np.allclose(lie.stiffness, vsa.stiffness(x0), rtol=1e-14)


def test_relative_degrees_are_four_and_two(vsa: ep.AntagonisticRobot) -> None:
    """L_g L_fᵏh_q = 0 for k < 3 and L_g h_S = 0; L_g L_f³h_q, L_g L_f h_S are Q's nonzero blocks.

    g(x) only enters the motor accelerations, L_g L_fᵏh = ∂(L_fᵏh)/∂[α̇, β̇] · J_m⁻¹; the
    partial derivatives are central differences of the analytic Lie derivatives.
    """
    rng = np.random.default_rng(9)
    od = AntagonisticOutputDynamics(vsa)
    n = vsa.n
    x0 = random_vsa_state(vsa, rng)
    Q = od.decoupling_matrix(x0)
    motor_velocity = np.concatenate((np.arange(3 * n, 4 * n), np.arange(5 * n, 6 * n)))
    inv_jm = 1.0 / vsa.motor_inertia
    fields = ("q", "dq", "ddq", "dddq", "stiffness", "stiffness_rate")
    gains = {f: np.zeros((n, 2 * n)) for f in fields}
    h = 1e-5
    for col, idx in enumerate(motor_velocity):
        xp, xm = x0.copy(), x0.copy()
        xp[idx] += h
        xm[idx] -= h
        lp, lm = od.lie_derivatives(xp), od.lie_derivatives(xm)
        for f in fields:
            gains[f][:, col] = (getattr(lp, f) - getattr(lm, f)) / (2 * h) * inv_jm[col]
    for f in ("q", "dq", "ddq", "stiffness"):
        assert np.array_equal(gains[f], np.zeros((n, 2 * n))), f
    for f, block in (("dddq", Q[:n]), ("stiffness_rate", Q[n:])):
        assert np.allclose(gains[f], block, rtol=0, atol=1e-7 * np.abs(block).max()), f
    # Not zero at the relative degree: every motor reaches its joint's S̈, and the link rows
    # have full rank (M⁻¹ times a diagonal with nonzero entries).
    assert np.all(np.abs(np.diag(Q[n:, :n])) > 0) and np.all(np.abs(np.diag(Q[n:, n:])) > 0)
    assert np.linalg.matrix_rank(Q) == 2 * n


def test_exponential_decoupling_matrix_is_eq_52_and_never_singular() -> None:
    """Q = diag(−I, I)·k b r_j r_m B(θ)[[e^{bε_α}, −e^{bε_β}], [b r_j e^{bε_α}, b r_j e^{bε_β}]].

    The sign of the link rows follows from eq. 1 (+φ on the left), see the evaluator's docstring;
    det_i = −2 k² b³ r_j³ r_m² e^{b(ε_α + ε_β)}/J² < 0 for every state, eq. 52's claim.
    """
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    od = AntagonisticOutputDynamics(robot)
    spring = robot.spring
    assert isinstance(spring, ep.ExponentialSpring)
    k, b = float(spring.k.flat[0]), float(spring.b.flat[0])
    rj, rm, J = robot.joint_radius, robot.motor_radius, robot.motor_inertia[:2]
    rng = np.random.default_rng(10)
    for trial in range(20):
        x = random_vsa_state(robot, rng)
        if trial >= 10:  # far into the slack-free range, where e^{bε} is tiny
            x[4:6] -= rng.uniform(0.0, 20.0, 2)
            x[8:10] -= rng.uniform(0.0, 20.0, 2)
        eps = robot.deflections(x)
        ea, eb = np.exp(b * eps.alpha), np.exp(b * eps.beta)
        Minv = np.linalg.inv(robot.arm.mass_matrix(x[:2]))
        B = np.zeros((4, 4))
        B[:2, :2] = Minv / J[:, None]
        B[2:, 2:] = np.diag(1.0 / J)
        R = np.block([[np.diag(ea), -np.diag(eb)], [np.diag(b * rj * ea), np.diag(b * rj * eb)]])
        paper = np.diag([-1.0, -1.0, 1.0, 1.0]) @ (k * b * rj[0] * rm[0] * B @ R)
        Q = od.decoupling_matrix(x)
        assert np.allclose(Q, paper, rtol=1e-12, atol=1e-14 * np.abs(paper).max())
        dets = od.check_decoupling(x)  # does not raise
        closed = -2.0 * k**2 * b**3 * rj**3 * rm**2 * ea * eb / J**2
        assert np.allclose(dets.det, closed, rtol=1e-12) and np.all(dets.det < 0)
        assert np.isclose(np.linalg.det(Q), np.prod(dets.det) * np.linalg.det(Minv), rtol=1e-9)


def quadratic_robot(k2: float, k1: float, working_range=None) -> ep.AntagonisticRobot:
    spring = ep.QuadraticSpring(k2=k2, k1=k1, k0=0.0, working_range=working_range)
    return ep.AntagonisticRobot(
        ep.load_arm("two_link"), spring, motor_radius=0.02, joint_radius=0.04, motor_inertia=0.03
    )


def test_quadratic_stiffness_is_eq_44_and_q_is_eq_45() -> None:
    """S = 2 r_j²[k₂ r_m(α + β) + k₁] independent of q (eq. 44); Q follows eq. 45 (link rows
    with the sign of eq. 1)."""
    k2, k1 = 1.0e5, 2.0e4
    robot = quadratic_robot(k2, k1)
    od = AntagonisticOutputDynamics(robot)
    rng = np.random.default_rng(12)
    rj, rm, J = 0.04, 0.02, 0.03
    for _ in range(5):
        q = rng.uniform(-1, 1, 2)
        x = robot.state(q, rng.uniform(-1, 1, 2), stiffness=rng.uniform(25.0, 40.0, 2))
        al, be = x[4:6], x[8:10]
        lie = od.lie_derivatives(x)
        assert np.allclose(lie.stiffness, 2 * rj**2 * (k2 * rm * (al + be) + k1), rtol=1e-12)
        eps = robot.deflections(x)
        Minv = np.linalg.inv(robot.arm.mass_matrix(q))
        B = np.block([[Minv / J, np.zeros((2, 2))], [np.zeros((2, 2)), np.eye(2) / J]])
        R = np.block(
            [
                [np.diag(2 * k2 * eps.alpha + k1), -np.diag(2 * k2 * eps.beta + k1)],
                [np.diag([2 * k2 * rj] * 2), np.diag([2 * k2 * rj] * 2)],
            ]
        )
        paper = np.diag([-1.0, -1.0, 1.0, 1.0]) @ (rj * rm * B @ R)
        assert np.allclose(lie.decoupling, paper, rtol=1e-12, atol=1e-12 * np.abs(paper).max())


def eq_46_state() -> tuple[AntagonisticOutputDynamics, np.ndarray]:
    """The quadratic two-link VSA with joint 0 at α + β = −k₁/(k₂ r_m) (eq. 46): S_0 = 0."""
    k2, k1, rm = 1.0e5, 2.0e4, 0.02
    robot = quadratic_robot(k2, k1)
    od = AntagonisticOutputDynamics(robot)
    x = robot.state([0.3, -0.2], [0.1, 0.4], stiffness=[30.0, 35.0])
    x[8] = -k1 / (k2 * rm) - x[4]  # joint 0: α + β at eq. 46
    return od, x


def test_quadratic_singularity_at_zero_stiffness_eq_46() -> None:
    """α_i + β_i = −k₁/(k₂ r_m) gives S_i = 0 and a singular Q (eq. 46), with a clear error."""
    od, x = eq_46_state()
    lie = od.lie_derivatives(x)
    assert abs(lie.stiffness[0]) < 1e-12 and lie.stiffness[1] > 1.0
    dets = od.determinants(x)
    assert list(dets.singular) == [True, False]
    with pytest.raises(ep.SingularDecoupling, match=r"joint 'joint1' \(index 0\).*eq\. 46"):
        od.check_decoupling(x)
    with pytest.raises(ep.SingularDecoupling, match=r"x = \["):
        od.lie_derivatives(x, check=True)
    x[8] += 1e-3  # off the singular set: regular again
    od.check_decoupling(x)


def test_linear_element_k2_zero_is_always_singular() -> None:
    """k₂ = 0 (a linear element, or a user law with F'' ≡ 0): S cannot be changed (eq. 45)."""
    linear = ep.AntagonisticRobot(
        ep.load_arm("two_link"), ep.LinearSpring(k=5.0e3), 0.02, 0.04, motor_inertia=0.03
    )
    flat = ep.CustomSpring(
        force=lambda e: 3.0e3 * e + 10.0,
        d1=lambda e: np.full_like(e, 3.0e3),
        d2=lambda e: np.zeros_like(e),
        d3=lambda e: np.zeros_like(e),
        name="quadratic with k2 = 0",
    )
    custom = ep.AntagonisticRobot(ep.load_arm("two_link"), flat, 0.02, 0.04, motor_inertia=0.03)
    rng = np.random.default_rng(13)
    for robot in (linear, custom):
        od = AntagonisticOutputDynamics(robot)
        for _ in range(3):
            x = rng.uniform(-1.0, 1.0, 12) * 0.1
            assert np.all(od.determinants(x).singular)
            with pytest.raises(ep.SingularDecoupling, match="k2 = 0"):
                od.check_decoupling(x)


def test_quadratic_with_k1_zero_is_singular_only_at_zero_deflection_of_both_elements() -> None:
    """k₁ = 0: zero deflection of both elements of a joint gives S = 0 and a singular Q.

    Palli §V.A also lists ε_α = 0 *or* ε_β = 0 with k₁ = 0; re-deriving det_i ∝ F'(ε_α)F''(ε_β)
    + F'(ε_β)F''(ε_α) = 2k₂(F'(ε_α) + F'(ε_β)) shows that one element at zero deflection only
    removes that motor's torque entry: Q stays regular unless the other one is at zero too.
    """
    robot = quadratic_robot(-2.0e5, 0.0, working_range=(-0.1, 0.1))
    od = AntagonisticOutputDynamics(robot)
    rj, rm = 0.04, 0.02
    q = np.array([0.2, -0.4])

    def at(eps_alpha: np.ndarray, eps_beta: np.ndarray) -> np.ndarray:
        return robot.state(
            q, [0.3, 0.1], (eps_alpha - rj * q) / rm, None, (eps_beta + rj * q) / rm
        )

    both = at(np.array([0.0, -0.01]), np.array([0.0, -0.02]))
    assert list(od.determinants(both).singular) == [True, False]
    with pytest.raises(ep.SingularDecoupling, match=r"joint 'joint1'.*S = 0 N·m/rad"):
        od.check_decoupling(both)
    one = at(np.array([0.0, -0.01]), np.array([-0.02, -0.02]))
    assert not np.any(od.determinants(one).singular)


def test_module_functions_and_argument_errors() -> None:
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    x = robot.rest_state([0.3, 0.5], [20.0, 10.0])
    lie = lie_derivatives(robot, x)
    assert lie.z.shape == (12,) and lie.drift.shape == (4,)
    assert np.allclose(lie.z[:2], [0.3, 0.5]) and np.allclose(lie.z[2:4], 0.0)
    # At rest under the holding torques the outputs do not move.
    out = AntagonisticOutputDynamics(robot).output_derivatives(
        x, robot.rest_torque([0.3, 0.5], [20.0, 10.0])
    )
    assert np.allclose(out.snap, 0.0, atol=1e-9) and np.allclose(
        out.stiffness_acceleration, 0.0, atol=1e-9
    )
    with pytest.raises(ep.InvalidArgument, match="`robot`"):
        AntagonisticOutputDynamics(ep.load_robot("two_link"))  # type: ignore[arg-type]
    with pytest.raises(ep.InvalidArgument, match="`singularity_tol`"):
        AntagonisticOutputDynamics(robot, singularity_tol=-1.0)
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        lie_derivatives(robot, np.zeros(5))


def test_state_from_outputs_inverts_the_linearizing_coordinates(vsa: ep.AntagonisticRobot) -> None:
    """Φ⁻¹ of eq. 14: the state with given [q, q̇, q̈, q⁽³⁾, S, Ṡ], and Φ(Φ⁻¹(z)) = z."""
    rng = np.random.default_rng(14)
    od = AntagonisticOutputDynamics(vsa)
    for _ in range(3):
        x = random_vsa_state(vsa, rng)
        lie = od.lie_derivatives(x)
        back = od.state_from_outputs(
            lie.q, lie.dq, lie.ddq, lie.dddq, lie.stiffness, lie.stiffness_rate
        )
        assert np.allclose(back, x, rtol=0, atol=1e-9 * np.abs(x).max())
    with pytest.raises(ep.WorkingRangeError, match="no deflections"):
        od.state_from_outputs(*([np.zeros(vsa.n)] * 4), np.full(vsa.n, 1e6), np.zeros(vsa.n))


# -- the public evaluation a controller calls ------------------------------------------------
def evaluator_at_random_state(
    vsa: ep.AntagonisticRobot, seed: int
) -> tuple[AntagonisticOutputDynamics, np.ndarray]:
    return AntagonisticOutputDynamics(vsa), random_vsa_state(vsa, np.random.default_rng(seed))


def test_evaluate_is_what_lie_derivatives_and_q_present(vsa: ep.AntagonisticRobot) -> None:
    od, x = evaluator_at_random_state(vsa, 16)
    n = vsa.n
    ev = od.evaluate(x)
    assert isinstance(ev, OutputEvaluation) and ev.x is x  # a valid state is used as is
    lie = od.lie_derivatives(x)
    for field in ("ddq", "dddq", "stiffness", "stiffness_rate", "stiffness_acceleration"):
        assert np.array_equal(getattr(ev, field), getattr(lie, field)), field
    assert np.allclose(ev.M @ lie.snap, ev.ddtau_drift_minus_c4, rtol=1e-12, atol=1e-9)
    Q = od.decoupling_matrix(x)
    Minv = np.linalg.inv(ev.M)
    assert np.allclose(Q[:n, :n], -Minv * ev.a_alpha, rtol=1e-13, atol=0.0)
    assert np.allclose(Q[n:, n:], np.diag(ev.b_beta), rtol=1e-13, atol=0.0)
    eps = vsa.deflections(x)
    assert np.array_equal(ev.eps, np.array([eps.alpha, eps.beta]))
    dets = od.raise_if_singular(ev)  # regular: returns the determinants
    assert np.array_equal(dets.det, od.determinants(x).det)
    unchecked = od.evaluate(x, check=False)  # for a caller that has just checked x itself
    assert all(np.array_equal(a, b) for a, b in zip(unchecked, ev, strict=True))
    # Anything but a finite float (6n,) array is checked (and copied) first.
    assert np.array_equal(od.evaluate(list(x)).stiffness, ev.stiffness)
    bad = x.copy()
    bad[0] = np.nan
    with pytest.raises(ep.InvalidArgument, match="`x` must be finite"):
        od.evaluate(bad)
    with pytest.raises(ep.InvalidArgument, match=rf"`x` must have shape \({6 * n},\)"):
        od.evaluate(x[:-1])


def test_raise_if_singular_names_the_joint_and_the_private_names_still_work() -> None:
    od, x = eq_46_state()
    ev = od.evaluate(x)
    with pytest.raises(ep.SingularDecoupling, match=r"joint 'joint1' \(index 0\).*eq\. 46"):
        od.raise_if_singular(ev)
    # Kept for one release: the former private names give the same results.
    assert np.array_equal(od._evaluate(x).stiffness, ev.stiffness)
    with pytest.raises(ep.SingularDecoupling, match=r"x = \["):
        od._raise_if_singular(x, ev)


def test_deflection_map_is_the_robots_own(vsa: ep.AntagonisticRobot) -> None:
    """ε and ε̇ the output dynamics use are the model's deflections (eqs. 37-38) and their rate."""
    od, x = evaluator_at_random_state(vsa, 17)
    n = vsa.n
    eps = vsa.deflections(x)
    ev = od.evaluate(x)
    assert np.allclose(ev.eps[0], eps.alpha, rtol=1e-15, atol=0.0)
    assert np.allclose(ev.eps[1], eps.beta, rtol=1e-15, atol=0.0)
    # ε̇ along the flow: d/dt of the model's deflections, by central differences of x + ẋ t.
    dx = vsa.dynamics(x)
    h = 1e-6
    plus, minus = vsa.deflections(x + h * dx), vsa.deflections(x - h * dx)
    rate = (np.array(plus) - np.array(minus)) / (2 * h)
    rj, rm = vsa.joint_radius, vsa.motor_radius
    q, dq, al, dal, be, dbe = (x[i * n : (i + 1) * n] for i in range(6))
    closed = np.array([rm * dal + rj * dq, rm * dbe - rj * dq])
    assert np.allclose(rate, closed, rtol=1e-8, atol=1e-12)
    # S = r_j²(F'(ε_α) + F'(ε_β)) from those deflections is the model's stiffness.
    assert np.allclose(ev.stiffness, vsa.stiffness(x), rtol=1e-14, atol=0.0)
    closed_eps = np.array([rm * al + rj * q, rm * be - rj * q])  # eqs. 37-38
    assert np.allclose(ev.eps, closed_eps, rtol=1e-15, atol=1e-17)


def test_a_subclass_of_a_builtin_law_keeps_its_own_derivatives() -> None:
    """The output dynamics call ``spring.derivatives``: a law's fast path is its own override,
    so a subclass that overrides the evaluation is used (no type test picks the base law)."""

    class Stiffer(ep.ExponentialSpring):
        def _compute_derivatives(self, eps, upto):  # twice the exponential law
            return 2.0 * super()._compute_derivatives(eps, upto)

    arm = ep.load_arm("two_link")
    base = ep.AntagonisticRobot(arm, ep.ExponentialSpring(2000.0, 10.0), 0.02, 0.04, 0.03)
    twice = ep.AntagonisticRobot(arm, Stiffer(2000.0, 10.0), 0.02, 0.04, 0.03)
    x = base.state([0.2, -0.1], [0.3, 0.1], stiffness=[20.0, 15.0])
    lie_base = AntagonisticOutputDynamics(base).lie_derivatives(x)
    lie_twice = AntagonisticOutputDynamics(twice).lie_derivatives(x)
    assert np.allclose(lie_twice.stiffness, 2.0 * lie_base.stiffness, rtol=1e-14)
