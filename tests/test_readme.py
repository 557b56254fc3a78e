"""The README's code example runs as printed."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


@pytest.mark.skipif(not README.is_file(), reason="README.md is not beside the tests")
def test_readme_python_examples_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.DOTALL)
    assert len(blocks) >= 2, "the README has python examples"
    monkeypatch.chdir(tmp_path)  # examples may write files
    sweeps = importlib.util.find_spec("xarray") is not None  # the sweep extra (Python 3.11+)
    for block in blocks:
        if "live=True" in block:
            continue  # starts a Meshcat server; the viewer tests cover it
        if "ep.sweep(" in block and not sweeps:
            continue  # tests/test_sweep.py checks the error that says what to install
        exec(compile(block, str(README), "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out
    assert "redundant" in out or "m = 6 < n = 8" in out


@pytest.mark.skipif(not README.is_file(), reason="README.md is not beside the tests")
def test_readme_pictures_exist() -> None:
    pictures = re.findall(r"\]\((docs/images/[^)]+\.png)\)", README.read_text())
    assert len(pictures) >= 8
    for picture in pictures:
        path = README.parent / picture
        assert path.is_file() and path.stat().st_size > 1000, picture
