"""Parse SVG as untrusted input.

No DTD entities (so no entity expansion and no external entities), no references to other
files or URLs (``href``, ``url(...)``, CSS ``@import``), no scripts. Every violation found is
reported in one :class:`~semlayer.errors.InputError`.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from semlayer.errors import InputError

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_NS = "http://www.w3.org/1999/xlink"
_URL = re.compile(r"url\(\s*['\"]?\s*([^'\")\s]*)", re.IGNORECASE)
_DROP = {"script", "foreignObject", "filter", "metadata"}
_UNSUPPORTED = {"image", "text"}


def local_name(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def parse_svg(data: bytes) -> tuple[ET.Element, list[str]]:
    """Parse and sanitize an SVG document.

    Returns the root element (a fresh tree, safe to hand to a renderer) and warnings.
    Raises :class:`InputError` for malformed XML, entities, external references and
    unsupported elements.
    """
    import defusedxml
    import defusedxml.ElementTree as DET

    try:
        root = DET.fromstring(data, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    except defusedxml.EntitiesForbidden:
        raise InputError(
            "SVG declares XML entities; entity expansion and external entities are refused"
        ) from None
    except defusedxml.ExternalReferenceForbidden:
        raise InputError("SVG refers to an external DTD or entity; refused") from None
    except defusedxml.DefusedXmlException as exc:
        raise InputError(f"SVG refused: {exc}") from None
    except ET.ParseError as exc:
        raise InputError(f"malformed SVG (XML error: {exc})") from None
    if local_name(root.tag) != "svg":
        raise InputError(f"not an SVG document: the root element is <{local_name(root.tag)}>")
    problems: list[str] = []
    warnings: list[str] = []
    _check(root, problems, warnings)
    if problems:
        raise InputError("unsafe or unsupported SVG: " + "; ".join(sorted(set(problems))))
    return root, warnings


def _check(elem: ET.Element, problems: list[str], warnings: list[str]) -> None:
    for child in list(elem):
        name = local_name(child.tag)
        if not isinstance(child.tag, str):  # comments, processing instructions
            elem.remove(child)
            continue
        if name in _DROP:
            elem.remove(child)
            warnings.append(f"ignored <{name}> element")
            continue
        if name in _UNSUPPORTED:
            problems.append(f"<{name}> elements are not supported")
            continue
        _check(child, problems, warnings)
    for key, value in elem.attrib.items():
        attr = local_name(key)
        if attr == "href" and not value.strip().startswith("#"):
            problems.append(f"external reference {value[:60]!r} (files and URLs are never fetched)")
        elif attr.startswith("on"):
            problems.append(f"event attribute {attr!r}")
        for target in _URL.findall(value):
            if not target.startswith("#"):
                problems.append(f"external reference url({target[:60]}) (files and URLs are never fetched)")
    if local_name(elem.tag) == "style" and elem.text:
        if "@import" in elem.text:
            problems.append("CSS @import (files and URLs are never fetched)")
        for target in _URL.findall(elem.text):
            if not target.startswith("#"):
                problems.append(f"external reference url({target[:60]}) in CSS")


def to_bytes(root: ET.Element) -> bytes:
    """Serialize a sanitized tree (default namespace kept as SVG)."""
    ET.register_namespace("", SVG_NS)
    ET.register_namespace("xlink", XLINK_NS)
    return ET.tostring(root, encoding="utf-8")
