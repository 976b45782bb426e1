"""Metrics of a layer decomposition, as ``metric(pred, target)`` pure functions on masks.

Masks are bool arrays ``(H, W)``; stacks of masks are ``(K, H, W)`` listed bottom to top.
A *visible* mask is what remains of a part's painted region under the parts above it; an
*amodal* mask is the whole painted region. :func:`score_layers` computes every per-icon
figure of the benchmark from predicted and ground-truth amodal stacks:

- ``seg_miou``: over ground-truth parts with at least ``min_pixels`` visible pixels, the
  mean visible IoU with the predicted part matched one-to-one by Hungarian assignment on
  IoU (an unmatched part counts 0);
- ``seg_pq``: panoptic quality of the visible masks (match needs IoU > 0.5), predicted and
  ground-truth parts under ``min_pixels`` visible pixels ignored;
- ``full_miou`` / ``occ_miou``: mean amodal IoU of matched parts that are fully visible
  (visible >= 98% of amodal) / partly hidden in the ground truth;
- ``occ_cd``: mean Chamfer distance (pixels) between the amodal masks of matched partly
  hidden parts, 4,096 points sampled from each mask with a fixed seed;
- ``order_acc``: over pairs of matched parts whose ground-truth amodal masks overlap by at
  least ``min_pixels`` pixels, the share ordered as in the ground truth.

A *matched* part is a ground-truth part whose Hungarian partner has visible IoU > 0.
Figures with nothing to average over are ``None``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

MIN_PIXELS = 16
FULLY_VISIBLE = 0.98
CHAMFER_POINTS = 4096
CHAMFER_SEED = 0


def _check_mask_pair(pred: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pred = np.asarray(pred)
    target = np.asarray(target)
    if pred.shape != target.shape:
        raise ValueError(f"masks differ in shape: pred {pred.shape}, target {target.shape}")
    return pred.astype(bool, copy=False), target.astype(bool, copy=False)


def _check_stack(masks: np.ndarray, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    masks = np.asarray(masks)
    if masks.ndim != 3:
        raise ValueError(f"{name} must be a (K, H, W) stack of masks, got shape {masks.shape}")
    if shape is not None and masks.shape[1:] != shape:
        raise ValueError(f"{name} masks are {masks.shape[1:]}, expected {shape}")
    return masks.astype(bool, copy=False)


def iou(pred: np.ndarray, target: np.ndarray) -> float:
    """Intersection over union of two bool masks; 0.0 when both are empty.

    >>> a = np.zeros((4, 4), bool); a[:, :2] = True
    >>> b = np.zeros((4, 4), bool); b[:, 1:3] = True
    >>> iou(a, b)
    0.3333333333333333
    """
    pred, target = _check_mask_pair(pred, target)
    union = int(np.count_nonzero(pred | target))
    return int(np.count_nonzero(pred & target)) / union if union else 0.0


def iou_matrix(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """IoU of every target against every prediction, float64 ``(G, P)``.

    ``pred``: ``(P, H, W)``, ``target``: ``(G, H, W)`` bool stacks.
    """
    target = _check_stack(target, "target")
    pred = _check_stack(pred, "pred", target.shape[1:])
    g, p = target.shape[0], pred.shape[0]
    if g == 0 or p == 0:
        return np.zeros((g, p))
    t = target.reshape(g, -1).astype(np.float32)
    q = pred.reshape(p, -1).astype(np.float32)
    inter = t @ q.T
    union = t.sum(1)[:, None] + q.sum(1)[None, :] - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(union > 0, inter / np.maximum(union, 1), 0.0)
    return out.astype(np.float64)


def hungarian_match(scores: np.ndarray) -> list[tuple[int, int]]:
    """One-to-one pairs ``(row, col)`` maximising the summed ``scores`` (``(G, P)``)."""
    from scipy.optimize import linear_sum_assignment

    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim != 2:
        raise ValueError(f"scores must be a (G, P) matrix, got shape {scores.shape}")
    if scores.size == 0:
        return []
    rows, cols = linear_sum_assignment(scores, maximize=True)
    return [(int(r), int(c)) for r, c in zip(rows, cols)]


def match_parts(pred_visible: np.ndarray, target_visible: np.ndarray, *, min_pixels: int = MIN_PIXELS) -> dict[int, int]:
    """Ground-truth part -> matched predicted part, by Hungarian assignment on visible IoU.

    Only ground-truth parts with at least ``min_pixels`` visible pixels take part; a pair
    counts as matched when its IoU is above 0.
    """
    target_visible = _check_stack(target_visible, "target")
    pred_visible = _check_stack(pred_visible, "pred", target_visible.shape[1:])
    eligible = [g for g in range(len(target_visible)) if target_visible[g].sum() >= min_pixels]
    scores = iou_matrix(pred_visible, target_visible[eligible]) if eligible else np.zeros((0, len(pred_visible)))
    return {eligible[r]: c for r, c in hungarian_match(scores) if scores[r, c] > 0}


def miou(pred: np.ndarray, target: np.ndarray, *, min_pixels: int = MIN_PIXELS) -> float | None:
    """Mean IoU over target masks (``>= min_pixels`` pixels) with their Hungarian match.

    ``pred``: ``(P, H, W)``, ``target``: ``(G, H, W)``; unmatched targets count 0.
    ``None`` when no target is large enough.

    >>> t = np.zeros((2, 4, 8), bool); t[0, :, :4] = True; t[1, :, 4:] = True
    >>> miou(t[::-1].copy(), t, min_pixels=1)
    1.0
    """
    target = _check_stack(target, "target")
    pred = _check_stack(pred, "pred", target.shape[1:])
    eligible = [g for g in range(len(target)) if target[g].sum() >= min_pixels]
    if not eligible:
        return None
    scores = iou_matrix(pred, target[eligible])
    total = sum(scores[r, c] for r, c in hungarian_match(scores))
    return float(total / len(eligible))


@dataclass(frozen=True)
class PanopticQuality:
    """``pq = sq * rq``: ``sq`` mean IoU of true positives, ``rq`` = TP / (TP + FP/2 + FN/2)."""

    pq: float | None
    sq: float | None
    rq: float | None
    tp: int
    fp: int
    fn: int


def panoptic_quality(
    pred: np.ndarray, target: np.ndarray, *, min_pixels: int = MIN_PIXELS, threshold: float = 0.5
) -> PanopticQuality:
    """Panoptic quality: sum of matched IoU / (TP + FP/2 + FN/2), a match needing IoU > ``threshold``.

    Segments (of either side) with fewer than ``min_pixels`` pixels are ignored. With
    ``threshold >= 0.5`` and disjoint masks on each side, matches are unique.
    """
    target = _check_stack(target, "target")
    pred = _check_stack(pred, "pred", target.shape[1:])
    t = target[[g for g in range(len(target)) if target[g].sum() >= min_pixels]]
    p = pred[[k for k in range(len(pred)) if pred[k].sum() >= min_pixels]]
    scores = iou_matrix(p, t)
    pairs = [(r, c) for r, c in hungarian_match(scores) if scores[r, c] > threshold]
    tp = len(pairs)
    fn = len(t) - tp
    fp = len(p) - tp
    denom = tp + 0.5 * fp + 0.5 * fn
    if denom == 0:
        return PanopticQuality(pq=None, sq=None, rq=None, tp=0, fp=0, fn=0)
    total = float(sum(scores[r, c] for r, c in pairs))
    return PanopticQuality(
        pq=total / denom, sq=total / tp if tp else 0.0, rq=tp / denom, tp=tp, fp=fp, fn=fn
    )


def sample_mask_points(mask: np.ndarray, *, n_points: int = CHAMFER_POINTS, seed: int = CHAMFER_SEED) -> np.ndarray:
    """Pixel centres ``(x + 0.5, y + 0.5)`` of ``mask``, float64 ``(N, 2)``.

    All pixels when the mask has at most ``n_points``; otherwise ``n_points`` drawn without
    replacement by ``numpy.random.default_rng(seed)`` (deterministic).
    """
    mask = np.asarray(mask, dtype=bool)
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        raise ValueError("cannot sample points from an empty mask")
    if len(xs) > n_points:
        idx = np.sort(np.random.default_rng(seed).choice(len(xs), size=n_points, replace=False))
        ys, xs = ys[idx], xs[idx]
    return np.stack([xs + 0.5, ys + 0.5], axis=1).astype(np.float64)


def chamfer_distance(
    pred: np.ndarray, target: np.ndarray, *, n_points: int = CHAMFER_POINTS, seed: int = CHAMFER_SEED
) -> float:
    """Symmetric Chamfer distance in pixels between two masks.

    The mean of the two directed mean nearest-neighbour distances between point samples
    of the masks (:func:`sample_mask_points`). Raises ``ValueError`` on an empty mask.

    >>> a = np.zeros((1, 5), bool); a[0, 0] = True
    >>> b = np.zeros((1, 5), bool); b[0, 3] = True
    >>> chamfer_distance(a, b)
    3.0
    """
    from scipy.spatial import cKDTree

    pred, target = _check_mask_pair(pred, target)
    a = sample_mask_points(pred, n_points=n_points, seed=seed)
    b = sample_mask_points(target, n_points=n_points, seed=seed)
    d_ab = cKDTree(b).query(a, k=1)[0]
    d_ba = cKDTree(a).query(b, k=1)[0]
    return float(0.5 * (d_ab.mean() + d_ba.mean()))


def overlapping_pairs(amodal: np.ndarray, *, min_overlap: int = MIN_PIXELS, among: Iterable[int] | None = None) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j``, of masks in ``amodal`` (``(K, H, W)``) overlapping by
    at least ``min_overlap`` pixels; only indices in ``among`` when given."""
    amodal = _check_stack(amodal, "amodal")
    idx = sorted(set(among)) if among is not None else list(range(len(amodal)))
    flat = amodal.reshape(len(amodal), -1).astype(np.float32)
    out = []
    for a_i, i in enumerate(idx):
        for j in idx[a_i + 1:]:
            if float(flat[i] @ flat[j]) >= min_overlap:
                out.append((i, j))
    return out


