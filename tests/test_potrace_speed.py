"""``benchmarks/potrace_speed.py`` on one dev case: both tracers agree, and it says so."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_speed_benchmark_finds_no_differing_mask(capsys):
    spec = importlib.util.spec_from_file_location("potrace_speed", ROOT / "benchmarks" / "potrace_speed.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main([str(ROOT / "benchmarks" / "dev"), "--limit", "1", "--input", "svg", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "differing 0" in out and "ratio" in out
