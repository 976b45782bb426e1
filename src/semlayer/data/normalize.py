"""Normalise a layered icon to closed filled shapes in paint order, and filter as the paper does.

The paper keeps icons of 4 to 10 paths, each a single closed contour with a flat fill. The
Iconify sets need care first (``NOTES.md``):

- the optimizer drops the final ``Z`` of filled paths: every filled subpath counts as closed;
- it merges same-colour shapes into one path with several islands: islands that neither
  contain nor cut holes into one another become separate parts (paint order kept);
- groups with transforms, ``<use>``, clip paths and basic shapes are baked into plain paths
  by picosvg; gradients, patterns, masks, translucency, text and images are refused;
- skin-tone variants repeat one geometry: :func:`geometry_key` ignores colour so duplicates
  can be dropped, and :func:`name_stem` strips tone suffixes so variants share a split.

A part with a hole (a ring, a letter O) is not one closed contour: such icons are refused.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field

from semlayer.data.geometry import (
    Command,
    close_subpaths,
    format_path_data,
    from_pathops,
    parse_path_data,
    to_pathops,
)
from semlayer.data.sources import IconSVG, SetInfo

NORMALIZER_VERSION = 1
"""Bumped whenever the output of :func:`normalize_icon` changes (invalidates caches)."""


@dataclass(frozen=True)
class FilterConfig:
    """The paper's filter: ``min_parts`` to ``max_parts`` closed, flat-filled shapes."""

    min_parts: int = 4
    max_parts: int = 10
    min_island_fraction: float = 1e-4
    """Islands smaller than this share of the view box area are slivers and are dropped."""
    ndigits: int = 4
    """Decimals picosvg keeps (user units)."""


@dataclass(frozen=True)
class ReferencePart:
    """One layer of a reference icon: a single closed contour with a flat opaque fill."""

    d: str
    """Absolute ``M L Q C Z`` path data in the icon's user units; exactly one subpath."""
    fill: str
    """``#rrggbb``."""
    element: int
    """Index of the source element (after picosvg) this island came from."""


@dataclass(frozen=True)
class ReferenceIcon:
    """A layered icon: parts bottom to top (paint order = layer order)."""

    set: str
    name: str
    view_box: tuple[float, float, float, float]
    parts: tuple[ReferencePart, ...]
    info: SetInfo = field(default_factory=lambda: SetInfo(prefix=""))

    @property
    def key(self) -> str:
        return f"{self.set}/{self.name}"

    def commands(self) -> list[list[Command]]:
        """Each part's commands (user units)."""
        return [parse_path_data(p.d) for p in self.parts]


@dataclass(frozen=True)
class Rejected:
    """An icon the filter refused, and why."""

    set: str
    name: str
    reason: str


_DRAWN = re.compile(r"<(path|circle|ellipse|rect|polygon|polyline|line|use)\b")
_HIDDEN_BLOCK = re.compile(r"<(defs|clipPath|mask|symbol)\b.*?</\1>", re.S)
_REFUSED = (
    ("Gradient", "gradient fill"),
    ("<pattern", "pattern fill"),
    ("<mask", "mask"),
    ("<image", "embedded image"),
    ("<text", "text"),
    ("<filter", "filter"),
)


def prefilter(icon: IconSVG, config: FilterConfig) -> str | None:
    """A reason to refuse ``icon`` read from its text alone (cheap), or ``None``.

    Every drawn element yields at least one part, so more than ``max_parts`` drawn elements
    outside ``<defs>``/``<clipPath>`` can never pass.
    """
    for token, reason in _REFUSED:
        if token in icon.svg:
            return reason
    drawn = len(_DRAWN.findall(_HIDDEN_BLOCK.sub("", icon.svg)))
    if drawn > config.max_parts:
        return f"{drawn} drawn elements (more than {config.max_parts} parts)"
    return None


def _picosvg(svg: str, ndigits: int):
    from picosvg.svg import SVG

    # picosvg resolves <use> through xlink:href only.
    svg = re.sub(r"<use([^>]*?)\shref=", r"<use\1 xlink:href=", svg)
    return SVG.fromstring(svg).topicosvg(ndigits=ndigits)


def normalize_color(value: str) -> str | None:
    """``#rrggbb`` of an SVG colour, or ``None`` if it is not a flat colour."""
    from PIL import ImageColor

    value = value.strip().lower()
    if value in ("currentcolor",):
        return "#000000"
    if not value or value == "none" or value.startswith("url("):
        return None
    try:
        rgb = ImageColor.getrgb(value)
    except ValueError:
        return None
    if len(rgb) == 4 and rgb[3] != 255:
        return None
    return "#{:02x}{:02x}{:02x}".format(*rgb[:3])


def split_islands(commands: list[Command], *, fill_rule: str, min_area: float) -> list[list[Command]] | str:
    """The islands of one filled path as separate single-contour paths, or a reason string.

    The path is simplified with exact booleans (its fill rule resolved, overlapping
    subpaths unioned); if the simplified contours enclose holes the path is refused.
    Islands with area below ``min_area`` are dropped.
    """
    import pathops

    path = to_pathops(close_subpaths(commands), fill_rule=fill_rule)
    try:
        path.simplify()
    except pathops.PathOpsError as exc:
        return f"path simplification failed ({exc})"
    contours = [c for c in path.contours]
    areas = [abs(c.area) for c in contours]
    total = abs(path.area)
    if sum(areas) > total * (1 + 1e-6) + 1e-9:
        return "a part has a hole (more than one contour per shape)"
    out = []
    for contour, area in zip(contours, areas):
        if area < min_area:
            continue
        out.append(close_subpaths(from_pathops(contour)))
    return out


