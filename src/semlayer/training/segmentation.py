"""Training of the colourisation model: only the condition-branch LoRA learns.

Paper settings as defaults: 40,000 steps at learning rate 1e-4, 512 px, flow matching.
Output (``--out``) is the folder the ``diffusion`` segmentation backend loads::

    OUT/adapter_config.json
    OUT/condition_lora.safetensors
    OUT/base/                  only for --tiny runs: the tiny random base, so OUT is loadable
    OUT/checkpoints/step-N/
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from semlayer.backends.diffusion.colorize import (
    Colorizer,
    ColorizerSettings,
    load_base,
    save_base,
)
from semlayer.backends.diffusion.flux_condition import ConditionedFlux, ConditionLoRA
from semlayer.backends.diffusion.tiny import tiny_flux_components
from semlayer.backends.diffusion.weights import (
    DEFAULT_FLUX_BASE,
    SEGMENTATION_HELP,
    resolve,
)
from semlayer.training.datasets import SegmentationData

DEFAULT_STEPS = 40_000
DEFAULT_LR = 1e-4


@dataclass(frozen=True)
class SegmentationOptions:
    data: Path
    base: str | None = None
    tiny: bool = False
    resolution: int = 512
    rank: int = 128
    guidance: float = 3.5
    """Value fed to a guidance-distilled base's guidance embedding during training."""
    caption_dropout: float = 0.1
    gradient_checkpointing: bool = False
    dtype: torch.dtype = torch.float32
    """dtype of the frozen base (bfloat16 on GPUs); the LoRA always trains in float32."""
    local_files_only: bool = False


class SegmentationTask:
    """:class:`semlayer.training.loop.Task` for the colourisation LoRA."""

    def __init__(self, options: SegmentationOptions) -> None:
        self.options = options
        self.data = SegmentationData(options.data, resolution=options.resolution)
        if options.tiny:
            components = tiny_flux_components(seed=0)
            base_name = "tiny"
        else:
            base_name = options.base or DEFAULT_FLUX_BASE
            source = resolve(base_name, Path(base_name), SEGMENTATION_HELP)
            components = load_base(source, dtype=options.dtype, local_files_only=options.local_files_only)
        self.components = components
        settings = ColorizerSettings(
            resolution=options.resolution,
            condition_resolution=options.resolution,
            max_sequence_length=8 if options.tiny else 512,
        )
        self.colorizer = Colorizer.from_components(
            components, rank=options.rank, settings=settings, dtype=options.dtype
        )
        lora = self.colorizer.model.lora
        lora.config = replace(lora.config, base=base_name, prompt=self.data.most_common_caption())
        self.colorizer.model.gradient_checkpointing = options.gradient_checkpointing

    def trainable(self) -> nn.Module:
        return self.colorizer.model

    def setup(self, device: torch.device) -> None:
        c = self.colorizer
        c.device = device
        for module in (c.vae, c.text_encoder, c.text_encoder_2, c.model.transformer):
            module.to(device)
        c.model.lora.to(device)

    def __len__(self) -> int:
        return len(self.data)

    def loss(self, module: nn.Module, indices: list[int], generator: torch.Generator) -> torch.Tensor:
        samples = [self.data[i] for i in indices]
        source = torch.from_numpy(np.stack([s.source for s in samples]))
        target = torch.from_numpy(np.stack([s.target for s in samples]))
        return self.colorizer.flow_matching_loss(
            source,
            target,
            [s.caption for s in samples],
            generator=generator,
            model=module,
            guidance=self.options.guidance,
            caption_dropout=self.options.caption_dropout,
        )

    def save_weights(self, module: nn.Module, folder: Path) -> None:
        _lora(module).save(folder)

    def load_weights(self, module: nn.Module, folder: Path) -> None:
        _lora(module).load_weights(folder)

    def save_final(self, module: nn.Module, out: Path) -> None:
        _lora(module).save(out)
        if self.options.tiny:
            save_base(self.components, out / "base")


def _lora(module: nn.Module) -> ConditionLoRA:
    if not isinstance(module, ConditionedFlux):
        raise TypeError(f"expected the ConditionedFlux module, got {type(module).__name__}")
    return module.lora
