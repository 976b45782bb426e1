"""The amodal loss breakdown (``benchmarks/amodal_losses.py``) on inputs whose answers are known."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def _box(y0, y1, x0, x1, shape=(60, 60)):
    m = np.zeros(shape, dtype=bool)
    m[y0:y1, x0:x1] = True
    return m


def test_false_positives_are_told_apart_by_where_they_lie(benchmark_script):
    kind = benchmark_script("amodal_losses").false_positive_kind
    gt = np.stack([_box(0, 20, 0, 60), _box(30, 60, 0, 60)])
    left, right = _box(0, 20, 0, 25), _box(0, 20, 40, 60)
    assert kind(right, gt, left, 3.0) == "fragment, apart"
    assert kind(_box(0, 20, 27, 60), gt, left, 3.0) == "fragment, adjacent"
    assert kind(_box(30, 60, 0, 60), gt, None, 3.0) == "unmatched part"
    assert kind(_box(21, 29, 0, 60), gt, None, 3.0) == "background"
    assert kind(_box(10, 40, 0, 60), gt, None, 3.0) == "mixed"


def test_groups_share_the_loss_of_their_kind(benchmark_script):
    rows = [
        {"full": False, "method": "bridge", "amodal": 0.5, "visible": 0.9, "none": 0.4, "bound": 1.0, "hidden_recall": 0.2, "precision": 1.0},
        {"full": False, "method": "visible", "amodal": 0.9, "visible": 0.9, "none": 0.9, "bound": 0.9, "hidden_recall": None, "precision": None},
        {"full": True, "method": "visible", "amodal": 1.0, "visible": 1.0, "none": 1.0, "bound": 1.0, "hidden_recall": None, "precision": None},
    ]
    s = benchmark_script("amodal_losses").summarize([{"case": "a", "parts": rows, "false_positives": ["background", "mixed", "background"]}])
    bridge = s["groups"][("partly hidden", "bridge")]
    assert bridge["n"] == 1 and bridge["amodal"] == pytest.approx(0.5)
    assert bridge["loss"] == pytest.approx(0.5 / 0.6)
    assert s["groups"][("partly hidden", "visible")]["loss"] == pytest.approx(0.1 / 0.6)
    assert s["groups"][("partly hidden", "visible")]["hidden_recall"] is None
    assert s["groups"][("fully visible", "visible")]["loss"] == 0.0
    assert s["false_positives"] == {"background": 2, "mixed": 1}


def test_breakdown_runs_on_a_benchmark_case(benchmark_script):
    folder = sorted(p for p in (ROOT / "benchmarks" / "dev").iterdir() if (p / "gt.svg").exists())[0]
    out = benchmark_script("amodal_losses")._case((str(folder), "svg"))
    assert out["parts"], "a dev case has matched parts"
    for row in out["parts"]:
        assert set(row) == {"full", "method", "amodal", "visible", "none", "bound", "hidden_recall", "precision"}
        for key in ("amodal", "visible", "none", "bound"):
            assert 0.0 <= row[key] <= 1.0
        # The bound completes within the constraint: it never scores below no completion.
        assert row["bound"] >= row["none"] - 1e-9
