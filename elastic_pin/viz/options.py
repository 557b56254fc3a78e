"""Checking the options a viewer function is called with, before it does any work.

The viewer's functions take many keyword options, and a misspelt one would otherwise be a bare
``TypeError`` from Python, or worse, go unnoticed through a ``**options`` pass-through.
:func:`checked_call` wraps a function so that a call that does not fit its signature raises
:class:`~elastic_pin.errors.UnknownOption` (an ``InvalidArgument`` and a ``TypeError``) naming
the unknown option and listing the accepted ones; :func:`refuse_unknown` is the same check for
the names a ``**options`` argument received, and :func:`keyword_names` lists what a function
accepts by name.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Iterable
from typing import Any, ParamSpec, TypeVar

from ..errors import UnknownOption

__all__ = ["Params", "Returned", "checked_call", "keyword_names", "refuse_unknown"]

#: The parameters of a function :func:`checked_call` wraps (its wrapper takes the same).
Params = ParamSpec("Params")
#: What a function :func:`checked_call` wraps returns (and so its wrapper).
Returned = TypeVar("Returned")


def keyword_names(function: Callable[..., Any]) -> list[str]:
    """The arguments of ``function`` a caller may give by name, in order (not ``self``).

    Args:
        function: A function or method (a :func:`checked_call` wrapper gives the wrapped one's).

    Returns:
        The names of its positional-or-keyword and keyword-only parameters.
    """
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return [
        p.name
        for p in inspect.signature(function).parameters.values()
        if p.kind in kinds and p.name != "self"
    ]


def refuse_unknown(where: str, given: Iterable[str], accepted: list[str]) -> None:
    """Raise :class:`~elastic_pin.errors.UnknownOption` naming those of ``given`` not in
    ``accepted``.

    Returns quietly when every name is accepted.

    Args:
        where: What the message calls the callee, e.g. ``"Viewer.export_html"``.
        given: The option names the caller gave.
        accepted: The option names the callee takes, listed in the message.

    Raises:
        UnknownOption: ``given`` holds a name not in ``accepted``.
    """
    unknown = [f"`{name}`" for name in given if name not in accepted]
    if len(unknown) == 1:
        raise UnknownOption(
            f"{unknown[0]} is not an option of {where}; its options are {', '.join(accepted)}"
        )
    if unknown:
        raise UnknownOption(
            f"{', '.join(unknown)} are not options of {where}; its options are "
            f"{', '.join(accepted)}"
        )


def checked_call(function: Callable[Params, Returned]) -> Callable[Params, Returned]:
    """``function``, raising :class:`~elastic_pin.errors.UnknownOption` for a call that does
    not fit its signature.

    Python would raise a bare ``TypeError`` ("unexpected keyword argument"); this names the
    unknown option and lists the accepted ones, before the function runs. The wrapper adds one
    frame between the caller and ``function`` (a warning's ``stacklevel`` counts it).

    Args:
        function: The function or method to wrap.

    Returns:
        The wrapper, with ``function``'s name, docstring and signature.
    """
    signature = inspect.signature(function)
    where = function.__qualname__.removesuffix(".__init__")
    accepted = keyword_names(function)
    by_position = [
        p.name
        for p in signature.parameters.values()
        if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD and p.name != "self"
    ]
    by_name = [name for name in accepted if name not in by_position]
    takes = ", ".join(by_position) + (f", then by name {', '.join(by_name)}" if by_name else "")

    @functools.wraps(function)
    def checked(*args: Params.args, **kwargs: Params.kwargs) -> Returned:
        try:
            signature.bind(*args, **kwargs)
        except TypeError as exc:
            refuse_unknown(where, kwargs, accepted)
            reason = str(exc).replace("'", "`")
            raise UnknownOption(f"{where}(...): {reason}; it takes {takes}") from None
        return function(*args, **kwargs)

    return checked
