"""Colours -> instances and completion post-processing (pure numpy: no torch needed)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from semlayer.backends.diffusion.masks import (
    CropBox,
    colours_to_instances,
    crop,
    enclosed_white,
    paste,
    postprocess_completion,
    refine_labels,
    square_crop_box,
)
from semlayer.data.palette import PALETTE

RED, GREEN, BLUE = PALETTE[0], PALETTE[1], PALETTE[2]
WHITE, BLACK = (255, 255, 255), (0, 0, 0)


def outline(shape: tuple[int, int], box: tuple[int, int, int, int], width: int = 2) -> np.ndarray:
    """The ink of a rectangle outline ``box = (r0, c0, r1, c1)`` (exclusive ends)."""
    r0, c0, r1, c1 = box
    m = np.zeros(shape, dtype=bool)
    m[r0:r1, c0:c1] = True
    m[r0 + width : r1 - width, c0 + width : c1 - width] = False
    return m


def filled(shape: tuple[int, int], box: tuple[int, int, int, int]) -> np.ndarray:
    r0, c0, r1, c1 = box
    m = np.zeros(shape, dtype=bool)
    m[r0:r1, c0:c1] = True
    return m


def two_squares() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A lower square (0) partly hidden by an upper one (1): ink, painted regions."""
    shape = (40, 40)
    a_box, b_box = (4, 4, 24, 24), (14, 14, 34, 34)
    b = filled(shape, b_box)
    a = filled(shape, a_box) & ~b
    ink = (outline(shape, a_box) & ~b) | outline(shape, b_box)
    return ink, a, b


def test_enclosed_white_excludes_the_outer_background():
    ink, a, b = two_squares()
    faces = enclosed_white(ink)
    assert not faces[0, 0] and faces[10, 10] and faces[25, 25]
    assert np.array_equal(faces, (a | b) & ~ink)


def test_refinement_fills_black_gaps_with_the_nearest_colour():
    ink, a, b = two_squares()
    labels = np.full(ink.shape, -1)
    labels[a] = 0
    labels[b] = 1
    # The generated image left the strokes black (unlabelled) and drifted one face pixel.
    labels[ink] = -1
    labels[10, 10] = 1
    refined = refine_labels(labels, ink)
    assert (refined[ink] >= 0).all()
    assert refined[0, 0] == -1  # outer background stays background
    assert (refined[a & ~ink] == 0).all()  # the face took its majority label
    assert (refined[b & ~ink] == 1).all()
    # Ink on the lower square's outer stroke is nearest to its face.
    assert refined[4, 10] == 0 and refined[33, 25] == 1


def test_colours_to_instances_gives_disjoint_connected_parts_covering_the_ink():
    ink, a, b = two_squares()
    rgb = np.full(ink.shape + (3,), 255, dtype=np.uint8)
    rgb[a] = RED
    rgb[b] = GREEN
    rgb[ink & (np.arange(40)[None, :] % 3 == 0)] = BLACK  # black boundary gaps
    instances = colours_to_instances(rgb, ink, min_area=4)
    assert len(instances) == 2
    masks = [i.mask for i in instances]
    assert not (masks[0] & masks[1]).any()
    assert ((masks[0] | masks[1]) >= ink).all()
    for m in masks:
        assert ndimage.label(m, structure=np.ones((3, 3)))[1] == 1
    assert {i.label for i in instances} == {0, 1}
    assert np.array_equal(masks[0], a) and np.array_equal(masks[1], b)


def test_one_colour_in_two_places_gives_two_instances_and_specks_join_a_neighbour():
    shape = (30, 60)
    left, right = (2, 2, 28, 26), (2, 34, 28, 58)
    ink = outline(shape, left) | outline(shape, right)
    rgb = np.full(shape + (3,), 255, dtype=np.uint8)
    rgb[filled(shape, left)] = BLUE
    rgb[filled(shape, right)] = BLUE
    rgb[10:12, 2:4] = RED  # a 4-pixel speck of another colour on the left stroke
    instances = colours_to_instances(rgb, ink, min_area=8)
    assert len(instances) == 2
    assert all(i.label == 2 for i in instances)
    assert instances[0].mask[10, 2] and instances[0].mask[:, :30].sum() == filled(shape, left).sum()


def test_no_colour_at_all_falls_back_to_connected_components():
    ink, a, b = two_squares()
    rgb = np.full(ink.shape + (3,), 255, dtype=np.uint8)
    instances = colours_to_instances(rgb, ink)
    assert len(instances) == 1 and instances[0].label == -1
    assert np.array_equal(instances[0].mask, a | b)


def test_crop_and_paste_round_trip_outside_the_image():
    mask = np.zeros((20, 20), dtype=bool)
    mask[0:5, 15:20] = True
    box = square_crop_box(mask, margin=0.5, min_side=4)
    assert box.side == 10 and box.row0 < 0 and box.col0 + box.side > 20
    assert square_crop_box(mask, margin=0.5).side == 16  # the default minimum side
    window = crop(mask, box, fill=False)
    assert window.shape == (10, 10) and window.sum() == mask.sum()
    assert np.array_equal(paste(window, box, mask.shape), mask)
    assert crop(np.ones((4, 4)), CropBox(-2, -2, 4), fill=0.0).sum() == 4


def test_postprocess_keeps_the_plausible_completion_only():
    shape = (60, 60)
    visible = filled(shape, (20, 10, 40, 30))
    other = filled(shape, (15, 30, 45, 55))  # the occluder's visible region
    predicted = filled(shape, (20, 10, 40, 45))  # completes the square under the occluder
    predicted |= filled(shape, (50, 50, 55, 55))  # a far blob
    predicted |= filled(shape, (10, 10, 19, 30)) & ~filled(shape, (11, 10, 19, 30))  # a 1 px ring bit
    amodal = postprocess_completion(predicted, visible, other, stroke_width=4.0)
    assert (amodal >= visible).all()
    assert np.array_equal(amodal, filled(shape, (20, 10, 40, 45)))
    assert not (amodal & ~visible & ~other).any()


def test_postprocess_never_grows_where_no_other_part_is():
    shape = (40, 40)
    visible = filled(shape, (10, 10, 20, 20))
    predicted = filled(shape, (5, 5, 35, 35))
    assert np.array_equal(
        postprocess_completion(predicted, visible, np.zeros(shape, bool), stroke_width=2), visible
    )


def test_postprocess_validates_its_inputs():
    with pytest.raises(ValueError, match="empty"):
        postprocess_completion(
            np.zeros((4, 4), bool), np.zeros((4, 4), bool), np.zeros((4, 4), bool), stroke_width=1
        )
    with pytest.raises(ValueError, match="shape"):
        postprocess_completion(
            np.zeros((4, 5), bool), np.ones((4, 4), bool), np.zeros((4, 4), bool), stroke_width=1
        )
