"""Fine-tuning of the completion UNet (the VAE and CLIP image encoder stay frozen).

Paper settings as defaults: 50,000 steps at learning rate 1e-5, 256 px, noise prediction.
The base (``--base``) is a folder or hub id with ``unet/ vae/ image_encoder/`` (default
``lambdalabs/sd-image-variations-diffusers``); a 4-channel base UNet gets its 9 inputs with
the new channels at zero weight. Output (``--out``) is the folder the ``diffusion``
completion backend loads: ``unet/ vae/ image_encoder/ scheduler/ semlayer_completion.json``
plus ``checkpoints/step-N/``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from semlayer.backends.diffusion.gestalt import Gestalt, GestaltSettings, load_components, save_components
from semlayer.backends.diffusion.tiny import tiny_gestalt_components
from semlayer.backends.diffusion.weights import COMPLETION_HELP, DEFAULT_COMPLETION_BASE, resolve
from semlayer.training.datasets import CompletionData

DEFAULT_STEPS = 50_000
DEFAULT_LR = 1e-5
UNET_FILE = "diffusion_pytorch_model.safetensors"


@dataclass(frozen=True)
class CompletionOptions:
    data: Path
    base: str | None = None
    tiny: bool = False
    resolution: int = 256
    condition_dropout: float = 0.05
    gradient_checkpointing: bool = False
    dtype: torch.dtype = torch.float32
    """dtype of the frozen VAE and CLIP encoder; the UNet trains in float32."""
    local_files_only: bool = False


class CompletionTask:
    """:class:`semlayer.training.loop.Task` for the completion UNet."""

    def __init__(self, options: CompletionOptions) -> None:
        self.options = options
        self.data = CompletionData(options.data, resolution=options.resolution)
        if options.tiny:
            components = tiny_gestalt_components(seed=0)
        else:
            name = options.base or DEFAULT_COMPLETION_BASE
            source = resolve(name, Path(name), COMPLETION_HELP)
            components = load_components(
                source, dtype=torch.float32, local_files_only=options.local_files_only, widen=True
            )
        settings = GestaltSettings(resolution=options.resolution, condition_dropout=options.condition_dropout)
        self.gestalt = Gestalt.from_components(
            components, settings=settings, device=torch.device("cpu"), dtype=options.dtype, train_unet=True
        )
        self.gestalt.unet.requires_grad_(True)
        if options.gradient_checkpointing:
            self.gestalt.unet.enable_gradient_checkpointing()

    def trainable(self) -> nn.Module:
        return self.gestalt.unet

    def setup(self, device: torch.device) -> None:
        self.gestalt.device = device
        self.gestalt.vae.to(device)
        self.gestalt.image_encoder.to(device)

    def __len__(self) -> int:
        return len(self.data)

    def loss(self, module: nn.Module, indices: list[int], generator: torch.Generator) -> torch.Tensor:
        samples = [self.data[i] for i in indices]
        occluded = torch.from_numpy(np.stack([s.occluded for s in samples]))
        visible = torch.from_numpy(np.stack([s.visible for s in samples]))
        whole = torch.from_numpy(np.stack([s.whole for s in samples]))
        return self.gestalt.noise_prediction_loss(occluded, visible, whole, generator=generator, unet=module)

    def save_weights(self, module: nn.Module, folder: Path) -> None:
        module.save_pretrained(folder / "unet", safe_serialization=True)

    def load_weights(self, module: nn.Module, folder: Path) -> None:
        from safetensors.torch import load_file

        files = sorted((folder / "unet").glob("*.safetensors"))
        if not files:
            raise FileNotFoundError(f"no {UNET_FILE} in {folder / 'unet'}")
        state: dict[str, torch.Tensor] = {}
        for file in files:  # one file, or the shards of a large UNet
            state.update(load_file(str(file)))
        module.load_state_dict(state, strict=True)

    def save_final(self, module: nn.Module, out: Path) -> None:
        save_components(self.gestalt, out, unet=module)
