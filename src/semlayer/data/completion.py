"""SemLayer-Completion: (occluded composite, visible-region mask, whole object) triplets.

Each sample takes one part of an icon as the *object* and another icon (whole, in its paint
order) or one part of another icon as the *occluder*, resized and placed over the object;
rejection sampling keeps samples whose hidden share of the object lies in
``hidden_range`` and whose visible fragments are each at least ``min_fragment_px``. An
object cut into several visible fragments yields one row per fragment, all sharing the
composite and the whole-object target (the paper's fragment training); a share
``fragment_share`` of samples is asked to have several fragments.

Folder layout::

    index.jsonl   one row per triplet: {"occluded": "occluded/<sid>.png",
                  "visible": "visible/<sid>-f<k>.png", "whole": "whole/<sid>.png",
                  "object": "<set>/<icon>#<part>", "occluder": "<set>/<icon>[#<part>]",
                  "fragment": k, "n_fragments": n, "hidden_fraction": h}
    occluded/     RGB line drawing of the composite (object, then occluder on top, each part
                  white-filled with a black stroke), size x size
    visible/      L mask, 255 where the object is visible (this fragment only if n > 1)
    whole/        L mask, 255 on the object's complete painted region (fill plus stroke)
    shards/       shard-NNNN.jsonl (rows) and shard-NNNN.json (stats): a finished shard
    meta.json     seed, options, counts, stroke width, build time (of this run and of every
                  run that built shards, in ``runs``)

Shard ``s`` is built from ``numpy.random.default_rng([seed, s])`` alone, so a rerun skips
finished shards and rebuilds the rest identically (resumable, deterministic).
"""

from __future__ import annotations

import io
import json
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from semlayer.data.catalog import CatalogEntry
from semlayer.data.geometry import Command, PaintSpec, close_subpaths, coverage, to_pathops, to_skia
from semlayer.data.render import line_art_of_paths
from semlayer.io.atomic import make_folder

COMPLETION_VERSION = 1


@dataclass(frozen=True)
class CompletionConfig:
    size: int = 256
    stroke_width: tuple[float, float] = (3.0, 7.0)
    """Stroke width in pixels, drawn uniformly from this range per sample."""
    object_scale: tuple[float, float] = (0.45, 0.8)
    """Object's long side as a share of the canvas."""
    occluder_scale: tuple[float, float] = (0.35, 1.1)
    """Occluder's long side as a share of the object's long side."""
    whole_icon_share: float = 0.5
    """Share of samples whose occluder is a whole icon (else one part of an icon)."""
    hidden_range: tuple[float, float] = (0.1, 0.7)
    min_visible_px: int = 256
    min_fragment_px: int = 64
    fragment_share: float = 0.25
    """Share of samples required to show the object in two or more visible fragments; the
    others are required to show it in one piece."""
    max_attempts: int = 60
    min_object_area: float = 0.01
    """Object parts smaller than this share of their view box are not used as objects."""
    shard_size: int = 500


def parse_width_range(text: str) -> tuple[float, float]:
    """``"5"`` -> (5, 5); ``"3:7"`` -> (3, 7). Raises ``ValueError`` on bad input."""
    lo, sep, hi = text.partition(":")
    try:
        a = float(lo)
        b = float(hi) if sep else a
    except ValueError:
        raise ValueError(f"stroke width must be W or MIN:MAX, got {text!r}") from None
    if a <= 0 or b < a:
        raise ValueError(f"stroke width range must be positive and ordered, got {text!r}")
    return (a, b)


# ---------------------------------------------------------------------------------------
# The pool of shapes, set up once per worker


@dataclass(frozen=True)
class _Shape:
    key: str
    icon: int
    commands: tuple[Command, ...]
    bbox: tuple[float, float, float, float]  # x0, y0, x1, y1 (user units)


_POOL: dict = {}


def _bbox(cmds: Sequence[Command]) -> tuple[float, float, float, float]:
    xs = [c[i] for _, c in cmds for i in range(0, len(c), 2)]
    ys = [c[i] for _, c in cmds for i in range(1, len(c), 2)]
    return (min(xs), min(ys), max(xs), max(ys))


