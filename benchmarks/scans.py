"""Icons as a scan or a photo would give them: uneven light, grey ink, noise, blur, JPEG.

Run: ``python benchmarks/scans.py ICONS_JSON [--limit N] [--seed S] [--jobs J] [--px PX]
[--light L] [--ink LO HI] [--noise N] [--dust D] [--dust-px S] [--blur B] [--quality Q]
[--worst K]``,
for example on Iconify's lucide set, fetched with ``semlayer data fetch --sets lucide --cache
cache/smoke``::

    python benchmarks/scans.py cache/smoke/lucide/package/icons.json --limit 100

Each icon (``currentColor`` drawn black) is rendered at ``PX`` pixels and turned into a
"scan": the light falls from 1 at the top left corner to ``L`` at the bottom right (a lamp
to one side), the ink reflects from ``LO`` of it on the left to ``HI`` on the right (the
paper all of it), the brightness is light times reflectance, Gaussian noise of ``N`` (in
brightness) is added, ``D`` specks of dust (squares of ``S`` pixels, as dark as the ink
there) are dropped at random places, the whole is blurred by ``B``
pixels and saved as a JPEG of quality ``Q``. Each scan, and the clean PNG of the same icon at
``PX`` pixels, is decomposed. Printed for both: failures, fidelity (IoU of the output's dark
pixels with the SVG's own drawing at 512 px) mean / median, how many icons fall below 0.9,
the stroke width error (mean absolute difference from the icon's declared stroke width, in
per cent), the icons whose output has more parts than the clean PNG's (specks of noise or
shadow read as parts), the icons warned to look unlike line art, and the ``worst`` scans.
The scan's numbers are per icon paired with the clean PNG's, so the gap is what the scan
costs. The icons are drawn at random (``--seed``) from the set; no threshold of the
pipeline was chosen on these scans.
"""

from __future__ import annotations

import argparse
import io
import re
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from library import _png_of as png_of  # noqa: E402  (the clean PNG, as library.py --png makes it)
from library import map_jobs, png_frame, sample_icons  # noqa: E402

NOT_LINE_ART = "does not look like line art"


def scan_of(svg: bytes, view_box, px: int, *, light: float, ink: tuple[float, float], noise: float, blur: float,
            quality: int, seed: int, dust: int = 0, dust_px: int = 2) -> bytes:
    """The icon as a JPEG scan (see the module text)."""
    from PIL import Image, ImageFilter

    from semlayer.stages.rasterize import make_canvas, render_svg

    cov = render_svg(svg, make_canvas(view_box, px))
    h, w = cov.shape
    yy, xx = np.mgrid[0:h, 0:w]
    lamp = 1.0 - (1.0 - light) * (xx / max(w - 1, 1)) * (yy / max(h - 1, 1))
    dark = ink[0] + (ink[1] - ink[0]) * (xx / max(w - 1, 1))
    rng = np.random.default_rng(seed)
    lum = lamp * ((1.0 - cov) + dark * cov) + rng.normal(0.0, noise, cov.shape)
    for y, x in zip(rng.integers(0, max(h - dust_px, 1), dust), rng.integers(0, max(w - dust_px, 1), dust)):
        lum[y:y + dust_px, x:x + dust_px] = (lamp * dark)[y:y + dust_px, x:x + dust_px]
    im = Image.fromarray((np.clip(lum, 0.0, 1.0) * 255).round().astype(np.uint8))
    if blur > 0:
        im = im.filter(ImageFilter.GaussianBlur(blur))
    buf = io.BytesIO()
    im.save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def _declared_width(svg: str) -> float | None:
    found = re.findall(r'stroke-width="([0-9.]+)"', svg)
    return float(found[0]) if found and len(set(found)) == 1 else None


def _run(source: bytes, want: np.ndarray, declared_px: float | None) -> dict:
    from semlayer.errors import InputError
    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import make_canvas, render_svg

    try:
        icon = decompose(source)
    except InputError as exc:
        return {"error": str(exc)[:200]}
    out = render_svg(icon.to_svg().encode(), make_canvas(icon.view_box, 512)) >= 0.5
    union = int((out | want).sum())
    width = icon.stroke_width_user * 512.0 / max(icon.view_box[2], icon.view_box[3])
    return {
        "fidelity": int((out & want).sum()) / union if union else 1.0,
        "parts": len(icon.layers),
        "width_error": abs(width - declared_px) / declared_px if declared_px else None,
        "not_line_art": any(NOT_LINE_ART in w for w in icon.warnings),
    }


