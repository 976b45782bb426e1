"""The refiner's network in numpy: a small U-Net (three poolings, 3 x 3 convolutions, ReLU,
nearest-neighbour upsampling, skip connections by concatenation) that maps the
:mod:`~semlayer.backends.learned.features` channels to one logit per cell: is this cell in
the part's complete shape.

The layer names and weight layouts are those of the torch module of
:mod:`semlayer.training.refine` (``(out, in, 3, 3)`` kernels), which writes the weights.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SKIP = 4.0
"""The logit starts from the classical completion: ``SKIP * (2 * amodal - 1)`` is added to
the network's output (``amodal``: channel :data:`SKIP_CHANNEL` of the input), so that the
network learns corrections to it."""
SKIP_CHANNEL = 1

WIDTHS = (16, 32, 64)
"""Feature channels at full, half and quarter resolution (the bottleneck, at an eighth,
has as many as the quarter)."""


def layer_shapes(inputs: int, widths: tuple[int, int, int] = WIDTHS) -> dict[str, tuple[int, ...]]:
    """Every weight's name and shape: ``NAME.w`` kernels, ``NAME.b`` biases."""
    c1, c2, c3 = widths
    convs = {
        "e1a": (c1, inputs), "e1b": (c1, c1),
        "e2a": (c2, c1), "e2b": (c2, c2),
        "e3a": (c3, c2), "e3b": (c3, c3),
        "ma": (c3, c3), "mb": (c3, c3),
        "d3a": (c2, 2 * c3), "d3b": (c2, c2),
        "d2a": (c1, 2 * c2), "d2b": (c1, c1),
        "d1a": (c1, 2 * c1), "d1b": (c1, c1),
    }
    shapes: dict[str, tuple[int, ...]] = {}
    for name, (out, inp) in convs.items():
        shapes[f"{name}.w"] = (out, inp, 3, 3)
        shapes[f"{name}.b"] = (out,)
    shapes["head.w"] = (1, c1, 1, 1)
    shapes["head.b"] = (1,)
    return shapes


def _conv3(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    n, c, h, wd = x.shape
    xp = np.pad(x, ((0, 0), (0, 0), (1, 1), (1, 1)))
    cols = np.stack([xp[:, :, dy : dy + h, dx : dx + wd] for dy in range(3) for dx in range(3)], axis=2)
    out = np.matmul(w.reshape(w.shape[0], -1), cols.reshape(n, c * 9, h * wd))
    out += b[None, :, None]
    return out.reshape(n, w.shape[0], h, wd)


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, out=x)


def _pool(x: np.ndarray) -> np.ndarray:
    n, c, h, w = x.shape
    return x.reshape(n, c, h // 2, 2, w // 2, 2).max(axis=(3, 5))


def _up(x: np.ndarray) -> np.ndarray:
    return x.repeat(2, axis=2).repeat(2, axis=3)


class RefinerNet:
    """The network with its weights (a ``.npz`` of the arrays :func:`layer_shapes` names)."""

    def __init__(self, weights: dict[str, np.ndarray], inputs: int) -> None:
        widths = tuple(int(weights[f"{k}.b"].shape[0]) for k in ("e1a", "e2a", "e3a"))
        expected = layer_shapes(inputs, widths)  # type: ignore[arg-type]
        problems = [k for k, s in expected.items() if k not in weights or tuple(weights[k].shape) != s]
        if problems:
            raise ValueError(f"refiner weights do not fit the network: {', '.join(problems[:4])}")
        self.w = {k: np.asarray(weights[k], dtype=np.float32) for k in expected}

    @classmethod
    def load(cls, path: str | Path, inputs: int) -> RefinerNet:
        with np.load(path) as data:
            return cls({k: data[k] for k in data.files}, inputs)

    def _block(self, x: np.ndarray, name: str) -> np.ndarray:
        x = _relu(_conv3(x, self.w[f"{name}a.w"], self.w[f"{name}a.b"]))
        return _relu(_conv3(x, self.w[f"{name}b.w"], self.w[f"{name}b.b"]))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """``(N, C, R, R)`` inputs (R a multiple of 8) -> ``(N, R, R)`` logits."""
        x = np.asarray(x, dtype=np.float32)
        e1 = self._block(x, "e1")
        e2 = self._block(_pool(e1), "e2")
        e3 = self._block(_pool(e2), "e3")
        m = self._block(_pool(e3), "m")
        d3 = self._block(np.concatenate([_up(m), e3], axis=1), "d3")
        d2 = self._block(np.concatenate([_up(d3), e2], axis=1), "d2")
        d1 = self._block(np.concatenate([_up(d2), e1], axis=1), "d1")
        head = self.w["head.w"].reshape(1, -1)
        n, c, h, w = d1.shape
        out = np.matmul(head, d1.reshape(n, c, h * w)) + self.w["head.b"][None, :, None]
        return out.reshape(n, h, w) + SKIP * (2.0 * x[:, SKIP_CHANNEL] - 1.0)
