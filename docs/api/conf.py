"""Sphinx configuration of the API reference (built by ``python docs/build_api.py``).

The reference is generated from the docstrings of the installed package: autosummary walks
``elastic_pin`` recursively (its ``__all__`` lists decide what each page shows), napoleon reads
the Google-style sections. Each object is documented once, on the page of the module that
defines it: the facade ``elastic_pin``, the subpackages and the former module paths kept as
shims re-export names, and their pages list those names in a table linking to the defining
module (the ``reexports`` directive below) instead of documenting them a second time; a
cross-reference by such a path (``elastic_pin.Measurement``) resolves to that definition.

It builds offline: there is no intersphinx, so references to other projects' names (NumPy,
Pinocchio, the standard library) are not links, and nitpicky mode ignores exactly those; every
reference to elastic-pin's own names must resolve.
"""

import importlib
import inspect
import sys
import types

from sphinx.errors import PycodeError
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.docutils import SphinxDirective

project = "elastic-pin"
copyright = "the elastic-pin authors"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon"]
templates_path = ["_templates"]
autosummary_generate = True
autosummary_ignore_module_all = True
autosummary_imported_members = False
# The checkout's card folders, installed as subpackages by `package-dir`. An editable install
# maps them through an import hook that autosummary's module scan cannot list, so index.rst
# names them itself and the page of `elastic_pin` leaves them out: the reference is the same
# from a wheel and from `pip install -e .`.
_CARD_PACKAGES = ["elastic_pin.control", "elastic_pin.demos", "elastic_pin.urdf"]
autosummary_context = {"listed_in_index": _CARD_PACKAGES}
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
html_theme = "furo"
html_title = "elastic-pin API reference"
nitpicky = True
# Other projects' names are not link targets in an offline build: NumPy, Pinocchio, the
# standard library and the rest, also under the short names annotations show them by.
# FloatArray is the package's private alias of NumPy's NDArray[np.float64] (from
# elastic_pin._validation, which has no page). The library's documented type aliases (module
# data with a docstring, such as Pose) are linked by _resolve_reexport below.
_EXTERNAL = (
    r"(numpy|np|numpy\.typing|pinocchio|pin|scipy|matplotlib|meshcat|umsgpack|coal|zmq"
    r"|tornado|pathlib|collections|typing|os|abc|enum|subprocess|argparse|types|xml"
    r"|functools|dataclasses|xarray|zarr|dask|distributed|concurrent|itertools|multiprocessing)"
    r"(\..*)?"
)
nitpick_ignore_regex = [
    (r"py:.*", _EXTERNAL),
    (r"py:.*", r"(ArrayLike|NDArray|FloatArray|Path|Callable|Iterable|Sequence|Mapping|Any)"),
    (r"py:.*", r"(int|float|str|bool|bytes|object|None|tuple|list|dict|set|frozenset|type)"),
    (r"py:.*", r"(optional|callable|array|array_like)"),
]


# -- Each object documented once ------------------------------------------------------------


def _ours(modname):
    return modname == "elastic_pin" or modname.startswith("elastic_pin.")


def _page_module(app):
    """The module a generated page documents: autosummary names each page after its module."""
    return app.env.docname.rpartition("/")[2]


def _skip_member(app, what, name, obj, skip, options):
    """Leave out of a module's page the classes and functions defined in another module, and
    out of a named tuple's the fields' generated ``Alias for field number i`` descriptions (its
    ``Attributes`` section describes the fields)."""
    if what == "class" and (getattr(obj, "__doc__", None) or "").startswith("Alias for field"):
        return True
    if what != "module" or not (inspect.isclass(obj) or inspect.isroutine(obj)):
        return None
    home = getattr(obj, "__module__", None)
    if isinstance(home, str) and _ours(home) and home != _page_module(app):
        return True
    return None


