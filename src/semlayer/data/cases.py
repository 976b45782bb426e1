"""Benchmark cases: a layered icon turned into the inputs a user would give, plus its truth.

A case is a folder:

- ``gt.svg``: one ``<path data-part>`` per part, paint order = document order, viewBox
  ``0 0 512 512``, each drawn white-filled with a black round-joined stroke of the case's
  stroke width (so its painted area, fill plus stroke, is the part's amodal mask);
  ``data-color`` keeps the original fill;
- ``input.svg``: the flattened line drawing, one black compound path of the visible ink
  (exact path booleans);
- ``input.png``: the same drawing rendered at 512 x 512 (8-bit grey, anti-aliased);
- ``meta.json``: ``stroke_width`` (512-px units), source, licence, per-part areas;
- with ``variants=True`` also ``silhouette.svg`` and ``knockout.svg`` (flattened).

Everything is deterministic: the same icons and options give byte-identical files.
"""

from __future__ import annotations

import io
import json
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from semlayer.data.catalog import CatalogEntry
from semlayer.data.contract import layer_masks
from semlayer.data.geometry import Placement, visible_masks
from semlayer.data.normalize import ReferenceIcon
from semlayer.data.render import (
    Scene,
    compound_svg,
    ink_svg,
    knockout_path,
    line_art,
    painted_masks,
    place_shapes,
    silhouette_path,
)
from semlayer.io.atomic import make_folder

CASES_VERSION = 1
FULLY_VISIBLE = 0.98
"""A part is fully visible when its visible area is at least this share of its amodal area."""


@dataclass(frozen=True)
class CaseConfig:
    size: int = 512
    padding: float = 16.0
    """Margin in pixels around the icon's view box (keeps strokes inside the canvas)."""
    min_visible_px: int = 64
    """Every part must keep at least this many visible painted pixels."""
    min_occluded_parts: int = 1
    """At least this many parts must be partly hidden (visible < 98% of amodal)."""
    decimals: int = 2
    variants: bool = False


@dataclass(frozen=True)
class CaseFiles:
    """The content of one case folder, ready to write."""

    id: str
    files: dict[str, bytes] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


def case_id(set_name: str, icon_name: str, stroke_width: float) -> str:
    """``<set>--<icon>--sw<width>``, e.g. ``twemoji--duck--sw6``."""
    return f"{set_name}--{icon_name}--sw{stroke_width:g}"


def _png_gray(image: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(image, dtype=np.uint8), mode="L").save(buf, format="PNG", optimize=True)
    return buf.getvalue()


INK_AGREEMENT = 0.97
"""A case's ``input.svg`` and ``input.png`` must draw the same ink: the IoU of their dark
pixels at least this (the 100 dev cases: 0.987 to 1.000; a boolean that skia-pathops got
wrong gave 0.03 to 0.95, see :func:`semlayer.data.geometry.union`)."""


def _drawn_alike(ink_svg_text: str, drawing: np.ndarray, size: int) -> float:
    """IoU of the dark pixels of the flattened ink (rendered as the pipeline renders an
    SVG) and of the line drawing (uint8, 255 white)."""
    from semlayer.stages.rasterize import make_canvas, render_svg

    ink = render_svg(ink_svg_text.encode(), make_canvas((0, 0, size, size), size)) >= 0.5
    dark = drawing < 128
    union = int((ink | dark).sum())
    return float((ink & dark).sum()) / union if union else 1.0


