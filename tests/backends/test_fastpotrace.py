"""``semlayer.backends.fastpotrace`` gives potracer's curves, point for point."""

from __future__ import annotations

import numpy as np
import potrace
import pytest
from potrace import potrace as core
from scipy import ndimage

from semlayer.backends import fastpotrace


def _flat(path) -> list[tuple]:
    out: list[tuple] = []
    for curve in path:
        out.append(("start", curve.start_point.x, curve.start_point.y))
        for s in curve.segments:
            if s.is_corner:
                out.append(("corner", s.c.x, s.c.y, s.end_point.x, s.end_point.y))
            else:
                out.append(("bezier", s.c1.x, s.c1.y, s.c2.x, s.c2.y, s.end_point.x, s.end_point.y))
    return out


def _masks() -> list[tuple[str, np.ndarray]]:
    yy, xx = np.mgrid[:120, :140]
    disc = (xx - 60.3) ** 2 + (yy - 55.7) ** 2 < 40.0**2
    ring = disc & ((xx - 60.3) ** 2 + (yy - 55.7) ** 2 > 22.0**2)
    ellipse = ((xx - 70) / 61.0) ** 2 + ((yy - 60) / 17.0) ** 2 < 1.0
    square = np.zeros((120, 140), bool)
    square[20:90, 30:100] = True
    tilted = np.abs((xx - 70) * 0.8 + (yy - 60) * 0.6) + np.abs(-(xx - 70) * 0.6 + (yy - 60) * 0.8) < 45
    corner = np.zeros((120, 140), bool)  # touches the top and left edges
    corner[:50, :35] = True
    full = np.ones((40, 50), bool)  # touches every edge
    two = np.zeros((120, 140), bool)
    two[10:40, 10:60] = True
    two[70:110, 80:130] = disc[10:50, 40:90]
    rng = np.random.default_rng(7)
    blobs = ndimage.gaussian_filter(rng.random((120, 140)), 4.0) > 0.5
    speck = np.zeros((30, 30), bool)
    speck[5, 5] = True  # at most turdsize pixels: potrace drops it
    return [
        ("disc", disc), ("ring", ring), ("ellipse", ellipse), ("square", square), ("tilted", tilted),
        ("corner", corner), ("full", full), ("two", two), ("blobs", blobs), ("speck", speck),
    ]


@pytest.mark.parametrize("name,mask", _masks(), ids=[n for n, _ in _masks()])
def test_trace_is_potracers_result(name, mask):
    assert _flat(fastpotrace.trace(mask)) == _flat(potrace.Bitmap(~mask).trace())


def test_trace_of_an_empty_mask_has_no_curve_and_other_shapes_are_refused():
    assert list(fastpotrace.trace(np.zeros((10, 12), bool))) == []
    with pytest.raises(ValueError, match="2-D"):
        fastpotrace.trace(np.zeros((4, 5, 3), bool))


def test_masks_traced_together_give_what_each_gives_alone():
    masks = [m for _, m in _masks()]
    together = fastpotrace.trace_many(masks)
    assert [_flat(p) for p in together] == [_flat(fastpotrace.trace(m)) for m in masks]


def test_calc_lon_is_potracers():
    for _, mask in _masks():
        bm = np.pad(mask, [(0, 1), (0, 1)])
        for p in core.bm_to_pathlist(bm, turdsize=2, turnpolicy=core.POTRACE_TURNPOLICY_MINORITY):
            core._calc_sums(p)
            core._calc_lon(p)
            want = list(p._lon)
            p._lon = []
            fastpotrace.calc_lon(p)
            assert p._lon == want


def test_the_crop_keeps_a_margin_and_stays_inside_the_mask():
    m = np.zeros((50, 60), bool)
    m[20:30, 2:10] = True
    crop, r0, c0 = fastpotrace._crop(m)
    assert (r0, c0) == (20 - fastpotrace.MARGIN, 0)
    assert crop.shape == (10 + 2 * fastpotrace.MARGIN, 10 + fastpotrace.MARGIN)
    assert crop.sum() == m.sum()


def test_pathlist_is_potracers_decomposition():
    for _, mask in _masks():
        bm = np.pad(mask, [(0, 1), (0, 1)])
        want = core.bm_to_pathlist(bm.copy(), turdsize=2, turnpolicy=core.POTRACE_TURNPOLICY_MINORITY)
        got = fastpotrace.pathlist(core, bm.copy(), 2)
        assert [(p.area, bool(p.sign), [(q.x, q.y) for q in p.pt]) for p in got] == [
            (p.area, bool(p.sign), [(q.x, q.y) for q in p.pt]) for p in want
        ]


def test_random_noise_masks_give_potracers_curves():
    # Noise has every awkward case at once: ambiguous diagonal turns (the majority test),
    # holes inside holes, specks at turdsize, ink on every edge of the array.
    rng = np.random.default_rng(0)
    for size, p in [(8, 0.5), (16, 0.3), (16, 0.5), (16, 0.7), (24, 0.5), (40, 0.5)] * 4:
        mask = rng.random((size, size + 3)) < p
        assert _flat(fastpotrace.trace(mask)) == _flat(potrace.Bitmap(~mask).trace())


def test_a_path_whose_curve_optimisation_fails_keeps_its_curve_unoptimised():
    # The outline of one part of tabler's brand-firebase, read from a 256 px PNG: potracer's
    # curve optimisation takes the square root of a negative number on it (C's potrace gets
    # NaN and goes on), and the whole decomposition used to end in that ValueError.
    from pathlib import Path

    from PIL import Image

    mask = np.asarray(Image.open(Path(__file__).parent / "fixtures" / "opticurve-domain.png").convert("L")) > 127
    with pytest.raises(ValueError, match="math domain"):
        potrace.Bitmap(~mask).trace()
    traced = fastpotrace.trace(mask)
    assert _flat(traced) == _flat(potrace.Bitmap(~mask).trace(opticurve=False))
    # Next to a mask that optimises as usual, that one is unchanged.
    disc = _masks()[0][1]
    both = fastpotrace.trace_many([disc, mask])
    assert _flat(both[0]) == _flat(potrace.Bitmap(~disc).trace())
