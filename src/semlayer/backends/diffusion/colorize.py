"""Segmentation as colourisation: the FLUX model with the condition branch, its flow-matching
loss and its sampler.

Flow matching (the paper's Sec. 3.2): ``z_t = t * eps + (1 - t) * x0`` for ``t`` in [0, 1],
the transformer predicts the velocity ``v = eps - x0``; sampling integrates
``dz/dt = v`` from ``t = 1`` (noise) to ``t = 0`` with Euler steps on FLUX's shifted schedule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from semlayer.backends.diffusion._torch import move, randn
from semlayer.backends.diffusion.flux_condition import (
    AdapterConfig,
    ConditionCache,
    ConditionedFlux,
    ConditionLoRA,
    adapter_config_for,
    condition_ids,
    image_ids,
    pack_latents,
    unpack_latents,
)

FLUX_SCHEDULER_DEFAULTS = {
    "shift": 3.0,
    "use_dynamic_shifting": True,
    "base_image_seq_len": 256,
    "max_image_seq_len": 4096,
    "base_shift": 0.5,
    "max_shift": 1.15,
}


def flow_sigmas(steps: int, image_seq_len: int, scheduler_config: dict[str, Any]) -> np.ndarray:
    """Noise levels ``(steps + 1,)`` from near 1 down to 0, FLUX's shifted schedule.

    With dynamic shifting the shift ``mu`` grows linearly with the number of image tokens
    between ``(base_image_seq_len, base_shift)`` and ``(max_image_seq_len, max_shift)`` and
    ``sigma -> e^mu / (e^mu + 1 / sigma - 1)``; otherwise a constant ``shift``.
    """
    if steps < 1:
        raise ValueError(f"steps must be at least 1, got {steps}")
    cfg = {**FLUX_SCHEDULER_DEFAULTS, **{k: v for k, v in scheduler_config.items() if v is not None}}
    sigmas = np.linspace(1.0, 1.0 / steps, steps)
    if cfg["use_dynamic_shifting"]:
        slope = (cfg["max_shift"] - cfg["base_shift"]) / (
            cfg["max_image_seq_len"] - cfg["base_image_seq_len"]
        )
        mu = cfg["base_shift"] + slope * (image_seq_len - cfg["base_image_seq_len"])
        sigmas = math.exp(mu) / (math.exp(mu) + (1.0 / sigmas - 1.0))
    else:
        shift = float(cfg["shift"])
        sigmas = shift * sigmas / (1.0 + (shift - 1.0) * sigmas)
    return np.append(sigmas, 0.0)


@dataclass(frozen=True)
class ColorizerSettings:
    resolution: int = 512
    condition_resolution: int = 512
    max_sequence_length: int = 512
    position_offset: tuple[float, float, float] = (1.0, 0.0, 0.0)


class Colorizer:
    """The whole colourisation model: conditioned transformer, VAE and the two text encoders."""

    def __init__(
        self,
        model: ConditionedFlux,
        vae: nn.Module,
        text_encoder: nn.Module,
        tokenizer: Any,
        text_encoder_2: nn.Module,
        tokenizer_2: Any,
        *,
        scheduler_config: dict[str, Any],
        settings: ColorizerSettings,
        device: torch.device,
        dtype: torch.dtype,
    ) -> None:
        self.model = model
        self.vae = vae
        self.text_encoder = text_encoder
        self.tokenizer = tokenizer
        self.text_encoder_2 = text_encoder_2
        self.tokenizer_2 = tokenizer_2
        self.scheduler_config = dict(scheduler_config)
        self.settings = settings
        self.device = device
        self.dtype = dtype
        for module in (model.transformer, vae, text_encoder, text_encoder_2):
            module.requires_grad_(False)
            move(module, device, dtype)
        model.lora.to(device=device, dtype=torch.float32)
        self._prompt_cache: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}

    # -- construction ---------------------------------------------------------------------

    @classmethod
    def from_components(
        cls,
        components: dict[str, Any],
        *,
        lora: ConditionLoRA | None = None,
        rank: int = 128,
        settings: ColorizerSettings | None = None,
        device: torch.device | str = "cpu",
        dtype: torch.dtype = torch.float32,
        attention: str = "split",
    ) -> "Colorizer":
        """From a dict as returned by :func:`tiny.tiny_flux_components` or :func:`load_base`;
        a fresh LoRA of ``rank`` when ``lora`` is None."""
        settings = settings or ColorizerSettings()
        transformer = components["transformer"]
        if lora is None:
            lora = ConditionLoRA(
                adapter_config_for(
                    transformer,
                    rank=rank,
                    alpha=float(rank),
                    position_offset=settings.position_offset,
                    resolution=settings.resolution,
                    condition_resolution=settings.condition_resolution,
                )
            )
        model = ConditionedFlux(transformer, lora, attention=attention)
        return cls(
            model,
            components["vae"],
            components["text_encoder"],
            components["tokenizer"],
            components["text_encoder_2"],
            components["tokenizer_2"],
            scheduler_config=components.get("scheduler_config", {}),
            settings=settings,
            device=torch.device(device),
            dtype=dtype,
        )

    @property
    def vae_scale_factor(self) -> int:
        return 2 ** (len(self.vae.config.block_out_channels) - 1)

    @property
    def adapter_config(self) -> AdapterConfig:
        return self.model.lora.config

    # -- encoders -------------------------------------------------------------------------

    @torch.no_grad()
    def encode_prompt(self, prompts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        """T5 token embeddings ``(B, L, joint_dim)`` and CLIP pooled ``(B, pooled_dim)``;
        cached per prompt (a fixed prompt is encoded once)."""
        embeds, pooled = [], []
        for prompt in prompts:
            if prompt not in self._prompt_cache:
                if len(self._prompt_cache) > 256:
                    self._prompt_cache.clear()
                self._prompt_cache[prompt] = self._encode_one(prompt)
            e, p = self._prompt_cache[prompt]
            embeds.append(e)
            pooled.append(p)
        return torch.cat(embeds), torch.cat(pooled)

    def _encode_one(self, prompt: str) -> tuple[torch.Tensor, torch.Tensor]:
        clip_len = min(int(self.tokenizer.model_max_length), 77)
        ids = self.tokenizer(
            [prompt], padding="max_length", max_length=clip_len, truncation=True, return_tensors="pt"
        ).input_ids.to(self.device)
        pooled = self.text_encoder(ids, output_hidden_states=False).pooler_output
        t5_len = min(self.settings.max_sequence_length, int(self.tokenizer_2.model_max_length))
        ids2 = self.tokenizer_2(
            [prompt], padding="max_length", max_length=t5_len, truncation=True, return_tensors="pt"
        ).input_ids.to(self.device)
        embeds = self.text_encoder_2(ids2, output_hidden_states=False)[0]
        return embeds.to(self.dtype), pooled.to(self.dtype)

    def encode_images(
        self, images: torch.Tensor, *, sample: bool = False, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """RGB ``(B, 3, R, R)`` in [-1, 1] -> normalised latents ``(B, c, R/f, R/f)``."""
        with torch.no_grad():
            dist = self.vae.encode(images.to(self.device, self.dtype)).latent_dist
            if sample:
                z = dist.mean + dist.std * randn(
                    tuple(dist.mean.shape), generator, self.device, dist.mean.dtype
                )
            else:
                z = dist.mode()
        shift = self.vae.config.shift_factor or 0.0
        return (z - shift) * self.vae.config.scaling_factor

    @torch.no_grad()
    def decode_latents(self, latents: torch.Tensor) -> torch.Tensor:
        """Normalised latents -> RGB ``(B, 3, R, R)`` in [-1, 1]."""
        shift = self.vae.config.shift_factor or 0.0
        z = latents / self.vae.config.scaling_factor + shift
        return self.vae.decode(z.to(self.dtype)).sample.clamp(-1, 1)

    def _ids(self, latent_hw: tuple[int, int], cond_hw: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
        rows, cols = latent_hw[0] // 2, latent_hw[1] // 2
        img = image_ids(rows, cols, device=self.device)
        cond = condition_ids(
            cond_hw[0] // 2,
            cond_hw[1] // 2,
            (rows, cols),
            offset=self.adapter_config.position_offset,
            device=self.device,
        )
        return img, cond

    # -- training -------------------------------------------------------------------------

    def flow_matching_loss(
        self,
        source: torch.Tensor,
        target: torch.Tensor,
        prompts: list[str],
        *,
        generator: torch.Generator,
        model: nn.Module | None = None,
        guidance: float = 3.5,
        caption_dropout: float = 0.0,
    ) -> torch.Tensor:
        """The paper's L_FM = || v_theta(z_t, t, z_c) - (eps - x0) ||^2, averaged.

        ``source``: line drawings ``(B, 3, R, R)``; ``target``: colourisations ``(B, 3, R, R)``,
        both in [-1, 1]; ``t ~ U[0, 1]`` and ``eps`` from ``generator``; ``model``: the
        (possibly accelerate-wrapped) :class:`ConditionedFlux`, default ``self.model``.
        """
        model = model if model is not None else self.model
        b = source.shape[0]
        if len(prompts) != b:
            raise ValueError(f"{len(prompts)} prompts for a batch of {b}")
        drop = torch.rand(b, generator=generator) < caption_dropout
        prompts = ["" if d else p for p, d in zip(prompts, drop.tolist())]
        x0 = self.encode_images(target, sample=True, generator=generator)
        cond = self.encode_images(source)
        embeds, pooled = self.encode_prompt(prompts)
        t = torch.rand(b, generator=generator).to(self.device)
        eps = randn(tuple(x0.shape), generator, self.device, x0.dtype)
        tt = t.view(b, 1, 1, 1).to(x0.dtype)
        z_t = tt * eps + (1.0 - tt) * x0
        img_ids, cond_ids = self._ids(tuple(x0.shape[-2:]), tuple(cond.shape[-2:]))
        g = torch.full((b,), guidance, device=self.device) if self.model.guidance_embeds else None
        v = model(pack_latents(z_t), t, embeds, pooled, img_ids, pack_latents(cond), cond_ids, guidance=g)
        return F.mse_loss(v.float(), pack_latents(eps - x0).float())

    # -- inference ------------------------------------------------------------------------

    @torch.no_grad()
    def generate(
        self,
        condition_images: torch.Tensor,
        prompts: list[str],
        *,
        steps: int = 25,
        guidance: float = 4.5,
        cfg: str = "auto",
        generator: torch.Generator,
        negative_prompt: str = "",
        use_cache: bool = True,
    ) -> torch.Tensor:
        """Colourisations ``(B, 3, R, R)`` in [-1, 1] of line drawings ``(B, 3, R, R)``.

        ``cfg``: ``embedded`` feeds ``guidance`` to FLUX.1-dev's guidance embedding (one pass
        per step); ``true`` runs an extra pass with ``negative_prompt`` and mixes
        ``v_u + guidance * (v_c - v_u)``; ``auto`` picks embedded when the transformer has a
        guidance embedding. The condition keys/values are computed on the first step and
        reused (``use_cache``).
        """
        b = condition_images.shape[0]
        res = self.settings.resolution
        mode = cfg if cfg != "auto" else ("embedded" if self.model.guidance_embeds else "true")
        if mode == "embedded" and not self.model.guidance_embeds:
            raise ValueError(
                "cfg 'embedded' needs a guidance-distilled transformer (FLUX.1-dev); use cfg 'true'"
            )
        two_pass = mode == "true" and guidance != 1.0
        cond_images = (
            F.interpolate(
                condition_images.float(), size=(self.settings.condition_resolution,) * 2, mode="area"
            )
            if condition_images.shape[-1] != self.settings.condition_resolution
            else condition_images
        )
        cond = self.encode_images(cond_images)
        cond_tokens = pack_latents(cond)
        all_prompts = list(prompts)
        if two_pass:
            all_prompts = [negative_prompt] * b + all_prompts
            cond_tokens = torch.cat([cond_tokens, cond_tokens])
        embeds, pooled = self.encode_prompt(all_prompts)
        f = self.vae_scale_factor
        c = self.vae.config.latent_channels
        latent_hw = (res // f, res // f)
        z = pack_latents(randn((b, c) + latent_hw, generator, self.device, torch.float32))
        img_ids, cond_ids = self._ids(latent_hw, tuple(cond.shape[-2:]))
        sigmas = flow_sigmas(steps, z.shape[1], self.scheduler_config)
        embedded = None
        if self.model.guidance_embeds:
            value = guidance if mode == "embedded" else 1.0
            embedded = torch.full((len(all_prompts),), value, device=self.device)
        cache = ConditionCache() if use_cache else None
        for i in range(steps):
            z_in = torch.cat([z, z]) if two_pass else z
            t = torch.full((z_in.shape[0],), float(sigmas[i]), device=self.device)
            v = self.model(
                z_in, t, embeds, pooled, img_ids, cond_tokens, cond_ids, guidance=embedded, cache=cache
            ).float()
            if two_pass:
                v_u, v_c = v.chunk(2)
                v = v_u + guidance * (v_c - v_u)
            z = z + float(sigmas[i + 1] - sigmas[i]) * v
        return self.decode_latents(unpack_latents(z, *latent_hw))


# -- loading ------------------------------------------------------------------------------


def load_base(source: Any, *, dtype: torch.dtype, local_files_only: bool = False) -> dict[str, Any]:
    """The FLUX components from a folder or hub id (a :class:`weights.Source`)."""
    from diffusers import AutoencoderKL, FlowMatchEulerDiscreteScheduler, FluxTransformer2DModel
    from transformers import AutoTokenizer, CLIPTextModel, T5EncoderModel

    from semlayer.backends.diffusion.weights import SEGMENTATION_HELP, load_or_explain

    kw = {"local_files_only": local_files_only}
    parts = {
        "transformer": load_or_explain(
            FluxTransformer2DModel.from_pretrained,
            source,
            SEGMENTATION_HELP,
            subfolder="transformer",
            torch_dtype=dtype,
            **kw,
        ),
        "vae": load_or_explain(
            AutoencoderKL.from_pretrained, source, SEGMENTATION_HELP, subfolder="vae", torch_dtype=dtype, **kw
        ),
        "text_encoder": load_or_explain(
            CLIPTextModel.from_pretrained,
            source,
            SEGMENTATION_HELP,
            subfolder="text_encoder",
            torch_dtype=dtype,
            **kw,
        ),
        "tokenizer": load_or_explain(
            AutoTokenizer.from_pretrained, source, SEGMENTATION_HELP, subfolder="tokenizer", **kw
        ),
        "text_encoder_2": load_or_explain(
            T5EncoderModel.from_pretrained,
            source,
            SEGMENTATION_HELP,
            subfolder="text_encoder_2",
            torch_dtype=dtype,
            **kw,
        ),
        "tokenizer_2": load_or_explain(
            AutoTokenizer.from_pretrained, source, SEGMENTATION_HELP, subfolder="tokenizer_2", **kw
        ),
    }
    try:
        parts["scheduler_config"] = dict(
            FlowMatchEulerDiscreteScheduler.load_config(source.value, subfolder="scheduler", **kw)
        )
    except (OSError, ValueError):
        parts["scheduler_config"] = dict(FLUX_SCHEDULER_DEFAULTS)
    return parts


def save_base(components: dict[str, Any], folder: str | Path) -> None:
    """Write FLUX components in the diffusers folder layout that :func:`load_base` reads."""
    from diffusers import FlowMatchEulerDiscreteScheduler

    folder = Path(folder)
    for name in ("transformer", "vae", "text_encoder", "text_encoder_2"):
        components[name].save_pretrained(folder / name, safe_serialization=True)
    for name in ("tokenizer", "tokenizer_2"):
        components[name].save_pretrained(folder / name)
    cfg = {k: v for k, v in components.get("scheduler_config", {}).items() if not k.startswith("_")}
    FlowMatchEulerDiscreteScheduler(**cfg).save_pretrained(folder / "scheduler")