def _make_pool(entries: Sequence[CatalogEntry], config: CompletionConfig) -> dict:
    icons: list[list[_Shape]] = []
    objects: list[_Shape] = []
    for idx, entry in enumerate(entries):
        icon = entry.icon
        vx, vy, vw, vh = icon.view_box
        shapes = []
        for k, cmds in enumerate(icon.commands()):
            cmds = tuple(close_subpaths(cmds))
            shape = _Shape(key=f"{icon.key}#{k}", icon=idx, commands=cmds, bbox=_bbox(cmds))
            shapes.append(shape)
            if abs(to_pathops(cmds).area) >= config.min_object_area * vw * vh:
                objects.append(shape)
        icons.append(shapes)
    if len(icons) < 2 or not objects:
        raise ValueError(f"the completion dataset needs at least 2 icons with usable parts, got {len(icons)}")
    keys = [e.icon.key for e in entries]
    return {"icons": icons, "objects": objects, "keys": keys, "config": config}


def _init_worker(pool: dict) -> None:
    _POOL.clear()
    _POOL.update(pool)


# ---------------------------------------------------------------------------------------
# One sample


def _placed(shape_cmds: Sequence[Command], s: float, tx: float, ty: float):
    out = []
    for letter, c in shape_cmds:
        out.append((letter, tuple(v * s + (tx if i % 2 == 0 else ty) for i, v in enumerate(c))))
    return to_skia(out)


def _mask(paths: list, sw: float, size: int) -> np.ndarray:
    spec = PaintSpec(fill=True, stroke_width=sw)
    return coverage([(p, spec) for p in paths], (size, size)) >= 0.5


def _line_art_rgb(paths: list, sw: float, size: int) -> np.ndarray:
    """RGB line art of skia paths (the drawing rules of :func:`semlayer.data.render.line_art`)."""
    gray = line_art_of_paths(paths, sw, size)
    return np.repeat(gray[..., None], 3, axis=2)


def _fragments(visible: np.ndarray) -> list[np.ndarray]:
    from scipy import ndimage

    labels, n = ndimage.label(visible, structure=np.ones((3, 3), dtype=bool))
    return [labels == i for i in range(1, n + 1)]


def make_sample(rng: np.random.Generator, *, want_fragments: bool) -> dict | None:
    """One accepted sample drawn with ``rng`` from the worker's pool, or ``None`` when
    ``max_attempts`` occluder placements all fail (the caller draws a new object).

    ``want_fragments``: accept only placements that cut the object into two or more
    visible fragments (else only placements that leave it in one piece).
    """
    pool = _POOL
    cfg: CompletionConfig = pool["config"]
    size = cfg.size
    obj: _Shape = pool["objects"][int(rng.integers(len(pool["objects"])))]
    sw = float(rng.uniform(*cfg.stroke_width))
    x0, y0, x1, y1 = obj.bbox
    long_side = max(x1 - x0, y1 - y0)
    if long_side <= 0:
        return None
    s = float(rng.uniform(*cfg.object_scale)) * size / long_side
    w, h = (x1 - x0) * s, (y1 - y0) * s
    margin = sw / 2 + 2
    cx = float(rng.uniform(margin + w / 2, max(margin + w / 2, size - margin - w / 2)))
    cy = float(rng.uniform(margin + h / 2, max(margin + h / 2, size - margin - h / 2)))
    tx, ty = cx - (x0 + x1) / 2 * s, cy - (y0 + y1) / 2 * s
    obj_path = _placed(obj.commands, s, tx, ty)
    whole = _mask([obj_path], sw, size)
    whole_px = int(whole.sum())
    if whole_px < cfg.min_visible_px:
        return None
    n_icons = len(pool["icons"])
    for _ in range(cfg.max_attempts):
        j = int(rng.integers(n_icons - 1))
        j = j + 1 if j >= obj.icon else j
        shapes = pool["icons"][j]
        if rng.random() < cfg.whole_icon_share:
            occ_shapes, occ_key = shapes, pool["keys"][j]
        else:
            k = int(rng.integers(len(shapes)))
            occ_shapes, occ_key = [shapes[k]], shapes[k].key
        ox0 = min(sh.bbox[0] for sh in occ_shapes)
        oy0 = min(sh.bbox[1] for sh in occ_shapes)
        ox1 = max(sh.bbox[2] for sh in occ_shapes)
        oy1 = max(sh.bbox[3] for sh in occ_shapes)
        o_long = max(ox1 - ox0, oy1 - oy0)
        if o_long <= 0:
            continue
        os_ = float(rng.uniform(*cfg.occluder_scale)) * max(w, h) / o_long
        ocx = float(rng.uniform(cx - w / 2, cx + w / 2))
        ocy = float(rng.uniform(cy - h / 2, cy + h / 2))
        otx, oty = ocx - (ox0 + ox1) / 2 * os_, ocy - (oy0 + oy1) / 2 * os_
        occ_paths = [_placed(sh.commands, os_, otx, oty) for sh in occ_shapes]
        cover = _mask(occ_paths, sw, size)
        visible = whole & ~cover
        vis_px = int(visible.sum())
        hidden = 1.0 - vis_px / whole_px
        if not (cfg.hidden_range[0] <= hidden <= cfg.hidden_range[1]) or vis_px < cfg.min_visible_px:
            continue
        frags = _fragments(visible)
        if any(int(f.sum()) < cfg.min_fragment_px for f in frags):
            continue
        if want_fragments != (len(frags) >= 2):
            continue
        return {
            "occluded": _line_art_rgb([obj_path] + occ_paths, sw, size),
            "whole": whole,
            "visible": visible,
            "fragments": frags,
            "object": obj.key,
            "occluder": occ_key,
            "hidden_fraction": round(hidden, 4),
            "stroke_width": round(sw, 3),
        }
    return None


