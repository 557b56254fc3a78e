"""Saving and loading simulation results: every array back bit for bit, the robot rebuilt and
checked, no pickle anywhere in the file."""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import elastic_pin as ep
from elastic_pin import control
from elastic_pin.simulation.record import record_rules


def short_run(robot: ep.ActuatedRobot, x0: np.ndarray, **kwargs) -> ep.SimulationResult:
    def wiggle(t: float, m: ep.Measurement) -> np.ndarray:
        return np.full(robot.nu, 0.5 * np.sin(7.0 * t))

    return ep.simulate(robot, wiggle, x0, 0.05, **kwargs)


def start(name: str) -> tuple[ep.ActuatedRobot, np.ndarray]:
    robot = ep.load_robot(name)
    spec = ep.robot_spec(name)
    if spec.start_stiffness is not None:
        return robot, robot.rest_state(spec.start_configuration, spec.start_stiffness)
    return robot, robot.rest_state(spec.start_configuration)


def assert_same_record(a: ep.SimulationResult, b: ep.SimulationResult) -> None:
    for name in ("time", "x", "u", "contact_force"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    for name in ("method", "success", "message", "dt_control", "integrator"):
        assert getattr(a, name) == getattr(b, name), name
    assert a.step == b.step or (np.isnan(a.step) and np.isnan(b.step))


def assert_no_pickle(path: Path) -> None:
    with np.load(path, allow_pickle=False) as archive:
        for name in archive.files:
            value = archive[name]
            if isinstance(value, np.ndarray):
                assert not value.dtype.hasobject, name
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        assert "metadata.json" in names and all(
            n.endswith(".npy") or n == "metadata.json" for n in names
        )


@pytest.mark.parametrize("name", ["two_link", "dexter", "two_link_vsa"])
def test_bundled_robot_results_round_trip(name: str, tmp_path: Path) -> None:
    robot, x0 = start(name)
    # two_link's tool starts at x = 0.82 m, 2 cm into this wall: the force record is not zero.
    wall = ep.ElasticWall(point=[0.8, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], stiffness=1e3)
    res = short_run(robot, x0, environment=wall if name == "two_link" else None)
    assert (np.abs(res.contact_force).max() > 10.0) == (name == "two_link")
    path = res.save(tmp_path / "run")
    assert path == tmp_path / "run.npz"
    assert_no_pickle(path)
    back = ep.load_result(path)
    assert_same_record(res, back)
    assert back.robot is not robot and back.robot.name == name
    assert type(back.robot) is type(robot) and back.robot.spec is not None
    # The rebuilt robot is the same plant: same dynamics at the last state and input.
    assert np.array_equal(
        back.robot.dynamics(res.x[-1], res.u[-1]), robot.dynamics(res.x[-1], res.u[-1])
    )


def test_metadata_says_what_was_run(tmp_path: Path) -> None:
    robot, x0 = start("two_link")
    res = short_run(robot, x0, method=ep.Adaptive(rtol=1e-8))
    path = res.save(tmp_path / "adaptive.npz")
    with zipfile.ZipFile(path) as archive:
        meta = json.loads(archive.read("metadata.json"))
    assert meta["elastic_pin_version"] == ep.__version__
    assert meta["pinocchio_version"] == pin.__version__
    assert meta["integrator"] == {"name": "adaptive", "rtol": 1e-8, "atol": 1e-12}
    assert meta["fields"]["method"] == "adaptive" and meta["fields"]["step"] == "nan"
    assert meta["dt"] == 1e-3 and meta["t0"] == 0.0 and meta["samples"] == 51
    assert meta["robot"]["origin"]["how"] == "bundled"
    assert meta["robot"]["parameters"]["stiffness"] == [500.0, 300.0]
    assert set(meta["arrays"]) == {
        "time",
        "x",
        "u",
        "contact_force",
        "at_joint_limit",
        "joint_limit_penetration",
        "peak_contact_force",
    }
    back = ep.load_result(path)
    assert np.isnan(back.step) and back.integrator == ep.Adaptive(rtol=1e-8)


def test_parameter_file_robot_is_rebuilt_after_the_file_moved(tmp_path: Path) -> None:
    """The record holds the parsed file: moved or deleted, the robot comes back; its URDF
    stays where the file named it."""
    folder = tmp_path / "mine"
    folder.mkdir()
    data = json.loads(Path(ep.robot_spec("two_link").source).read_text())
    data["name"] = "my_arm"
    data["joints"][0]["stiffness"] = 750.0
    data["urdf"] = str(ep.robot_spec("two_link").urdf)
    (folder / "my_arm.json").write_text(json.dumps(data))
    robot = ep.load_robot(folder / "my_arm.json")
    res = short_run(robot, robot.rest_state([0.3, 0.5]))
    path = res.save(tmp_path / "mine.npz")
    shutil.rmtree(folder)
    back = ep.load_result(path)
    assert_same_record(res, back)
    assert back.robot.name == "my_arm"
    assert isinstance(back.robot, ep.ElasticJointRobot)
    assert back.robot.joint_stiffness.tolist() == [750.0, 300.0]


def test_hand_built_robots_are_rebuilt_from_their_urdf_and_constants(tmp_path: Path) -> None:
    arm = ep.load_arm("two_link")
    sea = ep.ElasticJointRobot(
        arm, stiffness=[400.0, 0.1 + 0.2], motor_inertia=0.05, coupling=[[1.0, 0.0], [0.5, 1.0]]
    )
    vsa = ep.AntagonisticRobot(
        ep.load_arm("two_link"),
        spring=[ep.ExponentialSpring(k=1500.0, b=9.0), ep.SinhSpring(k=50.0, a=40.0)],
        motor_radius=0.02,
        joint_radius=0.04,
        motor_inertia=[0.02, 0.03, 0.02, 0.03],
    )
    x_vsa = vsa.rest_state([0.3, 0.5], [20.0, 10.0])
    for robot, x0 in ((sea, sea.rest_state([0.3, 0.5])), (vsa, x_vsa)):
        res = short_run(robot, x0)
        back = ep.load_result(res.save(tmp_path / f"{robot.name}.npz"))
        assert_same_record(res, back)
        assert back.robot.spec is None
        dx = back.robot.dynamics(res.x[-1], res.u[-1])
        assert np.array_equal(dx, robot.dynamics(res.x[-1], res.u[-1]))


def test_a_robot_that_cannot_be_rebuilt_says_why_and_loads_with_robot(tmp_path: Path) -> None:
    arm = ep.load_arm("two_link")
    bare = ep.Arm(arm.model.copy(), tool_frame="tool", name="bare")  # a pin.Model, no URDF
    robot = ep.ElasticJointRobot(bare, stiffness=500.0, motor_inertia=0.1)
    res = short_run(robot, robot.rest_state([0.3, 0.5]))
    path = res.save(tmp_path / "bare.npz")
    with pytest.raises(ep.InvalidArgument, match=r"built in code from a pin.Model.*robot=") as err:
        ep.load_result(path)
    assert "numpy.load" in str(err.value)
    back = ep.load_result(path, robot=robot)
    assert_same_record(res, back)
    other = ep.ElasticJointRobot(bare, stiffness=[500.0, 501.0], motor_inertia=0.1)
    with pytest.raises(ep.InvalidArgument, match=r"`stiffness` is \[500.0, 501.0\], recorded"):
        ep.load_result(path, robot=other)
    with pytest.raises(ep.InvalidArgument, match="AntagonisticRobot"):
        ep.load_result(path, robot=ep.load_robot("two_link_vsa"))


def test_a_user_defined_spring_law_cannot_be_rebuilt(tmp_path: Path) -> None:
    k, b = 2000.0, 10.0
    law = ep.CustomSpring(
        lambda e: k * (np.exp(b * e) - 1.0),
        lambda e: k * b * np.exp(b * e),
        lambda e: k * b**2 * np.exp(b * e),
        lambda e: k * b**3 * np.exp(b * e),
        working_range=(-np.inf, 0.0),
    )
    robot = ep.AntagonisticRobot(
        ep.load_arm("two_link"), law, motor_radius=0.02, joint_radius=0.04, motor_inertia=0.026
    )
    res = short_run(robot, robot.rest_state([0.3, 0.5], [20.0, 10.0]))
    path = res.save(tmp_path / "custom.npz")
    with pytest.raises(ep.InvalidArgument, match=r"is a CustomSpring, not one of the built-in"):
        ep.load_result(path)
    assert_same_record(res, ep.load_result(path, robot=robot))


def test_a_changed_urdf_is_noticed(tmp_path: Path) -> None:
    """A hand-built robot's URDF edited after saving (a heavier link) is not silently used."""
    urdf = tmp_path / "arm.urdf"
    shutil.copy(ep.robot_spec("two_link").urdf, urdf)
    robot = ep.ElasticJointRobot(ep.load_arm(urdf, "tool"), stiffness=500.0, motor_inertia=0.1)
    path = short_run(robot, robot.rest_state([0.3, 0.5])).save(tmp_path / "run.npz")
    text = urdf.read_text()
    assert text.count('<mass value="1.0"/>') == 1
    urdf.write_text(text.replace('<mass value="1.0"/>', '<mass value="1.5"/>'))
    with pytest.raises(ep.InvalidArgument, match=r"not the one simulated.*arm.inertias"):
        ep.load_result(path)


def test_object_arrays_are_refused_not_pickled(tmp_path: Path) -> None:
    robot, x0 = start("two_link")
    res = short_run(robot, x0)
    odd = dataclasses.replace(res, u=np.array([object()] * len(res.time), dtype=object))
    with pytest.raises(ep.InvalidArgument, match=r"`result.u` is an object array"):
        odd.save(tmp_path / "odd.npz")
    assert not (tmp_path / "odd.npz").exists() and list(tmp_path.iterdir()) == []


def test_bad_files_are_named(tmp_path: Path) -> None:
    plain = tmp_path / "plain.npz"
    np.savez(plain, x=np.zeros(3))
    with pytest.raises(ep.InvalidArgument, match="not a saved elastic-pin result"):
        ep.load_result(plain)
    with pytest.raises(ep.InvalidArgument, match="not a saved elastic-pin result"):
        ep.load_result(tmp_path / "missing.npz")
    robot, x0 = start("two_link")
    path = short_run(robot, x0).save(tmp_path / "run.npz")
    with zipfile.ZipFile(path) as archive:
        meta = json.loads(archive.read("metadata.json"))
        members = {n: archive.read(n) for n in archive.namelist() if n != "metadata.json"}
    meta["format_version"] = 99
    with zipfile.ZipFile(tmp_path / "future.npz", "w") as archive:
        for name, blob in members.items():
            archive.writestr(name, blob)
        archive.writestr("metadata.json", json.dumps(meta))
    with pytest.raises(ep.InvalidArgument, match="format version 99"):
        ep.load_result(tmp_path / "future.npz")


def test_a_partial_result_saves_and_loads(tmp_path: Path) -> None:
    robot, x0 = start("two_link")

    def failing(t: float, m: ep.Measurement) -> np.ndarray:
        if t >= 0.02:
            raise RuntimeError("sensor cable")
        return np.zeros(2)

    with pytest.raises(ep.ControllerError) as err:
        ep.simulate(robot, failing, x0, 0.05)
    back = ep.load_result(err.value.result.save(tmp_path / "partial.npz"))
    assert_same_record(err.value.result, back)
    assert back.success is False and len(back.time) == 20


def test_motor_limits_are_recorded_and_rebuilt(tmp_path: Path) -> None:
    arm = ep.load_arm("two_link")
    robot = ep.ElasticJointRobot(arm, stiffness=[800.0, 500.0], motor_inertia=[0.02, 0.015])
    robot.set_motor_limits([3.0, 2.0], [9.0, 8.0])
    result = ep.simulate(robot, None, robot.rest_state([0.3, 0.5]), 0.01)
    result.save(tmp_path / "limits.npz")
    loaded = ep.load_result(tmp_path / "limits.npz").robot
    np.testing.assert_array_equal(loaded.motor_torque_limit, [3.0, 2.0])
    np.testing.assert_array_equal(loaded.motor_speed_limit, [9.0, 8.0])
    # A bundled robot whose limits were changed after loading is not silently rebuilt as shipped.
    bundled = ep.load_robot("two_link")
    bundled.set_motor_limits(5.0, None)
    ep.simulate(bundled, None, bundled.rest_state([0.3, 0.5]), 0.01).save(tmp_path / "b.npz")
    with pytest.raises(ep.InvalidArgument, match="motor_torque_limit"):
        ep.load_result(tmp_path / "b.npz")


# -- every constructor field survives the record ----------------------------------------------


def constructor_fields(cls: type) -> dict[str, inspect.Parameter]:
    return {k: p for k, p in inspect.signature(cls.__init__).parameters.items() if k != "self"}


FRICTION = {
    "coulomb": [0.1, 0.2],
    "static": [0.3, 0.25],
    "stribeck_velocity": 0.05,
    "viscous": 0.01,
}


def elastic_arguments() -> dict[str, Any]:
    """Every argument of ElasticJointRobot away from its default (a 4-joint cut of Dexter,
    another tool frame, a cable coupling)."""
    arm = ep.load_arm("dexter", "link4", joints=["joint1", "joint2", "joint3", "joint4"])
    coupling = np.eye(4) + np.diag([0.4, -0.3, 0.2], k=1)
    return {
        "arm": arm,
        "stiffness": [400.0, 350.0, 300.0, 0.1 + 0.2],
        "motor_inertia": [0.05, 0.04, 0.03, 0.02],
        "motor_damping": [0.1, 0.2, 0.3, 0.4],
        "link_damping": [0.5, 0.6, 0.7, 0.8],
        "coupling": coupling,
        "name": "my_sea",
        "joint_friction": ep.Friction(**{k: np.resize(v, 4) for k, v in FRICTION.items()}),
        "motor_friction": ep.Friction(coulomb=0.05, viscous=[0.01, 0.02, 0.03, 0.04]),
    }


def antagonistic_arguments() -> dict[str, Any]:
    """Every argument of AntagonisticRobot away from its default (two_link's elbow frame as
    the tool, one spring law per joint)."""
    return {
        "arm": ep.load_arm("two_link", "link2"),
        "spring": [ep.ExponentialSpring(k=1500.0, b=9.0), ep.SinhSpring(k=50.0, a=40.0)],
        "motor_radius": [0.02, 0.025],
        "joint_radius": [0.04, 0.045],
        "motor_inertia": [0.02, 0.03, 0.025, 0.035],
        "motor_damping": [0.01, 0.02, 0.03, 0.04],
        "link_damping": [0.3, 0.2],
        "name": "my_vsa",
        "joint_friction": ep.Friction(**FRICTION),
        "motor_friction": ep.Friction(coulomb=0.02, static=0.03),
    }


def same_parameter(name: str, a: Any, b: Any) -> None:
    if isinstance(a, ep.Arm):
        for attr in ("name", "urdf_path", "tool_frame", "kept_joints", "joint_names"):
            assert getattr(a, attr) == getattr(b, attr), f"arm.{attr}"
        assert a.model.nv == b.model.nv
    elif isinstance(a, ep.Friction):
        for attr in ("coulomb", "static", "stribeck_velocity", "viscous"):
            np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr), err_msg=attr)
    elif isinstance(a, ep.TransmissionElement):
        assert type(a) is type(b), name
        assert repr(a) == repr(b), name
        np.testing.assert_array_equal(a.working_range.lower, b.working_range.lower)
        np.testing.assert_array_equal(a.working_range.upper, b.working_range.upper)
    elif a is None or isinstance(a, str):
        assert a == b, name
    else:
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=name)


