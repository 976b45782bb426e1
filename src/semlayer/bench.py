"""``semlayer bench CASES_DIR``: run the pipeline (and baselines) on benchmark cases and score them.

Usage::

    semlayer bench benchmarks/dev [--out DIR] [--input svg|png|both] [--baselines]
        [--backend STAGE=NAME ...] [--option STAGE.KEY=VALUE ...] [--jobs N] [--limit N]
        [--oracle-stroke-width] [--gallery N]

A case is a folder with ``gt.svg``, ``input.svg``, ``input.png`` and ``meta.json`` (see
:mod:`semlayer.data.cases`). Each run decomposes every case's input, reads the output SVG as
the output contract defines (:mod:`semlayer.data.contract`), rasterizes its parts' painted
areas at 512 x 512 exactly as ``gt.svg`` is rasterized, and scores them with
:func:`semlayer.metrics.score_layers`; ``fidelity`` compares the dark pixels of the output as
drawn with those of ``input.png``. A case that raises is a failure: it is listed, and it is
scored as an empty prediction (segmentation and fidelity 0), never skipped.

Writes ``results.json`` (per-case and summary figures), ``results.md`` (Markdown tables),
``predictions/<run>/<case>.svg`` and ``gallery/worst-NN.png`` (input / prediction / ground
truth of the worst cases of the first run). Exit codes: 0 ok, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
import traceback
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from semlayer import argtypes
from semlayer.config import STAGES, PipelineConfig, with_overrides
from semlayer.io.atomic import make_folder

SIZE = 512
METRICS = ("seg_miou", "seg_pq", "full_miou", "occ_miou", "occ_cd", "order_acc", "fidelity")
PERCENT_METRICS = ("seg_miou", "seg_pq", "full_miou", "occ_miou", "order_acc", "fidelity")
BASELINES: tuple[tuple[str, dict[str, str]], ...] = (
    ("no completion", {"segment": "classical", "complete": "none"}),
    ("convex hull", {"segment": "classical", "complete": "convex"}),
    ("faces between strokes", {"segment": "faces", "complete": "none"}),
)


@dataclass(frozen=True)
class Run:
    """One row of the results table: a pipeline configuration on one input kind."""

    name: str
    input: str
    config: PipelineConfig

    @property
    def key(self) -> str:
        return f"{self.name} [{self.input}]"

    @property
    def slug(self) -> str:
        return "".join(c if c.isalnum() else "-" for c in f"{self.name}-{self.input}").strip("-")


# ---------------------------------------------------------------------------------------
# Scoring one prediction


def render_dark(svg_text: str | bytes, size: int = SIZE) -> np.ndarray:
    """Dark pixels (luminance < 0.5 over white) of an SVG as drawn, viewBox fitted into a
    ``size`` square; bool ``(size, size)``."""
    from semlayer import raster
    from semlayer.data.contract import read_layered_svg

    ET.register_namespace("", "http://www.w3.org/2000/svg")
    root = ET.fromstring(svg_text)
    view_box = read_layered_svg(svg_text).view_box
    root.set("viewBox", " ".join(f"{v:g}" for v in view_box))
    root.set("width", str(size))
    root.set("height", str(size))
    data = ET.tostring(root)
    skia = raster.skia_or_none()
    if skia is None:  # no system OpenGL (see semlayer.raster)
        rgb = raster.render_svg_rgb_resvg(data, size, size).astype(np.float32) / 255.0
        return rgb[..., 0] * 0.2126 + rgb[..., 1] * 0.7152 + rgb[..., 2] * 0.0722 < 0.5
    dom = skia.SVGDOM.MakeFromStream(skia.MemoryStream(data, True))
    if dom is None:
        raise ValueError("output SVG could not be rendered")
    surface = skia.Surface(size, size)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    dom.setContainerSize(skia.Size(size, size))
    dom.render(canvas)
    rgba = surface.makeImageSnapshot().toarray().astype(np.float32) / 255.0
    lum = rgba[..., 2] * 0.2126 + rgba[..., 1] * 0.7152 + rgba[..., 0] * 0.0722
    return lum < 0.5


def input_dark(png_path: str | Path, size: int = SIZE) -> np.ndarray:
    """Dark pixels (luminance < 0.5 over white) of a case's ``input.png``, bool ``(size, size)``."""
    from PIL import Image

    with Image.open(png_path) as im:
        rgba = np.asarray(im.convert("RGBA"), dtype=np.float32) / 255.0
    if rgba.shape[:2] != (size, size):
        raise ValueError(f"{png_path}: expected {size}x{size}, got {rgba.shape[1]}x{rgba.shape[0]}")
    lum = rgba[..., 0] * 0.2126 + rgba[..., 1] * 0.7152 + rgba[..., 2] * 0.0722
    lum = lum * rgba[..., 3] + (1.0 - rgba[..., 3])
    return lum < 0.5


