"""Amodal completion as image-conditioned latent diffusion (pix2gestalt-style, the paper's Sec. 3.3).

The UNet sees ``concat(z_t, z_occ, m_vis)``: the noisy latent (4 channels), the VAE latent of
the occluded line drawing (4) and the visible mask resized to latent size (1) = 9 input
channels, and attends to the CLIP image embedding of the occluded image (``(B, 1, D)``)
through cross-attention. Training minimises ``|| eps - eps_theta(z_t, t, c) ||^2`` (DDPM);
inference runs DDIM. The complete shape is encoded as an image: its painted region black on
white, like the line drawings (``whole = 1 - 2 * mask`` in [-1, 1]); decoded images map back
to a mask by their mean channel value (< 0 = inside).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from semlayer.backends.diffusion._torch import move, randn

CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)
SETTINGS_FILE = "semlayer_completion.json"
IN_CHANNELS = 9


@dataclass(frozen=True)
class GestaltSettings:
    resolution: int = 256
    condition_dropout: float = 0.05
    """Training: share of samples whose CLIP and latent conditions are zeroed (enables CFG)."""
    format: str = "semlayer-completion/1"

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2) + "\n"

    @classmethod
    def from_file(cls, path: Path) -> "GestaltSettings":
        data = json.loads(path.read_text())
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in data.items() if k in known})


def mask_to_image(mask: torch.Tensor) -> torch.Tensor:
    """``(B, 1, R, R)`` mask in [0, 1] -> RGB ``(B, 3, R, R)`` in [-1, 1], region black on white."""
    return (1.0 - 2.0 * mask).expand(-1, 3, -1, -1)


def image_to_probability(image: torch.Tensor) -> torch.Tensor:
    """Decoded ``(B, 3, R, R)`` in [-1, 1] -> inside-probability ``(B, R, R)`` in [0, 1]."""
    return ((1.0 - image.float().mean(dim=1)) * 0.5).clamp(0.0, 1.0)


def widen_conv_in(unet: nn.Module, in_channels: int = IN_CHANNELS) -> nn.Module:
    """Give ``unet`` ``in_channels`` inputs; new channels start at zero weight (the base's
    behaviour is unchanged at initialisation, as in InstructPix2Pix)."""
    old = unet.conv_in
    if old.in_channels == in_channels:
        return unet
    if old.in_channels > in_channels:
        raise ValueError(
            f"the UNet takes {old.in_channels} input channels; the completion model needs "
            f"{in_channels} (noisy latent 4 + occluded latent 4 + mask 1)"
        )
    new = nn.Conv2d(in_channels, old.out_channels, old.kernel_size, old.stride, old.padding)
    with torch.no_grad():
        new.weight.zero_()
        new.weight[:, : old.in_channels] = old.weight
        new.bias.copy_(old.bias)
    unet.conv_in = new.to(old.weight.device, old.weight.dtype)
    unet.register_to_config(in_channels=in_channels)
    return unet


class Gestalt:
    """The completion model: UNet, VAE, CLIP image encoder and the DDPM noise schedule."""

    def __init__(
        self,
        unet: nn.Module,
        vae: nn.Module,
        image_encoder: nn.Module,
        *,
        scheduler_config: dict[str, Any],
        settings: GestaltSettings,
        device: torch.device,
        dtype: torch.dtype,
        train_unet: bool = False,
    ) -> None:
        from diffusers import DDPMScheduler

        if unet.config.in_channels != IN_CHANNELS:
            raise ValueError(
                f"completion UNet must take {IN_CHANNELS} input channels, has {unet.config.in_channels}"
            )
        self.unet = unet
        self.vae = vae
        self.image_encoder = image_encoder
        cfg = {k: v for k, v in scheduler_config.items() if not k.startswith("_")}
        cfg["prediction_type"] = "epsilon"
        self.train_scheduler = DDPMScheduler.from_config(cfg)
        self.settings = settings
        self.device = device
        self.dtype = dtype
        for module in (vae, image_encoder):
            module.requires_grad_(False)
            move(module, device, dtype)
        if train_unet:
            unet.to(device=device, dtype=torch.float32)
        else:
            unet.requires_grad_(False)
            move(unet, device, dtype)

    @classmethod
    def from_components(cls, components: dict[str, Any], **kwargs: Any) -> "Gestalt":
        return cls(
            components["unet"],
            components["vae"],
            components["image_encoder"],
            scheduler_config=components.get("scheduler_config", {}),
            **kwargs,
        )

    @property
    def vae_scale_factor(self) -> int:
        return 2 ** (len(self.vae.config.block_out_channels) - 1)

    # -- conditioning ---------------------------------------------------------------------

    @torch.no_grad()
    def clip_embedding(self, images: torch.Tensor) -> torch.Tensor:
        """CLIP image embedding ``(B, 1, D)`` of RGB ``(B, 3, R, R)`` in [-1, 1]."""
        size = int(self.image_encoder.config.image_size)
        x = (images.to(self.device, torch.float32) + 1.0) * 0.5
        x = F.interpolate(x, size=(size, size), mode="bicubic", align_corners=False, antialias=True)
        mean = torch.tensor(CLIP_MEAN, device=self.device).view(1, 3, 1, 1)
        std = torch.tensor(CLIP_STD, device=self.device).view(1, 3, 1, 1)
        x = ((x.clamp(0, 1) - mean) / std).to(self.dtype)
        return self.image_encoder(pixel_values=x).image_embeds.unsqueeze(1)

    @torch.no_grad()
    def encode(self, images: torch.Tensor, *, generator: torch.Generator | None = None) -> torch.Tensor:
        """RGB ``(B, 3, R, R)`` -> scaled latents ``(B, 4, R/f, R/f)`` (a sample when a
        generator is given, else the mode)."""
        dist = self.vae.encode(images.to(self.device, self.dtype)).latent_dist
        z = (
            dist.mode()
            if generator is None
            else dist.mean + dist.std * randn(tuple(dist.mean.shape), generator, self.device, dist.mean.dtype)
        )
        return z * self.vae.config.scaling_factor

    @torch.no_grad()
    def decode(self, latents: torch.Tensor) -> torch.Tensor:
        return self.vae.decode((latents / self.vae.config.scaling_factor).to(self.dtype)).sample.clamp(-1, 1)

    def conditions(self, occluded: torch.Tensor, visible: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Concat condition ``(B, 5, r, r)`` (occluded latent + mask at latent size) and CLIP
        context ``(B, 1, D)``. ``occluded``: ``(B, 3, R, R)`` in [-1, 1]; ``visible``:
        ``(B, 1, R, R)`` in [0, 1]."""
        z_occ = self.encode(occluded)
        mask = F.interpolate(visible.to(self.device, torch.float32), size=z_occ.shape[-2:], mode="area")
        concat = torch.cat([z_occ.float(), mask], dim=1)
        return concat, self.clip_embedding(occluded)

    # -- training -------------------------------------------------------------------------

    def noise_prediction_loss(
        self,
        occluded: torch.Tensor,
        visible: torch.Tensor,
        whole: torch.Tensor,
        *,
        generator: torch.Generator,
        unet: nn.Module | None = None,
    ) -> torch.Tensor:
        """The paper's L = || eps - eps_theta(concat(z_t, z_occ, m_vis), t, c_clip) ||^2.

        ``occluded`` ``(B, 3, R, R)`` in [-1, 1]; ``visible`` and ``whole`` ``(B, 1, R, R)``
        in [0, 1]; ``t`` uniform over the DDPM steps and ``eps`` from ``generator``.
        """
        unet = unet if unet is not None else self.unet
        b = occluded.shape[0]
        concat, context = self.conditions(occluded, visible)
        z0 = self.encode(mask_to_image(whole.to(self.device, torch.float32)), generator=generator).float()
        drop = (torch.rand(b, generator=generator) < self.settings.condition_dropout).to(self.device)
        keep = (~drop).float()
        concat = concat * keep.view(b, 1, 1, 1)
        context = context * keep.view(b, 1, 1).to(context.dtype)
        n_steps = self.train_scheduler.config.num_train_timesteps
        t = torch.randint(0, n_steps, (b,), generator=generator).to(self.device)
        eps = randn(tuple(z0.shape), generator, self.device, torch.float32)
        z_t = self.train_scheduler.add_noise(z0, eps, t)
        unet_dtype = next(unet.parameters()).dtype
        pred = unet(
            torch.cat([z_t, concat], dim=1).to(unet_dtype), t, encoder_hidden_states=context.to(unet_dtype)
        ).sample
        return F.mse_loss(pred.float(), eps)

    # -- inference ------------------------------------------------------------------------

    @torch.no_grad()
    def complete(
        self,
        occluded: torch.Tensor,
        visible: torch.Tensor,
        *,
        steps: int = 50,
        guidance: float = 1.0,
        generator: torch.Generator,
    ) -> torch.Tensor:
        """Inside-probability ``(B, R, R)`` of each complete shape (DDIM, ``steps`` steps).

        ``occluded``: ``(B, 3, R, R)`` in [-1, 1]; ``visible``: ``(B, 1, R, R)`` in [0, 1].
        ``guidance`` > 1 mixes in a pass with zeroed conditions (classifier-free guidance).
        """
        from diffusers import DDIMScheduler

        scheduler = DDIMScheduler.from_config(self.train_scheduler.config)
        scheduler.set_timesteps(steps, device=self.device)
        concat, context = self.conditions(occluded, visible)
        b = occluded.shape[0]
        f = self.vae_scale_factor
        r = self.settings.resolution // f
        z = randn((b, 4, r, r), generator, self.device, torch.float32) * scheduler.init_noise_sigma
        cfg = guidance != 1.0
        if cfg:
            concat = torch.cat([torch.zeros_like(concat), concat])
            context = torch.cat([torch.zeros_like(context), context])
        dtype = self.dtype
        for t in scheduler.timesteps:
            z_in = torch.cat([z, z]) if cfg else z
            z_in = scheduler.scale_model_input(z_in, t)
            eps = self.unet(
                torch.cat([z_in, concat], dim=1).to(dtype), t, encoder_hidden_states=context.to(dtype)
            ).sample
            eps = eps.float()
            if cfg:
                e_u, e_c = eps.chunk(2)
                eps = e_u + guidance * (e_c - e_u)
            z = scheduler.step(eps, t, z).prev_sample
        return image_to_probability(self.decode(z))


