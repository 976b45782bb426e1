"""The renderers that draw where skia-python cannot load (no system OpenGL), against skia."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from semlayer import raster
from semlayer.errors import InputError
from tests.conftest import skia_or_skip

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def fallback(monkeypatch):
    monkeypatch.setenv("SEMLAYER_RENDERER", "fallback")


def _skia_fill(rings, size, evenodd):
    skia = skia_or_skip()

    h, w = size
    surface = skia.Surface(w, h)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorBLACK)
    path = skia.Path()
    for ring in rings:
        path.addPoly([skia.Point(float(x), float(y)) for x, y in ring], True)
    path.setFillType(skia.PathFillType.kEvenOdd if evenodd else skia.PathFillType.kWinding)
    canvas.drawPath(path, skia.Paint(AntiAlias=False, Color=skia.ColorWHITE))
    return surface.makeImageSnapshot().toarray()[..., 0] > 127


def test_a_square_is_filled_pixel_for_pixel_by_its_centres():
    square = np.array([[10.0, 10.0], [30.0, 10.0], [30.0, 30.0], [10.0, 30.0]])
    mask = raster.fill_rings_numpy([square], (0, 0), (40, 40), False)
    expected = np.zeros((40, 40), bool)
    expected[10:30, 10:30] = True
    assert np.array_equal(mask, expected)
    # Moved by the origin: the same square on a grid whose first pixel is (5, 8).
    moved = raster.fill_rings_numpy([square], (5, 8), (40, 40), False)
    assert np.array_equal(moved[2:22, 5:25], np.ones((20, 20), bool)) and moved.sum() == 400


def test_nonzero_and_evenodd_differ_where_two_rings_wind_the_same_way():
    outer = np.array([[4.0, 4.0], [36.0, 4.0], [36.0, 36.0], [4.0, 36.0]])
    inner = np.array([[12.0, 12.0], [28.0, 12.0], [28.0, 28.0], [12.0, 28.0]])  # same direction
    nonzero = raster.fill_rings_numpy([outer, inner], (0, 0), (40, 40), False)
    evenodd = raster.fill_rings_numpy([outer, inner], (0, 0), (40, 40), True)
    assert nonzero[20, 20] and not evenodd[20, 20] and nonzero[6, 6] and evenodd[6, 6]
    reverse = raster.fill_rings_numpy([outer, inner[::-1]], (0, 0), (40, 40), False)
    assert not reverse[20, 20]  # a hole wound the other way


def test_filled_polygons_agree_with_skias_aliased_fill():
    rng = np.random.default_rng(3)
    differ = total = 0
    for _ in range(100):
        n = int(rng.integers(3, 12))
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        radii = rng.uniform(5, 28, n)
        ring = np.column_stack([32 + radii * np.cos(angles), 32 + radii * np.sin(angles)])
        for evenodd in (False, True):
            ours = raster.fill_rings_numpy([ring], (0, 0), (64, 64), evenodd)
            theirs = _skia_fill([ring], (64, 64), evenodd)
            differ += int(np.count_nonzero(ours != theirs))
            total += int(theirs.sum())
    assert differ <= 0.005 * total


def test_a_stroked_curve_covers_what_skias_stroke_covers(fallback, monkeypatch):
    from semlayer.backends.vectorize import stroked_mask

    skia_or_skip()

    rng = np.random.default_rng(4)
    box = (slice(0, 64), slice(0, 64))
    inter = union = 0
    for _ in range(60):
        m = int(rng.integers(1, 4))
        pts = rng.uniform(5, 55, (3 * m + 1, 2))
        chain = np.array([pts[3 * i : 3 * i + 4] for i in range(m)])
        width = float(rng.uniform(2, 12))
        ours = stroked_mask([chain], np.zeros(2), box, width)
        monkeypatch.setenv("SEMLAYER_RENDERER", "skia")
        theirs = stroked_mask([chain], np.zeros(2), box, width)
        monkeypatch.setenv("SEMLAYER_RENDERER", "fallback")
        inter += int((ours & theirs).sum())
        union += int((ours | theirs).sum())
    assert inter / union >= 0.95
    # Round caps: a dot's stroke is a disc of the stroke's width.
    dot = np.array([[[20.0, 20.0], [20.0, 20.0], [20.0, 20.0], [20.0, 20.0]]])
    disc = raster.stroked_mask_numpy([dot], np.zeros(2), (40, 40), 10.0)
    assert 70 <= disc.sum() <= 87 and disc[20, 20] and not disc[20, 26]


def test_resvg_draws_a_drawing_as_skia_does(monkeypatch):
    from semlayer.io.read import read_icon
    from semlayer.stages.rasterize import rasterize

    skia_or_skip()

    for name in ("camera.svg", "ball-and-band.svg"):
        source = read_icon(ROOT / "examples" / name)
        monkeypatch.setenv("SEMLAYER_RENDERER", "skia")
        theirs = rasterize(source).coverage
        monkeypatch.setenv("SEMLAYER_RENDERER", "fallback")
        ours = rasterize(source).coverage
        assert ours.shape == theirs.shape and theirs.sum() > 1000
        assert abs(float(ours.sum()) - float(theirs.sum())) <= 0.01 * float(theirs.sum())
        a, b = ours >= 0.5, theirs >= 0.5
        assert (a & b).sum() / (a | b).sum() >= 0.97


def test_an_svg_resvg_cannot_draw_is_an_input_error_not_a_panic(fallback):
    from semlayer.io.read import read_icon
    from semlayer.stages.rasterize import rasterize

    huge = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" d="M12 17v4"/><style>path{stroke-width:1e9}</style></svg>'
    )
    with pytest.raises(InputError):
        rasterize(read_icon(huge))


def test_skia_that_will_not_load_means_the_fallback(monkeypatch):
    monkeypatch.delenv("SEMLAYER_RENDERER", raising=False)
    monkeypatch.setattr(raster, "_skia", raster._UNSET)
    monkeypatch.setitem(sys.modules, "skia", None)  # import skia now raises ImportError
    assert raster.skia_or_none() is None
    monkeypatch.setenv("SEMLAYER_RENDERER", "skia")
    with pytest.raises(ImportError):
        raster.skia_or_none()


BLOCK_SKIA = "import sys; sys.modules['skia'] = None; from semlayer.cli import main; sys.exit(main())"


def test_the_cli_decomposes_and_previews_where_skia_cannot_load(tmp_path):
    """As on a machine without libGL / libEGL: every stage, the report and the preview."""
    from semlayer import decompose

    cases = [(ROOT / "examples" / "ball-and-band.svg", "svg"), (ROOT / "examples" / "camera.svg", "svg")]
    for source, _ in cases:
        out, report, preview = tmp_path / "o.svg", tmp_path / "o.json", tmp_path / "o.png"
        run = subprocess.run(
            [sys.executable, "-c", BLOCK_SKIA, "decompose", str(source), "-o", str(out), "--json", str(report),
             "--preview", str(preview)],
            capture_output=True, text=True, timeout=120,
        )
        assert run.returncode == 0, run.stderr
        assert "Traceback" not in run.stderr
        assert preview.read_bytes().startswith(b"\x89PNG")
        import json

        parts = json.loads(report.read_text())["parts"]
        with_skia = decompose(source)
        # The same parts in the same order, their complete areas within 3 %.
        assert [p["id"] for p in sorted(parts, key=lambda p: p["order"])] == [lay.part.id for lay in with_skia.layers]
        areas = {lay.part.id: lay.part.amodal_area for lay in with_skia.layers}
        for p in parts:
            assert abs(p["complete_area"] - areas[p["id"]]) <= 0.03 * areas[p["id"]]


FAR_LINE = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path fill="none" stroke="#000" stroke-width="2" '
    '{extra}d="M{v} {v}L-{v} -{v}M4 4h16v16H4z"/></svg>'
)


def test_resvg_draws_geometry_within_its_reach_as_it_draws_it_near():
    near = raster.render_svg_rgb_resvg(FAR_LINE.format(v=100, extra="").encode(), 128, 128)
    within = FAR_LINE.format(v="9e4", extra="").encode()  # 1.9e6 px out at 512 px
    assert raster.resvg_reach(within.decode(), 512, 512) <= raster.RESVG_REACH
    assert np.array_equal(raster.render_svg_rgb_resvg(within, 128, 128) < 128, near < 128)
    # transforms carry geometry out: a scaled group is measured after its transform
    scaled = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><g transform="scale(1e6)"><path d="M0 0h1v1z"/></g></svg>'
    assert raster.resvg_reach(scaled, 512, 512) > 1e7
    assert raster.resvg_reach('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><g transform="translate(2 2)">'
                              '<path d="M0 0h1v1z"/></g></svg>', 512, 512) < 1e3


@pytest.mark.parametrize(
    "document",
    [
        FAR_LINE.format(v="1e8", extra='paint-order="stroke" '),  # resvg's panic used to abort the process (134)
        FAR_LINE.format(v="1e9", extra=""),
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><g fill="none" stroke="#000" paint-order="stroke">'
        '<path transform="scale(1e8)" stroke-width="2e-8" d="M-1 -1L1 1"/><path stroke-width="2" d="M4 4h16v16H4z"/></g></svg>',
    ],
)
def test_geometry_beyond_resvgs_reach_goes_to_skia_or_is_refused_in_one_line(tmp_path, document):
    source = tmp_path / "far.svg"
    source.write_text(document)
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("RUST_BACKTRACE", "SEMLAYER_RENDERER")}
    for renderer in ("fallback", "auto"):
        out = tmp_path / f"{renderer}.svg"
        run = subprocess.run(
            [sys.executable, "-m", "semlayer.cli", "decompose", str(source), "-o", str(out), "-q"],
            capture_output=True, text=True, timeout=120, env={**env, "SEMLAYER_RENDERER": renderer, "RUST_BACKTRACE": "1"},
        )
        if renderer == "fallback" or raster.skia_or_none() is None:
            assert run.returncode == 2, run.stderr
            assert run.stderr.count("\n") == 1 and "beyond its reach" in run.stderr and "panicked" not in run.stderr
            assert not out.exists()
        else:  # skia draws it (leaving out paint-order)
            assert run.returncode == 0, run.stderr
            assert out.read_text().count("data-part") >= 1


def test_what_a_panic_prints_is_dropped_and_other_output_passed_on(capfd):
    import os

    with pytest.raises(RuntimeError):
        with raster._panic_output_dropped():
            os.write(2, b"thread panicked at alpha_runs.rs\n")
            raise RuntimeError("panic")
    with raster._panic_output_dropped():
        os.write(2, b"a warning\n")
    assert capfd.readouterr().err == "a warning\n"


def test_without_a_standard_error_the_block_runs_as_it_is(monkeypatch):
    import os

    def no_fd(fd):
        raise OSError("bad file descriptor")

    monkeypatch.setattr(os, "dup", no_fd)
    with pytest.raises(RuntimeError) as raised:
        with raster._panic_output_dropped():
            raise RuntimeError("panic")
    assert raised.value.__context__ is None  # not raised while handling the OSError
    with raster._panic_output_dropped():
        pass
