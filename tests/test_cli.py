"""The ``elastic-pin`` command and the demos it runs (headless, short durations)."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import elastic_pin as ep
from elastic_pin import cli, demos

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def check_outputs(lines: list[str], out_dir: Path) -> list[Path]:
    """Every printed line is a written, non-empty file in ``out_dir``; PNGs and one replay."""
    paths = [Path(line) for line in lines if line.strip()]
    assert paths, "no paths printed"
    for path in paths:
        assert path.parent.resolve() == out_dir.resolve(), path
        assert path.is_file() and path.stat().st_size > 0, path
    pngs = [p for p in paths if p.suffix == ".png"]
    assert pngs, "no figure written"
    for png in pngs:
        data = png.read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000, png
    assert [p.name for p in paths if p.suffix == ".html"] == ["replay.html"]
    return paths


def test_list_shows_every_demo_on_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == demos.names()
    assert {"passive_two_link", "vsa_stiffness"} <= set(demos.names())
    for line, name in zip(out, demos.names(), strict=True):
        assert demos.get(name).description in line


def test_every_demo_module_has_the_demo_interface() -> None:
    for name in demos.names():
        module = demos.get(name).load()
        assert callable(module.run) and callable(module.simulate), name
        assert isinstance(module.VIEWER_OPTIONS, dict) and module.SNAPSHOT_TIME >= 0.0, name
        assert module.__doc__, name


def test_python_m_runs_the_passive_demo_headless(tmp_path: Path) -> None:
    out_dir = tmp_path / "passive"
    command = [sys.executable, "-m", "elastic_pin", "demo", "passive_two_link"]
    # Started outside the checkout, whose elastic_pin/ folder would shadow the installed
    # package (it lacks elastic_pin.demos and elastic_pin.urdf, which the wheel maps in).
    proc = subprocess.run(
        [*command, "--duration", "0.1", "--out", str(out_dir)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    paths = check_outputs(proc.stdout.splitlines(), out_dir)
    assert {p.name for p in paths} == {"positions.png", "energy.png", "replay.html"}
    assert "simulated" in proc.stderr  # progress is shown (on stderr, beside the paths)


def test_vsa_demo_headless(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "vsa"
    assert cli.main(["demo", "vsa_stiffness", "--duration", "0.05", "--out", str(out_dir)]) == 0
    paths = check_outputs(capsys.readouterr().out.splitlines(), out_dir)
    assert "stiffness.png" in {p.name for p in paths}


def test_demo_file_runs_as_a_script(tmp_path: Path) -> None:
    script = Path(demos.get("passive_two_link").load().__file__)
    out_dir = tmp_path / "script"
    proc = subprocess.run(
        [sys.executable, str(script), "--duration", "0.02", "--out", str(out_dir)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    check_outputs(proc.stdout.splitlines(), out_dir)


def test_default_output_folder_is_out_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli.main(["demo", "passive_two_link", "--duration", "0.02"]) == 0
    check_outputs(capsys.readouterr().out.splitlines(), tmp_path / "out" / "passive_two_link")


def test_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["demo", "no_such_demo"]) == 1
    err = capsys.readouterr().err
    assert "no_such_demo" in err and "passive_two_link" in err
    with pytest.raises(SystemExit) as exc:
        cli.main(["demo", "passive_two_link", "--duration", "-1"])
    assert exc.value.code == 2
    assert "--duration" in capsys.readouterr().err


def test_a_bad_output_folder_is_refused_before_the_demo_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    ran = []
    monkeypatch.setattr(demos.Demo, "run", lambda self, *a, **k: ran.append(self.name) or [])
    a_file = tmp_path / "taken"
    a_file.write_text("")
    assert cli.main(["demo", "passive_two_link", "--out", str(a_file)]) == 1
    err = capsys.readouterr().err
    assert "`--out`" in err and "is a file" in err
    assert ran == []  # nothing simulated
    assert cli.main(["demo", "passive_two_link", "--out", str(tmp_path / "fresh")]) == 0
    assert ran == ["passive_two_link"]


def test_console_script_is_declared() -> None:
    (script,) = [
        e for e in metadata.entry_points(group="console_scripts") if e.name == "elastic-pin"
    ]
    assert script.value == "elastic_pin.cli:main"


def test_zollo_dexter_demo_headless(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "zollo"
    assert cli.main(["demo", "zollo_dexter", "--duration", "0.05", "--out", str(out_dir)]) == 0
    captured = capsys.readouterr()
    paths = check_outputs(
        [p for p in captured.out.splitlines() if p.endswith((".png", ".html"))], out_dir
    )
    names = {p.name for p in paths}
    assert {"errors_online_vs_constant.png", "contact_force.png", "stability_scan.png"} <= names
    assert (out_dir / "summary.json").stat().st_size > 0
    assert "final error" in captured.err
    assert json.loads((out_dir / "summary.json").read_text())["robot"] == "dexter_cable"


def test_robot_option_reaches_the_demo(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """``--robot`` is checked against the demo's ``ROBOTS`` and passed to its ``run``; a demo
    that declares none gets no ``robot`` keyword."""
    assert demos.get("zollo_dexter").robots == ("dexter_cable", "dexter")
    assert demos.get("passive_two_link").robots == ()
    calls: list[dict[str, object]] = []
    module = demos.get("zollo_dexter").load()
    monkeypatch.setattr(module, "run", lambda out_dir, **kw: calls.append(kw) or [])
    out = str(tmp_path / "o")
    assert cli.main(["demo", "zollo_dexter", "--robot", "dexter", "--out", out]) == 0
    assert cli.main(["demo", "zollo_dexter", "--out", out]) == 0
    assert calls == [
        {"duration": None, "viewer": False, "robot": "dexter"},
        {"duration": None, "viewer": False},
    ]
    assert demos.script_main("zollo_dexter", ["--robot", "dexter", "--out", out]) == 0
    assert calls[-1]["robot"] == "dexter"
    with pytest.raises(SystemExit):  # the script's parser offers the choices
        demos.script_main("zollo_dexter", ["--robot", "two_link"])
    assert "invalid choice: 'two_link'" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # a script of a demo without ROBOTS has no --robot
        demos.script_main("passive_two_link", ["--robot", "dexter"])
    capsys.readouterr()
    assert len(calls) == 3


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["zollo_dexter", "--robot", "two_link"], r"`--robot` 'two_link' is not a robot of "),
        (["passive_two_link", "--robot", "dexter"], "runs on one robot only"),
    ],
)
def test_bad_robot_is_refused_before_anything_runs(
    argv: list[str],
    match: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    ran = []
    monkeypatch.setattr(demos.Demo, "run", lambda self, *a, **k: ran.append(self.name) or [])
    assert cli.main(["demo", *argv]) == 1
    err = capsys.readouterr().err
    assert re.search(match, err), err
    assert ran == []
    with pytest.raises(ep.InvalidArgument, match=match):
        demos.check_robot(argv[0], argv[2])


class _Stream(io.StringIO):
    def __init__(self, tty: bool) -> None:
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


def _fake_clock(times: list[float]):
    return lambda: times[0]


def test_progress_counts_runs_and_estimates_the_time_left() -> None:
    now = [100.0]
    stream = _Stream(tty=False)
    progress = demos.Progress(2, stream=stream, clock=_fake_clock(now))
    report = progress.run("first")
    now[0] = 102.0
    report(0.5, 1.0)  # half of run 1 in 2 s: 2 s left in it, 6 s in all
    now[0] = 104.0
    report(1.0, 1.0)
    second = progress.run("second")
    now[0] = 105.0
    second(0.5, 1.0)  # 3 of 4 halves in 5 s: 1.7 s left
    lines = stream.getvalue().splitlines()
    assert lines[0] == "[1/2] first"
    assert lines[1] == "[1/2] first: 0.500 / 1.000 s simulated, 2 s left; about 6 s left in all"
    assert lines[2] == "[1/2] first: 1.000 / 1.000 s simulated in 4 s; about 4 s left in all"
    assert lines[3] == "[2/2] second"
    assert lines[4] == "[2/2] second: 0.500 / 1.000 s simulated, 1 s left; about 2 s left in all"
    assert "\r" not in stream.getvalue()  # redirected: plain lines only
    with pytest.raises(ep.InvalidArgument, match="made for 2 runs"):
        progress.run("third")


def test_progress_redirected_reports_every_quarter_only() -> None:
    stream = _Stream(tty=False)
    report = demos.Progress(1, stream=stream).run("run")
    for k in range(1, 101):
        report(k / 100, 1.0)
    lines = stream.getvalue().splitlines()
    assert [line.split(":")[1].split("/")[0].strip() for line in lines[1:]] == [
        "0.250",
        "0.500",
        "0.750",
        "1.000",
    ]


def test_progress_on_a_terminal_rewrites_one_line_per_run() -> None:
    now = [0.0]
    stream = _Stream(tty=True)
    progress = demos.Progress(2, stream=stream, clock=_fake_clock(now))
    report = progress.run("a")
    for k in range(1, 11):
        now[0] += 0.1  # reports closer than 0.2 s apart are skipped
        report(k / 10, 1.0)
    progress.run("b")(0.5, 1.0)  # the first run's line was closed by its end
    text = stream.getvalue()
    assert text.count("\n") == 1 and text.endswith("left in all\x1b[K")
    assert text.count("\r") == 6  # 0.2, 0.4, 0.6, 0.8, the end, run b


@pytest.mark.parametrize(
    ("duration", "match"),
    [
        ("0.0005", "shorter than one control period"),
        ("0.0105", "not a whole number.*try 0.01"),
        ("1e9", "longer than zollo_dexter runs"),
    ],
)
def test_nonsensical_durations_are_refused_before_anything_runs(
    duration: str, match: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    ran = []
    monkeypatch.setattr(demos.Demo, "run", lambda self, *a, **k: ran.append(self.name) or [])
    assert cli.main(["demo", "zollo_dexter", "--duration", duration]) == 1
    err = capsys.readouterr().err
    assert "`--duration`" in err and re.search(match, err)
    assert ran == []


@pytest.mark.parametrize("name", demos.names())
def test_every_demo_declares_its_period_and_longest_duration(name: str) -> None:
    module = demos.get(name).load()
    assert module.DT > 0 and module.MAX_DURATION >= module.DURATION
    demos.check_duration(name, module.DURATION)  # its own default passes
