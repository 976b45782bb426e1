"""Step 4: the IoU merge of completed fragments and its guards."""

import numpy as np

from semlayer.stages.merge import merge_fragments
from semlayer.types import AmodalPart


def box(y0, y1, x0, x1, shape=(100, 100)):
    m = np.zeros(shape, bool)
    m[y0:y1, x0:x1] = True
    return m


def part(pid, visible, amodal):
    return AmodalPart(id=pid, visible=visible, amodal=amodal | visible, fragments=(pid,))


def test_fragments_on_both_sides_of_an_occluder_are_merged():
    # A bar cut by an upper band: both pieces complete under the band to the same bar.
    bar = box(40, 60, 10, 90)
    band = box(20, 80, 45, 55)
    left = part(0, bar & box(0, 100, 0, 45), bar)
    right = part(1, bar & box(0, 100, 55, 100), bar)
    top = part(2, band, band)
    merged = merge_fragments([left, right, top])
    assert sorted(m.fragments for m in merged) == [(0, 1), (2,)]
    whole = next(m for m in merged if m.fragments == (0, 1))
    assert whole.visible.sum() == left.visible.sum() + right.visible.sum()


def test_fragments_that_lie_above_and_below_one_part_are_not_merged():
    # An inner disc j (above the ring k, which completes under it), and a crescent i below
    # the ring, completed under it to nearly the same shape as j: merged, the part would be
    # both below and above the ring and would hide its outline.
    yy, xx = np.mgrid[:100, :100]
    disc = (yy - 50) ** 2 + (xx - 50) ** 2 < 30**2
    ring_area = ((yy - 50) ** 2 + (xx - 50) ** 2 < 36**2) & ~disc
    crescent = ((yy - 56) ** 2 + (xx - 50) ** 2 < 40**2) & ~ring_area & ~disc & (yy > 60)
    inner = part(0, disc, disc)
    ring = part(1, ring_area, ring_area | disc)  # the ring's hole is filled under the disc
    lower = part(2, crescent, crescent | ring_area | disc)  # completed under the ring
    merged = merge_fragments([inner, ring, lower], iou_threshold=0.5)
    assert sorted(m.fragments for m in merged) == [(0,), (1,), (2,)]
    # Without the ring between them, the same two masks are fragments of one part.
    assert len(merge_fragments([inner, lower], iou_threshold=0.5)) == 1
