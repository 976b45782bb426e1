"""A whole icon library through the default pipeline: failures, fidelity and time, no ground truth.

Run: ``python benchmarks/library.py ICONS_JSON [--limit N] [--seed S] [--jobs J] [--worst K]
[--png PX]``,
for example on Iconify's lucide set (stroked, 24-unit icons), fetched with
``semlayer data fetch --sets lucide --cache cache/smoke``::

    python benchmarks/library.py cache/smoke/lucide/package/icons.json --limit 200

Each icon (``currentColor`` drawn black) is decomposed from its SVG bytes, the layered output
is rendered on the same canvas (against the icon's drawing once its animations, if any, end), and fidelity is the IoU of the two renderings' dark pixels
(coverage >= 0.5). With ``--png PX`` each icon is first rendered to a PNG of ``PX`` pixels
and that bitmap is decomposed; fidelity still compares with the SVG's own drawing. Printed: icons, failures (with their messages), fidelity mean / median
and how many icons fall below 0.9 and 0.95, median seconds per icon (``jobs`` processes),
and the ``worst`` icons by fidelity.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor


def _png_of(data: bytes, view_box: tuple[float, float, float, float], size: int) -> bytes:
    """The icon rendered to a grey PNG of ``size`` pixels on its long side."""
    import io

    import numpy as np
    from PIL import Image

    from semlayer.stages.rasterize import make_canvas, render_svg

    cov = render_svg(data, make_canvas(view_box, size))
    buf = io.BytesIO()
    Image.fromarray((255 - 255 * cov).round().astype(np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def png_frame(view_box: tuple[float, float, float, float], size: int) -> tuple[float, float, float, float]:
    """The user-unit frame that :func:`_png_of`'s whole pixels span: a little more than the
    view box where its sides are not in whole proportion (20 x 21 units at 173 px are 165 x
    173 pixels, 164.8 in proportion). Compared with a PNG input's output, the icon is drawn
    in that frame, as the PNG holds it."""
    from semlayer.stages.rasterize import make_canvas

    grid = make_canvas(view_box, size)
    return (view_box[0], view_box[1], grid.width * grid.scale, grid.height * grid.scale)


def _settled(data: bytes, view_box: tuple[float, float, float, float]) -> bytes:
    """``data`` with its SMIL animations applied as they end (unchanged without any, or
    where they end on an empty drawing; where the document draws nothing either, the
    frame the reader picks)."""
    if b"<animate" not in data and b"<set" not in data:
        return data
    import xml.etree.ElementTree as ET

    from semlayer.io.smil import settle_animations
    from semlayer.io.svg_safe import SVG_NS
    from semlayer.stages.rasterize import make_canvas, render_svg

    ET.register_namespace("", SVG_NS)
    root = ET.fromstring(data)
    settle_animations(root, [])
    settled = ET.tostring(root)
    if (render_svg(settled, make_canvas(view_box, 512)) >= 0.5).any():
        return settled
    if (render_svg(data, make_canvas(view_box, 512)) >= 0.5).any():
        return data
    # Neither the end nor the document draws anything: the reader's frame.
    from semlayer.io.read import _busiest_frame
    from semlayer.io.svg_safe import to_bytes

    frame = _busiest_frame(data, view_box, 512)
    return data if frame is None else to_bytes(frame[0])


def _one(task: tuple) -> dict:
    name, svg = task[:2]
    png = task[2] if len(task) > 2 else 0
    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import make_canvas, render_svg, svg_coverage

    data = svg.encode()
    # The icon as it is displayed: currentColor black, and animations as they end (the
    # reader settles them so; a static render of the document alone may draw nothing).
    view_box = tuple(float(v) for v in svg.split('viewBox="', 1)[1].split('"', 1)[0].split())
    black = _settled(data.replace(b"currentColor", b"#000"), view_box)
    source = _png_of(black, view_box, png) if png else data
    start = time.perf_counter()
    try:
        icon = decompose(source)
    except Exception as exc:  # reported, not hidden
        return {"name": name, "error": f"{type(exc).__name__}: {exc}"[:300]}
    seconds = time.perf_counter() - start
    # The output against the icon's own drawing at 512 px (a PNG's output is in its pixel
    # units: its canvas is fitted to the same square).
    out = render_svg(icon.to_svg().encode(), make_canvas(icon.view_box, 512)) >= 0.5
    frame = png_frame(view_box, png) if png else view_box
    want = svg_coverage(black, make_canvas(frame, 512))[0] >= 0.5  # coloured icons as the reader reads them
    if out.shape != want.shape:
        return {"name": name, "error": f"output canvas {out.shape} against {want.shape}"}
    union = int((out | want).sum())
    fidelity = int((out & want).sum()) / union if union else 1.0
    filled = sum(layer.path.filled for layer in icon.layers)
    return {"name": name, "fidelity": fidelity, "parts": len(icon.layers), "filled": filled, "seconds": seconds}


def sample_icons(icons_json: str, limit: int, seed: int) -> list[tuple[str, str]]:
    """``(name, svg)`` of a random sample of ``limit`` icons of an Iconify ``icons.json``
    (all of them for 0), sorted by name: each icon's body in an SVG document of its view box."""
    data = json.load(open(icons_json, encoding="utf-8"))
    width, height = data.get("width", 16), data.get("height", 16)
    left, top = data.get("left", 0), data.get("top", 0)
    names = sorted(data["icons"])
    if limit:
        random.Random(seed).shuffle(names)
        names = sorted(names[:limit])
    out = []
    for name in names:
        icon = data["icons"][name]
        view = f'{icon.get("left", left)} {icon.get("top", top)} {icon.get("width", width)} {icon.get("height", height)}'
        # Iconify's bodies use xlink:href without declaring it (its renderer adds the
        # declaration, as the data sources' documents do).
        out.append((
            name,
            f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
            f'viewBox="{view}">{icon["body"]}</svg>',
        ))
    return out


