"""The default install never imports torch; without the extra the backends say what to install.

Each check runs in a fresh interpreter, since this test session may already hold torch.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

NO_TORCH_SCRIPT = textwrap.dedent(
    """
    import io, json, sys
    import numpy as np
    from PIL import Image, ImageDraw

    import semlayer, semlayer.cli, semlayer.config, semlayer.pipeline
    import semlayer.backends.diffusion          # the lazy entry point of the extra
    import semlayer.backends.diffusion.masks    # numpy-only helpers
    import semlayer.training, semlayer.training.cli, semlayer.training.datasets, semlayer.training.synthetic
    from semlayer import registry
    from semlayer.cli import main
    from semlayer.config import PipelineConfig
    from semlayer.pipeline import decompose
    from semlayer.types import AmodalPart, VectorPath, VisiblePart

    created = []
    for stage in ("segment", "complete", "vectorize"):
        for name in registry.names(stage):
            if name == "diffusion":
                continue
            try:
                registry.create(stage, name)
                created.append(stage + "." + name)
            except (ImportError, TypeError, ValueError):
                pass  # a backend that is not written yet, or needs options

    class Seg:
        def segment(self, drawing):
            return [VisiblePart(id=0, mask=drawing.ink.copy(), kind="open")]

    class Comp:
        def complete(self, drawing, parts):
            return [AmodalPart(id=p.id, visible=p.mask, amodal=p.mask, kind=p.kind, fragments=(p.id,)) for p in parts]

    class Vec:
        def __init__(self, **options):
            pass
        def vectorize(self, drawing, part):
            return VectorPath(subpaths=())

    registry.register("segment", "fake", lambda **o: Seg())
    registry.register("complete", "fake", lambda **o: Comp())
    registry.register("vectorize", "fake", Vec)
    im = Image.new("L", (64, 64), 255)
    ImageDraw.Draw(im).rectangle([8, 8, 40, 40], outline=0, width=3)
    buf = io.BytesIO(); im.save(buf, "PNG")
    fakes = PipelineConfig().with_backends(segment="fake", complete="fake", vectorize="fake")
    icon = decompose(buf.getvalue(), config=fakes)
    main(["backends"])
    help_code = main(["train", "--help"])
    heavy = sorted(m for m in ("torch", "diffusers", "transformers", "accelerate") if m in sys.modules)
    print(json.dumps({"heavy": heavy, "created": created, "layers": len(icon.layers), "help": help_code}))
    """
)

BLOCKED_TORCH_SCRIPT = textwrap.dedent(
    """
    import json, sys
    sys.modules["torch"] = None  # as if semlayer[diffusion] were not installed
    from semlayer.errors import MissingExtraError
    from semlayer.backends.diffusion import make_completer, make_segmenter
    messages = []
    for factory in (make_segmenter, make_completer):
        try:
            factory(tiny=True)
        except MissingExtraError as exc:
            messages.append(str(exc))
    from semlayer.cli import main
    code = main(["train", "segmentation", "--data", ".", "--out", "/nonexistent"])
    print(json.dumps({"messages": messages, "train_code": code}))
    """
)


def run(script: str) -> tuple[dict, str]:
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


def test_default_pipeline_cli_and_registry_never_import_torch():
    result, _ = run(NO_TORCH_SCRIPT)
    assert result["heavy"] == []
    assert result["layers"] == 1
    assert result["help"] == 0


def test_without_the_extra_the_backends_name_it():
    result, stderr = run(BLOCKED_TORCH_SCRIPT)
    assert len(result["messages"]) == 2
    for text in result["messages"]:
        assert "pip install 'semlayer[diffusion]'" in text
    assert "segmentation backend" in result["messages"][0] and "completion backend" in result["messages"][1]
    assert result["train_code"] == 2
    assert "semlayer[diffusion]" in stderr and len(stderr.strip().splitlines()) == 1
