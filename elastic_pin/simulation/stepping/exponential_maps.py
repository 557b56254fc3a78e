"""The linear maps of one exponential Runge-Kutta step, for one plant or for many at once.

The schemes of :mod:`~elastic_pin.simulation.stepping.exponential` (Hochbruck and Ostermann's five
stages, Krogstad's four) applied to ẋ = A x + g(x), g(x) = w_A + E a(x), are linear in
z = [x, w, a₁, .., a_s] but for the link accelerations a(X_i) that ABA returns:
:func:`exponential_maps` gives each stage's ABA arguments [q_i; q̇_i; τ_i] and the step's end
state as matrices of z. They are built from the φ-functions of ½hA (:func:`phi_functions`,
scaling and squaring) and those of hA (doubling, φ_k(2Z) = 2⁻ᵏ (φ₀(Z) φ_k(Z) +
Σ_{j=1..k} φ_j(Z)/(k − j)!)). Every step works on a stack of plants (a leading axis):
a batch whose members carry their own drive constants
(:func:`~elastic_pin.simulation.batch.runs.simulate_batch`) builds all its maps in stacked NumPy
calls (:func:`exponential_maps_many`). NumPy evaluates a stacked product as the product of
each pair of matrices, so a member's maps are its single run's, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from ..._validation import FloatArray
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot

__all__ = ["SCHEMES", "exponential_maps", "exponential_maps_many", "phi_functions"]

#: The stage nodes c_i of each scheme (one ABA call per stage).
SCHEMES: dict[str, tuple[float, ...]] = {
    "hochbruck-ostermann": (0.0, 0.5, 0.5, 1.0, 0.5),
    "krogstad": (0.0, 0.5, 0.5, 1.0),
}

#: Step maps: the stage maps and the end-state map.
Maps = tuple[list[FloatArray], FloatArray]


def phi_functions(Z: FloatArray, order: int = 3) -> list[FloatArray]:
    """[φ₀(Z), .., φ_order(Z)], φ₀ = e^Z and φ_k(Z) = ∫₀¹ e^{(1−s)Z} s^{k−1}/(k−1)! ds.

    Scaling and squaring on matrices of Z's own size (Skaflestad, Wright, Appl. Numer. Math. 59
    (2009)): Z is balanced by a diagonal similarity (``scipy.linalg.matrix_balance``), scaled by
    2⁻ˢ to a 1-norm ≤ ½, φ_order of the scaled matrix summed as its Taylor series to 1e-17
    (the lower φ-functions from φ_k = I/k! + Y φ_{k+1}), and the scaling undone by s doublings
    φ_k(2Y) = 2⁻ᵏ (φ₀(Y) φ_k(Y) + Σ_{j=1..k} φ_j(Y)/(k − j)!). The same numbers (to 1e-14) as
    the first block row of ``scipy.linalg.expm`` of the block matrix with Z in the corner and
    identities on the upper diagonal, without its (order + 1)-fold size, whose products a
    threaded BLAS makes slow on a loaded machine.

    Args:
        Z: Square matrix, shape ``(m, m)``, or a stack of them ``(B, m, m)`` (each matrix
            gets its own scaling, and the numbers it gets alone).
        order: Highest φ-function wanted.

    Returns:
        ``order + 1`` arrays of Z's shape.
    """
    Z = np.asarray(Z, dtype=float)
    stack = Z if Z.ndim == 3 else Z[None]
    size, m = stack.shape[0], stack.shape[-1]
    balanced = [scipy.linalg.matrix_balance(Zi, permute=False, separate=True) for Zi in stack]
    Zb = np.array([b for b, _ in balanced]).reshape(stack.shape)
    scale = np.array([sc for _, (sc, _) in balanced]).reshape(size, m)
    plans = [_scaling(Zi, order) for Zi in Zb]
    out = np.empty((order + 1, size, m, m))
    for plan in set(plans):
        rows = [i for i, p in enumerate(plans) if p == plan]
        phis = _scaled_phis(Zb[rows], order, *plan)
        for k, P in enumerate(phis):
            out[k, rows] = scale[rows, :, None] * P / scale[rows, None, :]
    return list(out) if Z.ndim == 3 else [P[0] for P in out]


def _scaling(Zb: FloatArray, order: int) -> tuple[int, int]:
    """(squarings, Taylor terms) of a balanced matrix."""
    m = Zb.shape[0]
    norm = float(np.abs(Zb).sum(axis=0).max()) if m else 0.0
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    y = float(np.abs(Zb / 2.0**squarings).sum(axis=0).max()) if m else 0.0
    terms = 1
    while y**terms / math.factorial(terms + order) > 1e-17 * 1e-3 and terms < 40:
        terms += 1
    return squarings, terms


def _scaled_phis(Zb: FloatArray, order: int, squarings: int, terms: int) -> list[FloatArray]:
    """The φ-functions of a stack of balanced matrices that share their scaling."""
    eye = np.eye(Zb.shape[-1])
    Y = Zb / 2.0**squarings
    top = np.broadcast_to(eye / math.factorial(terms + order), Y.shape)
    for j in range(terms - 1, -1, -1):  # Horner: Σ_j Y^j/(j + order)!
        top = eye / math.factorial(j + order) + Y @ top
    phis = [top]
    for k in range(order - 1, -1, -1):
        phis.insert(0, eye / math.factorial(k) + Y @ phis[0])
    for _ in range(squarings):
        doubled = [phis[0] @ phis[0]]
        for k in range(1, order + 1):
            total = phis[0] @ phis[k]
            for j in range(1, k + 1):
                total = total + phis[j] / math.factorial(k - j)
            doubled.append(total / 2.0**k)
        phis = doubled
    return phis


def _coefficients(
    A: FloatArray, h: float, scheme: str
) -> tuple[list[FloatArray], dict[tuple[int, int], FloatArray], list[FloatArray | None]]:
    """e^{c_i hA}, the a_ij and the b_i of ``scheme`` (module docstring of
    :mod:`~elastic_pin.simulation.stepping.exponential`) for a stack ``A`` ``(B, m, m)``.

    The φ-functions of ½hA (:func:`phi_functions`); those of hA follow from the doubling
    relation φ_k(2Z) = 2⁻ᵏ (φ₀(Z) φ_k(Z) + Σ_{j=1..k} φ_j(Z)/(k − j)!).
    """
    ph = phi_functions(0.5 * h * A)
    p = [ph[0] @ ph[0]]
    for k in range(1, 4):
        total = ph[0] @ ph[k]
        for j in range(1, k + 1):
            total = total + ph[j] / math.factorial(k - j)
        p.append(total / 2.0**k)
    a: dict[tuple[int, int], FloatArray] = {
        (1, 0): 0.5 * ph[1],
        (2, 0): 0.5 * ph[1] - ph[2],
        (2, 1): ph[2],
        (3, 0): p[1] - 2.0 * p[2],
    }
    b1, b4 = p[1] - 3.0 * p[2] + 4.0 * p[3], -p[2] + 4.0 * p[3]
    b: list[FloatArray | None]
    if scheme == "krogstad":
        a[3, 2] = 2.0 * p[2]
        b23 = 2.0 * p[2] - 4.0 * p[3]
        b = [b1, b23, b23, b4]
    else:
        a[3, 1] = a[3, 2] = p[2]
        a52 = 0.5 * ph[2] - p[3] + 0.25 * p[2] - 0.5 * ph[3]
        a54 = 0.25 * ph[2] - a52
        a.update({(4, 0): 0.5 * ph[1] - 2.0 * a52 - a54, (4, 1): a52, (4, 2): a52, (4, 3): a54})
        b = [b1, None, None, b4, 4.0 * p[2] - 8.0 * p[3]]
    eye = np.broadcast_to(np.eye(A.shape[-1]), A.shape)
    flows = [eye if c == 0.0 else (ph[0] if c == 0.5 else p[0]) for c in SCHEMES[scheme]]
    return flows, a, b


def scheme_stages(scheme: str) -> int:
    """The number of stages of ``scheme``, or :class:`~elastic_pin.errors.InvalidArgument`."""
    if scheme not in SCHEMES:
        raise InvalidArgument(f"`scheme` must be one of {sorted(SCHEMES)}, got {scheme!r}")
    return len(SCHEMES[scheme])


def _split_part(L: FloatArray, n: int, A: FloatArray | None) -> FloatArray:
    """A: ``L`` with its q̈ rows zeroed, or the given ``A`` once checked against ``L``."""
    v = slice(n, 2 * n)
    L_k = L.copy()
    L_k[..., v, :] = 0.0
    if A is None:
        return L_k
    A = np.asarray(A, dtype=float)
    nx = L.shape[-1]
    if A.shape != (nx, nx) or not np.array_equal(np.delete(A, v, axis=0), np.delete(L, v, axis=0)):
        raise InvalidArgument(
            f"`A` must be shape ({nx}, {nx}) and equal `L` outside the q̈ rows, got {A.shape}"
        )
    return A


def state_maps_stacked(
    n: int, L: FloatArray, h: float, A: FloatArray, scheme: str
) -> tuple[list[FloatArray], FloatArray]:
    """Each stage's state X_i and the end state as maps of z = [x, w, a₁, .., a_s] for a stack
    of plants: ``L`` and ``A`` ``(B, nx, nx)``; arrays ``(B, nx, 2nx + s·n)``."""
    nx = L.shape[-1]
    v = slice(n, 2 * n)
    s = scheme_stages(scheme)
    dz = 2 * nx + s * n
    L_k = L.copy()
    L_k[:, v] = 0.0
    flows, a, b = _coefficients(A, h, scheme)
    X = np.zeros((nx, dz))
    X[:, :nx] = np.eye(nx)
    w_A = np.zeros((nx, dz))
    w_A[:, nx : 2 * nx] = np.eye(nx)
    w_A[v] = 0.0
    # g(X) = w_A + E a(X) − (A − L_k) X: the q̈ rows of A that are not ABA's come off again.
    D = A - L_k
    states: list[FloatArray] = []
    gs: list[FloatArray] = []
    for i in range(s):
        Xi = flows[i] @ X
        for j in range(i):
            if (i, j) in a:  # Krogstad's a₄₂ = 0
                Xi = Xi + h * (a[i, j] @ gs[j])
        states.append(Xi)
        g = w_A - D @ Xi
        g[:, v, 2 * nx + i * n : 2 * nx + (i + 1) * n] += np.eye(n)
        gs.append(g)
    end = flows[3] @ X  # c₄ = 1 in both schemes: e^{hA}
    for bi, g in zip(b, gs, strict=True):
        if bi is not None:
            end = end + h * (bi @ g)
    return states, np.ascontiguousarray(end)


def _stage_maps_stacked(
    n: int, L: FloatArray, states: list[FloatArray], end: FloatArray
) -> list[FloatArray]:
    """The stage maps [q_i; q̇_i; τ_i] of a stack of plants from their stage states."""
    nx = L.shape[-1]
    v = slice(n, 2 * n)
    w_v = np.zeros((n, end.shape[-1]))
    w_v[:, nx + n : nx + 2 * n] = np.eye(n)
    return [
        np.ascontiguousarray(np.concatenate((Xi[:, :n], Xi[:, v], L[:, v] @ Xi + w_v), axis=1))
        for Xi in states
    ]


def _key(L: FloatArray, h: float, A: FloatArray | None, scheme: str) -> tuple[object, ...]:
    return (L.shape, L.tobytes(), float(h), None if A is None else np.asarray(A).tobytes(), scheme)


def _keep(store: dict[tuple[object, ...], Maps], key: tuple[object, ...], maps: Maps) -> Maps:
    """``maps`` kept (read-only) in ``store`` for the last 64 plants."""
    for X in (*maps[0], maps[1]):
        X.setflags(write=False)
    if len(store) >= 64:
        store.pop(next(iter(store)))
    store[key] = maps
    return maps


_STATES: dict[tuple[object, ...], Maps] = {}
_MAPS: dict[tuple[object, ...], Maps] = {}


def state_maps(
    robot: ActuatedRobot, L: FloatArray, h: float, A: FloatArray | None, scheme: str
) -> Maps:
    """One plant's stage states and end state as maps of z (:func:`state_maps_stacked`),
    kept for the last plants, so that many runs of one robot compute them once."""
    key = _key(L, h, A, scheme)
    kept = _STATES.get(key)
    if kept is None:
        states, end = state_maps_stacked(
            robot.n, L[None], h, _split_part(L, robot.n, A)[None], scheme
        )
        kept = _keep(_STATES, key, ([X[0] for X in states], end[0]))
    return kept


def exponential_maps(
    robot: ActuatedRobot,
    L: FloatArray,
    h: float,
    A: FloatArray | None = None,
    scheme: str = "hochbruck-ostermann",
) -> Maps:
    """The linear maps of one exponential Runge-Kutta step of size h of ẋ = L x + w.

    The counterpart of :func:`~elastic_pin.simulation.stepping.integrators.fused_maps` for the
    scheme of :mod:`~elastic_pin.simulation.stepping.exponential`: with z = [x, w, a₁, .., a_s] (x
    the state at the step's start, w the input term ``robot.input_term(u)``, a_i the q̈ that
    ``pin.aba`` returns for stage i), stage i's ABA arguments are ``[q_i; q̇_i; τ_i] =
    stage_maps[i] @ z`` (it reads only the a_j of the stages before it) and the step's end state is
    ``end @ z``.

    Args:
        robot: The plant (``robot.n`` links, ``robot.nx`` states).
        L: ``robot.linear_part()``.
        h: The step [s].
        A: The linear part integrated exactly: ``None`` for L with its q̈ rows zeroed (the
            method of :class:`~elastic_pin.simulation.stepping.exponential.Exponential`), or any
            matrix equal to L outside the q̈ rows (e.g. with q̈ rows M(q₀)⁻¹L[q̈ rows], the springs
            on the links at a fixed inertia; the rest of ABA's q̈ is then the nonlinear term).
        scheme: ``"hochbruck-ostermann"`` (s = 5 stages) or ``"krogstad"`` (s = 4).

    Returns:
        The s stage maps, each shape ``(3n, 2nx + s·n)``, and the end-state map
        ``(nx, 2nx + s·n)``.

    Raises:
        InvalidArgument: ``A`` has the wrong shape or differs from ``L`` outside the q̈ rows,
            or ``scheme`` is unknown.
    """
    key = _key(L, h, A, scheme)
    kept = _MAPS.get(key)
    if kept is None:
        states, end = state_maps(robot, L, h, A, scheme)
        stages = _stage_maps_stacked(robot.n, L[None], [X[None] for X in states], end[None])
        kept = _keep(_MAPS, key, ([G[0] for G in stages], end.copy()))
    return kept


def exponential_maps_many(
    robots: Sequence[ActuatedRobot], h: float, scheme: str = "hochbruck-ostermann"
) -> list[Maps]:
    """:func:`exponential_maps` of each robot's ``linear_part()`` (elastic joints, one
    ``n``), step h: those not kept already in one stacked computation, the same numbers."""
    Ls = []
    for r in robots:
        L = r.linear_part()
        if L is None:
            raise InvalidArgument(f"{r.name!r} has no linear part (not an elastic-joint robot)")
        Ls.append(L)
    keys = [_key(L, h, None, scheme) for L in Ls]
    found = {k: _MAPS[k] for k in keys if k in _MAPS}
    first: dict[tuple[object, ...], int] = {}
    for i, k in enumerate(keys):
        if k not in found:
            first.setdefault(k, i)
    if first:
        n = robots[0].n
        L = np.array([Ls[i] for i in first.values()])
        states, end = state_maps_stacked(n, L, h, _split_part(L, n, None), scheme)
        stages = _stage_maps_stacked(n, L, states, end)
        for j, k in enumerate(first):
            found[k] = _keep(_MAPS, k, ([G[j].copy() for G in stages], end[j].copy()))
    return [found[k] for k in keys]
