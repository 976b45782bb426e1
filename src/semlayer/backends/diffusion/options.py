"""Backend options (``--option segment.KEY=VALUE``), checked once with every problem listed."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, TypeVar

from semlayer.errors import InputError

DEVICES = ("auto", "cpu", "cuda", "mps")
DTYPES = ("auto", "float32", "bfloat16", "float16")
CFG_MODES = ("auto", "embedded", "true")


@dataclass(frozen=True)
class SegmenterOptions:
    """Options of the ``diffusion`` segmentation backend (EasyControl-style FLUX colouriser)."""

    weights: str | None = None
    """Adapter folder or hub id (``adapter_config.json`` + ``condition_lora.safetensors``);
    default ``$SEMLAYER_WEIGHTS/segmentation``."""
    base: str | None = None
    """FLUX base folder or hub id; default ``<weights>/base`` if present, else the base named
    in ``adapter_config.json``, else ``black-forest-labs/FLUX.1-dev``."""
    device: str = "auto"
    dtype: str = "auto"
    """``auto``: bfloat16 on CUDA, float32 elsewhere."""
    steps: int = 25
    guidance: float = 4.5
    cfg: str = "auto"
    """``embedded``: FLUX.1-dev's distilled guidance input; ``true``: two passes with an empty
    prompt; ``auto``: embedded when the transformer has a guidance embedding."""
    seed: int = 0
    resolution: int = 512
    prompt: str | None = None
    """Default: the prompt recorded in ``adapter_config.json`` at training time."""
    max_sequence_length: int = 512
    min_part_area: int = 16
    """Connected components smaller than this (pixels at drawing resolution) join a neighbour."""
    tiny: bool = False
    """Build a tiny random model from a config instead of loading weights (tests, smoke runs)."""
    local_files_only: bool = False
    """Never reach the hub, only its local cache (also when ``HF_HUB_OFFLINE=1``)."""


@dataclass(frozen=True)
class CompleterOptions:
    """Options of the ``diffusion`` completion backend (pix2gestalt-style latent diffusion)."""

    weights: str | None = None
    """Model folder or hub id (``unet/ vae/ image_encoder/``); default
    ``$SEMLAYER_WEIGHTS/completion``."""
    device: str = "auto"
    dtype: str = "auto"
    steps: int = 50
    guidance: float = 1.0
    """Classifier-free guidance on the CLIP and latent conditions; 1.0 = off."""
    seed: int = 0
    resolution: int = 256
    margin: float = 0.5
    """The crop around a part spans its bounding box grown by this share of its long side."""
    batch_size: int = 8
    max_distance: float | None = None
    ring_width: float | None = None
    connect_radius: float | None = None
    tiny: bool = False
    local_files_only: bool = False


OptionsT = TypeVar("OptionsT")


def parse_options(cls: type[OptionsT], options: dict[str, Any], backend: str) -> OptionsT:
    """Build ``cls`` from ``options``; raise one :class:`InputError` listing every problem."""
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    problems = []
    values: dict[str, Any] = {}
    for key, value in options.items():
        if key not in fields:
            problems.append(f"unknown option {key!r}")
            continue
        default = fields[key].default
        expected = type(default) if default is not None else None
        if key in ("weights", "base", "prompt") and value is not None and not isinstance(value, str):
            value = str(value)
        if expected is bool and not isinstance(value, bool):
            problems.append(f"{key} must be true or false, got {value!r}")
            continue
        if expected is int and (isinstance(value, bool) or not isinstance(value, int)):
            problems.append(f"{key} must be an integer, got {value!r}")
            continue
        if (
            expected is float or key in ("max_distance", "ring_width", "connect_radius")
        ) and value is not None:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                problems.append(f"{key} must be a number, got {value!r}")
                continue
            value = float(value)
        if expected is str and not isinstance(value, str):
            problems.append(f"{key} must be a string, got {value!r}")
            continue
        values[key] = value
    result = cls(**values)  # mistyped options keep their defaults here, to check the rest
    problems.extend(_check_ranges(result))
    if problems:
        accepted = ", ".join(sorted(fields))
        raise InputError(f"{backend} backend: " + "; ".join(problems) + f" (accepted options: {accepted})")
    return result


def _check_ranges(opts: Any) -> list[str]:
    problems = []
    if opts.device not in DEVICES and not str(opts.device).startswith("cuda:"):
        problems.append(f"device must be one of {', '.join(DEVICES)} or cuda:N, got {opts.device!r}")
    if opts.dtype not in DTYPES:
        problems.append(f"dtype must be one of {', '.join(DTYPES)}, got {opts.dtype!r}")
    if opts.steps < 1:
        problems.append(f"steps must be at least 1, got {opts.steps}")
    if opts.resolution < 16 or opts.resolution % 16:
        problems.append(f"resolution must be a multiple of 16 (at least 16), got {opts.resolution}")
    if opts.guidance < 0:
        problems.append(f"guidance must be non-negative, got {opts.guidance}")
    if isinstance(opts, SegmenterOptions):
        if opts.cfg not in CFG_MODES:
            problems.append(f"cfg must be one of {', '.join(CFG_MODES)}, got {opts.cfg!r}")
        if opts.min_part_area < 0:
            problems.append("min_part_area must be non-negative")
    if isinstance(opts, CompleterOptions):
        if opts.margin < 0:
            problems.append("margin must be non-negative")
        if opts.batch_size < 1:
            problems.append("batch_size must be at least 1")
    return problems
