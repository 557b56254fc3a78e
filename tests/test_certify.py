"""Certified equilibria: interval arithmetic, enclosures of g and ∂g/∂q, the equilibrium
equations F(q) of the joint-space law, and the Krawczyk branch and bound over [−π, π]²."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import analysis, control
from elastic_pin.analysis.equilibrium_residual import JointLawResidual, law_residual
from elastic_pin.analysis.gravity_enclosure import GravityEnclosure
from elastic_pin.analysis.intervals import Interval, matmul, matvec
from elastic_pin.analysis.tool_enclosure import ToolEnclosure
from elastic_pin.errors import InvalidArgument

BOX = ([-np.pi, -np.pi], [np.pi, np.pi])
Q_D = np.array([0.3, 0.5])


@pytest.fixture(scope="module")
def two_link() -> ep.ElasticJointRobot:
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot


def _random_intervals(rng: np.random.Generator, size: int, scale: float) -> Interval:
    a = rng.uniform(-scale, scale, size)
    b = a + rng.uniform(0.0, scale, size)
    return Interval(a, b)


def test_interval_operations_never_exclude_the_float_result() -> None:
    rng = np.random.default_rng(3)
    x = _random_intervals(rng, 2000, 10.0)
    y = _random_intervals(rng, 2000, 10.0)
    for _ in range(5):
        s = rng.uniform(x.lo, x.hi)
        t = rng.uniform(y.lo, y.hi)
        assert np.all((x + y).contains(s + t))
        assert np.all((x - y).contains(s - t))
        assert np.all((x * y).contains(s * t))
        assert np.all(x.sin().contains(np.sin(s)))
        assert np.all(x.cos().contains(np.cos(s)))
    # Outward rounding: even a point operation gives an interval strictly around the float.
    p = Interval.point(0.1) + Interval.point(0.2)
    assert p.lo < 0.1 + 0.2 < p.hi
    # Extrema inside the argument interval are reached.
    assert Interval.hull(1.5, 1.7).sin().hi == 1.0
    assert Interval.hull(-0.1, 0.1).cos().hi == 1.0
    assert Interval.hull(3.1, 3.2).cos().lo == -1.0
    # Products of interval matrices contain the products of member matrices.
    A = Interval(rng.uniform(-1, 0, (50, 3, 3)), rng.uniform(0, 1, (50, 3, 3)))
    v = Interval(rng.uniform(-1, 0, (50, 3)), rng.uniform(0, 1, (50, 3)))
    a, w = rng.uniform(A.lo, A.hi), rng.uniform(v.lo, v.hi)
    assert np.all(matvec(A, v).contains(np.einsum("bij,bj->bi", a, w)))
    assert np.all(matmul(A, A).contains(a @ a))


@pytest.mark.parametrize("name", ["two_link", "dexter", "ur5"])
def test_gravity_enclosures_contain_pinocchio_and_shrink_linearly(name: str) -> None:
    arm = ep.load_arm(name) if name == "ur5" else ep.load_robot(name).arm
    enclosure = GravityEnclosure(arm.model)
    rng = np.random.default_rng(5)
    n = enclosure.n
    widths = []
    for w in (1e-2, 1e-3):
        centres = rng.uniform(-3.0, 3.0, (20, n))
        box = Interval(centres - w / 2, centres + w / 2)
        g, G = enclosure(box)
        for i in range(20):
            for _ in range(3):
                q = rng.uniform(box.lo[i], box.hi[i])
                # Pinocchio's own rounding: ~1e-14 on torques of ~10-100 N·m.
                tol = 1e-12
                gq, Gq = arm.gravity(q), arm.gravity_jacobian(q)
                assert np.all((g.lo[i] - tol <= gq) & (gq <= g.hi[i] + tol))
                assert np.all((G.lo[i] - tol <= Gq) & (Gq <= G.hi[i] + tol))
        widths.append(max(g.width.max(), G.width.max()))
    # A first-order enclosure: ten times narrower boxes, ten times narrower enclosures.
    assert 8.0 < widths[0] / widths[1] < 12.0


@pytest.mark.parametrize("gravity", ["constant", "online"])
def test_residual_is_the_rest_equation_and_its_jacobian_matches_differences(
    two_link: ep.ElasticJointRobot, gravity: str
) -> None:
    law = control.JointPD(two_link, Q_D, 20.0, 5.0, gravity=gravity)
    res = JointLawResidual(two_link, law)
    assert np.max(np.abs(res.value(Q_D))) < 1e-12
    rng = np.random.default_rng(2)
    zero = np.zeros(2)
    for q in rng.uniform(-np.pi, np.pi, (5, 2)):
        theta = two_link.rest_motor_position(q)
        u = law(0.0, ep.Measurement(theta=theta, dtheta=zero))
        assert np.allclose(res.value(q), u - two_link.rest_torque(q), rtol=0, atol=1e-12)
        h = 1e-6
        fd = np.column_stack(
            [(res.value(q + h * e) - res.value(q - h * e)) / (2 * h) for e in np.eye(2)]
        )
        assert np.allclose(res.jacobian(q), fd, rtol=0, atol=1e-6)
        F, dF = res.enclose(Interval.point(q[None, :]))
        assert dF is not None
        assert np.all(F.contains(res.value(q)))
        assert np.all(dF.contains(res.jacobian(q)))
        assert np.max(F.width) < 1e-10


def test_high_gain_equilibrium_is_proven_unique(two_link: ep.ElasticJointRobot) -> None:
    law = control.JointPD(two_link, Q_D, 30.0, 5.0, gravity="constant")
    result = analysis.assert_unique_equilibrium(two_link, law, *BOX)
    assert result.unique and result.complete and result.undecided_fraction == 0.0
    (root,) = result.roots
    assert np.all((root.lower <= Q_D) & (root.upper >= Q_D))
    assert np.max(root.upper - root.lower) < 1e-8
    assert root.stable and not root.on_boundary


@pytest.mark.parametrize(("gain", "expected"), [(0.5, 4), (2.0, 2)])
def test_low_gain_equilibria_are_all_found_and_enclosed(
    two_link: ep.ElasticJointRobot, gain: float, expected: int
) -> None:
    law = control.JointPD(two_link, Q_D, gain, 5.0, gravity="constant")
    result = analysis.certify_equilibria(two_link, law, *BOX)
    assert not result.unique and result.complete
    assert len(result.roots) == expected
    found = analysis.find_equilibria(two_link, law, *BOX, starts=100)
    assert len(found) == expected
    for eq in found:
        inside = [np.all((r.lower <= eq.q) & (eq.q <= r.upper)) for r in result.roots]
        assert sum(inside) == 1
        root = result.roots[int(np.argmax(inside))]
        assert root.stable == eq.stable
    with pytest.raises(AssertionError, match=f"{expected} equilibria proven"):
        analysis.assert_unique_equilibrium(two_link, law, *BOX)


def test_a_spent_budget_is_reported_undecided(two_link: ep.ElasticJointRobot) -> None:
    law = control.JointPD(two_link, Q_D, 0.5, 5.0, gravity="constant")
    result = analysis.certify_equilibria(two_link, law, *BOX, max_boxes=5)
    assert not result.unique and not result.complete
    assert 0.0 < result.undecided_fraction <= 1.0
    assert result.boxes == 5
    with pytest.raises(AssertionError, match="undecided boxes"):
        analysis.assert_unique_equilibrium(two_link, law, *BOX, max_boxes=5)


@pytest.mark.parametrize("name", ["two_link", "ur5"])
def test_tool_enclosures_contain_pinocchio(name: str) -> None:
    arm = ep.load_arm(name) if name == "ur5" else ep.load_robot(name).arm
    enclosure = ToolEnclosure(arm.model, arm.tool_frame_id)
    rng = np.random.default_rng(8)
    n = enclosure.n
    centres = rng.uniform(-3.0, 3.0, (20, n))
    box = Interval(centres - 5e-3, centres + 5e-3)
    x, J, axes = enclosure.tool(box)
    f_point = rng.normal(size=3)
    f = Interval.point(np.tile(f_point, (20, 1)))
    H = enclosure.curvature(f, J, axes)
    h = 1e-6
    for i in range(20):
        q = rng.uniform(box.lo[i], box.hi[i])
        xq, Jq = arm.tool_placement(q).translation, arm.geometric_jacobian(q)[:3]
        # Pinocchio's rounding on ~1 m, ~1 m/rad values: 1e-12 is far above it.
        assert np.all((x.lo[i] - 1e-12 <= xq) & (xq <= x.hi[i] + 1e-12))
        assert np.all((J.lo[i] - 1e-12 <= Jq) & (Jq <= J.hi[i] + 1e-12))
        # Σ f_i ∂²x_i/∂q² by central differences of fᵀJ: error ~h² + 1e-16/h ≈ 1e-10.
        dJ = [
            arm.geometric_jacobian(q + h * e) - arm.geometric_jacobian(q - h * e)
            for e in np.eye(n)
        ]
        Hq = np.column_stack([f_point @ d[:3] / (2 * h) for d in dJ])
        assert np.all((H.lo[i] - 1e-8 <= Hq) & (Hq <= H.hi[i] + 1e-8))
    assert x.width.max() < 0.03 and H.width.max() < 0.2


@pytest.mark.parametrize("gravity", ["constant", "online"])
def test_cartesian_residual_enclosure_matches_the_law(
    two_link: ep.ElasticJointRobot, gravity: str
) -> None:
    pose = two_link.arm.tool_pose(Q_D)[[0, 2]]
    law = control.CartesianCompliance(two_link, pose, 3000.0, 2.0, q_d=Q_D, gravity=gravity)
    res = law_residual(two_link, law)
    assert np.max(np.abs(res.value(Q_D))) < 1e-9
    h = 1e-6
    for q in np.random.default_rng(4).uniform(-np.pi, np.pi, (4, 2)):
        F, dF = res.enclose(Interval.point(q[None, :]))
        assert dF is not None
        # The law's float value (Pinocchio, ~1e-13 N·m rounding) inside the enclosure.
        value = res.value(q)
        assert np.all((F.lo[0] - 1e-10 <= value) & (value <= F.hi[0] + 1e-10))
        fd = np.column_stack(
            [(res.value(q + h * e) - res.value(q - h * e)) / (2 * h) for e in np.eye(2)]
        )
        # Central differences of F (~3000 N·m/rad): truncation ~h² |F'''| and rounding 1e-13/h.
        scale = float(np.abs(fd).max())
        assert np.allclose(dF.mid[0], fd, rtol=0, atol=1e-7 * scale)
        assert np.max(dF.width) < 1e-9 * scale


def test_cartesian_law_with_a_positive_margin_has_six_equilibria(
    two_link: ep.ElasticJointRobot,
) -> None:
    # Issue 12: a positive uniqueness_margin (eq. 16) and yet six equilibria in [−π, π]², two
    # of them stable (q_d and the other elbow branch); all six proven, the rest excluded.
    pose = two_link.arm.tool_pose(Q_D)[[0, 2]]
    law = control.CartesianCompliance(two_link, pose, 3000.0, 2.0, q_d=Q_D, gravity="online")
    assert analysis.uniqueness_margin(two_link, law).margin > 0.0
    result = analysis.certify_equilibria(two_link, law, *BOX)
    assert result.complete and not result.unique
    assert len(result.roots) == 6
    assert sum(r.stable for r in result.roots) == 2
    assert np.all((result.roots[0].lower <= Q_D) & (result.roots[0].upper >= Q_D))
    found = analysis.find_equilibria(two_link, law, *BOX, starts=100)
    for eq in found:
        assert sum(bool(np.all((r.lower <= eq.q) & (eq.q <= r.upper))) for r in result.roots) == 1


def test_laws_outside_the_certified_family_are_refused(two_link: ep.ElasticJointRobot) -> None:
    static = control.JointPD(two_link, Q_D, 30.0, 5.0, gravity="static")
    with pytest.raises(InvalidArgument, match="`controller`"):
        analysis.certify_equilibria(two_link, static, *BOX)
    # A declared task component that is neither a tool position nor a roll-pitch-yaw angle.
    law = control.CartesianCompliance(two_link, two_link.arm.tool_pose(Q_D)[[0, 2]], 100.0, 2.0)
    law.task = (0, 7)
    with pytest.raises(InvalidArgument, match="position components"):
        analysis.certify_equilibria(two_link, law, *BOX)


def test_two_link_with_an_angle_row_is_certified(two_link: ep.ElasticJointRobot) -> None:
    # x and pitch (formerly refused): the angle row E⁻¹J_ω is enclosed like the position rows.
    pose = two_link.arm.tool_pose(Q_D)[[0, 4]]
    law = control.CartesianCompliance(two_link, pose, 100.0, 2.0, q_d=Q_D, task=(0, 4))
    result = analysis.assert_unique_equilibrium(two_link, law, Q_D - 0.3, Q_D + 0.3)
    assert np.all((result.roots[0].lower <= Q_D) & (result.roots[0].upper >= Q_D))


def test_a_root_outside_the_box_is_not_counted(two_link: ep.ElasticJointRobot) -> None:
    # K_P = 2 has a second equilibrium near (−0.196, 0.128), 0.02 rad outside this box: the
    # boxes along the edge are proven free of it and q_d = (0.3, 0.5) is the only one inside.
    law = control.JointPD(two_link, Q_D, 2.0, 5.0, gravity="constant")
    result = analysis.assert_unique_equilibrium(two_link, law, [-0.176, 0.0], [np.pi, np.pi])
    assert np.all((result.roots[0].lower <= Q_D) & (result.roots[0].upper >= Q_D))
