import numpy as np

from semlayer.io.svg_write import coordinate_decimals, path_data
from semlayer.types import VectorPath


def line(p, q):
    p, q = np.asarray(p, float), np.asarray(q, float)
    return np.stack([p, p + (q - p) / 3, p + 2 * (q - p) / 3, q])


def test_lines_are_written_as_L_even_when_rounding_moves_their_handles():
    square = np.stack([line((0, 0), (10.123, 0)), line((10.123, 0), (10.123, 10)), line((10.123, 10), (0, 10)), line((0, 10), (0, 0))])
    d = path_data(VectorPath(subpaths=(square,)), 1)
    assert d == "M0 0L10.1 0L10.1 10L0 10Z"


def test_curves_zero_length_segments_and_open_paths():
    curve = np.array([[[0, 0], [0, 5], [5, 10], [10, 10]], [[10, 10], [10, 10], [10, 10], [10, 10]]], float)
    d = path_data(VectorPath(subpaths=(curve,), closed=False), 2)
    assert d == "M0 0C0 5 5 10 10 10"


def test_decimals_follow_the_view_box_scale():
    assert coordinate_decimals(1.0) == 1  # 512 px view box: 0.1 px
    assert coordinate_decimals(24 / 512) == 3  # 24-unit icon grid
