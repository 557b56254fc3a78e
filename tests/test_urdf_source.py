"""Reading URDFs safely: meshes only from allowed folders, simple shapes instead, size limits."""

from __future__ import annotations

import base64
import json
import os
import re
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import built_meshes

import elastic_pin as ep
from elastic_pin.urdf_source import DEFAULT_MAX_JOINTS, DEFAULT_MAX_LINKS, read_urdf

MARKER = "ELASTIC_PIN_SECRET_7f3a9c"


def stl(name: str) -> str:
    """An ASCII STL triangle whose solid is called ``name`` (the text a reader would embed)."""
    return (
        f"solid {name}\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n"
        "   vertex 0.1 0 0\n   vertex 0 0.1 0\n  endloop\n endfacet\n"
        f"endsolid {name}\n"
    )


def urdf(visuals: list[str], *, collision: str = "", links: int = 1) -> str:
    """A chain of ``links`` revolute links; the last carries the given <visual> elements."""
    inertial = (
        '<inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/>'
        '<inertia ixx="0.0216666667" iyy="0.0166666667" izz="0.0083333333" ixy="0" ixz="0" '
        'iyz="0"/></inertial>'
    )
    parts = ['<robot name="probe">', '<link name="base"/>']
    for i in range(1, links + 1):
        body = "".join(visuals) + collision if i == links else ""
        parts.append(f'<link name="l{i}">{inertial}{body}</link>')
        parent = "base" if i == 1 else f"l{i - 1}"
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{i}"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>'
            '<limit lower="-2" upper="2" effort="10" velocity="5"/></joint>'
        )
    parts.append("</robot>")
    return "\n".join(parts)


def visual(filename: str) -> str:
    return (
        '<visual><origin xyz="0 0 0.05"/>'
        f'<geometry><mesh filename="{filename}"/></geometry></visual>'
    )


@pytest.fixture
def layout(tmp_path: Path) -> dict[str, Path]:
    """A robot folder with its own mesh, and a secret file elsewhere that is a valid mesh."""
    robot = tmp_path / "robot"
    (robot / "meshes").mkdir(parents=True)
    (robot / "meshes" / "own.stl").write_text(stl("own"))
    secret = tmp_path / "elsewhere" / "secret.stl"
    secret.parent.mkdir()
    secret.write_text(stl(MARKER))
    (robot / "meshes" / "link_to_secret.stl").symlink_to(secret)
    return {"robot": robot, "secret": secret}


def page_bytes(html: str) -> bytes:
    """Everything an exported page carries: its text and its decoded scene commands."""
    match = re.search(r"var commands = (\[.*?\]);", html, re.S)
    assert match
    return html.encode() + b"".join(base64.b64decode(c) for c in json.loads(match.group(1)))


