"""SemLayer-Segmentation: (prompt, line drawing, colourised parts) triplets.

Folder layout (what EasyControl-style trainers read)::

    index.jsonl    {"source": "source/<id>.png", "target": "target/<id>.png", "caption": "..."}
    source/<id>.png  512 x 512 RGB: the line drawing (black strokes on white, anti-aliased)
    target/<id>.png  512 x 512 RGB: white background; part k's VISIBLE painted region (fill
                     plus stroke, after painter's order) in PALETTE[k % len(PALETTE)], k the
                     paint-order index; hard edges, no outlines
    meta.json      options, counts, build time

``<id>`` is ``<set>--<icon>--sw<width>``. Icons cycle through the stroke widths in catalog
order, so the same command writes the same files.
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from semlayer.data.catalog import CatalogEntry, run_parallel
from semlayer.data.cases import case_id
from semlayer.data.geometry import visible_masks
from semlayer.data.render import colorized, line_art, painted_masks, place_shapes
from semlayer.io.atomic import make_folder

DEFAULT_CAPTION = "colorize each semantic part of this line-art icon with a distinct flat color"
SEGMENTATION_VERSION = 1


def _png_rgb(image: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(image, dtype=np.uint8), mode="RGB").save(buf, format="PNG", compress_level=6)
    return buf.getvalue()


def segmentation_pair(entry: CatalogEntry, *, stroke_width: float, size: int = 512, padding: float = 16.0) -> tuple[np.ndarray, np.ndarray]:
    """``(source, target)`` uint8 RGB images ``(size, size, 3)`` of one icon."""
    icon = entry.icon
    scene = place_shapes(icon.commands(), icon.view_box, size=size, padding=padding, stroke_width=stroke_width)
    shapes = scene.commands()
    art = line_art(shapes, stroke_width, size)
    source = np.repeat(art[..., None], 3, axis=2)
    target = colorized(visible_masks(painted_masks(shapes, stroke_width, size)))
    return source, target


def _build_one(args: tuple[CatalogEntry, float, int, float, str]) -> str:
    entry, sw, size, padding, out = args
    from semlayer.io.atomic import write_atomic

    rid = case_id(entry.icon.set, entry.icon.name, sw)
    source, target = segmentation_pair(entry, stroke_width=sw, size=size, padding=padding)
    write_atomic(Path(out) / "source" / f"{rid}.png", _png_rgb(source))
    write_atomic(Path(out) / "target" / f"{rid}.png", _png_rgb(target))
    return rid


def build_segmentation(
    entries: Sequence[CatalogEntry],
    out: str | Path,
    *,
    stroke_widths: Sequence[float] = (6.0, 10.0, 14.0),
    size: int = 512,
    padding: float = 16.0,
    caption: str = DEFAULT_CAPTION,
    limit: int | None = None,
    jobs: int | None = None,
    progress: bool = False,
) -> dict:
    """Write the segmentation dataset for ``entries`` into ``out``; returns the summary."""
    from semlayer.io.atomic import write_atomic

    if not stroke_widths or any(w <= 0 for w in stroke_widths):
        raise ValueError(f"stroke widths must be positive, got {list(stroke_widths)}")
    if not entries:
        raise ValueError("no icons to build the segmentation dataset from")
    out = Path(out)
    make_folder(out / "source")
    make_folder(out / "target")
    chosen = list(entries)[:limit] if limit else list(entries)
    start = time.perf_counter()
    tasks = [(e, float(stroke_widths[i % len(stroke_widths)]), size, padding, str(out)) for i, e in enumerate(chosen)]
    # An icon whose worker process dies is left out (the rest of the set is built).
    ids = run_parallel(_build_one, tasks, jobs=jobs, progress=progress, desc="segmentation", died=lambda task: None)
    rows = [{"source": f"source/{rid}.png", "target": f"target/{rid}.png", "caption": caption} for rid in ids if rid is not None]
    write_atomic(out / "index.jsonl", "".join(json.dumps(r) + "\n" for r in rows))
    summary = {
        "version": SEGMENTATION_VERSION,
        "rows": len(rows),
        "size": size,
        "padding": padding,
        "stroke_widths": list(stroke_widths),
        "caption": caption,
        "sets": sorted({e.icon.set for e in chosen}),
        "splits": sorted({e.split for e in chosen}),
        "build_seconds": round(time.perf_counter() - start, 3),
    }
    write_atomic(out / "meta.json", json.dumps(summary, indent=1, sort_keys=True) + "\n")
    return summary
