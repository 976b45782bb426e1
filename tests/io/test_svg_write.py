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


def test_open_subpaths_of_a_closed_path_get_no_closing_segment():
    square = np.stack([line((0, 0), (10, 0)), line((10, 0), (10, 10)), line((10, 10), (0, 10)), line((0, 10), (0, 0))])
    stub = np.stack([line((10, 5), (14, 5))])
    d = path_data(VectorPath(subpaths=(square, stub), open_subpaths=(1,)), 1)
    assert d == "M0 0L10 0L10 10L0 10ZM10 5L14 5"


def test_decimals_follow_the_view_box_scale():
    assert coordinate_decimals(1.0) == 1  # 512 px view box: 0.1 px
    assert coordinate_decimals(24 / 512) == 3  # 24-unit icon grid


def test_straight_segments_are_told_from_curves_at_a_millionth():
    from semlayer.io.svg_write import _lines

    p0, p3 = np.array([10.0, 20.0]), np.array([400.0, -30.0])
    line = np.stack([p0, p0 + (p3 - p0) / 3, p0 + 2 * (p3 - p0) / 3, p3])
    near = line.copy()
    near[1] += 1e-5  # far below a pixel, within a millionth of the coordinates (400)
    bent = line.copy()
    bent[2] += 0.01
    assert _lines(np.stack([line, near, bent])).tolist() == [True, True, False]


def test_quoted_attribute_values_are_escaped():
    from semlayer.io.svg_write import _quoted

    assert _quoted("closed") == '"closed"'
    assert _quoted('a<b & "c">') == '"a&lt;b &amp; &quot;c&quot;&gt;"'