# ---------------------------------------------------------------------------------------
# Shards


def _png(image: np.ndarray, mode: str) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(image, dtype=np.uint8), mode=mode).save(buf, format="PNG", compress_level=6)
    return buf.getvalue()


def build_shard(args: tuple[str, int, int, int]) -> dict:
    """Build shard ``index`` of ``rows`` rows into ``out`` (in a worker); returns its stats."""
    out_s, seed, index, rows = args
    from semlayer.io.atomic import write_atomic

    out = Path(out_s)
    for sub in ("occluded", "visible", "whole", "shards"):
        make_folder(out / sub)
    cfg: CompletionConfig = _POOL["config"]
    start = time.perf_counter()
    rng = np.random.default_rng([seed, index])
    lines: list[str] = []
    samples = attempts = multi = 0
    while len(lines) < rows:
        attempts += 1
        if attempts > 200 * rows:
            raise RuntimeError(f"shard {index}: rejection sampling accepts almost nothing; loosen the options")
        want = bool(rng.random() < cfg.fragment_share)
        sample = make_sample(rng, want_fragments=want)
        if sample is None:
            continue
        frags = sample["fragments"]
        n = len(frags)
        if len(lines) + n > rows:
            continue  # a multi-fragment sample that does not fit this shard
        sid = f"s{index:04d}-{samples:04d}"
        samples += 1
        # Plain writes: the shard's index file, written last, is what marks it finished.
        (out / "occluded" / f"{sid}.png").write_bytes(_png(sample["occluded"], "RGB"))
        (out / "whole" / f"{sid}.png").write_bytes(_png(sample["whole"].astype(np.uint8) * 255, "L"))
        masks = [sample["visible"]] if n == 1 else frags
        multi += n if n > 1 else 0
        for k, m in enumerate(masks):
            name = f"{sid}-f{k}"
            (out / "visible" / f"{name}.png").write_bytes(_png(m.astype(np.uint8) * 255, "L"))
            lines.append(json.dumps({
                "occluded": f"occluded/{sid}.png",
                "visible": f"visible/{name}.png",
                "whole": f"whole/{sid}.png",
                "object": sample["object"],
                "occluder": sample["occluder"],
                "fragment": k,
                "n_fragments": n,
                "hidden_fraction": sample["hidden_fraction"],
            }))
    stats = {
        "shard": index,
        "rows": len(lines),
        "samples": samples,
        "attempts": attempts,
        "multi_fragment_rows": multi,
        "seconds": round(time.perf_counter() - start, 3),
    }
    write_atomic(out / "shards" / f"shard-{index:04d}.jsonl", "".join(ln + "\n" for ln in lines))
    write_atomic(out / "shards" / f"shard-{index:04d}.json", json.dumps(stats) + "\n")
    return stats


