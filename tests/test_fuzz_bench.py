"""``benchmarks/fuzz.py``: a few mutated inputs, each decomposed or refused, none failing."""

import random
from pathlib import Path

from tests.conftest import load_benchmark

ROOT = Path(__file__).resolve().parent.parent


def test_a_short_fuzz_run_finds_nothing(capsys):
    assert load_benchmark("fuzz").main(["--runs", "8", "--seed", "3", "--timeout", "60"]) == 0
    out = capsys.readouterr().out
    assert "8 inputs:" in out and "0 failed, 0 out of time" in out


def test_mutations_change_the_document():
    fuzz = load_benchmark("fuzz")
    rng = random.Random(1)
    text = (ROOT / "examples" / "camera.svg").read_text()
    assert sum(fuzz.mutate_svg(text, rng) != text for _ in range(20)) >= 15
    assert len({fuzz.random_bitmap(rng)[:8] for _ in range(20)}) > 1
