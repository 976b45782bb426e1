"""Tiny random models built from configs (no download), for tests and smoke runs.

They have the real architectures (FluxTransformer2DModel, AutoencoderKL, CLIP and T5 text
encoders, UNet2DConditionModel, CLIPVisionModelWithProjection) at a few thousand to a few
hundred thousand parameters; their outputs are noise, but every code path is the real one.
"""

from __future__ import annotations

from typing import Any

import torch

TINY_RESOLUTION = 32
"""Image side the tiny models run at (latent 16 x 16: the tiny VAE downsamples by 2)."""

_WORDS = (
    "colorize each semantic part of this line art icon with a distinct flat color "
    "the a an of and with in on black white stroke drawing"
).split()


def tiny_tokenizer(max_length: int) -> Any:
    """A word-level ``PreTrainedTokenizerFast`` built in code (pad 0, unk 1, eos 2)."""
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    vocab = {"<pad>": 0, "<unk>": 1, "</s>": 2}
    for word in _WORDS:
        vocab.setdefault(word, len(vocab))
    tok = Tokenizer(models.WordLevel(vocab, unk_token="<unk>"))
    tok.pre_tokenizer = pre_tokenizers.Whitespace()
    return PreTrainedTokenizerFast(
        tokenizer_object=tok,
        pad_token="<pad>",
        unk_token="<unk>",
        eos_token="</s>",
        model_max_length=max_length,
    )


def tiny_vae() -> Any:
    """An ``AutoencoderKL`` with 4 latent channels that downsamples by 2."""
    from diffusers import AutoencoderKL

    return AutoencoderKL(
        in_channels=3,
        out_channels=3,
        down_block_types=("DownEncoderBlock2D", "DownEncoderBlock2D"),
        up_block_types=("UpDecoderBlock2D", "UpDecoderBlock2D"),
        block_out_channels=(8, 16),
        layers_per_block=1,
        latent_channels=4,
        norm_num_groups=8,
        sample_size=TINY_RESOLUTION,
        scaling_factor=1.0,
        shift_factor=0.0,
    )


def tiny_flux_components(*, seed: int = 0, guidance_embeds: bool = False) -> dict[str, Any]:
    """Transformer, VAE, CLIP + T5 text encoders and tokenizers of a tiny FLUX.

    Same seed, same weights. Keys as in a FLUX folder: ``transformer``, ``vae``,
    ``text_encoder``, ``tokenizer``, ``text_encoder_2``, ``tokenizer_2``, ``scheduler_config``.
    """
    from diffusers import FluxTransformer2DModel
    from transformers import CLIPTextConfig, CLIPTextModel, T5Config, T5EncoderModel

    torch.manual_seed(seed)
    vocab = len(tiny_tokenizer(8).get_vocab())
    transformer = FluxTransformer2DModel(
        patch_size=1,
        in_channels=16,
        num_layers=1,
        num_single_layers=1,
        attention_head_dim=16,
        num_attention_heads=2,
        joint_attention_dim=32,
        pooled_projection_dim=32,
        guidance_embeds=guidance_embeds,
        axes_dims_rope=(4, 6, 6),
    )
    vae = tiny_vae()
    text_encoder = CLIPTextModel(
        CLIPTextConfig(
            vocab_size=vocab,
            hidden_size=32,
            intermediate_size=37,
            num_hidden_layers=1,
            num_attention_heads=2,
            max_position_embeddings=16,
            projection_dim=32,
            pad_token_id=0,
            eos_token_id=2,
            bos_token_id=1,
        )
    )
    text_encoder_2 = T5EncoderModel(
        T5Config(
            vocab_size=vocab,
            d_model=32,
            d_kv=8,
            d_ff=37,
            num_layers=1,
            num_heads=2,
            relative_attention_num_buckets=8,
            pad_token_id=0,
            eos_token_id=2,
            decoder_start_token_id=0,
        )
    )
    for model in (transformer, vae, text_encoder, text_encoder_2):
        model.eval()
    return {
        "transformer": transformer,
        "vae": vae,
        "text_encoder": text_encoder,
        "tokenizer": tiny_tokenizer(16),
        "text_encoder_2": text_encoder_2,
        "tokenizer_2": tiny_tokenizer(8),
        "scheduler_config": {"shift": 1.0, "use_dynamic_shifting": False},
    }


def tiny_gestalt_components(*, seed: int = 0) -> dict[str, Any]:
    """UNet (9 input channels), VAE and CLIP image encoder of a tiny completion model."""
    from diffusers import DDPMScheduler, UNet2DConditionModel
    from transformers import CLIPVisionConfig, CLIPVisionModelWithProjection

    torch.manual_seed(seed)
    unet = UNet2DConditionModel(
        sample_size=TINY_RESOLUTION // 2,
        in_channels=9,
        out_channels=4,
        layers_per_block=1,
        block_out_channels=(16, 32),
        down_block_types=("CrossAttnDownBlock2D", "DownBlock2D"),
        up_block_types=("UpBlock2D", "CrossAttnUpBlock2D"),
        cross_attention_dim=32,
        attention_head_dim=4,
        norm_num_groups=8,
    )
    vae = tiny_vae()
    image_encoder = CLIPVisionModelWithProjection(
        CLIPVisionConfig(
            hidden_size=32,
            intermediate_size=37,
            num_hidden_layers=1,
            num_attention_heads=2,
            image_size=TINY_RESOLUTION,
            patch_size=8,
            projection_dim=32,
            num_channels=3,
        )
    )
    for model in (unet, vae, image_encoder):
        model.eval()
    return {
        "unet": unet,
        "vae": vae,
        "image_encoder": image_encoder,
        "scheduler_config": dict(DDPMScheduler().config),
    }
