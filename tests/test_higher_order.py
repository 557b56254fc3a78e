"""Exact higher-order dynamics of the rigid arm: τ, τ̇, τ̈ (:mod:`elastic_pin.models.higher_order`).

The world-frame jerk/snap recursion is checked against Pinocchio (τ and c₃), against an
independent body-frame Newton-Euler pass written here with Pinocchio's ``Motion``/``Force``
objects, and against finite differences of trajectories, on four arms (a branching one with
every supported joint kind among them).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import elastic_pin as ep
from elastic_pin.models.higher_order import HigherOrderDynamics, PreparedPass

# 8th-order central difference of a first derivative on the nodes −4h … 4h.
FD8 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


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


def test_two_stage_pass_equals_inverse_and_forward(arm: ep.Arm) -> None:
    """``prepare`` + ``second_derivative`` (the controller's hot path) give what ``inverse``
    gives, and ``acceleration`` is ABA on the instance's own data."""
    rng = np.random.default_rng(15)
    ho = HigherOrderDynamics(arm)
    q, v, a, j, sn = random_jet(arm.nv, rng)
    full = ho.inverse(q, v, a, j, sn)
    prep = ho.prepare(q, v, a)
    assert isinstance(prep, PreparedPass)
    assert np.array_equal(prep.tau, full.tau)
    assert np.array_equal(prep.mass_matrix @ j + prep.c3, full.dtau)
    assert np.array_equal(ho.second_derivative(j, sn), full.ddtau)
    c4 = ho.second_derivative(j)  # τ̈ = M q⁽⁴⁾ + c₄
    scale = np.abs(full.ddtau).max()
    assert np.allclose(prep.mass_matrix @ sn + c4, full.ddtau, rtol=0, atol=1e-12 * scale)
    data = arm.model.createData()
    tau = rng.uniform(-1.0, 1.0, arm.nv)
    # The library calls ABA in the WORLD convention, the one of pin.abaInParallel (batches).
    world = pin.Convention.WORLD
    assert np.array_equal(ho.acceleration(q, v, tau), pin.aba(arm.model, data, q, v, tau, world))


def test_two_stage_pass_on_random_states_matches_body_frame_pass(arm: ep.Arm) -> None:
    """The hot-path stages reuse their work buffers: on a run of random states, with other
    jerks and snaps evaluated in between, each result equals the independent body-by-body pass
    to 1e-10 relative."""
    rng = np.random.default_rng(21)
    ho = HigherOrderDynamics(arm)
    n = arm.nv
    for _ in range(6):
        q, v, a, j, sn = random_jet(n, rng)
        tau, dtau, ddtau = body_frame_reference(arm.model, q, v, a, j, sn)
        prep = ho.prepare(q, v, a)
        ho.second_derivative(rng.uniform(-50.0, 50.0, n), rng.uniform(-500.0, 500.0, n))
        got = ho.second_derivative(j, sn)
        c4 = ho.second_derivative(j)
        for value, want in (
            (prep.tau, tau),
            (prep.mass_matrix @ j + prep.c3, dtau),
            (got, ddtau),
            (prep.mass_matrix @ sn + c4, ddtau),
        ):
            assert np.allclose(value, want, rtol=0, atol=1e-10 * np.abs(want).max())
