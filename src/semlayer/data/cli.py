"""``semlayer data ...``: fetch icon sets, write benchmark cases, build the training sets.

Subcommands::

    semlayer data fetch --sets twemoji,flat-color-icons --cache cache/icons
    semlayer data stats --source cache/icons
    semlayer data cases --source cache/icons --split dev --out benchmarks/dev \\
        --sets flat-color-icons=45,twemoji=45,fluent-emoji-flat=10 --stroke-widths 6,14
    semlayer data fetch --evaluation --sets fxemoji,emojione --cache cache/eval-icons
    semlayer data cases --source cache/eval-icons --split eval --out cache/eval \\
        --sets fxemoji=50,emojione=50 --stroke-widths 6
    semlayer data segmentation --source cache/icons --out cache/segmentation
    semlayer data completion --source cache/icons --out cache/completion50k --count 50000

``--source`` is a cache folder of unpacked sets, one ``icons.json`` or a folder of SVGs.
Exit codes: 0 ok, 2 bad input, 1 internal error.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from semlayer import argtypes
from semlayer.data.sources import DEVELOPMENT_SETS

DEFAULT_SOURCE = "cache/icons"
DEFAULT_NORM_CACHE = "cache/normalized"


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _widths(text: str) -> list[float]:
    try:
        values = [float(t) for t in _csv(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values or any(v <= 0 for v in values):
        raise argparse.ArgumentTypeError(f"stroke widths must be positive, got {text!r}")
    return values


def _quotas(text: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for item in _csv(text):
        name, sep, count = item.partition("=")
        if not sep or not count.isdigit():
            raise argparse.ArgumentTypeError(f"expected SET=COUNT items, got {item!r}")
        out[name] = int(count)
    return out


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--source", default=DEFAULT_SOURCE, help=f"icon sets: cache folder, icons.json or SVG folder (default {DEFAULT_SOURCE})")
    p.add_argument("--norm-cache", default=DEFAULT_NORM_CACHE, help=f"cache of normalised icons (default {DEFAULT_NORM_CACHE}; '' disables)")
    p.add_argument("--jobs", type=argtypes.jobs, default=None, help="worker processes (default and 0: one per core)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="semlayer data", description="datasets and benchmark cases from icon sets")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    f = sub.add_parser("fetch", help="npm pack @iconify-json/<set> into a cache folder and unpack it")
    f.add_argument("--sets", type=_csv, default=["twemoji", "flat-color-icons"], help="comma-separated set names (SET or SET@VERSION)")
    f.add_argument("--cache", default=DEFAULT_SOURCE, help=f"cache folder (default {DEFAULT_SOURCE})")
    f.add_argument("--force", action="store_true", help="fetch again even if unpacked")
    f.add_argument(
        "--evaluation", action="store_true",
        help="fetch the sets reserved for independent evaluation (and only those; use another --cache)",
    )

    s = sub.add_parser("stats", help="icons per set and split after normalising and filtering")
    _common(s)
    s.add_argument("--sets", type=_csv, default=None, help="comma-separated sets (default: the development sets found)")

    c = sub.add_parser("cases", help="write benchmark case folders (gt.svg, input.svg, input.png, meta.json)")
    _common(c)
    c.add_argument("--out", required=True, help="folder to write the cases into")
    c.add_argument(
        "--split", choices=("dev", "tune", "train", "eval"), required=True,
        help="eval: cases from the sets reserved for independent evaluation (measure only)",
    )
    c.add_argument("--sets", type=_quotas, required=True, metavar="SET=N,...", help="cases per set, e.g. twemoji=50,flat-color-icons=50")
    c.add_argument("--stroke-widths", type=_widths, default=[6.0, 14.0], metavar="W,...", help="stroke widths in 512-px units, alternated (default 6,14)")
    c.add_argument("--size", type=int, default=512)
    c.add_argument("--padding", type=float, default=16.0, help="margin in pixels (default 16)")
    c.add_argument("--min-occluded", type=int, default=1, help="partly hidden parts a case needs (default 1)")
    c.add_argument("--variants", action="store_true", help="also write silhouette.svg and knockout.svg")

    g = sub.add_parser("segmentation", help="SemLayer-Segmentation: line drawing -> colourised parts (index.jsonl)")
    _common(g)
    g.add_argument("--out", required=True)
    g.add_argument("--split", choices=("dev", "tune", "train"), default="train")
    g.add_argument("--sets", type=_csv, default=None, help="comma-separated sets (default: the development sets found)")
    g.add_argument("--stroke-widths", type=_widths, default=[6.0, 10.0, 14.0], metavar="W,...", help="stroke widths in 512-px units, cycled over icons (default 6,10,14)")
    g.add_argument("--limit", type=int, default=None, help="at most this many icons")
    g.add_argument("--caption", default=None, help="prompt text of every row")

    m = sub.add_parser("completion", help="SemLayer-Completion: occluded composite, visible mask, whole object")
    _common(m)
    m.add_argument("--out", required=True)
    m.add_argument("--split", choices=("dev", "tune", "train"), default="train")
    m.add_argument("--sets", type=_csv, default=None, help="comma-separated sets (default: the development sets found)")
    m.add_argument("--count", type=int, default=50_000, help="triplets (rows) to build (default 50000)")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--shard-size", type=int, default=500)
    m.add_argument("--size", type=int, default=256)
    m.add_argument("--stroke-width", default="3:7", help="stroke width in pixels of the 256 px images, W or MIN:MAX (default 3:7)")
    m.add_argument("--no-progress", action="store_true")
    return parser


def _default_sets(source: str) -> list[str]:
    """The development sets present under ``source`` (else every non-reserved set there)."""
    from semlayer.data.sources import RESERVED_SETS, find_icon_sets

    found = find_icon_sets(source)
    chosen = [s for s in DEVELOPMENT_SETS if s in found]
    return chosen or sorted(s for s in found if s not in RESERVED_SETS)


def _catalog(args: argparse.Namespace, sets: list[str] | None, *, evaluation: bool = False):
    from semlayer.data.catalog import load_catalog

    if sets is None:
        sets = _default_sets(args.source)
    return load_catalog(
        args.source, sets=sets, cache_dir=args.norm_cache or None, jobs=args.jobs, progress=sys.stderr.isatty(),
        evaluation=evaluation,
    )


def _cmd_fetch(args: argparse.Namespace) -> int:
    from semlayer.data.fetch import fetch_sets

    for name, path in fetch_sets(args.sets, args.cache, force=args.force, evaluation=args.evaluation).items():
        print(f"{name}: {path}")
    return 0


def _cmd_stats(args: argparse.Namespace) -> int:
    from collections import Counter

    from semlayer.data.catalog import build_catalog, normalize_source

    from semlayer.data.sources import RESERVED_SETS

    sets = args.sets if args.sets is not None else _default_sets(args.source)
    evaluation = bool(sets) and all(s in RESERVED_SETS for s in sets)  # counting only
    results = normalize_source(
        args.source, sets=sets, cache_dir=args.norm_cache or None, jobs=args.jobs, evaluation=evaluation
    )
    entries = build_catalog(results)
    total = Counter(r.set for r in results)
    splits = Counter((e.icon.set, e.split) for e in entries)
    print("| set | icons | kept (4-10 closed flat parts, deduplicated) | dev | tune | train | eval |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for s in sets:
        kept = sum(v for (ss, _), v in splits.items() if ss == s)
        counts = " | ".join(str(splits[(s, sp)]) for sp in ("dev", "tune", "train", "eval"))
        print(f"| {s} | {total[s]} | {kept} | {counts} |")
    return 0


def _cmd_cases(args: argparse.Namespace) -> int:
    from semlayer.data.cases import CaseConfig, select_cases, write_cases

    start = time.perf_counter()
    entries = _catalog(args, list(args.sets), evaluation=args.split == "eval")
    config = CaseConfig(size=args.size, padding=args.padding, min_occluded_parts=args.min_occluded, variants=args.variants)
    selection = select_cases(entries, quotas=args.sets, split=args.split, stroke_widths=args.stroke_widths, config=config)
    params = {
        "split": args.split,
        "sets": args.sets,
        "stroke_widths": args.stroke_widths,
        "size": args.size,
        "padding": args.padding,
        "min_occluded_parts": args.min_occluded,
    }
    listing = write_cases(selection, args.out, params=params)
    print(
        f"wrote {len(listing)} cases to {args.out} ({len(selection.skipped)} icons skipped by the case filter) "
        f"in {time.perf_counter() - start:.1f} s"
    )
    return 0


def _cmd_segmentation(args: argparse.Namespace) -> int:
    from semlayer.data.segmentation import DEFAULT_CAPTION, build_segmentation

    start = time.perf_counter()
    entries = [e for e in _catalog(args, args.sets) if e.split == args.split]
    summary = build_segmentation(
        entries, args.out, stroke_widths=args.stroke_widths, limit=args.limit,
        caption=args.caption or DEFAULT_CAPTION, jobs=args.jobs, progress=sys.stderr.isatty(),
    )
    print(f"wrote {summary['rows']} rows to {args.out}/index.jsonl in {time.perf_counter() - start:.1f} s")
    return 0


def _cmd_completion(args: argparse.Namespace) -> int:
    from semlayer.data.completion import CompletionConfig, build_completion, parse_width_range

    entries = [e for e in _catalog(args, args.sets) if e.split == args.split]
    config = CompletionConfig(
        size=args.size, stroke_width=parse_width_range(args.stroke_width), shard_size=args.shard_size
    )
    summary = build_completion(
        entries, args.out, count=args.count, seed=args.seed, config=config, jobs=args.jobs,
        progress=not args.no_progress,
    )
    print(json.dumps({k: summary[k] for k in ("rows", "samples", "multi_fragment_rows", "build_seconds", "rows_per_second", "shards_built", "shards_reused")}))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    commands = {
        "fetch": _cmd_fetch,
        "stats": _cmd_stats,
        "cases": _cmd_cases,
        "segmentation": _cmd_segmentation,
        "completion": _cmd_completion,
    }
    if args.command not in commands:
        parser.print_help()
        return 2
    try:
        return commands[args.command](args)
    except ValueError as exc:
        print(f"semlayer data: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
