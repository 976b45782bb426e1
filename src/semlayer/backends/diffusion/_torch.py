"""Small torch helpers shared by the generative backends and the trainers."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

_DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16, "float16": torch.float16}


def resolve_device(name: str) -> torch.device:
    """``auto`` -> CUDA when available, else CPU; other names as given."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        from semlayer.errors import InputError

        raise InputError("device 'cuda' was asked for but torch sees no CUDA GPU")
    return device


def resolve_dtype(name: str, device: torch.device) -> torch.dtype:
    """``auto`` -> bfloat16 on CUDA (float16 where bfloat16 is unsupported), float32 elsewhere."""
    if name == "auto":
        if device.type == "cuda":
            return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
        return torch.float32
    return _DTYPES[name]


def move(module: torch.nn.Module, device: torch.device, dtype: torch.dtype) -> torch.nn.Module:
    """``module.to(device)``, and to ``dtype`` only when some floating parameter differs."""
    module.to(device=device)
    if any(p.dtype != dtype for p in module.parameters() if p.is_floating_point()):
        module.to(dtype=dtype)
    return module


def cpu_generator(seed: int) -> torch.Generator:
    """A seeded CPU generator: the same noise on every device."""
    return torch.Generator(device="cpu").manual_seed(int(seed))


def randn(
    shape: tuple[int, ...], generator: torch.Generator, device: torch.device, dtype: torch.dtype
) -> torch.Tensor:
    """Standard normal noise drawn on the CPU generator, then moved."""
    return torch.randn(shape, generator=generator, dtype=torch.float32).to(device=device, dtype=dtype)


def coverage_to_image(coverage: np.ndarray) -> torch.Tensor:
    """Ink coverage float ``(H, W)`` in [0, 1] -> RGB line drawing ``(3, H, W)`` in [-1, 1]
    (black strokes on white)."""
    grey = torch.from_numpy(1.0 - 2.0 * np.clip(coverage.astype(np.float32), 0.0, 1.0))
    return grey.unsqueeze(0).expand(3, -1, -1).contiguous()


def resize(x: torch.Tensor, size: int, *, mode: str = "bilinear") -> torch.Tensor:
    """``(B, C, H, W)`` -> ``(B, C, size, size)``; ``area`` when shrinking with ``mode='auto'``."""
    if x.shape[-2:] == (size, size):
        return x
    if mode == "auto":
        mode = "area" if x.shape[-1] > size else "bilinear"
    kwargs = {} if mode in ("area", "nearest") else {"align_corners": False}
    return F.interpolate(x, size=(size, size), mode=mode, **kwargs)


def to_uint8_rgb(images: torch.Tensor) -> np.ndarray:
    """``(B, 3, H, W)`` in [-1, 1] -> ``(B, H, W, 3)`` uint8."""
    x = ((images.float().clamp(-1, 1) + 1.0) * 127.5).round().to(torch.uint8)
    return x.permute(0, 2, 3, 1).cpu().numpy()
