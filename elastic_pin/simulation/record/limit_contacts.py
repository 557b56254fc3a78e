"""The stretches of a run in which a joint was at one of its limits, from its records.

A result's ``joint_limit_contacts`` (:class:`JointLimitContact`) is built here from the
per-sample records of the steppers (``at_joint_limit``, ``joint_limit_penetration``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..._validation import FloatArray

__all__ = ["JointLimitContact", "joint_limit_contacts"]


class JointLimitContact(NamedTuple):
    """One stretch of time in which a joint was at (beyond) one of its limits.

    Attributes:
        joint: Name of the joint.
        side: ``"lower"`` or ``"upper"``.
        start: First sample time of the stretch in [s].
        end: Last sample time of the stretch in [s].
        max_penetration: Largest penetration beyond the limit in the stretch in [rad] (or
            [m]), including the integration nodes between the samples.
    """

    joint: str
    side: str
    start: float
    end: float
    max_penetration: float


def joint_limit_contacts(
    names: list[str], time: FloatArray, at_limit: Any, penetration: FloatArray
) -> list[JointLimitContact]:
    """The stretches of consecutive samples with ``at_limit`` ≠ 0, per joint and side.

    Args:
        names: Joint names, ``(n,)``.
        time: Sample times [s], ``(N,)``.
        at_limit: +1 (upper), −1 (lower) or 0 per sample and joint, ``(N, n)``.
        penetration: Signed largest penetration per sample and joint, ``(N, n)``.
    """
    contacts = []
    for i, name in enumerate(names):
        column = np.asarray(at_limit[:, i])
        for sign, side in ((1, "upper"), (-1, "lower")):
            on = np.concatenate(([False], column == sign, [False]))
            edges = np.flatnonzero(np.diff(on.astype(np.int8)))
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                depth = float(np.max(np.abs(penetration[a:b, i])))
                contacts.append(
                    JointLimitContact(name, side, float(time[a]), float(time[b - 1]), depth)
                )
    contacts.sort(key=lambda c: (c.start, c.joint))
    return contacts
