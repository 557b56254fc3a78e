"""Parsing XML that may come from anyone: no document type declaration, no entity, ever.

Every XML file elastic-pin reads, a URDF and each Collada mesh it draws, goes through
:func:`checked_xml`. The bytes are decoded as an XML parser decodes them (byte order mark, then
the declaration's encoding), refused if they hold a document type or entity declaration in any
spelling (so no entity can expand, internal or external, whatever parser reads the file later),
and parsed by an expat parser whose DTD handlers refuse them too, with a bound on the element
nesting. Every refusal is a :class:`~elastic_pin.errors.URDFError` whose message starts with the
name the caller gives the document.
"""

from __future__ import annotations

import codecs
import re
import xml.etree.ElementTree as ET
from xml.parsers import expat

from .errors import URDFError

__all__ = ["checked_xml"]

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
