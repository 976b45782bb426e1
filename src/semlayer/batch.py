"""Many icons in one call: ``semlayer batch INPUT... -o OUT_DIR``.

For icon libraries: every icon file (SVG, SVGZ, PNG, JPEG, GIF, BMP, WebP, TIFF, ICO, ICNS) named (or found in a named folder, ``--recursive``
for its subfolders) is decomposed with one configuration, in ``jobs`` processes, and written
to ``OUT_DIR`` as ``<name>.svg`` (folders keep their subfolder structure), with
``<name>.json`` and ``<name>.png`` when asked. One bad icon does not stop the others: it is
reported, and nothing is written for it. ``OUT_DIR/summary.json`` lists every icon with its
status, part count, seconds and fidelity (IoU of the rendered output's ink and the input's
ink at the pipeline's resolution), so icons that need a look are easy to find.

Exit code: 0 when every icon went through, 2 when some input was bad (the others are still
written) or ran past ``--timeout``, 1 when some icon hit an internal error. With ``--jobs`` 2
or more, an icon whose worker process dies (a crash in a native library, the out-of-memory
killer) is such an error, and the other icons go on.
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from semlayer.config import PipelineConfig
from semlayer.errors import InputError, SemlayerError, TimeLimitExceeded
from semlayer.io import BITMAP_SUFFIXES, SUFFIXES  # noqa: F401  (BITMAP_SUFFIXES: re-exported)
from semlayer.io.atomic import make_folder

SUMMARY = "summary.json"
LOW_FIDELITY = 0.9
"""Icons whose output reproduces less than this share of the input's ink are listed apart."""


@dataclass(frozen=True)
class Task:
    source: str
    """The input file."""
    name: str
    """Output path relative to the output folder, without suffix (``sub/icon``)."""


@dataclass(frozen=True)
class Outputs:
    folder: str
    json: bool = False
    preview: bool = False


def collect(inputs: list[str], *, recursive: bool = False, exclude: str | None = None) -> list[Task]:
    """The icons to decompose, each with the name its outputs get. Files in a folder
    under ``exclude`` (the output folder: an earlier run's outputs) are left out. Raises
    :class:`InputError` for a missing input, a folder without icons, or two inputs whose
    outputs would share a name (``a.svg`` and ``a.png`` in one folder)."""
    skip = Path(exclude).resolve() if exclude else None
    tasks: list[Task] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            inner = skip if skip is not None and skip != path.resolve() else None
            pattern = "**/*" if recursive else "*"
            found = sorted(
                p
                for p in path.glob(pattern)
                if p.is_file()
                and p.suffix.lower() in SUFFIXES
                and not p.name.startswith(".")
                and not (inner is not None and p.resolve().is_relative_to(inner))
            )
            if not found:
                where = f"{item} or its subfolders" if recursive else item
                raise InputError(f"no icon files (SVG, SVGZ, PNG, JPEG, GIF, BMP, WebP, TIFF, ICO, ICNS) in {where}")
            tasks.extend(Task(str(p), p.relative_to(path).with_suffix("").as_posix()) for p in found)
        elif path.is_file():
            tasks.append(Task(str(path), path.with_suffix("").name))
        elif item == "-":
            raise InputError("batch reads files and folders, not stdin (use 'semlayer decompose -')")
        else:
            raise InputError(f"no such file or folder: {item}")
    seen: dict[str, str] = {}
    for t in tasks:
        key = t.name.lower()  # case-insensitive file systems would clash too
        if key in seen:
            raise InputError(f"{seen[key]} and {t.source} would both write {t.name}.svg; rename one")
        seen[key] = t.source
    return tasks


def output_paths(task: Task, outputs: Outputs) -> list[Path]:
    base = Path(outputs.folder) / task.name
    paths = [base.with_name(base.name + ".svg")]
    if outputs.json:
        paths.append(base.with_name(base.name + ".json"))
    if outputs.preview:
        paths.append(base.with_name(base.name + ".png"))
    return paths


def check_outputs(tasks: list[Task], outputs: Outputs) -> None:
    """Refuse, before any work, an output that would overwrite an input."""
    sources = {}
    for t in tasks:
        try:
            sources[Path(t.source).resolve()] = t.source
        except OSError:
            continue
    folder = Path(outputs.folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"output {outputs.folder} exists and is not a folder")
    summary = (folder / SUMMARY).resolve()
    if summary in sources:
        raise InputError(f"refusing to overwrite the input file {sources[summary]}")
    for t in tasks:
        for p in output_paths(t, outputs):
            resolved = p.resolve()
            if resolved in sources:
                raise InputError(f"refusing to overwrite the input file {sources[resolved]} (choose another output folder)")


def fidelity(icon) -> float:
    """IoU of the ink of the rendered layered output and of the input's silhouette."""
    from semlayer.pipeline import ink_fidelity

    return ink_fidelity(icon.drawing, icon.layers)


