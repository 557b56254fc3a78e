"""Reading a URDF safely: size limits before parsing, meshes only from allowed folders.

A URDF is often someone else's file, and the viewer embeds every mesh it draws into an HTML
page that users share. :func:`read_urdf` therefore reads the file once, before Pinocchio sees
it, and returns a :class:`URDFSource`: the URDF text with every ``<mesh filename=...>``
rewritten to an absolute path that was checked, or replaced by a simple shape. The rules:

- **Size** (checked before any parsing): at most ``max_file_size`` bytes, ``max_links`` links
  and joints and ``max_joints`` moving joints. Pinocchio's ``createData`` grows with the cube
  of the number of degrees of freedom (on a 2-core, 24 GB machine: 150 joints 0.3 GB and 0.1 s,
  250 joints 1.1 GB and 0.8 s, 400 joints 4.1 GB and 9 s; 1000 exhaust the memory) and its
  parser recurses once per link (a chain of 4000 links overflows the default 8 MB stack). The
  defaults admit every arm and humanoid of example-robot-data (at most 130 links and 101
  moving joints) with room to spare; each limit is a keyword of :func:`read_urdf` and
  :func:`~elastic_pin.arm.load_arm`.
- **Meshes**: ``package://PKG/rest`` is looked up as ``DIR/PKG/rest`` (or ``DIR/rest`` when
  ``DIR`` is itself named ``PKG``) in the given package directories; relative paths are taken
  from the URDF's folder; absolute paths and ``file://`` URIs are used only when they lie inside
  the URDF's folder or a package directory. Symbolic links are followed before the check, so a
  link cannot lead out; only regular files are read (no devices or pipes). A Collada mesh is
  accepted only if its texture images pass the same test (the viewer embeds them too), a
  Wavefront mesh only if its material libraries do. ``allow_external_meshes=True`` lifts the
  folder test (files must still exist and be regular).
- **Fallback**: a refused or missing mesh becomes a box of the link's inertia (the box of
  uniform density with the same mass and principal moments, in the principal axes), or the
  link's own primitive collision shape for a visual, or a 2 cm sphere for a massless link; one
  :class:`~elastic_pin.errors.MeshFallbackWarning` lists them all when the file is read.
- **XML**: every XML file read here, the URDF and each Collada mesh, goes through
  :func:`checked_xml`: decoded as an XML parser decodes it (byte order mark, then the
  declaration's encoding), refused if it has a document type declaration or an entity
  declaration in any spelling (so no entity can expand, internal or external, whatever the
  parser that reads the file later), then parsed by a parser that refuses them too. A Collada
  mesh with a ``<!DOCTYPE`` is drawn as a simple shape. :func:`check_mesh` tells whether an
  accepted mesh still passes (the viewer asks again just before it reads the files).
- **Tree**: :func:`~elastic_pin.urdf_tree.normalize_tree` checks the kinematic tree (one parent
  per link, no loop, nonzero axes, ordered limits, finite non-negative masses, ...) with messages
  that name the joint or link at fault, and rewrites continuous joints as revolute joints whose
  limits become infinite after parsing.
"""

from __future__ import annotations

import codecs
import functools
import math
import os
import re
import stat
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlparse
from xml.parsers import expat

import numpy as np
import pinocchio as pin

from .errors import InvalidArgument, MeshFallbackWarning, URDFError
from .urdf_tree import normalize_tree

__all__ = [
    "DEFAULT_MAX_FILE_SIZE",
    "DEFAULT_MAX_JOINTS",
    "DEFAULT_MAX_LINKS",
    "MeshReference",
    "URDFSource",
    "check_mesh",
    "checked_xml",
    "read_urdf",
]

#: Largest URDF file read by default [bytes] (example-robot-data's largest is 0.2 MB).
DEFAULT_MAX_FILE_SIZE = 16 * 2**20
#: Most links (and most joints of any type) accepted by default.
DEFAULT_MAX_LINKS = 1000
#: Most moving (non-fixed) joints accepted by default.
DEFAULT_MAX_JOINTS = 200

_FALLBACK_SPHERE_RADIUS = 0.02  # [m], for a link with no mass to size a box from
_BOX_SIDE_LIMITS = (0.005, 5.0)  # [m], keeps a box from a degenerate inertia visible and sane
_PRIMITIVES = ("box", "cylinder", "sphere")

