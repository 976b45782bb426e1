"""Speed of the default pipeline on one core: per-stage medians and CLI wall time.

    python benchmarks/speed.py [CASES_DIR] [--limit N] [--cli-runs K]

Runs every case's input.svg (and input.png) through ``semlayer.pipeline.decompose`` in
this process, one at a time, and prints the median seconds per stage and per icon; then
times ``semlayer decompose`` as a fresh process (start-up included) on the shipped example.
Performance figures live here, not in tests: machines are noisy, so compare runs made on
the same machine at the same time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="?", default=str(ROOT / "benchmarks" / "dev"))
    parser.add_argument("--limit", type=int, default=0)
    parser.add_argument("--cli-runs", type=int, default=5)
    parser.add_argument("--input", choices=("svg", "png", "both"), default="both")
    args = parser.parse_args(argv)

    from semlayer.pipeline import decompose

    cases = sorted(p for p in Path(args.cases).iterdir() if (p / "gt.svg").exists())
    if args.limit:
        cases = cases[: args.limit]
    kinds = ("svg", "png") if args.input == "both" else (args.input,)
    decompose(cases[0] / "input.svg")  # warm imports and caches
    for kind in kinds:
        per_stage: dict[str, list[float]] = {}
        walls = []
        for case in cases:
            start = time.perf_counter()
            icon = decompose(case / f"input.{kind}")
            walls.append(time.perf_counter() - start)
            for stage, seconds in icon.timings.items():
                per_stage.setdefault(stage, []).append(seconds)
        print(f"{kind}: {len(cases)} icons, median {statistics.median(walls):.3f} s/icon "
              f"(p90 {sorted(walls)[int(0.9 * (len(walls) - 1))]:.3f} s)")
        for stage in ("rasterize", "segment", "complete", "merge", "order", "vectorize", "total"):
            if stage in per_stage:
                print(f"  {stage:<10} median {statistics.median(per_stage[stage]) * 1000:7.1f} ms")

    example = ROOT / "examples" / "camera.svg"
    exe = Path(sys.executable).parent / "semlayer"
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "semlayer.cli"]
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.cli_runs):
            start = time.perf_counter()
            subprocess.run(command + ["decompose", str(example), "-o", os.path.join(tmp, "o.svg"), "-q"], check=True)
            times.append(time.perf_counter() - start)
    print(f"cli: semlayer decompose examples/camera.svg, {args.cli_runs} runs, "
          f"median {statistics.median(times):.3f} s wall (min {min(times):.3f} s)")
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print("note: PYTHONDONTWRITEBYTECODE is set: an editable install recompiles semlayer's modules "
              "at every start; a regular `pip install .` byte-compiles them once")
    return 0


if __name__ == "__main__":
    sys.exit(main())
