"""Closed-loop equilibria and their stability (elastic_pin/analysis/equilibria.py, Zollo
eqs. 8-9, 27-28)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import two_link_compliance

import elastic_pin as ep
from elastic_pin import analysis, control


def test_whole_joint_space_holds_the_other_elbow_branch_too() -> None:
    law = two_link_compliance("online")
    eqs = analysis.find_equilibria(law.robot, law, starts=120)
    tools = [law.robot.arm.tool_pose(e.q)[[0, 2]] for e in eqs]
    # The other elbow branch settles near x_d, off by a few mm: the bias K⁻¹g(q_d) of eq. 7
    # is q_d's, not that branch's (deflections ~K⁻¹g ≈ 0.02 rad on a 0.5 m link).
    near = [e for e, x in zip(eqs, tools, strict=True) if np.allclose(x, law.x_d, atol=1e-2)]
    assert len(near) == 2
    assert all(e.stable for e in near)
    assert np.allclose(tools[0], law.x_d, atol=1e-12)  # sorted: q_d itself first


def test_constant_compensation_is_unstable_on_redundant_dexter() -> None:
    """The README's finding: on the 8-joint arm the law of eq. 6 leaves the self-motion under
    uncompensated gravity (unstable, Re λ ≈ +0.9 1/s), the law of eq. 26 does not (≈ 0)."""
    robot = ep.load_robot("dexter")
    q0 = ep.robot_spec("dexter").start_configuration
    x_d = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])
    path = control.QuinticLine(robot.arm.tool_pose(q0), x_d, 10.0)
    q_d = control.track_path(robot.arm, path, np.linspace(0, 10, 101), q0)[-1]
    KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]
    rates = {}
    for gravity, KP in (("constant", [120] * 3 + [12] * 3), ("online", [330] * 3 + [12] * 3)):
        law = control.CartesianCompliance(robot, x_d, KP, KD, q_d=q_d, gravity=gravity)
        eig = analysis.closed_loop_eigenvalues(robot, law, robot.rest_state(q_d))
        rates[gravity] = float(eig.real.max())
    assert rates["constant"] > 0.5
    assert abs(rates["online"]) < 0.01


def test_hits_count_the_starts_and_a_thorough_search_raises_no_warning() -> None:
    law = two_link_compliance("constant")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        eqs = analysis.find_equilibria(law.robot, law, starts=200)
    assert len(eqs) == 6 and eqs.late == 0 and eqs.repeats_agree is None
    assert eqs.starts == 201
    assert all(e.hits >= 1 for e in eqs)
    assert sum(e.hits for e in eqs) <= 201
    assert np.allclose(eqs[0].q, law.q_d) and eqs[0].hits >= 2  # q_d itself is a start


def test_roots_still_appearing_late_raise_a_warning() -> None:
    law = two_link_compliance("constant")
    with pytest.warns(RuntimeWarning, match="last 20% of the starts"):
        eqs = analysis.find_equilibria(law.robot, law, starts=8, rng=np.random.default_rng(1))
    assert eqs.late == 1 and len(eqs) == 4  # of the 6 a thorough search finds


def _continuous_two_link(tmp_path: Path) -> ep.ElasticJointRobot:
    source = Path(ep.arm.bundled_robot_file("two_link")["urdf"]).read_text()
    path = tmp_path / "two_link_continuous.urdf"
    path.write_text(source.replace('type="revolute"', 'type="continuous"'))
    arm = ep.load_arm(path, tool_frame="tool")
    ref = ep.load_robot("two_link")
    return ep.ElasticJointRobot(
        arm, ref.joint_stiffness, ref.motor_inertia, ref.motor_damping, ref.link_damping
    )


def test_continuous_joints_wrap_into_the_box_finite_ones_are_reported_outside(
    tmp_path: Path,
) -> None:
    """The box is q_d + 2π ± 0.3: for continuous joints the task-space law is 2π-periodic and
    q_d + 2π is the equilibrium there; with the bundled finite limits the root q_d the solver
    reaches is outside and listed so; the joint-space law is not periodic."""
    law = two_link_compliance("constant")
    shift = law.q_d + 2 * np.pi
    box = {"lower": shift - 0.3, "upper": shift + 0.3, "starts": 0}  # q_d the only start
    finite = analysis.find_equilibria(law.robot, law, **box)  # type: ignore[arg-type]
    assert len(finite) == 0
    assert any(np.allclose(e.q, law.q_d, atol=1e-9) for e in finite.outside)
    robot = _continuous_two_link(tmp_path)
    periodic = control.CartesianCompliance(robot, law.x_d, 3000.0, 5.0, q_d=law.q_d)
    wrapped = analysis.find_equilibria(robot, periodic, **box)  # type: ignore[arg-type]
    assert len(wrapped) == 1 and np.allclose(wrapped[0].q, shift, atol=1e-9)
    assert wrapped[0].stable
    joint = control.JointPD(robot, q_d=law.q_d, K_P=300.0, K_D=5.0)
    not_periodic = analysis.find_equilibria(robot, joint, **box)  # type: ignore[arg-type]
    assert len(not_periodic) == 0
    assert any(np.allclose(e.q, law.q_d, atol=1e-9) for e in not_periodic.outside)


def test_dexter_repeats_that_disagree_raise_a_warning() -> None:
    """8-D Dexter, eq. 6 law, box [−π, π]⁸: two sets of 30 starts find 4 and 3 of 6 roots."""
    robot = ep.load_robot("dexter")
    q0 = ep.robot_spec("dexter").start_configuration
    x_d = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])
    path = control.QuinticLine(robot.arm.tool_pose(q0), x_d, 10.0)
    q_d = control.track_path(robot.arm, path, np.linspace(0, 10, 101), q0)[-1]
    KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]
    law = control.CartesianCompliance(
        robot, x_d, [120] * 3 + [12] * 3, KD, q_d=q_d, gravity="constant"
    )
    box = {"lower": -np.pi * np.ones(8), "upper": np.pi * np.ones(8)}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        eqs = analysis.find_equilibria(robot, law, **box, starts=30, repeats=2)  # type: ignore[arg-type]
    messages = [str(w.message) for w in caught if w.category is RuntimeWarning]
    assert any("sets of 30 starts found different roots ([4, 3] of 6" in m for m in messages)
    assert any("last 20% of the starts" in m for m in messages)
    assert eqs.repeats_agree is False and len(eqs) == 6
    assert eqs.starts == 62
