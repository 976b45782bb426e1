"""How often each depth cue of the classical completer points the right way.

Run: ``python benchmarks/order_cues.py CASES_DIR [--input svg|png] [--jobs 2] [--limit N]``.

For every case the default pipeline runs on ``input.svg`` (or ``input.png``); its parts are
matched to the ground truth as the benchmark does (:func:`semlayer.metrics.match_parts` on
visible masks). For each pair of matched parts whose true amodal masks overlap
(:func:`semlayer.metrics.overlapping_pairs`), each cue of
:meth:`semlayer.backends.classical.complete.ClassicalCompleter.cue_votes` (``enclosure``,
``junction``, ``continuation``) is summed over the two parts' fragments: a net vote for the
truly upper part is right, against it wrong. Printed per cue: pairs it votes on, right,
wrong, share right; then the final order's share right over all pairs, over the pairs no
order-evidence cue (enclosure, junction) votes on, and over those where it votes wrong; and
apart over the pairs whose true shapes overlap only along a seam (no pixel of the overlap
lies deeper than 0.75 stroke widths inside it: two parts that abut, whose order changes
nothing in the drawing since both strokes are black) and over the others.
Tuning data only: never choose anything on the evaluation sets with it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

CUES = ("enclosure", "junction", "continuation")
SEAM_DEPTH = 0.75  # stroke widths: an overlap no deeper than this is a shared seam


def _pairs(task: tuple[str, str]) -> list[dict]:
    folder, kind = task
    from semlayer.backends.classical.complete import ClassicalCompleter
    from semlayer.backends.classical.masks import erode
    from semlayer.backends.classical.segment import ClassicalSegmenter
    from semlayer.config import PipelineConfig
    from semlayer.data.cases import load_case
    from semlayer.data.contract import amodal_masks, read_layered_svg
    from semlayer.io.read import read_icon
    from semlayer.metrics import match_parts, overlapping_pairs, visible_from_amodal
    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import rasterize

    config = PipelineConfig()
    source = Path(folder) / f"input.{kind}"
    case = load_case(folder, size=512)
    drawing = rasterize(read_icon(source, config=config.raster), config=config.raster)
    parts = ClassicalSegmenter().segment(drawing)
    cues = ClassicalCompleter().cue_votes(drawing, parts)
    icon = decompose(source, config=config)
    pred = amodal_masks(read_layered_svg(icon.to_svg()), 512)
    truth = case.gt_amodal
    matches = match_parts(visible_from_amodal(pred), visible_from_amodal(truth))
    rows = []
    for a, b in overlapping_pairs(truth, among=matches.keys()):
        lo, hi = min(a, b), max(a, b)  # ground truth: lo is painted below hi
        p_lo, p_hi = matches[lo], matches[hi]
        f_lo = icon.layers[p_lo].part.fragments
        f_hi = icon.layers[p_hi].part.fragments
        net = {
            name: float(sum(m[x, y] - m[y, x] for x in f_hi for y in f_lo if x < len(m) and y < len(m)))
            for name, m in cues.items()
        }
        seam_only = not erode(truth[lo] & truth[hi], SEAM_DEPTH * drawing.stroke_width).any()
        rows.append({"case": Path(folder).name, "ok": p_lo < p_hi, "seam_only": bool(seam_only), **net})
    return rows


def summarize(rows: list[dict]) -> dict:
    """Per cue ``votes`` / ``right`` / ``wrong`` / ``share_right``; final order shares."""
    out: dict = {"pairs": len(rows)}
    eps = 1e-6
    for name in CUES:
        right = sum(r[name] > eps for r in rows)
        wrong = sum(r[name] < -eps for r in rows)
        out[name] = {"votes": right + wrong, "right": right, "wrong": wrong,
                     "share_right": right / (right + wrong) if right + wrong else None}

    def share(sel: list[dict]) -> float | None:
        return sum(r["ok"] for r in sel) / len(sel) if sel else None

    evidence = [r["enclosure"] + r["junction"] for r in rows]
    out["order_right"] = share(rows)
    silent = [r for r, e in zip(rows, evidence) if abs(e) <= eps]
    against = [r for r, e in zip(rows, evidence) if e < -eps]
    out["order_right_no_evidence"] = {"pairs": len(silent), "share": share(silent)}
    out["order_right_evidence_wrong"] = {"pairs": len(against), "share": share(against)}
    seam = [r for r in rows if r.get("seam_only")]
    faces = [r for r in rows if not r.get("seam_only")]
    out["order_right_seam_only"] = {"pairs": len(seam), "share": share(seam)}
    out["order_right_overlapping_faces"] = {"pairs": len(faces), "share": share(faces)}
    return out


def main(argv: list[str] | None = None) -> int:
    from semlayer.data.cases import add_case_arguments, case_folders, map_cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_case_arguments(ap)
    args = ap.parse_args(argv)
    tasks = [(c, args.input) for c in case_folders(args.folder, limit=args.limit)]
    results = map_cases(_pairs, tasks, jobs=args.jobs)
    rows = [r for rr in results for r in rr]
    print(json.dumps(summarize(rows), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
