"""Two benchmark runs, case by case: is the difference between them more than chance?

    python benchmarks/compare.py BEFORE/results.json AFTER/results.json [--method NAME]
        [--input svg|png] [--stroke-width W]

Both files are ``semlayer bench`` outputs. Their cases are paired by name, in each file's
first run on that input kind (its main method, whatever options it ran with) or in the run
of ``--method``, and for every figure the script prints both means over the cases both
have, the difference, a 95 % bootstrap interval of the mean paired difference (cases drawn
again with replacement, 2,000 times, from a fixed seed), and how many cases got better and
worse. Pairing removes most of the spread between cases, so the intervals are much narrower
than those of either run alone (``results.md``): a change of 0.2 points on 370 cases may be
real where the figure's own interval spans 3 points.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

METRICS = ("seg_miou", "seg_pq", "full_miou", "occ_miou", "occ_cd", "order_acc", "fidelity")


def _cases(results: dict, method: str | None, kind: str, stroke_width: float | None) -> dict[str, dict]:
    runs = [r for r in results["runs"] if (method is None or r["method"] == method) and r["input"] == kind]
    if not runs:
        raise ValueError(f"no run {'' if method is None else f'of {method!r} '}on {kind} input")
    return {
        c["case"]: c for c in runs[0]["cases"] if stroke_width is None or c.get("stroke_width") == stroke_width
    }


def compare(before: dict, after: dict, *, method: str | None = None, kind: str = "svg",
            stroke_width: float | None = None) -> dict:
    """Per figure: ``n`` paired cases, ``before`` and ``after`` means, ``diff``, ``ci95`` of
    the mean paired difference, ``better`` and ``worse`` case counts (None values and cases
    missing from either run are left out)."""
    import numpy as np

    from semlayer.bench import bootstrap_interval

    a = _cases(before, method, kind, stroke_width)
    b = _cases(after, method, kind, stroke_width)
    common = sorted(set(a) & set(b))
    out = {"cases": len(common), "only_before": len(set(a) - set(b)), "only_after": len(set(b) - set(a)), "metrics": {}}
    for m in METRICS:
        pairs = [(a[c][m], b[c][m]) for c in common if a[c].get(m) is not None and b[c].get(m) is not None]
        if not pairs:
            out["metrics"][m] = None
            continue
        x = np.array(pairs, dtype=float)
        d = x[:, 1] - x[:, 0]
        out["metrics"][m] = {
            "n": len(pairs),
            "before": float(x[:, 0].mean()),
            "after": float(x[:, 1].mean()),
            "diff": float(d.mean()),
            "ci95": list(bootstrap_interval(d)),
            "better": int(np.count_nonzero(d > 1e-9 if m != "occ_cd" else d < -1e-9)),
            "worse": int(np.count_nonzero(d < -1e-9 if m != "occ_cd" else d > 1e-9)),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--method", default=None, help="the run's method name (default: each file's first run)")
    ap.add_argument("--input", choices=("svg", "png"), default="svg")
    ap.add_argument("--stroke-width", type=float, default=None, help="only the cases of this stroke width")
    args = ap.parse_args(argv)
    try:
        before, after = (json.loads(Path(p).read_text("utf-8")) for p in (args.before, args.after))
        s = compare(before, after, method=args.method, kind=args.input, stroke_width=args.stroke_width)
    except (OSError, ValueError, KeyError) as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return 2
    print(f"{s['cases']} paired cases ({args.method or 'first runs'}, {args.input} input); "
          f"{s['only_before']} only before, {s['only_after']} only after")
    print("| figure | before | after | difference | 95 % interval | better | worse |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for m in METRICS:
        e = s["metrics"][m]
        if e is None:
            print(f"| {m} | - | - | - | - | - | - |")
            continue
        k = 1.0 if m == "occ_cd" else 100.0
        lo, hi = e["ci95"]
        print(f"| {m} | {k * e['before']:.2f} | {k * e['after']:.2f} | {k * e['diff']:+.2f} | "
              f"{k * lo:+.2f} to {k * hi:+.2f} | {e['better']} | {e['worse']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