# The attribute each constructor argument is kept in, where its name differs.
ATTRIBUTE = {"stiffness": "joint_stiffness"}


@pytest.mark.parametrize(
    ("cls", "arguments", "q0", "extra"),
    [
        (ep.ElasticJointRobot, elastic_arguments, [0.1, 0.3, -0.2, 0.4], ()),
        (ep.AntagonisticRobot, antagonistic_arguments, [0.3, 0.5], ([20.0, 10.0],)),
    ],
)
def test_every_constructor_field_round_trips(
    cls: type, arguments: Any, q0: list[float], extra: tuple[Any, ...], tmp_path: Path
) -> None:
    """Each argument of the constructor set away from its default comes back equal, and the
    loaded robot continues the run as the original does. A constructor argument added later
    fails here until the record holds it (and this test sets it)."""
    given = arguments()
    fields = constructor_fields(cls)
    assert set(given) == set(fields), "set every constructor argument in this test"
    for key, p in fields.items():
        if p.default is not inspect.Parameter.empty:
            assert given[key] is not p.default and not np.array_equal(
                np.asarray(given[key], dtype=object), np.asarray(p.default, dtype=object)
            ), key
    robot = cls(**given)
    robot.set_motor_limits(np.linspace(4.0, 5.0, robot.nu), np.linspace(30.0, 40.0, robot.nu))
    res = short_run(robot, robot.rest_state(q0, *extra))
    back = ep.load_result(res.save(tmp_path / "built.npz"))
    assert_same_record(res, back)
    loaded = back.robot
    assert type(loaded) is cls and loaded is not robot and loaded.spec is None
    for key in fields:
        attribute = ATTRIBUTE.get(key, key)
        same_parameter(key, getattr(robot, attribute), getattr(loaded, attribute))
    for limit in ("motor_torque_limit", "motor_speed_limit"):
        np.testing.assert_array_equal(getattr(robot, limit), getattr(loaded, limit))
    x, u = res.x[-1], res.u[-1] + 0.3
    assert np.array_equal(loaded.dynamics(x, u), robot.dynamics(x, u))
    again = ep.continue_simulation(back, None, 0.07)
    ahead = ep.continue_simulation(res, None, 0.07)
    assert np.array_equal(again.x, ahead.x)


