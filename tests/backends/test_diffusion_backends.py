"""The two diffusion backends inside the pipeline, with tiny random models (CPU, no downloads)."""

from __future__ import annotations

import io
import os
from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage

torch = pytest.importorskip("torch")
pytest.importorskip("diffusers")
pytest.importorskip("transformers")

from semlayer import registry  # noqa: E402
from semlayer.config import PipelineConfig  # noqa: E402
from semlayer.errors import InputError, MissingWeightsError  # noqa: E402
from semlayer.types import VectorPath  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


class OutlineFreeVectorizer:
    """Stands in for the vectorizer so these tests exercise segmentation and completion only."""

    def __init__(self, **options):
        pass

    def vectorize(self, drawing, part):
        return VectorPath(subpaths=())


@pytest.fixture(scope="module", autouse=True)
def fake_vectorizer():
    registry.register("vectorize", "test-no-outline", OutlineFreeVectorizer)


def line_drawing_png(size: int = 128) -> bytes:
    """A square partly hidden by a circle, black strokes on white."""
    from PIL import Image, ImageDraw

    im = Image.new("L", (size, size), 255)
    d = ImageDraw.Draw(im)
    d.rectangle([10, 10, 80, 80], outline=0, width=4, fill=255)
    d.ellipse([50, 50, 120, 120], outline=0, width=4, fill=255)
    buf = io.BytesIO()
    im.save(buf, "PNG")
    return buf.getvalue()


def config(segment: dict | None = None, complete: dict | None = None) -> PipelineConfig:
    cfg = PipelineConfig().with_backends(
        segment="diffusion", complete="diffusion", vectorize="test-no-outline"
    )
    return replace(
        cfg,
        raster=replace(cfg.raster, size=128),
        segment=replace(cfg.segment, options={"tiny": True, "min_part_area": 40, **(segment or {})}),
        complete=replace(cfg.complete, options={"tiny": True, **(complete or {})}),
    )


@pytest.fixture(scope="module")
def icon():
    from semlayer.pipeline import decompose

    return decompose(line_drawing_png(), config=config(complete={"steps": 10}))


def test_segmentation_parts_satisfy_the_protocol(icon):
    drawing, parts = icon.drawing, icon.visible_parts
    assert len(parts) >= 1
    assert [p.id for p in parts] == list(range(len(parts)))
    union = np.zeros(drawing.shape, dtype=np.int32)
    for p in parts:
        assert p.mask.dtype == bool and p.mask.shape == drawing.shape
        assert ndimage.label(p.mask, structure=np.ones((3, 3)))[1] == 1
        union += p.mask
        if p.kind == "closed":
            assert p.face is not None and np.array_equal(p.face, p.mask & ~drawing.ink) and p.face.any()
        else:
            assert not (p.mask & ~drawing.ink).any()
    assert union.max() == 1
    assert (union[drawing.ink] == 1).all()


def test_completion_parts_satisfy_the_protocol(icon):
    parts = {p.id: p for p in icon.visible_parts}
    layers = [layer.part for layer in icon.layers]
    assert sorted(f for part in layers for f in part.fragments) == sorted(parts)
    for part in layers:
        assert part.amodal.dtype == bool and part.amodal.shape == icon.drawing.shape
        assert (part.amodal >= part.visible).all()
        if len(part.fragments) == 1:
            assert part.method == "diffusion"
            others = np.logical_or.reduce(
                [q.mask for i, q in parts.items() if i != part.fragments[0]] or [np.zeros_like(part.visible)]
            )
            assert not (part.amodal & ~part.visible & ~others).any()


def test_completer_directly_returns_one_part_per_visible_part(icon):
    from semlayer.backends.diffusion import make_completer

    parts = list(icon.visible_parts)[:3]
    done = make_completer(tiny=True, steps=2).complete(icon.drawing, parts)
    assert [p.id for p in done] == [p.id for p in parts]
    assert all(p.fragments == (p.id,) and p.method == "diffusion" for p in done)


def test_segmenter_is_deterministic_for_a_seed():
    from semlayer.backends.diffusion import make_segmenter
    from semlayer.config import RasterConfig
    from semlayer.io.read import read_icon
    from semlayer.stages.rasterize import rasterize

    drawing = rasterize(read_icon(line_drawing_png()), config=RasterConfig(size=128))
    a = make_segmenter(tiny=True, steps=3).colourise(drawing)
    b = make_segmenter(tiny=True, steps=3).colourise(drawing)
    assert a.shape == drawing.shape + (3,) and a.dtype == np.uint8
    assert np.array_equal(a, b)


def test_missing_weights_stop_with_one_clear_message(tmp_path, monkeypatch):
    from semlayer.backends.diffusion import make_completer, make_segmenter

    monkeypatch.setenv("SEMLAYER_WEIGHTS", str(tmp_path / "nowhere"))
    with pytest.raises(MissingWeightsError) as seg:
        make_segmenter()
    text = str(seg.value)
    assert "\n" not in text
    for needle in ("FLUX.1-dev", "condition_lora.safetensors", str(tmp_path / "nowhere" / "segmentation")):
        assert needle in text
    with pytest.raises(MissingWeightsError, match="image_encoder") as comp:
        make_completer()
    assert str(tmp_path / "nowhere" / "completion") in str(comp.value)
    (tmp_path / "adapter").mkdir()
    with pytest.raises(MissingWeightsError, match="adapter_config.json"):
        make_segmenter(weights=str(tmp_path / "adapter"))
    with pytest.raises(MissingWeightsError, match="hub id"):
        make_segmenter(weights="semlayer-test/no-such-adapter", local_files_only=True)
    with pytest.raises(MissingWeightsError, match="unet"):
        make_completer(weights="semlayer-test/no-such-model", local_files_only=True)


def test_cli_turns_missing_weights_into_exit_code_2(tmp_path, monkeypatch, capsys):
    from semlayer.cli import main

    monkeypatch.setenv("SEMLAYER_WEIGHTS", str(tmp_path / "nowhere"))
    png = tmp_path / "in.png"
    png.write_bytes(line_drawing_png())
    code = main(["decompose", str(png), "-o", str(tmp_path / "out.svg"), "--backend", "segment=diffusion"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "condition_lora.safetensors" in err


def test_bad_options_are_listed_together():
    from semlayer.backends.diffusion import make_segmenter

    with pytest.raises(InputError) as exc:
        make_segmenter(tiny=True, stepz=3, guidance="lots", resolution=30)
    text = str(exc.value)
    for needle in (
        "unknown option 'stepz'",
        "guidance must be a number",
        "resolution must be a multiple of 16",
    ):
        assert needle in text


@pytest.mark.weights
@pytest.mark.skipif(
    not os.environ.get("SEMLAYER_WEIGHTS"), reason="needs SEMLAYER_WEIGHTS pointing at real weights"
)
def test_real_weights_segment_and_complete():
    from semlayer.pipeline import decompose

    cfg = PipelineConfig().with_backends(segment="diffusion", complete="diffusion")
    icon = decompose(line_drawing_png(512), config=cfg)
    assert len(icon.visible_parts) >= 2
    assert all((layer.part.amodal >= layer.part.visible).all() for layer in icon.layers)
