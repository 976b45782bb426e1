"""Mask helpers: the disk sweep gives the distance transform's pixels exactly."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from semlayer.backends.classical import masks


def _edt_dilate(mask: np.ndarray, radius: float) -> np.ndarray:
    return ndimage.distance_transform_edt(~np.pad(mask, 20))[20:-20, 20:-20] <= radius


def _edt_erode(mask: np.ndarray, radius: float) -> np.ndarray:
    return ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1] > radius


@pytest.mark.parametrize("radius", [0.5, 1.0, 1.5, 2.2361, 3.0, 3.07, 6.2, 12.0, 15.5])
def test_dilate_and_erode_match_the_distance_transform(radius):
    rng = np.random.default_rng(int(radius * 100))
    for density in (0.01, 0.2, 0.9):
        mask = rng.random((37, 53)) < density
        mask[0, 0] = True
        np.testing.assert_array_equal(masks.dilate(mask, radius), _edt_dilate(mask, radius))
        np.testing.assert_array_equal(masks.erode(mask, radius), _edt_erode(mask, radius))


def test_dilate_a_point_is_a_disk_and_small_arrays_work():
    point = np.zeros((21, 21), bool)
    point[10, 10] = True
    disk = masks.dilate(point, 3.0)
    assert disk.sum() == 29  # the lattice points within 3 of the centre
    np.testing.assert_array_equal(disk[7:14, 7:14], masks.disk(3.0))
    one = np.ones((1, 1), bool)
    assert masks.dilate(one, 5.0).tolist() == [[True]]
    assert masks.erode(one, 0.5).tolist() == [[True]] and masks.erode(one, 1.0).tolist() == [[False]]


def test_a_radius_a_hair_short_of_a_lattice_distance_keeps_its_ring_of_pixels():
    # Half a stroke width measured 5.9999 px where it is 6: the pixels 3 px away still count.
    from semlayer.geometry.contours import dilate as contour_dilate
    from semlayer.geometry.contours import shape_from_painted

    rng = np.random.default_rng(5)
    mask = rng.random((41, 47)) < 0.3
    for exact in (3.0, np.sqrt(10.0), 5.0):
        short = exact - 0.0001
        np.testing.assert_array_equal(masks.dilate(mask, short), masks.dilate(mask, exact))
        np.testing.assert_array_equal(masks.erode(mask, short), masks.erode(mask, exact))
        np.testing.assert_array_equal(masks.disk(short), masks.disk(exact))
        np.testing.assert_array_equal(contour_dilate(mask, short), contour_dilate(mask, exact))
        np.testing.assert_array_equal(shape_from_painted(mask, 2 * short), shape_from_painted(mask, 2 * exact))
    assert masks.disk(2.9999).sum() == 29
