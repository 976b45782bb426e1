"""The preview sheet: its panels, and the part ids written on the segmentation."""

import io

import numpy as np
from PIL import Image

from semlayer.preview import _label_spot, preview_png
from tests.conftest import skia_or_skip


def test_a_label_sits_in_the_middle_of_a_band_and_in_a_ring():
    band = np.zeros((100, 100), bool)
    band[10:90, 40:60] = True
    x, y, r = _label_spot(band)
    assert band[int(y), int(x)]
    assert abs(y - 50) < 5 and abs(x - 50) < 2 and 9 <= r <= 11
    ring = np.zeros((100, 100), bool)
    yy, xx = np.mgrid[:100, :100]
    d = np.hypot(yy - 50, xx - 50)
    ring[(d > 20) & (d < 40)] = True
    x, y, r = _label_spot(ring)
    assert ring[int(y), int(x)] and 8 <= r <= 11
    assert _label_spot(np.zeros((5, 5), bool)) == (0.0, 0.0, 0.0)


def test_the_segmentation_panel_shows_the_part_ids():
    from pathlib import Path

    from semlayer import decompose

    icon = decompose(Path(__file__).resolve().parent.parent / "examples" / "ball-and-band.svg")
    sheet = np.asarray(Image.open(io.BytesIO(preview_png(icon))).convert("RGB")).astype(int)
    # The labels are black text on the parts' colours: the segmentation panel holds dark
    # pixels inside the parts (none without labels, where each part is one flat colour).
    panel = sheet[40:350, 350:650]
    dark = (panel.sum(axis=2) < 150)
    assert dark.sum() > 30
    ys, xs = np.nonzero(dark)
    assert len(set((xs // 40).tolist())) >= 3  # three labels side by side


def _example_icon():
    from pathlib import Path

    from semlayer import decompose

    return decompose(Path(__file__).resolve().parent.parent / "examples" / "ball-and-band.svg")


def test_the_sheet_needs_no_system_font(monkeypatch):
    # skia's typefaces come from the system's font manager, which a slim container lacks
    # (skia then fails to make one at all): the sheet must not ask it for any.
    skia = skia_or_skip()

    def no_fonts(*args, **kwargs):
        raise RuntimeError("no font manager here")

    monkeypatch.setattr(skia, "Typeface", no_fonts)
    monkeypatch.setattr(skia, "Font", no_fonts)
    sheet = np.asarray(Image.open(io.BytesIO(preview_png(_example_icon()))).convert("RGB")).astype(int)
    assert (sheet[40:350, 350:650].sum(axis=2) < 150).sum() > 30  # the ids are still written


def test_the_cli_preview_works_where_fontconfig_finds_no_font(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    conf = tmp_path / "fonts.conf"
    conf.write_text(
        '<?xml version="1.0"?><fontconfig><dir>/nonexistent</dir>'
        f"<cachedir>{tmp_path / 'cache'}</cachedir></fontconfig>"
    )
    example = Path(__file__).resolve().parent.parent / "examples" / "ball-and-band.svg"
    env = {**__import__("os").environ, "FONTCONFIG_FILE": str(conf)}
    out = tmp_path / "prev.png"
    run = subprocess.run(
        [sys.executable, "-c", "import sys; from semlayer.cli import main; sys.exit(main())", "decompose", str(example), "-o", str(tmp_path / "o.svg"), "--preview", str(out)],
        env=env, capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert "ontconfig" not in run.stderr
    assert out.read_bytes() == preview_png(_example_icon())
