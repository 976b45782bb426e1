"""The ``diffusion`` completion backend: pix2gestalt-style completion of every visible part."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from semlayer.backends.diffusion._torch import (
    coverage_to_image,
    cpu_generator,
    resize,
    resolve_device,
    resolve_dtype,
)
from semlayer.backends.diffusion.gestalt import Gestalt, GestaltSettings, load_components
from semlayer.backends.diffusion.masks import CropBox, crop, paste, postprocess_completion, square_crop_box
from semlayer.backends.diffusion.options import CompleterOptions, parse_options
from semlayer.backends.diffusion.tiny import TINY_RESOLUTION, tiny_gestalt_components
from semlayer.backends.diffusion.weights import COMPLETION_HELP, resolve, weights_root
from semlayer.errors import InputError
from semlayer.types import AmodalPart, Drawing, VisiblePart


class DiffusionCompleter:
    """Completer protocol on the completion model.

    Per part: a square crop around it (bounding box grown by ``margin``), resized to
    ``resolution``; the occluded image is the drawing's crop (black on white), the visible
    mask the part's crop. All parts run as batches of ``batch_size``. Each predicted shape
    is pasted back at full resolution, post-processed (largest component, ring removal,
    connection to the visible mask), clipped to the other parts' visible masks and OR-ed with
    the part's own visible mask.
    """

    def __init__(self, **options: Any) -> None:
        self.options = parse_options(CompleterOptions, options, "diffusion completion")
        opts = self.options
        if opts.tiny and opts.weights is not None:
            raise InputError("diffusion completion backend: options tiny and weights exclude each other")
        self.device = resolve_device(opts.device)
        self.dtype = resolve_dtype(opts.dtype, self.device)
        if opts.tiny:
            components = tiny_gestalt_components(seed=opts.seed)
            settings = GestaltSettings(resolution=int(options.get("resolution", TINY_RESOLUTION)))
        else:
            source = resolve(opts.weights, weights_root() / "completion", COMPLETION_HELP)
            components = load_components(source, dtype=self.dtype, local_files_only=opts.local_files_only)
            settings = components.get("settings", GestaltSettings())
            if "resolution" in options:
                settings = GestaltSettings(
                    resolution=opts.resolution, condition_dropout=settings.condition_dropout
                )
        self.gestalt = Gestalt.from_components(
            components, settings=settings, device=self.device, dtype=self.dtype
        )

    def complete(self, drawing: Drawing, parts: Sequence[VisiblePart]) -> list[AmodalPart]:
        """One :class:`AmodalPart` per visible part (same id, ``fragments == (id,)``)."""
        opts = self.options
        if not parts:
            return []
        shape = drawing.shape
        owner = np.full(shape, -1, dtype=np.int64)
        for k, part in enumerate(parts):
            owner[part.mask] = k
        boxes = [square_crop_box(p.mask, margin=opts.margin) for p in parts]
        probabilities = self._predict(drawing, parts, boxes)
        completed = []
        for k, (part, box, prob) in enumerate(zip(parts, boxes, probabilities)):
            window = (
                resize(torch.from_numpy(prob)[None, None], box.side, mode="bilinear")[0, 0].numpy() >= 0.5
            )
            predicted = paste(window, box, shape)
            allowed = (owner >= 0) & (owner != k)
            amodal = postprocess_completion(
                predicted,
                part.mask,
                allowed,
                stroke_width=drawing.stroke_width,
                max_distance=opts.max_distance,
                ring_width=opts.ring_width,
                connect_radius=opts.connect_radius,
            )
            completed.append(
                AmodalPart(
                    id=part.id,
                    visible=part.mask,
                    amodal=amodal,
                    kind=part.kind,
                    fragments=(part.id,),
                    method="diffusion",
                )
            )
        return completed

    def _predict(
        self, drawing: Drawing, parts: Sequence[VisiblePart], boxes: list[CropBox]
    ) -> list[np.ndarray]:
        """Inside-probabilities ``(R, R)`` float32, one per part."""
        res = self.gestalt.settings.resolution
        occluded, visible = [], []
        for part, box in zip(parts, boxes):
            cov = crop(drawing.coverage.astype(np.float32), box, fill=0.0)
            vis = crop(part.mask.astype(np.float32), box, fill=0.0)
            occluded.append(resize(coverage_to_image(cov)[None], res, mode="auto"))
            visible.append(resize(torch.from_numpy(vis)[None, None], res, mode="auto"))
        out: list[np.ndarray] = []
        generator = cpu_generator(self.options.seed)
        step = self.options.batch_size
        for start in range(0, len(parts), step):
            prob = self.gestalt.complete(
                torch.cat(occluded[start : start + step]),
                torch.cat(visible[start : start + step]),
                steps=self.options.steps,
                guidance=self.options.guidance,
                generator=generator,
            )
            out.extend(p.cpu().numpy().astype(np.float32) for p in prob)
        return out