@contextmanager
def time_limit(seconds: float | None):
    """Raise :class:`TimeLimitExceeded` in this (main) thread once ``seconds`` have passed
    (``SIGALRM``: it arrives between two Python steps, so a long call into a native library
    is stopped once it returns; the order's HiGHS stops itself after 20 s)."""
    if seconds is None:
        yield
        return
    import threading

    if threading.current_thread() is not threading.main_thread():
        raise InputError("--timeout works in the main thread only (it uses SIGALRM)")

    def expired(signum, frame):
        raise TimeLimitExceeded(seconds)

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


_WARM_SVG = (
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 64 64"><g fill="#fff" stroke="#000" stroke-width="2">'
    b'<circle cx="24" cy="32" r="14"/><rect x="30" y="18" width="24" height="28"/></g></svg>'
)
_warmed = False


def _warm_up(outputs: Outputs, config: PipelineConfig) -> None:
    """Once per process, before the first icon's clock starts: every module the pipeline
    imports on first use, loaded by decomposing a small SVG and a small PNG. A time limit
    that went off inside an import would leave a half-made module behind (``NameError``
    in every later icon: seen with scipy's lazy ``ndimage``), and the first icon's time
    would include the imports."""
    global _warmed
    if _warmed:
        return
    _warmed = True
    import importlib
    import io

    for name in ("scipy.ndimage", "scipy.optimize", "scipy.sparse.csgraph", "scipy.spatial", "skimage.measure",
                 "skimage.morphology", "PIL.Image"):
        importlib.import_module(name)
    from PIL import Image, ImageDraw

    from semlayer.pipeline import decompose

    bitmap = Image.new("L", (64, 64), 255)
    ImageDraw.Draw(bitmap).ellipse((8, 8, 44, 44), outline=0, width=3)
    png = io.BytesIO()
    bitmap.save(png, format="PNG")
    for source in (_WARM_SVG, png.getvalue()):
        try:
            icon = decompose(source, config=config)
            icon.to_svg()
            if outputs.json:
                icon.to_report()
            if outputs.preview:
                from semlayer.preview import preview_png

                preview_png(icon)
            fidelity(icon)
        except Exception:  # noqa: BLE001 - a warm-up only; the icons report their own errors
            pass


def run_one(task: Task, outputs: Outputs, config: PipelineConfig, timeout: float | None = None) -> dict:
    """Decompose one icon and write its outputs (each atomically, all computed first).
    Never raises for a bad icon: the result's ``status`` says what happened. ``timeout``:
    seconds the icon may take before it is given up (``status`` "timed out"; the outputs
    are written after the clock stops, so none is left half written)."""
    from semlayer.io.atomic import write_all_atomic
    from semlayer.pipeline import decompose

    if timeout is not None:
        _warm_up(outputs, config)
    result: dict = {"input": task.source, "output": f"{task.name}.svg"}
    start = time.perf_counter()
    try:
        try:
            with time_limit(timeout):
                icon = decompose(task.source, config=config)
                svg = icon.to_svg()
                files = [svg]
                if outputs.json:
                    files.append(json.dumps(icon.to_report(), indent=2) + "\n")
                if outputs.preview:
                    from semlayer.preview import preview_png

                    files.append(preview_png(icon))
                score = fidelity(icon)
        except TimeLimitExceeded:
            result.update(status="timed out", message=f"stopped after {timeout:g} s (--timeout)")
            return result
        paths = output_paths(task, outputs)
        make_folder(paths[0].parent)
        write_all_atomic(list(zip(paths, files)))
    except (InputError, SemlayerError) as exc:
        result.update(status="bad input", message=str(exc))
        return result
    except MemoryError:
        result.update(status="error", message="out of memory")
        return result
    except Exception as exc:  # noqa: BLE001 - reported per icon, the batch goes on
        if os.environ.get("SEMLAYER_DEBUG"):
            raise
        result.update(status="error", message=f"{type(exc).__name__}: {exc}")
        return result
    result.update(
        status="ok",
        parts=len(icon.layers),
        seconds=round(time.perf_counter() - start, 4),
        fidelity=round(score, 4),
        warnings=list(icon.warnings),
    )
    return result


def _run_task(args: tuple[Task, Outputs, PipelineConfig, float | None]) -> dict:
    return run_one(*args)


def _earlier_items(done: list[Task], outputs: Outputs) -> list[dict]:
    """Summary items of icons a resumed run leaves out: the earlier run's, where its
    summary has them, else a bare ``exists`` item."""
    old: dict[str, dict] = {}
    try:
        with open(Path(outputs.folder) / SUMMARY, encoding="utf-8") as fh:
            for item in json.load(fh).get("items", []):
                old[item["output"]] = item
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    items = []
    for t in done:
        item = old.get(f"{t.name}.svg")
        items.append(item if item is not None else {"input": t.source, "output": f"{t.name}.svg", "status": "exists"})
    return items


