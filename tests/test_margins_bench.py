"""``benchmarks/margins.py``: dev cases drawn small in a wide canvas, read round their ink."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _visible(out: str, kind: str) -> float:
    return float(re.search(rf"^{kind}: 3 cases, ([0-9.]+) /", out, re.M).group(1))


def test_small_drawings_score_near_the_cases_own_figures_read_round_their_ink(benchmark_script, capsys):
    mod = benchmark_script("margins")
    args = [str(ROOT / "benchmarks" / "dev"), "--factor", "4", "--inputs", "svg,pngsmall", "--limit", "3", "--jobs", "1"]
    assert mod.main(args + ["--crop-below", "0"]) == 0
    whole = capsys.readouterr().out
    assert mod.main(args) == 0
    crop = capsys.readouterr().out
    assert "crop_below 0.6" in crop and "crop_below 0:" in whole
    for kind in ("svg", "pngsmall"):
        assert _visible(crop, kind) > _visible(whole, kind)
    assert _visible(crop, "pngsmall") > 90.0  # the icon at 128 px of a 512 px picture
    assert _visible(whole, "pngsmall") < 80.0


def test_the_grown_inputs_hold_the_case_in_their_middle_cell(benchmark_script):
    import io

    import numpy as np
    from PIL import Image

    mod = benchmark_script("margins")
    case = sorted(p for p in (ROOT / "benchmarks" / "dev").iterdir() if (p / "gt.svg").exists())[0]
    svg, cell = mod.grown_input(case, "svg", 3)
    x, y, w, h = (float(v) for v in cell.split())
    assert f'viewBox="{x - w!r} {y - h!r} {3 * w!r} {3 * h!r}"'.encode() in svg
    png, cell = mod.grown_input(case, "png", 3)
    page = np.asarray(Image.open(io.BytesIO(png)).convert("L"))
    own = np.asarray(Image.open(case / "input.png").convert("L"))
    assert page.shape == (3 * own.shape[0], 3 * own.shape[1]) and cell == f"{float(own.shape[1])!r} {float(own.shape[0])!r} {float(own.shape[1])!r} {float(own.shape[0])!r}"
    assert (page[own.shape[0] : 2 * own.shape[0], own.shape[1] : 2 * own.shape[1]] == own).all()
