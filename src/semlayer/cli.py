"""Command line: ``semlayer decompose INPUT -o OUTPUT.svg`` and friends.

Exit codes: 0 ok, 2 bad input or usage, 1 internal error. ``-`` means stdin / stdout.
Subcommands of other modules (``bench``, ``data``, ``train``) are imported only when used.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

from semlayer import argtypes
from semlayer.config import STAGES
from semlayer.errors import InputError, SemlayerError

_EXTERNAL = {
    "bench": ("semlayer.bench", "run the benchmark on a folder of cases"),
    "data": ("semlayer.data.cli", "build datasets and benchmark cases from icon sets"),
    "train": ("semlayer.training.cli", "train the generative backends (semlayer[diffusion])"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="semlayer", description="Give flattened icons their layers back.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    d = sub.add_parser("decompose", help="flattened icon in, layered editable SVG out")
    d.add_argument("input", help="SVG, SVGZ, PNG, JPEG, GIF, BMP, WebP, TIFF, ICO or ICNS file ('-' for stdin)")
    d.add_argument("-o", "--output", required=True, help="layered SVG to write ('-' for stdout; a .svgz name is gzip-compressed)")
    d.add_argument("--json", metavar="FILE", help="write a JSON report of parts and timings")
    d.add_argument("--preview", metavar="FILE.png", help="write a preview sheet (PNG)")
    d.add_argument(
        "--above",
        action="append",
        default=[],
        metavar="UPPER:LOWER",
        help="hold part UPPER above part LOWER (ids as in an earlier output's data-part, same input and "
        "settings); the hidden geometry is completed for that order; repeatable",
    )
    _add_config_args(d)
    b = sub.add_parser(
        "batch",
        help="many icons (files or folders) in, one layered SVG each into a folder",
        description="Decompose every icon file (SVG, SVGZ, PNG, JPEG, GIF, BMP, WebP, TIFF, ICO, ICNS) named or found in the named folders into "
        "OUT_DIR (<name>.svg, folders keep their structure), with OUT_DIR/summary.json listing "
        "each icon's status, parts, seconds and fidelity. A bad icon is reported and skipped; "
        "exit 2 if any was bad or ran past --timeout, 1 on an internal error.",
    )
    b.add_argument("inputs", nargs="+", metavar="INPUT", help="icon files, or folders of them")
    b.add_argument("-o", "--output", required=True, metavar="OUT_DIR", help="folder to write into (created)")
    b.add_argument("--json", action="store_true", help="also write <name>.json reports")
    b.add_argument("--preview", action="store_true", help="also write <name>.png preview sheets")
    b.add_argument("-r", "--recursive", action="store_true", help="look into subfolders of folder inputs")
    b.add_argument("-j", "--jobs", type=argtypes.jobs, default=1, metavar="N", help="processes (0: one per core; default 1)")
    b.add_argument("--skip-existing", action="store_true", help="leave out icons whose outputs exist (resume a run)")
    b.add_argument(
        "--timeout", type=argtypes.seconds, default=None, metavar="SECONDS",
        help="stop an icon still running after this many seconds, report it and go on (not on Windows)",
    )
    _add_config_args(b)
    sub.add_parser("backends", help="list the registered backends of every stage")
    for name, (_, help_text) in _EXTERNAL.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--backend",
        action="append",
        default=[],
        metavar="STAGE=NAME",
        help=f"backend of a stage ({', '.join(STAGES)}); repeatable, e.g. --backend segment=diffusion",
    )
    p.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="STAGE.KEY=VALUE",
        help="backend option, e.g. --option segment.weights=/models/seg (VALUE parsed as JSON if it can be)",
    )
    p.add_argument("--order", choices=("weighted", "paper"), help="ILP objective for the layer order")
    p.add_argument("--stroke-width", type=float, metavar="PX", help="stroke width in pixels at 512 px on the view box's long side (default: measured)")
    p.add_argument("--size", type=int, metavar="PX", help="silhouette size on the long side (default 512)")
    p.add_argument(
        "--background", choices=("auto", "light", "dark"),
        help="a bitmap's paper: light (dark ink, never inverted), dark (light ink, inverted) or auto (default)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")


def _config_from_args(args: argparse.Namespace):
    from semlayer.config import PipelineConfig, with_overrides

    try:
        cfg = with_overrides(
            PipelineConfig(), backends=args.backend, options=args.option, order=args.order,
            above=getattr(args, "above", []),
        )
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if args.stroke_width is not None:
        if args.stroke_width <= 0:
            raise InputError("--stroke-width must be positive")
        cfg = replace(cfg, raster=replace(cfg.raster, stroke_width=args.stroke_width))
    if args.size is not None:
        if not 64 <= args.size <= 4096:
            raise InputError("--size must be between 64 and 4096")
        cfg = replace(cfg, raster=replace(cfg.raster, size=args.size))
    if getattr(args, "background", None):
        cfg = replace(cfg, raster=replace(cfg.raster, background=args.background))
    return cfg


def _same_file(a: str, b: str) -> bool:
    if a == "-" or b == "-":
        return False
    try:
        return Path(a).resolve() == Path(b).resolve() or (
            Path(b).exists() and os.path.samefile(a, b)
        )
    except OSError:
        return False


def _decompose(args: argparse.Namespace) -> int:
    from semlayer.io import BITMAP_SUFFIXES
    from semlayer.io.atomic import write_all_atomic
    from semlayer.pipeline import decompose

    for out in (args.output, args.json, args.preview):
        if out and _same_file(args.input, out):
            raise InputError(f"refusing to overwrite the input file {args.input}")
    for out in (args.json, args.preview):
        if out == "-":
            raise InputError("only --output may be '-' (stdout)")
    for out in (args.output, args.json, args.preview):
        if out and out != "-":
            parent = Path(out).parent
            if not parent.is_dir():
                raise InputError(f"cannot write {out}: folder {parent} does not exist")
            if Path(out).is_dir():
                raise InputError(f"cannot write {out}: it is a folder")
    if args.output != "-" and Path(args.output).suffix.lower() in BITMAP_SUFFIXES:
        raise InputError(f"{args.output}: the output is an SVG; name it .svg or .svgz (--preview writes a PNG sheet)")
    if args.preview and Path(args.preview).suffix.lower() not in ("", ".png"):
        raise InputError(f"{args.preview}: --preview writes a PNG; name it .png")
    cfg = _config_from_args(args)
    icon = decompose(args.input, config=cfg)
    svg = icon.to_svg()
    report = json.dumps(icon.to_report(), indent=2) + "\n" if args.json else None
    preview = None
    if args.preview:
        from semlayer.preview import preview_png

        preview = preview_png(icon)
    # Every output is computed before any is written, and they are written all or none.
    files: list[tuple[str, bytes | str]] = []
    if args.output.lower().endswith(".svgz"):
        import gzip

        files.append((args.output, gzip.compress(svg.encode("utf-8"), mtime=0)))
    elif args.output != "-":
        files.append((args.output, svg))
    if report is not None:
        files.append((args.json, report))
    if preview is not None:
        files.append((args.preview, preview))
    write_all_atomic(files)
    if args.output == "-":
        sys.stdout.write(svg)
        sys.stdout.flush()
    if not args.quiet:
        for w in icon.warnings:
            print(f"semlayer: warning: {w}", file=sys.stderr)
    return 0


def _batch(args: argparse.Namespace) -> int:
    from semlayer.batch import Outputs, run_batch

    cfg = _config_from_args(args)
    outputs = Outputs(folder=args.output, json=args.json, preview=args.preview)
    return run_batch(
        args.inputs, outputs, cfg, jobs=args.jobs, recursive=args.recursive,
        skip_existing=args.skip_existing, quiet=args.quiet, timeout=args.timeout,
    )


def _list_backends() -> int:
    from semlayer import registry

    for stage in STAGES:
        print(f"{stage}: {', '.join(registry.names(stage))}")
    return 0


def _missing_system_library(exc: ImportError) -> str | None:
    """What to tell a user whose machine lacks a shared library that a wheel loads (skia-python
    needs the system's libGL.so.1 and libEGL.so.1 on Linux, which slim containers do not
    have), else ``None``."""
    text = str(exc)
    if ".so" not in text and ".dll" not in text and ".dylib" not in text:
        return None
    first = text.splitlines()[0] if text else type(exc).__name__
    hint = f"a library the renderer needs could not be loaded ({first})"
    if "libGL" in text or "libEGL" in text:
        hint += "; skia-python needs the system's OpenGL libraries: on Debian or Ubuntu, apt-get install libgl1 libegl1"
    return hint


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] in _EXTERNAL:
            module = importlib.import_module(_EXTERNAL[argv[0]][0])
            return int(module.main(argv[1:]) or 0)
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # argparse: 2 on usage errors, 0 on --help
            return int(exc.code or 0)
        if args.command == "decompose":
            return _decompose(args)
        if args.command == "batch":
            return _batch(args)
        if args.command == "backends":
            return _list_backends()
        parser.print_help()
        return 2
    except InputError as exc:
        print(f"semlayer: error: {exc}", file=sys.stderr)
        return 2
    except SemlayerError as exc:
        print(f"semlayer: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("semlayer: interrupted", file=sys.stderr)
        return 130
    except ImportError as exc:
        if os.environ.get("SEMLAYER_DEBUG"):
            raise
        hint = _missing_system_library(exc)
        if hint is None:
            print(f"semlayer: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        else:
            print(f"semlayer: error: {hint}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - one line, never a traceback, unless asked
        if os.environ.get("SEMLAYER_DEBUG"):
            raise
        print(f"semlayer: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
