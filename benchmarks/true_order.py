"""What the right layer order is worth: the benchmark's figures with the pipeline's own order
and with every overlapping pair of true parts held in its true order (``--above``).

Run: ``python benchmarks/true_order.py CASES_DIR [--input svg|png] [--jobs 2] [--limit N]``.

For each case the visible parts are segmented as the pipeline does and matched to the true
parts on their visible masks (:func:`semlayer.metrics.match_parts`); every pair of matched
true parts whose amodal masks overlap becomes a pin, the upper part's visible part held
above the lower one's (:attr:`semlayer.config.OrderConfig.above`), and the pipeline runs
again with them: the completion is computed for that order. Both outputs are scored as
``semlayer bench`` scores them (per-case means). A pin the completion makes moot (its two
parts merged) is left out, and parts matched differently after the completion are scored
as they come, so the order stays under 100 %.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

METRICS = ("seg_miou", "seg_pq", "full_miou", "occ_miou", "occ_cd", "order_acc", "fidelity")


def true_pins(folder: str, kind: str, config) -> tuple[tuple[int, int], ...]:
    """The pins of one case: ``(upper, lower)`` ids of visible parts, from the true order."""
    import numpy as np

    from semlayer.data.cases import load_case
    from semlayer.io.read import read_icon
    from semlayer.metrics import match_parts, overlapping_pairs
    from semlayer.pipeline import backend_specs
    from semlayer.registry import create
    from semlayer.stages.rasterize import rasterize
    from semlayer.stages.segment import segment

    case = load_case(folder)
    drawing = rasterize(read_icon(Path(folder) / f"input.{kind}", config=config.raster), config=config.raster)
    stage, name, options = backend_specs(config)[0]
    segmenter = create(stage, name, **options)
    visible = segment(drawing, backend=segmenter, max_parts=128)
    if not visible:
        return ()
    matches = match_parts(np.stack([v.mask for v in visible]), case.gt_visible)
    # Paint order: the later true part lies above the earlier one.
    return tuple((visible[matches[j]].id, visible[matches[i]].id) for i, j in overlapping_pairs(case.gt_amodal, among=list(matches)))


def _case(task: tuple[str, str]) -> dict:
    from semlayer.bench import score_prediction
    from semlayer.config import PipelineConfig
    from semlayer.pipeline import decompose

    folder, kind = task
    config = PipelineConfig()
    own = score_prediction(decompose(Path(folder) / f"input.{kind}", config=config).to_svg(), folder)
    pins = true_pins(folder, kind, config)
    held = replace(config, order=replace(config.order, above=pins))
    true = score_prediction(decompose(Path(folder) / f"input.{kind}", config=held).to_svg(), folder)
    return {"case": Path(folder).name, "pins": len(pins), "own": own, "true": true}


def summarize(rows: list[dict]) -> dict:
    """Per-case means of every figure under ``own`` and ``true`` (None where no case has it)."""
    out = {}
    for key in ("own", "true"):
        out[key] = {}
        for m in METRICS:
            values = [r[key][m] for r in rows if r[key].get(m) is not None]
            out[key][m] = sum(values) / len(values) if values else None
    return out


def main(argv: list[str] | None = None) -> int:
    from semlayer.data.cases import add_case_arguments, case_folders, map_cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_case_arguments(ap)
    args = ap.parse_args(argv)
    rows = map_cases(_case, [(f, args.input) for f in case_folders(args.folder, limit=args.limit)], jobs=args.jobs, chunksize=2)
    s = summarize(rows)
    print(f"{len(rows)} cases ({args.input} input), {sum(r['pins'] for r in rows)} pairs held")
    print("| order | " + " | ".join(METRICS) + " |")
    print("| --- | " + " | ".join("---" for _ in METRICS) + " |")
    for key, name in (("own", "the pipeline's own"), ("true", "every true pair held")):
        cells = ["-" if s[key][m] is None else (f"{s[key][m]:.2f}" if m == "occ_cd" else f"{100 * s[key][m]:.2f}") for m in METRICS]
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