def gt_svg(scene: Scene) -> str:
    """The ground-truth layered SVG of a scene (output-contract form)."""
    s = scene.size
    lines = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {s} {s}" width="{s}" height="{s}">']
    for k, d in enumerate(scene.shapes):
        color = scene.colors[k] if k < len(scene.colors) else ""
        lines.append(
            f'  <path data-part="{k}" data-color="{color}" fill="#fff" stroke="#000" '
            f'stroke-width="{scene.stroke_width:g}" stroke-linejoin="round" stroke-linecap="round" d="{d}"/>'
        )
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def make_case(
    icon: ReferenceIcon,
    *,
    stroke_width: float,
    config: CaseConfig | None = None,
    split: str = "",
) -> CaseFiles | str:
    """The files of one case, or a reason string when the icon fails the case filter."""
    config = config or CaseConfig()
    if stroke_width <= 0:
        raise ValueError(f"stroke width must be positive, got {stroke_width}")
    scene = place_shapes(
        icon.commands(), icon.view_box, size=config.size, padding=config.padding,
        stroke_width=stroke_width, colors=[p.fill for p in icon.parts], decimals=config.decimals,
    )
    shapes = scene.commands()
    amodal = painted_masks(shapes, stroke_width, config.size)
    visible = visible_masks(amodal)
    a_px = amodal.sum(axis=(1, 2))
    v_px = visible.sum(axis=(1, 2))
    small = [k for k in range(len(shapes)) if v_px[k] < config.min_visible_px]
    if small:
        return f"part(s) {small} keep fewer than {config.min_visible_px} visible px at stroke {stroke_width:g}"
    occluded = int(sum(1 for k in range(len(shapes)) if v_px[k] < FULLY_VISIBLE * a_px[k]))
    if occluded < config.min_occluded_parts:
        return f"{occluded} partly hidden parts (fewer than {config.min_occluded_parts})"
    import pathops

    cid = case_id(icon.set, icon.name, stroke_width)
    gt = gt_svg(scene)
    try:
        drawing = line_art(shapes, stroke_width, config.size)
        ink = ink_svg(shapes, stroke_width, config.size, decimals=config.decimals)
        agreement = _drawn_alike(ink, drawing, config.size)
        if agreement < INK_AGREEMENT:
            return f"its flattened ink draws something else than its line drawing (IoU {agreement:.3f})"
        files = {
            "gt.svg": gt.encode(),
            "input.svg": ink.encode(),
            "input.png": _png_gray(drawing),
        }
        if config.variants:
            files["silhouette.svg"] = compound_svg(silhouette_path(shapes, stroke_width), config.size).encode()
            files["knockout.svg"] = compound_svg(knockout_path(shapes, stroke_width), config.size).encode()
    except pathops.PathOpsError as exc:
        return f"path booleans failed ({exc})"
    placement = Placement.fit(icon.view_box, config.size, padding=config.padding)
    info = icon.info
    meta = {
        "id": cid,
        "set": icon.set,
        "icon": icon.name,
        "split": split,
        "stroke_width": float(stroke_width),
        "size": config.size,
        "n_parts": len(shapes),
        "n_occluded": occluded,
        "order": list(range(len(shapes))),
        "parts": [
            {
                "index": k,
                "color": icon.parts[k].fill,
                "amodal_px": int(a_px[k]),
                "visible_px": int(v_px[k]),
                "hidden_fraction": round(1.0 - float(v_px[k]) / float(a_px[k]), 4),
            }
            for k in range(len(shapes))
        ],
        "source": {
            "set": icon.set,
            "icon": icon.name,
            "package": f"@iconify-json/{icon.set}" + (f"@{info.version}" if info.version else ""),
            "view_box": list(icon.view_box),
            "license": info.license,
            "author": info.author,
            "url": info.url,
        },
        "placement": {"scale": placement.scale, "offset": list(placement.offset), "padding": config.padding},
        "generator": {"name": "semlayer data cases", "version": CASES_VERSION},
    }
    files["meta.json"] = (json.dumps(meta, indent=1, sort_keys=True) + "\n").encode()
    return CaseFiles(id=cid, files=files, meta=meta)


def write_case(case: CaseFiles, root: str | Path) -> Path:
    """Write a case folder ``root/<id>/`` (files replaced atomically)."""
    from semlayer.io.atomic import write_atomic

    folder = Path(root) / case.id
    make_folder(folder)
    for name, data in case.files.items():
        write_atomic(folder / name, data)
    return folder


@dataclass(frozen=True)
class Selection:
    """What :func:`select_cases` chose, and what it skipped with reasons."""

    cases: tuple[CaseFiles, ...]
    skipped: tuple[tuple[str, str], ...]


