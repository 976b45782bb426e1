"""An EasyControl-style condition branch on top of diffusers' ``FluxTransformer2DModel``.

The line drawing enters the transformer as extra *condition tokens* (its VAE latent, packed
2x2 like the image tokens and embedded by the same ``x_embedder``). Per block:

* the condition tokens run through the block's image-stream weights, modulated by the
  timestep-0 embedding, with LoRA deltas on their own q/k/v projections only (the base
  weights are frozen and the text and noise tokens never see a LoRA);
* attention is *causal* across streams: text and noise queries attend to text, noise and
  condition keys; condition queries attend to condition keys only
  (:func:`condition_attention_mask`). Condition tokens therefore depend on neither the noise,
  the text nor the timestep, so at inference their keys/values are computed once and cached
  for all denoising steps (:class:`ConditionCache`);
* condition token positions (rotary ids) are aligned with the image grid by position-aware
  interpolation (a condition grid of another size is scaled onto the generation grid) and
  carry an offset on the first rotary axis so they never coincide with noise tokens.

Shapes: ``B`` batch, ``L`` text tokens, ``N`` noise tokens, ``M`` condition tokens, ``H``
heads, ``D`` head dim, ``C`` packed latent channels (4 x VAE channels).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

ADAPTER_FILE = "condition_lora.safetensors"
ADAPTER_CONFIG = "adapter_config.json"
ADAPTER_FORMAT = "semlayer-condition-lora/1"


# --- token packing and positions ---------------------------------------------------------


def pack_latents(latents: torch.Tensor) -> torch.Tensor:
    """``(B, c, h, w)`` VAE latents -> ``(B, h/2 * w/2, 4c)`` tokens (FLUX's 2x2 patches)."""
    b, c, h, w = latents.shape
    if h % 2 or w % 2:
        raise ValueError(f"latent height and width must be even, got {h}x{w}")
    x = latents.view(b, c, h // 2, 2, w // 2, 2).permute(0, 2, 4, 1, 3, 5)
    return x.reshape(b, (h // 2) * (w // 2), c * 4)


def unpack_latents(tokens: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """Inverse of :func:`pack_latents`: ``(B, h/2 * w/2, 4c)`` -> ``(B, c, h, w)``."""
    b, n, c4 = tokens.shape
    if n != (height // 2) * (width // 2):
        raise ValueError(f"{n} tokens do not tile a {height}x{width} latent")
    x = tokens.view(b, height // 2, width // 2, c4 // 4, 2, 2).permute(0, 3, 1, 4, 2, 5)
    return x.reshape(b, c4 // 4, height, width)


def image_ids(rows: int, cols: int, *, device: torch.device | None = None) -> torch.Tensor:
    """Rotary ids ``(rows * cols, 3)`` of the noise tokens: ``(0, row, col)``."""
    r = torch.arange(rows, device=device, dtype=torch.float32)
    c = torch.arange(cols, device=device, dtype=torch.float32)
    grid_r, grid_c = torch.meshgrid(r, c, indexing="ij")
    return torch.stack([torch.zeros_like(grid_r), grid_r, grid_c], dim=-1).reshape(-1, 3)


def condition_ids(
    rows: int,
    cols: int,
    target: tuple[int, int],
    *,
    offset: tuple[float, float, float] = (1.0, 0.0, 0.0),
    device: torch.device | None = None,
) -> torch.Tensor:
    """Rotary ids ``(rows * cols, 3)`` of condition tokens on a ``rows x cols`` grid.

    Position-aware interpolation: the grid is scaled onto the ``target`` (noise-token) grid
    so a condition pixel and the image pixel it describes share rotary row/col positions;
    ``offset`` is added (default: 1 on the first axis, which keeps the condition tokens'
    positions distinct from the noise tokens').
    """
    ids = image_ids(rows, cols, device=device)
    ids[:, 1] *= target[0] / rows
    ids[:, 2] *= target[1] / cols
    return ids + torch.tensor(offset, dtype=ids.dtype, device=ids.device)


def text_ids(length: int, *, device: torch.device | None = None) -> torch.Tensor:
    """Rotary ids ``(length, 3)`` of the text tokens (all zero, as in FLUX)."""
    return torch.zeros(length, 3, device=device)


# --- attention -----------------------------------------------------------------------------


def condition_attention_mask(n_main: int, n_cond: int, *, device: torch.device | None = None) -> torch.Tensor:
    """Bool ``(n_main + n_cond, n_main + n_cond)``, ``True`` where a query may attend a key.

    Tokens are ordered ``[text, noise, condition]``; ``n_main`` counts text plus noise tokens.
    Main queries attend to every key; condition queries only to condition keys.
    """
    n = n_main + n_cond
    mask = torch.ones(n, n, dtype=torch.bool, device=device)
    mask[n_main:, :n_main] = False
    return mask


def attention_weights(q: torch.Tensor, k: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """Explicit softmax attention weights ``(B, H, Q, K)`` (for inspection and tests)."""
    scores = (q.float() @ k.float().transpose(-1, -2)) / math.sqrt(q.shape[-1])
    if mask is not None:
        scores = scores.masked_fill(~mask, float("-inf"))
    return scores.softmax(dim=-1)


def joint_attention(
    q_main: torch.Tensor,
    k_main: torch.Tensor,
    v_main: torch.Tensor,
    q_cond: torch.Tensor | None,
    k_cond: torch.Tensor,
    v_cond: torch.Tensor,
    *,
    mode: str = "split",
    recorder: list[torch.Tensor] | None = None,
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Causal condition attention. Inputs ``(B, H, S, D)``; returns (main out, condition out).

    ``mode="mask"``: one attention over ``[main, condition]`` with
    :func:`condition_attention_mask`; ``mode="split"``: main queries over all keys plus
    condition queries over condition keys, two kernels with the same result and no mask
    (flash-attention friendly). ``q_cond=None`` (cached keys, or a last layer whose condition
    output is unused) computes the main output only. ``recorder`` receives the explicit
    ``(B, H, Q, K)`` weights of the masked form.
    """
    if mode not in ("split", "mask"):
        raise ValueError(f"mode must be 'split' or 'mask', got {mode!r}")
    k_all = torch.cat([k_main, k_cond], dim=2)
    v_all = torch.cat([v_main, v_cond], dim=2)
    if q_cond is None:
        if recorder is not None:
            recorder.append(attention_weights(q_main, k_all))
        return F.scaled_dot_product_attention(q_main, k_all, v_all), None
    n_main = q_main.shape[2]
    if mode == "mask" or recorder is not None:
        mask = condition_attention_mask(n_main, k_cond.shape[2], device=q_main.device)
        q_all = torch.cat([q_main, q_cond], dim=2)
        if recorder is not None:
            recorder.append(attention_weights(q_all, k_all, mask))
        out = F.scaled_dot_product_attention(q_all, k_all, v_all, attn_mask=mask)
        return out[:, :, :n_main], out[:, :, n_main:]
    out_main = F.scaled_dot_product_attention(q_main, k_all, v_all)
    out_cond = F.scaled_dot_product_attention(q_cond, k_cond, v_cond)
    return out_main, out_cond


# --- LoRA on the condition branch --------------------------------------------------------


class LoRADelta(nn.Module):
    """``x -> up(down(x)) * alpha / rank``; ``up`` starts at zero so training starts at the base."""

    def __init__(self, in_features: int, out_features: int, rank: int, alpha: float) -> None:
        super().__init__()
        self.down = nn.Linear(in_features, rank, bias=False)
        self.up = nn.Linear(rank, out_features, bias=False)
        nn.init.kaiming_uniform_(self.down.weight, a=math.sqrt(5))
        nn.init.zeros_(self.up.weight)
        self.scale = alpha / rank

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (self.up(self.down(x.to(self.down.weight.dtype))) * self.scale).to(x.dtype)


@dataclass(frozen=True)
class AdapterConfig:
    """What ``adapter_config.json`` records besides the LoRA weights."""

    dim: int
    num_layers: int
    num_single_layers: int
    rank: int = 128
    alpha: float = 128.0
    position_offset: tuple[float, float, float] = (1.0, 0.0, 0.0)
    resolution: int = 512
    condition_resolution: int = 512
    prompt: str = "colorize each semantic part of this line-art icon with a distinct flat color"
    base: str = "black-forest-labs/FLUX.1-dev"
    format: str = ADAPTER_FORMAT
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def total_layers(self) -> int:
        return self.num_layers + self.num_single_layers

    def to_json(self) -> str:
        data = asdict(self)
        data["position_offset"] = list(self.position_offset)
        return json.dumps(data, indent=2) + "\n"

    @classmethod
    def from_json(cls, text: str) -> "AdapterConfig":
        data = json.loads(text)
        if data.get("format") != ADAPTER_FORMAT:
            raise ValueError(f"not a semlayer condition adapter (format {data.get('format')!r})")
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"adapter config has unknown keys {unknown}")
        data["position_offset"] = tuple(float(v) for v in data.get("position_offset", (1.0, 0.0, 0.0)))
        return cls(**data)


class ConditionLoRA(nn.Module):
    """LoRA deltas on the condition tokens' q/k/v, one set per transformer block.

    Layers are numbered double-stream blocks first, then single-stream blocks. The final
    block's condition output is never used, so it has k/v deltas only.
    ``state_dict`` keys: ``layers.<i>.<q|k|v>.<down|up>.weight``.
    """

    def __init__(self, config: AdapterConfig) -> None:
        super().__init__()
        self.config = config
        layers = []
        for i in range(config.total_layers):
            names = ("k", "v") if i == config.total_layers - 1 else ("q", "k", "v")
            layers.append(
                nn.ModuleDict(
                    {n: LoRADelta(config.dim, config.dim, config.rank, config.alpha) for n in names}
                )
            )
        self.layers = nn.ModuleList(layers)

    def save(self, folder: str | Path) -> None:
        """Write ``condition_lora.safetensors`` and ``adapter_config.json`` into ``folder``."""
        from safetensors.torch import save_file

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().to("cpu", torch.float32).contiguous() for k, v in self.state_dict().items()}
        save_file(state, str(folder / ADAPTER_FILE), metadata={"format": ADAPTER_FORMAT})
        (folder / ADAPTER_CONFIG).write_text(self.config.to_json())

    def load_weights(self, folder: str | Path) -> None:
        """Load ``condition_lora.safetensors`` from ``folder`` (strict: every key must match)."""
        from safetensors.torch import load_file

        state = load_file(str(Path(folder) / ADAPTER_FILE))
        own = self.state_dict()
        problems = sorted(set(own) ^ set(state))
        shapes = [k for k in own if k in state and own[k].shape != state[k].shape]
        if problems or shapes:
            raise ValueError(
                f"adapter in {folder} does not fit this transformer: "
                f"{len(problems)} keys differ, {len(shapes)} shapes differ"
            )
        self.load_state_dict(state)

    @classmethod
    def from_folder(cls, folder: str | Path) -> "ConditionLoRA":
        folder = Path(folder)
        config = AdapterConfig.from_json((folder / ADAPTER_CONFIG).read_text())
        lora = cls(config)
        lora.load_weights(folder)
        return lora


# --- the conditioned transformer ----------------------------------------------------------


class ConditionCache:
    """Per-layer condition keys/values ``(B, H, M, D)``, filled on the first denoising step."""

    def __init__(self) -> None:
        self.keys: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}
        self.filled = False

    def store(self, layer: int, key: torch.Tensor, value: torch.Tensor) -> None:
        self.keys[layer] = (key.detach(), value.detach())

    def get(self, layer: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.keys[layer]


def _heads(x: torch.Tensor, head_dim: int) -> torch.Tensor:
    """``(B, S, H * D)`` -> ``(B, S, H, D)``."""
    return x.unflatten(-1, (-1, head_dim))


Rope = tuple[torch.Tensor, torch.Tensor]
"""FLUX rotary embedding ``(cos, sin)``, each ``(S, D)``."""


def _rope(x: torch.Tensor, rope: Rope) -> torch.Tensor:
    """FLUX's rotary embedding on ``(B, S, H, D)``: consecutive channel pairs rotate by the
    angles whose ``cos``/``sin`` are given per position, ``(S, D)`` each."""
    cos, sin = (r.to(x.device)[None, :, None, :] for r in rope)
    pairs = x.float().unflatten(-1, (-1, 2))
    rotated = torch.stack([-pairs[..., 1], pairs[..., 0]], dim=-1).flatten(-2)
    return (x.float() * cos + rotated * sin).to(x.dtype)


def _head_dim(attn: nn.Module) -> int:
    """Channels per head of a FLUX attention module (any diffusers version)."""
    return int(attn.inner_dim // attn.heads)


class ConditionedFlux(nn.Module):
    """A frozen ``FluxTransformer2DModel`` plus a trainable :class:`ConditionLoRA`.

    ``forward`` predicts the flow-matching velocity ``(B, N, C)`` of the noise tokens.
    """

    def __init__(self, transformer: nn.Module, lora: ConditionLoRA, *, attention: str = "split") -> None:
        super().__init__()
        cfg = transformer.config
        expected = (cfg.num_attention_heads * cfg.attention_head_dim, cfg.num_layers, cfg.num_single_layers)
        got = (lora.config.dim, lora.config.num_layers, lora.config.num_single_layers)
        if expected != got:
            raise ValueError(
                f"adapter (dim, blocks, single blocks) {got} does not fit the transformer's {expected}"
            )
        self.transformer = transformer
        self.lora = lora
        self.attention = attention
        self.gradient_checkpointing = False
        self.transformer.requires_grad_(False)

    @property
    def guidance_embeds(self) -> bool:
        return bool(self.transformer.config.guidance_embeds)

    def _temb(self, t: torch.Tensor, guidance: torch.Tensor | None, pooled: torch.Tensor) -> torch.Tensor:
        tte = self.transformer.time_text_embed
        if self.guidance_embeds:
            if guidance is None:
                raise ValueError("this transformer has a guidance embedding: pass guidance")
            return tte(t * 1000, guidance.to(t.dtype) * 1000, pooled)
        return tte(t * 1000, pooled)

    def forward(
        self,
        latents: torch.Tensor,
        timestep: torch.Tensor,
        prompt_embeds: torch.Tensor,
        pooled: torch.Tensor,
        img_ids: torch.Tensor,
        cond_latents: torch.Tensor | None = None,
        cond_ids: torch.Tensor | None = None,
        guidance: torch.Tensor | None = None,
        cache: ConditionCache | None = None,
        recorder: list[torch.Tensor] | None = None,
    ) -> torch.Tensor:
        """Velocity ``(B, N, C)``.

        ``latents``: packed noisy tokens ``(B, N, C)``; ``timestep``: ``(B,)`` in [0, 1];
        ``prompt_embeds``: ``(B, L, joint_dim)``; ``pooled``: ``(B, pooled_dim)``;
        ``img_ids``: ``(N, 3)``; ``cond_latents``: packed condition tokens ``(B, M, C)`` and
        ``cond_ids`` ``(M, 3)`` (not needed once ``cache`` is filled); ``guidance``: ``(B,)``
        for guidance-distilled bases; ``cache``: fill on the first call, reuse afterwards.
        """
        tr = self.transformer
        use_cache = cache is not None and cache.filled
        if not use_cache and (cond_latents is None or cond_ids is None):
            raise ValueError("cond_latents and cond_ids are needed unless the cache is filled")
        dtype = tr.x_embedder.weight.dtype
        x = tr.x_embedder(latents.to(dtype))
        t = timestep.to(dtype)
        pooled = pooled.to(dtype)
        temb = self._temb(t, guidance, pooled)
        txt = tr.context_embedder(prompt_embeds.to(dtype))
        ids = torch.cat([text_ids(txt.shape[1], device=x.device), img_ids.to(x.device)], dim=0)
        rope_main = tr.pos_embed(ids)
        c = ctemb = rope_cond = None
        if not use_cache:
            c = tr.x_embedder(cond_latents.to(dtype))
            ctemb = self._temb(torch.zeros_like(t), guidance, pooled)
            rope_cond = tr.pos_embed(cond_ids.to(x.device))
        n_double = len(tr.transformer_blocks)
        for i, block in enumerate(tr.transformer_blocks):
            args = (block, i, txt, x, c, temb, ctemb, rope_main, rope_cond, cache, recorder)
            txt, x, c = self._maybe_checkpoint(self._double_block, *args)
        n_txt = txt.shape[1]
        h = torch.cat([txt, x], dim=1)
        for j, block in enumerate(tr.single_transformer_blocks):
            args = (block, n_double + j, h, c, temb, ctemb, rope_main, rope_cond, cache, recorder)
            h, c = self._maybe_checkpoint(self._single_block, *args)
        if cache is not None:
            cache.filled = True
        x = tr.norm_out(h[:, n_txt:], temb)
        return tr.proj_out(x)

    def _maybe_checkpoint(self, fn: Callable[..., Any], *args: Any) -> Any:
        if self.gradient_checkpointing and torch.is_grad_enabled():
            from torch.utils.checkpoint import checkpoint

            return checkpoint(fn, *args, use_reentrant=False)
        return fn(*args)

    def _cond_qkv(
        self, attn: nn.Module, layer: int, nc: torch.Tensor
    ) -> tuple[torch.Tensor | None, torch.Tensor, torch.Tensor]:
        """Condition q/k/v ``(B, M, H, D)``: base projection plus LoRA delta, then q/k norms."""
        lora = self.lora.layers[layer]
        k = _heads(attn.to_k(nc) + lora["k"](nc), _head_dim(attn))
        v = _heads(attn.to_v(nc) + lora["v"](nc), _head_dim(attn))
        q = _heads(attn.to_q(nc) + lora["q"](nc), _head_dim(attn)) if "q" in lora else None
        return (attn.norm_q(q) if q is not None else None), attn.norm_k(k), v

    def _attend(
        self,
        layer: int,
        q_main: torch.Tensor,
        k_main: torch.Tensor,
        v_main: torch.Tensor,
        cond: tuple[torch.Tensor | None, torch.Tensor, torch.Tensor] | None,
        rope_main: Rope,
        rope_cond: Rope | None,
        cache: ConditionCache | None,
        recorder: list[torch.Tensor] | None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Rotary embedding, the causal joint attention, heads merged: ``(B, S, H * D)``."""
        q_main, k_main = _rope(q_main, rope_main), _rope(k_main, rope_main)
        if cond is None:
            if cache is None:
                raise ValueError("no condition tokens and no cache")
            k_c, v_c = cache.get(layer)
            q_c = None
        else:
            q_c, k_c, v_c = cond
            q_c = _rope(q_c, rope_cond).transpose(1, 2) if q_c is not None else None
            k_c = _rope(k_c, rope_cond).transpose(1, 2)
            v_c = v_c.transpose(1, 2)
            if cache is not None:
                cache.store(layer, k_c, v_c)
        out_main, out_cond = joint_attention(
            q_main.transpose(1, 2),
            k_main.transpose(1, 2),
            v_main.transpose(1, 2),
            q_c,
            k_c,
            v_c,
            mode=self.attention,
            recorder=recorder,
        )
        out_main = out_main.transpose(1, 2).flatten(2, 3)
        if out_cond is not None:
            out_cond = out_cond.transpose(1, 2).flatten(2, 3)
        return out_main, out_cond

    def _double_block(
        self,
        block: nn.Module,
        layer: int,
        txt: torch.Tensor,
        x: torch.Tensor,
        c: torch.Tensor | None,
        temb: torch.Tensor,
        ctemb: torch.Tensor | None,
        rope_main: Rope,
        rope_cond: Rope | None,
        cache: ConditionCache | None,
        recorder: list[torch.Tensor] | None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """One double-stream block: text ``(B, L, dim)``, noise ``(B, N, dim)`` and
        condition ``(B, M, dim)`` tokens in, the same out (condition ``None`` after the
        final layer or when the cache is used)."""
        attn = block.attn
        nx, gate_msa, shift_mlp, scale_mlp, gate_mlp = block.norm1(x, emb=temb)
        nt, t_gate_msa, t_shift_mlp, t_scale_mlp, t_gate_mlp = block.norm1_context(txt, emb=temb)
        qx = attn.norm_q(_heads(attn.to_q(nx), _head_dim(attn)))
        kx = attn.norm_k(_heads(attn.to_k(nx), _head_dim(attn)))
        vx = _heads(attn.to_v(nx), _head_dim(attn))
        qt = attn.norm_added_q(_heads(attn.add_q_proj(nt), _head_dim(attn)))
        kt = attn.norm_added_k(_heads(attn.add_k_proj(nt), _head_dim(attn)))
        vt = _heads(attn.add_v_proj(nt), _head_dim(attn))
        cond = None
        if c is not None:
            nc, c_gate_msa, c_shift_mlp, c_scale_mlp, c_gate_mlp = block.norm1(c, emb=ctemb)
            cond = self._cond_qkv(attn, layer, nc)
        out_main, out_cond = self._attend(
            layer,
            torch.cat([qt, qx], dim=1),
            torch.cat([kt, kx], dim=1),
            torch.cat([vt, vx], dim=1),
            cond,
            rope_main,
            rope_cond,
            cache,
            recorder,
        )
        n_txt = txt.shape[1]
        t_out, x_out = out_main[:, :n_txt], out_main[:, n_txt:]
        x = x + gate_msa.unsqueeze(1) * attn.to_out[1](attn.to_out[0](x_out))
        x = x + gate_mlp.unsqueeze(1) * block.ff(
            block.norm2(x) * (1 + scale_mlp[:, None]) + shift_mlp[:, None]
        )
        txt = txt + t_gate_msa.unsqueeze(1) * attn.to_add_out(t_out)
        txt = txt + t_gate_mlp.unsqueeze(1) * block.ff_context(
            block.norm2_context(txt) * (1 + t_scale_mlp[:, None]) + t_shift_mlp[:, None]
        )
        if out_cond is not None:
            c = c + c_gate_msa.unsqueeze(1) * attn.to_out[1](attn.to_out[0](out_cond))
            c = c + c_gate_mlp.unsqueeze(1) * block.ff(
                block.norm2(c) * (1 + c_scale_mlp[:, None]) + c_shift_mlp[:, None]
            )
        elif c is not None:
            c = None  # the final layer: condition tokens are not needed further
        return txt, x, c

    def _single_block(
        self,
        block: nn.Module,
        layer: int,
        h: torch.Tensor,
        c: torch.Tensor | None,
        temb: torch.Tensor,
        ctemb: torch.Tensor | None,
        rope_main: Rope,
        rope_cond: Rope | None,
        cache: ConditionCache | None,
        recorder: list[torch.Tensor] | None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """One single-stream block: joint text+noise tokens ``(B, L + N, dim)`` and
        condition tokens ``(B, M, dim)``."""
        attn = block.attn
        nh, gate = block.norm(h, emb=temb)
        mlp = block.act_mlp(block.proj_mlp(nh))
        q = attn.norm_q(_heads(attn.to_q(nh), _head_dim(attn)))
        k = attn.norm_k(_heads(attn.to_k(nh), _head_dim(attn)))
        v = _heads(attn.to_v(nh), _head_dim(attn))
        cond = None
        if c is not None:
            nc, c_gate = block.norm(c, emb=ctemb)
            cond = self._cond_qkv(attn, layer, nc)
        out_main, out_cond = self._attend(layer, q, k, v, cond, rope_main, rope_cond, cache, recorder)
        h = h + gate.unsqueeze(1) * block.proj_out(torch.cat([out_main, mlp], dim=2))
        if out_cond is not None:
            c_mlp = block.act_mlp(block.proj_mlp(nc))
            c = c + c_gate.unsqueeze(1) * block.proj_out(torch.cat([out_cond, c_mlp], dim=2))
        else:
            c = None
        return h, c


def adapter_config_for(transformer: nn.Module, **overrides: Any) -> AdapterConfig:
    """An :class:`AdapterConfig` matching ``transformer``'s block layout."""
    cfg = transformer.config
    return AdapterConfig(
        dim=cfg.num_attention_heads * cfg.attention_head_dim,
        num_layers=cfg.num_layers,
        num_single_layers=cfg.num_single_layers,
        **overrides,
    )
