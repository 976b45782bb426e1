"""``benchmarks/compare.py``: two benchmark runs paired case by case."""

import json

import pytest


def _results(method, values, kind="svg"):
    cases = [
        {"case": name, "stroke_width": 6.0 if k % 2 == 0 else 14.0, **{m: v for m in ("seg_miou", "full_miou")}, "occ_cd": 10 * v,
         "seg_pq": None, "occ_miou": v, "order_acc": v, "fidelity": v}
        for k, (name, v) in enumerate(values.items())
    ]
    return {"runs": [{"method": method, "input": kind, "cases": cases}]}


def test_paired_difference_counts_cases_and_bounds_the_mean(benchmark_script, tmp_path, capsys):
    mod = benchmark_script("compare")
    before = _results("semlayer", {f"c{k}": 0.5 + 0.01 * k for k in range(30)})
    after = _results("semlayer (complete.x=1)", {f"c{k}": 0.52 + 0.01 * k for k in range(29)})  # c29 missing
    s = mod.compare(before, after)
    assert (s["cases"], s["only_before"], s["only_after"]) == (29, 1, 0)
    e = s["metrics"]["seg_miou"]
    assert e["diff"] == pytest.approx(0.02) and e["ci95"] == [pytest.approx(0.02), pytest.approx(0.02)]
    assert (e["better"], e["worse"]) == (29, 0)
    # A smaller distance is better.
    cd = s["metrics"]["occ_cd"]
    assert cd["diff"] == pytest.approx(0.2) and (cd["better"], cd["worse"]) == (0, 29)
    assert s["metrics"]["seg_pq"] is None
    assert mod.compare(before, after, stroke_width=14.0)["cases"] == 14
    # The command line: a table, and exit 2 for a missing run.
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(before))
    b.write_text(json.dumps(after))
    assert mod.main([str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert "29 paired cases" in out and "| seg_miou | 64.00 | 66.00 | +2.00 | +2.00 to +2.00 | 29 | 0 |" in out
    assert mod.main([str(a), str(b), "--input", "png"]) == 2
    assert "no run on png input" in capsys.readouterr().err
