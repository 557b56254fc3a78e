"""Skipping the kinematics of nodes far from the environments (simulation/contact.py).

A node is skipped when the joints have moved less since a configuration of known clearance c
than Σ R_i |Δq_i| < c allows, with R the tool speed bounds. The tests check that R bounds the
tool's motion and the Jacobian's columns on every bundled revolute arm, that arms with other
joints get no bounds, and that runs with skipping are bit for bit the runs without it (single
runs and batches, both methods, with contact during the run) while doing far fewer kinematics.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_higher_order import mixed_tree_arm

import elastic_pin as ep
from elastic_pin import control
from elastic_pin.simulation.hybrid import contact
from elastic_pin.simulation.hybrid.contact import tool_speed_bounds


@pytest.mark.parametrize("name", ["two_link", "dexter", "panda"])
def test_speed_bounds_bound_the_tool_motion_and_the_jacobian(name: str) -> None:
    arm = ep.load_arm(name)
    R = tool_speed_bounds(arm)
    assert R is not None and R.shape == (arm.nv,) and np.all(R > 0.0)
    rng = np.random.default_rng(5)
    lo = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    hi = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    worst = 0.0
    for _ in range(300):
        q0, q1 = rng.uniform(lo, hi), rng.uniform(lo, hi)
        q1 = q0 + rng.uniform(0.0, 1.0) ** 3 * (q1 - q0)  # short and long moves
        moved = np.linalg.norm(
            arm.tool_placement(q1).translation - arm.tool_placement(q0).translation
        )
        bound = float(R @ np.abs(q1 - q0))
        assert moved <= bound * (1.0 + 1e-12)
        worst = max(worst, moved / bound if bound > 0.0 else 0.0)  # q1 may round to q0
        columns = np.linalg.norm(arm.geometric_jacobian(q0)[:3], axis=0)
        assert np.all(columns <= R * (1.0 + 1e-12))
    assert worst > 0.2  # a bound, not a vacuous one


def test_arms_with_other_joints_get_no_bounds() -> None:
    assert tool_speed_bounds(mixed_tree_arm()) is None


def _counting(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls = [0]
    fk = pin.forwardKinematics

    def counted(*args):  # type: ignore[no-untyped-def]
        calls[0] += 1
        return fk(*args)

    monkeypatch.setattr(pin, "forwardKinematics", counted)
    return calls


@pytest.mark.parametrize("method", ["rk4", "exponential"])
def test_skipped_nodes_change_nothing(monkeypatch: pytest.MonkeyPatch, method: str) -> None:
    """Dexter moves its tool down onto a load cell 4 cm below (joint targets 0.25 rad away):
    one member stays clear of it, two touch it after 31 and 62 ms."""
    robot = ep.load_robot("dexter")
    q0 = np.asarray(ep.robot_spec("dexter").start_configuration)
    cell = ep.ElasticWall([0, 0, robot.arm.tool_pose(q0)[2] - 0.04], [0, 0, 1.0], 2e4, 30.0)
    rng = np.random.default_rng(8)
    targets = q0 + 0.25 * rng.standard_normal((3, 8))
    x0 = np.array([robot.rest_state(q0)] * 3)

    def run() -> tuple[list[ep.SimulationResult], ep.BatchResult]:
        laws = [control.JointPD(robot, q, 400.0, 20.0) for q in targets]
        single = [
            ep.simulate(robot, law, x, 0.1, environment=cell, method=method)
            for law, x in zip(laws, x0, strict=True)
        ]
        batch = ep.simulate_batch(
            robot, control.ControllerBatch(laws), x0, 0.1, environment=cell, method=method
        )
        return single, batch

    calls = _counting(monkeypatch)
    single, batch = run()
    skipping = calls[0]
    assert batch.peak_contact_force.max() > 1.0 and (batch.peak_contact_force == 0.0).any()
    monkeypatch.setattr(contact, "tool_speed_bounds", lambda arm: None)
    calls[0] = 0
    single_full, batch_full = run()
    assert skipping < 0.5 * calls[0]
    for a, b in zip(single, single_full, strict=True):
        assert np.array_equal(a.x, b.x) and np.array_equal(a.contact_force, b.contact_force)
    assert np.array_equal(batch.x, batch_full.x, equal_nan=True)
    assert np.array_equal(batch.contact_force, batch_full.contact_force, equal_nan=True)
