"""Training examples for the learned refiner (:mod:`semlayer.backends.learned`).

For every case the classical pipeline runs; each of its layers that has parts above it and
matches a ground-truth part (visible IoU at least :data:`MIN_MATCH_IOU`) gives one example:
the refiner's input (:func:`semlayer.backends.learned.features.part_inputs`), the true
complete shape resampled to the same cells, and the share of each cell that the parts above
paint (the loss counts only there: elsewhere the answer is fixed). Masks are stored as
bytes (coverage times 255).

``examples_of_case`` needs numpy only; the training loop (:func:`train`) needs torch.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from semlayer.backends.learned import features as ft

MIN_MATCH_IOU = 0.5
MIN_ABOVE_CELLS = 1.0
"""A part needs this many cells' worth of upper area in its crop to give an example."""


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b)) / union if union else 1.0


def examples_of_case(task: tuple[str, str]) -> dict[str, np.ndarray]:
    """``(case folder, "svg" | "png")`` -> arrays ``x`` (N, C, R, R), ``y`` and ``weight``
    (N, R, R), all uint8."""
    folder, kind = task
    from semlayer import decompose
    from semlayer.data.cases import load_case
    from semlayer.errors import InputError
    from semlayer.metrics import match_parts

    case = load_case(folder)
    res = ft.RESOLUTION
    empty = {
        "x": np.zeros((0, len(ft.CHANNELS), res, res), np.uint8),
        "y": np.zeros((0, res, res), np.uint8),
        "weight": np.zeros((0, res, res), np.uint8),
    }
    try:
        icon = decompose(Path(folder) / f"input.{kind}")
    except InputError:
        return empty
    amodal = [layer.part.amodal for layer in icon.layers]
    if len(amodal) < 2:
        return empty
    visible, above, below = ft.stack_context(amodal)
    matches = match_parts(np.stack(visible), case.gt_visible)
    xs, ys, ws = [], [], []
    for g, k in sorted(matches.items()):
        if not above[k].any() or _iou(visible[k], case.gt_visible[g]) < MIN_MATCH_IOU:
            continue
        crop = ft.crop_for(amodal[k], above[k])
        if crop is None:
            continue
        weight = ft.area_resample(above[k].astype(np.float32), crop)
        if weight.sum() < MIN_ABOVE_CELLS:
            continue
        x = ft.part_inputs(visible[k], amodal[k], above[k], below[k], icon.drawing.ink, icon.drawing.stroke_width, crop)
        xs.append(x)
        ys.append(ft.area_resample(case.gt_amodal[g].astype(np.float32), crop))
        ws.append(weight)
    if not xs:
        return empty

    def q(a: list[np.ndarray]) -> np.ndarray:
        return np.clip(np.round(np.stack(a) * 255.0), 0, 255).astype(np.uint8)

    return {"x": q(xs), "y": q(ys), "weight": q(ws)}


def build_examples(folders: list[str], kind: str, out: str | Path, *, jobs: int = 1) -> int:
    """Write the examples of ``folders`` to ``out`` (``.npz``); the number of examples."""
    from semlayer.data.cases import map_cases

    parts = map_cases(examples_of_case, [(f, kind) for f in folders], jobs=jobs, chunksize=4)
    arrays = {key: np.concatenate([p[key] for p in parts]) for key in ("x", "y", "weight")}
    arrays["case"] = np.concatenate([np.full(len(p["x"]), i, np.int32) for i, p in enumerate(parts)])
    np.savez_compressed(out, **arrays)
    return int(len(arrays["x"]))


