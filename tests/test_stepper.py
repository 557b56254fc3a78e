"""The one stepper concept (elastic_pin.simulation.stepping.stepper): the period stepper, the
stick-slip stepper and a batch member each advance a control period and give the run's records
through the same two calls, and a member's records are its own stepper's."""

from __future__ import annotations

import numpy as np

import elastic_pin as ep
from elastic_pin.simulation.batch.batch_members import member_steppers
from elastic_pin.simulation.simulator import FrictionStepper
from elastic_pin.simulation.stepping.integrators import RK4, Plant
from elastic_pin.simulation.stepping.periods import period_stepper
from elastic_pin.simulation.stepping.stepper import Stepper


def _run(stepper: Stepper, robot: ep.ActuatedRobot, x0: np.ndarray, periods: int) -> np.ndarray:
    w = robot.input_term(np.zeros(robot.nu))
    xs = [x0]
    for k in range(periods):
        xs.append(stepper.advance(xs[-1], w, k * 1e-3))
    return np.array(xs)


def test_every_stepper_kind_is_a_stepper_and_reproduces_simulate() -> None:
    """Each kind, driven by hand through ``advance`` and ``record``, gives ``simulate``'s states
    and records bit for bit (dexter_cable has dry friction: the stick-slip stepper; dexter the
    period stepper; batch members wrap one of them)."""
    for name in ("dexter", "dexter_cable"):
        robot = ep.load_robot(name)
        x0 = np.zeros(robot.nx)
        x0[robot.n + 1] = 4.0  # joint 2 thrown at its upper stop (1 rad), reached in the run
        plant = Plant(robot, x0, 1e-3, None)
        own: Stepper = (
            FrictionStepper(RK4(), plant, [], "stop", 0.0)
            if name == "dexter_cable"
            else period_stepper(RK4(), plant, [], "stop")
        )
        member = member_steppers([robot], x0[None], 1e-3, RK4(), [], "stop", True, 0.0)[0]
        res = ep.simulate(robot, None, x0, 0.6, method="rk4")
        for stepper in (own, member):
            assert isinstance(stepper, Stepper)
            xs = _run(stepper, robot, x0, 600)
            np.testing.assert_array_equal(xs, res.x)
            record = stepper.record(xs, np.zeros((len(xs), 3)))
            # The result marks, besides, every sample at an exact stop (run_result).
            marked = record.at_joint_limit != 0
            np.testing.assert_array_equal(
                record.at_joint_limit[marked], res.at_joint_limit[marked]
            )
            np.testing.assert_array_equal(
                record.joint_limit_penetration, res.joint_limit_penetration
            )
        assert np.any(res.at_joint_limit != 0)
