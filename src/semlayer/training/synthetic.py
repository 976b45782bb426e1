"""Tiny synthetic data sets in the exact training format (tests and smoke runs; no torch).

Icons are a few overlapping rectangles and ellipses: white fill, black stroke, painted in
order. They are not real training data; use ``semlayer data`` for that.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from semlayer.data.palette import PALETTE

CAPTION = "colorize each semantic part of this line art icon with a distinct flat color"


def _shapes(rng: np.random.Generator, size: int, count: int) -> list[tuple[str, tuple[int, int, int, int]]]:
    shapes = []
    for _ in range(count):
        w, h = rng.integers(size // 5, size // 2, size=2)
        x0 = int(rng.integers(size // 16, size - w - size // 16))
        y0 = int(rng.integers(size // 16, size - h - size // 16))
        kind = "ellipse" if rng.random() < 0.5 else "rectangle"
        shapes.append((kind, (x0, y0, x0 + int(w), y0 + int(h))))
    return shapes


def _overlapping(shape, target, size: int, rng: np.random.Generator):
    """``shape`` moved so that its centre lies inside ``target``'s box (it occludes it)."""
    kind, (x0, y0, x1, y1) = shape
    tx0, ty0, tx1, ty1 = target[1]
    w, h = x1 - x0, y1 - y0
    cx = int(rng.integers(tx0 + (tx1 - tx0) // 4, tx1 - (tx1 - tx0) // 4 + 1))
    cy = int(rng.integers(ty0 + (ty1 - ty0) // 4, ty1 - (ty1 - ty0) // 4 + 1))
    nx0 = int(np.clip(cx - w // 2, 0, size - w - 1))
    ny0 = int(np.clip(cy - h // 2, 0, size - h - 1))
    return kind, (nx0, ny0, nx0 + w, ny0 + h)


def _paint(shapes, size: int, stroke: int, fills: list[tuple[int, int, int]] | None = None) -> Image.Image:
    """Paint shapes in order: white (or ``fills``) interior and black stroke, or flat colour
    fill and stroke alike when ``fills`` is given."""
    im = Image.new("RGB", (size, size), (255, 255, 255))
    d = ImageDraw.Draw(im)
    for k, (kind, box) in enumerate(shapes):
        draw = d.ellipse if kind == "ellipse" else d.rectangle
        if fills is None:
            draw(box, fill=(255, 255, 255), outline=(0, 0, 0), width=stroke)
        else:
            draw(box, fill=fills[k], outline=fills[k], width=stroke)
    return im


def _mask(shapes, size: int, stroke: int) -> np.ndarray:
    """Painted region (fill plus stroke) of the union of ``shapes``, bool ``(size, size)``."""
    im = Image.new("L", (size, size), 0)
    d = ImageDraw.Draw(im)
    for kind, box in shapes:
        (d.ellipse if kind == "ellipse" else d.rectangle)(box, fill=255, outline=255, width=stroke)
    return np.asarray(im) > 127


def write_segmentation_set(folder: str | Path, *, count: int = 4, size: int = 512, seed: int = 0) -> Path:
    """``count`` icons with 2-4 parts each in the segmentation format; returns ``folder``."""
    folder = Path(folder)
    (folder / "source").mkdir(parents=True, exist_ok=True)
    (folder / "target").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    stroke = max(2, size // 80)
    rows = []
    for i in range(count):
        shapes = _shapes(rng, size, int(rng.integers(2, 5)))
        name = f"{i:05d}.png"
        _paint(shapes, size, stroke).save(folder / "source" / name)
        fills = [PALETTE[k % len(PALETTE)] for k in range(len(shapes))]
        _paint(shapes, size, stroke, fills).save(folder / "target" / name)
        rows.append({"source": f"source/{name}", "target": f"target/{name}", "caption": CAPTION})
    (folder / "index.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return folder


def write_completion_set(folder: str | Path, *, count: int = 4, size: int = 256, seed: int = 0) -> Path:
    """``count`` object/occluder composites in the completion format; returns ``folder``."""
    folder = Path(folder)
    for sub in ("occluded", "visible", "whole"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    stroke = max(2, size // 64)
    rows = []
    for i in range(count):
        obj = _shapes(rng, size, 1)[0]
        whole = _mask([obj], size, stroke)
        for _ in range(50):  # rejection sampling: the occluder hides some, not all
            occ = _overlapping(_shapes(rng, size, 1)[0], obj, size, rng)
            visible = whole & ~_mask([occ], size, stroke)
            if 0.1 <= 1.0 - visible.sum() / whole.sum() <= 0.8:
                break
        name = f"{i:05d}.png"
        _paint([obj, occ], size, stroke).save(folder / "occluded" / name)
        Image.fromarray((visible * 255).astype(np.uint8), mode="L").save(folder / "visible" / name)
        Image.fromarray((whole * 255).astype(np.uint8), mode="L").save(folder / "whole" / name)
        hidden = 1.0 - float(visible.sum()) / max(float(whole.sum()), 1.0)
        rows.append(
            {
                "occluded": f"occluded/{name}",
                "visible": f"visible/{name}",
                "whole": f"whole/{name}",
                "object": f"synthetic-{obj[0]}-{i}",
                "occluder": f"synthetic-{occ[0]}-{i}",
                "fragment": 0,
                "n_fragments": 1,
                "hidden_fraction": round(hidden, 4),
            }
        )
    (folder / "index.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return folder