def torch_refiner(inputs: int, widths: tuple[int, int, int] | None = None):
    """The torch twin of :class:`semlayer.backends.learned.net.RefinerNet` (same layer
    names, same arithmetic), for training."""
    import torch
    from torch import nn
    from torch.nn import functional as F

    from semlayer.backends.learned.net import SKIP, SKIP_CHANNEL, WIDTHS, layer_shapes

    shapes = layer_shapes(inputs, widths or WIDTHS)

    class Refiner(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            for key, shape in shapes.items():
                if key.endswith(".w"):
                    name = key[:-2]
                    out, inp, k, _ = shape
                    self.add_module(name, nn.Conv2d(inp, out, k, padding=k // 2))

        def block(self, x, name):
            x = F.relu(getattr(self, f"{name}a")(x))
            return F.relu(getattr(self, f"{name}b")(x))

        def forward(self, x):
            e1 = self.block(x, "e1")
            e2 = self.block(F.max_pool2d(e1, 2), "e2")
            e3 = self.block(F.max_pool2d(e2, 2), "e3")
            m = self.block(F.max_pool2d(e3, 2), "m")
            up = lambda t: F.interpolate(t, scale_factor=2, mode="nearest")  # noqa: E731
            d3 = self.block(torch.cat([up(m), e3], 1), "d3")
            d2 = self.block(torch.cat([up(d3), e2], 1), "d2")
            d1 = self.block(torch.cat([up(d2), e1], 1), "d1")
            return self.head(d1)[:, 0] + SKIP * (2.0 * x[:, SKIP_CHANNEL] - 1.0)

        def numpy_weights(self) -> dict[str, np.ndarray]:
            out = {}
            for name, module in self.named_children():
                out[f"{name}.w"] = module.weight.detach().cpu().numpy().astype(np.float32)
                out[f"{name}.b"] = module.bias.detach().cpu().numpy().astype(np.float32)
            return out

    return Refiner()


def _dihedral(t, k: int):
    """One of the 8 symmetries of the square on the last two axes of a torch tensor."""
    import torch

    if k & 4:
        t = t.transpose(-1, -2)
    return torch.flip(t, dims=[d for d, bit in ((-1, 1), (-2, 2)) if k & bit]) if k & 3 else t


def train(
    examples: str | Path | list[str | Path],
    out: str | Path,
    *,
    validation: str | Path | None = None,
    epochs: int = 8,
    batch: int = 32,
    lr: float = 2e-3,
    seed: int = 0,
    log=print,
) -> dict[str, float]:
    """Train the refiner on an examples file (:func:`build_examples`) and write its weights
    (``.npz``, float32) to ``out``. The loss is the binary cross-entropy of each cell's
    logit against the true shape's coverage, weighted by the cell's upper area. Returns the
    last epoch's mean training loss and, with ``validation``, the validation loss."""
    import torch
    from torch.nn import functional as F

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    def load(path):
        with np.load(path) as d:
            return (
                torch.from_numpy(d["x"].astype(np.float32) / 255.0),
                torch.from_numpy(d["y"].astype(np.float32) / 255.0),
                torch.from_numpy(d["weight"].astype(np.float32) / 255.0),
            )

    files = examples if isinstance(examples, list) else [examples]
    x, y, w = (torch.cat(t) for t in zip(*(load(f) for f in files)))
    model = torch_refiner(x.shape[1])
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    steps = epochs * ((len(x) + batch - 1) // batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps, pct_start=0.15)

    def loss_of(xb, yb, wb):
        logits = model(xb)
        raw = F.binary_cross_entropy_with_logits(logits, yb, reduction="none")
        return (raw * wb).sum() / wb.sum().clamp_min(1.0)

    val = load(validation) if validation else None
    figures: dict[str, float] = {}
    for epoch in range(epochs):
        model.train()
        order = rng.permutation(len(x))
        total, count = 0.0, 0
        for start in range(0, len(order), batch):
            idx = torch.from_numpy(order[start : start + batch])
            k = int(rng.integers(8))
            xb, yb, wb = (_dihedral(t[idx], k) for t in (x, y, w))
            loss = loss_of(xb, yb, wb)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(idx)
            count += len(idx)
        figures["train_loss"] = total / max(count, 1)
        if val is not None:
            model.eval()
            with torch.no_grad():
                parts = [float(loss_of(*(t[i : i + 256] for t in val))) * len(val[0][i : i + 256]) for i in range(0, len(val[0]), 256)]
            figures["validation_loss"] = sum(parts) / len(val[0])
        log(f"epoch {epoch + 1}/{epochs}: " + ", ".join(f"{k} {v:.4f}" for k, v in figures.items()))
    np.savez(out, **model.numpy_weights())
    return figures
