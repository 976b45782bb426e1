"""``benchmarks/library.py`` on a two-icon Iconify set: its fidelity and layer tallies."""

import re
from pathlib import Path

from tests.conftest import iconify_set, load_benchmark

ROOT = Path(__file__).resolve().parent.parent


def test_a_line_icon_and_a_solid_glyph_are_tallied(tmp_path, capsys):
    path = iconify_set(tmp_path, {
        # a stroked ring and a square beside it: line art, drawn by strokes
        "ring": '<g fill="none" stroke="currentColor" stroke-width="2"><circle cx="8" cy="12" r="5"/>'
                '<rect x="14" y="7" width="7" height="10"/></g>',
        # a solid bar thicker than any stroke: an all-ink part, drawn by its filled outline
        "bar": '<path fill="currentColor" d="M3 10h18v4H3z"/>',
    })
    assert load_benchmark("library").main([str(path), "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert "2 icons, 0 failed" in out
    layers, filled = map(int, re.search(r"(\d+) layers, (\d+) \(", out).groups())
    assert layers >= 3 and 1 <= filled < layers
    fidelity = float(re.search(r"fidelity mean ([0-9.]+)", out).group(1))
    assert fidelity > 0.9


def test_a_png_whose_pixels_are_not_in_the_view_box_proportion(tmp_path, capsys):
    """20 x 21 units at 173 px is a 165 x 173 PNG (164.8 wide in proportion): the icon is
    compared in the PNG's own frame, not failed for a canvas a pixel wider."""
    import json

    path = tmp_path / "icons.json"
    ring = '<circle cx="10" cy="10.5" r="6" fill="none" stroke="currentColor" stroke-width="2"/>'
    path.write_text(json.dumps({"width": 20, "height": 20, "icons": {"ring": {"body": ring, "height": 21}}}))
    assert load_benchmark("library").main([str(path), "--jobs", "1", "--png", "173"]) == 0
    out = capsys.readouterr().out
    assert "1 icons, 0 failed" in out
    assert float(re.search(r"fidelity mean ([0-9.]+)", out).group(1)) > 0.9


def test_a_body_that_uses_xlink_without_declaring_it_is_read(tmp_path):
    """Iconify's bodies use ``xlink:href`` (a ``<use>`` of a gradient or a shape) without
    declaring the prefix, which its renderer adds: logos' google-developers-icon was
    failed as malformed XML."""
    import json

    from semlayer.pipeline import decompose

    body = ('<defs><path id="b" d="M4 12a8 8 0 1 0 16 0a8 8 0 1 0-16 0" fill="none" stroke="currentColor" '
            'stroke-width="2"/></defs><use xlink:href="#b"/>')
    path = tmp_path / "icons.json"
    path.write_text(json.dumps({"width": 24, "height": 24, "icons": {"ring": {"body": body}}}))
    ((name, svg),) = load_benchmark("library").sample_icons(str(path), 0, 0)
    icon = decompose(svg.encode())
    assert name == "ring" and len(icon.layers) == 1
