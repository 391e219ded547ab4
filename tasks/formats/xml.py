"""One safe XML parser for every XML format (GPX, KML, ISOXML)."""

from django.utils.translation import gettext as _
from lxml import etree

from .problems import FileProblem, place


def parse_xml(data: bytes) -> etree._ElementTree:
    """Parsed XML, never fetching anything or expanding entities (XXE, billion laughs).

    A file that declares entities is refused: GPX, KML and ISOXML have none,
    and a reader further on (gpxpy parses again) would expand them.
    """
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, huge_tree=False, remove_blank_text=True
    )
    # A byte-order mark or a blank line before <?xml ...?> is common and harmless.
    data = data.removeprefix(b"\xef\xbb\xbf").lstrip()
    try:
        tree = etree.ElementTree(etree.fromstring(data, parser))
    except etree.XMLSyntaxError as problem:
        line = problem.position[0] if problem.position else None
        raise FileProblem(
            _("the XML is not well formed (%(reason)s)") % {"reason": problem.msg},
            place(_("line %(number)s"), line) if line else "",
        ) from None
    dtd = tree.docinfo.internalDTD
    if dtd is not None and any(True for _ in dtd.iterentities()):
        raise FileProblem(
            _(
                "the file declares XML entities (<!ENTITY ...>); no GPS, KML or ISOXML tool "
                "writes them, and they are not expanded here"
            )
        )
    return tree


def local(element: etree._Element) -> str:
    """The tag without its namespace: KML 2.1, 2.2 and Google's gx all match."""
    return element.tag.rsplit("}", 1)[-1] if isinstance(element.tag, str) else ""


def children(element: etree._Element, name: str) -> list[etree._Element]:
    # "{*}name" is lxml's own match of a local name in any namespace, or none.
    return list(element.iterchildren(f"{{*}}{name}"))


def descendants(element: etree._Element, name: str) -> list[etree._Element]:
    return list(element.iter(f"{{*}}{name}"))