def summarize(results: list[dict], skipped: int, wall: float) -> dict:
    """``results``: every icon's item (those of a resumed run's earlier icons first);
    ``skipped``: how many of them this run left out."""
    ok = [r for r in results if r["status"] == "ok"]
    scores = [r["fidelity"] for r in ok if "fidelity" in r]
    return {
        "icons": len(results),
        "ok": len(ok),
        "bad_input": sum(r["status"] == "bad input" for r in results),
        "errors": sum(r["status"] == "error" for r in results),
        "timed_out": sum(r["status"] == "timed out" for r in results),
        "skipped_existing": skipped,
        "fidelity_mean": round(statistics.fmean(scores), 4) if scores else None,
        "fidelity_min": min(scores) if scores else None,
        "low_fidelity": [r["output"] for r in ok if r.get("fidelity", 1.0) < LOW_FIDELITY],
        "seconds_median": round(statistics.median(r["seconds"] for r in ok if "seconds" in r), 4) if scores else None,
        "wall_seconds": round(wall, 2),
        "items": results,
    }


def run_batch(
    inputs: list[str],
    outputs: Outputs,
    config: PipelineConfig,
    *,
    jobs: int = 1,
    recursive: bool = False,
    skip_existing: bool = False,
    quiet: bool = False,
    progress=None,
    timeout: float | None = None,
) -> int:
    """Decompose every icon of ``inputs`` into ``outputs.folder``; returns the exit code."""
    from semlayer.io.atomic import write_atomic

    if jobs < 0:
        raise InputError("--jobs must be 0 (one per core) or more")
    if timeout is not None and not hasattr(signal, "setitimer"):
        raise InputError("--timeout needs SIGALRM, which this system (Windows) does not have")
    # An unknown backend, or an option its backend does not take, is reported once,
    # before any output is made.
    from semlayer.pipeline import check_backends

    check_backends(config)
    tasks = collect(inputs, recursive=recursive, exclude=outputs.folder)
    check_outputs(tasks, outputs)
    make_folder(outputs.folder)
    earlier: list[dict] = []
    if skip_existing:
        todo = [t for t in tasks if not all(p.exists() for p in output_paths(t, outputs))]
        earlier = _earlier_items([t for t in tasks if t not in todo], outputs)
        tasks = todo
    skipped = len(earlier)
    if jobs <= 0:
        jobs = os.cpu_count() or 1
    start = time.perf_counter()
    results: list[dict] = []
    work = [(t, outputs, config, timeout) for t in tasks]
    if jobs > 1 and len(work) > 1:
        results = _run_pooled(work, min(jobs, len(work)), lambda r: _report(r, quiet, progress))
    else:
        for w in work:
            r = _run_task(w)
            results.append(r)
            _report(r, quiet, progress)
    summary = summarize(earlier + results, skipped, time.perf_counter() - start)
    write_atomic(Path(outputs.folder) / SUMMARY, json.dumps(summary, indent=2) + "\n")
    bad = sum(r["status"] == "bad input" for r in results)
    errors = sum(r["status"] == "error" for r in results)
    late = sum(r["status"] == "timed out" for r in results)
    line = (
        f"semlayer: {len(results) - bad - errors - late} of {len(results)} icons decomposed into {outputs.folder}"
        + (f", {bad} bad input" if bad else "")
        + (f", {late} over the time limit" if late else "")
        + (f", {errors} internal errors" if errors else "")
        + (f", {skipped} already done" if skipped else "")
        + (f"; {len(summary['low_fidelity'])} below {LOW_FIDELITY:.0%} fidelity" if summary["low_fidelity"] else "")
        + f" (see {Path(outputs.folder) / SUMMARY})"
    )
    print(line, file=sys.stderr)
    if errors:
        return 1
    return 2 if bad or late else 0


WORKER_DIED = (
    "the worker process died while decomposing it (a crash in a native library, "
    "or killed for lack of memory); the other icons went on"
)


def _run_pooled(work: list, jobs: int, report) -> list[dict]:
    """Every task of ``work`` in ``jobs`` processes, a worker's death costing only its icon
    (:func:`semlayer.parallel.run_isolated`)."""
    from semlayer.parallel import run_isolated

    def died(args) -> dict:
        task = args[0]
        return {"input": task.source, "output": f"{task.name}.svg", "status": "error", "message": WORKER_DIED}

    return run_isolated(_run_task, work, jobs, died=died, report=report)


def _report(result: dict, quiet: bool, progress) -> None:
    if progress is not None:
        progress(result)
    if result["status"] != "ok":
        message = result["message"]
        if result["input"] not in message:
            message = f"{result['input']}: {message}"
        print(f"semlayer: error: {message}", file=sys.stderr)
    elif not quiet:
        for w in result.get("warnings", ()):
            print(f"semlayer: warning: {result['input']}: {w}", file=sys.stderr)
