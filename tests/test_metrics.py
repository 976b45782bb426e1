"""Metrics against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from semlayer.metrics import (
    chamfer_distance,
    fidelity,
    iou,
    iou_matrix,
    match_parts,
    miou,
    order_accuracy,
    overlapping_pairs,
    panoptic_quality,
    sample_mask_points,
    score_layers,
    visible_from_amodal,
)


def square(x0: int, y0: int, side: int, shape=(64, 64)) -> np.ndarray:
    m = np.zeros(shape, bool)
    m[y0:y0 + side, x0:x0 + side] = True
    return m


def strip(*ranges: tuple[int, int], n: int = 100) -> np.ndarray:
    """A (1, n) mask true on the half-open column ranges."""
    m = np.zeros((1, n), bool)
    for a, b in ranges:
        m[0, a:b] = True
    return m


def stack(*masks: np.ndarray) -> np.ndarray:
    return np.stack(masks)


# ---------------------------------------------------------------------------- IoU


def test_iou_of_two_offset_squares():
    # 10x10 squares offset by 5 px: intersection 50, union 150.
    assert iou(square(0, 0, 10), square(5, 0, 10)) == pytest.approx(1 / 3)
    # Diagonal offset (5, 5): intersection 25, union 175.
    assert iou(square(0, 0, 10), square(5, 5, 10)) == pytest.approx(25 / 175)
    assert iou(square(0, 0, 10), square(0, 0, 10)) == 1.0
    assert iou(square(0, 0, 10), square(20, 20, 10)) == 0.0


def test_iou_of_empty_masks_is_zero_and_shapes_must_agree():
    empty = np.zeros((8, 8), bool)
    assert iou(empty, empty) == 0.0
    with pytest.raises(ValueError, match="differ in shape"):
        iou(np.zeros((4, 4), bool), np.zeros((4, 5), bool))


def test_iou_matrix_values():
    t = stack(strip((0, 10)), strip((10, 20)))
    p = stack(strip((0, 12)), strip((12, 20)))
    m = iou_matrix(p, t)
    assert m.shape == (2, 2)
    np.testing.assert_allclose(m, [[10 / 12, 0.0], [2 / 20, 8 / 10]])


# ---------------------------------------------------------------------------- mIoU / Hungarian


def test_miou_uses_the_best_one_to_one_assignment():
    # IoU(target, pred): g0-p0 0.6, g0-p1 0.5, g1-p0 5/6, g1-p1 0. Matching g0 first to its
    # best (p0) would leave g1 with 0; the optimum pairs g0-p1 and g1-p0.
    t = stack(strip((0, 10)), strip((0, 5)))
    p = stack(strip((0, 6)), strip((5, 10)))
    np.testing.assert_allclose(iou_matrix(p, t), [[0.6, 0.5], [5 / 6, 0.0]])
    assert miou(p, t, min_pixels=1) == pytest.approx((0.5 + 5 / 6) / 2)


def test_miou_counts_unmatched_targets_as_zero_and_ignores_small_targets():
    t = stack(square(0, 0, 10), square(20, 0, 10), square(40, 40, 3))  # 100, 100, 9 px
    p = stack(square(0, 0, 10))
    # The 9-px target is below min_pixels=16; of the other two one is matched exactly.
    assert miou(p, t) == pytest.approx(0.5)
    assert miou(p, t, min_pixels=1) == pytest.approx(1 / 3)
    assert miou(p[:0], t) == 0.0
    assert miou(p, t[2:]) is None


def test_match_parts_drops_zero_iou_pairs():
    t = stack(square(0, 0, 10), square(30, 30, 10))
    p = stack(square(31, 30, 10))
    assert match_parts(p, t) == {1: 0}


# ---------------------------------------------------------------------------- PQ


def test_panoptic_quality_hand_computed():
    t = stack(strip((0, 20)), strip((20, 50)), strip((50, 70)))
    p = stack(
        strip((0, 16)),   # IoU with g0 = 16/20 = 0.8 -> TP
        strip((20, 38)),  # IoU with g1 = 18/30 = 0.6 -> TP
        strip((60, 80)),  # IoU with g2 = 10/30 -> no match: FP, and g2 is a FN
        strip((90, 95)),  # 5 px < 16: ignored
    )
    pq = panoptic_quality(p, t)
    assert (pq.tp, pq.fp, pq.fn) == (2, 1, 1)
    assert pq.pq == pytest.approx((0.8 + 0.6) / (2 + 0.5 + 0.5))
    assert pq.sq == pytest.approx(0.7)
    assert pq.rq == pytest.approx(2 / 3)


def test_panoptic_quality_needs_iou_above_half():
    t = stack(strip((0, 20)))
    exactly_half = stack(strip((0, 10)) | strip((30, 30)))  # IoU 10/20 = 0.5, not > 0.5
    assert panoptic_quality(exactly_half, t, min_pixels=1).tp == 0
    assert panoptic_quality(exactly_half, t, min_pixels=1).pq == 0.0
    nothing = panoptic_quality(t[:0], t[:0])
    assert nothing.pq is None


# ---------------------------------------------------------------------------- Chamfer


def test_chamfer_distance_of_single_pixels_and_shifted_squares():
    a = np.zeros((1, 5), bool); a[0, 0] = True
    b = np.zeros((1, 5), bool); b[0, 3] = True
    assert chamfer_distance(a, b) == pytest.approx(3.0)
    # 2x2 blocks two columns apart: from each block, one column is 1 px and one is 2 px
    # from the nearest column of the other: both directed means are 1.5.
    assert chamfer_distance(square(0, 0, 2, (4, 4)), square(2, 0, 2, (4, 4))) == pytest.approx(1.5)
    # 10x10 square against the same square shifted down by 4: rows 0-3 of the first are 4..1
    # px from the second (mean 2.5), rows 4-9 are inside it (0): directed mean 0.4 * 2.5 = 1.
    assert chamfer_distance(square(0, 0, 10), square(0, 4, 10)) == pytest.approx(1.0)


def test_chamfer_sampling_is_deterministic_and_capped():
    big = square(0, 0, 64)  # 4096 px: all taken
    assert len(sample_mask_points(big)) == 4096
    bigger = np.ones((100, 100), bool)
    pts = sample_mask_points(bigger)
    assert pts.shape == (4096, 2)
    np.testing.assert_array_equal(pts, sample_mask_points(bigger))
    assert chamfer_distance(bigger, bigger) == 0.0
    with pytest.raises(ValueError, match="empty mask"):
        chamfer_distance(np.zeros((4, 4), bool), square(0, 0, 2, (4, 4)))


# ---------------------------------------------------------------------------- order


def test_order_accuracy_hand_computed():
    assert order_accuracy([0, 2, 1], [0, 1, 2], [(0, 1), (0, 2), (1, 2)]) == pytest.approx(2 / 3)
    assert order_accuracy([2, 1, 0], [0, 1, 2], [(0, 1), (0, 2), (1, 2)]) == 0.0
    assert order_accuracy({5: 1, 7: 0}, {5: 0, 7: 1}, [(5, 7)]) == 0.0
    assert order_accuracy([0, 1], [0, 1], []) is None


def test_overlapping_pairs_threshold():
    a = stack(square(0, 0, 10), square(6, 6, 10), square(30, 30, 5))  # first two overlap 4x4 = 16
    assert overlapping_pairs(a) == [(0, 1)]
    assert overlapping_pairs(a, min_overlap=17) == []


def test_fidelity_is_iou_of_dark_pixels():
    assert fidelity(square(0, 0, 10), square(5, 0, 10)) == pytest.approx(1 / 3)


# ---------------------------------------------------------------------------- all together


def _three_layers() -> np.ndarray:
    # A big square at the bottom, B and C above it; C overlaps B's corner (4 x 4 = 16 px).
    return stack(square(0, 0, 40), square(4, 4, 12), square(12, 12, 12))


def test_score_layers_perfect_prediction():
    gt = _three_layers()
    s = score_layers(gt.copy(), gt)
    assert (s.seg_miou, s.seg_pq, s.order_acc) == (1.0, 1.0, 1.0)
    # A and B are partly hidden, C (on top) is fully visible.
    assert (s.n_full, s.n_occ, s.n_pairs) == (1, 2, 3)
    assert (s.full_miou, s.occ_miou, s.occ_cd) == (1.0, 1.0, 0.0)


def test_score_layers_swapped_order_and_no_completion():
    gt = _three_layers()
    # Same shapes, B and C swapped: one pair of three out of order.
    swapped = stack(gt[0], gt[2], gt[1])
    s = score_layers(swapped, gt)
    assert s.order_acc == pytest.approx(2 / 3)
    assert s.full_miou == 1.0 and s.occ_miou == 1.0
    # No completion: predicted amodal masks = GT visible masks. Visible IoU is perfect; the
    # amodal IoU of a hidden part is its visible share: A keeps 1600 - |B u C| = 1328 px,
    # B keeps 144 - 16 = 128 px.
    vis = visible_from_amodal(gt)
    s = score_layers(vis, gt)
    assert s.seg_miou == 1.0
    area_a, vis_a = 40 * 40, 40 * 40 - (144 + 144 - 16)
    area_b, vis_b = 144, 144 - 16
    assert s.occ_miou == pytest.approx((vis_a / area_a + vis_b / area_b) / 2)
    assert s.full_miou == 1.0


def test_score_layers_empty_prediction():
    gt = _three_layers()
    s = score_layers(np.zeros((0, 64, 64), bool), gt)
    assert (s.seg_miou, s.seg_pq) == (0.0, 0.0)
    assert (s.full_miou, s.occ_miou, s.occ_cd, s.order_acc) == (None, None, None, None)
    assert (s.pq_fn, s.n_matched) == (3, 0)


def test_score_layers_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"\(K, H, W\)"):
        score_layers(np.zeros((64, 64), bool), _three_layers())
    with pytest.raises(ValueError, match="expected"):
        score_layers(np.zeros((1, 32, 32), bool), _three_layers())
