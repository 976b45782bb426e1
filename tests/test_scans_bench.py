"""``benchmarks/scans.py`` on a two-icon Iconify set: a scan reads like the clean bitmap."""

import re

from tests.conftest import iconify_set, load_benchmark


def test_scans_of_two_line_icons_read_like_their_clean_bitmaps(tmp_path, capsys):
    path = iconify_set(tmp_path, {
        "ring": '<g fill="none" stroke="currentColor" stroke-width="2"><circle cx="8" cy="12" r="5"/>'
                '<rect x="14" y="7" width="7" height="10"/></g>',
        "box": '<g fill="none" stroke="currentColor" stroke-width="2"><rect x="3" y="3" width="18" '
               'height="18" rx="2"/><path d="M3 9h18"/></g>',
    })
    assert load_benchmark("scans").main([str(path), "--jobs", "1", "--limit", "0"]) == 0
    out = capsys.readouterr().out
    clean, scan = (re.search(rf"^{key}: (.*)$", out, re.M).group(1) for key in ("clean", "scan"))
    for line in (clean, scan):
        assert line.startswith("2 icons, 0 failed")
        assert float(re.search(r"fidelity mean ([0-9.]+)", line).group(1)) > 0.93
        # the scan's stroke width is measured within 3 % of the declared 2 units
        assert float(re.search(r"stroke width error ([0-9.]+) %", line).group(1)) < 3.0
    assert "warned not line art: 0" in scan  # evened paper, widths of one stroke
    assert "more parts than the clean PNG: 0 of 2" in out


def test_a_scan_whose_pixels_are_not_in_the_view_box_proportion(tmp_path, capsys):
    """20 x 21 units at 173 px: the scan's 165 x 173 pixels are compared in their own frame."""
    import json

    path = tmp_path / "icons.json"
    ring = '<circle cx="10" cy="10.5" r="6" fill="none" stroke="currentColor" stroke-width="2"/>'
    path.write_text(json.dumps({"width": 20, "height": 20, "icons": {"ring": {"body": ring, "height": 21}}}))
    assert load_benchmark("scans").main([str(path), "--jobs", "1", "--limit", "0", "--px", "173"]) == 0
    out = capsys.readouterr().out
    for key in ("clean", "scan"):
        line = re.search(rf"^{key}: (.*)$", out, re.M).group(1)
        assert line.startswith("1 icons, 0 failed")
        assert float(re.search(r"fidelity mean ([0-9.]+)", line).group(1)) > 0.9