def _defining_module(module, name, obj):
    """Where ``module.name`` is defined, as ``(module name, qualified name)``: ``__module__``
    for classes and functions, else the elastic-pin module whose source documents an attribute
    of that name bound to ``obj`` (a ``#:`` comment or a docstring after the assignment)."""
    if inspect.isclass(obj) or inspect.isroutine(obj):
        return obj.__module__, obj.__qualname__
    for modname, other in sorted(sys.modules.items()):
        if not _ours(modname) or getattr(other, name, None) is not obj:
            continue
        try:
            documented = ("", name) in ModuleAnalyzer.for_module(modname).find_attr_docs()
        except PycodeError:
            continue
        if documented:
            return modname, name
    return module.__name__, name


def _canonical_path(path):
    """The documented path of what the dotted ``path`` names in Python (``elastic_pin.simulate``
    gives ``elastic_pin.simulation.simulator.simulate``; a method of a subclass that inherits it
    gives the defining class's), or None when ``path`` does not import."""
    parts = path.split(".")
    for stop in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:stop]))
        except ImportError:
            continue
        break
    else:
        return None
    canonical = obj.__name__
    for attr in parts[stop:]:
        if inspect.isclass(obj):
            owner = next((c for c in obj.__mro__ if attr in vars(c)), None)
            if owner is None or not _ours(owner.__module__):
                return None
            return f"{owner.__module__}.{owner.__qualname__}.{attr}"
        if not isinstance(obj, types.ModuleType) or not hasattr(obj, attr):
            return None
        value = getattr(obj, attr)
        if isinstance(value, types.ModuleType):
            canonical = value.__name__
        else:
            home, qualname = _defining_module(obj, attr, value)
            canonical = f"{home}.{qualname}"
        obj = value
    return canonical


def _resolve_reexport(app, env, node, contnode):
    """Resolve a reference to an elastic-pin name by the path a user imports it from (the facade
    ``elastic_pin.Measurement``, a subpackage, a name of the current module's namespace) to the
    page that documents it; a path that does not import stays unresolved. A type annotation that
    names a documented type alias (module data such as ``Pose``) links to the alias."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip(".~")
    modname, classname = node.get("py:module"), node.get("py:class")
    candidates = [target]
    if modname:
        candidates.insert(0, f"{modname}.{target}")
        if classname:
            candidates.insert(0, f"{modname}.{classname}.{target}")
    domain = env.get_domain("py")
    for path in candidates:
        if not _ours(path):
            continue
        canonical = _canonical_path(path) or path
        kind = node["reftype"]
        entry = domain.objects.get(canonical)
        if kind == "class" and entry is not None and entry.objtype == "data":
            kind = "data"
        elif canonical == path:
            continue
        resolved = domain.resolve_xref(
            env, node["refdoc"], app.builder, kind, canonical, node, contnode
        )
        if resolved is not None:
            return resolved
    return None


class ReExports(SphinxDirective):
    """``.. reexports:: module``: a table of the names of ``module.__all__`` defined elsewhere,
    each linking to its documentation in the defining module."""

    required_arguments = 1

    def run(self):
        module = importlib.import_module(self.arguments[0])
        targets = []
        for name in getattr(module, "__all__", ()):
            home, qualname = _defining_module(module, name, getattr(module, name))
            if home != module.__name__:
                # Relative to the page's module where possible, as autosummary asks.
                target = f"{home}.{qualname}".removeprefix(f"{module.__name__}.")
                targets.append(f"~{target}")
        if not targets:
            return []
        lines = [
            ".. rubric:: Re-exported names",
            "",
            ".. autosummary::",
            "   :nosignatures:",
            "",
            *(f"   {target}" for target in targets),
        ]
        return self.parse_text_to_nodes("\n".join(lines))


def setup(app):
    app.connect("autodoc-skip-member", _skip_member)
    app.connect("missing-reference", _resolve_reexport)
    app.add_directive("reexports", ReExports)
