"""Readers of the two training sets (the format of ``semlayer data``), with no torch import.

Segmentation folder: ``index.jsonl`` rows ``{"source": "source/<id>.png", "target":
"target/<id>.png", "caption": str}``; source: 512 x 512 RGB line drawing (black on white);
target: 512 x 512 RGB, white background, each part's visible painted region flat in
``PALETTE[k % len(PALETTE)]``.

Completion folder: ``index.jsonl`` rows ``{"occluded", "visible", "whole", "object",
"occluder", "fragment", "n_fragments", "hidden_fraction"}``; 256 x 256 PNGs: occluded RGB line
drawing of the composite, visible L mask (255 = visible region of the object fragment),
whole L mask (255 = the object's complete painted region).

Samples come back as float32 arrays ``(C, R, R)`` at the training resolution ``R``:
images in [-1, 1], masks in {0, 1}.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from semlayer.errors import InputError

SEGMENTATION_KEYS = {"source": str, "target": str, "caption": str}
COMPLETION_KEYS = {
    "occluded": str,
    "visible": str,
    "whole": str,
    "object": str,
    "occluder": str,
    "fragment": int,
    "n_fragments": int,
    "hidden_fraction": (int, float),
}
MAX_LISTED = 10


def read_index(folder: str | Path, keys: dict[str, Any], *, what: str) -> list[dict[str, Any]]:
    """Rows of ``folder/index.jsonl``; one :class:`InputError` lists every problem found
    (bad JSON, missing or mistyped keys, missing files), at most ten of them."""
    folder = Path(folder)
    index = folder / "index.jsonl"
    if not index.is_file():
        raise InputError(f"{what} data set {folder}: no index.jsonl")
    rows: list[dict[str, Any]] = []
    problems: list[str] = []
    with index.open(encoding="utf-8") as fh:
        for n, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except ValueError as exc:
                problems.append(f"line {n}: not JSON ({exc.msg})")
                continue
            if not isinstance(row, dict):
                problems.append(f"line {n}: not a JSON object")
                continue
            for key, typ in keys.items():
                if key not in row:
                    problems.append(f"line {n}: missing {key!r}")
                elif not isinstance(row[key], typ) or isinstance(row[key], bool):
                    problems.append(f"line {n}: {key!r} has type {type(row[key]).__name__}")
                elif typ is str and key not in ("caption", "object", "occluder"):
                    path = (folder / row[key]).resolve()
                    if folder.resolve() not in path.parents:
                        problems.append(f"line {n}: {key!r} leaves the data folder")
                    elif not path.is_file():
                        problems.append(f"line {n}: {row[key]} not found")
            rows.append(row)
    if not rows and not problems:
        problems.append("index.jsonl has no rows")
    if problems:
        more = f" (and {len(problems) - MAX_LISTED} more)" if len(problems) > MAX_LISTED else ""
        raise InputError(f"{what} data set {folder}: " + "; ".join(problems[:MAX_LISTED]) + more)
    return rows


def _load_rgb(path: Path, size: int, *, nearest: bool = False) -> np.ndarray:
    with Image.open(path) as im:
        im = im.convert("RGB")
        if im.size != (size, size):
            im = im.resize((size, size), Image.Resampling.NEAREST if nearest else Image.Resampling.BOX)
        arr = np.asarray(im, dtype=np.float32)
    return (arr.transpose(2, 0, 1) / 127.5 - 1.0).astype(np.float32)


def _load_mask(path: Path, size: int) -> np.ndarray:
    with Image.open(path) as im:
        im = im.convert("L")
        if im.size != (size, size):
            im = im.resize((size, size), Image.Resampling.BOX)
        arr = np.asarray(im, dtype=np.float32)
    return (arr >= 127.5).astype(np.float32)[None]


@dataclass(frozen=True)
class SegmentationSample:
    source: np.ndarray
    """``(3, R, R)`` float32 in [-1, 1]: the line drawing."""
    target: np.ndarray
    """``(3, R, R)`` float32 in [-1, 1]: the colourisation (resized nearest, colours stay flat)."""
    caption: str


@dataclass(frozen=True)
class CompletionSample:
    occluded: np.ndarray
    """``(3, R, R)`` float32 in [-1, 1]."""
    visible: np.ndarray
    """``(1, R, R)`` float32 in {0, 1}."""
    whole: np.ndarray
    """``(1, R, R)`` float32 in {0, 1}."""


class SegmentationData:
    """The SemLayer-Segmentation training set at ``resolution``."""

    def __init__(self, folder: str | Path, *, resolution: int = 512) -> None:
        self.folder = Path(folder)
        self.resolution = resolution
        self.rows = read_index(self.folder, SEGMENTATION_KEYS, what="segmentation")

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> SegmentationSample:
        row = self.rows[i]
        return SegmentationSample(
            source=_load_rgb(self.folder / row["source"], self.resolution),
            target=_load_rgb(self.folder / row["target"], self.resolution, nearest=True),
            caption=row["caption"],
        )

    def most_common_caption(self) -> str:
        """The caption to record as the inference prompt."""
        counts: dict[str, int] = {}
        for row in self.rows:
            counts[row["caption"]] = counts.get(row["caption"], 0) + 1
        return max(counts, key=lambda c: (counts[c], -len(c)))


class CompletionData:
    """The SemLayer-Completion training set at ``resolution``."""

    def __init__(self, folder: str | Path, *, resolution: int = 256) -> None:
        self.folder = Path(folder)
        self.resolution = resolution
        self.rows = read_index(self.folder, COMPLETION_KEYS, what="completion")

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> CompletionSample:
        row = self.rows[i]
        return CompletionSample(
            occluded=_load_rgb(self.folder / row["occluded"], self.resolution),
            visible=_load_mask(self.folder / row["visible"], self.resolution),
            whole=_load_mask(self.folder / row["whole"], self.resolution),
        )


def batch_indices(
    step: int, *, n: int, batch_size: int, seed: int, rank: int = 0, world: int = 1
) -> list[int]:
    """The sample indices of optimiser micro-step ``step`` on process ``rank`` of ``world``.

    The global order is a fresh seeded permutation per epoch; it depends only on
    ``(seed, step)``, so a resumed run sees exactly the batches an uninterrupted run would.
    """
    if n < 1:
        raise ValueError("empty data set")
    global_batch = batch_size * world
    start = step * global_batch + rank * batch_size
    out = []
    for pos in range(start, start + batch_size):
        epoch, offset = divmod(pos, n)
        perm = np.random.default_rng([seed, epoch]).permutation(n)
        out.append(int(perm[offset]))
    return out
