"""Which mesh files a URDF may use: resolving ``<mesh filename>``, and the folder rules.

A mesh named by a URDF is read by Pinocchio and embedded by the viewer into HTML pages that
users share, so it must not reach files outside the folders the user gave.
:func:`resolve_mesh` turns a ``filename`` (``package://PKG/rest`` looked up as ``DIR/PKG/rest``
or ``DIR/rest`` in the package directories, a path relative to the URDF's folder, an absolute
path or ``file://`` URI inside the URDF's folder or a package directory) into a
:class:`MeshReference`: a resolved regular file (symbolic links followed before the check), or
the reason it is refused. :func:`check_mesh` is the test a resolved file passes, companions
included (a Collada mesh's texture images and a Wavefront mesh's material libraries, which the
viewer embeds too; a Collada file is read through :func:`~elastic_pin.safe_xml.checked_xml`),
and the viewer runs it again just before it reads the files. ``allow_external`` lifts the
folder test (files must still exist and be regular).
"""

from __future__ import annotations

import functools
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlparse

from .errors import URDFError
from .regular_files import read_bounded
from .safe_xml import checked_xml

__all__ = ["MAX_COLLADA_BYTES", "MeshReference", "check_mesh", "is_inside", "resolve_mesh"]

#: Largest Collada mesh whose texture names are read [bytes] (example-robot-data's largest is
#: 11 MB); a larger one is drawn as a simple shape.
MAX_COLLADA_BYTES = 256 * 2**20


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


def is_inside(path: Path, roots: Sequence[Path]) -> bool:
    """Whether the resolved ``path`` lies in one of the (resolved) folders ``roots``."""
    return any(path.is_relative_to(root) for root in roots)


def resolve_mesh(
    link: str,
    element: str,
    filename: str,
    urdf_dir: Path,
    package_dirs: Sequence[Path],
    roots: Sequence[Path],
    allow_external: bool,
) -> MeshReference:
    """Resolve one ``<mesh filename=...>`` of a URDF and check the file it names.

    Args:
        link: Name of the link that carries the mesh.
        element: ``"visual"`` or ``"collision"``.
        filename: The ``filename`` attribute as written in the URDF.
        urdf_dir: The URDF's folder (resolved): relative paths are taken from it.
        package_dirs: Folders that hold the packages of ``package://`` URIs (resolved).
        roots: The folders meshes may come from (the URDF's folder and ``package_dirs``).
        allow_external: Lift the folder test (``allow_external_meshes``).

    Returns:
        The reference, with the resolved file as ``path``, or ``path=None`` and the reason.
    """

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
        if not allow_external and not is_inside(real, allowed):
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

    The test :func:`resolve_mesh` applies to a resolved mesh, run again on what the file is now:
    ``path`` must be its own resolved path (no link leads elsewhere since), lie inside
    ``roots`` unless ``allow_external``, be a regular file, and its companion files must pass
    too: a Collada mesh must pass :func:`checked_xml` (no ``<!DOCTYPE``, no entity) and its
    texture images, a Wavefront mesh its material libraries, the folder test. The viewer asks
    this just before Pinocchio's viewer reads the files, so a mesh changed after loading is
    not read. The answer is cached per file identity (device, inode, size, modification and
    change times), so asking again costs a ``stat``.

    Args:
        path: The mesh file, as :class:`MeshReference` ``path`` gives it.
        roots: The folders meshes may come from
            (:attr:`~elastic_pin.urdf_source.URDFSource.roots`).
        allow_external: Lift the folder test (``allow_external_meshes``).

    Returns:
        The reason for refusing the mesh, or ``None``.
    """
    real = Path(path).resolve()
    if real != Path(path):
        return f"it now leads to {real}"
    if not allow_external and not is_inside(real, roots):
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
        if not allow_external and not is_inside(companion, roots):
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
            data = read_bounded(
                mesh,
                MAX_COLLADA_BYTES,
                label="the Collada file",
                limit=f"{MAX_COLLADA_BYTES} bytes",
                error=URDFError,
            )
            tree = checked_xml(data, "the Collada file")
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
