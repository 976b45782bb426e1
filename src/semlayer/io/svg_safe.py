"""Parse SVG as untrusted input.

No DTD entities (so no entity expansion and no external entities), no references to other
files or URLs (``href``, ``url(...)``, CSS ``@import``), no scripts. Every violation found is
reported in one :class:`~semlayer.errors.InputError`.

``<use>`` elements are replaced by copies of what they refer to (a ``<symbol>`` becomes a
nested ``<svg>`` with its viewBox), so that every reader draws them alike; references to
themselves, and copies that would grow the document past :data:`MAX_ELEMENTS`, are refused.

Style sheets (``<style>``, as design tools export them: ``.cls-1{fill:none;stroke:#000}``)
are inlined into each element's ``style`` attribute, so that every reader of the tree (the
renderer, the stroke-width reader, the curve reader) sees the same paint. SMIL animations are
settled to the drawing they end on (:mod:`semlayer.io.smil`).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from semlayer.errors import InputError
from semlayer.io.smil import settle_animations

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_NS = "http://www.w3.org/1999/xlink"
_URL = re.compile(r"url\(\s*['\"]?\s*([^'\")\s]*)", re.IGNORECASE)
_DROP = {"script", "foreignObject", "filter", "metadata"}
_UNSUPPORTED = {"image", "text"}
MAX_ELEMENTS = 20_000
"""Elements a document may have once its ``<use>`` references are expanded (a use bomb)."""
MAX_NESTING = 200
"""Elements nested deeper than this are refused (the readers walk the tree recursively;
icons nest a few levels, design tools' exports a dozen or so)."""
MAX_USE_DEPTH = 16


def local_name(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def parse_svg(data: bytes, *, images: bool = False, animations: bool | float = True) -> tuple[ET.Element, list[str]]:
    """Parse and sanitize an SVG document.

    Returns the root element (a fresh tree, safe to hand to a renderer) and warnings.
    Raises :class:`InputError` for malformed XML, entities, external references and
    unsupported elements. ``images``: ``<image>`` elements that embed a bitmap (PNG, JPEG,
    GIF, BMP, WebP or TIFF) as a ``data:`` URI are kept (for the reader of bitmaps wrapped in
    an SVG); others are refused. ``animations``: SMIL animations drawn as they end (else
    removed: the document drawn as it stands; a number: drawn as they are that many
    seconds in).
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
    if _nesting(root) > MAX_NESTING:
        raise InputError(f"unsafe or unsupported SVG: elements nested more than {MAX_NESTING} deep")
    problems: list[str] = []
    warnings: list[str] = []
    _check(root, problems, warnings, images=images)
    if problems:
        raise InputError("unsafe or unsupported SVG: " + "; ".join(sorted(set(problems))))
    inline_css(root, warnings)
    resolve_css_variables(root, warnings)
    frame = None if isinstance(animations, bool) else float(animations)
    settle_animations(root, warnings, apply=animations is not False, at=frame)
    expand_uses(root, warnings)
    resolve_switches(root)
    normalise_colours(root)
    cut_path_data_at_errors(root, warnings)
    return root, warnings


def cut_path_data_at_errors(root: ET.Element, warnings: list[str]) -> None:
    """Each ``<path>``'s data cut at its first error (:mod:`semlayer.io.path_data`), with one
    warning for them all."""
    from semlayer.io.path_data import valid_prefix

    cut = []
    for elem in root.iter():
        if not isinstance(elem.tag, str) or local_name(elem.tag) != "path" or "d" not in elem.attrib:
            continue
        prefix, error = valid_prefix(elem.attrib["d"])
        if error is not None:
            cut.append(error)
            elem.attrib["d"] = prefix
    if cut:
        where = f"character {cut[0]}" if len(cut) == 1 else f"characters {', '.join(map(str, cut[:3]))}" + (" ..." if len(cut) > 3 else "")
        warnings.append(
            f"path data with an error drawn up to it, as browsers do ({len(cut)} path{'s' if len(cut) > 1 else ''}, "
            f"first error at {where})"
        )


def _nesting(root: ET.Element) -> int:
    """How deep the tree's elements nest (the root alone: 1), found without recursion."""
    deepest, stack = 0, [(root, 1)]
    while stack:
        el, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in el)
    return deepest


_CONDITIONS = ("systemLanguage", "requiredFeatures", "requiredExtensions")


def resolve_switches(root: ET.Element) -> None:
    """Replace each ``<switch>`` by a ``<g>`` holding the child it renders: the first one
    without conditions (``systemLanguage`` and the like, which are not evaluated), else the
    first one. The renderer draws no ``<switch>`` at all."""
    for el in list(root.iter()):
        if local_name(el.tag) != "switch":
            continue
        kids = [k for k in el if isinstance(k.tag, str)]
        chosen = next((k for k in kids if not any(c in k.attrib for c in _CONDITIONS)), kids[0] if kids else None)
        for k in list(el):
            el.remove(k)
        if chosen is not None:
            el.append(chosen)
        el.tag = f"{{{SVG_NS}}}g"


_PAINT_KEYS = ("fill", "stroke", "color", "stop-color", "flood-color")
_FUNCTIONAL = re.compile(r"^\s*(hsla?|rgba)\s*\(", re.IGNORECASE)


def _hex(value: str) -> tuple[str, float] | None:
    from svgelements import Color

    try:
        c = Color(value.strip())
    except (ValueError, TypeError):
        return None
    if getattr(c, "value", None) is None:
        return None
    return f"#{c.red:02x}{c.green:02x}{c.blue:02x}", c.alpha / 255.0


def normalise_colours(root: ET.Element) -> None:
    """Colours the renderer does not parse (``hsl()``, ``hsla()``, ``rgba()``) become hex,
    their alpha an opacity (``fill-opacity`` and the like), in attributes and ``style``."""

    def convert(key: str, value: str) -> list[tuple[str, str]]:
        if not _FUNCTIONAL.match(value):
            return [(key, value)]
        parsed = _hex(value)
        if parsed is None:
            return [(key, value)]
        colour, alpha = parsed
        out = [(key, colour)]
        if alpha < 1.0 and key in ("fill", "stroke"):
            out.append((f"{key}-opacity", f"{alpha:.3f}"))
        return out

    for el in root.iter():
        for key in _PAINT_KEYS:
            if key in el.attrib:
                for k, v in convert(key, el.attrib[key]):
                    el.set(k, v)
        style = el.get("style")
        if style and "(" in style:
            decls = []
            for decl in style.split(";"):
                if ":" not in decl:
                    continue
                k, v = (x.strip() for x in decl.split(":", 1))
                decls += [f"{a}:{b}" for a, b in (convert(k, v) if k in _PAINT_KEYS else [(k, v)])]
            el.set("style", ";".join(decls))


_USE_OWN = {"x", "y", "width", "height", "href", "id", "transform"}


def expand_uses(root: ET.Element, warnings: list[str]) -> None:
    """Replace every ``<use>`` (outside ``<defs>`` and ``<symbol>``) by a ``<g>`` holding a
    copy of its target: the use's transform, then its ``x``/``y`` offset; its other
    attributes (paint) inherited by the copy. A ``<symbol>`` target becomes a nested
    ``<svg>`` of the use's width and height with the symbol's viewBox. Ids are dropped
    from copies, and the symbols themselves afterwards. Unknown targets draw nothing (a
    warning); a use that refers to itself, uses nested deeper than :data:`MAX_USE_DEPTH`,
    or more than :data:`MAX_ELEMENTS` elements in all raise :class:`InputError`."""
    import copy

    ids = {el.get("id"): el for el in root.iter() if el.get("id")}
    count = [sum(1 for _ in root.iter())]

    def href(el: ET.Element) -> str:
        return (el.get(f"{{{XLINK_NS}}}href") or el.get("href") or "").strip()

    def instance(use: ET.Element, chain: tuple[str, ...]) -> ET.Element | None:
        ref = href(use)[1:]
        target = ids.get(ref)
        if target is None:
            warnings.append(f"<use> refers to a missing element {ref[:40]!r}; it draws nothing")
            return None
        if ref in chain:
            raise InputError(f"unsafe or unsupported SVG: <use> refers to itself (#{ref[:40]})")
        if len(chain) >= MAX_USE_DEPTH:
            raise InputError(f"unsafe or unsupported SVG: <use> nested more than {MAX_USE_DEPTH} deep")
        group = ET.Element(f"{{{SVG_NS}}}g", {k: v for k, v in use.attrib.items() if local_name(k) not in _USE_OWN})
        moves = [use.get("transform", "").strip()]
        if use.get("x", "0").strip() not in ("0", "") or use.get("y", "0").strip() not in ("0", ""):
            moves.append(f"translate({use.get('x', '0')} {use.get('y', '0')})")
        if any(moves):
            group.set("transform", " ".join(m for m in moves if m))
        if local_name(target.tag) == "symbol":
            inner = ET.Element(f"{{{SVG_NS}}}svg", {k: v for k, v in target.attrib.items() if k in ("viewBox", "preserveAspectRatio", "overflow", "style")})
            inner.set("width", use.get("width", "100%"))
            inner.set("height", use.get("height", "100%"))
            inner.extend(copy.deepcopy(list(target)))
        else:
            inner = copy.deepcopy(target)
        for el in inner.iter():
            el.attrib.pop("id", None)
        group.append(inner)
        count[0] += sum(1 for _ in group.iter())
        if count[0] > MAX_ELEMENTS:
            raise InputError(f"unsafe or unsupported SVG: over {MAX_ELEMENTS:,} elements once <use> references are expanded")
        expand(group, chain + (ref,))
        return group

    def expand(parent: ET.Element, chain: tuple[str, ...]) -> None:
        for k, child in enumerate(list(parent)):
            name = local_name(child.tag)
            if name in ("defs", "symbol"):
                continue
            if name == "use":
                parent.remove(child)
                made = instance(child, chain)
                if made is not None:
                    parent.insert(k, made)
            else:  # a use inside the element it refers to refers to itself
                expand(child, chain + ((child.get("id"),) if child.get("id") else ()))

    expand(root, ((root.get("id"),) if root.get("id") else ()))
    for parent in list(root.iter()):  # symbols draw only through uses, now expanded
        for child in list(parent):
            if local_name(child.tag) == "symbol":
                parent.remove(child)


_CSS_COMMENT = re.compile(r"/\*.*?\*/", re.DOTALL)
_CSS_AT_BLOCK = re.compile(r"@[\w-]+[^{;]*(\{(?:[^{}]|\{[^{}]*\})*\}|;)")
_CSS_RULE = re.compile(r"([^{}]+)\{([^{}]*)\}")
_CSS_SIMPLE = re.compile(r"^(\*|[A-Za-z][\w-]*)?((?:[.#][A-Za-z_-][\w-]*)*)$")
_CSS_PART = re.compile(r"([.#])([A-Za-z_-][\w-]*)")


def _css_rules(text: str, warnings: list[str]) -> list[tuple[tuple[int, int, int], int, str, set[str], str | None, str]]:
    """``(specificity, source order, type or '*', classes, id, declarations)`` of each
    simple selector of a style sheet. Selectors with combinators, attributes or pseudo
    classes, and at-rules (``@media``, ``@font-face``), are left out with a warning."""
    text = _CSS_COMMENT.sub(" ", text)

    def warn(message: str) -> None:
        if message not in warnings:
            warnings.append(message)

    for at in _CSS_AT_BLOCK.finditer(text):
        warn(f"ignored CSS {at.group(0).split()[0].rstrip('{;')} rule")
    text = _CSS_AT_BLOCK.sub(" ", text)
    rules = []
    for m in _CSS_RULE.finditer(text):
        decls = m.group(2).strip()
        for sel in m.group(1).split(","):
            sel = sel.strip()
            if sel == ":root":  # the document's root (where custom properties are declared)
                rules.append(((0, 1, 0), len(rules), ":root", set(), None, decls))
                continue
            simple = _CSS_SIMPLE.match(sel)
            if not sel or simple is None or not (simple.group(1) or simple.group(2)):
                if sel:
                    warn(f"ignored CSS selector {sel[:40]!r} (only type, class and id selectors)")
                continue
            kind = simple.group(1) or "*"
            parts = _CSS_PART.findall(simple.group(2))
            classes = {name for mark, name in parts if mark == "."}
            ids = {name for mark, name in parts if mark == "#"}
            if len(ids) > 1:
                continue  # matches nothing
            spec = (len(ids), len(classes), int(kind != "*"))
            rules.append((spec, len(rules), kind, classes, next(iter(ids), None), decls))
    return rules


def inline_css(root: ET.Element, warnings: list[str]) -> None:
    """Apply the document's ``<style>`` sheets to its elements and remove them: each
    element's matching declarations, in order of specificity and then of source, go before
    its own ``style`` attribute (which wins, as in CSS). ``!important`` is dropped."""
    sheets = [el for el in root.iter() if local_name(el.tag) == "style"]
    if not sheets:
        return
    text = "\n".join(el.text or "" for el in sheets)
    for parent in list(root.iter()):
        for child in list(parent):
            if local_name(child.tag) == "style":
                parent.remove(child)
    rules = sorted(_css_rules(text, warnings))
    if not rules:
        return
    for el in root.iter():
        tag = local_name(el.tag)
        classes = set(el.get("class", "").split())
        own_id = el.get("id")
        decls = [
            d
            for _, _, kind, need, ident, d in rules
            if (kind == "*" or kind == tag or (kind == ":root" and el is root))
            and need <= classes
            and (ident is None or ident == own_id)
        ]
        if decls:
            own = el.get("style", "").strip()
            merged = ";".join(d.strip().strip(";") for d in decls + [own] if d.strip().strip(";"))
            el.set("style", merged.replace("!important", ""))


_VAR = re.compile(r"var\(\s*(--[\w-]+)\s*(?:,([^()]*(?:\([^()]*\)[^()]*)*))?\)")


def resolve_css_variables(root: ET.Element, warnings: list[str]) -> None:
    """Substitute CSS custom properties (``--name: value`` in a ``style``, inherited by the
    element's descendants) for each ``var(--name, fallback)`` in styles and presentation
    attributes, as browsers do (neither renderer has them: resvg drops such paint, skia's
    SVG DOM guesses). A declaration whose variable has no value and no fallback is dropped:
    the property is then inherited, as CSS makes it. Run after :func:`inline_css`."""
    if not any("var(" in v for el in root.iter() if isinstance(el.tag, str) for v in el.attrib.values()):
        return

    def substitute(value: str, props: dict[str, str], depth: int = 0) -> str | None:
        def one(m: re.Match) -> str:
            got = props.get(m.group(1))
            if got is None:
                got = m.group(2)
            if got is None or depth > 8:
                raise KeyError(m.group(1))
            inner = substitute(got.strip(), props, depth + 1)
            if inner is None:
                raise KeyError(m.group(1))
            return inner

        try:
            return _VAR.sub(one, value)
        except KeyError:
            return None

    missing: set[str] = set()

    def walk(el: ET.Element, inherited: dict[str, str]) -> None:
        props = inherited
        style = el.get("style")
        if style is not None:
            decls = [d.split(":", 1) for d in style.split(";") if ":" in d]
            custom = {k.strip(): v.strip() for k, v in decls if k.strip().startswith("--")}
            if custom:
                props = {**inherited, **custom}
            kept = []
            for k, v in decls:
                k = k.strip()
                if k.startswith("--"):
                    continue
                if "var(" in v:
                    v = substitute(v.strip(), props)
                    if v is None:
                        missing.add(k)
                        continue
                kept.append(f"{k}:{v.strip()}")
            if kept:
                el.set("style", ";".join(kept))
            else:
                del el.attrib["style"]
        for key, value in list(el.attrib.items()):
            if key != "style" and "var(" in value:
                new = substitute(value, props)
                if new is None:
                    missing.add(local_name(key))
                    del el.attrib[key]
                else:
                    el.attrib[key] = new
        for child in el:
            if isinstance(child.tag, str):
                walk(child, props)

    walk(root, {})
    if missing:
        warnings.append(f"CSS var() with no value and no fallback for {', '.join(sorted(missing))}: inherited instead")


EMBEDDED_IMAGE = re.compile(r"^\s*data:image/(png|jpeg|jpg|gif|bmp|webp|tiff);base64,", re.IGNORECASE)


def embedded_image_href(elem: ET.Element) -> str:
    """The ``href`` (or ``xlink:href``) of an element, stripped."""
    return (elem.get(f"{{{XLINK_NS}}}href") or elem.get("href") or "").strip()


def _check(elem: ET.Element, problems: list[str], warnings: list[str], *, images: bool = False) -> None:
    for child in list(elem):
        name = local_name(child.tag)
        if not isinstance(child.tag, str):  # comments, processing instructions
            elem.remove(child)
            continue
        if name in _DROP:
            elem.remove(child)
            if name != "metadata":  # an editor's notes (Inkscape writes one into every file)
                warnings.append(f"ignored <{name}> element")
            continue
        if name == "image" and images and EMBEDDED_IMAGE.match(embedded_image_href(child)):
            continue
        if name in _UNSUPPORTED:
            problems.append(f"<{name}> elements are not supported")
            continue
        _check(child, problems, warnings, images=images)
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
