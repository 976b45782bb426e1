"""Stage backends and their registration.

Built in: ``classical`` segmentation and completion (the CPU default, no weights), the
baselines the benchmark compares against (``faces`` segmentation, ``none`` and ``convex``
completion), the ``fit`` and ``potrace`` vectorizers, and the ``diffusion`` segmentation and
completion backends of the ``semlayer[diffusion]`` extra, imported only when selected.
"""

from __future__ import annotations

import importlib
from typing import Any

from semlayer import registry


def _lazy(module: str, attr: str):
    """A factory that imports ``module`` only when called; its ``target`` attribute returns
    what it builds, for :func:`semlayer.registry.check`."""

    def target():
        return getattr(importlib.import_module(module), attr)

    def factory(**options: Any):
        return target()(**options)

    factory.__qualname__ = f"{module}.{attr}"
    factory.target = target  # type: ignore[attr-defined]
    return factory


def register_builtin() -> None:
    registry.register("segment", "classical", _lazy("semlayer.backends.classical.segment", "ClassicalSegmenter"))
    registry.register("segment", "faces", _lazy("semlayer.backends.baselines", "FacesSegmenter"))
    registry.register("segment", "diffusion", _lazy("semlayer.backends.diffusion", "make_segmenter"))
    registry.register("complete", "classical", _lazy("semlayer.backends.classical.complete", "ClassicalCompleter"))
    registry.register("complete", "refined", _lazy("semlayer.backends.learned.completer", "RefinedCompleter"))
    registry.register("complete", "none", _lazy("semlayer.backends.baselines", "NoCompletion"))
    registry.register("complete", "convex", _lazy("semlayer.backends.baselines", "ConvexHullCompletion"))
    registry.register("complete", "diffusion", _lazy("semlayer.backends.diffusion", "make_completer"))
    registry.register("vectorize", "fit", _lazy("semlayer.backends.vectorize", "FitVectorizer"))
    registry.register("vectorize", "potrace", _lazy("semlayer.backends.vectorize", "PotraceVectorizer"))
    registry.register("vectorize", "reuse", _lazy("semlayer.backends.reuse", "ReuseVectorizer"))