def leaks(html: str, text: str) -> bool:
    """Whether ``text`` is in the page: plain or base64 at any alignment, in the page's text or
    in its decoded scene commands (which carry textures as base64 data URIs)."""
    data = page_bytes(html)
    if text.encode() in data:
        return True
    commands = data.decode("latin-1")
    for shift in range(3):
        encoded = base64.b64encode(b"\0" * shift + text.encode()).decode()
        core = encoded[4 * ((shift + 2) // 3) : -4]  # the part no neighbour byte changes
        if core in html or core in commands:
            return True
    return False


def export(arm: ep.Arm, path: Path) -> str:
    viewer = ep.Viewer(arm)
    q = np.zeros((3, arm.nv))
    return viewer.export_html(q, path, dt=0.1).read_text(encoding="utf-8")


# -- mesh locations ---------------------------------------------------------------------------

_REFUSED = {
    "absolute": lambda s: str(s),
    "file URI": lambda s: s.as_uri(),
    "escape": lambda s: "../elsewhere/secret.stl",
    "symlink out": lambda s: "meshes/link_to_secret.stl",
    "device": lambda s: "/dev/zero",
    "pipe inside": lambda s: "meshes/pipe.stl",
    "unresolved package": lambda s: "package://nowhere/meshes/x.stl",
    "package escape": lambda s: "package://tools/../../elsewhere/secret.stl",
    "url": lambda s: "https://example.org/mesh.stl",
}


def test_meshes_outside_the_allowed_folders_are_refused_and_never_embedded(
    layout: dict[str, Path], tmp_path: Path
) -> None:
    path = layout["robot"] / "probe.urdf"
    os.mkfifo(layout["robot"] / "meshes" / "pipe.stl")
    packages = tmp_path / "packages"
    (packages / "tools").mkdir(parents=True)
    filenames = [make(layout["secret"]) for make in _REFUSED.values()]
    path.write_text(urdf([visual("meshes/own.stl"), *(visual(f) for f in filenames)]))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = ep.load_arm(path, package_dirs=[packages])
    fallback = [w for w in caught if issubclass(w.category, ep.MeshFallbackWarning)]
    assert len(fallback) == 1  # one warning for the file, at load time
    assert str(path) in str(fallback[0].message)
    source = arm.urdf_source
    assert source is not None
    assert [m.filename for m in source.refused] == filenames
    assert [m.path for m in source.meshes if m.path is not None] == [
        (layout["robot"] / "meshes" / "own.stl").resolve()
    ]
    reasons = dict(zip(_REFUSED, (m.reason or "" for m in source.refused), strict=True))
    for case in ("absolute", "file URI", "escape", "symlink out", "device", "package escape"):
        assert "outside the URDF's folder and package_dirs" in reasons[case], case
    assert "not a regular file" in reasons["pipe inside"]
    assert "not found" in reasons["unresolved package"]
    assert "scheme 'https'" in reasons["url"]
    assert str(layout["secret"]) not in source.xml
    html = export(arm, tmp_path / "replay.html")
    assert not leaks(html, MARKER)
    assert leaks(html, "own")  # the mesh inside the folder is drawn: the check can see meshes


def test_allow_external_meshes_admits_them(layout: dict[str, Path], tmp_path: Path) -> None:
    path = layout["robot"] / "probe.urdf"
    path.write_text(urdf([visual(str(layout["secret"])), visual(layout["secret"].as_uri())]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ep.MeshFallbackWarning)
        arm = ep.load_arm(path, allow_external_meshes=True)
    assert arm.urdf_source is not None and not arm.urdf_source.refused
    # Devices stay refused: only regular files are ever read.
    path.write_text(urdf([visual("/dev/zero")]))
    with pytest.warns(ep.MeshFallbackWarning, match="/dev/zero is not a regular file"):
        ep.load_arm(path, allow_external_meshes=True)
    # The same test as above, with the file admitted: the marker is found, so it can fail.
    assert leaks(export(arm, tmp_path / "replay.html"), MARKER)


def test_package_uris_resolve_in_package_dirs(tmp_path: Path) -> None:
    package = tmp_path / "share" / "my_robot"
    (package / "meshes").mkdir(parents=True)
    (package / "meshes" / "link.stl").write_text(stl("packaged"))
    robot = tmp_path / "urdf_folder"
    robot.mkdir()
    path = robot / "probe.urdf"
    path.write_text(urdf([visual("package://my_robot/meshes/link.stl")]))
    for dirs in ([tmp_path / "share"], [package], str(tmp_path / "share")):
        arm = ep.load_arm(path, package_dirs=dirs)
        assert arm.urdf_source is not None
        (mesh,) = arm.urdf_source.meshes
        assert mesh.path == (package / "meshes" / "link.stl").resolve()
    with pytest.warns(ep.MeshFallbackWarning, match="package_dirs"):
        arm = ep.load_arm(path)
    with pytest.raises(ep.InvalidArgument, match="package_dirs"):
        ep.load_arm(path, package_dirs=[tmp_path / "missing"])


def test_refused_visual_becomes_the_links_collision_shape_or_inertia_box(
    layout: dict[str, Path],
) -> None:
    path = layout["robot"] / "probe.urdf"
    collision = (
        '<collision><origin xyz="0 0 0.07" rpy="0 0 0"/>'
        '<geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>'
    )
    path.write_text(urdf([visual("/dev/null")], collision=collision))
    with pytest.warns(ep.MeshFallbackWarning):
        arm = ep.load_arm(path)
    assert arm.urdf_source is not None
    shape = ET.fromstring(arm.urdf_source.xml).find("link[@name='l1']/visual")
    assert shape is not None
    assert shape.find("geometry/cylinder") is not None
    assert shape.find("origin").get("xyz") == "0 0 0.07"  # type: ignore[union-attr]

    path.write_text(urdf([visual("/dev/null")]))
    with pytest.warns(ep.MeshFallbackWarning):
        arm = ep.load_arm(path)
    assert arm.urdf_source is not None
    box = ET.fromstring(arm.urdf_source.xml).find("link[@name='l1']/visual/geometry/box")
    assert box is not None
    # The inertia is a uniform 2 kg box of sides 0.1 × 0.2 × 0.3 m: I = m (b² + c²)/12, ...
    assert sorted(float(v) for v in box.get("size", "").split()) == pytest.approx(
        [0.1, 0.2, 0.3], rel=1e-7
    )
    geom = pin.buildGeomFromUrdfString(arm.model, arm.urdf_source.xml, pin.GeometryType.VISUAL)
    (obj,) = geom.geometryObjects
    assert np.allclose(obj.placement.translation, [0.0, 0.0, 0.1])  # at the centre of mass


def test_collada_texture_outside_is_refused(layout: dict[str, Path], tmp_path: Path) -> None:
    ns = "http://www.collada.org/2005/11/COLLADASchema"
    for texture, refused in ((str(layout["secret"]), True), ("own.png", False)):
        dae = layout["robot"] / "meshes" / "textured.dae"
        dae.write_text(
            f'<COLLADA xmlns="{ns}" version="1.4.1"><library_images><image id="t">'
            f"<init_from>{texture}</init_from></image></library_images></COLLADA>"
        )
        (layout["robot"] / "meshes" / "own.png").write_bytes(b"\x89PNG")
        path = layout["robot"] / "probe.urdf"
        path.write_text(urdf([visual("meshes/textured.dae")]))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            arm = ep.load_arm(path)
        assert arm.urdf_source is not None
        assert bool(arm.urdf_source.refused) is refused
        assert len(caught) == int(refused)


def test_wavefront_material_library_outside_is_refused(layout: dict[str, Path]) -> None:
    obj = layout["robot"] / "meshes" / "part.obj"
    obj.write_text(f"mtllib {layout['secret']}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    path = layout["robot"] / "probe.urdf"
    path.write_text(urdf([visual("meshes/part.obj")]))
    with pytest.warns(ep.MeshFallbackWarning, match="outside"):
        ep.load_arm(path)


def test_unreadable_mesh_inside_the_folder_draws_sticks_not_an_error(
    layout: dict[str, Path], tmp_path: Path
) -> None:
    (layout["robot"] / "meshes" / "broken.stl").write_text("not a mesh at all\n")
    path = layout["robot"] / "probe.urdf"
    path.write_text(urdf([visual("meshes/broken.stl")]))
    arm = ep.load_arm(path)  # the file exists and lies inside: accepted at load time
    with pytest.warns(ep.MeshFallbackWarning, match="sticks"):
        html = export(arm, tmp_path / "replay.html")
    assert "/link/visuals/joint_" in page_bytes(html).decode("latin-1")


# -- example-robot-data by path ----------------------------------------------------------------


@pytest.mark.parametrize(
    "relative",
    ["xarm_description/urdf/xarm7.urdf", "panda_description/urdf/panda.urdf"],
)
def test_example_robot_data_by_path_exports_every_mesh(relative: str, tmp_path: Path) -> None:
    path = ep.example_robot_data_dir() / relative
    with warnings.catch_warnings():
        warnings.simplefilter("error", ep.MeshFallbackWarning)
        arm = ep.load_arm(path)
    assert arm.urdf_source is not None
    assert arm.urdf_source.meshes and not arm.urdf_source.refused
    page = tmp_path / "replay.html"
    export(arm, page)
    geom = pin.buildGeomFromUrdfString(arm.model, arm.urdf_source.xml, pin.GeometryType.VISUAL)
    built = built_meshes(page, time_budget_ms=3000)
    # Every visual geometry object becomes three.js meshes: one per STL file, one or more per
    # Collada file (panda's hold several).
    if all(g.meshPath.lower().endswith(".stl") for g in geom.geometryObjects):
        assert built == len(geom.geometryObjects)
    else:
        assert built >= len(geom.geometryObjects)


# -- size limits --------------------------------------------------------------------------------


def chain(tmp_path: Path, moving: int, fixed: int = 0) -> Path:
    parts = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, moving + fixed + 1):
        parts.append(
            f'<link name="l{i}"><inertial><mass value="1"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
            "</inertial></link>"
        )
        kind = "revolute" if i <= moving else "fixed"
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="l{i - 1}"/>'
            f'<child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        )
    parts.append("</robot>")
    path = tmp_path / f"chain_{moving}_{fixed}.urdf"
    path.write_text("\n".join(parts))
    return path


def test_urdfs_that_would_crash_or_exhaust_pinocchio_are_refused(tmp_path: Path) -> None:
    # A chain of 1000 links (999 moving joints): createData would need about 24 GB.
    with pytest.raises(ep.URDFError, match=f"max_joints={DEFAULT_MAX_JOINTS}"):
        ep.load_arm(chain(tmp_path, 999))
    # 6000 links in a chain: the parser's recursion overflows the stack (a segfault).
    with pytest.raises(ep.URDFError, match=f"max_links={DEFAULT_MAX_LINKS}"):
        ep.load_arm(chain(tmp_path, 2, 6000))
    with pytest.raises(ep.URDFError, match="max_file_size=1000"):
        ep.load_arm(chain(tmp_path, 2, 10), max_file_size=1000)


def test_limits_can_be_raised(tmp_path: Path) -> None:
    path = chain(tmp_path, 12, 30)
    with pytest.raises(ep.URDFError, match="pass a larger max_joints="):
        ep.load_arm(path, max_joints=10)
    with pytest.raises(ep.URDFError, match="43 links"):
        ep.load_arm(path, max_links=40)
    assert ep.load_arm(path, max_joints=12, max_links=43).nv == 12


@pytest.mark.parametrize("value", [0, -3, 2.5, True, "100", None])
def test_limits_must_be_positive_integers(value: object, tmp_path: Path) -> None:
    with pytest.raises(ep.InvalidArgument, match="`max_links` must be a positive integer"):
        ep.load_arm(chain(tmp_path, 2), max_links=value)  # type: ignore[arg-type]


def test_every_example_robot_data_urdf_is_within_the_default_limits() -> None:
    files = sorted(ep.example_robot_data_dir().rglob("*.urdf"))
    assert len(files) > 50
    biggest = 0
    for path in files:
        if path.name == "ur3.urdf":  # an empty <robot> that xacro left behind
            with pytest.raises(ep.URDFError, match="has no <link>"):
                read_urdf(path)
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ep.MeshFallbackWarning)
            source = read_urdf(path)
        root = ET.fromstring(source.xml)
        moving = [j for j in root.findall("joint") if j.get("type") != "fixed"]
        biggest = max(biggest, len(moving))
    assert biggest == 101  # tiago_dual, half the default limit


def test_document_type_declarations_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "laughs.urdf"
    path.write_text(
        '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa">'
        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><robot name="x">&b;</robot>'
    )
    with pytest.raises(ep.URDFError, match="DOCTYPE"):
        ep.load_arm(path)


def test_not_a_regular_file_or_not_a_robot(tmp_path: Path) -> None:
    with pytest.raises(ep.URDFError, match="not a regular file"):
        read_urdf("/dev/zero")
    path = tmp_path / "other.urdf"
    path.write_text("<sdf/>")
    with pytest.raises(ep.URDFError, match="not <robot>"):
        ep.load_arm(path)


def test_bare_arm_with_urdf_path_obeys_the_same_rules(layout: dict[str, Path]) -> None:
    path = layout["robot"] / "probe.urdf"
    path.write_text(urdf([visual(str(layout["secret"]))]))
    model = pin.buildModelFromUrdf(str(path))
    with pytest.warns(ep.MeshFallbackWarning):
        arm = ep.Arm(model, urdf_path=path)
    assert arm.urdf_source is not None and len(arm.urdf_source.refused) == 1
    assert os.fspath(arm.urdf_path) == os.fspath(path)