# -- loading and saving ------------------------------------------------------------------------


def load_components(
    source: Any, *, dtype: torch.dtype, local_files_only: bool = False, widen: bool = False
) -> dict[str, Any]:
    """UNet, VAE, CLIP image encoder and scheduler config from a folder or hub id
    (a :class:`weights.Source`); ``widen`` gives a 4-channel base UNet its 9 inputs."""
    from diffusers import AutoencoderKL, DDPMScheduler, UNet2DConditionModel
    from transformers import CLIPVisionModelWithProjection

    from semlayer.backends.diffusion.weights import COMPLETION_HELP, load_or_explain

    kw = {"local_files_only": local_files_only}
    unet = load_or_explain(
        UNet2DConditionModel.from_pretrained,
        source,
        COMPLETION_HELP,
        subfolder="unet",
        torch_dtype=dtype,
        **kw,
    )
    if widen:
        unet = widen_conv_in(unet)
    elif unet.config.in_channels != IN_CHANNELS:
        from semlayer.backends.diffusion.weights import missing

        raise missing(
            COMPLETION_HELP,
            f"the UNet in {source.describe()} takes {unet.config.in_channels} input channels, not {IN_CHANNELS} "
            "(is it a base model rather than a trained completion model?)",
        )
    parts = {
        "unet": unet,
        "vae": load_or_explain(
            AutoencoderKL.from_pretrained, source, COMPLETION_HELP, subfolder="vae", torch_dtype=dtype, **kw
        ),
        "image_encoder": load_or_explain(
            CLIPVisionModelWithProjection.from_pretrained,
            source,
            COMPLETION_HELP,
            subfolder="image_encoder",
            torch_dtype=dtype,
            **kw,
        ),
    }
    try:
        parts["scheduler_config"] = dict(DDPMScheduler.load_config(source.value, subfolder="scheduler", **kw))
    except (OSError, ValueError):
        parts["scheduler_config"] = dict(
            DDPMScheduler(beta_schedule="scaled_linear", beta_start=0.00085, beta_end=0.012).config
        )
    settings_file = source.path / SETTINGS_FILE if source.local else None
    if settings_file is not None and settings_file.is_file():
        parts["settings"] = GestaltSettings.from_file(settings_file)
    return parts


def save_components(gestalt: Gestalt, folder: str | Path, *, unet: nn.Module | None = None) -> None:
    """Write ``unet/ vae/ image_encoder/ scheduler/ semlayer_completion.json`` into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (unet if unet is not None else gestalt.unet).save_pretrained(folder / "unet", safe_serialization=True)
    gestalt.vae.save_pretrained(folder / "vae", safe_serialization=True)
    gestalt.image_encoder.save_pretrained(folder / "image_encoder", safe_serialization=True)
    gestalt.train_scheduler.save_pretrained(folder / "scheduler")
    (folder / SETTINGS_FILE).write_text(gestalt.settings.to_json())