# -- the rules of a saved record ---------------------------------------------------------------


def test_every_field_of_a_result_has_a_saving_rule() -> None:
    """A field added to SimulationResult needs its rule in storage, or it is not checked."""
    robot, x0 = start("two_link")
    res = short_run(robot, x0)
    arrays = {
        f.name for f in dataclasses.fields(res) if isinstance(getattr(res, f.name), np.ndarray)
    }
    assert arrays == {m.name for m in record_rules.ARRAY_MEMBERS}
    others = (
        {f.name for f in dataclasses.fields(res)}
        - arrays
        - {"robot", "integrator", "joint_limits"}
    )
    assert others == set(record_rules.SCALAR_FIELDS)


def test_a_record_that_would_not_load_is_not_saved(tmp_path: Path) -> None:
    robot, x0 = start("two_link")
    res = short_run(robot, x0)
    x = res.x.copy()
    x[5, 0] = np.nan
    nan = dataclasses.replace(res, x=x)
    with pytest.raises(ep.InvalidArgument, match=r"`result` cannot be saved: `x` is not finite"):
        nan.save(tmp_path / "nan.npz")
    short = dataclasses.replace(res, u=res.u[:-1])
    with pytest.raises(ep.InvalidArgument, match=r"`u` has shape \(50, 2\)"):
        short.save(tmp_path / "short.npz")
    odd = dataclasses.replace(res, success="yes")
    with pytest.raises(ep.InvalidArgument, match="`success` must be true or false"):
        odd.save(tmp_path / "odd.npz")
    assert list(tmp_path.iterdir()) == []


