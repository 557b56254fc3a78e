"""The antagonistic dynamics as one fused product: the matrices behind the hot calls.

Palli eqs. 1-3 and 37-42 give ẋ = L x + G F(E x) + w: E x stacks the deflections [ε_α; ε_β]
(eqs. 37-38), G spreads the element forces into the link torque handed to ABA (−φ of eq. 39)
and into the motor accelerations (eqs. 2-3), L holds the velocity and damping terms, and w the
input. The transmission law's kernel F = s_out·h(s_in·ε) + c_lin·ε + c_0 lets the linear part
join L and the scales join E and G, so that one right-hand side costs two small matrix
products, one ufunc and one ABA call. :func:`fused_terms` builds the matrices and the work
buffers once per robot; :class:`~elastic_pin.models.antagonistic.AntagonisticRobot` unpacks them
in ``state_derivative`` and ``dynamics``, and :func:`batch_evaluate` evaluates the same product
for many states at once (a batch of runs, which then calls ABA for all of them).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray

if TYPE_CHECKING:
    from .antagonistic import AntagonisticRobot

__all__ = ["FusedTerms", "batch_evaluate", "fused_terms"]


class FusedTerms(NamedTuple):
    """What the hot calls read, unpacked in one step (cheaper than attribute look-ups).

    Attributes:
        E: The deflection map, ``[ε_α; ε_β] = E x``, shape ``(2n, 6n)``.
        rhs: Buffers and bound products of ``state_derivative``.
        dynamics: Buffers and bound products of ``dynamics`` (the input enters the same
            product, and one extra row sums the work vector: a finiteness check for free).
        E_in: The deflection map with the kernel's input scale, ``s_in·E``, ``(2n, 6n)``.
        H: ẋ before ABA as ``H [x; h(E_in x); 1]``, shape ``(6n, 8n + 1)`` (a batch of runs
            evaluates it for many states at once, :mod:`~elastic_pin.simulation.batch.batch_free`).
        func: The kernel's core h as ``func(z, out)`` on deflections laid out ``(..., 2, n)``,
            or ``None`` when h ≡ 0.
    """

    E: FloatArray
    rhs: tuple[Any, ...]
    dynamics: tuple[Any, ...]
    E_in: FloatArray
    H: FloatArray
    func: Any


def fused_terms(robot: AntagonisticRobot) -> FusedTerms:
    """The fused matrices and work buffers of ``robot`` (see the module docstring)."""
    n = robot.n
    rm, rj = robot.motor_radius, robot.joint_radius
    jm, bm = robot.motor_inertia, robot.motor_damping
    idx = np.arange(n)
    q, dq, al, dal, be, dbe = (slice(i * n, (i + 1) * n) for i in range(6))
    E = np.zeros((2 * n, 6 * n))
    E[idx, idx] = rj
    E[idx, 2 * n + idx] = rm
    E[n + idx, idx] = -rj
    E[n + idx, 4 * n + idx] = rm
    G = np.zeros((6 * n, 2 * n))
    G[n + idx, idx] = -rj
    G[n + idx, n + idx] = rj
    G[3 * n + idx, idx] = -rm / jm[:n]
    G[5 * n + idx, n + idx] = -rm / jm[n:]
    L = np.zeros((6 * n, 6 * n))
    L[q, dq] = np.eye(n)
    L[dq, dq] = -np.diag(robot.link_damping)
    L[al, dal] = np.eye(n)
    L[dal, dal] = -np.diag(bm[:n] / jm[:n])
    L[be, dbe] = np.eye(n)
    L[dbe, dbe] = -np.diag(bm[n:] / jm[n:])
    kernel = robot.spring.force_kernel()

    def flat(v: ArrayLike) -> FloatArray:
        return np.broadcast_to(np.asarray(v, dtype=float), (2, n)).reshape(2 * n).copy()

    s_in, s_out = flat(kernel.scale_in), flat(kernel.scale_out)
    lin, off = flat(kernel.linear), flat(kernel.offset)
    H_x = L + G @ (lin[:, None] * E)
    # Work vector y = [x; h(s_in·E x); 1; u] (6n + 2n + 1 + 2n): ẋ before ABA is
    # H y[:8n+1] in state_derivative (the 1 carries the constant term G c_0) and
    # H_u y in dynamics, where u enters through the same product. The extra last row of
    # H_u sums y: it is non-finite exactly when an entry of x, u or h is (or the sum
    # overflows, a runaway state anyway), a finiteness check for free.
    B = np.zeros((6 * n, 2 * n))
    B[3 * n + idx, idx] = 1.0 / jm[:n]
    B[5 * n + idx, n + idx] = 1.0 / jm[n:]
    H = np.hstack((H_x, G * s_out[None, :], (G @ off)[:, None]))
    H_u = np.vstack((np.hstack((H, B)), np.ones((1, 10 * n + 1))))
    H = np.ascontiguousarray(H)
    H_u = np.ascontiguousarray(H_u)
    E_in = np.ascontiguousarray(s_in[:, None] * E)
    y_full = np.zeros(10 * n + 1)
    y_full[8 * n] = 1.0
    y = y_full[: 8 * n + 1]
    y_x = y_full[: 6 * n]
    y_h2 = y_full[6 * n : 8 * n].reshape(2, n)
    y_u = y_full[8 * n + 1 :]
    z = np.zeros(2 * n)
    z2 = z.reshape(2, n)
    func = kernel.func
    edot = E_in.dot
    model, data = robot.arm.model, robot.arm.data
    return FusedTerms(
        E=E,
        rhs=(n, y_x, edot, z, func, z2, y_h2, H.dot, y, pin.aba, model, data),
        dynamics=(
            n,
            6 * n,
            y_x,
            y_u,
            edot,
            z,
            func,
            z2,
            y_h2,
            H_u.dot,
            y_full,
            pin.aba,
            model,
            data,
        ),
        E_in=E_in,
        H=H,
        func=func,
    )


def batch_evaluate(terms: FusedTerms) -> Callable[[FloatArray, FloatArray, FloatArray], None]:
    """``evaluate(xs, ws, out)``: ẋ before ABA of the states ``xs`` ``(B, 6n)`` under the input
    terms ``ws`` into ``out`` ``(B, 6n)``, as ``H [x; h(E_in x); 1] + w`` per row; the link rows
    hold the joint torque −φ − D q̇ + w that ABA receives
    (:class:`~elastic_pin.models.kinds.BatchDerivative`)."""
    H, E_in, func = terms.H, terms.E_in, terms.func
    n = H.shape[0] // 6
    H_b, E_b = H[None], E_in[None]
    matmul = np.matmul

    def evaluate(xs: FloatArray, ws: FloatArray, out: FloatArray) -> None:
        rows = xs.shape[0]
        y = np.zeros((rows, 8 * n + 1))
        y[:, : 6 * n] = xs
        y[:, 8 * n] = 1.0
        if func is not None:
            z = matmul(E_b, xs[:, :, None])
            func(z.reshape(rows, 2, n), y[:, 6 * n : 8 * n].reshape(rows, 2, n))
        matmul(H_b, y[:, :, None], out=out[:, :, None])
        out += ws

    return evaluate
