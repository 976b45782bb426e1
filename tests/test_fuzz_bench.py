"""``benchmarks/fuzz.py``: a few mutated inputs, each decomposed or refused, none failing."""

import random
from pathlib import Path

from tests.conftest import load_benchmark

ROOT = Path(__file__).resolve().parent.parent


def test_a_short_fuzz_run_finds_nothing(capsys):
    assert load_benchmark("fuzz").main(["--runs", "8", "--seed", "3", "--timeout", "60"]) == 0
    out = capsys.readouterr().out
    assert "8 inputs:" in out and "0 unclear message, 0 failed, 0 out of time" in out


def test_refusal_messages_must_be_one_plain_line(capsys):
    fuzz = load_benchmark("fuzz")
    assert not fuzz._unclear("SVG draws nothing (no ink after rasterizing at 128x128)")
    assert fuzz._unclear("")
    assert fuzz._unclear("npm failed:\nlog")
    assert fuzz._unclear("not a readable image (cannot identify image file <_io.BytesIO object at 0x7f5172ae1580>)")
    assert fuzz.main(["--runs", "4", "--seed", "5", "--messages"]) == 0
    assert "refused" in capsys.readouterr().out


def test_mutations_change_the_document():
    fuzz = load_benchmark("fuzz")
    rng = random.Random(1)
    text = (ROOT / "examples" / "camera.svg").read_text()
    assert sum(fuzz.mutate_svg(text, rng) != text for _ in range(20)) >= 15
    assert len({fuzz.random_bitmap(rng)[:8] for _ in range(20)}) > 1
