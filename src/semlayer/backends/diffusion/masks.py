"""Pure-numpy conversions around the generative models (no torch here).

* :func:`colours_to_instances`: a generated colourisation -> visible part instances, with the
  paper's refinement (every unlabelled ink pixel takes its nearest labelled colour) and one
  connected component per instance.
* :func:`square_crop_box`, :func:`crop`, :func:`paste`: the crop around a part that the
  completion model sees, and the way back to full resolution.
* :func:`postprocess_completion`: the paper's completion post-processing (valid region by
  distance, largest component, ring removal by distance transform, connection to the
  expanded visible mask), then clipping to where other parts are.

All masks are ``bool`` ``(H, W)`` arrays indexed ``[row, col]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from semlayer.data.palette import nearest_palette_index

_EIGHT = np.ones((3, 3), dtype=bool)
"""8-connectivity: part masks are one 8-connected component."""
_FOUR = ndimage.generate_binary_structure(2, 1)
"""4-connectivity for white regions (the dual of 8-connected ink)."""


@dataclass(frozen=True)
class Instance:
    """One visible part instance found in a colourisation."""

    mask: np.ndarray
    """bool ``(H, W)``, one 8-connected component."""
    label: int
    """Palette index of its colour (-1 when no colour was found anywhere)."""


def enclosed_white(ink: np.ndarray) -> np.ndarray:
    """Non-ink pixels not 4-connected to the image border: the faces between strokes.

    ``ink``: bool ``(H, W)``. Returns bool ``(H, W)``.
    """
    white = ~ink
    labels, n = ndimage.label(white, structure=_FOUR)
    if n == 0:
        return np.zeros_like(ink)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    outside = np.isin(labels, border[border > 0])
    return white & ~outside


def labels_from_colours(rgb: np.ndarray, *, max_distance: float = 90.0) -> np.ndarray:
    """Palette index per pixel of a generated colourisation, -1 for white, black or far-off.

    ``rgb``: ``(H, W, 3)`` uint8. Returns int64 ``(H, W)``.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] < 3:
        raise ValueError(f"expected an (H, W, 3) colour image, got shape {rgb.shape}")
    return nearest_palette_index(rgb[..., :3], max_distance=max_distance)


def refine_labels(labels: np.ndarray, ink: np.ndarray, *, face_vote: float = 0.5) -> np.ndarray:
    """The paper's refinement: a full label map over the drawing's foreground.

    ``labels``: int ``(H, W)``, palette index or -1 (unlabelled). ``ink``: bool ``(H, W)``.

    * Each enclosed white region (a face between strokes) takes the majority label of its
      pixels when at least ``face_vote`` of them are labelled, else it stays background.
    * Every ink pixel keeps its label; unlabelled ink pixels (black boundary gaps, white or
      off-palette colours) take the label of the nearest labelled foreground pixel.
    * Everything else (the outer background) is -1.

    Returns int64 ``(H, W)``; every ink pixel is labelled unless no pixel had a label at all
    (then the result is all -1).
    """
    if labels.shape != ink.shape:
        raise ValueError(f"labels {labels.shape} and ink {ink.shape} differ in shape")
    out = np.full(labels.shape, -1, dtype=np.int64)
    out[ink] = labels[ink]
    faces, n_faces = ndimage.label(enclosed_white(ink), structure=_FOUR)
    if n_faces:
        face_ids = faces.ravel()
        lab = labels.ravel()
        inside = face_ids > 0
        sizes = np.bincount(face_ids[inside], minlength=n_faces + 1)
        labelled = inside & (lab >= 0)
        n_labels = int(max(labels.max(), 0)) + 1
        votes = np.zeros((n_faces + 1, n_labels), dtype=np.int64)
        np.add.at(votes, (face_ids[labelled], lab[labelled]), 1)
        best = votes.argmax(axis=1)
        share = votes.sum(axis=1) / np.maximum(sizes, 1)
        keep = share >= face_vote
        keep[0] = False
        face_label = np.where(keep, best, -1)
        out.ravel()[inside] = face_label[face_ids[inside]]
    known = out >= 0
    if not known.any():
        return out
    query = ink & ~known
    if query.any():
        _, (rows, cols) = ndimage.distance_transform_edt(~known, return_indices=True)
        out[query] = out[rows[query], cols[query]]
    return out


