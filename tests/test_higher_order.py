"""Exact higher-order dynamics: τ, τ̇, τ̈ of the rigid arm, Lie derivatives and Q(x) (Palli §III, V).

The world-frame jerk/snap recursion of :mod:`elastic_pin.higher_order` is checked against
Pinocchio (τ and c₃), against an independent body-frame Newton-Euler pass written here with
Pinocchio's ``Motion``/``Force`` objects, against finite differences of trajectories, and the
Lie derivatives against finite differences of the simulated flow on the two-link VSA and an
8-joint antagonistic Dexter-like arm.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import elastic_pin as ep
from elastic_pin.higher_order import (
    AntagonisticOutputDynamics,
    HigherOrderDynamics,
    lie_derivatives,
)

# 8th-order central difference of a first derivative on the nodes −4h … 4h.
FD8 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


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


def mixed_tree_arm() -> ep.Arm:
    """A branching arm with every supported joint kind and a tilted gravity."""
    rng = np.random.default_rng(11)
    model = pin.Model()
    model.gravity = pin.Motion(np.array([1.0, -2.0, -9.81, 0.0, 0.0, 0.0]))

    def placement() -> pin.SE3:
        R = pin.exp3(rng.uniform(-1.0, 1.0, 3))
        return pin.SE3(R, rng.uniform(-0.3, 0.3, 3))

    def inertia() -> pin.Inertia:
        A = rng.uniform(-1.0, 1.0, (3, 3))
        return pin.Inertia(rng.uniform(0.5, 2.0), rng.uniform(-0.2, 0.2, 3), A @ A.T + np.eye(3))

    def axis() -> np.ndarray:
        a = rng.standard_normal(3)
        return a / np.linalg.norm(a)

    joints = [
        (0, pin.JointModelRX()),
        (1, pin.JointModelPY()),
        (2, pin.JointModelRevoluteUnaligned(axis())),
        (1, pin.JointModelPrismaticUnaligned(axis())),  # second branch from joint 1
        (4, pin.JointModelHelicalUnaligned(axis(), 0.05)),
        (4, pin.JointModelRZ()),  # third branch
        (6, pin.JointModelHX(0.02)),
    ]
    for k, (parent, joint) in enumerate(joints, start=1):
        jid = model.addJoint(parent, joint, placement(), f"j{k}")
        model.appendBodyToJoint(jid, inertia(), pin.SE3.Identity())
    return ep.Arm(model, name="mixed_tree")


ARMS = ("two_link", "dexter", "panda", "mixed_tree")


@pytest.fixture(scope="module", params=ARMS)
def arm(request: pytest.FixtureRequest) -> ep.Arm:
    if request.param == "mixed_tree":
        return mixed_tree_arm()
    return ep.load_arm(request.param)


def body_frame_reference(
    model: pin.Model, q: np.ndarray, v: np.ndarray, a: np.ndarray, j: np.ndarray, sn: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """τ, τ̇, τ̈ by a body-by-body Newton-Euler pass in body coordinates (Buondonno & De Luca).

    a_i = ᶦX_p a_p + S q̈ + v_i × S q̇ and its derivatives (d/dt ᶦX_p m = ᶦX_p ṁ − S q̇ × ᶦX_p m);
    forces f = I(a − g_i) + v ×* I v with g_i = ᶦX_0 a_g, ġ_i = −v_i × g_i; the parent gets
    ᵖX_i*(F), ᵖX_i*(Ḟ + w ×* F), ᵖX_i*(F̈ + 2w ×* Ḟ + ẇ ×* F + w ×* (w ×* F)), w = S q̇.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    nj = model.njoints
    X = [pin.SE3(data.liMi[i]) for i in range(nj)]
    S = [pin.Motion.Zero() for _ in range(nj)]
    for i in range(1, nj):
        jdata = model.joints[i].createData()
        model.joints[i].calc(jdata, q)
        S[i] = pin.Motion(np.array(jdata.S).reshape(6))
    zero = pin.Motion.Zero()
    vs, acs, js, sns, gs = ([zero] * nj for _ in range(5))
    for i in range(1, nj):
        p, k = model.parents[i], model.joints[i].idx_v
        w, dw, ddw, dddw = S[i] * v[k], S[i] * a[k], S[i] * j[k], S[i] * sn[k]
        vi = X[i].actInv(vs[p]) + w
        ai = X[i].actInv(acs[p]) + dw + vi.cross(w)
        vxw = vi.cross(w)
        ji = X[i].actInv(js[p]) + ddw + ai.cross(w) * 2.0 + vi.cross(dw) + w.cross(vxw)
        sni = (
            X[i].actInv(sns[p])
            + dddw
            + ji.cross(w) * 3.0
            + ai.cross(dw) * 3.0
            + vi.cross(ddw)
            + dw.cross(vxw)
            + w.cross(ai.cross(w)) * 3.0
            + w.cross(vi.cross(dw)) * 2.0
            + w.cross(w.cross(vxw))
        )
        vs[i], acs[i], js[i], sns[i] = vi, ai, ji, sni
        gs[i] = data.oMi[i].actInv(model.gravity)
    F = [pin.Force.Zero() for _ in range(nj)]
    dF = [pin.Force.Zero() for _ in range(nj)]
    ddF = [pin.Force.Zero() for _ in range(nj)]
    n = model.nv
    out = np.zeros((3, n))
    for i in range(nj - 1, 0, -1):
        inertia = model.inertias[i]
        vi, ai, ji, sni, g = vs[i], acs[i], js[i], sns[i], gs[i]
        dg = -vi.cross(g)
        ddg = -ai.cross(g) - vi.cross(dg)
        Iv, Ia, Ij = inertia * vi, inertia * ai, inertia * ji
        F[i] = F[i] + inertia * (ai - g) + vi.cross(Iv)
        dF[i] = dF[i] + inertia * (ji - dg) + ai.cross(Iv) + vi.cross(Ia)
        ddF[i] = ddF[i] + inertia * (sni - ddg) + ji.cross(Iv) + ai.cross(Ia) * 2.0 + vi.cross(Ij)
        k, p = model.joints[i].idx_v, model.parents[i]
        out[:, k] = [S[i].dot(F[i]), S[i].dot(dF[i]), S[i].dot(ddF[i])]
        w, dw = S[i] * v[k], S[i] * a[k]
        wF = w.cross(F[i])
        F[p] = F[p] + X[i].act(F[i])
        dF[p] = dF[p] + X[i].act(dF[i] + wF)
        ddF[p] = ddF[p] + X[i].act(ddF[i] + w.cross(dF[i]) * 2.0 + dw.cross(F[i]) + w.cross(wF))
    return out[0], out[1], out[2]


