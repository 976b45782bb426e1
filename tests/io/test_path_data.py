"""Path data cut at its first error, as SVG says a renderer draws it."""

import numpy as np
import pytest

from semlayer.io.path_data import valid_prefix


@pytest.mark.parametrize(
    "d",
    [
        "M10 10L20 20",
        "M10,10,20,20z",
        "m1 2 3 4 5 6",  # implicit lineto after moveto
        "M0 0a5 5 0 0110 10z",  # arc flags need no separator
        "M0 0 a5 5 0 1 0 10 10",
        "M0 0h10v10H0z M5 5",
        "M0 0zm1 1l2 2",
        "M1-2.5.5e1 3",  # signs, a dot and an exponent end numbers
        "",
        "  ",
    ],
)
def test_valid_path_data_is_kept_whole(d):
    assert valid_prefix(d) == (d, None)


@pytest.mark.parametrize(
    ("d", "prefix", "error"),
    [
        ("M0 0L10 10 x 5", "M0 0L10 10", 11),  # not a command
        ("L10 10", "", 0),  # must start with a moveto
        ("M10 10L20", "M10 10", 6),  # a segment short of its numbers is dropped whole
        ("M10 10 20 20,", "M10 10 20 20", 12),  # a comma with nothing after it
        ("M1e2.5 3", "M1e2.5", 7),  # 3 alone is half a lineto
        ("M0 0Z5 5", "M0 0Z", 5),  # numbers after a closepath
        ("M0 0C1 1 2 2", "M0 0", 4),
        ("M0 0a5 5 0 2 0 10 10", "M0 0", 4),  # an arc's flag is 0 or 1
        ("M,0 0", "", 0),
    ],
)
def test_path_data_is_cut_before_the_segment_holding_its_first_error(d, prefix, error):
    assert valid_prefix(d) == (prefix, error)


SQUARE_THEN_JUNK = "M43 43L469 43L469 469L43 469Z M60 60L80 80 80"  # the last lineto lacks a y


def test_a_path_with_an_error_is_drawn_up_to_it_by_either_renderer(monkeypatch):
    from semlayer import decompose
    from tests.conftest import skia_or_skip

    skia_or_skip()
    from semlayer.io.read import read_icon
    from semlayer.stages.rasterize import rasterize

    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512"><path fill="none" stroke="#000" '
        f'stroke-width="6" d="{SQUARE_THEN_JUNK}"/></svg>'
    ).encode()
    clean = svg.replace(b" 80\"/>", b"\"/>")
    inks = []
    for renderer in ("skia", "fallback"):
        monkeypatch.setenv("SEMLAYER_RENDERER", renderer)
        icon = read_icon(svg)
        assert any("path data with an error drawn up to it" in w for w in icon.warnings)
        ink = rasterize(icon).ink
        assert np.array_equal(ink, rasterize(read_icon(clean)).ink)
        inks.append(ink)
    assert inks[0].sum() > 1000
    a, b = inks
    assert (a & b).sum() / (a | b).sum() > 0.97
    monkeypatch.setenv("SEMLAYER_RENDERER", "skia")
    assert len(decompose(svg).layers) >= 1  # skia alone drew nothing: "SVG draws nothing"
