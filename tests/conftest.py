"""Shared fixtures: tiny icons built in code, and helpers to render them."""

from __future__ import annotations

import numpy as np
import pytest

from semlayer.config import RasterConfig
from semlayer.io.read import read_icon
from semlayer.stages.rasterize import rasterize
from semlayer.types import Drawing


def skia_or_skip():
    """skia-python, for the tests that compare with it or draw their fixtures with its API:
    where it cannot load (no system OpenGL, ``python:3.11-slim``) they are skipped, and the
    rest of the suite runs on the fallback renderers (``semlayer.raster``)."""
    try:
        import skia
    except ImportError as exc:
        pytest.skip(f"skia cannot load here ({exc})", allow_module_level=True)
    return skia


def skia_draws() -> bool:
    """Whether the pipeline draws with skia here (it loads, and ``SEMLAYER_RENDERER`` does
    not ask for the fallback)."""
    from semlayer import raster

    try:
        return raster.skia_or_none() is not None
    except ImportError:
        return False


skia_drawn = pytest.mark.skipif(
    not skia_draws(),
    reason="the fixture's answer is read off skia's drawing of it; resvg's anti-aliased edges "
    "tip it (docs/measurements.md, 'Without skia')",
)
"""For the few hand-built fixtures whose outcome sits on an edge that the renderer decides
(for one, the circle half behind a square: its T-junction votes are 1.47 against 0.94 drawn by skia,
2.0 against 1.74 drawn by resvg, and the tie-break then puts the circle on top)."""


def svg_string(*elements: str, view_box: str = "0 0 512 512", attrs: str = "") -> bytes:
    """An SVG document with the given elements (line-art defaults: white fill, black stroke)."""
    body = "\n".join(elements)
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{view_box}" {attrs}>'
        f'<g fill="#fff" stroke="#000" stroke-width="6" stroke-linejoin="round" stroke-linecap="round">'
        f"{body}</g></svg>"
    ).encode()


def drawing_of(*elements: str, **kw) -> Drawing:
    """The drawing of hand-built elements on the whole 512 px canvas (their truths, as
    :func:`painted_mask` draws them, are in its pixels: no crop to the ink)."""
    return rasterize(read_icon(svg_string(*elements, **kw)), config=RasterConfig(crop_below=0.0))


def painted_mask(element: str, shape=(512, 512), stroke_width: float = 6.0) -> np.ndarray:
    """The painted region (fill plus stroke) of one element, thresholded at half coverage."""
    from semlayer.stages.rasterize import make_canvas, render_svg

    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">'
        f'<g fill="#000" stroke="#000" stroke-width="{stroke_width}" stroke-linejoin="round" stroke-linecap="round">{element}</g></svg>'
    ).encode()
    return render_svg(svg, make_canvas((0, 0, 512, 512), 512)) >= 0.5


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 1.0


@pytest.fixture
def circle_behind_square() -> tuple[Drawing, str, str]:
    circle = '<circle cx="200" cy="256" r="110"/>'
    square = '<rect x="250" y="130" width="200" height="250"/>'
    return drawing_of(circle, square), circle, square


@pytest.fixture
def benchmark_script():
    """A loader of the scripts under ``benchmarks/`` as modules: ``benchmark_script("name")``."""
    import importlib.util
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "benchmarks"

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, root / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules.setdefault(name, mod)  # dataclasses look their module up
        spec.loader.exec_module(mod)
        return mod

    return load


def iconify_set(folder, bodies: dict[str, str], size: int = 24):
    """An Iconify ``icons.json`` in ``folder`` holding ``bodies`` (name -> SVG body) on a
    ``size``-unit square; returns its path."""
    import json
    from pathlib import Path

    path = Path(folder) / "icons.json"
    path.write_text(json.dumps({"width": size, "height": size, "icons": {k: {"body": v} for k, v in bodies.items()}}))
    return path


def bitmap_of(svg: bytes, px: int = 256, view_box=(0.0, 0.0, 24.0, 24.0)) -> bytes:
    """``svg`` rendered to a grey PNG of ``px`` pixels on the view box's long side."""
    import io

    from PIL import Image

    from semlayer.stages.rasterize import make_canvas, render_svg

    buf = io.BytesIO()
    cov = render_svg(svg, make_canvas(view_box, px))
    Image.fromarray((255 - 255 * cov).round().astype(np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def bitmap_decomposed(svg: bytes, px: int = 256, view_box=(0.0, 0.0, 24.0, 24.0)):
    """``svg`` rendered to a grey PNG of ``px`` pixels and decomposed: ``(icon, drawn, ink)``,
    the output's and the icon's own ink at 512 px (bool; the output in the PNG's frame)."""
    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import make_canvas, render_svg

    icon = decompose(bitmap_of(svg, px, view_box))
    drawn = render_svg(icon.to_svg().encode(), make_canvas(icon.view_box, 512)) >= 0.5
    ink = render_svg(svg, make_canvas(view_box, 512)) >= 0.5
    return icon, drawn, ink


def load_benchmark(name: str):
    """The module of ``benchmarks/<name>.py`` (the folder is not a package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def full_disk_for(monkeypatch, name: str) -> None:
    """Make the temporary file of the atomic write of a file called ``name`` fail as on a
    full disk (the other writes go through)."""
    import tempfile

    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        if kwargs.get("prefix", "").startswith(f".{name}."):
            raise OSError(28, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