def select_cases(
    entries: Sequence[CatalogEntry],
    *,
    quotas: dict[str, int],
    split: str,
    stroke_widths: Sequence[float],
    config: CaseConfig | None = None,
) -> Selection:
    """Pick ``quotas[set]`` cases per set from ``split``, in the catalog's rank order.

    Stroke widths alternate over accepted cases of a set (``stroke_widths[i % n]``); an
    icon that fails the case filter at its width is skipped.
    """
    if not stroke_widths:
        raise ValueError("at least one stroke width is needed")
    config = config or CaseConfig()
    chosen: list[CaseFiles] = []
    skipped: list[tuple[str, str]] = []
    for set_name, quota in quotas.items():
        pool = sorted((e for e in entries if e.icon.set == set_name and e.split == split), key=lambda e: e.rank)
        got = 0
        for entry in pool:
            if got >= quota:
                break
            sw = float(stroke_widths[got % len(stroke_widths)])
            result = make_case(entry.icon, stroke_width=sw, config=config, split=split)
            if isinstance(result, str):
                skipped.append((entry.icon.key, result))
                continue
            chosen.append(result)
            got += 1
        if got < quota:
            raise ValueError(
                f"only {got} of {quota} {set_name} cases available in split {split!r} "
                f"({len(pool)} candidates); lower the quota"
            )
    return Selection(cases=tuple(chosen), skipped=tuple(skipped))


_COPYRIGHT = {
    "twemoji": "Copyright Twitter, Inc and other contributors (Twemoji graphics, maintained at github.com/jdecked/twemoji)",
    "flat-color-icons": "Copyright (c) Icons8 (github.com/icons8/flat-color-icons)",
    "fluent-emoji-flat": "Copyright (c) Microsoft Corporation (github.com/microsoft/fluentui-emoji)",
    "noto": "Copyright Google Inc. (github.com/googlefonts/noto-emoji)",
}
_LICENSE_NOTES = {
    "CC-BY-4.0": "Creative Commons Attribution 4.0 International, https://creativecommons.org/licenses/by/4.0/",
    "MIT": "MIT License (text below)",
    "Apache-2.0": "Apache License 2.0, https://www.apache.org/licenses/LICENSE-2.0",
}
_MIT_TEXT = """Permission is hereby granted, free of charge, to any person obtaining a copy of this software
and associated documentation files (the "Software"), to deal in the Software without restriction,
including without limitation the rights to use, copy, modify, merge, publish, distribute,
sublicense, and/or sell copies of the Software, and to permit persons to whom the Software is
furnished to do so, subject to the following conditions:

The above copyright notice and this permission notice shall be included in all copies or
substantial portions of the Software.

THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED, INCLUDING BUT
NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND
NONINFRINGEMENT. IN NO EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES
OR OTHER LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM, OUT OF OR IN
CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE SOFTWARE."""


def _licenses_md(cases: Sequence[CaseFiles]) -> str:
    by_set: dict[str, list[dict]] = {}
    for c in cases:
        by_set.setdefault(c.meta["set"], []).append(c.meta)
    lines = [
        "# Licences and attribution",
        "",
        "Every case in this folder is derived from one icon of the sets below: its fills were removed,",
        "its shapes redrawn as black outlines on white, resized to 512 px, rendered and flattened, and",
        "its layers written as ground truth (gt.svg). The original icons' licences apply to the cases.",
        "",
    ]
    licences = set()
    for set_name in sorted(by_set):
        metas = by_set[set_name]
        src = metas[0]["source"]
        licences.add(src["license"])
        lines += [
            f"## {set_name}",
            "",
            f"- Source: npm package `{src['package']}` (Iconify JSON){', upstream ' + src['url'] if src['url'] else ''}",
            f"- Author: {src['author'] or 'unknown'}",
        ]
        if set_name in _COPYRIGHT:
            lines.append(f"- {_COPYRIGHT[set_name]}")
        lines += [
            f"- Licence: {src['license'] or 'unknown'}" + (f", {_LICENSE_NOTES[src['license']]}" if src["license"] in _LICENSE_NOTES else ""),
            f"- Icons used ({len({m['icon'] for m in metas})}): " + ", ".join(sorted({m["icon"] for m in metas})),
            "",
        ]
    if "MIT" in licences:
        lines += ["## MIT License", "", _MIT_TEXT, ""]
    return "\n".join(lines)


