"""The pix2gestalt-style completion model on tiny components (CPU, no downloads)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("diffusers")
pytest.importorskip("transformers")

from semlayer.backends.diffusion._torch import cpu_generator  # noqa: E402
from semlayer.backends.diffusion.gestalt import (  # noqa: E402
    Gestalt,
    GestaltSettings,
    image_to_probability,
    load_components,
    mask_to_image,
    save_components,
    widen_conv_in,
)
from semlayer.backends.diffusion.tiny import tiny_gestalt_components  # noqa: E402
from semlayer.backends.diffusion.weights import Source  # noqa: E402

CPU = torch.device("cpu")


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def gestalt(*, train: bool = False) -> Gestalt:
    return Gestalt.from_components(
        tiny_gestalt_components(seed=0),
        settings=GestaltSettings(resolution=32),
        device=CPU,
        dtype=torch.float32,
        train_unet=train,
    )


def batch() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    occluded = torch.rand(2, 3, 32, 32, generator=g) * 2 - 1
    visible = torch.zeros(2, 1, 32, 32)
    visible[:, :, 8:20, 8:20] = 1
    whole = torch.zeros(2, 1, 32, 32)
    whole[:, :, 8:26, 8:26] = 1
    return occluded, visible, whole


def test_mask_encoding_round_trips():
    _, _, whole = batch()
    image = mask_to_image(whole)
    assert image.shape == (2, 3, 32, 32) and image.min() == -1 and image.max() == 1
    assert torch.equal(image_to_probability(image), whole[:, 0])


def test_unet_input_is_noisy_latent_plus_occluded_latent_plus_mask():
    g = gestalt()
    occluded, visible, _ = batch()
    concat, context = g.conditions(occluded, visible)
    assert concat.shape == (2, 5, 16, 16)  # 4 latent channels of the occluded image + 1 mask
    assert torch.equal(concat[:, 4:], torch.nn.functional.interpolate(visible, size=(16, 16), mode="area"))
    assert context.shape == (2, 1, 32)  # the CLIP image embedding, one cross-attention token
    assert g.unet.config.in_channels == 4 + 5


def test_widening_a_base_unet_keeps_its_behaviour():
    from diffusers import UNet2DConditionModel

    torch.manual_seed(0)
    unet = UNet2DConditionModel(
        sample_size=8,
        in_channels=4,
        out_channels=4,
        layers_per_block=1,
        block_out_channels=(8, 16),
        down_block_types=("CrossAttnDownBlock2D", "DownBlock2D"),
        up_block_types=("UpBlock2D", "CrossAttnUpBlock2D"),
        cross_attention_dim=8,
        attention_head_dim=2,
        norm_num_groups=4,
    ).eval()
    x, ctx = torch.randn(1, 4, 8, 8), torch.randn(1, 1, 8)
    with torch.no_grad():
        before = unet(x, 10, encoder_hidden_states=ctx).sample
        widen_conv_in(unet, 9)
        after = unet(torch.cat([x, torch.randn(1, 5, 8, 8)], dim=1), 10, encoder_hidden_states=ctx).sample
    assert unet.config.in_channels == 9
    assert torch.allclose(before, after, atol=1e-6)
    with pytest.raises(ValueError, match="input channels"):
        widen_conv_in(unet, 4)


def test_noise_prediction_loss_falls_on_a_repeated_batch():
    g = gestalt(train=True)
    g.unet.requires_grad_(True)
    occluded, visible, whole = batch()

    def loss() -> torch.Tensor:
        return g.noise_prediction_loss(occluded, visible, whole, generator=cpu_generator(5))

    with torch.no_grad():
        before = loss().item()
    opt = torch.optim.AdamW(g.unet.parameters(), lr=1e-3)
    for _ in range(12):
        opt.zero_grad()
        loss().backward()
        opt.step()
    assert all(p.grad is None for p in g.vae.parameters())
    with torch.no_grad():
        after = loss().item()
    assert after < 0.7 * before


def test_sampling_gives_probabilities_and_save_load_round_trips(tmp_path):
    g = gestalt()
    occluded, visible, _ = batch()
    expected = g.complete(occluded, visible, steps=3, generator=cpu_generator(1))
    assert expected.shape == (2, 32, 32)
    assert expected.min() >= 0 and expected.max() <= 1
    guided = g.complete(occluded, visible, steps=3, guidance=2.0, generator=cpu_generator(1))
    assert guided.shape == (2, 32, 32) and not torch.equal(guided, expected)
    save_components(g, tmp_path)
    for sub in ("unet", "vae", "image_encoder", "scheduler"):
        assert (tmp_path / sub).is_dir()
    parts = load_components(Source(str(tmp_path), True), dtype=torch.float32)
    assert parts["settings"].resolution == 32
    loaded = Gestalt.from_components(parts, settings=parts["settings"], device=CPU, dtype=torch.float32)
    assert torch.equal(loaded.complete(occluded, visible, steps=3, generator=cpu_generator(1)), expected)
