"""``benchmarks/true_order.py``: pins from the true order, and its summary."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_true_pins_hold_the_true_order_and_the_rerun_follows_it(benchmark_script):
    mod = benchmark_script("true_order")
    first = sorted(p for p in (ROOT / "benchmarks" / "dev").iterdir() if (p / "gt.svg").exists())[0]
    row = mod._case((str(first), "svg"))
    assert row["pins"] > 0
    assert row["true"]["order_acc"] == pytest.approx(1.0)
    assert set(row["own"]) >= set(mod.METRICS)


def test_summary_means_per_case(benchmark_script):
    mod = benchmark_script("true_order")
    rows = [
        {"own": {m: 0.5 for m in mod.METRICS}, "true": {m: 1.0 for m in mod.METRICS}},
        {"own": {**{m: 0.7 for m in mod.METRICS}, "occ_miou": None}, "true": {m: 0.0 for m in mod.METRICS}},
    ]
    s = mod.summarize(rows)
    assert s["own"]["seg_miou"] == pytest.approx(0.6)
    assert s["own"]["occ_miou"] == pytest.approx(0.5)
    assert s["true"]["order_acc"] == pytest.approx(0.5)
