"""Icon sources: Iconify JSON icon sets and folders of SVG files.

A *source* is any of:

- an Iconify ``icons.json`` file (the npm package ``@iconify-json/<set>``);
- a folder holding ``icons.json`` (an unpacked package, ``package/`` included or not);
- a cache folder of several unpacked sets, as ``semlayer data fetch`` writes it
  (``<cache>/<set>/package/icons.json``) or as ``npm pack`` leaves them unpacked
  (``<cache>/iconify-json-<set>-<version>/package/icons.json``);
- a folder of ``*.svg`` files (one icon each; the set name is the folder name).

Readers yield :class:`IconSVG` records: a standalone SVG document per icon, aliases skipped
(they repeat their parent's geometry).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

SVG_NS = "http://www.w3.org/2000/svg"

RESERVED_SETS: frozenset[str] = frozenset({"fxemoji", "emojione", "openmoji", "streamline-emojis"})
"""Sets kept for independent evaluation: never used for training, tuning or the dev benchmark."""

DEVELOPMENT_SETS: tuple[str, ...] = ("twemoji", "fluent-emoji-flat", "flat-color-icons", "noto")
"""Layered sets (flat opaque fills, paint order = layer order) for training, tuning and dev."""


@dataclass(frozen=True)
class SetInfo:
    """Who made an icon set and under which licence."""

    prefix: str
    name: str = ""
    version: str = ""
    author: str = ""
    url: str = ""
    license: str = ""
    license_url: str = ""


@dataclass(frozen=True)
class IconSVG:
    """One icon as a standalone SVG document."""

    set: str
    name: str
    svg: str
    view_box: tuple[float, float, float, float]
    info: SetInfo


def check_not_reserved(set_name: str, *, evaluation: bool = False) -> None:
    """Raise ``ValueError`` for the sets reserved for independent evaluation, unless
    ``evaluation`` (building evaluation cases), which in turn admits only those sets."""
    if evaluation:
        if set_name not in RESERVED_SETS:
            raise ValueError(
                f"icon set {set_name!r} is a development set; evaluation cases come only from "
                f"{', '.join(sorted(RESERVED_SETS))}"
            )
        return
    if set_name in RESERVED_SETS:
        raise ValueError(
            f"icon set {set_name!r} is reserved for independent evaluation; "
            f"use one of {', '.join(DEVELOPMENT_SETS)}"
        )


def find_icon_sets(source: str | Path) -> dict[str, Path]:
    """Map set prefix -> ``icons.json`` path (or SVG folder) for everything under ``source``.

    Raises ``ValueError`` when ``source`` holds no icon set.
    """
    root = Path(source)
    if not root.exists():
        raise ValueError(f"{root}: no such file or folder")
    found: dict[str, Path] = {}
    if root.is_file():
        if root.suffix != ".json":
            raise ValueError(f"{root}: expected an Iconify icons.json file or a folder")
        found[_prefix_of(root)] = root
        return found
    candidates = [root / "icons.json", root / "package" / "icons.json"]
    candidates += sorted(root.glob("*/icons.json")) + sorted(root.glob("*/package/icons.json"))
    for path in candidates:
        if path.is_file():
            prefix = _prefix_of(path)
            found.setdefault(prefix, path)
    if not found and any(root.glob("*.svg")):
        found[root.name] = root
    if not found:
        raise ValueError(
            f"{root}: no icon set found (expected icons.json, <set>/package/icons.json or *.svg files)"
        )
    return found


def _prefix_of(icons_json: Path) -> str:
    with icons_json.open("rb") as fh:
        head = fh.read(4096).decode("utf-8", "replace")
    m = re.search(r'"prefix"\s*:\s*"([^"]+)"', head)
    if m:
        return m.group(1)
    data = json.loads(icons_json.read_text("utf-8"))
    if "prefix" not in data:
        raise ValueError(f"{icons_json}: not an Iconify icon set (no 'prefix')")
    return str(data["prefix"])


def read_set_info(icons_json: Path) -> SetInfo:
    """Licence and author of an Iconify set (from ``info`` in icons.json or info.json)."""
    data = json.loads(icons_json.read_text("utf-8"))
    info = data.get("info")
    if not info and (icons_json.parent / "info.json").is_file():
        info = json.loads((icons_json.parent / "info.json").read_text("utf-8"))
    info = info or {}
    version = ""
    if (icons_json.parent / "package.json").is_file():
        version = str(json.loads((icons_json.parent / "package.json").read_text("utf-8")).get("version", ""))
    author = info.get("author") or {}
    lic = info.get("license") or {}
    return SetInfo(
        prefix=str(data.get("prefix", "")),
        name=str(info.get("name", "")),
        version=version,
        author=str(author.get("name", "")),
        url=str(author.get("url", "")),
        license=str(lic.get("spdx") or lic.get("title") or ""),
        license_url=str(lic.get("url", "")),
    )


def iter_iconify(icons_json: str | Path, *, evaluation: bool = False) -> Iterator[IconSVG]:
    """Every icon (aliases skipped) of an Iconify ``icons.json``, in name order
    (``evaluation``: see :func:`check_not_reserved`)."""
    path = Path(icons_json)
    data = json.loads(path.read_text("utf-8"))
    if "icons" not in data or "prefix" not in data:
        raise ValueError(f"{path}: not an Iconify icon set (needs 'prefix' and 'icons')")
    prefix = str(data["prefix"])
    check_not_reserved(prefix, evaluation=evaluation)
    info = read_set_info(path)
    default_w = float(data.get("width", 16))
    default_h = float(data.get("height", 16))
    for name in sorted(data["icons"]):
        icon = data["icons"][name]
        left = float(icon.get("left", data.get("left", 0)))
        top = float(icon.get("top", data.get("top", 0)))
        w = float(icon.get("width", default_w))
        h = float(icon.get("height", default_h))
        body = icon["body"]
        svg = (
            f'<svg xmlns="{SVG_NS}" xmlns:xlink="http://www.w3.org/1999/xlink" '
            f'viewBox="{left:g} {top:g} {w:g} {h:g}">{body}</svg>'
        )
        yield IconSVG(set=prefix, name=name, svg=svg, view_box=(left, top, w, h), info=info)


def iter_svg_folder(folder: str | Path, *, set_name: str | None = None, evaluation: bool = False) -> Iterator[IconSVG]:
    """Every ``*.svg`` in ``folder`` (not recursive), in name order; licence unknown."""
    root = Path(folder)
    prefix = set_name or root.name
    check_not_reserved(prefix, evaluation=evaluation)
    info = SetInfo(prefix=prefix)
    for path in sorted(root.glob("*.svg")):
        text = path.read_text("utf-8")
        yield IconSVG(set=prefix, name=path.stem, svg=text, view_box=_view_box(text, path), info=info)


_VIEWBOX = re.compile(r'viewBox\s*=\s*["\']([^"\']+)["\']')
_WH = re.compile(r'\b(width|height)\s*=\s*["\']\s*([\d.]+)\s*(?:px)?\s*["\']')


def _view_box(text: str, path: Path) -> tuple[float, float, float, float]:
    m = _VIEWBOX.search(text)
    if m:
        nums = [float(v) for v in re.split(r"[\s,]+", m.group(1).strip())]
        if len(nums) == 4 and nums[2] > 0 and nums[3] > 0:
            return (nums[0], nums[1], nums[2], nums[3])
    dims = dict(_WH.findall(text[: text.find(">") + 1]))
    if "width" in dims and "height" in dims:
        return (0.0, 0.0, float(dims["width"]), float(dims["height"]))
    raise ValueError(f"{path}: SVG has neither a viewBox nor a width and height")


def iter_icons(source: str | Path, *, sets: list[str] | None = None, evaluation: bool = False) -> Iterator[IconSVG]:
    """Icons of every set under ``source`` (or only ``sets``), sets in name order.

    Raises ``ValueError`` if a requested set is missing or reserved (with ``evaluation``:
    if it is not reserved).
    """
    found = find_icon_sets(source)
    if sets:
        for s in sets:
            check_not_reserved(s, evaluation=evaluation)
        missing = [s for s in sets if s not in found]
        if missing:
            raise ValueError(
                f"{source}: icon set(s) {', '.join(missing)} not found; "
                f"available: {', '.join(sorted(found)) or 'none'}"
            )
        chosen = {s: found[s] for s in sets}
    else:
        chosen = {s: p for s, p in found.items() if (s in RESERVED_SETS) == evaluation}
    for prefix in sorted(chosen):
        path = chosen[prefix]
        if path.is_dir():
            yield from iter_svg_folder(path, set_name=prefix, evaluation=evaluation)
        else:
            yield from iter_iconify(path, evaluation=evaluation)
