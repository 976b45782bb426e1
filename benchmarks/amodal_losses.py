"""Where the amodal mIoU is lost: per completion method, how far each part's completion is
from its ground truth and from the best completion the segmentation and order allow.

Run: ``python benchmarks/amodal_losses.py CASES_DIR [--input svg|png] [--jobs 2] [--limit N]
[--json FILE]``.

For every case the default pipeline runs; its parts (the completer's masks, before
vectorization: the benchmark scores the rendered output, so its means differ a little) are
matched to the ground truth on their visible masks (:func:`semlayer.metrics.match_parts`).
For each matched ground-truth part, grouped by whether it is fully visible and by the
``method`` of the part matched to it (``visible``: not completed, ``bridge``, ``hull``,
``ellipse``, ``enclosed``), the table prints:

- ``amodal``: the mean amodal IoU (the benchmark's fully visible / partly hidden mIoU);
- ``visible``: the mean visible IoU (what segmentation and order got right);
- ``no completion``: the mean IoU of the part's visible mask with the true amodal mask;
- ``bound``: the mean IoU of the best completion the constraint allows with this
  segmentation and order (the visible mask plus the true amodal mask where a part above
  paints);
- ``hidden recall`` / ``precision``: the share of the true hidden area that completion
  covers, and the share of the area completion added that lies in the true amodal mask;
- ``loss``: the group's share of the summed amodal IoU loss (1 - IoU) of its kind.

Below it, the predicted parts that no ground-truth part matches with visible IoU above 0.5
(panoptic quality's false positives), by kind: ``fragment, apart`` / ``fragment, adjacent``
(most of it lies in a ground-truth part that another predicted part holds, separated from
that part or touching it), ``unmatched part`` (most of it in one ground-truth part that no
other predicted part holds), ``background`` (most of it on no ground-truth part: a hole
that the line drawing shows as a face) and ``mixed``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

MIN_PIXELS = 16
FRAGMENT_SHARE = 0.7
"""A false positive with this share of its pixels in one ground-truth part belongs to it."""


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = int(np.count_nonzero(a | b))
    return float(np.count_nonzero(a & b)) / union if union else 1.0


def false_positive_kind(mask: np.ndarray, gt_visible: np.ndarray, holder: np.ndarray | None, reach: float) -> str:
    """The kind of a predicted part that matches no ground-truth part (see the module text).

    ``mask``: its visible mask; ``gt_visible``: ``(G, H, W)``; ``holder``: the visible mask
    of the predicted part matched to the ground-truth part holding most of ``mask``, or
    None when no other predicted part holds it; ``reach``: pixels within which two parts
    touch (a stroke width)."""
    from semlayer.backends.classical.masks import dilate

    area = max(int(np.count_nonzero(mask)), 1)
    if np.count_nonzero(mask & ~gt_visible.any(axis=0)) > 0.5 * area:
        return "background"
    overlap = [int(np.count_nonzero(mask & g)) for g in gt_visible]
    if not overlap or max(overlap) < FRAGMENT_SHARE * area:
        return "mixed"
    if holder is None:
        return "unmatched part"
    return "fragment, adjacent" if (dilate(mask, reach) & holder).any() else "fragment, apart"


def _case(task: tuple[str, str]) -> dict:
    folder, kind = task
    from semlayer import decompose
    from semlayer.data.cases import load_case
    from semlayer.metrics import FULLY_VISIBLE, match_parts, visible_from_amodal

    case = load_case(folder)
    gt_visible, gt_amodal = case.gt_visible, case.gt_amodal
    result = decompose(Path(folder) / f"input.{kind}")
    layers = list(result.layers)
    out = {"case": Path(folder).name, "parts": [], "false_positives": []}
    if not layers:
        return out
    amodal = np.stack([layer.part.amodal for layer in layers])
    visible = visible_from_amodal(amodal)
    matches = match_parts(visible, gt_visible)
    for g, p in sorted(matches.items()):
        upper = amodal[p + 1 :].any(axis=0) if p + 1 < len(amodal) else np.zeros_like(amodal[p])
        grown = amodal[p] & ~visible[p]
        hidden = gt_amodal[g] & ~gt_visible[g]
        out["parts"].append({
            "full": bool(gt_visible[g].sum() >= FULLY_VISIBLE * gt_amodal[g].sum()),
            "method": layers[p].part.method,
            "amodal": _iou(amodal[p], gt_amodal[g]),
            "visible": _iou(visible[p], gt_visible[g]),
            "none": _iou(visible[p], gt_amodal[g]),
            "bound": _iou(visible[p] | (gt_amodal[g] & upper), gt_amodal[g]),
            "hidden_recall": float(np.count_nonzero(grown & hidden)) / max(int(np.count_nonzero(hidden)), 1) if hidden.any() else None,
            "precision": float(np.count_nonzero(grown & gt_amodal[g])) / max(int(np.count_nonzero(grown)), 1) if grown.any() else None,
        })
    holder_of = {g: p for g, p in matches.items()}
    w = result.drawing.stroke_width
    for p in range(len(layers)):
        if np.count_nonzero(visible[p]) < MIN_PIXELS:
            continue
        g = next((g for g, q in matches.items() if q == p), None)
        if g is not None and _iou(visible[p], gt_visible[g]) > 0.5:
            continue
        overlap = [int(np.count_nonzero(visible[p] & m)) for m in gt_visible]
        best = int(np.argmax(overlap)) if overlap else None
        q = holder_of.get(best) if best is not None else None
        holder = visible[q] if q is not None and q != p else None
        out["false_positives"].append(false_positive_kind(visible[p], gt_visible, holder, w))
    return out


def summarize(cases: list[dict]) -> dict:
    """Per ``(fully visible, method)`` group: ``n``, the means of the part figures (None
    where no part has one) and ``loss``, the group's share of its kind's summed amodal IoU
    loss; and ``false_positives``: counts per kind."""
    groups: dict[tuple[bool, str], list[dict]] = defaultdict(list)
    for c in cases:
        for row in c["parts"]:
            groups[(row["full"], row["method"])].append(row)
    total = {full: sum(1.0 - r["amodal"] for (f, _), rows in groups.items() if f == full for r in rows) for full in (True, False)}
    out: dict = {"groups": {}, "false_positives": {}}
    for (full, method), rows in sorted(groups.items(), key=lambda kv: (not kv[0][0], kv[0][1])):
        entry = {"n": len(rows)}
        for key in ("amodal", "visible", "none", "bound", "hidden_recall", "precision"):
            values = [r[key] for r in rows if r[key] is not None]
            entry[key] = float(np.mean(values)) if values else None
        lost = sum(1.0 - r["amodal"] for r in rows)
        entry["loss"] = lost / total[full] if total[full] > 0 else 0.0
        out["groups"][("fully visible" if full else "partly hidden", method)] = entry
    for c in cases:
        for kind in c["false_positives"]:
            out["false_positives"][kind] = out["false_positives"].get(kind, 0) + 1
    return out


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


def main(argv: list[str] | None = None) -> int:
    from semlayer.data.cases import add_case_arguments, case_folders, map_cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_case_arguments(ap)
    ap.add_argument("--json", help="write the per-case rows here")
    args = ap.parse_args(argv)
    tasks = [(f, args.input) for f in case_folders(args.folder, limit=args.limit)]
    cases = map_cases(_case, tasks, jobs=args.jobs, chunksize=2)
    if args.json:
        Path(args.json).write_text(json.dumps(cases))
    s = summarize(cases)
    print(f"{len(cases)} cases, {sum(len(c['parts']) for c in cases)} matched parts ({args.input} input)")
    print("| parts | method | n | amodal | visible | no completion | bound | hidden recall | precision | loss |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for (kind, method), e in s["groups"].items():
        print(
            f"| {kind} | {method} | {e['n']} | {_pct(e['amodal'])} | {_pct(e['visible'])} | {_pct(e['none'])} | "
            f"{_pct(e['bound'])} | {_pct(e['hidden_recall'])} | {_pct(e['precision'])} | {_pct(e['loss'])} % |"
        )
    fps = s["false_positives"]
    print(f"\nfalse positives: {sum(fps.values())}: " + ", ".join(f"{k} {v}" for k, v in sorted(fps.items(), key=lambda kv: -kv[1])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