def random_jet(n: int, rng: np.random.Generator) -> list[np.ndarray]:
    return [rng.uniform(-1.0, 1.0, n) * scale for scale in (1.0, 2.0, 5.0, 20.0, 100.0)]


# -- the rigid arm ---------------------------------------------------------------------------
def test_tau_and_first_derivative_match_pinocchio(arm: ep.Arm) -> None:
    """τ = RNEA and τ̇ = M q⁽³⁾ + ∂τ/∂q q̇ + ∂τ/∂v q̈ (Pinocchio's analytic derivatives)."""
    rng = np.random.default_rng(1)
    ho = HigherOrderDynamics(arm)
    model, data = arm.model, arm.model.createData()
    for _ in range(5):
        q, v, a, j, sn = random_jet(arm.nv, rng)
        res = ho.inverse(q, v, a, j, sn)
        tau = pin.rnea(model, data, q, v, a)
        pin.computeRNEADerivatives(model, data, q, v, a)
        dtau = data.dtau_dq @ v + data.dtau_dv @ a + data.M @ j
        assert np.allclose(res.tau, tau, rtol=0, atol=1e-12 * np.abs(tau).max())
        assert np.allclose(res.dtau, dtau, rtol=0, atol=1e-12 * np.abs(dtau).max())


def test_world_frame_recursion_matches_body_frame_pass(arm: ep.Arm) -> None:
    """The vectorized world-frame pass equals an independent body-by-body pass to rounding."""
    rng = np.random.default_rng(2)
    ho = HigherOrderDynamics(arm)
    for _ in range(3):
        jet = random_jet(arm.nv, rng)
        ref = body_frame_reference(arm.model, *jet)
        res = ho.inverse(*jet)
        for got, want in zip(res, ref, strict=True):
            assert np.allclose(got, want, rtol=0, atol=1e-11 * np.abs(want).max())


