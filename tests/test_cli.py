"""The ``elastic-pin`` command and the demos it runs (headless, short durations)."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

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
