"""potracer against ``semlayer.backends.fastpotrace`` on real part masks: same curves? how fast?

Run: ``python benchmarks/potrace_speed.py [benchmarks/dev] [--limit 12] [--input svg,png]
[--repeat 3]``. The pipeline runs on the first ``--limit`` cases of the folder; every
layer's shape mask (the region its path encloses, what the node cap traces) is then traced
by ``potrace.Bitmap(~mask).trace()`` and by ``fastpotrace.trace(mask)``, in turns, ``--repeat``
times. Printed: masks, masks whose curves differ in any coordinate (should be 0), and per
tracer the median over the repeats of the mean time per mask, with the ratio. Time with
``taskset -c 0`` on a quiet machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path


def _flat(path) -> list[tuple]:
    out: list[tuple] = []
    for curve in path:
        out.append((curve.start_point.x, curve.start_point.y))
        for s in curve.segments:
            if s.is_corner:
                out.append((s.c.x, s.c.y, s.end_point.x, s.end_point.y))
            else:
                out.append((s.c1.x, s.c1.y, s.c2.x, s.c2.y, s.end_point.x, s.end_point.y))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default="benchmarks/dev")
    ap.add_argument("--limit", type=int, default=12)
    ap.add_argument("--input", default="svg,png")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    import potrace

    from semlayer.backends import fastpotrace
    from semlayer.pipeline import decompose

    kinds = [k.strip() for k in args.input.split(",") if k.strip()]
    cases = sorted(p for p in Path(args.folder).iterdir() if (p / "input.svg").exists())[: args.limit]
    masks = []
    for case in cases:
        for kind in kinds:
            for layer in decompose(case / f"input.{kind}").layers:
                shape = layer.part.shape
                if shape is not None and shape.any():
                    masks.append(shape)
    if not masks:
        print("no part masks", file=sys.stderr)
        return 1
    tracers = {"potracer": lambda m: potrace.Bitmap(~m).trace(), "fastpotrace": fastpotrace.trace}
    differ = sum(_flat(tracers["potracer"](m)) != _flat(tracers["fastpotrace"](m)) for m in masks)
    times: dict[str, list[float]] = {name: [] for name in tracers}
    for _ in range(max(1, args.repeat)):
        for name, trace in tracers.items():
            t = time.perf_counter()
            for m in masks:
                trace(m)
            times[name].append((time.perf_counter() - t) / len(masks))
    ms = {name: 1e3 * statistics.median(v) for name, v in times.items()}
    print(f"cases {len(cases)}  inputs {','.join(kinds)}  masks {len(masks)}  differing {differ}")
    for name in tracers:
        print(f"{name:12s} {ms[name]:7.2f} ms per mask")
    print(f"ratio        {ms['potracer'] / ms['fastpotrace']:7.2f}")
    return 0 if differ == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
