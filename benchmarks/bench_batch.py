"""Many runs of Dexter: simulated seconds per wall second for simulate, simulate_batch and sweep.

Run from the repository root::

    python benchmarks/bench_batch.py            # full run (a few minutes)
    python benchmarks/bench_batch.py --quick    # CI smoke run (under a minute)
    python benchmarks/bench_batch.py --json out.json

One table, all rows measured in the same run, in rounds whose order rotates (the machine is
shared): Dexter under a joint-space PD law (``JointPD``, constant gravity compensation, one
target per member) sampled at 1 kHz, as ``ep.simulate`` (one run at a time), as
``ep.simulate_batch`` with B = 1, 16, 256, 1024 members (a ``ControllerBatch`` of the members'
laws, the default threads), with 256 members of their own joint stiffnesses (±20 %, a parameter
spread: every member has its own stage maps), and as ``ep.sweep`` over 2 local worker processes
(each point one ``simulate`` run). "Dexter-s/s" is members × simulated time / wall time. Beside
it, per integrator, the cost of one right-hand side per member inside the batch (its
free-motion pass over B = 256 members divided by the member right-hand sides it evaluates)
against the per-state cost of ``pin.abaInParallel`` over the same 256 states and threads, and
the accuracy: the largest link-position error after 1 s of Dexter's free motion from its start
pose against the adaptive DOP853 reference (rtol 1e-10), the measure of the README's accuracy
table.

A second table compares model kinds on the two-link arm, B = 256 members held at rest near the
start pose (a batched holding-torque law, RK4, no stops), members × simulated time / wall time:
the bundled elastic joints (the batch's stage-map path), the bundled antagonistic joints (the
fused right-hand side with one parallel ABA call per stage, "link torques"), a kind defined
outside the package (tests/test_new_model_kind.py: a cubic spring declaring its batched
right-hand side, the same "link torques" path) and that kind on the contract's general form
(one ``state_derivative`` call per member and stage, "members"). The new kind runs at the
fast path's cost when its throughput is at least half the bundled antagonistic kind's.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep
from elastic_pin import control
from elastic_pin.simulation.batch.batch_free import FreePass
from elastic_pin.simulation.batch.batch_run import _stage_maps
from elastic_pin.simulation.batch.runs import default_threads

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import meta, parse_args, rotated, stats, write_json

sys.path.insert(1, str(Path(__file__).resolve().parents[1] / "tests"))
try:  # the kind defined outside the package, as its test defines it
    from test_new_model_kind import CubicSpringRobot
except ImportError:  # a release before model kinds declared a batched form
    CubicSpringRobot = None

ROBOT = "dexter"
DT_CONTROL = 1e-3
SIZES = (1, 16, 256, 1024)
#: Targets on the 2-core machine: Dexter-seconds per wall-second for B = 256 with JointPD at
#: 1 kHz, and the per-member right-hand side against abaInParallel's per-state cost.
TARGET_THROUGHPUT = 100.0
TARGET_RHS_RATIO = 1.5
#: pin.abaInParallel's cost per Dexter state on 2 threads when the targets were set [µs]; this
#: machine measured 1.24 to 1.86 µs within one day.
ISSUE_ABA_US = 1.0
#: A kind defined outside the package on its declared batched form: at least this fraction of
#: the bundled antagonistic kind's throughput (the same path; generous, the machine is shared).
TARGET_NEW_KIND_RATIO = 0.5
#: Accuracy not worse than today's default: link error after 1 s of free motion [rad].
ACCURACY_BOUND = 2.9e-4
DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "batch.json"


def _methods() -> dict[str, Any]:
    """The integrators compared: RK4 at its default (5 steps per 1 ms period on Dexter), the
    exponential method at its default step ratio 0.8 (3 steps) and at 2.5 (one step)."""
    return {
        "rk4": ep.RK4(),
        "exp 0.8": ep.Exponential(),
        "exp 2.5": ep.Exponential(step_ratio=2.5),
    }


def _setup(size: int, seed: int = 7) -> tuple[ep.ElasticJointRobot, np.ndarray, list[Any]]:
    """Dexter, B start states near the start pose, and each member's JointPD law."""
    robot = ep.load_robot(ROBOT)
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = np.asarray(ep.robot_spec(ROBOT).start_configuration, dtype=float)
    rng = np.random.default_rng(seed)
    n = robot.n
    x0 = np.array([robot.rest_state(q0 + 0.05 * rng.standard_normal(n)) for _ in range(size)])
    laws = [
        control.JointPD(
            robot, q0 + 0.1 * rng.standard_normal(n), np.full(n, 400.0), np.full(n, 20.0)
        )
        for _ in range(size)
    ]
    return robot, x0, laws


