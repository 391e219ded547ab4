"""Text for the XML files the server writes (GPX tracks, KML and ISOXML exports)."""

import re

# Characters XML 1.0 cannot carry at all, escaped or not: a name pasted with a
# control character in it would make the whole exported file unreadable.
NOT_IN_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def xml_text(text: str) -> str:
    """`text` without the characters an XML file cannot hold."""
    return NOT_IN_XML.sub("", text)
