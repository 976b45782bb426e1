"""The layer order's accuracy under other weights of its cues, without re-running the pipeline.

Run: ``python benchmarks/order_weights.py CASES_DIR [--input svg|png] [--jobs 2] [--limit N]
[--weights EVIDENCE,INSIDE,COMPLETED,HULL ...]``.

For every case the default pipeline runs up to the merged parts; the order ILP's coverage
terms and tie-break, the completer's net depth evidence and the shape cues of
:func:`semlayer.stages.order.pair_cues` are kept, and the parts are matched to the ground
truth on their visible masks (:func:`semlayer.metrics.match_parts`). Each weight setting
(pixels of the raster, as in :class:`semlayer.config.OrderConfig`) is then solved exactly
per case, and the share of overlapping true pairs in the right order is printed, pooled over
all pairs and as the mean over cases (the benchmark's ``order_acc`` averages per case, and
matches the vectorized output, so it differs a little). Printed settings: the defaults,
each cue turned off in turn, the previous version's (evidence only, 10 stroke widths
squared per vote), and any ``--weights``. This is how the weights in ``order_layers``
were chosen: on tuning data only, never on the evaluation sets.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CUES = ("evidence", "inside", "completed", "hull")


@dataclass
class CaseOrder:
    """One case's order problem without its priors, its cue matrices and true pairs."""

    name: str
    n: int
    terms: tuple
    tie: np.ndarray
    cues: dict[str, np.ndarray]
    stroke_width: float
    pairs: list[tuple[int, int]]
    """(upper, lower) indices of merged parts, from the ground truth."""


def _case(task: tuple[str, str]) -> CaseOrder:
    folder, kind = task
    from semlayer import registry
    from semlayer.config import PipelineConfig
    from semlayer.data.cases import load_case
    from semlayer.io.read import read_icon
    from semlayer.metrics import match_parts, overlapping_pairs, visible_from_amodal
    from semlayer.stages import order as O
    from semlayer.stages.complete import complete
    from semlayer.stages.merge import merge_fragments
    from semlayer.stages.rasterize import rasterize
    from semlayer.stages.segment import segment

    config = PipelineConfig()
    case = load_case(folder, size=config.raster.size)
    drawing = rasterize(read_icon(Path(folder) / f"input.{kind}", config=config.raster), config=config.raster)
    segmenter = registry.create("segment", config.segment.backend, **config.segment.options)
    completer = registry.create("complete", config.complete.backend, **config.complete.options)
    visible = segment(drawing, backend=segmenter)
    parts = merge_fragments(complete(drawing, visible, backend=completer), iou_threshold=config.merge.iou_threshold)
    masks = [p.visible for p in parts]
    problem = O.build_problem(
        masks,
        [p.amodal for p in parts],
        penalty_regions=O.visible_cores(masks, drawing.stroke_width),
        ink=drawing.ink,
    )
    evidence = O.depth_evidence(parts)
    cues = {"evidence": evidence - evidence.T, **O.pair_cues(parts)}
    pairs: list[tuple[int, int]] = []
    if parts:
        matches = match_parts(np.stack(masks), visible_from_amodal(case.gt_amodal))
        for a, b in overlapping_pairs(case.gt_amodal, among=matches.keys()):
            lo, hi = min(a, b), max(a, b)  # ground truth: lo is painted below hi
            pairs.append((matches[hi], matches[lo]))
    return CaseOrder(Path(folder).name, len(parts), problem.terms, problem.pairwise, cues, drawing.stroke_width, pairs)


def accuracy(cases: list[CaseOrder], weights: dict[str, float], *, per_stroke_width_squared: bool = False) -> dict:
    """Share of true pairs in the right order, pooled and per case, with the ILP solved
    exactly under ``weights`` (pixels; times the stroke width squared when
    ``per_stroke_width_squared``)."""
    from semlayer.stages.order import OrderProblem, solve

    right = total = 0
    shares = []
    for c in cases:
        if not c.pairs:
            continue
        score = sum(weights.get(k, 0.0) * c.cues[k] for k in CUES)
        if per_stroke_width_squared:
            score = score * c.stroke_width**2
        result = solve(OrderProblem(c.n, c.terms, c.tie + np.maximum(score, 0.0)))
        pos = {p: k for k, p in enumerate(result.order)}
        ok = sum(pos[u] > pos[lo] for u, lo in c.pairs)
        right += ok
        total += len(c.pairs)
        shares.append(ok / len(c.pairs))
    return {
        "pairs": total,
        "pooled": right / total if total else None,
        "case_mean": float(np.mean(shares)) if shares else None,
    }


def settings(extra: list[str]) -> list[tuple[str, dict[str, float], bool]]:
    from semlayer.config import OrderConfig

    cfg = OrderConfig()
    default = {
        "evidence": cfg.evidence_weight,
        "inside": cfg.inside_weight,
        "completed": cfg.completed_weight,
        "hull": cfg.hull_weight,
    }
    out = [("default", default, False)]
    out += [(f"no {k}", {**default, k: 0.0}, False) for k in CUES]
    out.append(("before the shape cues (evidence 10 sw^2)", {"evidence": 10.0}, True))
    for text in extra:
        values = [float(v) for v in text.split(",")]
        if len(values) != len(CUES):
            raise SystemExit(f"--weights needs {len(CUES)} comma-separated numbers, got {text!r}")
        out.append((text, dict(zip(CUES, values)), False))
    return out


def main(argv: list[str] | None = None) -> int:
    from semlayer.data.cases import add_case_arguments, case_folders, map_cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_case_arguments(ap)
    ap.add_argument("--weights", action="append", default=[], metavar="E,I,C,H")
    args = ap.parse_args(argv)
    runs = settings(args.weights)
    tasks = [(f, args.input) for f in case_folders(args.folder, limit=args.limit)]
    cases = map_cases(_case, tasks, jobs=args.jobs, chunksize=2)
    print(f"{len(cases)} cases, {sum(len(c.pairs) for c in cases)} overlapping true pairs")
    print("| weights (evidence / inside / completed / hull) | pooled | case mean |")
    print("| --- | --- | --- |")
    for label, weights, scaled in runs:
        a = accuracy(cases, weights, per_stroke_width_squared=scaled)
        shown = " / ".join(f"{weights.get(k, 0.0):g}" for k in CUES)
        print(f"| {label}: {shown} | {100 * a['pooled']:.2f} | {100 * a['case_mean']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