# Byte order marks and, without one, the first bytes of "<?xm" (XML 1.0 appendix F); the UTF-32
# marks before the UTF-16 ones they begin with. Expat reads the UTF-16 ones alike, and no UTF-32.
_BOMS = (
    (b"\x00\x00\xfe\xff", "utf-32-be"),
    (b"\xff\xfe\x00\x00", "utf-32-le"),
    (b"\xef\xbb\xbf", "utf-8"),
    (b"\xfe\xff", "utf-16-be"),
    (b"\xff\xfe", "utf-16-le"),
)
_UNMARKED = (
    (b"\x00\x00\x00<", "utf-32-be"),
    (b"<\x00\x00\x00", "utf-32-le"),
    (b"\x00<", "utf-16-be"),
    (b"<\x00", "utf-16-le"),
)
_XML_SPACE = "[ \t\r\n]"
_DECLARATION = re.compile(
    f"<\\?xml{_XML_SPACE}+version{_XML_SPACE}*={_XML_SPACE}*(?:\"[^\"]*\"|'[^']*')"
    f"(?:{_XML_SPACE}+encoding{_XML_SPACE}*={_XML_SPACE}*(?:\"([^\"]*)\"|'([^']*)'))?"
)
# Markup that only a document type declaration holds, in any case and with any space after
# "<!" (expat accepts only "<!DOCTYPE", other parsers are laxer). Found even in a comment.
_DTD_MARKUP = re.compile(r"<!\s*(DOCTYPE|ENTITY|ELEMENT|ATTLIST|NOTATION)", re.IGNORECASE)
# Deepest element nesting accepted: a URDF needs 5 levels, a Collada scene a few dozen, and
# ElementTree's serializer recurses once per level (Python's stack allows about 1000).
_MAX_DEPTH = 256
_EXPAT_REFUSED = (
    "StartDoctypeDeclHandler",
    "EntityDeclHandler",
    "UnparsedEntityDeclHandler",
    "NotationDeclHandler",
    "ElementDeclHandler",
    "AttlistDeclHandler",
    "ExternalEntityRefHandler",
    "SkippedEntityHandler",
)


@dataclass(frozen=True)
class MeshReference:
    """One ``<mesh>`` of a URDF and what became of it.

    Attributes:
        link: Name of the link that carries it.
        element: ``"visual"`` or ``"collision"``.
        filename: The ``filename`` attribute as written in the URDF.
        path: The file it resolved to, or ``None`` when it was refused.
        reason: Why it was refused (``None`` when accepted).
    """

    link: str
    element: str
    filename: str
    path: Path | None
    reason: str | None = None


@dataclass(frozen=True)
class URDFSource:
    """A URDF read by :func:`read_urdf`: checked text and the fate of its meshes.

    Attributes:
        path: The URDF file.
        xml: The URDF text with every accepted mesh as an absolute path and every refused one
            replaced by a primitive shape; what Pinocchio and the viewer parse.
        package_dirs: Folders searched for ``package://`` URIs (resolved).
        meshes: Every mesh reference, accepted or refused.
        allow_external_meshes: Whether meshes outside the allowed folders were admitted.
        continuous_joints: The joints the file declares continuous; ``xml`` has them as
            revolute joints whose limits :func:`~elastic_pin.urdf_tree.build_model` makes
            infinite.
    """

    path: Path
    xml: str
    package_dirs: tuple[Path, ...]
    meshes: tuple[MeshReference, ...]
    allow_external_meshes: bool = False
    continuous_joints: tuple[str, ...] = ()

    @property
    def refused(self) -> tuple[MeshReference, ...]:
        """The meshes replaced by a primitive shape."""
        return tuple(m for m in self.meshes if m.path is None)

    @property
    def roots(self) -> tuple[Path, ...]:
        """The folders meshes may come from (the URDF's folder and the package directories)."""
        return (self.path.resolve().parent, *self.package_dirs)