@lru_cache(maxsize=8)
def _case_truth(folder: str) -> tuple[dict, np.ndarray, np.ndarray]:
    from semlayer.data.cases import load_case

    case = load_case(folder, size=SIZE)
    return case.meta, case.gt_amodal, input_dark(Path(folder) / "input.png")


def score_prediction(svg_text: str, folder: str | Path) -> dict:
    """Every metric of one output SVG against the case in ``folder`` (JSON-ready dict)."""
    from semlayer.data.contract import amodal_masks, read_layered_svg
    from semlayer.metrics import fidelity, score_layers

    _, gt_amodal, dark_in = _case_truth(str(folder))
    pred_amodal = amodal_masks(read_layered_svg(svg_text), SIZE)
    scores = score_layers(pred_amodal, gt_amodal).as_dict()
    scores["fidelity"] = fidelity(render_dark(svg_text), dark_in)
    return scores


def _failure_scores(folder: str | Path) -> dict:
    from semlayer.metrics import score_layers

    _, gt_amodal, _ = _case_truth(str(folder))
    scores = score_layers(np.zeros((0,) + gt_amodal.shape[1:], dtype=bool), gt_amodal).as_dict()
    scores["fidelity"] = 0.0
    return scores


# ---------------------------------------------------------------------------------------
# Running the pipeline


def _run_case(task: tuple[int, Run, str, str, bool]) -> dict:
    index, run, folder, pred_dir, oracle = task
    from semlayer.pipeline import decompose

    meta, _, _ = _case_truth(folder)
    row: dict = {"case": Path(folder).name, "set": meta.get("set", ""), "stroke_width": meta.get("stroke_width")}
    config = run.config
    if oracle:
        config = replace(config, raster=replace(config.raster, stroke_width=float(meta["stroke_width"])))
    start = time.perf_counter()
    try:
        icon = decompose(str(Path(folder) / f"input.{run.input}"), config=config)
        svg = icon.to_svg()
        seconds = time.perf_counter() - start
        row.update(ok=True, error=None, seconds=seconds, timings={k: float(v) for k, v in icon.timings.items()})
        out = Path(pred_dir) / f"{row['case']}.svg"
        out.write_text(svg, encoding="utf-8")
        row.update(score_prediction(svg, folder))
    except Exception as exc:  # noqa: BLE001 - every failure is recorded, none stops the run
        row.update(
            ok=False,
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(limit=6),
            seconds=time.perf_counter() - start,
            timings={},
        )
        row.update(_failure_scores(folder))
    row["_index"] = index
    return row


WORKER_DIED = "the worker process died on this case (a crash in a native library, or killed for lack of memory)"


def _run_cases(tasks: list) -> list[dict]:
    return [_run_case(t) for t in tasks]


def _died_cases(tasks: list) -> list[dict]:
    """The rows of runs whose worker process died: failures, scored as empty."""
    rows = []
    for index, _, folder, _, _ in tasks:
        meta, _, _ = _case_truth(folder)
        row: dict = {"case": Path(folder).name, "set": meta.get("set", ""), "stroke_width": meta.get("stroke_width")}
        row.update(ok=False, error=WORKER_DIED, seconds=0.0, timings={})
        row.update(_failure_scores(folder))
        row["_index"] = index
        rows.append(row)
    return rows


BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def bootstrap_interval(values, *, level: float = 0.95, resamples: int = BOOTSTRAP_RESAMPLES,
                       seed: int = BOOTSTRAP_SEED) -> tuple[float, float] | None:
    """Percentile bootstrap interval of the mean of ``values`` (the cases of a benchmark
    drawn again with replacement, ``resamples`` times, from a fixed seed so that a report
    is reproducible); ``None`` for no values. It says how far a figure measured on these
    few cases may lie from the same figure on many more cases like them."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return None
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie between 0 and 1, got {level}")
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, size=(resamples, v.size))].mean(axis=1)
    tail = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [tail, 1.0 - tail])
    return float(min(lo, v.mean())), float(max(hi, v.mean()))


def _summary(rows: list[dict]) -> dict:
    out: dict = {"cases": len(rows), "failed": sum(1 for r in rows if not r["ok"])}
    for m in METRICS:
        vals = [r[m] for r in rows if r.get(m) is not None]
        out[m] = float(np.mean(vals)) if vals else None
        out[f"{m}_n"] = len(vals)
        interval = bootstrap_interval(vals)
        out[f"{m}_ci95"] = list(interval) if interval is not None else None
    ok = [r for r in rows if r["ok"]]
    out["seconds_median"] = float(statistics.median([r["seconds"] for r in ok])) if ok else None
    out["seconds_mean"] = float(np.mean([r["seconds"] for r in ok])) if ok else None
    stages = sorted({k for r in ok for k in r["timings"]})
    out["stage_seconds_median"] = {
        s: float(statistics.median([r["timings"].get(s, 0.0) for r in ok])) for s in stages
    }
    return out


def _fmt(metric: str, value) -> str:
    if value is None:
        return "-"
    if metric in PERCENT_METRICS:
        return f"{100 * value:.1f}"
    if metric == "occ_cd":
        return f"{value:.2f}"
    return f"{value:.3f}"


def _fmt_interval(metric: str, interval) -> str:
    if interval is None:
        return "-"
    return f"{_fmt(metric, interval[0])}-{_fmt(metric, interval[1])}"


def markdown(results: dict) -> str:
    """The Markdown report of a results dict (as written to ``results.json``)."""
    runs = results["runs"]
    lines = [
        f"# semlayer bench: {results['cases_dir']}",
        "",
        f"{results['n_cases']} cases, {results['size']} x {results['size']} px; "
        f"IoU, PQ, order and fidelity in %, Chamfer distance (occ_cd) in px, seconds per icon median "
        f"({results['environment']['jobs']} jobs on {results['environment']['cpus']} cores).",
        "",
        "| method | input | cases | failed | seg_miou | seg_pq | full_miou | occ_miou | occ_cd | order_acc | fidelity | s/icon |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for run in runs:
        s = run["summary"]
        cells = [run["method"], run["input"], str(s["cases"]), str(s["failed"])]
        cells += [_fmt(m, s[m]) for m in METRICS]
        cells.append("-" if s["seconds_median"] is None else f"{s['seconds_median']:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    stages = sorted({st for run in runs for st in run["summary"]["stage_seconds_median"]})
    if stages:
        lines += ["", "Median seconds per stage:", "", "| method | input | " + " | ".join(stages) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in stages) + " |"]
        for run in runs:
            st = run["summary"]["stage_seconds_median"]
            lines.append(f"| {run['method']} | {run['input']} | " + " | ".join(
                f"{st[s]:.3f}" if s in st else "-" for s in stages) + " |")
    main_method = runs[0]["method"] if runs else None
    for run in (r for r in runs if r["method"] == main_method):
        groups: dict[str, list[dict]] = {}
        for r in run["cases"]:
            groups.setdefault(f"set {r['set']}", []).append(r)
            groups.setdefault(f"stroke {r['stroke_width']:g} px", []).append(r)
        lines += ["", f"Breakdown of {run['method']} [{run['input']}]:", "",
                  "| subset | cases | failed | " + " | ".join(METRICS) + " |",
                  "| --- | --- | --- | " + " | ".join("---" for _ in METRICS) + " |"]
        for name in sorted(groups):
            s = _summary(groups[name])
            lines.append(f"| {name} | {s['cases']} | {s['failed']} | " + " | ".join(_fmt(m, s[m]) for m in METRICS) + " |")
    lines += ["", "95 % intervals of the means (bootstrap over cases, "
              f"{BOOTSTRAP_RESAMPLES:,} resamples): how far each figure may lie from the same figure "
              "on many more cases like these:", "",
              "| method | input | subset | cases | " + " | ".join(METRICS) + " |",
              "| --- | --- | --- | --- | " + " | ".join("---" for _ in METRICS) + " |"]
    for run in runs:
        subsets = [("all", run["cases"])]
        if run["method"] == main_method:
            widths = sorted({r["stroke_width"] for r in run["cases"]})
            if len(widths) > 1:
                subsets += [(f"stroke {w:g} px", [r for r in run["cases"] if r["stroke_width"] == w]) for w in widths]
        for name, rows in subsets:
            s = _summary(rows)
            lines.append(f"| {run['method']} | {run['input']} | {name} | {s['cases']} | "
                         + " | ".join(_fmt_interval(m, s[f"{m}_ci95"]) for m in METRICS) + " |")
    failures = [(run, r) for run in runs for r in run["cases"] if not r["ok"]]
    lines += ["", f"Failures: {len(failures)}", ""]
    for run, r in failures:
        lines.append(f"- {run['method']} [{run['input']}] {r['case']}: {r['error']}")
    lines += [
        "",
        "Definitions: seg_miou = mean visible IoU of GT parts (>= 16 visible px) with their Hungarian "
        "match (unmatched = 0); seg_pq = panoptic quality (IoU > 0.5); full_miou / occ_miou = amodal IoU "
        "of matched GT parts fully visible (>= 98% of amodal) / partly hidden; occ_cd = Chamfer distance "
        "(4,096 points per mask) of matched partly hidden parts; order_acc = share of matched pairs with "
        "GT amodal overlap >= 16 px in GT order; fidelity = IoU of dark pixels of output vs input.png. "
        "Failed cases score as empty predictions.",
        "",
    ]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------
# Gallery


def _colour_layers(visible: np.ndarray) -> np.ndarray:
    from semlayer.data.render import colorized

    return colorized(visible)


def _outline(mask: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    return mask & ~ndimage.binary_erosion(mask)


def _panel_amodal(pred_amodal: np.ndarray, gt_amodal: np.ndarray) -> np.ndarray:
    """Amodal outlines: ground truth grey, prediction in palette colours."""
    from semlayer.data.palette import PALETTE

    img = np.full(gt_amodal.shape[1:] + (3,), 255, dtype=np.uint8)
    for m in gt_amodal:
        img[_outline(m)] = (150, 150, 150)
    for k, m in enumerate(pred_amodal):
        img[_outline(m)] = PALETTE[k % len(PALETTE)]
    return img


def write_gallery(rows: list[dict], pred_dir: Path, out_dir: Path, *, count: int, per_sheet: int = 8) -> list[Path]:
    """PNG sheets of the ``count`` worst cases (lowest seg_miou, failures first).

    Columns: input.png, prediction visible parts, ground-truth visible parts, amodal
    outlines (ground truth grey, prediction coloured).
    """
    from PIL import Image, ImageDraw

    from semlayer.data.contract import amodal_masks, read_layered_svg
    from semlayer.metrics import visible_from_amodal

    ranked = sorted(rows, key=lambda r: (r["ok"], r["seg_miou"] if r["seg_miou"] is not None else 1.0))[:count]
    make_folder(out_dir)
    for old in out_dir.glob("worst-*.png"):
        old.unlink()
    tile, label_h = 256, 18
    sheets = []
    for s in range(0, len(ranked), per_sheet):
        chunk = ranked[s:s + per_sheet]
        sheet = Image.new("RGB", (4 * tile, len(chunk) * (tile + label_h)), "white")
        draw = ImageDraw.Draw(sheet)
        for i, r in enumerate(chunk):
            folder = Path(r["_folder"])
            _, gt_amodal, _ = _case_truth(str(folder))
            gt_vis = visible_from_amodal(gt_amodal)
            panels = [np.asarray(Image.open(folder / "input.png").convert("RGB"))]
            pred_path = pred_dir / f"{r['case']}.svg"
            if r["ok"] and pred_path.is_file():
                pred_amodal = amodal_masks(read_layered_svg(pred_path.read_text("utf-8")), SIZE)
                panels.append(_colour_layers(visible_from_amodal(pred_amodal)))
                panels.append(_colour_layers(gt_vis))
                panels.append(_panel_amodal(pred_amodal, gt_amodal))
            else:
                blank = np.full((SIZE, SIZE, 3), 255, np.uint8)
                panels += [blank, _colour_layers(gt_vis), _panel_amodal(np.zeros((0, SIZE, SIZE), bool), gt_amodal)]
            y = i * (tile + label_h)
            for j, p in enumerate(panels):
                sheet.paste(Image.fromarray(p).resize((tile, tile), Image.Resampling.BOX), (j * tile, y + label_h))
            text = f"{r['case']}  seg_miou {_fmt('seg_miou', r['seg_miou'])}  occ_miou {_fmt('occ_miou', r['occ_miou'])}"
            if not r["ok"]:
                text += f"  FAILED: {r['error'][:60]}"
            draw.text((4, y + 3), text, fill=(0, 0, 0))
        path = out_dir / f"worst-{s // per_sheet + 1:02d}.png"
        sheet.save(path, optimize=True)
        sheets.append(path)
    return sheets


# ---------------------------------------------------------------------------------------
# Command line


def _main_config(backends: list[str], options: list[str], order: str | None = None) -> tuple[PipelineConfig, str]:
    cfg = with_overrides(PipelineConfig(), backends=backends, options=options, order=order)
    names = list(backends) + list(options) + ([f"order={order}"] if order else [])
    return cfg, "semlayer" + (f" ({', '.join(names)})" if names else "")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="semlayer bench", description="run and score the pipeline on benchmark cases")
    p.add_argument("cases_dir", help="folder of case folders (each with gt.svg, input.svg, input.png, meta.json)")
    p.add_argument("--out", default=None, help="output folder (default out/bench/<cases folder name>)")
    p.add_argument("--input", choices=("svg", "png", "both"), default="svg", help="which input the pipeline reads (default svg)")
    p.add_argument("--baselines", action="store_true", help="also run the baselines: no completion, convex hull, faces between strokes")
    p.add_argument("--backend", action="append", default=[], metavar="STAGE=NAME", help="backend of a stage; repeatable")
    p.add_argument("--option", action="append", default=[], metavar="STAGE.KEY=VALUE", help="backend option; repeatable")
    p.add_argument("--order", choices=("weighted", "paper"), default=None, help="ILP objective of the layer order")
    p.add_argument("--jobs", type=argtypes.jobs, default=None, help="worker processes (default and 0: one per core)")
    p.add_argument("--limit", type=int, default=None, help="only the first N cases (sorted by name)")
    p.add_argument("--oracle-stroke-width", action="store_true", help="give the pipeline the true stroke width from meta.json")
    p.add_argument("--gallery", type=int, default=16, metavar="N", help="worst cases in the gallery (default 16; 0 = none)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no table on stdout")
    return p


def _check_cases(folders: list[Path], inputs: list[str]) -> None:
    """Raise ``ValueError`` listing every case that lacks a file or ``stroke_width``."""
    problems = []
    for folder in folders:
        missing = [n for n in ["gt.svg", "meta.json", "input.png"] + [f"input.{i}" for i in inputs]
                   if not (folder / n).is_file()]
        if missing:
            problems.append(f"{folder.name}: missing {', '.join(sorted(set(missing)))}")
            continue
        try:
            meta = json.loads((folder / "meta.json").read_text("utf-8"))
        except ValueError as exc:
            problems.append(f"{folder.name}: meta.json is not JSON ({exc})")
            continue
        if not isinstance(meta, dict) or "stroke_width" not in meta:
            problems.append(f"{folder.name}: meta.json has no stroke_width")
    if problems:
        raise ValueError(f"{len(problems)} bad case(s): " + "; ".join(problems[:20]))


def run_bench(
    cases_dir: str | Path,
    runs: list[Run],
    *,
    out: str | Path,
    jobs: int | None = None,
    limit: int | None = None,
    oracle_stroke_width: bool = False,
    gallery: int = 16,
    progress: bool = False,
) -> dict:
    """Run every ``Run`` on every case; write results.json, results.md, predictions, gallery."""
    from semlayer.data.cases import find_cases
    from semlayer.io.atomic import write_atomic

    folders = find_cases(cases_dir)
    if limit is not None:
        if limit < 1:
            raise ValueError(f"--limit must be at least 1, got {limit}")
        folders = folders[:limit]
    if jobs is not None and jobs < 0:
        raise ValueError(f"--jobs must be 0 (one per core) or more, got {jobs}")
    _check_cases(folders, sorted({r.input for r in runs}))
    # A run whose backend or option does not exist would only fill the table with failures.
    from semlayer.pipeline import check_backends

    for run in runs:
        check_backends(run.config)
    out = Path(out)
    jobs = max(1, jobs or os.cpu_count() or 1)
    pred_dirs = [out / "predictions" / run.slug for run in runs]
    for d in pred_dirs:
        make_folder(d)
    # Case-major order: a worker gets every run of one case (its ground truth is cached).
    tasks = [
        (ri, run, str(folder), str(pred_dirs[ri]), oracle_stroke_width)
        for folder in folders
        for ri, run in enumerate(runs)
    ]
    start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc="bench", unit="case")
    rows: list[dict] = []
    if jobs == 1:
        for t in tasks:
            rows.append(_run_case(t))
            if bar:
                bar.update(1)
    else:
        from semlayer.parallel import run_isolated

        # A case's runs in one worker, one after the other (its ground truth is read once).
        step = max(1, len(runs))
        chunks = [tasks[k : k + step] for k in range(0, len(tasks), step)]
        done = run_isolated(_run_cases, chunks, jobs, died=_died_cases, report=(lambda r: bar.update(len(r))) if bar else None)
        rows = [r for chunk in done for r in chunk]
    if bar:
        bar.close()
    wall = time.perf_counter() - start
    by_run: list[list[dict]] = [[] for _ in runs]
    for t, r in zip(tasks, rows):
        r["_folder"] = t[2]
        by_run[r.pop("_index")].append(r)
    results = {
        "cases_dir": str(cases_dir),
        "n_cases": len(folders),
        "size": SIZE,
        "wall_seconds": wall,
        "oracle_stroke_width": oracle_stroke_width,
        "environment": {"python": platform.python_version(), "platform": platform.platform(), "cpus": os.cpu_count(), "jobs": jobs},
        "runs": [],
    }
    for run, run_rows in zip(runs, by_run):
        results["runs"].append({
            "method": run.name,
            "input": run.input,
            "backends": {s: getattr(run.config, s).backend for s in STAGES},
            "summary": _summary(run_rows),
            "cases": [{k: v for k, v in r.items() if k != "_folder"} for r in run_rows],
        })
    make_folder(out)
    write_atomic(out / "results.json", json.dumps(results, indent=1) + "\n")
    write_atomic(out / "results.md", markdown(results))
    if gallery > 0 and runs:
        write_gallery(by_run[0], out / "predictions" / runs[0].slug, out / "gallery", count=gallery)
    return results


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        config, name = _main_config(args.backend, args.option, args.order)
        inputs = ("svg", "png") if args.input == "both" else (args.input,)
        runs = [Run(name=name, input=i, config=config) for i in inputs]
        if args.baselines:
            for base_name, backends in BASELINES:
                cfg = PipelineConfig().with_backends(**backends)
                # A baseline's layers are scored as they are: no solid-shape fallback.
                cfg = replace(cfg, vectorize=replace(cfg.vectorize, solid_reading=False))
                runs += [Run(name=base_name, input=i, config=cfg) for i in inputs]
        out = args.out or str(Path("out") / "bench" / Path(args.cases_dir).resolve().name)
        results = run_bench(
            args.cases_dir, runs, out=out, jobs=args.jobs, limit=args.limit,
            oracle_stroke_width=args.oracle_stroke_width, gallery=args.gallery,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    except ValueError as exc:
        print(f"semlayer bench: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(markdown(results))
        print(f"wrote {out}/results.json, results.md, gallery/ in {results['wall_seconds']:.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