def build_completion(
    entries: Sequence[CatalogEntry],
    out: str | Path,
    *,
    count: int = 50_000,
    seed: int = 0,
    config: CompletionConfig | None = None,
    jobs: int | None = None,
    progress: bool = True,
) -> dict:
    """Build (or resume) the completion dataset; returns the summary written to meta.json."""
    from semlayer.io.atomic import write_atomic

    config = config or CompletionConfig()
    if count < 1:
        raise ValueError(f"count must be at least 1, got {count}")
    if config.shard_size < 1:
        raise ValueError(f"shard size must be at least 1, got {config.shard_size}")
    out = Path(out)
    meta_path = out / "meta.json"
    params = {"seed": seed, "count": count, "config": asdict(config), "version": COMPLETION_VERSION,
              "icons": len(entries), "icon_keys_hash": _keys_hash(entries)}
    params = json.loads(json.dumps(params))  # tuples as lists, as read back from meta.json
    history: list[dict] = []
    if (out / "shards").is_dir() and meta_path.is_file():
        old_meta = json.loads(meta_path.read_text("utf-8"))
        old = old_meta.get("params")
        if old is not None and old != params:
            raise ValueError(f"{out} holds a dataset built with other options; use another folder")
        history = list(old_meta.get("runs", []))
    for sub in ("occluded", "visible", "whole", "shards"):
        make_folder(out / sub)
    write_atomic(meta_path, json.dumps({"params": params, "complete": False, "runs": history}, indent=1, sort_keys=True) + "\n")
    n_shards = (count + config.shard_size - 1) // config.shard_size
    sizes = [min(config.shard_size, count - i * config.shard_size) for i in range(n_shards)]
    todo = [i for i in range(n_shards) if not (out / "shards" / f"shard-{i:04d}.jsonl").is_file()]
    pool = _make_pool(entries, config)
    jobs = max(1, jobs or os.cpu_count() or 1)
    start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=count, initial=sum(sizes[i] for i in range(n_shards) if i not in set(todo)),
                   desc="completion", unit="row", smoothing=0.05)
    tasks = [(str(out), seed, i, sizes[i]) for i in todo]
    if jobs == 1 or len(tasks) <= 1:
        _init_worker(pool)
        for t in tasks:
            st = build_shard(t)
            if bar:
                bar.update(st["rows"])
    else:
        from semlayer.parallel import run_isolated

        def died(task):  # its shard is left unbuilt: a rerun resumes there
            raise RuntimeError(f"the worker process building shard {task[2]} died (a crash in a native library, "
                               "or killed for lack of memory); run the same command again to resume")

        run_isolated(build_shard, tasks, jobs, died=died, report=(lambda st: bar.update(st["rows"])) if bar else None,
                     initializer=_init_worker, initargs=(pool,))
    if bar:
        bar.close()
    wall = time.perf_counter() - start
    stats = [json.loads((out / "shards" / f"shard-{i:04d}.json").read_text()) for i in range(n_shards)]
    with open(out / "index.jsonl.tmp", "w", encoding="utf-8") as fh:
        for i in range(n_shards):
            fh.write((out / "shards" / f"shard-{i:04d}.jsonl").read_text("utf-8"))
    os.replace(out / "index.jsonl.tmp", out / "index.jsonl")
    rows = sum(s["rows"] for s in stats)
    history.append({"shards_built": len(todo), "rows_built": sum(sizes[i] for i in todo),
                    "build_seconds": round(wall, 2), "jobs": jobs})
    summary = {
        "params": params,
        "complete": True,
        "rows": rows,
        "samples": sum(s["samples"] for s in stats),
        "attempts": sum(s["attempts"] for s in stats),
        "multi_fragment_rows": sum(s["multi_fragment_rows"] for s in stats),
        "stroke_width": list(config.stroke_width),
        "size": config.size,
        "seed": seed,
        "shards": n_shards,
        "shards_built": len(todo),
        "shards_reused": n_shards - len(todo),
        "build_seconds": round(wall, 2),
        "rows_per_second": round(sum(sizes[i] for i in todo) / wall, 2) if todo and wall > 0 else None,
        "shard_seconds_total": round(sum(s["seconds"] for s in stats), 2),
        "jobs": jobs,
        "runs": history,
        "build_seconds_all_runs": round(sum(r["build_seconds"] for r in history), 2),
    }
    write_atomic(meta_path, json.dumps(summary, indent=1, sort_keys=True) + "\n")
    return summary


def _keys_hash(entries: Sequence[CatalogEntry]) -> str:
    import hashlib

    return hashlib.sha256("\n".join(e.icon.key for e in entries).encode()).hexdigest()[:16]