def _batched(laws: list[Any]) -> Any:
    return control.ControllerBatch(laws) if hasattr(control, "ControllerBatch") else laws


def sweep_point(seed: int, t_final: float, method: str) -> dict[str, float]:
    """One point of the sweep row: one Dexter run under its JointPD law (module level, so
    that worker processes can import it)."""
    robot, x0, laws = _setup(1, seed)
    result = ep.simulate(robot, laws[0], x0[0], t_final, DT_CONTROL, method=_methods()[method])
    return {"final_error": float(np.abs(result.q[-1] - laws[0].q_d).max())}


def _time(fn: Any) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def bench_throughput(method: str, t_short: float, t_single: float, rounds: int) -> list[dict]:
    """Dexter-s/s of every runner, rounds interleaved."""
    integrator = _methods()[method]
    cases: dict[str, Any] = {}
    robot, x0, laws = _setup(1)
    cases["simulate"] = (
        1,
        t_single,
        lambda: ep.simulate(robot, laws[0], x0[0], t_single, DT_CONTROL, method=integrator),
    )
    for size in SIZES:
        r, xs, ls = _setup(size)
        t_final = t_single if size <= 256 else t_short
        batch = _batched(ls)
        cases[f"simulate_batch B={size}"] = (
            size,
            t_final,
            lambda r=r, xs=xs, batch=batch, t_final=t_final: ep.simulate_batch(
                r, batch, xs, t_final, DT_CONTROL, method=integrator
            ),
        )
    # Parameter spreads: 256 members with their own joint stiffnesses (±20 %), so that every
    # member has its own stage maps.
    r, xs, ls = _setup(256)
    spread = np.random.default_rng(3).uniform(0.8, 1.2, (256, r.n))
    variants = ep.robot_variants(r, stiffness=r.joint_stiffness * spread)
    own = _batched(
        [
            control.JointPD(v, law.q_d, law.K_P, law.K_D)
            for v, law in zip(variants, ls, strict=True)
        ]
    )
    cases["simulate_batch B=256, own K"] = (
        256,
        t_single,
        lambda: ep.simulate_batch(variants, own, xs, t_single, DT_CONTROL, method=integrator),
    )
    sweep = getattr(ep, "sweep", None)
    points = 16
    if sweep is not None:
        cases["sweep, 2 local workers"] = (
            points,
            t_single,
            lambda: sweep(
                sweep_point,
                {"seed": list(range(points)), "t_final": [t_single], "method": [method]},
                workers=2,
                progress=False,
            ),
        )
    walls: dict[str, list[float]] = {name: [] for name in cases}
    for k in range(rounds):
        for name in rotated(list(cases), k):
            walls[name].append(_time(cases[name][2]))
    rows = []
    for name, (size, t_final, _) in cases.items():
        wall = statistics.median(walls[name])
        rows.append(
            {
                "runner": name,
                "members": size,
                "method": method,
                "simulated_s_per_member": t_final,
                "wall_s": stats(walls[name]),
                "dexter_s_per_wall_s": size * t_final / wall,
            }
        )
    return rows


