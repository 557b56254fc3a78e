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
- **XML**: documents with a ``<!DOCTYPE`` are refused (a URDF needs none; this rules out
  entity expansion whatever the XML parser).
- **Tree**: :func:`~elastic_pin.urdf_tree.normalize_tree` checks the kinematic tree (one parent
  per link, no loop, nonzero axes, ...) with messages that name the joint or link at fault, and
  rewrites continuous joints as revolute joints whose limits become infinite after parsing.
"""

from __future__ import annotations

import functools
import math
import os
import stat
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlparse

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
            keyword raises it), is not well-formed XML, has a ``<!DOCTYPE``, is no
            ``<robot>``, or its kinematic tree is broken (see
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
    if b"<!DOCTYPE" in data:
        raise URDFError(
            f"URDF file {file} declares a <!DOCTYPE>; URDF needs none and elastic-pin refuses "
            "document type declarations (entity expansion)"
        )
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise URDFError(f"cannot parse URDF file {file}: {exc}") from exc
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
        problem = _companion_files(real, roots, allow_external)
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


def _companion_files(mesh: Path, roots: Sequence[Path], allow_external: bool) -> str | None:
    """Why a mesh's companion files (Collada textures, Wavefront materials) refuse it, if so."""
    info = mesh.stat()
    return _checked_companions(mesh, info.st_mtime_ns, info.st_size, tuple(roots), allow_external)


@functools.lru_cache(maxsize=1024)
def _checked_companions(
    mesh: Path, mtime_ns: int, size: int, roots: tuple[Path, ...], allow_external: bool
) -> str | None:
    # Cached on the file's modification time and size: a Collada mesh is parsed once per
    # process, not at every load of the arm (panda: 20 ms for its 10 MB of meshes).
    del mtime_ns, size
    suffix = mesh.suffix.lower()
    if suffix == ".dae":
        data = mesh.read_bytes()
        if b"library_images" not in data:  # no textures: spare the XML parse
            return None
        try:
            tree = ET.fromstring(data)
        except ET.ParseError as exc:
            return f"cannot read the Collada file: {exc}"
        # Pinocchio's meshcat visualizer embeds every <init_from> under <library_images>,
        # taken relative to the mesh's folder.
        names = [
            (e.text or "").strip()
            for images in tree.iter()
            if images.tag.endswith("library_images")
            for e in images.iter()
            if e.tag.endswith("init_from")
        ]
    elif suffix == ".obj":
        with mesh.open("rb") as fh:
            names = [
                line.split(None, 1)[1].decode("utf-8", "replace").strip()
                for line in fh
                if line.startswith(b"mtllib") and len(line.split(None, 1)) == 2
            ]
    else:
        return None
    for name in names:
        given = Path(name)
        real = (given if given.is_absolute() else mesh.parent / given).resolve()
        if not allow_external and not _inside(real, roots):
            return f"it refers to {real}, outside the URDF's folder and package_dirs"
        if suffix == ".dae" and not real.is_file():
            return f"its texture {real} is not a regular file"
        if real.exists() and not real.is_file():
            return f"it refers to {real}, not a regular file"
    return None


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
