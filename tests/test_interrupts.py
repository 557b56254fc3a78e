"""Ctrl-C: a batch stops within a second with what it computed; a sweep stops starting points,
keeps (and stores) the finished ones, and goes on from its store when run again.

The batch and the sweeps on worker processes are interrupted as a user does it, with SIGINT
sent to a child Python process while it runs; the latency bound of the batch (1 s from the
signal to ``ep.SimulationInterrupted`` being caught) is the requirement itself, far above the
few milliseconds measured, so that a loaded machine does not fail it.
"""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import sweep_points

import elastic_pin as ep

TESTS = Path(__file__).resolve().parent
#: The requirement: Ctrl-C acts within this many seconds of the signal.
LATENCY = 1.0


def child(script: str, *args: str) -> subprocess.Popen[str]:
    """A Python child running ``script`` (with the tests' folder importable)."""
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(script), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=TESTS,
        env={**os.environ, "PYTHONPATH": str(TESTS)},
    )


def finish(proc: subprocess.Popen[str]) -> dict[str, str]:
    """The child's ``key value`` lines once it exited (it must exit within 60 s)."""
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    return dict(line.split(" ", 1) for line in out.splitlines() if " " in line)


BATCH = """
    import time
    import numpy as np
    import elastic_pin as ep

    robot = ep.load_robot("dexter")
    x0 = np.tile(robot.rest_state(ep.robot_spec("dexter").start_configuration), (32, 1))

    def progress(t, t_final):
        if t >= 0.05 and not progress.said:
            progress.said = True
            print("running 1", flush=True)

    progress.said = False
    try:
        ep.simulate_batch(robot, None, x0, t_final=100.0, progress=progress)
        print("finished 1")
    except ep.SimulationInterrupted as exc:
        caught = time.time()
        r = exc.result
        print("caught", repr(caught))
        print("samples", r.samples.min(), r.samples.max(), len(r.time), len(r[0].time))
        print("status", *sorted(set(r.status.tolist())))
        print("finite", bool(np.isfinite(r.x).all()))
"""


def test_ctrl_c_stops_a_32_member_batch_within_a_second() -> None:
    proc = child(BATCH)
    assert proc.stdout is not None
    assert proc.stdout.readline().startswith("running")
    time.sleep(0.3)
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    lines = finish(proc)
    assert "finished" not in lines
    assert float(lines["caught"]) - sent < LATENCY
    low, high, n_time, n_member = map(int, lines["samples"].split())
    # Every member ran to the same sample (> 50 ms of 100 s), and the record ends there.
    assert low == high == n_time == n_member and 50 < high < 100_000
    assert lines["status"] == "interrupted" and lines["finite"] == "True"


SWEEP = """
    import functools, sys, time
    import elastic_pin as ep
    import sweep_points

    if __name__ == "__main__":
        log, store, client = sys.argv[1], sys.argv[2], None
        run = functools.partial(sweep_points.marked, log=log, seconds=0.2)
        grid = {"x": [float(i) for i in range(16)]}
        if sys.argv[3] == "dask":
            from distributed import Client, LocalCluster

            cluster = LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        options = {"workers": 2} if client is None else {"client": client}
        print("ready 1", flush=True)
        try:
            ep.sweep(run, grid, store=store, progress=False, **options)
            print("finished 1")
        except ep.SweepInterrupted as exc:
            print("caught", repr(time.time()))
            ds = exc.dataset
            print("ok", *[x for x, s in zip(ds["x"].values, ds["status"].values) if s == "ok"])
            print("statuses", *sorted(set(ds["status"].values.tolist())))
            print("store", exc.store)
            print("message", exc)
"""


def events(log: Path) -> list[tuple[str, float, float]]:
    """(``start``/``end``, x, wall time) of the marked points so far."""
    if not log.exists():
        return []
    rows = [line.split() for line in log.read_text().splitlines()]
    return [(kind, float(x), float(t)) for kind, x, t in rows if kind in ("start", "end")]


