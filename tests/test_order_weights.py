"""The order-weight evaluation (``benchmarks/order_weights.py``) on cases whose answers are known."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def _two_parts(mod, *, upper_is_inside: bool):
    # No coverage terms, a tie-break that prefers part 0 above; part 1 lies inside part 0's
    # box, and the truth says 1 is above 0 (or the reverse).
    zero = np.zeros((2, 2))
    inside = np.array([[0.0, -1.0], [1.0, 0.0]])
    tie = np.array([[0.0, 0.2], [0.0, 0.0]])
    cues = {"evidence": zero, "inside": inside, "completed": zero, "hull": zero}
    pairs = [(1, 0)] if upper_is_inside else [(0, 1)]
    return mod.CaseOrder("c", 2, (), tie, cues, 6.0, pairs)


def test_accuracy_follows_the_weights(benchmark_script):
    mod = benchmark_script("order_weights")
    right, wrong = _two_parts(mod, upper_is_inside=True), _two_parts(mod, upper_is_inside=False)
    with_box = mod.accuracy([right, wrong], {"inside": 144.0})
    assert with_box == {"pairs": 2, "pooled": 0.5, "case_mean": 0.5}
    assert mod.accuracy([right], {"inside": 144.0})["pooled"] == 1.0
    assert mod.accuracy([right], {"inside": 0.0})["pooled"] == 0.0  # the tie-break decides
    # Scaled by the stroke width squared (the previous version's units): 0.01 * 36 > 0.2.
    assert mod.accuracy([right], {"inside": 0.01}, per_stroke_width_squared=True)["pooled"] == 1.0
    assert mod.accuracy([right], {"inside": 0.001}, per_stroke_width_squared=True)["pooled"] == 0.0


def test_settings_hold_the_defaults_and_each_cue_off(benchmark_script):
    mod = benchmark_script("order_weights")
    runs = mod.settings(["1,2,3,4"])
    labels = [r[0] for r in runs]
    assert labels[0] == "default" and "no hull" in labels and labels[-1] == "1,2,3,4"
    assert runs[-1][1] == {"evidence": 1.0, "inside": 2.0, "completed": 3.0, "hull": 4.0}
    with pytest.raises(SystemExit, match="4 comma-separated"):
        mod.settings(["1,2"])


def test_weight_evaluation_runs_on_a_benchmark_case(benchmark_script):
    case = ROOT / "benchmarks" / "dev"
    first = sorted(p for p in case.iterdir() if (p / "gt.svg").exists())[0]
    c = benchmark_script("order_weights")._case((str(first), "svg"))
    assert c.pairs, "a dev case has overlapping parts"
    assert set(c.cues) == {"evidence", "inside", "completed", "hull"}
    for m in c.cues.values():
        assert m.shape == (c.n, c.n)
        np.testing.assert_allclose(m, -m.T)  # every cue is antisymmetric