def bench_rhs(method: str, size: int, rounds: int, calls: int) -> dict[str, Any]:
    """Per-member right-hand side in the batch's free pass against abaInParallel per state."""
    robot, x0, _ = _setup(size)
    threads = default_threads()
    integrator = _methods()[method]
    step = integrator.stepper(ep.simulation.Plant(robot, x0[0], DT_CONTROL))[1]
    free = FreePass(
        [robot] * size, [step] * size, DT_CONTROL, threads, maps=_stage_maps(integrator)
    )
    w = np.array([robot.input_term(robot.rest_torque(x[: robot.n])) for x in x0])
    rhs_per_period = free.stages * int(free.substeps[0])
    n = robot.n
    q = np.asfortranarray(x0[:, :n].T)
    v = np.asfortranarray(x0[:, n : 2 * n].T)
    tau = np.asfortranarray(np.ones((n, size)))
    acc = np.zeros((n, size), order="F")
    pool = pin.ModelPool(robot.arm.model, threads)

    def batch_pass() -> None:
        for _ in range(calls):
            free.run(x0, w)

    def parallel_aba() -> None:
        for _ in range(calls * rhs_per_period):
            pin.abaInParallel(threads, pool, q, v, tau, acc)

    from threadpoolctl import threadpool_limits

    per_rhs, per_state = [], []
    with threadpool_limits(limits=1, user_api="blas"):
        for k in range(rounds):
            for name in rotated(["batch", "aba"], k):
                if name == "batch":
                    per_rhs.append(1e6 * _time(batch_pass) / (calls * rhs_per_period * size))
                else:
                    per_state.append(1e6 * _time(parallel_aba) / (calls * rhs_per_period * size))
    ratio = statistics.median(a / b for a, b in zip(per_rhs, per_state, strict=True))
    return {
        "method": method,
        "members": size,
        "threads": threads,
        "rhs_per_period": rhs_per_period,
        "batch_us_per_member_rhs": stats(per_rhs),
        "aba_in_parallel_us_per_state": stats(per_state),
        "ratio": ratio,
        "meets_target": ratio <= TARGET_RHS_RATIO,
    }


class Hold:
    """A batched law returning each member's constant holding torque, ``(B, nu)``."""

    batched = True

    def __init__(self, torques: np.ndarray) -> None:
        self.torques = torques
        self.size = len(torques)

    def __call__(self, t: float, measurement: ep.Measurement) -> np.ndarray:
        return self.torques

    def reset(self) -> None:
        pass


