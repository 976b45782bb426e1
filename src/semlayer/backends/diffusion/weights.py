"""Where the generative backends find their weights, and the one message when they are missing.

Layout (see also ``docs/diffusion.md``)::

    $SEMLAYER_WEIGHTS/                 default: ~/.cache/semlayer/weights
      segmentation/                    written by `semlayer train segmentation --out ...`
        adapter_config.json            LoRA rank/alpha, block counts, prompt, resolution, base id
        condition_lora.safetensors     the condition-branch LoRA (q/k/v of the condition tokens)
        base/                          optional: a FLUX.1-dev folder in diffusers layout
                                       (transformer/ vae/ text_encoder/ text_encoder_2/
                                        tokenizer/ tokenizer_2/ scheduler/)
      completion/                      written by `semlayer train completion --out ...`
        unet/                          UNet2DConditionModel, 9 input channels
        vae/                           AutoencoderKL
        image_encoder/                 CLIPVisionModelWithProjection
        scheduler/                     optional: DDPM/DDIM scheduler config
        semlayer_completion.json       optional: resolution and mask encoding

Either folder may also be given as a Hugging Face hub id holding the same layout; hub ids are
read through the local hub cache (downloaded only when the machine is online and
``local_files_only`` is false).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, TypeVar

from semlayer.errors import MissingWeightsError

DEFAULT_FLUX_BASE = "black-forest-labs/FLUX.1-dev"
DEFAULT_COMPLETION_BASE = "lambdalabs/sd-image-variations-diffusers"
"""The usual starting point of completion training: SD image variations (CLIP image
embedding through cross-attention; the model Zero-1-to-3 and pix2gestalt were tuned from)."""

SEGMENTATION_HELP = (
    "the diffusion segmentation backend needs the FLUX.1-dev base transformer (diffusers layout: "
    "transformer/ vae/ text_encoder/ text_encoder_2/ tokenizer/ tokenizer_2/ scheduler/; hub id "
    f"{DEFAULT_FLUX_BASE}, gated: accept its licence and log in) and the semlayer colourisation "
    "adapter (adapter_config.json + condition_lora.safetensors, made by `semlayer train "
    "segmentation`); put the adapter in {root}/segmentation and the base in "
    "{root}/segmentation/base, or pass --option segment.weights=DIR --option segment.base=DIR_OR_HUB_ID"
)
COMPLETION_HELP = (
    "the diffusion completion backend needs a pix2gestalt-style completion model: a folder with "
    "unet/ (UNet2DConditionModel with 9 input channels), vae/ (AutoencoderKL) and image_encoder/ "
    "(CLIPVisionModelWithProjection), made by `semlayer train completion --base "
    f"{DEFAULT_COMPLETION_BASE}`; put it in {{root}}/completion or pass "
    "--option complete.weights=DIR_OR_HUB_ID"
)


def weights_root() -> Path:
    """``$SEMLAYER_WEIGHTS`` or ``~/.cache/semlayer/weights``."""
    env = os.environ.get("SEMLAYER_WEIGHTS")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "semlayer" / "weights"


def missing(help_text: str, detail: str) -> MissingWeightsError:
    """The one-line error: what is missing, what to obtain and where to put it."""
    text = help_text.format(root=weights_root())
    detail = " ".join(str(detail).split())[:300]
    return MissingWeightsError(f"{detail}; {text}")


@dataclass(frozen=True)
class Source:
    """A model location: a local folder or a hub id."""

    value: str
    local: bool

    @property
    def path(self) -> Path:
        return Path(self.value).expanduser()

    def describe(self) -> str:
        return f"folder {self.path}" if self.local else f"hub id {self.value!r}"


def looks_like_hub_id(value: str) -> bool:
    """``owner/name`` with no path-like parts (and not an existing path)."""
    if Path(value).expanduser().exists() or value.startswith((".", "/", "~")) or "\\" in value:
        return False
    parts = value.split("/")
    return len(parts) == 2 and all(parts)


def resolve(value: str | None, default_folder: Path, help_text: str) -> Source:
    """The source named by an option value, or the default folder; raises when neither exists."""
    if value is None:
        if default_folder.is_dir():
            return Source(str(default_folder), True)
        raise missing(help_text, f"no weights folder at {default_folder}")
    if Path(value).expanduser().is_dir():
        return Source(str(Path(value).expanduser()), True)
    if looks_like_hub_id(value):
        return Source(value, False)
    raise missing(help_text, f"weights folder {value} does not exist")


T = TypeVar("T")


def load_or_explain(
    loader: Callable[..., T], source: Source, help_text: str, *, subfolder: str | None = None, **kwargs: Any
) -> T:
    """``loader(source, subfolder=..., **kwargs)`` with missing files turned into one clear error.

    ``loader`` is a ``from_pretrained``-style callable (diffusers or transformers).
    """
    where = f"{source.describe()}" + (f", subfolder {subfolder}/" if subfolder else "")
    if source.local:
        folder = source.path / subfolder if subfolder else source.path
        if not folder.is_dir():
            raise missing(help_text, f"{where} not found")
    if subfolder is not None:
        kwargs["subfolder"] = subfolder
    if not source.local and not kwargs.get("local_files_only"):
        # The hub cache first: a cached model loads without touching the network.
        try:
            return loader(source.value, **{**kwargs, "local_files_only": True})
        except (OSError, ValueError):
            pass
    try:
        return loader(source.value, **kwargs)
    except (OSError, ValueError) as exc:
        if not _is_missing_file_error(exc):
            raise
        raise missing(help_text, f"could not load {where}: {_first_line(exc)}") from exc


def _is_missing_file_error(exc: BaseException) -> bool:
    """True for the not-found / offline / gated errors of diffusers, transformers and the hub."""
    if isinstance(exc, (FileNotFoundError, OSError)) and not isinstance(exc, PermissionError):
        return True
    text = str(exc).lower()
    return any(word in text for word in ("not found", "does not appear", "offline", "connect", "gated"))


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