def map_jobs(fn, tasks: list, jobs: int, *, chunksize: int) -> list:
    """``[fn(t) for t in tasks]``, in ``jobs`` processes when that is more than one."""
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as ex:
            return list(ex.map(fn, tasks, chunksize=chunksize))
    return [fn(t) for t in tasks]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("icons_json", help="an Iconify icons.json")
    ap.add_argument("--limit", type=int, default=0, help="a random sample of this many icons (0: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--worst", type=int, default=10)
    ap.add_argument("--png", type=int, default=0, metavar="PX", help="feed each icon as a PNG of this size (0: the SVG)")
    args = ap.parse_args(argv)
    tasks = [(name, svg, args.png) for name, svg in sample_icons(args.icons_json, args.limit, args.seed)]
    rows = map_jobs(_one, tasks, args.jobs, chunksize=4)
    ok = [r for r in rows if "fidelity" in r]
    failed = [r for r in rows if "error" in r]
    fid = [r["fidelity"] for r in ok]
    print(
        f"{len(rows)} icons, {len(failed)} failed; fidelity mean {statistics.fmean(fid):.4f}, median "
        f"{statistics.median(fid):.4f}, below 0.9: {sum(f < 0.9 for f in fid)}, below 0.95: "
        f"{sum(f < 0.95 for f in fid)}; median {statistics.median(r['seconds'] for r in ok):.3f} s per icon"
        if ok else f"{len(rows)} icons, {len(failed)} failed"
    )
    if ok:
        # Layers drawn by their filled ink outline (all-ink parts, solid glyphs) against those
        # drawn as the output contract's white fill and black stroke, which a user restyles.
        parts = sum(r["parts"] for r in ok)
        filled = sum(r["filled"] for r in ok)
        print(f"{parts} layers, {filled} ({100 * filled / max(parts, 1):.1f} %) drawn by their filled ink outline")
    for r in failed:
        print(f"failed: {r['name']}: {r['error']}")
    for r in sorted(ok, key=lambda r: r["fidelity"])[: args.worst]:
        print(f"worst: {r['name']} fidelity {r['fidelity']:.3f}, {r['parts']} parts")
    return 0


if __name__ == "__main__":
    sys.exit(main())