def instances_from_labels(labels: np.ndarray, *, min_area: int = 16) -> list[Instance]:
    """One instance per 8-connected component of each label; tiny ones join a neighbour.

    ``labels``: int ``(H, W)``, -1 = background. A component smaller than ``min_area`` pixels
    that touches another component joins the one it shares the longest border with; an
    isolated small component stays an instance (a dot is a part). Instances are sorted by
    their first pixel in row-major order.
    """
    comps = np.zeros(labels.shape, dtype=np.int64)
    comp_label: list[int] = [-1]
    for value in np.unique(labels):
        if value < 0:
            continue
        lab, n = ndimage.label(labels == value, structure=_EIGHT)
        offset = len(comp_label) - 1
        comps[lab > 0] = lab[lab > 0] + offset
        comp_label.extend([int(value)] * n)
    n = len(comp_label) - 1
    if n == 0:
        return []
    areas = np.bincount(comps.ravel(), minlength=n + 1)
    # Merge small components into the neighbour with the longest shared border, smallest first.
    for comp in sorted(range(1, n + 1), key=lambda c: areas[c]):
        if areas[comp] == 0 or areas[comp] >= min_area:
            continue
        mask = comps == comp
        ring = ndimage.binary_dilation(mask, structure=_EIGHT) & ~mask
        neighbours = comps[ring]
        neighbours = neighbours[(neighbours > 0) & (neighbours != comp)]
        if neighbours.size == 0:
            continue
        target = int(np.bincount(neighbours).argmax())
        comps[mask] = target
        areas[target] += areas[comp]
        areas[comp] = 0
    instances = []
    order = _first_pixel_order(comps)
    for comp in order:
        instances.append(Instance(mask=comps == comp, label=comp_label[comp]))
    return instances


def _first_pixel_order(comps: np.ndarray) -> list[int]:
    flat = comps.ravel()
    ids, first = np.unique(flat, return_index=True)
    keep = ids > 0
    return [int(i) for i in ids[keep][np.argsort(first[keep])]]


def colours_to_instances(
    rgb: np.ndarray,
    ink: np.ndarray,
    *,
    min_area: int = 16,
    max_distance: float = 90.0,
) -> list[Instance]:
    """Visible part instances from a generated colourisation of the drawing.

    ``rgb``: ``(H, W, 3)`` uint8 at the drawing's resolution; ``ink``: bool ``(H, W)``.
    The instances are disjoint and cover ``ink``. When no pixel carries a palette colour,
    every connected component of ink plus faces becomes one instance (label -1).
    """
    if rgb.shape[:2] != ink.shape:
        raise ValueError(f"colour image {rgb.shape[:2]} and ink {ink.shape} differ in shape")
    labels = refine_labels(labels_from_colours(rgb, max_distance=max_distance), ink)
    if not (labels >= 0).any():
        foreground = ink | enclosed_white(ink)
        lab, n = ndimage.label(foreground, structure=_EIGHT)
        return [Instance(mask=lab == i, label=-1) for i in _first_pixel_order(lab)]
    return instances_from_labels(labels, min_area=min_area)


def part_kind(mask: np.ndarray, ink: np.ndarray, stroke_width: float) -> tuple[str, np.ndarray | None]:
    """``("closed", face)`` when the part has white interior pixels, else ``"open"`` for
    an elongated all-ink part (a stroke) or ``"thin"`` for a compact one."""
    face = mask & ~ink
    if face.any():
        return "closed", face
    area = float(mask.sum())
    length = area / max(stroke_width, 1.0)
    return ("open" if length > 3.0 * stroke_width else "thin"), None


# --- completion crops -------------------------------------------------------------------


@dataclass(frozen=True)
class CropBox:
    """A square window ``[row0, row0 + side) x [col0, col0 + side)``; may leave the image."""

    row0: int
    col0: int
    side: int