def normalize_icon(icon: IconSVG, *, config: FilterConfig | None = None) -> ReferenceIcon | Rejected:
    """The icon as closed filled shapes in paint order, or why it was refused."""
    config = config or FilterConfig()

    def reject(reason: str) -> Rejected:
        return Rejected(set=icon.set, name=icon.name, reason=reason)

    reason = prefilter(icon, config)
    if reason:
        return reject(reason)
    try:
        pico = _picosvg(icon.svg, config.ndigits)
    except Exception as exc:  # noqa: BLE001 - picosvg raises many types for unsupported input
        return reject(f"picosvg: {type(exc).__name__}: {str(exc)[:80]}")
    vx, vy, vw, vh = icon.view_box
    min_area = config.min_island_fraction * vw * vh
    parts: list[ReferencePart] = []
    for index, shape in enumerate(pico.shapes()):
        fill_value = (shape.fill or "").strip()
        if fill_value == "none" or not fill_value:
            continue
        if "url(" in fill_value:
            return reject("gradient or pattern fill")
        if float(shape.opacity) * float(shape.fill_opacity) < 1.0:
            return reject("translucent fill")
        color = normalize_color(fill_value)
        if color is None:
            return reject(f"unsupported fill {fill_value!r}")
        try:
            commands = parse_path_data(shape.d)
        except ValueError as exc:
            return reject(f"bad path data ({exc})")
        if not commands:
            continue
        islands = split_islands(commands, fill_rule=shape.fill_rule or "nonzero", min_area=min_area)
        if isinstance(islands, str):
            return reject(islands)
        for island in islands:
            parts.append(ReferencePart(d=format_path_data(island, decimals=4), fill=color, element=index))
        if len(parts) > config.max_parts:
            return reject(f"more than {config.max_parts} parts")
    if len(parts) < config.min_parts:
        return reject(f"{len(parts)} parts (fewer than {config.min_parts})")
    return ReferenceIcon(set=icon.set, name=icon.name, view_box=icon.view_box, parts=tuple(parts), info=icon.info)


def part_keys(icon: ReferenceIcon) -> list[str]:
    """A hash per part of its geometry (colour ignored), like :func:`geometry_key`."""
    vx, vy, vw, vh = icon.view_box
    size = max(vw, vh)
    keys = []
    for part in icon.parts:
        h = hashlib.sha256()
        for letter, coords in parse_path_data(part.d):
            vals = [round(((v - (vx if i % 2 == 0 else vy)) / size) * 500) for i, v in enumerate(coords)]
            h.update(letter.encode() + ",".join(map(str, vals)).encode() + b";")
        keys.append(h.hexdigest()[:16])
    return keys


def geometry_key(icon: ReferenceIcon) -> str:
    """A hash of the parts' geometry (colour ignored), in view-box-relative units.

    Coordinates are rounded to 1/500 of the view box's long side, so skin-tone variants
    (same paths, other fills) get the same key.
    """
    vx, vy, vw, vh = icon.view_box
    size = max(vw, vh)
    h = hashlib.sha256()
    for part in icon.parts:
        for letter, coords in parse_path_data(part.d):
            vals = [
                round(((v - (vx if i % 2 == 0 else vy)) / size) * 500) for i, v in enumerate(coords)
            ]
            h.update(letter.encode() + ",".join(map(str, vals)).encode() + b";")
        h.update(b"|")
    return h.hexdigest()[:16]


_TONE_WORDS = r"(?:light|medium-light|medium|medium-dark|dark)"
_TWEMOJI_TONE = re.compile(rf"-{_TONE_WORDS}-skin-tone")
_NUMBERED_TONE = re.compile(r"-(?:tone|skin-tone)-?[1-5]\b")
_TRAILING_TONE = re.compile(rf"-{_TONE_WORDS}$")


def name_stem(name: str, *, names: frozenset[str] | set[str] = frozenset()) -> str:
    """The icon name without skin-tone qualifiers (variants of one emoji share a stem).

    ``-<tone>-skin-tone`` and ``-tone<N>`` are removed anywhere; a trailing ``-<tone>``
    (the fluent style) only when the remaining name is also in ``names``.

    >>> name_stem("handshake-light-skin-tone-dark-skin-tone")
    'handshake'
    >>> name_stem("waving-hand-medium-dark", names={"waving-hand"})
    'waving-hand'
    >>> name_stem("flag-for-flag-nepal")
    'flag-nepal'
    >>> name_stem("crescent-moon-dark")
    'crescent-moon-dark'
    """
    stem = _TWEMOJI_TONE.sub("", name)
    if stem.startswith("flag-for-flag-"):  # twemoji names many flags twice
        stem = "flag-" + stem[len("flag-for-flag-"):]
    stem = _NUMBERED_TONE.sub("", stem)
    m = _TRAILING_TONE.search(stem)
    if m and stem[: m.start()] in names:
        stem = stem[: m.start()]
    return stem