# -- where a result is saved --------------------------------------------------------------------


def test_saving_to_a_directory_is_refused(tmp_path: Path) -> None:
    robot, x0 = start("two_link")
    res = short_run(robot, x0)
    with pytest.raises(ep.InvalidArgument, match=rf"`path` '{tmp_path}' is a directory"):
        res.save(tmp_path)
    assert not Path(f"{tmp_path}.npz").exists()
    (tmp_path / "out.npz").mkdir()
    with pytest.raises(ep.InvalidArgument, match=r"out\.npz' is a directory"):
        res.save(tmp_path / "out")
    with pytest.raises(ep.InvalidArgument, match=r"`path` '.*new/' is a directory"):
        res.save(f"{tmp_path}/new/")
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    with pytest.raises(ep.InvalidArgument, match=r"pipe\.npz' is a FIFO.*not replaced"):
        res.save(fifo)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npz", "pipe.npz"]


def test_saving_makes_missing_folders_and_refuses_a_path_under_a_file(tmp_path: Path) -> None:
    """One rule for every file the library writes (results, viewer pages, plots): missing
    folders are made; a path under a file is refused, naming the path asked for, before any
    temporary file is made."""
    robot, x0 = start("two_link")
    res = short_run(robot, x0)
    asked = tmp_path / "missing" / "deeper" / "run.npz"
    assert res.save(asked) == asked
    assert ep.load_result(asked).time.shape == res.time.shape
    (tmp_path / "file").write_text("x")
    with pytest.raises(ep.InvalidArgument) as err:
        res.save(tmp_path / "file" / "run.npz")
    message = str(err.value)
    assert str(tmp_path / "file" / "run.npz") in message and "which is not a folder" in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "missing"]


