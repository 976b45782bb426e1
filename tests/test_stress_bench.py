"""``benchmarks/stress.py``: big and deep inputs, each decomposed or refused, none failing."""

from tests.conftest import load_benchmark


def test_small_stress_inputs_all_go_through_or_are_refused(capsys):
    stress = load_benchmark("stress")
    assert stress.main(["--scale", "0.02", "--timeout", "60"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(stress.inputs(0.02)) == 10
    assert all(": decomposed in " in line or ": refused in " in line for line in lines)


def test_full_size_inputs_are_as_big_as_named():
    docs = load_benchmark("stress").inputs(1.0)
    assert docs["spiral of 100,000 segments"].count(b" L") == 99_999
    assert docs["groups nested 5,000 deep"].count(b"<g>") == 5_000
    assert docs["100 separate rings"].count(b"<circle") == 100