def write_cases(selection: Selection, root: str | Path, *, params: dict | None = None) -> list[dict]:
    """Write every case plus ``cases.json`` and ``LICENSES.md``; remove stale case folders.

    A stale folder is one holding a ``meta.json`` of this generator whose id is no longer
    selected (other files and folders are left alone).
    """
    from semlayer.io.atomic import write_atomic

    root = Path(root)
    make_folder(root)
    ids = {c.id for c in selection.cases}
    for meta_path in sorted(root.glob("*/meta.json")):
        try:
            old = json.loads(meta_path.read_text("utf-8"))
        except (OSError, ValueError):
            continue
        if old.get("generator", {}).get("name") == "semlayer data cases" and meta_path.parent.name not in ids:
            shutil.rmtree(meta_path.parent)
    listing = []
    for case in selection.cases:
        write_case(case, root)
        m = case.meta
        listing.append(
            {
                "id": case.id,
                "set": m["set"],
                "icon": m["icon"],
                "split": m["split"],
                "stroke_width": m["stroke_width"],
                "n_parts": m["n_parts"],
                "n_occluded": m["n_occluded"],
                "license": m["source"]["license"],
            }
        )
    doc = {"generator": {"name": "semlayer data cases", "version": CASES_VERSION, **(params or {})}, "cases": listing}
    write_atomic(root / "cases.json", json.dumps(doc, indent=1, sort_keys=True) + "\n")
    write_atomic(root / "LICENSES.md", _licenses_md(selection.cases))
    return listing


@dataclass(frozen=True)
class Case:
    """A case read back: ground-truth masks at ``size`` and the inputs' paths."""

    folder: Path
    meta: dict
    gt_amodal: np.ndarray
    """bool ``(K, size, size)``, paint order."""
    gt_visible: np.ndarray

    @property
    def id(self) -> str:
        return self.meta.get("id", self.folder.name)


def find_cases(root: str | Path) -> list[Path]:
    """Case folders under ``root`` (``root`` itself if it is one), sorted by name."""
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"{root}: not a folder")
    if (root / "gt.svg").is_file():
        return [root]
    found = sorted(p.parent for p in root.glob("*/gt.svg"))
    if not found:
        raise ValueError(f"{root}: no case folders (sub-folders with gt.svg)")
    return found


def case_folders(root: str | Path, *, limit: int = 0) -> list[str]:
    """The case folders under ``root`` (those holding a ``gt.svg``), sorted; only the first
    ``limit`` when it is above 0."""
    folders = sorted(str(p) for p in Path(root).iterdir() if (p / "gt.svg").exists())
    return folders[:limit] if limit > 0 else folders


def add_case_arguments(parser) -> None:
    """The arguments of a script that runs the pipeline over benchmark cases: ``folder``,
    ``--input svg|png``, ``--jobs`` (default 2) and ``--limit`` (the first N cases)."""
    parser.add_argument("folder", help="a folder of benchmark cases")
    parser.add_argument("--input", choices=("svg", "png"), default="svg")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--limit", type=int, default=0)


def map_cases(fn, tasks: Sequence, *, jobs: int = 1, chunksize: int = 1) -> list:
    """``fn`` over ``tasks`` in ``jobs`` worker processes (in this one when ``jobs`` is 1
    or less), results in the tasks' order. ``fn`` must be importable by the workers."""
    if jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs) as ex:
            return list(ex.map(fn, tasks, chunksize=chunksize))
    return [fn(t) for t in tasks]


def load_case(folder: str | Path, *, size: int = 512) -> Case:
    """Read a case's ``meta.json`` and its ground-truth masks from ``gt.svg``."""
    folder = Path(folder)
    problems = [name for name in ("gt.svg", "meta.json") if not (folder / name).is_file()]
    if problems:
        raise ValueError(f"{folder}: missing {', '.join(problems)}")
    meta = json.loads((folder / "meta.json").read_text("utf-8"))
    if "stroke_width" not in meta:
        raise ValueError(f"{folder}/meta.json: no stroke_width")
    amodal, visible = layer_masks((folder / "gt.svg").read_bytes(), size)
    return Case(folder=folder, meta=meta, gt_amodal=amodal, gt_visible=visible)
