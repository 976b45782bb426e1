"""Checks for the optional dependencies of ``semlayer[diffusion]`` (imports nothing heavy itself)."""

from __future__ import annotations

import importlib

from semlayer.errors import MissingExtraError

REQUIRED = ("torch", "diffusers", "transformers", "safetensors")
"""Modules every generative backend needs (``accelerate`` is needed for training only)."""


def require_extra(what: str, *, modules: tuple[str, ...] = REQUIRED) -> None:
    """Import ``modules`` or raise :class:`MissingExtraError` naming ``semlayer[diffusion]``.

    ``what`` names the feature in the message, e.g. ``"the diffusion segmentation backend"``.
    """
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise MissingExtraError("diffusion", what) from exc
