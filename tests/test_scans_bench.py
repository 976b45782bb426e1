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
