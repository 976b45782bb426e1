"""Curve reuse on a benchmark folder: reused share, node counts, fidelity, vectorize time.

Run: ``python benchmarks/curve_reuse.py [benchmarks/dev] [--backend reuse] [--jobs 2]
[--limit N] [--input svg,png] [--no-potrace] [--merge-tolerance PX] [--node-cap PX] [--json FILE]``.

For every case the pipeline (``semlayer.pipeline.decompose``, default config with the chosen
vectorize backend) runs on ``input.svg`` and on ``input.png``. Printed per input kind:

- mean and median of the parts' ``reused_share`` (share of outline length taken from input
  curves) and the share over all parts' outline length; bridges per part;
- nodes per part against potrace's on the same part's shape mask
  (:func:`semlayer.backends.vectorize.potrace_node_count`, computed outside the timed
  pipeline): totals, and the share of parts with at most potrace's nodes; how many parts the
  run-time node cap (:func:`semlayer.backends.vectorize.cap_nodes`) redrew, refitted
  (``parts_capped_refit``) or as potrace draws them (``parts_capped_potrace``);
  ``parts_over_potrace`` counts the parts with more nodes than potrace's, and
  ``parts_over_potrace_by_undrawn_rings`` those of them that are over only by the rings that
  draw a piece of undrawn ink (a stub on an outline, ``undrawn_nodes`` in the rows): ink
  outside the part's shape mask, which potrace's outline of that mask leaves undrawn;
  ``parts_nodes_le_potrace_drawn`` and ``parts_over_potrace_drawn`` compare each part with
  what potrace spends on all it draws: its outline of the shape mask plus its outlines of
  those pieces (``undrawn_potrace_nodes``, each piece traced as its own mask);
- fidelity: IoU of the dark pixels (coverage >= 0.5) of the output rendered at 512 px
  (:func:`semlayer.stages.rasterize.render_svg` on :func:`make_canvas`) and of ``input.png``;
- the vectorize stage's time per icon (median and mean) and the whole pipeline's.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

SIZE = 512


def _dark_png(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        gray = np.asarray(im.convert("L"), dtype=np.float32) / 255.0
    return gray < 0.5


def _run(task: tuple) -> dict:
    folder, kind, backend, potrace = task[:4]
    options = task[4] if len(task) > 4 else {}
    from semlayer.backends.vectorize import potrace_node_count
    from semlayer.config import PipelineConfig
    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import make_canvas, render_svg

    from dataclasses import replace

    config = PipelineConfig().with_backends(vectorize=backend)
    if options:
        config = replace(config, vectorize=replace(config.vectorize, options=dict(options)))
    case = Path(folder)
    try:
        icon = decompose(case / f"input.{kind}", config=config)
    except Exception as exc:  # a failure is reported, not hidden
        return {"case": case.name, "kind": kind, "error": f"{type(exc).__name__}: {exc}"}
    svg = icon.to_svg().encode()
    out_dark = render_svg(svg, make_canvas(icon.view_box, SIZE)) >= 0.5
    in_dark = _dark_png(case / "input.png")
    union = np.count_nonzero(out_dark | in_dark)
    fidelity = np.count_nonzero(out_dark & in_dark) / union if union else 1.0
    parts = []
    for layer in icon.layers:
        st = layer.path.stats
        shape = layer.part.shape
        parts.append(
            {
                "id": layer.part.id,
                "nodes": layer.path.node_count,
                "potrace": potrace_node_count(shape) if potrace and shape is not None and shape.any() else None,
                "reused_share": st.get("reused_share"),
                "extended_share": st.get("extended_share", 0.0),
                "length": st.get("length_px"),
                "bridges": st.get("bridges"),
                "seam_angle_deg": st.get("seam_angle_deg"),
                "source": st.get("source"),
                "capped_from": (st.get("capped_from") or {}).get("nodes"),
                "refit_px": st.get("refit_px"),
                "undrawn_nodes": int(st.get("undrawn_nodes", 0)),
                "undrawn_potrace_nodes": int(st.get("undrawn_potrace_nodes", 0)),
            }
        )
    return {
        "case": case.name,
        "kind": kind,
        "fidelity": fidelity,
        "vectorize_s": icon.timings.get("vectorize", 0.0),
        "total_s": icon.timings.get("total", 0.0),
        "parts": parts,
    }


def _summary(rows: list[dict], kind: str) -> dict:
    ok = [r for r in rows if r["kind"] == kind and "error" not in r]
    failed = [r["case"] for r in rows if r["kind"] == kind and "error" in r]
    parts = [p for r in ok for p in r["parts"]]
    shares = [p["reused_share"] for p in parts if p["reused_share"] is not None]
    lengths = [(p["reused_share"] or 0.0, p["length"]) for p in parts if p.get("length")]
    with_potrace = [p for p in parts if p["potrace"] is not None]
    paired = [(p["nodes"], p["potrace"]) for p in with_potrace]
    out = {
        "kind": kind,
        "cases": len(ok),
        "failed": failed,
        "parts": len(parts),
        "fidelity_mean": statistics.fmean(r["fidelity"] for r in ok) if ok else None,
        "fidelity_median": statistics.median(r["fidelity"] for r in ok) if ok else None,
        "fidelity_min": min((r["fidelity"] for r in ok), default=None),
        "cases_fidelity_ge_98": sum(r["fidelity"] >= 0.98 for r in ok),
        "vectorize_ms_median": 1e3 * statistics.median(r["vectorize_s"] for r in ok) if ok else None,
        "vectorize_ms_mean": 1e3 * statistics.fmean(r["vectorize_s"] for r in ok) if ok else None,
        "vectorize_ms_per_part": 1e3 * sum(r["vectorize_s"] for r in ok) / max(1, len(parts)),
        "total_s_median": statistics.median(r["total_s"] for r in ok) if ok else None,
        "reused_share_mean": statistics.fmean(shares) if shares else None,
        "reused_share_median": statistics.median(shares) if shares else None,
        "reused_share_by_length": (
            sum(s * ln for s, ln in lengths) / sum(ln for _, ln in lengths) if lengths else None
        ),
        "extended_share_mean": statistics.fmean(p.get("extended_share") or 0.0 for p in parts) if parts else None,
        "bridges_per_part": statistics.fmean(p["bridges"] or 0 for p in parts) if parts else None,
        "seam_angle_max_deg": max((p.get("seam_angle_deg") or 0.0 for p in parts), default=None),
        "nodes_total": sum(n for n, _ in paired),
        "potrace_nodes_total": sum(m for _, m in paired),
        "nodes_median": statistics.median(n for n, _ in paired) if paired else None,
        "potrace_nodes_median": statistics.median(m for _, m in paired) if paired else None,
        "parts_nodes_le_potrace": (sum(n <= m for n, m in paired) / len(paired)) if paired else None,
        "parts_over_potrace": sum(n > m for n, m in paired),
        "parts_over_potrace_by_undrawn_rings": sum(
            p["nodes"] > p["potrace"] >= p["nodes"] - p.get("undrawn_nodes", 0) for p in parts if p["potrace"] is not None
        ),
        # Against what potrace spends on all the part draws: its shape mask, and the pieces
        # of undrawn ink whose rings the part carries (each traced as its own mask).
        "parts_nodes_le_potrace_drawn": (
            sum(p["nodes"] <= p["potrace"] + p.get("undrawn_potrace_nodes", 0) for p in with_potrace) / len(with_potrace)
            if with_potrace else None
        ),
        "parts_over_potrace_drawn": sum(p["nodes"] > p["potrace"] + p.get("undrawn_potrace_nodes", 0) for p in with_potrace),
        "undrawn_nodes_total": sum(p.get("undrawn_nodes", 0) for p in with_potrace),
        "undrawn_potrace_nodes_total": sum(p.get("undrawn_potrace_nodes", 0) for p in with_potrace),
        "parts_capped_refit": sum(p.get("capped_from") is not None and p.get("refit_px") is not None for p in parts),
        "parts_capped_potrace": sum(p.get("capped_from") is not None and p.get("refit_px") is None for p in parts),
    }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default="benchmarks/dev")
    ap.add_argument("--backend", default="reuse")
    ap.add_argument("--input", default="svg,png")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--no-potrace", action="store_true")
    ap.add_argument("--merge-tolerance", type=float, help="reuse backend option (pixels; 0: no merging)")
    ap.add_argument("--node-cap", type=float, help="reuse backend option node_cap_perimeter (pixels; 0: no cap)")
    ap.add_argument("--json", help="write per-case rows and the summary here")
    args = ap.parse_args(argv)
    root = Path(args.folder)
    cases = sorted(p for p in root.iterdir() if (p / "input.svg").exists())
    if args.limit:
        cases = cases[: args.limit]
    kinds = [k for k in args.input.split(",") if k]
    options = {} if args.merge_tolerance is None else {"merge_tolerance": args.merge_tolerance}
    if args.node_cap is not None:
        options["node_cap_perimeter"] = args.node_cap
    tasks = [(str(c), k, args.backend, not args.no_potrace, options) for k in kinds for c in cases]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            rows = list(ex.map(_run, tasks, chunksize=1))
    else:
        rows = [_run(t) for t in tasks]
    summaries = [_summary(rows, k) for k in kinds]
    for s in summaries:
        print(json.dumps({k: (round(float(v), 4) if isinstance(v, (float, np.floating)) else v) for k, v in s.items()}, default=int))
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "summary": summaries}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
