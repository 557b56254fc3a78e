"""The layers of DESIGN.md as a checked fact: imports only go down, and modules stay small.

The installed package's modules are read (as the wheel lays them out: ``control/`` as
``elastic_pin.control`` and so on), every ``import`` in them, at module level or inside a
function, is resolved to a module of the package, and the pair (importer, imported) is checked
against the layer table below.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import elastic_pin as ep

# Lower layers first. A module may import from its own layer and from any layer below it: so the
# analysis (which takes control laws through a protocol of its own) never imports the
# controllers, and nothing in the core imports the presentation.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    (
        "foundation",
        (
            "elastic_pin.errors",
            "elastic_pin._validation",
            "elastic_pin._version",
            "elastic_pin.regular_files",
        ),
    ),
    (
        "arm",
        (
            "elastic_pin.safe_xml",
            "elastic_pin.mesh_files",
            "elastic_pin.fallback_shapes",
            "elastic_pin.urdf_source",
            "elastic_pin.urdf_tree",
            "elastic_pin.arm",
            "elastic_pin.environment",
        ),
    ),
    ("transmissions", ("elastic_pin.transmissions",)),
    (
        "models",
        (
            "elastic_pin.models",
            "elastic_pin.higher_order",
            "elastic_pin.robots",
            "elastic_pin.robot_schema",
            "elastic_pin.schema_types",
            "elastic_pin.urdf",
        ),
    ),
    ("simulation", ("elastic_pin.simulation",)),
    ("analysis", ("elastic_pin.analysis",)),
    ("control", ("elastic_pin.control",)),
    # Sweeps run any function (a simulation with a controller) on many processes; the demos use
    # them.
    ("sweeps", ("elastic_pin.sweeps",)),
    (
        "presentation",
        (
            "elastic_pin.viz",
            "elastic_pin.viewer",
            "elastic_pin.plots",
            "elastic_pin.cli",
            "elastic_pin.demos",
            "elastic_pin.__main__",
        ),
    ),
]
RANK = {name: i for i, (name, _) in enumerate(LAYERS)}
CORE = {"foundation", "arm", "transmissions", "models", "simulation", "analysis"}
MAX_MODULE_LINES = 500
MAX_CLASS_LINES = 300


def layer_of(module: str) -> str | None:
    best: tuple[int, str] | None = None
    for name, prefixes in LAYERS:
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and (
                best is None or len(prefix) > best[0]
            ):
                best = (len(prefix), name)
    return None if best is None else best[1]


def package_modules() -> dict[str, Path]:
    """Every module of the installed package: dotted name → file."""
    (root,) = ep.__path__
    found: dict[str, Path] = {}
    packages = {"elastic_pin": Path(root)}
    # Subpackages that the wheel maps from the checkout's top-level folders.
    import elastic_pin.control
    import elastic_pin.demos
    import elastic_pin.urdf

    for sub in (elastic_pin.control, elastic_pin.demos, elastic_pin.urdf):
        packages[sub.__name__] = Path(next(iter(sub.__path__)))
    for name, folder in packages.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            dotted = ".".join([name, *parts])
            if any(dotted.startswith(other + ".") for other in packages if len(other) > len(name)):
                continue  # a mapped subpackage is read from its own folder
            found[dotted] = path
    return found


def imports_of(module: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_package = path.name == "__init__.py"
    base = module.split(".") if is_package else module.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[: len(base) - node.level + 1]
                target = ".".join(anchor + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            out.update(f"{target}.{a.name}" for a in node.names)
    return {m for m in out if m.startswith("elastic_pin")}


MODULES = package_modules()


def test_the_table_covers_every_module() -> None:
    assert "elastic_pin.models.base" in MODULES and "elastic_pin.control.compliance" in MODULES
    unplaced = sorted(m for m in MODULES if m != "elastic_pin" and layer_of(m) is None)
    assert unplaced == []


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != "elastic_pin"))
def test_imports_go_down_only(module: str) -> None:
    here = layer_of(module)
    assert here is not None
    bad = []
    for target in sorted(imports_of(module, MODULES[module])):
        there = layer_of(target)
        if there is None or target == "elastic_pin":
            if target == "elastic_pin" and here in CORE:
                bad.append(f"{target} (the package facade imports every layer)")
            continue
        if RANK[there] > RANK[here]:
            bad.append(f"{target} ({there})")
        if module.startswith("elastic_pin.demos") and target.startswith("elastic_pin.cli"):
            bad.append(f"{target} (demos do not import the command line)")
    assert bad == [], f"{module} ({here}) imports upward: {bad}"


def test_the_check_sees_an_upward_import(tmp_path: Path) -> None:
    """The same walk flags a core module importing a controller (so the test can fail)."""
    fake = tmp_path / "fake.py"
    fake.write_text("def f():\n    from ..control import JointPD\n", encoding="utf-8")
    targets = imports_of("elastic_pin.models.fake", fake)
    assert "elastic_pin.control.JointPD" in targets
    assert (
        RANK[layer_of("elastic_pin.control.JointPD")] > RANK[layer_of("elastic_pin.models.fake")]
    )


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_and_classes_stay_small(module: str) -> None:
    path = MODULES[module]
    text = path.read_text(encoding="utf-8")
    assert text.count("\n") <= MAX_MODULE_LINES, f"{module}: {text.count(chr(10))} lines"
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ClassDef):
            size = (node.end_lineno or node.lineno) - node.lineno + 1
            assert size <= MAX_CLASS_LINES, f"{module}.{node.name}: {size} lines"
