"""The training-set readers (no torch): format checks, samples, the batch schedule."""

from __future__ import annotations

import json

import numpy as np
import pytest

from semlayer.data.palette import PALETTE
from semlayer.errors import InputError
from semlayer.training.datasets import CompletionData, SegmentationData, batch_indices
from semlayer.training.synthetic import CAPTION, write_completion_set, write_segmentation_set


def test_segmentation_samples_have_the_training_shapes(tmp_path):
    folder = write_segmentation_set(tmp_path / "seg", count=3)
    data = SegmentationData(folder, resolution=64)
    assert len(data) == 3 and data.most_common_caption() == CAPTION
    sample = data[0]
    assert sample.source.shape == (3, 64, 64) and sample.source.dtype == np.float32
    assert sample.source.min() >= -1 and sample.source.max() <= 1
    assert sample.source.min() < -0.5  # dark strokes survive the area down-sampling
    # Nearest resampling keeps the target's colours flat: only palette colours and white.
    colours = {tuple(c) for c in np.round((sample.target.reshape(3, -1).T + 1) * 127.5).astype(int)}
    assert colours <= set(PALETTE) | {(255, 255, 255)}


def test_completion_samples_have_the_training_shapes(tmp_path):
    folder = write_completion_set(tmp_path / "comp", count=3)
    data = CompletionData(folder, resolution=32)
    sample = data[1]
    assert sample.occluded.shape == (3, 32, 32)
    assert sample.visible.shape == sample.whole.shape == (1, 32, 32)
    assert set(np.unique(sample.whole)) <= {0.0, 1.0}
    assert (sample.visible <= sample.whole).all() and sample.visible.sum() < sample.whole.sum()
    rows = [json.loads(line) for line in (folder / "index.jsonl").read_text().splitlines()]
    assert all(0.1 <= r["hidden_fraction"] <= 0.8 for r in rows)


def test_index_problems_are_listed_together(tmp_path):
    folder = write_segmentation_set(tmp_path / "seg", count=2)
    lines = (folder / "index.jsonl").read_text().splitlines()
    bad = json.loads(lines[1])
    bad["target"] = "target/missing.png"
    del bad["caption"]
    (folder / "index.jsonl").write_text(
        lines[0]
        + "\n"
        + json.dumps(bad)
        + "\n{not json\n"
        + json.dumps({**bad, "source": "../x.png", "caption": 3})
        + "\n"
    )
    with pytest.raises(InputError) as exc:
        SegmentationData(folder)
    text = str(exc.value)
    for needle in (
        "line 2: target/missing.png not found",
        "line 2: missing 'caption'",
        "line 3: not JSON",
        "line 4: 'source' leaves the data folder",
        "line 4: 'caption' has type int",
    ):
        assert needle in text
    with pytest.raises(InputError, match="no index.jsonl"):
        CompletionData(tmp_path)


def test_batch_schedule_is_a_function_of_the_step():
    n, bs = 10, 3
    first_epoch = [i for s in range(3) for i in batch_indices(s, n=n, batch_size=bs, seed=1)] + batch_indices(
        3, n=n, batch_size=bs, seed=1
    )[:1]
    assert sorted(first_epoch) == list(range(n))  # every sample once per epoch
    assert batch_indices(7, n=n, batch_size=bs, seed=1) == batch_indices(7, n=n, batch_size=bs, seed=1)
    assert batch_indices(0, n=n, batch_size=bs, seed=1) != batch_indices(0, n=n, batch_size=bs, seed=2)
    # Two processes split a global batch without overlap.
    a = batch_indices(0, n=n, batch_size=2, seed=0, rank=0, world=2)
    b = batch_indices(0, n=n, batch_size=2, seed=0, rank=1, world=2)
    assert not set(a) & set(b)
