"""Antagonistic variable-stiffness joints (Palli eqs. 1-11, 37-52): model, presets, simulation."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg as sla
from conftest import numeric_jacobian

import elastic_pin as ep

C_DUFF, D_DUFF = 5000.0, 1e7  # [N/m], [N/m³]: F = cε + dε³


def duffing() -> ep.CustomSpring:
    return ep.CustomSpring(
        lambda e: C_DUFF * e + D_DUFF * e**3,
        lambda e: C_DUFF + 3 * D_DUFF * e**2,
        lambda e: 6 * D_DUFF * e,
        lambda e: np.full(np.shape(e), 6 * D_DUFF),
        potential=lambda e: 0.5 * C_DUFF * e**2 + 0.25 * D_DUFF * e**4,
        name="duffing",
        deflection_scale=0.02,
    )


SPRINGS = {
    "quadratic": lambda: ep.QuadraticSpring(k2=-1e5, k1=5000.0, k0=-20.0),
    "quadratic_softening": lambda: ep.QuadraticSpring(k2=1e5, k1=2e4),
    "sinh": lambda: ep.SinhSpring(k=200.0, a=20.0),
    "custom": duffing,
    "mixed": lambda: [ep.ExponentialSpring(2000.0, 10.0), ep.SinhSpring(200.0, 20.0)],
    "linear": lambda: ep.LinearSpring(1e4),
}
# Joint stiffnesses [N·m/rad] every configuration of the two-link arm can have at rest with
# these laws (checked in test_rest_state_is_equilibrium_with_the_requested_stiffness).
REQUESTS = {
    "two_link_vsa": (5.0, 50.0),
    "dexter_exponential": (20.0, 60.0),
    "quadratic": (30.0, 80.0),
    "quadratic_softening": (20.0, 50.0),
    "sinh": (20.0, 80.0),
    "custom": (50.0, 80.0),
    "mixed": (20.0, 50.0),
}
KINDS = sorted(REQUESTS)


def make(kind: str, *, damped: bool = False) -> ep.AntagonisticRobot:
    if kind == "two_link_vsa":
        robot = ep.load_robot("two_link_vsa")
        assert isinstance(robot, ep.AntagonisticRobot)
        if damped:
            return robot
        return ep.AntagonisticRobot(
            robot.arm, robot.spring, robot.motor_radius, robot.joint_radius, robot.motor_inertia
        )
    damping = (0.05, 0.02) if damped else (0.0, 0.0)
    if kind == "dexter_exponential":
        arm = ep.load_arm("dexter")
        return ep.AntagonisticRobot(
            arm, ep.ExponentialSpring(4000.0, 10.0), 0.02, 0.04, 0.05, *damping
        )
    arm = ep.load_arm("two_link")
    return ep.AntagonisticRobot(arm, SPRINGS[kind](), 0.02, 0.04, 0.026, *damping)


def random_state(robot: ep.AntagonisticRobot, rng: np.random.Generator) -> np.ndarray:
    """A random state with both deflections of every joint inside the working range."""
    n = robot.n
    q = robot.arm.random_configuration(rng)
    lo, hi = (np.broadcast_to(v, (n,)) for v in robot.spring.working_range)
    lo, hi = np.maximum(lo, -0.15), np.minimum(hi, 0.15)
    ea, eb = (lo + (hi - lo) * rng.uniform(0.05, 0.95, n) for _ in range(2))
    alpha = (ea - robot.joint_radius * q) / robot.motor_radius
    beta = (eb + robot.joint_radius * q) / robot.motor_radius
    dq, dal, dbe = (rng.uniform(-1.0, 1.0, n) for _ in range(3))
    x = robot.state(q, dq, alpha, dal, beta, dbe)
    assert robot.working_range_violation(x) is None
    return x


@pytest.fixture(params=KINDS)
def kind(request: pytest.FixtureRequest) -> str:
    return str(request.param)


# -- state, transmissions, closed forms -----------------------------------------------------
def test_state_split_and_measurement(rng) -> None:
    robot = make("two_link_vsa")
    n = robot.n
    parts = [rng.normal(size=n) for _ in range(6)]
    x = robot.state(*parts)
    assert x.shape == (6 * n,) and robot.nx == 12 and robot.nu == 4
    for a, b in zip(robot.split(x), parts, strict=True):
        assert np.array_equal(a, b)
    robot.split(x).alpha[0] += 1.0  # split returns copies
    assert x[2 * n] == parts[2][0]
    m = robot.measure(x)
    assert np.array_equal(m.theta, np.concatenate((parts[2], parts[4])))  # θ = [α, β]
    assert np.array_equal(m.dtheta, np.concatenate((parts[3], parts[5])))
    q = np.array([0.3, 0.5])
    assert np.array_equal(robot.state(q, stiffness=20.0), robot.rest_state(q, 20.0))
    with pytest.raises(ep.InvalidArgument, match="give `stiffness`"):
        robot.state(q, alpha=q)


def test_deflections_torque_and_loads_follow_eqs_37_to_39(kind, rng) -> None:
    robot = make(kind)
    x = random_state(robot, rng)
    s = robot.split(x)
    rm, rj = robot.motor_radius, robot.joint_radius
    ea, eb = rm * s.alpha + rj * s.q, rm * s.beta - rj * s.q  # eqs. 37-38
    d = robot.deflections(x)
    np.testing.assert_allclose(d.alpha, ea, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(d.beta, eb, rtol=1e-14, atol=1e-16)
    F = robot.spring.force(np.stack((ea, eb)))
    loads = robot.motor_loads(x)
    np.testing.assert_allclose(loads.alpha, rm * F[0], rtol=1e-12)  # eqs. 41-42, 48-49
    np.testing.assert_allclose(loads.beta, rm * F[1], rtol=1e-12)
    # eq. 39: φ = (r_j/r_m)(ϕ − ψ)
    np.testing.assert_allclose(
        robot.joint_torque(x), rj / rm * (loads.alpha - loads.beta), rtol=1e-12, atol=1e-12
    )
    # The link position the motors command: no transmission torque there.
    s_bar = s._replace(q=robot.commanded_link_position(x))
    np.testing.assert_allclose(robot.joint_torque(robot.state(*s_bar)), 0.0, atol=1e-9)


def test_quadratic_closed_forms_eqs_43_to_46(rng) -> None:
    k2, k1, k0 = -1e5, 5000.0, -20.0
    robot = make("quadratic")
    rm, rj = robot.motor_radius, robot.joint_radius
    for _ in range(5):
        x = random_state(robot, rng)
        s = robot.split(x)
        phi = rj * (k2 * rm * (s.alpha + s.beta) + k1) * (rm * (s.alpha - s.beta) + 2 * rj * s.q)
        np.testing.assert_allclose(robot.joint_torque(x), phi, rtol=1e-11, atol=1e-11)  # eq. 43
        S = 2 * rj**2 * (k2 * rm * (s.alpha + s.beta) + k1)
        np.testing.assert_allclose(robot.stiffness(x), S, rtol=1e-13)  # eq. 44
        # ... which does not depend on the link position (only rounding of ε_α + ε_β).
        x_moved = robot.state(rng.uniform(-3, 3, 2), s.dq, s.alpha, s.dalpha, s.beta, s.dbeta)
        np.testing.assert_allclose(robot.stiffness(x_moved), S, rtol=1e-13)
        # The bracketed matrix of eq. 45 (Q = B(θ)·[∂φ/∂α ∂φ/∂β; ∂S/∂α ∂S/∂β]).
        d = robot.deflections(x)
        dphi = robot.joint_torque_derivatives(x)
        dS = robot.stiffness_derivatives(x)
        np.testing.assert_allclose(dphi.d_alpha, rj * rm * (2 * k2 * d.alpha + k1), rtol=1e-13)
        np.testing.assert_allclose(dphi.d_beta, -rj * rm * (2 * k2 * d.beta + k1), rtol=1e-13)
        np.testing.assert_allclose(dS.d_alpha, 2 * k2 * rj**2 * rm, rtol=1e-15)
        np.testing.assert_allclose(dS.d_beta, 2 * k2 * rj**2 * rm, rtol=1e-15)
        np.testing.assert_allclose(dS.d_q, 0.0, atol=1e-20)
    # eq. 46: α + β = −k₁/(k₂ r_m) is the zero-stiffness singularity.
    alpha = np.array([0.7, -1.3])
    beta = -k1 / (k2 * rm) - alpha
    x = robot.state([0.2, -0.4], None, alpha, None, beta)
    np.testing.assert_allclose(robot.stiffness(x), 0.0, atol=1e-12)
    del k0  # the preload k₀ cancels in φ and S (eqs. 43-44)


def test_exponential_closed_forms_eqs_50_to_52(rng) -> None:
    robot = make("two_link_vsa")
    k, b = 2000.0, 10.0
    rm, rj = robot.motor_radius, robot.joint_radius
    for _ in range(5):
        x = random_state(robot, rng)
        d = robot.deflections(x)
        ea, eb = np.exp(b * d.alpha), np.exp(b * d.beta)
        np.testing.assert_allclose(robot.joint_torque(x), rj * k * (ea - eb), rtol=1e-12)
        np.testing.assert_allclose(robot.stiffness(x), k * b * rj**2 * (ea + eb), rtol=1e-13)
        # The bracketed matrix of eq. 52, and its determinant, positive at every state.
        dphi, dS = robot.joint_torque_derivatives(x), robot.stiffness_derivatives(x)
        np.testing.assert_allclose(dphi.d_alpha, k * b * rj * rm * ea, rtol=1e-13)
        np.testing.assert_allclose(dphi.d_beta, -k * b * rj * rm * eb, rtol=1e-13)
        np.testing.assert_allclose(dS.d_alpha, k * b**2 * rj**2 * rm * ea, rtol=1e-13)
        np.testing.assert_allclose(dS.d_beta, k * b**2 * rj**2 * rm * eb, rtol=1e-13)
        det = dphi.d_alpha * dS.d_beta - dphi.d_beta * dS.d_alpha
        assert np.all(det > 0)


# -- derivatives against finite differences --------------------------------------------------
@pytest.mark.parametrize("kind", [*KINDS, "linear"])
def test_torque_and_stiffness_derivatives_match_finite_differences(kind, rng) -> None:
    robot = make(kind)
    n = robot.n
    x = random_state(robot, rng)
    pos = {"q": slice(0, n), "alpha": slice(2 * n, 3 * n), "beta": slice(4 * n, 5 * n)}
    h = 1e-7  # [rad]; moves ε by ≤ 4e-9 m, truncation ≈ (r h)²F''' ≈ 1e-14 relative
    dphi, dS = robot.joint_torque_derivatives(x), robot.stiffness_derivatives(x)
    expected = {
        ("phi", "q"): dphi.d_q,
        ("phi", "alpha"): dphi.d_alpha,
        ("phi", "beta"): dphi.d_beta,
        ("S", "q"): dS.d_q,
        ("S", "alpha"): dS.d_alpha,
        ("S", "beta"): dS.d_beta,
    }
    np.testing.assert_allclose(dphi.d_q, robot.stiffness(x), rtol=1e-15)  # S = ∂φ/∂q
    for (out, wrt), diag in expected.items():
        f = robot.joint_torque if out == "phi" else robot.stiffness

        def g(v, f=f, wrt=wrt):
            xx = x.copy()
            xx[pos[wrt]] = v
            return f(xx)

        J = numeric_jacobian(g, x[pos[wrt]], h)
        scale = np.max(np.abs(diag)) + np.max(np.abs(f(x))) * 1e-3
        # Rounding of the quotient: 1e-16·|f|/h ≈ 1e-9·|f|, hence the 1e-3·|f| term above.
        assert np.max(np.abs(J - np.diag(diag))) <= 1e-6 * scale, (out, wrt)


@pytest.mark.parametrize(
    "kind", ["two_link_vsa", "dexter_exponential", "quadratic", "custom", "mixed"]
)
def test_linearization_matches_finite_differences(kind, rng) -> None:
    robot = make(kind, damped=True)
    for _ in range(2):
        x = random_state(robot, rng)
        u = rng.normal(size=robot.nu)
        lin = robot.linearization(x, u)
        A = numeric_jacobian(lambda xx, u=u: robot.dynamics(xx, u), x, 1e-6)
        B = numeric_jacobian(lambda uu, x=x: robot.dynamics(x, uu), u, 1e-3)
        # Central differences: O(h²) truncation and 1e-16·|ẋ|/h rounding, both below 1e-7 of
        # the largest entry (ABA's derivatives are exact, Pinocchio's own checks).
        assert np.max(np.abs(lin.A - A)) <= 1e-7 * np.max(np.abs(A))
        assert np.max(np.abs(lin.B - B)) <= 1e-9 * np.max(np.abs(B))
        assert robot.highest_frequency(x) == pytest.approx(
            np.max(np.abs(np.linalg.eigvals(lin.A))), rel=1e-12
        )


@pytest.mark.parametrize("kind", ["two_link_vsa", "quadratic", "custom", "mixed", "linear"])
def test_power_balance(kind, rng) -> None:
    """dE/dt = uᵀθ̇ − q̇ᵀDq̇ − θ̇ᵀB_mθ̇ + q̇ᵀJᵀh: the sign convention of eqs. 1-3, 39 is the
    Euler-Lagrange one (a sign error in φ or in a motor load would break this)."""
    robot = make(kind, damped=True)
    n = robot.n
    for _ in range(5):
        x = random_state(robot, rng)
        u = rng.normal(size=robot.nu) * 10.0
        wrench = rng.normal(size=6) * 5.0
        dx = robot.dynamics(x, u, wrench)
        h = 1e-6  # [s]; truncation h²·d³E/dt³ ≈ 1e-12·|E| scale
        dE = (robot.energy(x + h * dx) - robot.energy(x - h * dx)) / (2 * h)
        dq = x[n : 2 * n]
        dth = x[robot.layout.motor_velocities]
        expected = (
            u @ dth
            - dq @ (robot.link_damping * dq)
            - dth @ (robot.motor_damping * dth)
            + dq @ robot.external_torque(x[:n], wrench)
        )
        terms = np.abs(u @ dth) + np.abs(dq @ robot.external_torque(x[:n], wrench)) + 1.0
        assert abs(dE - expected) <= 1e-6 * terms


# -- presets -------------------------------------------------------------------------------
def test_rest_state_is_equilibrium_with_the_requested_stiffness(kind, rng) -> None:
    robot = make(kind, damped=True)
    lo, hi = REQUESTS[kind]
    methods = ("auto", "newton") if kind != "custom" else ("auto",)
    for _ in range(5):
        q = robot.arm.random_configuration(rng)
        S = rng.uniform(lo, hi, robot.n)
        for method in methods:
            pos = robot.motor_positions_for(q, S, method=method)
            x = robot.state(q, None, pos.alpha, None, pos.beta)
            u = robot.rest_torque(q, S)
            # Static balance g(q) + φ = 0 and motor loads = u, to rounding of element forces
            # ≲ 4 kN·1e-16 times radii: checked as the torques M q̈ and J_m θ̈ that ẋ implies.
            dx = robot.dynamics(x, u)
            n = robot.n
            link = robot.arm.mass_matrix(q) @ dx[n : 2 * n]
            motor = robot.motor_inertia * dx[robot.layout.motor_velocities]
            assert np.max(np.abs(link)) < 1e-10 and np.max(np.abs(motor)) < 1e-10, method
            assert np.all(dx[robot.layout.motor_positions] == 0.0) and np.all(dx[:n] == 0.0)
            np.testing.assert_allclose(robot.stiffness(x), S, rtol=1e-9)
            assert robot.working_range_violation(x) is None
    if kind == "custom":  # closed form unavailable: "auto" is the Newton solve, bit for bit
        spring = robot.spring
        T, C = np.array([0.5, -0.2]), np.array([3000.0, 2500.0])
        auto = spring.antagonistic_deflections(T, C, method="auto")
        newton = spring.antagonistic_deflections(T, C, method="newton")
        for a, b in zip(auto, newton, strict=True):
            np.testing.assert_array_equal(a, b)


def test_newton_preset_agrees_with_closed_forms(rng) -> None:
    for kind in ("two_link_vsa", "quadratic", "sinh"):
        robot = make(kind)
        for _ in range(3):
            q = robot.arm.random_configuration(rng)
            S = rng.uniform(*REQUESTS[kind], robot.n)
            auto = robot.motor_positions_for(q, S)
            newton = robot.motor_positions_for(q, S, method="newton")
            np.testing.assert_allclose(newton.alpha, auto.alpha, rtol=1e-9, atol=1e-11)
            np.testing.assert_allclose(newton.beta, auto.beta, rtol=1e-9, atol=1e-11)


def test_unreachable_requests_raise_clear_errors() -> None:
    robot = make("two_link_vsa")
    q = np.zeros(2)  # arm horizontal: joint 1 carries 12.26 N·m of gravity
    lo, hi = robot.rest_stiffness_range(q)
    # Exponential law (eqs. 50-51): S ∈ (b r_j |g|, 2kb r_j² − b r_j |g|) at rest.
    g = np.abs(robot.arm.gravity(q))
    np.testing.assert_allclose(lo, 10.0 * 0.04 * g, rtol=1e-14)
    np.testing.assert_allclose(hi, 2 * 2000.0 * 10.0 * 0.04**2 - 10.0 * 0.04 * g, rtol=1e-14)
    pattern = (
        r"joint 'joint1' \(index 0\) at q = 0 rad cannot have stiffness 70 N·m/rad at rest "
        r"\(reachable there: \(4\.905, 59\.095\) N·m/rad\): needs eps_alpha = .* m, eps_beta = "
        r".* m, outside the working range \(-inf, 0\) m"
    )
    with pytest.raises(ep.WorkingRangeError, match=pattern):
        robot.motor_positions_for(q, [70.0, 20.0])
    with pytest.raises(ep.WorkingRangeError, match=r"joint 'joint1'.*stiffness 3 N·m/rad"):
        robot.rest_state(q, [3.0, 20.0])
    with pytest.raises(ep.WorkingRangeError, match="joint 'joint2'"):
        robot.rest_torque(q, [20.0, 70.0])
    with pytest.raises(ep.WorkingRangeError, match="Newton found no deflections"):
        make("custom").motor_positions_for(q, 5.0)
    linear = ep.AntagonisticRobot(robot.arm, ep.LinearSpring(1e4), 0.02, 0.04, 0.026)
    fixed = 2 * 1e4 * 0.04**2  # S = 2 r_j² k for linear elements: not adjustable
    linear.motor_positions_for(q, fixed)
    with pytest.raises(ep.WorkingRangeError, match="fixed stiffness sum 2k = 20000 N/m"):
        linear.motor_positions_for(q, 20.0)
    with pytest.raises(ep.InvalidArgument, match="no closed-form reachable stiffness range"):
        make("custom").rest_stiffness_range(q)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda r: r.motor_positions_for([0.0, 0.0], 0.0), "`stiffness` must be positive"),
        (lambda r: r.motor_positions_for([0.0, 0.0], [20.0, -1.0]), "`stiffness` must be pos"),
        (lambda r: r.motor_positions_for([0.0, 0.0, 0.0], 20.0), r"`q` must have shape \(2,\)"),
        (lambda r: r.rest_state([0.0, 0.0], [20.0] * 3), r"`stiffness` must have shape \(2,\)"),
        (lambda r: r.motor_positions_for([0.0, 0.0], 20.0, method="x"), "`method`"),
        (lambda r: r.state([0.0, 0.0], alpha=[1.0], beta=[1.0, 1.0]), "`alpha` must have"),
        (lambda r: r.dynamics(np.zeros(11)), r"`x` must have shape \(12,\)"),
        (lambda r: r.dynamics(np.zeros(12), np.zeros(2)), r"`u` must have shape \(4,\)"),
        (lambda r: r.linearization(np.zeros(12), np.zeros(3)), r"`u` must have shape \(4,\)"),
        (lambda r: r.energy([np.nan] * 12), "`x` must be finite"),
    ],
)
def test_bad_call_arguments(call, match) -> None:
    with pytest.raises(ep.InvalidArgument, match=match):
        call(make("two_link_vsa"))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"motor_radius": 0.0}, "`motor_radius` must be positive"),
        ({"joint_radius": [0.04, -0.04]}, "`joint_radius` must be positive"),
        ({"joint_radius": [0.04, 0.04, 0.04]}, r"`joint_radius` must have shape \(2,\)"),
        ({"motor_inertia": [0.1, 0.1, 0.1]}, r"`motor_inertia` must be a number, shape \(2,\)"),
        ({"motor_inertia": 0.0}, "`motor_inertia` must be positive"),
        ({"motor_damping": -0.1}, "`motor_damping` must be non-negative"),
        ({"link_damping": [0.0, -1.0]}, "`link_damping` must be non-negative"),
        ({"spring": [ep.LinearSpring(1.0)]}, "a sequence of 2 .one per joint., got 1"),
        ({"spring": ep.LinearSpring([1.0, 2.0, 3.0])}, r"constants of shape \(3,\)"),
        ({"spring": 5.0}, "`spring` must be a TransmissionElement"),
        ({"arm": "two_link"}, "`arm` must be an elastic_pin.Arm"),
    ],
)
def test_bad_constructor_arguments(kwargs, match) -> None:
    args = {
        "arm": ep.load_arm("two_link"),
        "spring": ep.ExponentialSpring(2000.0, 10.0),
        "motor_radius": 0.02,
        "joint_radius": 0.04,
        "motor_inertia": 0.026,
    }
    args.update(kwargs)
    with pytest.raises(ep.InvalidArgument, match=match):
        ep.AntagonisticRobot(**args)


def test_dynamics_fast_path_matches_the_simulator_call_and_checks_inputs(rng) -> None:
    robot = make("mixed", damped=True)
    n = robot.n
    x = random_state(robot, rng)
    u = rng.normal(size=robot.nu)
    wrench = rng.normal(size=6)
    tau_ext = robot.external_torque(x[:n], wrench)
    # dynamics is fused for speed; the simulator's state_derivative is the reference split.
    np.testing.assert_allclose(
        robot.dynamics(x, u),
        robot.state_derivative(x, robot.input_term(u), None),
        rtol=1e-13,
        atol=1e-12,
    )
    np.testing.assert_allclose(
        robot.dynamics(x, u, wrench),
        robot.state_derivative(x, robot.input_term(u), tau_ext),
        rtol=1e-13,
        atol=1e-12,
    )
    assert np.array_equal(robot.dynamics(x), robot.dynamics(x, np.zeros(robot.nu)))
    assert np.array_equal(robot.dynamics(list(x), list(u)), robot.dynamics(x, u))
    # Every non-finite entry is caught, including α = −∞ where e^{bε} − 1 stays finite. (The
    # fused product meets inf·0 before the check names the argument; numpy's warning about
    # it is silenced here.)
    with np.errstate(invalid="ignore", over="ignore"):
        for i in (0, n, 2 * n, 3 * n, 5 * n):
            for bad in (np.nan, -np.inf, np.inf):
                xb = x.copy()
                xb[i] = bad
                with pytest.raises(ep.InvalidArgument, match="`x` must be finite"):
                    robot.dynamics(xb, u)
        with pytest.raises(ep.InvalidArgument, match="`u` must be finite"):
            robot.dynamics(x, np.array([0.0, np.inf, 0.0, 0.0]))
        runaway = x.copy()
        runaway[2 * n] = 1e6  # ε_α = 2e4 m: e^{bε} overflows
        with pytest.raises(ep.InvalidArgument, match="non-finite transmission forces"):
            robot.dynamics(runaway, u)


# -- the bundled robot ---------------------------------------------------------------------
def test_bundled_two_link_vsa(rng) -> None:
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    spec = ep.robot_spec("two_link_vsa")
    assert spec.start_stiffness is not None
    x0 = robot.rest_state(spec.start_configuration, spec.start_stiffness)
    np.testing.assert_allclose(robot.stiffness(x0), spec.start_stiffness, rtol=1e-12)
    # Stiffness adjustable over at least 5-50 N·m/rad at rest, anywhere in the workspace.
    for _ in range(200):
        lo, hi = robot.rest_stiffness_range(robot.arm.random_configuration(rng))
        assert np.all(lo < 5.0) and np.all(hi > 50.0)
    for _ in range(10):
        q = robot.arm.random_configuration(rng)
        for S in (5.0, 50.0):
            np.testing.assert_allclose(robot.stiffness(robot.rest_state(q, S)), S, rtol=1e-9)


# -- simulation ------------------------------------------------------------------------------
def test_simulation_reports_cable_slack_with_time_joint_and_deflection() -> None:
    robot = make("two_link_vsa", damped=True)
    spec = ep.robot_spec("two_link_vsa")
    x0 = robot.rest_state(spec.start_configuration, spec.start_stiffness)
    # Zero motor torque: nothing holds the motors against their cables' pull, which drags
    # them to ε = 0 (slack) within a fraction of a second.
    pattern = (
        r"at t = [0-9.e-]+ s: joint 'joint[12]' \(index [01]\), motor [αβ]: deflection "
        r"ε_[αβ] = [0-9.e-]+ m outside the working range \(-inf, 0\) m \(cable slack"
    )
    with pytest.raises(ep.WorkingRangeError, match=pattern) as info:
        ep.simulate(robot, None, x0, t_final=2.0)
    t_violation = float(re.search(r"at t = ([0-9.e-]+) s", str(info.value)).group(1))
    assert 0.0 < t_violation < 2.0
    with pytest.warns(RuntimeWarning, match="cable slack") as record:
        res = ep.simulate(robot, None, x0, t_final=2.0, on_range_violation="warn")
    assert len(record) == 1  # warned once, then the run went on
    assert res.time[-1] == 2.0 and res.theta.shape == (len(res.time), 4)
    # Held at its rest torques the same robot stays in range.
    u0 = robot.rest_torque(spec.start_configuration, spec.start_stiffness)
    ep.simulate(robot, lambda t, m: u0, x0, t_final=0.5)


def conservative_run(method: str, dt_control: float, **kwargs):
    """The undamped two_link_vsa swinging about a stable hanging pose under its constant
    holding torque u₀ (a conservative load, potential −u₀ᵀθ): H = E − u₀ᵀθ is conserved.
    (With u = 0 the motors would be pulled into cable slack, see the test above; the raised
    start pose is unstable under constant torques, since the free motors give the links no
    static stiffness against gravity.)"""
    robot = make("two_link_vsa")
    n = robot.n
    q0, S0 = np.array([-1.2, 0.4]), np.array([20.0, 10.0])
    x_rest, u0 = robot.rest_state(q0, S0), robot.rest_torque(q0, S0)
    x0 = x_rest.copy()
    x0[n : 2 * n] = [0.8, -1.0]
    x0[3 * n : 4 * n] = [2.0, -1.5]
    x0[5 * n :] = [-1.0, 2.5]
    res = ep.simulate(
        robot, lambda t, m: u0, x0, t_final=5.0, dt_control=dt_control, method=method, **kwargs
    )
    H = res.energy - res.theta @ u0
    H_rest = robot.energy(x_rest) - x_rest[robot.layout.motor_positions] @ u0
    return robot, res, H, H[0] - H_rest, x_rest, u0


def test_energy_conserved_on_adaptive_path() -> None:
    _, res, H, E_osc, _, _ = conservative_run("adaptive", 1e-2)
    assert res.method == "adaptive"
    # Relative to the energy exchanged in the run (the oscillation energy above rest).
    assert np.max(np.abs(H - H[0])) / E_osc < 1e-9


def test_energy_conserved_unforced_sinh_arm() -> None:
    """Truly unforced (u = 0): with the unbounded sinh law nothing leaves the working range."""
    robot = make("sinh")
    x0 = robot.rest_state([-1.2, 0.4], [30.0, 20.0])
    x0[2:4] = [0.8, -1.0]
    res = ep.simulate(robot, None, x0, t_final=5.0, dt_control=1e-2, method="adaptive")
    kinetic = max(
        robot.arm.kinetic_energy(x[:2], x[2:4])
        + 0.5
        * x[robot.layout.motor_velocities]
        @ (robot.motor_inertia * x[robot.layout.motor_velocities])
        for x in res.x
    )
    assert np.max(np.abs(res.energy - res.energy[0])) / kinetic < 1e-9


def modal_rk4_drift(robot, x_rest, u0, dx0, h, steps) -> tuple[float, float]:
    """Energy change of N RK4 steps predicted mode by mode for the linearized plant, and ω_max.

    Classical RK4 keeps the fraction |R(iωh)|² = (1 − z²/2 + z⁴/24)² + (z − z³/6)², z = ωh,
    of a mode's energy per step, = 1 − z⁶/72 + z⁸/576. The modes come from K δp = ω² M δp with
    M = diag(M(q), J_m), K = −M ∂(accelerations)/∂(positions) at rest.
    """
    n = robot.n
    A = robot.linearization(x_rest, u0).A
    pos = np.r_[0:n, 2 * n : 3 * n, 4 * n : 5 * n]
    vel = np.r_[n : 2 * n, 3 * n : 4 * n, 5 * n : 6 * n]
    M = sla.block_diag(
        robot.arm.mass_matrix(x_rest[:n]),
        np.diag(robot.motor_inertia[:n]),
        np.diag(robot.motor_inertia[n:]),
    )
    K = -M @ A[np.ix_(vel, pos)]
    w2, Phi = sla.eigh(0.5 * (K + K.T), M)
    a, b = Phi.T @ M @ dx0[pos], Phi.T @ M @ dx0[vel]
    E = 0.5 * (w2 * a**2 + b**2)
    z = np.sqrt(w2) * h
    keep = (1 - z**2 / 2 + z**4 / 24) ** 2 + (z - z**3 / 6) ** 2
    return float(np.sum(E * (keep**steps - 1.0))), float(np.sqrt(w2.max()))


@pytest.mark.parametrize("dt_control", [1e-3, 0.02])
def test_energy_drift_of_fixed_step_rk4(dt_control) -> None:
    """Two bounds. The issue's: over N steps the energy drifts by at most N·(ω_max h)⁶/72 of
    the oscillating energy. A tighter, two-sided one derived here: the linearized plant loses
    Σ_k E_k(1 − |R(iω_k h)|^{2N}) (modal energies E_k, see modal_rk4_drift); the measured
    drift matches it within 15% (the nonlinear transmissions and the finite amplitude make
    the difference: 5% here), at the default step and at a coarse one (z = 0.45)."""
    robot, res, H, E_osc, x_rest, u0 = conservative_run("rk4", dt_control)
    steps = round(5.0 / res.step)
    omega = robot.highest_frequency(res.x[0])
    bound = steps * (omega * res.step) ** 6 / 72.0
    drift = float(np.max(np.abs(H - H[0])))
    assert bound < 0.1  # a bound that says something
    assert drift <= bound * E_osc
    predicted, omega_rest = modal_rk4_drift(robot, x_rest, u0, res.x[0] - x_rest, res.step, steps)
    assert omega_rest == pytest.approx(omega, rel=0.05)  # the same stiffest mode (at rest)
    assert H[-1] - H[0] < 0  # RK4 dissipates
    assert 0.85 <= (H[-1] - H[0]) / predicted <= 1.15