def square_crop_box(mask: np.ndarray, *, margin: float = 0.5, min_side: int = 16) -> CropBox:
    """The square around ``mask``'s bounding box, grown by ``margin`` times its long side on
    every side (the completion needs to see the occluders around the part)."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        raise ValueError("cannot crop around an empty mask")
    r0, r1 = int(rows[0]), int(rows[-1]) + 1
    c0, c1 = int(cols[0]), int(cols[-1]) + 1
    extent = max(r1 - r0, c1 - c0)
    side = max(int(np.ceil(extent * (1.0 + 2.0 * margin))), min_side)
    row0 = (r0 + r1 - side) // 2
    col0 = (c0 + c1 - side) // 2
    return CropBox(row0=row0, col0=col0, side=side)


def crop(image: np.ndarray, box: CropBox, *, fill: float | bool = 0) -> np.ndarray:
    """``image[box]`` as a ``(side, side)`` array, padded with ``fill`` outside the image."""
    h, w = image.shape[:2]
    out = np.full((box.side, box.side) + image.shape[2:], fill, dtype=image.dtype)
    r0, c0 = max(box.row0, 0), max(box.col0, 0)
    r1, c1 = min(box.row0 + box.side, h), min(box.col0 + box.side, w)
    if r1 > r0 and c1 > c0:
        out[r0 - box.row0 : r1 - box.row0, c0 - box.col0 : c1 - box.col0] = image[r0:r1, c0:c1]
    return out


def paste(window: np.ndarray, box: CropBox, shape: tuple[int, int]) -> np.ndarray:
    """A bool ``shape`` canvas holding the ``(side, side)`` bool ``window`` at ``box``."""
    out = np.zeros(shape, dtype=bool)
    h, w = shape
    r0, c0 = max(box.row0, 0), max(box.col0, 0)
    r1, c1 = min(box.row0 + box.side, h), min(box.col0 + box.side, w)
    if r1 > r0 and c1 > c0:
        out[r0:r1, c0:c1] = window[r0 - box.row0 : r1 - box.row0, c0 - box.col0 : c1 - box.col0]
    return out


def postprocess_completion(
    predicted: np.ndarray,
    visible: np.ndarray,
    allowed: np.ndarray,
    *,
    stroke_width: float,
    max_distance: float | None = None,
    ring_width: float | None = None,
    connect_radius: float | None = None,
) -> np.ndarray:
    """The paper's completion post-processing; returns the amodal mask, a superset of ``visible``.

    ``predicted``: bool ``(H, W)``, the model's complete shape pasted at full resolution;
    ``visible``: the part's visible mask; ``allowed``: where a completion may grow (the other
    parts' visible masks: a hidden pixel must lie under some other part). Steps:

    1. valid region: predicted pixels within ``max_distance`` (default: the long side of the
       visible mask's bounding box) of the visible mask;
    2. the largest connected component of valid region plus visible mask;
    3. ring removal: of what it adds to the visible mask, drop bands thinner than
       ``ring_width`` (default half the stroke width) by a distance-transform opening;
    4. keep only added components that touch the visible mask dilated by ``connect_radius``
       (default the stroke width);
    5. clip to ``allowed``, keep what still touches the expanded visible mask, OR ``visible``.
    """
    for name, m in (("predicted", predicted), ("allowed", allowed)):
        if m.shape != visible.shape:
            raise ValueError(f"{name} mask {m.shape} and visible mask {visible.shape} differ in shape")
    if not visible.any():
        raise ValueError("visible mask is empty")
    visible = visible.astype(bool)
    ring_width = 0.5 * stroke_width if ring_width is None else ring_width
    connect_radius = float(stroke_width) if connect_radius is None else connect_radius
    if max_distance is None:
        rows = np.flatnonzero(visible.any(axis=1))
        cols = np.flatnonzero(visible.any(axis=0))
        max_distance = float(max(rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1))
    dist_to_visible = ndimage.distance_transform_edt(~visible)

    # 1. Valid region by distance.
    valid = predicted.astype(bool) & (dist_to_visible <= max_distance)
    # 2. Largest connected component (the visible mask anchors the main one).
    lab, n = ndimage.label(valid | visible, structure=_EIGHT)
    if n > 1:
        sizes = np.bincount(lab.ravel())
        sizes[0] = 0
        main = lab == int(sizes.argmax())
    else:
        main = lab > 0
    added = main & ~visible
    # 3. Ring removal: a distance-transform opening of the added region.
    radius = 0.5 * ring_width
    if radius > 0 and added.any():
        core = ndimage.distance_transform_edt(added) > radius
        if core.any():
            added = added & (ndimage.distance_transform_edt(~core) <= radius + 0.5)
        else:
            added = np.zeros_like(added)
    # 4. Connected to the expanded visible mask.
    near = dist_to_visible <= connect_radius
    added = _touching(added, near)
    # 5. Clip to other parts, and stay connected.
    added = _touching(added & allowed & ~visible, near)
    return visible | added


def _touching(region: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """The 8-connected components of ``region`` that intersect ``seed``."""
    if not region.any():
        return region
    lab, n = ndimage.label(region, structure=_EIGHT)
    hit = np.unique(lab[seed & region])
    return np.isin(lab, hit[hit > 0])