def _one(task: tuple) -> dict:
    name, svg, px, options, seed = task
    from semlayer.stages.rasterize import make_canvas, svg_coverage

    view_box = tuple(float(v) for v in svg.split('viewBox="', 1)[1].split('"', 1)[0].split())
    data = svg.replace("currentColor", "#000").encode()
    want = svg_coverage(data, make_canvas(png_frame(view_box, px), 512))[0] >= 0.5
    declared = _declared_width(svg)
    declared_px = declared * 512.0 / max(view_box[2], view_box[3]) if declared else None
    clean = _run(png_of(data, view_box, px), want, declared_px)
    scan = _run(scan_of(data, view_box, px, seed=seed, **options), want, declared_px)
    return {"name": name, "clean": clean, "scan": scan}


def _summary(rows: list[dict], key: str) -> str:
    ok = [r[key] for r in rows if "fidelity" in r[key]]
    failed = len(rows) - len(ok)
    if not ok:
        return f"{key}: {len(rows)} icons, {failed} failed"
    fid = [r["fidelity"] for r in ok]
    errs = [r["width_error"] for r in ok if r["width_error"] is not None]
    werr = f"{100 * statistics.fmean(errs):.2f} %" if errs else "n/a"
    return (
        f"{key}: {len(rows)} icons, {failed} failed; fidelity mean {statistics.fmean(fid):.4f}, median "
        f"{statistics.median(fid):.4f}, below 0.9: {sum(f < 0.9 for f in fid)}; stroke width error {werr} "
        f"({len(errs)} icons with one declared width); warned not line art: {sum(r['not_line_art'] for r in ok)}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("icons_json", help="an Iconify icons.json")
    ap.add_argument("--limit", type=int, default=100, help="a random sample of this many icons (0: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--px", type=int, default=256, help="size of the scan and of the clean PNG")
    ap.add_argument("--light", type=float, default=0.6, help="paper brightness at the darkest corner")
    ap.add_argument("--ink", type=float, nargs=2, default=(0.2, 0.45), metavar=("LO", "HI"))
    ap.add_argument("--noise", type=float, default=0.03)
    ap.add_argument("--dust", type=int, default=0, help="specks of dust per scan")
    ap.add_argument("--dust-px", type=int, default=2, help="side of a speck of dust, in pixels of the scan")
    ap.add_argument("--blur", type=float, default=0.8)
    ap.add_argument("--quality", type=int, default=60)
    ap.add_argument("--worst", type=int, default=5)
    args = ap.parse_args(argv)
    options = {"light": args.light, "ink": tuple(args.ink), "noise": args.noise, "blur": args.blur,
               "quality": args.quality, "dust": args.dust, "dust_px": args.dust_px}
    icons = sample_icons(args.icons_json, args.limit, args.seed)
    tasks = [(name, svg, args.px, options, args.seed * 100003 + k) for k, (name, svg) in enumerate(icons)]
    rows = map_jobs(_one, tasks, args.jobs, chunksize=2)
    print(_summary(rows, "clean"))
    print(_summary(rows, "scan"))
    both = [r for r in rows if "fidelity" in r["clean"] and "fidelity" in r["scan"]]
    more = [r for r in both if r["scan"]["parts"] > r["clean"]["parts"]]
    print(f"scan has more parts than the clean PNG: {len(more)} of {len(both)} icons "
          f"({sum(r['scan']['parts'] - r['clean']['parts'] for r in more)} parts more in all)")
    for r in rows:
        for key in ("clean", "scan"):
            if "error" in r[key]:
                print(f"failed ({key}): {r['name']}: {r[key]['error']}")
    for r in sorted(both, key=lambda r: r["scan"]["fidelity"])[: args.worst]:
        print(f"worst scan: {r['name']} fidelity {r['scan']['fidelity']:.3f} (clean {r['clean']['fidelity']:.3f}), "
              f"{r['scan']['parts']} parts (clean {r['clean']['parts']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