def test_second_derivative_matches_finite_differences_of_trajectory(arm: ep.Arm) -> None:
    """τ̈ = d/dt τ̇ along q(t) = q + q̇t + … + q⁽⁴⁾t⁴/24, τ̇ from Pinocchio's derivatives."""
    rng = np.random.default_rng(3)
    model, data = arm.model, arm.model.createData()
    q, v, a, j, sn = random_jet(arm.nv, rng)

    def dtau(t: float) -> np.ndarray:
        qt = q + v * t + a * t**2 / 2 + j * t**3 / 6 + sn * t**4 / 24
        vt = v + a * t + j * t**2 / 2 + sn * t**3 / 6
        at, jt = a + j * t + sn * t**2 / 2, j + sn * t
        pin.computeRNEADerivatives(model, data, qt, vt, at)
        return data.dtau_dq @ vt + data.dtau_dv @ at + data.M @ jt

    h = 1e-3
    fd = sum(w * dtau(k * h) for w, k in zip(FD8, range(-4, 5), strict=True)) / h
    ddtau = HigherOrderDynamics(arm).inverse(q, v, a, j, sn).ddtau
    assert np.allclose(ddtau, fd, rtol=0, atol=1e-8 * np.abs(fd).max())


def test_c4_is_affine_in_jerk_with_slope_two_mdot_plus_dtau_dv(arm: ep.Arm) -> None:
    """τ is linear in q̈ (coefficient M(q)): c₄ = c₄|_{q⁽³⁾=0} + (2Ṁ + ∂τ/∂q̇) q⁽³⁾, Ṁ = C + Cᵀ."""
    rng = np.random.default_rng(4)
    ho = HigherOrderDynamics(arm)
    model, data = arm.model, arm.model.createData()
    q, v, a, j, _ = random_jet(arm.nv, rng)
    zero = np.zeros(arm.nv)
    c4 = ho.inverse(q, v, a, j).ddtau
    c4_0 = ho.inverse(q, v, a, zero).ddtau
    C = pin.computeCoriolisMatrix(model, data, q, v)
    pin.computeRNEADerivatives(model, data, q, v, a)
    slope = 2.0 * (C + C.T) + data.dtau_dv
    assert np.allclose(c4 - c4_0, slope @ j, rtol=0, atol=1e-11 * np.abs(c4).max())


def test_forward_inverts_inverse(arm: ep.Arm) -> None:
    rng = np.random.default_rng(5)
    ho = HigherOrderDynamics(arm)
    q, v, a, j, sn = random_jet(arm.nv, rng)
    tau, dtau, ddtau = ho.inverse(q, v, a, j, sn)
    back = ho.forward(q, v, tau, dtau, ddtau)
    for got, want in zip(back, (a, j, sn), strict=True):
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9)


def test_results_are_fresh_arrays_and_arm_data_is_untouched() -> None:
    arm = ep.load_arm("two_link")
    ho = HigherOrderDynamics(arm)
    jet = random_jet(2, np.random.default_rng(6))
    first = ho.inverse(*jet)
    kept = [x.copy() for x in first]
    pin.forwardKinematics(arm.model, arm.data, np.array([0.1, 0.2]))
    before = np.array(arm.data.oMi[2].translation)
    ho.inverse(*random_jet(2, np.random.default_rng(7)))
    assert all(np.array_equal(a, b) for a, b in zip(first, kept, strict=True))
    assert np.array_equal(arm.data.oMi[2].translation, before)


def test_unsupported_joints_are_rejected() -> None:
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "slider3d")
    model.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    arm = ep.Arm(model, name="translation")
    with pytest.raises(ep.URDFError, match="slider3d"):
        HigherOrderDynamics(arm)
    with pytest.raises(ep.InvalidArgument, match="`arm`"):
        HigherOrderDynamics(model)  # type: ignore[arg-type]
    ho = HigherOrderDynamics(ep.load_arm("two_link"))
    with pytest.raises(ep.InvalidArgument, match="`dddq`"):
        ho.inverse([0, 0], [0, 0], [0, 0], [0, np.nan])


# -- antagonistic robots: Lie derivatives against the simulated flow --------------------------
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


def test_quadratic_singularity_at_zero_stiffness_eq_46() -> None:
    """α_i + β_i = −k₁/(k₂ r_m) gives S_i = 0 and a singular Q (eq. 46), with a clear error."""
    k2, k1, rm = 1.0e5, 2.0e4, 0.02
    robot = quadratic_robot(k2, k1)
    od = AntagonisticOutputDynamics(robot)
    x = robot.state([0.3, -0.2], [0.1, 0.4], stiffness=[30.0, 35.0])
    x[8] = -k1 / (k2 * rm) - x[4]  # joint 0: α + β at eq. 46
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
