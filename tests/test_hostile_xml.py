"""Hostile XML: no document type declaration or entity gets through, whatever the file and its
encoding.

Every XML file the library reads (the URDF and its Collada meshes) goes through
:func:`elastic_pin.urdf_source.checked_xml`. The attacks here are the ones that worked before it:
a Collada mesh inside the URDF's folder whose ``<library_images>`` came from an internal entity
(so a search of its bytes for ``library_images`` found nothing, while Pinocchio's viewer
expanded it and embedded ``/etc/passwd`` in the page), and a UTF-16 URDF whose ``<!DOCTYPE``
a check of the UTF-8 bytes did not see.
"""

from __future__ import annotations

import codecs
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from test_urdf_source import leaks, urdf, visual

import elastic_pin as ep
from elastic_pin.urdf_source import checked_xml

SECRET = "ELASTIC_PIN_XML_SECRET_51c2e8"
INSIDE = "ELASTIC_PIN_OWN_TEXTURE_90ab3d"
NS = "http://www.collada.org/2005/11/COLLADASchema"


def collada(images: str = "", doctype: str = "") -> str:
    """A Collada file with one triangle (one that assimp and three.js draw) and ``images``."""
    return (
        f'<?xml version="1.0" encoding="utf-8"?>{doctype}\n'
        f'<COLLADA xmlns="{NS}" version="1.4.1">{images}'
        '<library_geometries><geometry id="g"><mesh><source id="p">'
        '<float_array id="pa" count="9">0 0 0 0.1 0 0 0 0.1 0</float_array>'
        '<technique_common><accessor source="#pa" count="3" stride="3">'
        '<param name="X" type="float"/><param name="Y" type="float"/>'
        '<param name="Z" type="float"/></accessor></technique_common></source>'
        '<vertices id="v"><input semantic="POSITION" source="#p"/></vertices>'
        '<triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p>'
        "</triangles></mesh></geometry></library_geometries>"
        '<library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/>'
        "</node></visual_scene></library_visual_scenes>"
        '<scene><instance_visual_scene url="#s"/></scene></COLLADA>'
    )


def images(texture: str) -> str:
    return (
        f'<library_images><image id="t"><init_from>{texture}</init_from></image></library_images>'
    )


def entity_attack(texture: str) -> str:
    """The <library_images> of ``texture`` hidden in an internal entity ("&#108;" is "l")."""
    hidden = images(texture).replace('"', "'").replace("library_images", "&#108;ibrary_images")
    return collada("&imgs;", f'<!DOCTYPE COLLADA [<!ENTITY imgs "{hidden}">]>')


@pytest.fixture
def robot(tmp_path: Path) -> Path:
    """A robot folder with a URDF drawing meshes/part.dae, a texture of its own, and a secret
    file outside the folder."""
    folder = tmp_path / "robot"
    (folder / "meshes").mkdir(parents=True)
    (folder / "meshes" / "own.png").write_text(INSIDE)
    (tmp_path / "secret.png").write_text(SECRET)
    (folder / "probe.urdf").write_text(urdf([visual("meshes/part.dae")]))
    return folder


