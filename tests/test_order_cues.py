"""The cue audit's tally (``benchmarks/order_cues.py``) on rows whose counts are known."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_cues_are_tallied_right_wrong_and_silent(benchmark_script):
    rows = [
        {"ok": True, "enclosure": 3.0, "junction": 0.0, "continuation": -1.0},
        {"ok": False, "enclosure": 0.0, "junction": -1.5, "continuation": 1.0},
        {"ok": True, "enclosure": 0.0, "junction": 0.0, "continuation": 0.0},
        {"ok": False, "enclosure": 0.0, "junction": 0.0, "continuation": 0.5},
    ]
    s = benchmark_script("order_cues").summarize(rows)
    assert s["pairs"] == 4
    assert s["enclosure"] == {"votes": 1, "right": 1, "wrong": 0, "share_right": 1.0}
    assert s["junction"] == {"votes": 1, "right": 0, "wrong": 1, "share_right": 0.0}
    assert s["continuation"]["right"] == 2 and s["continuation"]["wrong"] == 1
    assert s["order_right"] == pytest.approx(0.5)
    assert s["order_right_no_evidence"] == {"pairs": 2, "share": 0.5}
    assert s["order_right_evidence_wrong"] == {"pairs": 1, "share": 0.0}


def test_cue_audit_runs_on_a_benchmark_case(benchmark_script):
    case = ROOT / "benchmarks" / "dev"
    first = sorted(p for p in case.iterdir() if (p / "gt.svg").exists())[0]
    rows = benchmark_script("order_cues")._pairs((str(first), "svg"))
    assert rows, "a dev case has overlapping parts"
    assert set(rows[0]) == {"case", "ok", "enclosure", "junction", "continuation"}
