"""Certified closed-loop equilibria in a box of joint space: branch and bound with the Krawczyk
operator on interval enclosures of the equilibrium equations F(q) = 0.

The unknowns are the link positions q (θ eliminated by the rest relation Cθ = q + K⁻¹g(q),
Zollo et al. 2005 eqs. 8-9; F in :mod:`.equilibrium_residual`, for the joint-space law and
the Cartesian law on tool position and roll-pitch-yaw components, with constant or on-line
gravity; boxes near the RPY singularity or the ±π wrap of the angles are left undecided,
:mod:`.pose_residual`). F is built from what the law declares (its task components, gains,
targets and gravity mode: :class:`~.laws.DeclaredTaskLaw`) and, before any box is examined,
compared with the law's own torques at points of the box; a law whose output disagrees with
its declaration is refused, as is a batch of laws: one law is certified at a time. A box X is
*excluded* (no equilibrium in it) when 0 ∉ F(X) for the interval enclosure F(X), or
0 ∉ F(c) + F'(X)(X − c) (mean-value form, c the midpoint), or the Krawczyk image misses X.
It holds *exactly one* equilibrium when the Krawczyk operator

    K(X) = c − Y F(c) + (I − Y F'(X))(X − c),    Y ≈ mid(F'(X))⁻¹,

lies in the interior of X (Krawczyk 1969, Moore's uniqueness theorem); the root is then in
K(X) ∩ X. Undecided boxes are bisected along their widest side. A small undecided box is also
tried by ε-inflation: Newton from its centre (floats), then the Krawczyk test on a box around
the Newton point (its ends rounded outward) checked to contain the small box, so that a root
on a bisection face is proven too;
boxes inside a proven root box need no further work (their only equilibrium is that root). The
partition is rigorous in floating point (outward rounding, :mod:`.intervals`); what is not
proven is said: boxes left when ``max_boxes`` is spent, or narrower than ``min_width``, are
reported as undecided with their volume. Stability of each root is *evaluated*, not proven:
the eigenvalues of the closed loop linearized at a floating-point point of the enclosure
(:func:`~.equilibria.closed_loop_eigenvalues`). Everything is on the smooth model: no friction,
no joint stops, no contacts. A root whose enclosure crosses the box boundary is counted and
flagged (it may lie just outside).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, count, positive_scalar
from ..errors import ElasticPinError, InvalidArgument
from ..models.elastic_joint import ElasticJointRobot
from .equilibria import closed_loop_eigenvalues
from .equilibrium_residual import CartesianLawResidual, JointLawResidual, law_residual
from .intervals import Interval, matmul, matvec
from .laws import DeclaredTaskLaw, as_declared_task_law

__all__ = [
    "CertifiedEquilibria",
    "CertifiedRoot",
    "assert_unique_equilibrium",
    "certify_equilibria",
]

_Residual = JointLawResidual | CartesianLawResidual

# Proven boxes with the enclosures of their roots (lower, upper corners of each).
_Proven = list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]]


@dataclass(frozen=True)
class CertifiedRoot:
    """A box proven to contain exactly one closed-loop equilibrium.

    Attributes:
        lower: Lower corner of the enclosure of the equilibrium's q in [rad], ``(n,)``.
        upper: Upper corner, ``(n,)``.
        q: A floating-point point of the enclosure (Newton's), in [rad], ``(n,)``.
        eigenvalues: Of the closed loop linearized at ``q`` (evaluated, not proven), ``(4n,)``.
        stable: All those eigenvalues have negative real part (evaluated, not proven).
        on_boundary: The enclosure crosses the searched box's boundary.
    """

    lower: FloatArray
    upper: FloatArray
    q: FloatArray
    eigenvalues: np.ndarray
    stable: bool
    on_boundary: bool


@dataclass(frozen=True)
class CertifiedEquilibria:
    """What :func:`certify_equilibria` proved about the equilibria in a box.

    Attributes:
        unique: Exactly one equilibrium proven, enclosed inside the box, and the rest of the box
            proven free of any.
        roots: The proven equilibria, each with its enclosure, sorted by distance from q_d.
        undecided_lower: Lower corners of the boxes left undecided [rad], ``(k, n)``.
        undecided_upper: Upper corners, ``(k, n)``.
        undecided_fraction: Their volume over the box's volume.
        boxes: Number of boxes examined.
        excluded: Number of boxes proven free of equilibria.
        seconds: Wall-clock time of the search [s].
    """

    unique: bool
    roots: tuple[CertifiedRoot, ...]
    undecided_lower: FloatArray
    undecided_upper: FloatArray
    undecided_fraction: float
    boxes: int
    excluded: int
    seconds: float

    @property
    def complete(self) -> bool:
        """Whether the whole box is decided (no undecided boxes)."""
        return len(self.undecided_lower) == 0


def _krawczyk(res: _Residual, X: Interval) -> tuple[np.ndarray, np.ndarray, Interval]:
    """Per box: (excluded, unique, K(X)) for boxes ``(B, n)``."""
    n = res.n
    c = X.mid
    F_X, dF = res.enclose(X)
    assert dF is not None
    F_c, _ = res.enclose(Interval.point(c), jacobian=False)
    # Boxes the residual does not enclose (±∞: near the RPY singularity or wrap) stay undecided.
    smooth = np.asarray(
        np.isfinite(dF.lo).all(axis=(-1, -2))
        & np.isfinite(dF.hi).all(axis=(-1, -2))
        & np.isfinite(F_c.lo).all(axis=-1)
        & np.isfinite(F_c.hi).all(axis=-1)
    )
    if not smooth.all():
        s2, s3 = smooth[:, None], smooth[:, None, None]
        F_X = Interval(np.where(s2, F_X.lo, -1.0), np.where(s2, F_X.hi, 1.0))
        F_c = Interval(np.where(s2, F_c.lo, 0.0), np.where(s2, F_c.hi, 0.0))
        dF = Interval(np.where(s3, dF.lo, 0.0), np.where(s3, dF.hi, 0.0))
    M = dF.mid
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(M)
    bad = ~np.isfinite(cond) | (cond > 1e12) | ~smooth
    Y = np.linalg.inv(np.where(bad[:, None, None], np.eye(n), M))
    Y[bad] = 0.0
    Yi = Interval.point(Y)
    d = X - c
    K = (Interval.point(c) - matvec(Yi, F_c)) + matvec(
        Interval.point(np.eye(n)) - matmul(Yi, dF), d
    )
    mean_value = F_c + matvec(dF, d)
    excluded = smooth & (
        (~F_X.contains_zero()).any(axis=-1)
        | (~mean_value.contains_zero()).any(axis=-1)
        | (~K.intersects(X)).any(axis=-1)
    )
    unique = ~excluded & ~bad & K.interior_of(X).all(axis=-1)
    return np.asarray(excluded), np.asarray(unique), K


def _newton(res: _Residual, q0: FloatArray, iters: int = 30) -> FloatArray | None:
    q = q0.copy()
    for _ in range(iters):
        try:
            step = np.linalg.solve(res.jacobian(q), res.value(q))
        except (np.linalg.LinAlgError, ElasticPinError):  # singular, or at the RPY singularity
            return None
        q = q - step
        if not np.all(np.isfinite(q)):
            return None
        if float(np.max(np.abs(step))) < 1e-13 * (1.0 + float(np.max(np.abs(q)))):
            return q
    try:
        return q if float(np.max(np.abs(res.value(q)))) < 1e-9 else None
    except ElasticPinError:
        return None


def certify_equilibria(
    robot: ElasticJointRobot,
    controller: DeclaredTaskLaw,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    max_boxes: int = 200_000,
    min_width: float = 1e-9,
    batch: int = 4096,
) -> CertifiedEquilibria:
    """Partition ``lower ≤ q ≤ upper`` into boxes proven free of equilibria or holding exactly one
    (module docstring: Krawczyk branch and bound, rigorous in floating point).

    Args:
        robot: The elastic-joint robot (a tree of revolute joints).
        controller: A :class:`~elastic_pin.analysis.DeclaredTaskLaw` with constant or on-line
            gravity compensation: joint-space (``control.JointPD``) or Cartesian on tool
            position and roll-pitch-yaw components (``control.CartesianCompliance``; boxes
            whose enclosure may reach pitch = ±π/2 or the ±π wrap stay undecided).
        lower: Box lower corner in [rad], ``(n,)``.
        upper: Box upper corner in [rad], ``(n,)``.
        max_boxes: Budget of boxes examined; what remains is reported undecided.
        min_width: Boxes whose widest side is below this [rad] are not split further.
        batch: Boxes evaluated together (vectorized).

    Returns:
        The :class:`CertifiedEquilibria`.

    Raises:
        InvalidArgument: Naming ``controller``: a batched law, a law without ``task`` and
            ``x_d``, a task outside the certified family, the ``"static"`` gravity mode, or
            declared data that disagree with the law's output at points of the box
            (:func:`~.equilibrium_residual.check_law_output`); or a bad box or option.
    """
    start = time.perf_counter()
    law = as_declared_task_law(controller)
    n = robot.n
    lo = as_vector("lower", lower, n)
    hi = as_vector("upper", upper, n)
    if np.any(lo >= hi):
        raise InvalidArgument(f"`lower` {lo} must be below `upper` {hi}")
    res = law_residual(robot, law, lo, hi)
    budget = count("max_boxes", max_boxes)
    min_w = positive_scalar("min_width", min_width)
    chunk = count("batch", batch)
    inflate_below = 0.05 * float(np.max(hi - lo))
    pending_lo, pending_hi = lo[None, :].copy(), hi[None, :].copy()
    proven: _Proven = []
    undecided_lo: list[FloatArray] = []
    undecided_hi: list[FloatArray] = []
    examined = excluded_count = 0
    while len(pending_lo) and examined < budget:
        take = min(chunk, len(pending_lo), budget - examined)
        X = Interval(pending_lo[:take], pending_hi[:take])
        pending_lo, pending_hi = pending_lo[take:], pending_hi[take:]
        examined += take
        covered = np.zeros(take, dtype=bool)
        for P_lo, P_hi, _, _ in proven:
            covered |= np.all((X.lo >= P_lo) & (X.hi <= P_hi), axis=-1)
        excluded, unique, K = _krawczyk(res, X)
        excluded &= ~covered
        excluded_count += int(excluded.sum())
        unique &= ~covered & ~excluded
        split = ~covered & ~excluded
        for i in np.flatnonzero(unique):
            if not _overlaps_any(X.lo[i], X.hi[i], proven):
                enc_lo = np.maximum(K.lo[i], X.lo[i])
                enc_hi = np.minimum(K.hi[i], X.hi[i])
                proven.append((X.lo[i].copy(), X.hi[i].copy(), enc_lo, enc_hi))
                split[i] = False
        for i in np.flatnonzero(split):
            w = X.hi[i] - X.lo[i]
            if float(w.max()) < inflate_below and _inflate(res, X.lo[i], X.hi[i], proven):
                split[i] = False  # X ⊂ the new proven box: covered
        widths = X.hi[split] - X.lo[split]
        small = widths.max(axis=-1) < min_w if len(widths) else np.zeros(0, dtype=bool)
        s_lo, s_hi = X.lo[split], X.hi[split]
        undecided_lo.extend(s_lo[small])
        undecided_hi.extend(s_hi[small])
        s_lo, s_hi, widths = s_lo[~small], s_hi[~small], widths[~small]
        if len(s_lo):
            axis = np.argmax(widths, axis=-1)
            rows = np.arange(len(s_lo))
            cut = 0.5 * (s_lo[rows, axis] + s_hi[rows, axis])
            left_hi = s_hi.copy()
            left_hi[rows, axis] = cut
            right_lo = s_lo.copy()
            right_lo[rows, axis] = cut
            pending_lo = np.concatenate([pending_lo, s_lo, right_lo])
            pending_hi = np.concatenate([pending_hi, left_hi, s_hi])
    undecided_lo.extend(pending_lo)
    undecided_hi.extend(pending_hi)
    u_lo = np.array(undecided_lo).reshape(-1, n)
    u_hi = np.array(undecided_hi).reshape(-1, n)
    fraction = min(1.0, float(np.sum(np.prod(u_hi - u_lo, axis=-1)) / np.prod(hi - lo)))
    tight = [_tighten(res, enc_lo, enc_hi) for _, _, enc_lo, enc_hi in proven]
    # An ε-inflated box may reach past the searched box: a root enclosed wholly outside it is
    # not one of its equilibria.
    roots = [
        _root(robot, law, res, a, b, lo, hi)
        for a, b in tight
        if np.all(a <= hi) and np.all(b >= lo)
    ]
    roots.sort(key=lambda r: float(np.linalg.norm(r.q - law.q_d)))
    return CertifiedEquilibria(
        unique=len(roots) == 1 and not roots[0].on_boundary and len(u_lo) == 0,
        roots=tuple(roots),
        undecided_lower=u_lo,
        undecided_upper=u_hi,
        undecided_fraction=fraction,
        boxes=examined,
        excluded=excluded_count,
        seconds=time.perf_counter() - start,
    )


def _tighten(
    res: _Residual, lo: FloatArray, hi: FloatArray, steps: int = 40
) -> tuple[FloatArray, FloatArray]:
    """Narrow a root's enclosure by X ← K(X) ∩ X (every root in X lies in K(X))."""
    for _ in range(steps):
        X = Interval(lo[None, :], hi[None, :])
        _, _, K = _krawczyk(res, X)
        new_lo, new_hi = np.maximum(K.lo[0], lo), np.minimum(K.hi[0], hi)
        if not np.all(new_lo <= new_hi) or np.max(hi - lo) - np.max(new_hi - new_lo) <= 0.0:
            break
        lo, hi = new_lo, new_hi
    return lo, hi


def _overlaps_any(
    lo: FloatArray,
    hi: FloatArray,
    proven: _Proven,
) -> bool:
    """Whether the box's interior meets a proven box (a shared face is no overlap: a proven
    root lies in its box's interior)."""
    return any(bool(np.all((lo < P_hi) & (P_lo < hi))) for P_lo, P_hi, _, _ in proven)


def _inflate(
    res: _Residual,
    lo: FloatArray,
    hi: FloatArray,
    proven: _Proven,
) -> bool:
    """ε-inflation: prove a root in a box around Newton's point that contains [lo, hi].

    P = [z − w, z + w] with w = hi − lo, its ends rounded outward (one ulp each way), and
    checked to contain [lo, hi]: the caller drops [lo, hi] as covered by P.
    """
    z = _newton(res, 0.5 * (lo + hi))
    if z is None or not np.all((z >= lo) & (z <= hi)):
        return False
    w = hi - lo
    P_lo = np.nextafter(z - w, -np.inf)
    P_hi = np.nextafter(z + w, np.inf)
    if not np.all((P_lo <= lo) & (hi <= P_hi)):
        return False
    P = Interval(P_lo[None, :], P_hi[None, :])
    _, unique, K = _krawczyk(res, P)
    if not bool(unique[0]) or _overlaps_any(P.lo[0], P.hi[0], proven):
        return False
    proven.append(
        (
            P.lo[0].copy(),
            P.hi[0].copy(),
            np.maximum(K.lo[0], P.lo[0]),
            np.minimum(K.hi[0], P.hi[0]),
        )
    )
    return True


def _root(
    robot: ElasticJointRobot,
    law: DeclaredTaskLaw,
    res: _Residual,
    enc_lo: FloatArray,
    enc_hi: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
) -> CertifiedRoot:
    z = _newton(res, 0.5 * (enc_lo + enc_hi))
    if z is None or not np.all((z >= enc_lo) & (z <= enc_hi)):
        z = 0.5 * (enc_lo + enc_hi)
    n = robot.n
    zero = np.zeros(n)
    x = robot.state(z, zero, robot.rest_motor_position(z), zero)
    eig = closed_loop_eigenvalues(robot, law, x, float(law.t_end))
    return CertifiedRoot(
        lower=enc_lo,
        upper=enc_hi,
        q=z,
        eigenvalues=eig,
        stable=bool(np.max(eig.real) < 0.0),
        on_boundary=bool(np.any(enc_lo < lo) or np.any(enc_hi > hi)),
    )


def assert_unique_equilibrium(
    robot: ElasticJointRobot,
    controller: DeclaredTaskLaw,
    lower: ArrayLike,
    upper: ArrayLike,
    **options: float,
) -> CertifiedEquilibria:
    """Pass when :func:`certify_equilibria` proves exactly one equilibrium in the box (for tests).

    Args:
        robot: The elastic-joint robot.
        controller: A :class:`~elastic_pin.analysis.DeclaredTaskLaw` (as
            :func:`certify_equilibria` takes it).
        lower: Box lower corner in [rad], ``(n,)``.
        upper: Box upper corner in [rad], ``(n,)``.
        **options: Passed to :func:`certify_equilibria` (``max_boxes``, ``min_width``).

    Returns:
        The result, when it proves uniqueness.

    Raises:
        AssertionError: With the enclosures found, or the undecided boxes, when it does not.
    """
    result = certify_equilibria(robot, controller, lower, upper, **options)  # type: ignore[arg-type]
    if result.unique:
        return result
    lines = [f"{len(result.roots)} equilibria proven in the box:"]
    lines += [
        f"  q ∈ [{np.array2string(r.lower, precision=6)}, {np.array2string(r.upper, precision=6)}]"
        f" ({'stable' if r.stable else 'unstable'}, evaluated)"
        for r in result.roots
    ]
    k = len(result.undecided_lower)
    if k:
        lines.append(
            f"{k} undecided boxes ({100 * result.undecided_fraction:.3g} % of the volume), e.g.:"
        )
        lines += [
            f"  [{np.array2string(a, precision=4)}, {np.array2string(b, precision=4)}]"
            for a, b in zip(result.undecided_lower[:5], result.undecided_upper[:5], strict=True)
        ]
    raise AssertionError("\n".join(lines))