def test_the_suffix_rule_is_kept(tmp_path: Path) -> None:
    robot, x0 = start("two_link")
    res = short_run(robot, x0)
    assert res.save(tmp_path / "run") == tmp_path / "run.npz"
    assert res.save(tmp_path / "run.dat") == tmp_path / "run.dat.npz"
    assert res.save(tmp_path / "run.npz") == tmp_path / "run.npz"  # replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.dat.npz", "run.npz"]


def test_what_failed_runs_keep_saves_and_loads(tmp_path: Path) -> None:
    """A diverged run's partial record and the members of a batch that diverged, passed a
    joint limit or whose controller raised are cut after their last completed sample (no NaN
    rows): each is saved and loaded back bit for bit under the rules a loaded file meets."""
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state([0.1, 0.2])

    def wild(t: float, m: ep.Measurement) -> np.ndarray:
        return 5e3 * m.theta  # positive feedback: the state runs away

    def broken(t: float, m: ep.Measurement) -> np.ndarray:
        if t > 0.05:
            raise ZeroDivisionError("no")
        return np.zeros(2)

    reach = control.JointPD(robot, [0.3, robot.arm.upper_limits[1] + 0.5], 200.0, 8.0)
    kwargs: dict[str, Any] = {"joint_limits": "error", "divergence_limit": 100.0}
    with pytest.raises(ep.SimulationDiverged) as err:
        ep.simulate(robot, wild, x0, 0.3, **kwargs)
    batch = ep.simulate_batch(robot, [wild, reach, broken], np.array([x0] * 3), 0.3, **kwargs)
    assert batch.status.tolist() == ["diverged", "error", "error"]
    for i, partial in enumerate([err.value.result, *batch]):
        assert partial.success is False and 0 < len(partial.time) < 301
        back = ep.load_result(partial.save(tmp_path / f"failed{i}.npz"))
        assert_same_record(partial, back)