def order_accuracy(
    pred_order: Sequence[int] | dict[int, int],
    target_order: Sequence[int] | dict[int, int],
    pairs: Iterable[tuple[int, int]],
) -> float | None:
    """Share of ``pairs`` ``(i, j)`` whose predicted order agrees with the target order.

    ``pred_order[i]`` and ``target_order[i]`` are item ``i``'s stack positions (0 = bottom)
    in the prediction and in the target. ``None`` when there are no pairs.

    >>> order_accuracy([0, 2, 1], [0, 1, 2], [(0, 1), (0, 2), (1, 2)])
    0.6666666666666666
    """
    pairs = list(pairs)
    if not pairs:
        return None
    agree = 0
    for i, j in pairs:
        if target_order[i] == target_order[j]:
            raise ValueError(f"items {i} and {j} share target position {target_order[i]}")
        agree += (pred_order[i] < pred_order[j]) == (target_order[i] < target_order[j])
    return agree / len(pairs)


def fidelity(pred_dark: np.ndarray, target_dark: np.ndarray) -> float:
    """IoU of the dark pixels of the rendered output and of the input drawing."""
    return iou(pred_dark, target_dark)


def visible_from_amodal(amodal: np.ndarray) -> np.ndarray:
    """Painter's order: each mask minus every later one, bool ``(K, H, W)``."""
    amodal = _check_stack(amodal, "amodal")
    out = np.zeros_like(amodal)
    covered = np.zeros(amodal.shape[1:], dtype=bool)
    for k in range(len(amodal) - 1, -1, -1):
        out[k] = amodal[k] & ~covered
        covered |= amodal[k]
    return out


