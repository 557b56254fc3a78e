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
- **XML**: the file is parsed by :func:`~elastic_pin.safe_xml.checked_xml` (decoded as an XML
  parser decodes it; a document type or entity declaration in any spelling is refused).
- **Meshes**: each ``<mesh filename=...>`` is resolved and checked by
  :func:`~elastic_pin.mesh_files.resolve_mesh`: ``package://`` URIs in the package
  directories, other paths only inside the URDF's folder or a package directory (symbolic
  links followed before the check), regular files only, and a Collada mesh's textures and a
  Wavefront mesh's material libraries by the same test; ``allow_external_meshes=True`` lifts
  the folder test. :func:`~elastic_pin.mesh_files.check_mesh` tells whether an accepted mesh
  still passes (the viewer asks again just before it reads the files).
- **Fallback**: a refused or missing mesh becomes a simple shape
  (:func:`~elastic_pin.fallback_shapes.replace_with_primitive`: the link's primitive collision
  shape for a visual, else the box of its inertia, or a 2 cm sphere for a massless link); one
  :class:`~elastic_pin.errors.MeshFallbackWarning` lists them all when the file is read.
- **Tree**: :func:`~elastic_pin.urdf_tree.normalize_tree` checks the kinematic tree (one parent
  per link, no loop, nonzero axes, ordered limits, finite non-negative masses, ...) with messages
  that name the joint or link at fault, and rewrites continuous joints as revolute joints whose
  limits become infinite after parsing.

``MeshReference``, ``check_mesh`` and ``checked_xml`` are defined in those modules and also
importable from here.
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .errors import InvalidArgument, MeshFallbackWarning, URDFError
from .fallback_shapes import replace_with_primitive
from .mesh_files import MeshReference, check_mesh, resolve_mesh
from .regular_files import read_bounded
from .safe_xml import checked_xml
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
            keyword raises it), is refused by :func:`~elastic_pin.safe_xml.checked_xml` (not
            well-formed, a ``<!DOCTYPE`` or ``<!ENTITY``, an encoding it contradicts), is no
            ``<robot>``, or its kinematic tree, joint limits or inertias are broken (see
            :func:`~elastic_pin.urdf_tree.normalize_tree`).
        InvalidArgument: A limit is not a positive integer, or a package directory does not
            exist.
    """
    max_links = _limit("max_links", max_links)
    max_joints = _limit("max_joints", max_joints)
    max_file_size = _limit("max_file_size", max_file_size)
    file = Path(path).expanduser()
    dirs = _package_dirs(package_dirs)
    data = read_bounded(
        file,
        max_file_size,
        label=f"URDF file {file}",
        limit=_over_limit("max_file_size", max_file_size),
        error=URDFError,
    )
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
                ref = resolve_mesh(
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
                    replace_with_primitive(link, node)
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


def _over_limit(keyword: str, limit: int) -> str:
    return (
        f"the limit {keyword}={limit} that keeps Pinocchio's parser and memory safe; pass a "
        f"larger {keyword}= to load_arm (or read_urdf) if you trust the file and have the memory"
    )


def _over(file: Path, what: str, keyword: str, limit: int) -> str:
    return f"URDF file {file} {what}, over {_over_limit(keyword, limit)}"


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
