"""The preview sheet: its panels, and the part ids written on the segmentation."""

import io

import numpy as np
from PIL import Image

from semlayer.preview import _label_spot, preview_png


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
