"""When a run has diverged: the one test that single runs and batch members share.

A state diverged when one of its entries is not finite or exceeds ``divergence_limit`` in
magnitude. :class:`DivergenceTest` decides it for one state or for the states of a whole batch
at once (the same cheap test first: the largest entry is at most the 2-norm, so states whose
squared norm, one dot product, is within limit² are within the limit; only the others take
the exact test, member by member), and gives the error, with the same message for a run and for
a member (:func:`~elastic_pin.simulation.messages.diverged_error`).
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray, positive_scalar
from ..errors import SimulationDiverged
from .messages import diverged_error

__all__ = ["DivergenceTest"]


class DivergenceTest:
    """Whether states stay within ``limit`` (every entry finite and at most ``limit``).

    Args:
        limit: The ``divergence_limit`` of the run, positive (checked here).
    """

    def __init__(self, limit: float) -> None:
        self.limit = positive_scalar("divergence_limit", limit)
        # Past 1e150 the square would overflow to inf, which an inf state's norm would pass:
        # the cheap test is then off (0) and the exact one decides.
        self._squared = self.limit * self.limit if self.limit < 1e150 else 0.0

    def bounded(self, x: FloatArray) -> bool:
        """Whether every entry of the state ``x`` ``(nx,)`` is finite and within the limit.
        NaN fails both comparisons; inf exceeds any limit."""
        return float(x @ x) <= self._squared or float(np.abs(x).max()) <= self.limit

    def all_bounded(self, X: FloatArray) -> bool:
        """:meth:`bounded` for every state of ``X`` ``(B, nx)`` at once."""
        return self.bounded(X.reshape(-1))

    def runaway(self, X: FloatArray) -> np.ndarray:
        """Which rows of the states ``X`` ``(B, nx)`` diverged, shape ``(B,)`` (bool)."""
        return np.asarray(~(np.abs(X).max(axis=1) <= self.limit))

    def error(self, t: float, x: FloatArray) -> SimulationDiverged:
        """The error of the state ``x`` at ``t`` [s] that failed the test."""
        return diverged_error(t, x, self.limit)
