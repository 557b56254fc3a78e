"""The ``stability_map`` demo: a small map written headless, its classification checked against
a point re-run directly with ``ep.simulate``, and its command-line options."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("xarray", reason="the sweep extra (Python 3.11+)")
from elastic_pin.demos import stability_map as demo
from elastic_pin.demos import zollo_dexter as zollo

import elastic_pin as ep
from elastic_pin import cli, control, demos

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DURATION = 0.05
FRACTIONS = (0.02, 1.0)
KP_SCALES = (0.5, 2.0)


@pytest.fixture(scope="module")
def small_map(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    out_dir = tmp_path_factory.mktemp("stability_map")
    paths = demo.run(
        out_dir, duration=DURATION, fractions=FRACTIONS, kp_scales=KP_SCALES, workers=1
    )
    return out_dir, paths


def test_the_map_writes_figure_dataset_and_summary(small_map) -> None:
    xr = pytest.importorskip("xarray")
    out_dir, paths = small_map
    assert [p.name for p in paths] == ["stability_map.png", "stability_map.nc", "summary.json"]
    assert all(p.parent == out_dir for p in paths)
    png = (out_dir / "stability_map.png").read_bytes()
    assert png.startswith(PNG_SIGNATURE) and len(png) > 10_000
    with xr.open_dataset(out_dir / "stability_map.nc", engine="scipy") as data:
        assert dict(data.sizes) == {"robot": 2, "law": 2, "fraction": 2, "kp_scale": 2}
        assert data["robot"].values.tolist() == ["dexter_cable", "dexter"]
        assert data["law"].values.tolist() == ["constant", "online"]
        assert set(np.unique(data["outcome"].values)) <= set(demo.OUTCOMES)
        assert (data["status"].values == "ok").all()
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["duration_s"] == DURATION
    assert set(summary["panels"]) == {
        "dexter_cable/constant",
        "dexter_cable/online",
        "dexter/constant",
        "dexter/online",
    }
    for name, panel in summary["panels"].items():
        assert set(panel["per_kp_scale"]) == {"0.5", "2"}, name
        assert sum(panel["counts"].values()) == 4 and panel["errors"] == 0
        assert set(panel["per_kp_scale"]["0.5"]) == {
            "largest_stable_fraction",
            "stable_up_to_fraction",
            "outcomes",
            "position_error_m",
        }
        key = "statement_holds_per_kp_scale" if name.endswith("constant") else "statement_holds"
        assert key in panel and panel["paper_statement"]


@pytest.mark.parametrize(
    ("robot", "law", "fraction", "kp_scale"),
    [
        ("dexter_cable", "constant", 1.0, 0.5),
        ("dexter", "online", 0.02, 2.0),
    ],
)
def test_a_point_of_the_map_is_what_ep_simulate_gives(
    small_map, robot: str, law: str, fraction: float, kp_scale: float
) -> None:
    """The point re-run by hand: same steady error, same class by the documented rule."""
    xr = pytest.importorskip("xarray")
    out_dir, _ = small_map
    with xr.open_dataset(out_dir / "stability_map.nc", engine="scipy") as data:
        stored = data.sel(robot=robot, law=law, fraction=fraction, kp_scale=kp_scale).load()
    arm = ep.load_robot(robot)
    q0 = ep.robot_spec(robot).start_configuration
    x0 = arm.arm.tool_pose(q0)
    goal = x0 + fraction * (zollo.X_D - x0)
    path, q_d = zollo.plan(arm, q0, goal)
    K_P = [kp_scale * k for k in demo.LAWS[law]]
    law_ = control.CartesianCompliance(
        arm, path, K_P, zollo.KD, q_d=q_d, gravity=law, t_end=zollo.MOVE_TIME
    )
    result = ep.simulate(
        arm,
        law_,
        arm.rest_state(q0),
        DURATION,
        dt_control=1e-3,
        torque_limit=zollo.TORQUE_LIMIT[robot],
    )
    tool = np.array([arm.arm.tool_pose(q) for q in result.q])
    error = float(np.linalg.norm(goal[:3] - tool[-1, :3]))
    window = min(demo.WINDOW, DURATION / 4)
    tail = result.time >= result.time[-1] - window - 1e-12
    drift = float(np.linalg.norm(tool[-1, :3] - tool[tail][0, :3]))
    shrunk = float(np.linalg.norm(goal[:3] - tool[tail][0, :3])) - error
    at_limit = np.any(result.at_joint_limit[tail])
    if drift > demo.MOVING:
        expected = "settling" if shrunk >= 0.5 * drift and not at_limit else "diverged"
    elif at_limit:
        expected = "joint_limit"
    else:
        expected = "converged"
    assert str(stored["outcome"].values) == expected
    # The same simulation in this process and in the sweep: the same bits.
    assert float(stored["position_error"]) == error
    assert float(stored["drift"]) == drift
    assert float(stored["error_change"]) == -shrunk


def test_the_small_map_shows_both_classes(small_map) -> None:
    """In the first 50 ms the full move under eq. 6 is still moving (the law starts far from
    its target); the 2 % moves are already quiet. The map separates the two."""
    summary = json.loads((small_map[0] / "summary.json").read_text())
    constant = summary["panels"]["dexter_cable/constant"]["per_kp_scale"]
    assert constant["0.5"]["outcomes"] == ["converged", "diverged"]
    assert constant["0.5"]["largest_stable_fraction"] == 0.02


def test_client_reaches_the_demo_and_is_refused_elsewhere(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    seen: list[dict] = []
    monkeypatch.setattr(demo, "run", lambda out_dir, **kwargs: seen.append(kwargs) or [])
    out = str(tmp_path / "out")
    address = "tcp://127.0.0.1:8786"
    assert cli.main(["demo", "stability_map", "--client", address, "--out", out]) == 0
    assert demos.script_main("stability_map", ["--duration", "0.5", "--out", out]) == 0
    assert seen == [
        {"duration": None, "viewer": False, "client": address},
        {"duration": 0.5, "viewer": False},
    ]
    assert cli.main(["demo", "zollo_dexter", "--client", address, "--out", out]) == 1
    assert "`--client` 'tcp://127.0.0.1:8786': the demo zollo_dexter runs no sweep" in (
        capsys.readouterr().err
    )
    with pytest.raises(SystemExit):
        demos.script_main("zollo_dexter", ["--client", address])
    assert demos.get("stability_map").sweep and not demos.get("zollo_dexter").sweep


def test_viewer_is_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert cli.main(["demo", "stability_map", "--viewer", "--out", str(tmp_path)]) == 1
    assert "stability_map writes no replay" in capsys.readouterr().err
