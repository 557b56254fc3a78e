"""Run functions to start a sweep from (and that the tests and the README use).

:func:`two_link_step` is one closed-loop run of the bundled two-link elastic-joint arm under a
motor-side PD with constant gravity compensation (Zollo et al. 2005 eq. 6 in joint space,
:class:`~elastic_pin.control.JointPD`): a step of the link targets from the start
configuration, its outputs the final link error, the final configuration and the peak motor
torque. It is defined at the top level of an installed module, so local worker processes and
Dask workers can import it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["two_link_step"]


def two_link_step(
    K_P: float, step: float, duration: float = 0.2, K_D: float = 8.0
) -> dict[str, object]:
    """Simulate a joint step of ``two_link`` under :class:`~elastic_pin.control.JointPD`.

    The target is q_d = q₀ + step·[1, −0.5] from rest at the start configuration q₀, the law
    u = −K_P (θ − θ_d) − K_D θ̇ + g(q_d) with θ_d = q_d + K⁻¹ g(q_d) (eq. 6), sampled every
    1 ms.

    Args:
        K_P: Proportional gain of both joints [N·m/rad].
        step: Size of the step of joint 1 [rad] (joint 2 moves −step/2).
        duration: Simulated time [s].
        K_D: Derivative gain of both joints [N·m·s/rad].

    Returns:
        ``link_error``: ‖q_d − q(t_end)‖ [rad]; ``q_final``: q(t_end) [rad], shape (2,);
        ``peak_torque``: max abs motor torque [N·m]; ``success``: whether the run reached
        ``duration``.
    """
    import elastic_pin as ep
    from elastic_pin import control

    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = ep.robot_spec("two_link").start_configuration
    q_d = q0 + step * np.array([1.0, -0.5])
    law = control.JointPD(robot, q_d, K_P=K_P, K_D=K_D)
    result = ep.simulate(robot, law, robot.rest_state(q0), duration, dt_control=1e-3)
    q_final = result.q[-1].copy()
    return {
        "link_error": float(np.linalg.norm(q_d - q_final)),
        "q_final": q_final,
        "peak_torque": float(np.abs(result.u).max()),
        "success": bool(result.success),
    }