@dataclass(frozen=True)
class LayerScores:
    """Every per-icon figure of :func:`score_layers` (``None`` where undefined)."""

    seg_miou: float | None
    seg_pq: float | None
    full_miou: float | None
    occ_miou: float | None
    occ_cd: float | None
    order_acc: float | None
    n_gt: int
    n_pred: int
    n_matched: int
    n_full: int
    n_occ: int
    n_pairs: int
    pq_tp: int
    pq_fp: int
    pq_fn: int

    def as_dict(self) -> dict:
        return asdict(self)


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def score_layers(
    pred_amodal: np.ndarray,
    target_amodal: np.ndarray,
    *,
    min_pixels: int = MIN_PIXELS,
    fully_visible: float = FULLY_VISIBLE,
    n_points: int = CHAMFER_POINTS,
    seed: int = CHAMFER_SEED,
) -> LayerScores:
    """All layer metrics of one icon from amodal stacks in paint order (bottom first).

    ``pred_amodal``: ``(P, H, W)``, ``target_amodal``: ``(G, H, W)`` bool. Visible masks
    come from painter's order; the stack index is each part's order.
    """
    target_amodal = _check_stack(target_amodal, "target")
    pred_amodal = _check_stack(pred_amodal, "pred", target_amodal.shape[1:])
    t_vis = visible_from_amodal(target_amodal)
    p_vis = visible_from_amodal(pred_amodal)
    matches = match_parts(p_vis, t_vis, min_pixels=min_pixels)
    seg = miou(p_vis, t_vis, min_pixels=min_pixels)
    pq = panoptic_quality(p_vis, t_vis, min_pixels=min_pixels)
    full, occ, cds = [], [], []
    for g, p in sorted(matches.items()):
        a_iou = iou(pred_amodal[p], target_amodal[g])
        if t_vis[g].sum() >= fully_visible * target_amodal[g].sum():
            full.append(a_iou)
        else:
            occ.append(a_iou)
            cds.append(chamfer_distance(pred_amodal[p], target_amodal[g], n_points=n_points, seed=seed))
    pairs = overlapping_pairs(target_amodal, min_overlap=min_pixels, among=matches.keys())
    order = order_accuracy(matches, {g: g for g in matches}, pairs)
    return LayerScores(
        seg_miou=seg,
        seg_pq=pq.pq,
        full_miou=_mean(full),
        occ_miou=_mean(occ),
        occ_cd=_mean(cds),
        order_acc=order,
        n_gt=len(target_amodal),
        n_pred=len(pred_amodal),
        n_matched=len(matches),
        n_full=len(full),
        n_occ=len(occ),
        n_pairs=len(pairs),
        pq_tp=pq.tp,
        pq_fp=pq.fp,
        pq_fn=pq.fn,
    )