def _limit(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise InvalidArgument(f"`{name}` must be a positive integer, got {value!r}")
    return value


def read_urdf(
    path: str | os.PathLike[str],
    *,
    package_dirs: Iterable[str | os.PathLike[str]] = (),
    allow_external_meshes: bool = False,
    max_links: int = DEFAULT_MAX_LINKS,
    max_joints: int = DEFAULT_MAX_JOINTS,
    max_file_size: int = DEFAULT_MAX_FILE_SIZE,
) -> URDFSource:
    """Read, check and sanitize a URDF file (see the module docstring for the rules).

    Args:
        path: The URDF file.
        package_dirs: Folders that hold the packages named by ``package://`` URIs.
        allow_external_meshes: Admit mesh files outside the URDF's folder and the package
            directories (only for URDFs you trust: the viewer embeds those files in its pages).
        max_links: Most links, and most joints of any type.
        max_joints: Most moving (non-fixed) joints.
        max_file_size: Largest file in [bytes].

    Returns:
        The checked text and the list of meshes.

    Raises:
        URDFError: The file is not a regular file, exceeds a limit (the message says which
            keyword raises it), is refused by :func:`checked_xml` (not well-formed, a
            ``<!DOCTYPE`` or ``<!ENTITY``, an encoding it contradicts), is no ``<robot>``, or
            its kinematic tree, joint limits or inertias are broken (see
            :func:`~elastic_pin.urdf_tree.normalize_tree`).
        InvalidArgument: A limit is not a positive integer, or a package directory does not
            exist.
    """
    max_links = _limit("max_links", max_links)
    max_joints = _limit("max_joints", max_joints)
    max_file_size = _limit("max_file_size", max_file_size)
    file = Path(path).expanduser()
    dirs = _package_dirs(package_dirs)
    try:
        info = file.stat()
    except OSError as exc:
        raise URDFError(f"cannot read URDF file {file}: {exc}") from exc
    if not stat.S_ISREG(info.st_mode):
        raise URDFError(f"URDF file {file} is not a regular file")
    if info.st_size > max_file_size:
        raise URDFError(_over(file, f"is {info.st_size} bytes", "max_file_size", max_file_size))
    with file.open("rb") as fh:
        data = fh.read(max_file_size + 1)
    if len(data) > max_file_size:  # the file grew while it was read
        raise URDFError(_over(file, "is larger", "max_file_size", max_file_size))
    root = checked_xml(data, f"URDF file {file}")
    if root.tag != "robot":
        raise URDFError(f"URDF file {file}: the root element is <{root.tag}>, not <robot>")
    links = root.findall("link")
    joints = root.findall("joint")
    moving = [j for j in joints if j.get("type", "") != "fixed"]
    if len(links) > max_links:
        raise URDFError(_over(file, f"has {len(links)} links", "max_links", max_links))
    if len(joints) > max_links:
        raise URDFError(_over(file, f"has {len(joints)} joints", "max_links", max_links))
    if len(moving) > max_joints:
        raise URDFError(_over(file, f"has {len(moving)} moving joints", "max_joints", max_joints))
    continuous = normalize_tree(root, file)

    urdf_dir = file.resolve().parent
    roots = (urdf_dir, *dirs)
    meshes: list[MeshReference] = []
    for link in links:
        for element in ("visual", "collision"):
            for node in link.findall(element):
                mesh = node.find("geometry/mesh")
                if mesh is None:
                    continue
                ref = _resolve(
                    link.get("name", ""),
                    element,
                    mesh.get("filename", ""),
                    urdf_dir,
                    dirs,
                    roots,
                    allow_external_meshes,
                )
                meshes.append(ref)
                if ref.path is not None:
                    mesh.set("filename", str(ref.path))
                else:
                    _replace_with_primitive(link, node)
    refused = [m for m in meshes if m.path is None]
    if refused:
        lines = "; ".join(
            f"{m.link} ({m.element}) {m.filename!r}: {m.reason}" for m in refused[:10]
        )
        more = f"; and {len(refused) - 10} more" if len(refused) > 10 else ""
        warnings.warn(
            MeshFallbackWarning(
                f"URDF file {file}: {len(refused)} mesh(es) drawn as simple shapes instead: "
                f"{lines}{more}"
            ),
            stacklevel=3,
        )
    return URDFSource(
        path=file,
        xml=ET.tostring(root, encoding="unicode"),
        package_dirs=dirs,
        meshes=tuple(meshes),
        allow_external_meshes=bool(allow_external_meshes),
        continuous_joints=continuous,
    )


class _Refused(Exception):
    """Raised inside the expat handlers: the document declares what checked_xml refuses."""


def checked_xml(data: bytes, source: str) -> ET.Element:
    """Parse an XML document that may come from anyone, refusing DTDs and entities.

    The bytes are decoded as an XML parser decodes them: a byte order mark (UTF-8, UTF-16 or
    UTF-32, either byte order) or else the first bytes of ``<?xml`` (XML 1.0 appendix F) give
    the family, then the XML declaration's ``encoding`` (which must agree with a mark); UTF-8
    without either. The text is refused if it holds ``<!DOCTYPE``, ``<!ENTITY``,
    ``<!ELEMENT``, ``<!ATTLIST`` or ``<!NOTATION`` in any case and with any space after the
    ``<!`` (even in a comment: no URDF or mesh needs them, and a reader laxer than expat might
    act on them), in the decoded text and in the bytes read as Latin-1 (what a reader that
    ignores the declaration sees), and is then parsed by expat with every DTD handler raising,
    so no entity is declared, expanded or fetched. Comments and processing instructions are
    dropped, as :func:`xml.etree.ElementTree.fromstring` drops them.

    Args:
        data: The file's bytes.
        source: What the messages call the document, e.g. ``"URDF file robot.urdf"``.

    Returns:
        The root element (namespaced tags as ``{uri}name``, as ElementTree writes them).

    Raises:
        URDFError: The bytes are not text in the encoding they declare, the declaration
            contradicts the byte order mark, the text has a document type or entity
            declaration, nests elements deeper than 256 levels, or is not well-formed XML. The
            message starts with ``source``.
    """
    text = _decoded_xml(data, source)
    for view in (text, data.decode("latin-1")):  # also as raw bytes, for readers that guess
        match = _DTD_MARKUP.search(view)
        if match is not None:
            raise URDFError(
                f"{source} has a document type declaration ({match.group(0)!r}); elastic-pin "
                "refuses <!DOCTYPE> and <!ENTITY> in every XML file it reads, so that no "
                "entity can expand or read another file (a URDF or a Collada mesh needs none)"
            )
    return _parse_xml(text, source)


def _decoded_xml(data: bytes, source: str) -> str:
    family, start = None, 0
    for mark, name in _BOMS:
        if data.startswith(mark):
            family, start = name, len(mark)
            break
    else:
        for first, name in _UNMARKED:
            if data.startswith(first):
                family = name
                break
    head = data[start : start + 1024].decode(family or "latin-1", errors="replace")
    declaration = _DECLARATION.match(head)
    declared = None if declaration is None else (declaration.group(1) or declaration.group(2))
    encoding = family or "utf-8"
    if declared is not None:
        try:
            named = codecs.lookup(declared).name
        except LookupError:
            raise URDFError(
                f"{source} declares the encoding {declared!r}, which Python does not know"
            ) from None
        wide = named.startswith(("utf-16", "utf-32"))
        if family is None and not wide:
            encoding = named
        elif family is None or not (named == family or family.startswith(named + "-")):
            told = "its byte order mark says" if start else "its first bytes are"
            raise URDFError(
                f"{source} declares the encoding {declared!r}, but {told} "
                f"{(family or 'utf-8').upper()}; the two must agree"
            )
    try:
        text = data[start:].decode(encoding)
    except UnicodeDecodeError as exc:
        raise URDFError(f"{source} is not valid {encoding.upper()} text: {exc}") from exc
    return text.removeprefix("\ufeff")


def _parse_xml(text: str, source: str) -> ET.Element:
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate(namespace_separator="}")
    parser.buffer_text = True
    parser.buffer_size = 2**20  # [characters]: a mesh's long number lists in few calls
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    depth = 0

    def refuse(*args: object) -> None:
        del args
        raise _Refused

    def start(name: str, attributes: dict[str, str]) -> None:
        nonlocal depth
        depth += 1
        if depth > _MAX_DEPTH:
            raise URDFError(f"{source} nests elements deeper than {_MAX_DEPTH} levels")
        builder.start(_xml_name(name), {_xml_name(k): v for k, v in attributes.items()})

    def end(name: str) -> None:
        nonlocal depth
        depth -= 1
        builder.end(_xml_name(name))

    for handler in _EXPAT_REFUSED:
        setattr(parser, handler, refuse)
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = builder.data
    try:
        parser.Parse(text, True)
    except _Refused:
        raise URDFError(
            f"{source} has a document type or entity declaration; elastic-pin refuses them in "
            "every XML file it reads"
        ) from None
    except expat.ExpatError as exc:
        raise URDFError(f"cannot parse {source}: {exc}") from exc
    return builder.close()


def _xml_name(name: str) -> str:
    return "{" + name if "}" in name else name


def _over(file: Path, what: str, keyword: str, limit: int) -> str:
    return (
        f"URDF file {file} {what}, over the limit {keyword}={limit} that keeps Pinocchio's "
        f"parser and memory safe; pass a larger {keyword}= to load_arm (or read_urdf) if you "
        "trust the file and have the memory"
    )


def _package_dirs(values: Iterable[str | os.PathLike[str]]) -> tuple[Path, ...]:
    if isinstance(values, (str, os.PathLike)):
        values = [values]
    dirs = []
    for value in values:
        folder = Path(value).expanduser()
        if not folder.is_dir():
            raise InvalidArgument(f"`package_dirs` entry {str(value)!r} is not a folder")
        dirs.append(folder.resolve())
    return tuple(dirs)


def _inside(path: Path, roots: Sequence[Path]) -> bool:
    return any(path.is_relative_to(root) for root in roots)


def _resolve(
    link: str,
    element: str,
    filename: str,
    urdf_dir: Path,
    package_dirs: Sequence[Path],
    roots: Sequence[Path],
    allow_external: bool,
) -> MeshReference:
    def refuse(reason: str) -> MeshReference:
        return MeshReference(link, element, filename, None, reason)

    if not filename:
        return refuse("no filename")
    candidates: list[tuple[Path, Sequence[Path]]] = []
    scheme = urlparse(filename).scheme
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        for folder in package_dirs:
            candidates.append((folder / package / rest, (folder,)))
            if folder.name == package:
                candidates.append((folder / rest, (folder,)))
        if not candidates:
            return refuse(f"package {package!r} needs package_dirs=[...] naming its folder")
    elif filename.startswith("file://"):
        candidates.append((Path(unquote(urlparse(filename).path)), roots))
    elif len(scheme) > 1:  # a URL scheme (a single letter is a Windows drive)
        return refuse(f"URI scheme {scheme!r} is not supported")
    else:
        given = Path(filename).expanduser()
        candidates.append((given if given.is_absolute() else urdf_dir / given, roots))
    outside = None
    for candidate, allowed in candidates:
        real = candidate.resolve()
        if not allow_external and not _inside(real, allowed):
            outside = real
            continue
        if not real.exists():
            continue
        if not real.is_file():
            return refuse(f"{real} is not a regular file")
        problem = check_mesh(real, roots, allow_external)
        if problem is not None:
            return refuse(problem)
        return MeshReference(link, element, filename, real)
    if outside is not None:
        return refuse(
            f"{outside} lies outside the URDF's folder and package_dirs "
            "(allow_external_meshes=True admits it)"
        )
    return refuse(
        "file not found" + (f" in {list(map(str, package_dirs))}" if package_dirs else "")
    )


def check_mesh(path: Path, roots: Sequence[Path], allow_external: bool = False) -> str | None:
    """Why the mesh file ``path`` is refused, or ``None`` when it may be read and embedded.

    The test :func:`read_urdf` applies to a resolved mesh, run again on what the file is now:
    ``path`` must be its own resolved path (no link leads elsewhere since), lie inside
    ``roots`` unless ``allow_external``, be a regular file, and its companion files must pass
    too: a Collada mesh must pass :func:`checked_xml` (no ``<!DOCTYPE``, no entity) and its
    texture images, a Wavefront mesh its material libraries, the folder test. The viewer asks
    this just before Pinocchio's viewer reads the files, so a mesh changed after loading is
    not read. The answer is cached per file identity (device, inode, size, modification and
    change times), so asking again costs a ``stat``.

    Args:
        path: The mesh file, as :class:`MeshReference` ``path`` gives it.
        roots: The folders meshes may come from (:attr:`URDFSource.roots`).
        allow_external: Lift the folder test (``allow_external_meshes``).

    Returns:
        The reason for refusing the mesh, or ``None``.
    """
    real = Path(path).resolve()
    if real != Path(path):
        return f"it now leads to {real}"
    if not allow_external and not _inside(real, roots):
        return f"{real} lies outside the URDF's folder and package_dirs"
    try:
        info = real.stat()
    except OSError as exc:
        return f"cannot read it: {exc}"
    if not stat.S_ISREG(info.st_mode):
        return f"{real} is not a regular file"
    identity = (info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns, info.st_ctime_ns)
    names = _companion_names(real, identity)
    if isinstance(names, str):
        return names
    for name in names:
        given = Path(name)
        companion = (given if given.is_absolute() else real.parent / given).resolve()
        if not allow_external and not _inside(companion, roots):
            return f"it refers to {companion}, outside the URDF's folder and package_dirs"
        if real.suffix.lower() == ".dae" and not companion.is_file():
            return f"its texture {companion} is not a regular file"
        if companion.exists() and not companion.is_file():
            return f"it refers to {companion}, not a regular file"
    return None


@functools.lru_cache(maxsize=1024)
def _companion_names(mesh: Path, identity: tuple[int, ...]) -> tuple[str, ...] | str:
    """The files a mesh refers to (Collada textures, Wavefront materials), or why it is refused.

    Cached on the file's identity: a Collada mesh is parsed once per process, not at every
    load of the arm (panda: 20 ms for its 10 MB of meshes); the change time is part of it since
    a writer can set the modification time back but not the change time. Where the names lead
    is checked afresh by :func:`check_mesh` each time (a texture may become a link).
    """
    del identity
    suffix = mesh.suffix.lower()
    if suffix == ".dae":
        try:
            tree = checked_xml(mesh.read_bytes(), "the Collada file")
        except OSError as exc:
            return f"cannot read it: {exc}"
        except URDFError as exc:
            return str(exc)
        # Pinocchio's meshcat visualizer embeds every <init_from> under <library_images>,
        # taken relative to the mesh's folder.
        return tuple(
            (e.text or "").strip()
            for images in tree.iter()
            if images.tag.endswith("library_images")
            for e in images.iter()
            if e.tag.endswith("init_from")
        )
    if suffix == ".obj":
        try:
            with mesh.open("rb") as fh:
                return tuple(
                    line.split(None, 1)[1].decode("utf-8", "replace").strip()
                    for line in fh
                    if line.startswith(b"mtllib") and len(line.split(None, 1)) == 2
                )
        except OSError as exc:
            return f"cannot read it: {exc}"
    return ()


def _replace_with_primitive(link: ET.Element, node: ET.Element) -> None:
    """Put a primitive in place of the refused mesh of ``node`` (a visual or collision)."""
    geometry = node.find("geometry")
    assert geometry is not None
    origin = node.find("origin")
    shape: ET.Element | None = None
    placement: ET.Element | None = origin
    if node.tag == "visual":
        for collision in link.findall("collision"):
            primitive = next(
                (g for g in collision.findall("geometry/*") if g.tag in _PRIMITIVES), None
            )
            if primitive is not None:
                shape, placement = primitive, collision.find("origin")
                break
    if shape is None:
        shape, placement = _inertia_box(link, origin)
    for child in list(geometry):
        geometry.remove(child)
    geometry.append(_copy(shape))
    if origin is not None:
        node.remove(origin)
    if placement is not None:
        node.insert(0, _copy(placement))


def _copy(element: ET.Element) -> ET.Element:
    return ET.fromstring(ET.tostring(element))


def _floats(text: str | None, count: int, default: float = 0.0) -> list[float]:
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        values = []
    return values if len(values) == count else [default] * count


def _inertia_box(
    link: ET.Element, origin: ET.Element | None
) -> tuple[ET.Element, ET.Element | None]:
    """The uniform box with the link's mass and principal moments, in its principal axes."""
    inertial = link.find("inertial")
    mass_node = None if inertial is None else inertial.find("mass")
    inertia = None if inertial is None else inertial.find("inertia")
    try:
        mass = float(mass_node.get("value", "0")) if mass_node is not None else 0.0
    except ValueError:
        mass = 0.0
    if inertial is None or inertia is None or not mass > 0.0 or not math.isfinite(mass):
        return ET.Element("sphere", radius=str(_FALLBACK_SPHERE_RADIUS)), origin
    try:
        ixx, iyy, izz, ixy, ixz, iyz = (
            float(inertia.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        )
    except ValueError:
        return ET.Element("sphere", radius=str(_FALLBACK_SPHERE_RADIUS)), origin
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if not np.all(np.isfinite(tensor)):
        return ET.Element("sphere", radius=str(_FALLBACK_SPHERE_RADIUS)), origin
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    # A uniform box of sides a, b, c has I_1 = m (b² + c²) / 12, ...: a² = 6 (I_2 + I_3 − I_1) / m.
    total = moments.sum()
    sides = np.sqrt(np.maximum(6.0 * (total - 2.0 * moments) / mass, 0.0))
    sides = np.clip(sides, *_BOX_SIDE_LIMITS)
    centre = inertial.find("origin")
    xyz = _floats(None if centre is None else centre.get("xyz"), 3)
    rpy = _floats(None if centre is None else centre.get("rpy"), 3)
    rotation = np.array(pin.rpy.rpyToMatrix(np.array(rpy))) @ axes
    box_rpy = pin.rpy.matrixToRpy(rotation)
    placement = ET.Element(
        "origin",
        xyz=" ".join(f"{v:.9g}" for v in xyz),
        rpy=" ".join(f"{v:.9g}" for v in box_rpy),
    )
    return ET.Element("box", size=" ".join(f"{v:.9g}" for v in sides)), placement
