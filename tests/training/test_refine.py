"""Training examples of the learned refiner, and its training run (torch only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from semlayer.backends.learned import features as ft
from semlayer.training.refine import examples_of_case

DEV = Path(__file__).resolve().parents[2] / "benchmarks" / "dev"
CASES = [DEV / "flat-color-icons--camera--sw6", DEV / "flat-color-icons--advance--sw6"]


def test_examples_of_a_case_hold_the_inputs_the_truth_and_the_upper_area():
    from semlayer.data.cases import load_case

    ex = examples_of_case((str(CASES[0]), "svg"))
    n = len(ex["x"])
    assert n >= 1
    assert ex["x"].shape == (n, len(ft.CHANNELS), ft.RESOLUTION, ft.RESOLUTION) and ex["x"].dtype == np.uint8
    assert ex["y"].shape == ex["weight"].shape == (n, ft.RESOLUTION, ft.RESOLUTION)
    x = ex["x"] / 255.0
    canvas = x[:, ft.CHANNELS.index("canvas")]
    assert (canvas > 0).all(axis=(1, 2)).any() or canvas.max() == 1.0
    assert (ex["weight"] > 0).any(axis=(1, 2)).all()  # every example has area under upper parts
    # The truth covers what shows of the part, and the parts above are never below it.
    visible, above = x[:, 0], x[:, ft.CHANNELS.index("above")]
    assert (ex["y"][visible > 0.99] > 200).mean() > 0.95
    assert not ((above > 0.51) & (visible > 0.51)).any()  # disjoint (bytes round 0.5 up)
    case = load_case(CASES[0])
    assert n <= len(case.gt_amodal)


@pytest.mark.slow
def test_semlayer_train_refiner_writes_weights_the_backend_loads(tmp_path):
    pytest.importorskip("torch")
    from semlayer.backends.learned.net import RefinerNet
    from semlayer.cli import main

    cases = tmp_path / "cases"
    cases.mkdir()
    for c in CASES:
        (cases / c.name).symlink_to(c)
    out = tmp_path / "w" / "refiner.npz"
    code = main(["train", "refiner", "--cases", str(cases), "--input", "svg", "--out", str(out), "--epochs", "1", "--jobs", "1"])
    assert code == 0
    net = RefinerNet.load(out, len(ft.CHANNELS))
    assert net(np.zeros((1, len(ft.CHANNELS), 16, 16), np.float32)).shape == (1, 16, 16)


def test_semlayer_train_refiner_names_a_missing_folder(tmp_path, capsys):
    pytest.importorskip("torch")
    from semlayer.cli import main

    assert main(["train", "refiner", "--cases", str(tmp_path / "nothing"), "--out", str(tmp_path / "w.npz")]) == 2
    assert "no such folder" in capsys.readouterr().err
