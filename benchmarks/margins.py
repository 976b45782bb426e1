"""Icons in a wide margin: each benchmark case drawn small within its canvas, scored as the
benchmark scores the case itself.

Run: ``python benchmarks/margins.py CASES_DIR [--factor F] [--inputs svg,png,pngsmall]
[--crop-below X] [--stroke-width W] [--jobs J] [--limit N]``, for example::

    python benchmarks/margins.py benchmarks/dev --factor 3

Each case's input is put in a canvas ``F`` times as wide and as high, the drawing in the
middle cell:

- ``svg``: the SVG's viewBox grown ``F`` times about its centre (the same user units);
- ``png``: the case's bitmap pasted, pixel for pixel, into white ``F`` times its size;
- ``pngsmall``: the same picture shrunk back to the case's size (Lanczos): the drawing at
  ``1 / F`` of its pixels, as a screenshot with an icon in it.

The output keeps the grown canvas's viewBox; the script sets it back to the cell the case
fills and scores the output with :func:`semlayer.bench.score_prediction`, against the
case's ground truth. With ``--factor 1`` the inputs are the cases' own, and the figures are
the benchmark's. ``--crop-below`` sets :attr:`semlayer.config.RasterConfig.crop_below`
(0: read on the whole canvas). Printed per input: cases, then visible mIoU / PQ / fully
visible / partly hidden / CD / order / fidelity, each a mean over the cases that define
it (cases with ``--stroke-width`` only, default 6).
"""

from __future__ import annotations

import argparse
import io
import re
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

METRICS = ("seg_miou", "seg_pq", "full_miou", "occ_miou", "occ_cd", "order_acc", "fidelity")
VIEW_BOX = re.compile(r'viewBox="([^"]+)"')


def grown_input(folder: Path, kind: str, factor: int) -> tuple[bytes, str]:
    """The case's input in a canvas ``factor`` times its size, and the viewBox of the cell
    the case's own canvas fills in the output's user units."""
    if kind == "svg":
        text = (folder / "input.svg").read_text(encoding="utf-8")
        found = VIEW_BOX.search(text)
        x, y, w, h = (float(v) for v in found.group(1).replace(",", " ").split())
        k = (factor - 1) / 2.0
        text = text[: found.start()] + f'viewBox="{x - k * w!r} {y - k * h!r} {factor * w!r} {factor * h!r}"' + text[found.end() :]
        for attr in ("width", "height"):  # the grown viewBox alone sizes the document
            text = re.sub(rf'(<svg\b[^>]*?)\s{attr}="[^"]*"', r"\1", text, count=1)
        return text.encode("utf-8"), f"{x!r} {y!r} {w!r} {h!r}"
    from PIL import Image

    image = Image.open(folder / "input.png").convert("RGB")
    w, h = image.size
    k = (factor - 1) // 2
    page = Image.new("RGB", (factor * w, factor * h), (255, 255, 255))
    page.paste(image, (k * w, k * h))
    x0, y0, cw, ch = float(k * w), float(k * h), float(w), float(h)
    if kind == "pngsmall":
        page = page.resize((w, h), Image.Resampling.LANCZOS)
        x0, y0, cw, ch = x0 / factor, y0 / factor, cw / factor, ch / factor
    elif kind != "png":
        raise ValueError(f"input must be svg, png or pngsmall, got {kind!r}")
    buf = io.BytesIO()
    page.save(buf, format="PNG")
    return buf.getvalue(), f"{x0!r} {y0!r} {cw!r} {ch!r}"


def _one(task: tuple[str, str, int, float]) -> tuple[str, dict]:
    folder, kind, factor, crop_below = task
    from dataclasses import replace

    from semlayer.bench import score_prediction
    from semlayer.config import PipelineConfig
    from semlayer.pipeline import decompose

    folder_path = Path(folder)
    config = PipelineConfig()
    config = replace(config, raster=replace(config.raster, crop_below=crop_below))
    if factor == 1:
        data, cell = (folder_path / f"input.{'svg' if kind == 'svg' else 'png'}").read_bytes(), None
    else:
        data, cell = grown_input(folder_path, kind, factor)
    svg = decompose(data, config=config).to_svg()
    if cell is not None:
        svg = VIEW_BOX.sub(f'viewBox="{cell}"', svg, count=1)
    return kind, score_prediction(svg, folder)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cases_dir")
    ap.add_argument("--factor", type=int, default=3, help="canvas F times the case's (odd or even; 1: the cases)")
    ap.add_argument("--inputs", default="svg,png,pngsmall")
    ap.add_argument("--crop-below", type=float, default=None, help="RasterConfig.crop_below (default: the pipeline's)")
    ap.add_argument("--stroke-width", type=float, default=6.0, help="cases with this stroke width (0: all)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--limit", type=int, default=0)
    args = ap.parse_args(argv)
    from semlayer.config import RasterConfig
    from semlayer.data.cases import find_cases

    crop_below = RasterConfig().crop_below if args.crop_below is None else args.crop_below
    kinds = [k for k in args.inputs.split(",") if k]
    cases = find_cases(args.cases_dir)
    if args.stroke_width:
        import json

        cases = [c for c in cases if json.loads((Path(c) / "meta.json").read_text()).get("stroke_width") == args.stroke_width]
    if args.limit:
        cases = cases[: args.limit]
    if args.factor < 1 or not cases:
        print("margins: no cases (or a factor below 1)", file=sys.stderr)
        return 2
    tasks = [(str(c), k, args.factor, crop_below) for c in cases for k in kinds]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(_one, tasks, chunksize=1))
    else:
        rows = [_one(t) for t in tasks]
    print(f"factor {args.factor}, crop_below {crop_below:g}: visible / PQ / fully visible / partly hidden / CD / order / fidelity")
    for kind in kinds:
        scores = [r for k, r in rows if k == kind]
        means = []
        for key in METRICS:
            vals = [r[key] for r in scores if r.get(key) is not None]
            scale = 1.0 if key == "occ_cd" else 100.0
            means.append(f"{scale * statistics.fmean(vals):.2f}" if vals else "-")
        print(f"{kind}: {len(scores)} cases, " + " / ".join(means))
    return 0


if __name__ == "__main__":
    sys.exit(main())
