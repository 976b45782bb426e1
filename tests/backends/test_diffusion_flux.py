"""The EasyControl-style condition branch on a tiny FLUX transformer (CPU, no downloads)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("diffusers")
pytest.importorskip("transformers")

from semlayer.backends.diffusion._torch import cpu_generator  # noqa: E402
from semlayer.backends.diffusion.colorize import Colorizer, ColorizerSettings, flow_sigmas  # noqa: E402
from semlayer.backends.diffusion.flux_condition import (  # noqa: E402
    ConditionCache,
    ConditionLoRA,
    condition_attention_mask,
    condition_ids,
    image_ids,
    pack_latents,
    unpack_latents,
)
from semlayer.backends.diffusion.tiny import tiny_flux_components  # noqa: E402

SETTINGS = ColorizerSettings(resolution=32, condition_resolution=32, max_sequence_length=8)


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Tiny models run fastest, and steadiest on a shared machine, on one thread."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def colorizer(*, guidance_embeds: bool = False, attention: str = "split", seed: int = 0) -> Colorizer:
    col = Colorizer.from_components(
        tiny_flux_components(seed=seed, guidance_embeds=guidance_embeds),
        rank=4,
        settings=SETTINGS,
        attention=attention,
    )
    # A trained-looking adapter: LoRA "up" weights start at zero, give them values.
    torch.manual_seed(1)
    with torch.no_grad():
        for p in col.model.lora.parameters():
            p.add_(torch.randn_like(p) * 0.2)
    return col


def batch(seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(2, 3, 32, 32, generator=g) * 2 - 1, torch.rand(2, 3, 32, 32, generator=g) * 2 - 1


def model_inputs(col: Colorizer, seed: int = 0) -> dict:
    """Inputs of one ConditionedFlux call: 16 noise tokens, 16 condition tokens, 8 text tokens."""
    g = torch.Generator().manual_seed(seed)
    source, _ = batch()
    cond = col.encode_images(source)
    embeds, pooled = col.encode_prompt(["colorize icon", "icon"])
    img_ids, cond_ids = col._ids((16, 16), tuple(cond.shape[-2:]))
    return {
        "latents": torch.randn(2, 64, 16, generator=g),
        "timestep": torch.tensor([0.3, 0.8]),
        "prompt_embeds": embeds,
        "pooled": pooled,
        "img_ids": img_ids,
        "cond_latents": pack_latents(cond),
        "cond_ids": cond_ids,
    }


def test_pack_and_unpack_are_inverse():
    x = torch.randn(2, 4, 6, 8)
    tokens = pack_latents(x)
    assert tokens.shape == (2, 12, 16)
    assert torch.equal(unpack_latents(tokens, 6, 8), x)


def test_condition_ids_are_offset_and_aligned_with_the_image_grid():
    ids = condition_ids(4, 4, (8, 8))
    assert torch.equal(ids[:, 0], torch.ones(16))  # offset on the first rotary axis
    assert ids[:, 1].max() == 6 and ids[:, 2].max() == 6  # 4x4 grid scaled onto the 8x8 grid
    same = condition_ids(8, 8, (8, 8), offset=(0.0, 0.0, 0.0))
    assert torch.equal(same, image_ids(8, 8))


def test_attention_mask_blocks_condition_to_text_and_noise():
    mask = condition_attention_mask(5, 3)
    assert mask[:5].all()  # text and noise queries see everything
    assert not mask[5:, :5].any()  # condition queries never see text or noise
    assert mask[5:, 5:].all()


def test_condition_attention_weights_to_noise_and_text_are_exactly_zero():
    col = colorizer(attention="mask")
    inputs = model_inputs(col)
    recorder: list[torch.Tensor] = []
    with torch.no_grad():
        col.model(**inputs, recorder=recorder)
    n_main = 8 + 64  # text + noise tokens
    assert len(recorder) == 2  # one double-stream, one single-stream block
    first = recorder[0]
    assert first.shape == (2, 2, n_main + 64, n_main + 64)
    assert torch.count_nonzero(first[:, :, n_main:, :n_main]) == 0
    assert torch.allclose(first[:, :, n_main:, n_main:].sum(-1), torch.ones(2, 2, 64))
    assert (first[:, :, :n_main, n_main:].sum(-1) > 0.05).all()  # noise does look at the condition
    last = recorder[1]  # the last block needs no condition queries
    assert last.shape == (2, 2, n_main, n_main + 64)


def test_condition_tokens_do_not_depend_on_noise_text_or_time():
    col = colorizer()
    a, b = model_inputs(col, seed=0), model_inputs(col, seed=1)
    b["timestep"] = torch.tensor([0.9, 0.1])
    b["prompt_embeds"] = b["prompt_embeds"].flip(0)
    b["pooled"] = a["pooled"]  # pooled text modulates the condition stream by design (per row)
    caches = [ConditionCache(), ConditionCache()]
    with torch.no_grad():
        out_a = col.model(**a, cache=caches[0])
        out_b = col.model(**b, cache=caches[1])
    assert not torch.allclose(out_a, out_b)
    for layer in caches[0].keys:
        for x, y in zip(caches[0].get(layer), caches[1].get(layer)):
            assert torch.equal(x, y)


def test_split_attention_equals_the_masked_form():
    col_split, col_mask = colorizer(attention="split"), colorizer(attention="mask")
    inputs = model_inputs(col_split)
    with torch.no_grad():
        assert torch.allclose(col_split.model(**inputs), col_mask.model(**inputs), atol=1e-5)


def test_cached_sampling_equals_uncached_sampling():
    col = colorizer()
    source, _ = batch()
    kwargs = dict(steps=3, guidance=4.5, generator=None)
    cached = col.generate(source, ["icon", "icon"], **{**kwargs, "generator": cpu_generator(3)})
    plain = col.generate(
        source, ["icon", "icon"], **{**kwargs, "generator": cpu_generator(3)}, use_cache=False
    )
    assert cached.shape == (2, 3, 32, 32)
    assert torch.allclose(cached, plain, atol=1e-6)
    assert cached.min() >= -1 and cached.max() <= 1


def test_embedded_guidance_base_runs_one_pass_per_step():
    col = colorizer(guidance_embeds=True)
    calls = []
    forward = col.model.forward
    col.model.forward = lambda *a, **k: calls.append(a[0].shape[0]) or forward(*a, **k)
    out = col.generate(batch()[0][:1], ["icon"], steps=2, guidance=4.5, generator=cpu_generator(0))
    assert out.shape == (1, 3, 32, 32)
    assert calls == [1, 1]  # no unconditional pass: guidance goes through the embedding


def test_only_the_condition_lora_trains_and_the_loss_falls_on_a_repeated_batch():
    col = Colorizer.from_components(tiny_flux_components(seed=0), rank=4, settings=SETTINGS)
    source, target = batch()
    params = [p for p in col.model.parameters() if p.requires_grad]
    assert {id(p) for p in params} == {id(p) for p in col.model.lora.parameters()}

    def loss() -> torch.Tensor:
        return col.flow_matching_loss(source, target, ["icon", "icon"], generator=cpu_generator(7))

    with torch.no_grad():
        before = loss().item()
    opt = torch.optim.AdamW(params, lr=2e-2)
    for _ in range(25):
        opt.zero_grad()
        loss().backward()
        opt.step()
    assert all(p.grad is None for p in col.model.transformer.parameters())
    with torch.no_grad():
        after = loss().item()
    assert after < 0.9 * before


def test_adapter_save_and_load_round_trip(tmp_path):
    col = colorizer()
    source, _ = batch()
    expected = col.generate(source, ["icon", "icon"], steps=2, generator=cpu_generator(5))
    col.model.lora.save(tmp_path)
    assert (tmp_path / "condition_lora.safetensors").is_file()
    loaded = ConditionLoRA.from_folder(tmp_path)
    fresh = Colorizer.from_components(tiny_flux_components(seed=0), lora=loaded, settings=SETTINGS)
    again = fresh.generate(source, ["icon", "icon"], steps=2, generator=cpu_generator(5))
    assert torch.equal(expected, again)
    wrong = ConditionLoRA(loaded.config.__class__(**{**loaded.config.__dict__, "rank": 2}))
    with pytest.raises(ValueError, match="does not fit"):
        wrong.load_weights(tmp_path)


def test_flux_schedule_runs_from_one_to_zero():
    sig = flow_sigmas(25, 1024, {})
    assert sig.shape == (26,) and sig[0] == pytest.approx(1.0) and sig[-1] == 0.0
    assert (sig[:-1] > sig[1:]).all()
    flat = flow_sigmas(4, 64, {"shift": 1.0, "use_dynamic_shifting": False})
    assert flat.tolist() == pytest.approx([1.0, 0.75, 0.5, 0.25, 0.0])


def test_gradient_checkpointing_gives_the_same_gradients():
    grads = []
    for checkpointing in (False, True):
        col = colorizer()
        col.model.gradient_checkpointing = checkpointing
        source, target = batch()
        col.flow_matching_loss(source, target, ["icon", "icon"], generator=cpu_generator(2)).backward()
        grads.append([p.grad.clone() for p in col.model.lora.parameters()])
    assert all(torch.allclose(a, b, atol=1e-6) for a, b in zip(*grads))


def test_rotary_embedding_matches_diffusers():
    import inspect

    from diffusers.models.embeddings import apply_rotary_emb

    from semlayer.backends.diffusion.flux_condition import _rope

    if "sequence_dim" not in inspect.signature(apply_rotary_emb).parameters:
        pytest.skip("this diffusers has no sequence_dim argument")
    g = torch.Generator().manual_seed(0)
    x, cos, sin = torch.randn(2, 5, 3, 8, generator=g), torch.randn(5, 8, generator=g), torch.randn(5, 8, generator=g)
    assert torch.allclose(_rope(x, (cos, sin)), apply_rotary_emb(x, (cos, sin), sequence_dim=1), atol=1e-6)