def _cubic_rest(robot: Any, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cubic-spring kind at rest at q: k δ + c δ³ = −g(q) (Newton), θ = q − δ, u = g(q)."""
    g = robot.arm.gravity(q)
    d = -g / robot.k
    for _ in range(50):
        d = d - ((robot.k + robot.c * d * d) * d + g) / (robot.k + 3.0 * robot.c * d * d)
    n = robot.n
    x = np.zeros(robot.nx)
    x[:n], x[2 * n : 3 * n] = q, q - d
    return x, g


def _kind_cases(size: int, seed: int = 11) -> dict[str, tuple[Any, np.ndarray, np.ndarray]]:
    """Robot, start states at rest and holding torques of each kind on the two-link arm."""
    q0 = np.asarray(ep.robot_spec("two_link").start_configuration, dtype=float)
    poses = q0 + 0.05 * np.random.default_rng(seed).standard_normal((size, 2))
    cases: dict[str, tuple[Any, np.ndarray, np.ndarray]] = {}
    elastic = ep.load_robot("two_link")
    x = np.array([elastic.rest_state(q) for q in poses])
    cases["ElasticJointRobot"] = (elastic, x, np.array([elastic.rest_torque(q) for q in poses]))
    vsa = ep.load_robot("two_link_vsa")
    s0 = ep.robot_spec("two_link_vsa").start_stiffness
    x = np.array([vsa.rest_state(q, s0) for q in poses])
    cases["AntagonisticRobot"] = (vsa, x, np.array([vsa.rest_torque(q, s0) for q in poses]))
    if CubicSpringRobot is not None:
        from elastic_pin.models import ModelKind

        class GeneralForm(CubicSpringRobot):  # type: ignore[misc, valid-type]
            """The new kind on the contract's general batched form (member by member)."""

            def batch_derivative(self) -> Any:
                return ModelKind.batch_derivative(self)

        for name, kind in (("CubicSpringRobot", CubicSpringRobot), ("general form", GeneralForm)):
            robot = kind(ep.load_arm("two_link"), [400.0, 250.0], 3000.0, 0.05)
            rest = [_cubic_rest(robot, q) for q in poses]
            cases[name] = (robot, np.array([r[0] for r in rest]), np.array([r[1] for r in rest]))
    return cases


def bench_kinds(size: int, t_final: float, rounds: int) -> list[dict[str, Any]]:
    """Members × simulated s per wall s of each model kind on the two-link arm."""
    cases = _kind_cases(size)
    walls: dict[str, list[float]] = {name: [] for name in cases}
    paths = {}
    for name, (robot, x0, _) in cases.items():
        step = ep.RK4().stepper(ep.simulation.Plant(robot, x0[0], DT_CONTROL))[1]
        paths[name] = getattr(FreePass([robot], [step], DT_CONTROL, 1), "path", "?")

    def run(name: str) -> None:
        robot, x0, hold = cases[name]
        ep.simulate_batch(robot, Hold(hold), x0, t_final, DT_CONTROL, joint_limits="ignore")

    for k in range(rounds):
        for name in rotated(list(cases), k):
            walls[name].append(_time(lambda name=name: run(name)))
    return [
        {
            "kind": name,
            "path": paths[name],
            "members": size,
            "simulated_s_per_member": t_final,
            "wall_s": stats(walls[name]),
            "member_s_per_wall_s": size * t_final / min(walls[name]),
        }
        for name in cases
    ]


def bench_accuracy(methods: dict[str, Any]) -> dict[str, float]:
    """Largest link error after 1 s of Dexter's free motion, batch member against DOP853."""
    robot = ep.load_robot(ROBOT)
    x0 = robot.rest_state(ep.robot_spec(ROBOT).start_configuration)  # type: ignore[attr-defined]
    reference = ep.simulate(
        robot, None, x0, 1.0, DT_CONTROL, method="adaptive", joint_limits="ignore"
    ).q[-1]
    out = {}
    for name, integrator in methods.items():
        batch = ep.simulate_batch(
            robot, None, x0[None, :], 1.0, DT_CONTROL, method=integrator, joint_limits="ignore"
        )
        out[name] = float(np.abs(batch[0].q[-1] - reference).max())
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    if args.quick:
        t_short, t_single, rounds, calls = 0.02, 0.05, 1, 5
    else:
        t_short, t_single, rounds, calls = 0.2, 1.0, 3, 50
    methods = _methods()
    accuracy = bench_accuracy(methods)
    rows = [row for name in methods for row in bench_throughput(name, t_short, t_single, rounds)]
    rhs = [bench_rhs(name, 256, rounds, calls) for name in methods]
    kinds = bench_kinds(256, t_single, max(rounds, 3))
    info = meta(args.quick, threads=default_threads(), dt_control=DT_CONTROL)
    load = info["loadavg_start"]
    print(
        f"elastic-pin {info['elastic_pin']}, pinocchio {info['pinocchio']}; "
        f"{info['cpu_count']} CPUs, {info['threads']} threads, load "
        f"{'n/a' if load is None else f'{load[0]:.2f}'}{'  [--quick]' if args.quick else ''}"
    )
    print()
    print("Dexter under JointPD at 1 kHz: Dexter-seconds simulated per wall-second")
    head = (
        f"{'runner':<28} {'method':<12} {'B':>5} {'T [s]':>6} {'wall [s]':>9} {'Dexter-s/s':>11}"
    )
    print(head)
    print("-" * len(head))
    for row in rows:
        mark = ""
        if row["runner"] == "simulate_batch B=256":
            ok = row["dexter_s_per_wall_s"] >= TARGET_THROUGHPUT
            mark = f"  target >= {TARGET_THROUGHPUT:.0f}: {'ok' if ok else 'MISSED'}"
        print(
            f"{row['runner']:<28} {row['method']:<12} {row['members']:>5} "
            f"{row['simulated_s_per_member']:>6.2f} {row['wall_s']['median']:>9.3f} "
            f"{row['dexter_s_per_wall_s']:>11.1f}{mark}"
        )
    print()
    print("Per-member right-hand side in the batch (B = 256) against pin.abaInParallel per state")
    for r in rhs:
        print(
            f"  {r['method']:<12} {r['batch_us_per_member_rhs']['median']:.2f} µs vs "
            f"{r['aba_in_parallel_us_per_state']['median']:.2f} µs ({r['threads']} threads): "
            f"{r['ratio']:.2f}x, target <= {TARGET_RHS_RATIO}x "
            f"{'ok' if r['meets_target'] else 'MISSED'}"
        )
    print()
    print("Model kinds on the two-link arm, B = 256 held at rest, RK4 (best of the rounds)")
    by_kind = {r["kind"]: r for r in kinds}
    vsa_rate = by_kind["AntagonisticRobot"]["member_s_per_wall_s"]
    for r in kinds:
        print(
            f"  {r['kind']:<20} {r['path']:<14} {r['member_s_per_wall_s']:>9.1f} member-s/s "
            f"({r['member_s_per_wall_s'] / vsa_rate:.2f}x the antagonistic kind)"
        )
    if "CubicSpringRobot" in by_kind:
        ratio = by_kind["CubicSpringRobot"]["member_s_per_wall_s"] / vsa_rate
        ok = "ok" if ratio >= TARGET_NEW_KIND_RATIO else "MISSED"
        print(
            f"  new kind at the fast path's cost: {ratio:.2f}x the bundled antagonistic kind "
            f"(target >= {TARGET_NEW_KIND_RATIO}x: {ok})"
        )
    print()
    print("Accuracy: largest link error after 1 s of Dexter free motion vs DOP853 [rad]")
    for name, err in accuracy.items():
        ok = "ok" if err <= ACCURACY_BOUND else "WORSE"
        print(f"  {name:<12} {err:.2e}  (today's default: {ACCURACY_BOUND:.1e}) {ok}")
    within = [
        r
        for r in rows
        if r["runner"] == "simulate_batch B=256" and accuracy[r["method"]] <= ACCURACY_BOUND
    ]
    best = max(within, key=lambda r: r["dexter_s_per_wall_s"])
    verdict = "met" if best["dexter_s_per_wall_s"] >= TARGET_THROUGHPUT else "MISSED"
    if args.quick:
        verdict += ", --quick: 0.05 s runs, setup dominates"
    # The machine's speed changes within minutes: the same throughput at the issue's ABA cost.
    aba = {r["method"]: r["aba_in_parallel_us_per_state"]["median"] for r in rhs}
    scaled = best["dexter_s_per_wall_s"] * aba[best["method"]] / ISSUE_ABA_US
    print()
    print(
        f"Target: B = 256 at no worse accuracy than today's default, best {best['method']}: "
        f"{best['dexter_s_per_wall_s']:.1f} Dexter-s/s (>= {TARGET_THROUGHPUT:.0f}: {verdict})"
    )
    print(
        f"  with abaInParallel at {aba[best['method']]:.2f} µs per state in this run; at the "
        f"{ISSUE_ABA_US:.1f} µs the issue measured on this machine: {scaled:.0f} Dexter-s/s"
    )
    write_json(
        args.json,
        {
            "meta": info,
            "throughput": rows,
            "rhs": rhs,
            "kinds": kinds,
            "accuracy": accuracy,
            "target": verdict,
            "at_issue_aba_cost": scaled,
        },
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
