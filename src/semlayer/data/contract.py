"""Read a layered SVG as the output contract defines it, and rasterize its parts.

The contract (``semlayer.io.svg_write``): the root ``<svg>`` keeps the viewBox; each part is
exactly one ``<path data-part="ID">``, bottom to top in document order; the area it paints
(fill plus stroke, from the element's ``fill``, ``stroke``, ``stroke-width``,
``stroke-linejoin``, ``stroke-linecap``, ``stroke-miterlimit`` and ``fill-rule``
attributes, or the same properties in its ``style``) is the part's complete shape. Defaults
are SVG's: fill black, no stroke, width 1, miter joins, butt caps, nonzero.

Both the benchmark's ground truth (``gt.svg``) and the predictions are read with this module,
so their masks are computed identically: anti-aliased skia coverage thresholded at 0.5 on a
square grid onto which the viewBox is fitted (centred, uniform scale). Where skia cannot load
(no system OpenGL, :mod:`semlayer.raster`), resvg draws each part instead
(:func:`semlayer.data.geometry.draw_resvg`): the same rule, edge pixels rounded by another
rasterizer.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from semlayer.data.geometry import PaintSpec, Placement, coverage, parse_path_data, to_skia, visible_masks

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


@dataclass(frozen=True)
class ContractPart:
    """One ``<path data-part>`` of a layered SVG."""

    id: str
    d: str
    fill: str
    fill_rule: str
    spec: PaintSpec
    color: str = ""
    """``data-color`` if present (ground truth keeps the original fill there)."""


@dataclass(frozen=True)
class LayeredDocument:
    """Parts bottom to top, in the document's viewBox user units."""

    view_box: tuple[float, float, float, float]
    parts: tuple[ContractPart, ...]


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _style(elem: ET.Element) -> dict[str, str]:
    props = dict(elem.attrib)
    for decl in elem.attrib.get("style", "").split(";"):
        if ":" in decl:
            k, v = decl.split(":", 1)
            props[k.strip()] = v.strip()
    return props


def _length(value: str, what: str) -> float:
    m = _NUMBER.match(value.strip())
    if not m:
        raise ValueError(f"{what}: not a number: {value!r}")
    return float(m.group(0))


def read_layered_svg(text: str | bytes) -> LayeredDocument:
    """Parse a layered SVG. Raises ``ValueError`` listing every contract violation."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"malformed SVG ({exc})") from None
    if _local(root.tag) != "svg":
        raise ValueError(f"root element is <{_local(root.tag)}>, expected <svg>")
    problems: list[str] = []
    if "viewBox" in root.attrib:
        nums = [float(v) for v in _NUMBER.findall(root.attrib["viewBox"])]
        if len(nums) != 4 or nums[2] <= 0 or nums[3] <= 0:
            raise ValueError(f"invalid viewBox {root.attrib['viewBox']!r}")
        view_box = (nums[0], nums[1], nums[2], nums[3])
    elif "width" in root.attrib and "height" in root.attrib:
        view_box = (0.0, 0.0, _length(root.attrib["width"], "width"), _length(root.attrib["height"], "height"))
    else:
        raise ValueError("SVG has neither a viewBox nor a width and height")
    parts: list[ContractPart] = []
    for elem in root.iter():
        if _local(elem.tag) != "path" or "data-part" not in elem.attrib:
            continue
        pid = elem.attrib["data-part"]
        props = _style(elem)
        if "transform" in props:
            problems.append(f"part {pid}: transform attributes are not part of the output contract")
            continue
        try:
            d = props.get("d", "")
            parse_path_data(d)
        except ValueError as exc:
            problems.append(f"part {pid}: {exc}")
            continue
        fill = props.get("fill", "#000").strip()
        stroke = props.get("stroke", "none").strip()
        has_fill = fill.lower() not in ("none", "transparent")
        width = _length(props.get("stroke-width", "1"), f"part {pid} stroke-width")
        has_stroke = stroke.lower() not in ("none", "transparent") and width > 0
        rule = props.get("fill-rule", "nonzero").strip()
        if rule not in ("nonzero", "evenodd"):
            problems.append(f"part {pid}: fill-rule {rule!r}")
            continue
        spec = PaintSpec(
            fill=has_fill,
            stroke_width=width if has_stroke else 0.0,
            linejoin=props.get("stroke-linejoin", "miter").strip(),
            linecap=props.get("stroke-linecap", "butt").strip(),
            miter_limit=_length(props.get("stroke-miterlimit", "4"), f"part {pid} stroke-miterlimit"),
        )
        parts.append(ContractPart(id=pid, d=d, fill=fill, fill_rule=rule, spec=spec, color=props.get("data-color", "")))
    if problems:
        raise ValueError("layered SVG breaks the output contract: " + "; ".join(problems))
    return LayeredDocument(view_box=view_box, parts=tuple(parts))


def amodal_masks(doc: LayeredDocument, size: int = 512) -> np.ndarray:
    """Each part's painted region (fill plus stroke) on a ``size`` square, bool ``(K, size, size)``.

    The viewBox is fitted into the square (uniform scale, centred); a part that paints
    nothing gets an empty mask.
    """
    placement = Placement.fit(doc.view_box, size)
    masks = np.zeros((len(doc.parts), size, size), dtype=bool)
    for k, part in enumerate(doc.parts):
        path = to_skia(parse_path_data(part.d), fill_rule=part.fill_rule)
        masks[k] = (
            coverage([(path, part.spec)], (size, size), scale=placement.scale, offset=placement.offset) >= 0.5
        )
    return masks


def layer_masks(text: str | bytes, size: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """``(amodal, visible)`` masks of a layered SVG, bool ``(K, size, size)`` each."""
    amodal = amodal_masks(read_layered_svg(text), size)
    return amodal, visible_masks(amodal)
