"""``semlayer train``: tiny runs, checkpoints, exact resume, and loading the result in a backend."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("diffusers")
pytest.importorskip("accelerate")

from safetensors.torch import load_file  # noqa: E402

from semlayer.cli import main  # noqa: E402
from semlayer.training.synthetic import write_completion_set, write_segmentation_set  # noqa: E402

COMMON = ["--tiny", "--resolution", "32", "--cpu", "--save-every", "2", "--log-every", "1"]


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def train(task: str, data, out, steps: int, *extra: str) -> None:
    code = main(
        ["train", task, "--data", str(data), "--out", str(out), "--steps", str(steps), *COMMON, *extra]
    )
    assert code == 0


def tensors(path) -> dict:
    return load_file(str(path))


def test_segmentation_training_checkpoints_and_resumes_exactly(tmp_path):
    data = write_segmentation_set(tmp_path / "data", count=3)
    extra = ("--rank", "4", "--lr", "1e-2", "--batch-size", "2")
    train("segmentation", data, tmp_path / "straight", 4, *extra)
    train("segmentation", data, tmp_path / "resumed", 2, *extra)
    train("segmentation", data, tmp_path / "resumed", 4, *extra, "--resume", "latest")

    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    ckpt = resumed / "checkpoints" / "step-000004"
    assert json.loads((ckpt / "trainer_state.json").read_text()) == {"step": 4}
    assert (ckpt / "condition_lora.safetensors").is_file() and (ckpt / "optimizer.bin").is_file()
    a, b = tensors(straight / "condition_lora.safetensors"), tensors(resumed / "condition_lora.safetensors")
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)  # step counter, optimiser and LR state all resumed
    assert any(a[k].abs().sum() > 0 for k in a if k.endswith("up.weight"))  # it did learn something
    config = json.loads((straight / "adapter_config.json").read_text())
    assert config["rank"] == 4 and config["base"] == "tiny" and config["resolution"] == 32

    # The output folder is what the backend loads (the tiny base travels in OUT/base).
    from semlayer.backends.diffusion import make_segmenter
    from semlayer.backends.diffusion.flux_condition import ConditionLoRA

    segmenter = make_segmenter(weights=str(straight), steps=2)
    loaded = segmenter.colorizer.model.lora.state_dict()
    assert all(torch.equal(loaded[k], a[k]) for k in a)
    assert isinstance(segmenter.colorizer.model.lora, ConditionLoRA)


def test_completion_training_checkpoints_and_resumes_exactly(tmp_path):
    data = write_completion_set(tmp_path / "data", count=3)
    extra = ("--lr", "1e-3", "--batch-size", "2")
    train("completion", data, tmp_path / "straight", 3, *extra)
    train("completion", data, tmp_path / "resumed", 2, *extra)
    train(
        "completion",
        data,
        tmp_path / "resumed",
        3,
        *extra,
        "--resume",
        str(tmp_path / "resumed" / "checkpoints" / "step-000002"),
    )
    name = "unet/diffusion_pytorch_model.safetensors"
    a, b = tensors(tmp_path / "straight" / name), tensors(tmp_path / "resumed" / name)
    assert all(torch.equal(a[k], b[k]) for k in a)
    for sub in ("unet", "vae", "image_encoder", "scheduler"):
        assert (tmp_path / "straight" / sub).is_dir()

    from semlayer.backends.diffusion import make_completer
    from semlayer.types import Drawing, VisiblePart

    completer = make_completer(weights=str(tmp_path / "straight"), steps=2)
    assert completer.gestalt.settings.resolution == 32
    ink = np.zeros((40, 40), dtype=bool)
    ink[5:25, 5:25] = True
    ink[15:35, 15:35] = True
    lower = ink.copy()
    lower[15:35, 15:35] = False
    upper = ink & ~lower
    drawing = Drawing(coverage=ink.astype(np.float32), ink=ink, canvas=None, stroke_width=2.0, source=None)  # type: ignore[arg-type]
    done = completer.complete(drawing, [VisiblePart(0, lower), VisiblePart(1, upper)])
    assert [p.id for p in done] == [0, 1] and all((p.amodal >= p.visible).all() for p in done)


def test_training_cli_reports_bad_arguments(tmp_path, capsys):
    assert (
        main(
            [
                "train",
                "segmentation",
                "--data",
                str(tmp_path / "none"),
                "--out",
                str(tmp_path / "o"),
                "--tiny",
            ]
        )
        == 2
    )
    assert "no such folder" in capsys.readouterr().err
    data = write_segmentation_set(tmp_path / "data", count=1)
    assert (
        main(
            [
                "train",
                "segmentation",
                "--data",
                str(data),
                "--out",
                str(tmp_path / "o"),
                "--tiny",
                "--resume",
                "latest",
                "--steps",
                "1",
            ]
        )
        == 2
    )
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["train", "segmentation"]) == 2  # argparse: --data and --out are required
