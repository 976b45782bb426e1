"""The cue audit's tally (``benchmarks/order_cues.py``) on rows whose counts are known."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_cues_are_tallied_right_wrong_and_silent(benchmark_script):
    rows = [
        {"ok": True, "seam_only": False, "enclosure": 3.0, "junction": 0.0, "continuation": -1.0},
        {"ok": False, "seam_only": True, "enclosure": 0.0, "junction": -1.5, "continuation": 1.0},
        {"ok": True, "seam_only": True, "enclosure": 0.0, "junction": 0.0, "continuation": 0.0},
        {"ok": False, "seam_only": False, "enclosure": 0.0, "junction": 0.0, "continuation": 0.5},
        {"ok": True, "seam_only": True, "enclosure": 2.0, "junction": 0.0, "continuation": 0.0},
    ]
    s = benchmark_script("order_cues").summarize(rows)
    assert s["pairs"] == 5
    assert s["enclosure"] == {"votes": 2, "right": 2, "wrong": 0, "share_right": 1.0}
    assert s["junction"] == {"votes": 1, "right": 0, "wrong": 1, "share_right": 0.0}
    assert s["continuation"]["right"] == 2 and s["continuation"]["wrong"] == 1
    assert s["order_right"] == pytest.approx(0.6)
    assert s["order_right_no_evidence"] == {"pairs": 2, "share": 0.5}
    assert s["order_right_evidence_wrong"] == {"pairs": 1, "share": 0.0}
    assert s["order_right_seam_only"]["pairs"] == 3
    assert s["order_right_seam_only"]["share"] == pytest.approx(2 / 3)
    assert s["order_right_overlapping_faces"] == {"pairs": 2, "share": 0.5}


def test_cue_audit_runs_on_a_benchmark_case(benchmark_script):
    case = ROOT / "benchmarks" / "dev"
    first = sorted(p for p in case.iterdir() if (p / "gt.svg").exists())[0]
    rows = benchmark_script("order_cues")._pairs((str(first), "svg"))
    assert rows, "a dev case has overlapping parts"
    assert set(rows[0]) == {"case", "ok", "seam_only", "enclosure", "junction", "continuation"}


def test_abutting_squares_overlap_only_along_their_seam(benchmark_script):
    """Two squares that share a side: their true shapes (fill plus half the stroke) overlap
    in a strip one stroke wide, which the audit calls a seam; a square on a larger one is
    not a seam."""
    from semlayer.backends.classical.masks import erode

    depth = benchmark_script("order_cues").SEAM_DEPTH
    w = 6.0
    a = np.zeros((128, 128), bool)
    b = np.zeros_like(a)
    a[20:80, 17:63] = True  # x 20..60 plus half the stroke
    b[20:80, 57:103] = True  # x 60..100 plus half the stroke
    assert (a & b).any() and not erode(a & b, depth * w).any()
    c = np.zeros_like(a)
    c[30:70, 30:90] = True
    assert erode(a & c, depth * w).any()
