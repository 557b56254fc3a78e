"""Sphinx configuration of the API reference (built by ``python docs/build_api.py``).

The reference is generated from the docstrings of the installed package: autosummary walks
``elastic_pin`` recursively (its ``__all__`` lists decide what each page shows), napoleon reads
the Google-style sections. It builds offline: there is no intersphinx, so references to other
projects' names (NumPy, Pinocchio, the standard library) are not links, and nitpicky mode
ignores exactly those; every reference to elastic-pin's own names must resolve.
"""

project = "elastic-pin"
copyright = "the elastic-pin authors"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon"]
templates_path = ["_templates"]
autosummary_generate = True
autosummary_ignore_module_all = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
html_theme = "furo"
html_title = "elastic-pin API reference"
nitpicky = True
# Names of other projects, and the library's documented type aliases, are not link targets in
# an offline build.
_EXTERNAL = (
    r"(numpy|np|numpy\.typing|pinocchio|pin|scipy|matplotlib|meshcat|umsgpack|coal|zmq"
    r"|tornado|pathlib|collections|typing|os|abc|enum|subprocess|argparse|types|xml"
    r"|functools|dataclasses)(\..*)?"
)
nitpick_ignore_regex = [
    (r"py:.*", _EXTERNAL),
    (r"py:.*", r"(ArrayLike|NDArray|FloatArray|Path|Callable|Iterable|Sequence|Mapping|Any)"),
    (r"py:.*", r"(int|float|str|bool|bytes|object|None|tuple|list|dict|set|frozenset|type)"),
    (r"py:.*", r"(optional|callable|array|array_like)"),
]