def interrupt_mid_point(proc: subprocess.Popen[str], log: Path, finished: int) -> float:
    """Send SIGINT once ``finished`` points ended, in the middle of the running points (at
    least 50 ms after the last start or end, 100 ms before the next); returns when."""
    deadline = time.time() + 60
    while time.time() < deadline:
        seen = events(log)
        if sum(kind == "end" for kind, _, _ in seen) >= finished:
            quiet = time.time() - seen[-1][2]
            if 0.05 <= quiet <= 0.1 and seen[-1][0] == "start":
                sent = time.time()
                proc.send_signal(signal.SIGINT)
                return sent
        time.sleep(0.002)
    proc.kill()
    raise AssertionError("the sweep did not get going")


@pytest.mark.parametrize("where", ["local", "dask"])
def test_ctrl_c_stops_a_sweep_keeps_and_stores_the_finished_points(
    tmp_path: Path, where: str
) -> None:
    pytest.importorskip("zarr", reason="the sweep extra (Python 3.11+)")
    if where == "dask":
        pytest.importorskip("distributed")
    log, store = tmp_path / "log.txt", tmp_path / "sweep.zarr"
    proc = child(SWEEP, str(log), str(store), where)
    sent = interrupt_mid_point(proc, log, finished=3)
    lines = finish(proc)
    assert "finished" not in lines
    assert float(lines["caught"]) - sent < LATENCY
    seen = events(log)
    # No point started after the signal, and the finished ones are in the dataset and stored.
    assert not [x for kind, x, t in seen if kind == "start" and t > sent]
    ended = sorted(x for kind, x, t in seen if kind == "end" and t < sent)
    ok = sorted(float(x) for x in lines["ok"].split())
    stored = sorted(float(p.name) for p in (store / "points").iterdir() if p.name.isdigit())
    assert len(ended) >= 3 and ok == stored == ended
    assert lines["statuses"] == "interrupted ok" and lines["store"] == str(store)
    assert f"{len(ok)} of 16 points finished" in lines["message"]
    # The same sweep with the same store runs only the rest.
    before = len(seen)
    run = functools.partial(sweep_points.marked, log=str(log), seconds=0.2)
    ds = ep.sweep(run, {"x": [float(i) for i in range(16)]}, store=store, workers=1)
    again = sorted(x for kind, x, _ in events(log)[before:] if kind == "start")
    assert again == sorted(set(range(16)) - set(ok))
    assert ds["y"].values.tolist() == [2.0 * i for i in range(16)]
    assert (ds["status"].values == "ok").all()


def test_ctrl_c_in_a_sweep_in_this_process(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("zarr", reason="the sweep extra (Python 3.11+)")
    log, store = tmp_path / "calls.txt", tmp_path / "sweep.zarr"
    run = functools.partial(sweep_points.interrupting, log=str(log), at=3.0)
    grid = {"x": [float(i) for i in range(8)]}
    with pytest.raises(ep.SweepInterrupted) as info:
        ep.sweep(run, grid, store=store, workers=1)
    last = capsys.readouterr().err.splitlines()[-1]
    assert "] 3/8 points, 0 failed" in last and last.endswith(", interrupted")
    exc = info.value
    assert isinstance(exc, KeyboardInterrupt) and not isinstance(exc, Exception)
    assert isinstance(exc.__cause__, KeyboardInterrupt)
    assert log.read_text().split() == ["0.0", "1.0", "2.0", "3.0", "interrupt"]
    ds = exc.dataset
    assert ds["status"].values.tolist() == ["ok"] * 3 + ["interrupted"] * 5
    assert ds["y"].values[:3].tolist() == [0.0, 2.0, 4.0] and np.isnan(ds["y"].values[3:]).all()
    assert exc.store == store
    assert sorted(p.name for p in (store / "points").iterdir() if p.is_dir()) == ["0", "1", "2"]
    done = ep.sweep(run, grid, store=store, workers=1, progress=False)
    assert log.read_text().split()[5:] == [str(float(i)) for i in range(3, 8)]
    assert done["y"].values.tolist() == [2.0 * i for i in range(8)]
    # Without a store the dataset still holds the finished points.
    once = functools.partial(sweep_points.interrupting, log=str(tmp_path / "b.txt"), at=5.0)
    with pytest.raises(ep.SweepInterrupted) as bare:
        ep.sweep(once, {"x": [1.0, 5.0]}, workers=1, progress=False)
    assert bare.value.store is None
    assert bare.value.dataset["status"].values.tolist() == ["ok", "interrupted"]