def load_and_export(folder: Path, **options: object) -> tuple[str, list[str]]:
    """Load the robot, export a replay; the page and the MeshFallbackWarning messages."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = ep.load_arm(folder / "probe.urdf", **options)  # type: ignore[arg-type]
        page = ep.Viewer(arm).export_html(np.zeros((3, arm.nv)), folder / "replay.html", dt=0.1)
    messages = [str(w.message) for w in caught if issubclass(w.category, ep.MeshFallbackWarning)]
    return page.read_text(encoding="utf-8"), messages


# -- Collada meshes --------------------------------------------------------------------------


def test_the_page_shows_textures_so_these_tests_can_see_a_leak(robot: Path) -> None:
    (robot / "meshes" / "part.dae").write_text(collada(images("own.png")))
    html, messages = load_and_export(robot)
    assert messages == []
    assert leaks(html, INSIDE)
    # The same texture path written outright to the secret, admitted: the page carries it.
    (robot / "meshes" / "part.dae").write_text(collada(images(str(robot.parent / "secret.png"))))
    html, _ = load_and_export(robot, allow_external_meshes=True)
    assert leaks(html, SECRET)


@pytest.mark.parametrize("allow_external_meshes", [False, True])
def test_an_entity_cannot_carry_a_texture_outside_into_the_page(
    robot: Path, allow_external_meshes: bool
) -> None:
    (robot / "meshes" / "part.dae").write_text(entity_attack(str(robot.parent / "secret.png")))
    html, messages = load_and_export(robot, allow_external_meshes=allow_external_meshes)
    assert not leaks(html, SECRET)
    (message,) = messages
    assert "meshes/part.dae" in message and "<!DOCTYPE" in message


def test_an_entity_cannot_carry_etc_passwd_into_the_page(robot: Path) -> None:
    passwd = Path("/etc/passwd")
    if not passwd.is_file() or len(passwd.read_text().splitlines()[0]) < 8:
        pytest.skip("no /etc/passwd to try")
    (robot / "meshes" / "part.dae").write_text(entity_attack("/etc/passwd"))
    html, messages = load_and_export(robot)
    assert not leaks(html, passwd.read_text().splitlines()[0])
    assert len(messages) == 1 and "DOCTYPE" in messages[0]


def test_an_external_entity_in_a_collada_mesh_is_refused(robot: Path) -> None:
    doctype = '<!DOCTYPE COLLADA [<!ENTITY ext SYSTEM "file:///etc/passwd">]>'
    (robot / "meshes" / "part.dae").write_text(collada(images("&ext;"), doctype))
    html, messages = load_and_export(robot)
    assert len(messages) == 1 and "DOCTYPE" in messages[0]
    assert "root:" not in html


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-be", "utf-32", "utf-8-sig"])
def test_the_entity_attack_is_refused_in_every_encoding(robot: Path, encoding: str) -> None:
    text = entity_attack(str(robot.parent / "secret.png"))
    text = text.replace('encoding="utf-8"', f'encoding="{encoding.removesuffix("-sig")}"')
    bom = codecs.BOM_UTF16_BE if encoding == "utf-16-be" else b""
    (robot / "meshes" / "part.dae").write_bytes(bom + text.encode(encoding))
    html, messages = load_and_export(robot)
    assert not leaks(html, SECRET)
    assert len(messages) == 1 and "DOCTYPE" in messages[0]


def test_a_mesh_given_an_entity_after_loading_is_not_read(robot: Path) -> None:
    mesh = robot / "meshes" / "part.dae"
    mesh.write_text(collada(images("own.png")))
    arm = ep.load_arm(robot / "probe.urdf")  # accepted as it is now
    mesh.write_text(entity_attack(str(robot.parent / "secret.png")))
    with pytest.warns(ep.MeshFallbackWarning, match="changed since the arm was loaded"):
        page = ep.Viewer(arm).export_html(np.zeros((3, arm.nv)), robot / "replay.html", dt=0.1)
    html = page.read_text(encoding="utf-8")
    assert not leaks(html, SECRET)
    assert not leaks(html, INSIDE)  # the arm is drawn as sticks: the mesh file is not read


def test_a_texture_turned_into_a_link_after_loading_is_not_read(robot: Path) -> None:
    (robot / "meshes" / "part.dae").write_text(collada(images("own.png")))
    arm = ep.load_arm(robot / "probe.urdf")
    (robot / "meshes" / "own.png").unlink()
    (robot / "meshes" / "own.png").symlink_to(robot.parent / "secret.png")
    with pytest.warns(ep.MeshFallbackWarning, match="outside the URDF's folder"):
        page = ep.Viewer(arm).export_html(np.zeros((3, arm.nv)), robot / "replay.html", dt=0.1)
    assert not leaks(page.read_text(encoding="utf-8"), SECRET)


# -- URDF files ------------------------------------------------------------------------------

ENTITY_URDF = urdf([]).replace(
    '<robot name="probe">', '<!DOCTYPE robot [<!ENTITY n "probe">]><robot name="&n;">'
)


@pytest.mark.parametrize(
    ("encoding", "bom"),
    [
        ("utf-16-le", codecs.BOM_UTF16_LE),
        ("utf-16-be", codecs.BOM_UTF16_BE),
        ("utf-16-le", b""),
        ("utf-32-le", codecs.BOM_UTF32_LE),
        ("utf-32-be", codecs.BOM_UTF32_BE),
        ("utf-8", codecs.BOM_UTF8),
    ],
)
@pytest.mark.parametrize("declared", [True, False])
def test_a_urdf_doctype_is_refused_in_every_encoding(
    tmp_path: Path, encoding: str, bom: bytes, declared: bool
) -> None:
    family = encoding[:6]
    head = f'<?xml version="1.0" encoding="{family}"?>' if declared else ""
    path = tmp_path / "probe.urdf"
    path.write_bytes(bom + (head + ENTITY_URDF).encode(encoding))
    with pytest.raises(ep.URDFError, match="DOCTYPE") as info:
        ep.load_arm(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("encoding", "bom"),
    [
        ("utf-16-le", codecs.BOM_UTF16_LE),
        ("utf-16-be", codecs.BOM_UTF16_BE),
        ("utf-16-be", b""),
        ("utf-32-le", codecs.BOM_UTF32_LE),
        ("utf-8", codecs.BOM_UTF8),
        ("latin-1", b""),
        ("cp1252", b""),
    ],
)
def test_a_urdf_without_doctype_loads_in_any_encoding(
    tmp_path: Path, encoding: str, bom: bytes
) -> None:
    declared = {"utf-16-le": "UTF-16", "utf-16-be": "utf-16", "utf-32-le": "UTF-32"}
    head = f'<?xml version="1.0" encoding="{declared.get(encoding, encoding)}"?>\n'
    text = head + urdf([]).replace('name="probe"', 'name="bras_articulé"')
    path = tmp_path / "probe.urdf"
    path.write_bytes(bom + text.encode(encoding))
    arm = ep.load_arm(path)
    assert arm.model.name == "bras_articulé"  # decoded as declared, not as UTF-8
    assert arm.nv == 1


@pytest.mark.parametrize(
    "doctype",
    [
        "<!doctype robot>",
        "<!DocType robot>",
        "<! DOCTYPE robot>",
        '<!DOCTYPE\n\t robot\r\n [\n\t<!ENTITY\tn\n"probe" >\n ]\n>',
        '<!ENTITY n "probe">',
        "<!-- <!DOCTYPE robot> -->",
        '<!DOCTYPE robot SYSTEM "file:///etc/passwd">',
        '<!DOCTYPE robot [<!ENTITY % p SYSTEM "file:///etc/passwd"> %p;]>',
    ],
)
def test_doctype_spellings_are_refused(tmp_path: Path, doctype: str) -> None:
    path = tmp_path / "probe.urdf"
    path.write_text(urdf([]).replace('<robot name="probe">', f'{doctype}<robot name="probe">'))
    with pytest.raises(ep.URDFError, match=r"DOCTYPE.*every XML file") as info:
        ep.load_arm(path)
    assert str(path) in str(info.value)


def test_a_latin1_file_with_a_doctype_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "probe.urdf"
    path.write_bytes(('<?xml version="1.0" encoding="latin-1"?>' + ENTITY_URDF).encode("latin-1"))
    with pytest.raises(ep.URDFError, match="DOCTYPE"):
        ep.load_arm(path)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (
            codecs.BOM_UTF16_LE
            + '<?xml version="1.0" encoding="utf-8"?><robot/>'.encode("utf-16-le"),
            "must agree",
        ),
        (codecs.BOM_UTF8 + b'<?xml version="1.0" encoding="latin-1"?><robot/>', "must agree"),
        (b'<?xml version="1.0" encoding="utf-16"?><robot/>', "must agree"),
        (b'<?xml version="1.0" encoding="klingon"?><robot/>', "klingon"),
        ('<?xml version="1.0"?><robot name="é"/>'.encode("latin-1"), "not valid UTF-8"),
        # 5000 levels were a RecursionError when the checked text was written out again.
        (b"<robot>" + b"<a>" * 5000 + b"</a>" * 5000 + b"</robot>", "deeper than 256"),
        (b"<robot name='&n;'/>", "undefined entity"),
    ],
)
def test_inconsistent_or_broken_xml_is_a_urdf_error(
    tmp_path: Path, data: bytes, match: str
) -> None:
    path = tmp_path / "probe.urdf"
    path.write_bytes(data)
    with pytest.raises(ep.URDFError, match=match) as info:
        ep.load_arm(path)
    assert str(path) in str(info.value)


def test_billion_laughs_is_refused_at_once(tmp_path: Path) -> None:
    lol = "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
    path = tmp_path / "probe.urdf"
    path.write_text(f'<!DOCTYPE robot [<!ENTITY l0 "lol">{lol}]><robot name="&l9;"/>')
    with pytest.raises(ep.URDFError, match="DOCTYPE"):
        ep.load_arm(path)


# -- checked_xml itself ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("encoding", "bom", "declared"),
    [
        ("utf-8", b"", None),
        ("utf-8", codecs.BOM_UTF8, "UTF-8"),
        ("utf-16-le", codecs.BOM_UTF16_LE, "UTF-16"),
        ("utf-16-be", codecs.BOM_UTF16_BE, None),
        ("latin-1", b"", "ISO-8859-1"),
        ("cp1252", b"", "windows-1252"),
    ],
)
def test_checked_xml_reads_what_elementtree_reads(
    encoding: str, bom: bytes, declared: str | None
) -> None:
    head = "" if declared is None else f"<?xml version='1.0' encoding='{declared}'?>"
    accents = "é" if encoding == "latin-1" else "é€"
    text = (
        f'{head}<COLLADA xmlns="{NS}" xmlns:x="urn:x"><!-- note --><a x:k="{accents}"> t<b/>'
        "u </a><?pi data?><c>&lt;&amp;&#x41;</c></COLLADA>"
    )
    data = bom + text.encode(encoding)
    expected = ET.tostring(ET.fromstring(data))
    assert ET.tostring(checked_xml(data, "probe")) == expected


@pytest.mark.parametrize("encoding", ["utf-8", "utf-16", "utf-32", "utf-7"])
def test_checked_xml_refuses_a_doctype_however_encoded(encoding: str) -> None:
    text = '<!DOCTYPE a [<!ENTITY e "x">]><a>&e;</a>'
    data = text.encode(encoding)
    if encoding == "utf-7":  # "<" is written "+ADw-": only the declaration says how to read it
        data = b'<?xml version="1.0" encoding="utf-7"?>' + data
    with pytest.raises(ep.URDFError, match=r"^my mesh has a document type declaration"):
        checked_xml(data, "my mesh")
