"""The ``diffusion`` segmentation backend: colourise with FLUX + condition LoRA, then turn
colours into visible part instances (the paper's Sec. 3.2 and its refinement)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from semlayer.backends.diffusion._torch import (
    coverage_to_image,
    cpu_generator,
    resize,
    resolve_device,
    resolve_dtype,
    to_uint8_rgb,
)
from semlayer.backends.diffusion.colorize import Colorizer, ColorizerSettings, load_base
from semlayer.backends.diffusion.flux_condition import (
    ADAPTER_CONFIG,
    ADAPTER_FILE,
    AdapterConfig,
    ConditionLoRA,
)
from semlayer.backends.diffusion.masks import colours_to_instances, part_kind
from semlayer.backends.diffusion.options import SegmenterOptions, parse_options
from semlayer.backends.diffusion.tiny import TINY_RESOLUTION, tiny_flux_components
from semlayer.backends.diffusion.weights import (
    DEFAULT_FLUX_BASE,
    SEGMENTATION_HELP,
    Source,
    missing,
    resolve,
    weights_root,
)
from semlayer.errors import InputError
from semlayer.types import Drawing, VisiblePart


class DiffusionSegmenter:
    """Segmenter protocol on the generative colouriser.

    ``segment`` pads the drawing to a square, renders it black on white at ``resolution``,
    generates a colourisation (``steps`` flow-matching steps, guidance ``guidance``), maps
    colours to palette labels at the drawing's resolution, refines (unlabelled ink takes the
    nearest label) and returns one part per connected component. The last colourisation is
    kept in ``last_colours`` (``(H, W, 3)`` uint8) for inspection.
    """

    def __init__(self, **options: Any) -> None:
        self.options = parse_options(SegmenterOptions, options, "diffusion segmentation")
        opts = self.options
        if opts.tiny and opts.weights is not None:
            raise InputError("diffusion segmentation backend: options tiny and weights exclude each other")
        self.device = resolve_device(opts.device)
        self.dtype = resolve_dtype(opts.dtype, self.device)
        if opts.tiny:
            resolution = int(options.get("resolution", TINY_RESOLUTION))
            settings = ColorizerSettings(
                resolution=resolution,
                condition_resolution=resolution,
                max_sequence_length=int(options.get("max_sequence_length", 8)),
            )
            self.colorizer = Colorizer.from_components(
                tiny_flux_components(seed=opts.seed),
                rank=4,
                settings=settings,
                device=self.device,
                dtype=self.dtype,
            )
            self.prompt = opts.prompt or self.colorizer.adapter_config.prompt
        else:
            self.colorizer, self.prompt = self._load(opts, explicit_resolution="resolution" in options)
        if opts.cfg == "embedded" and not self.colorizer.model.guidance_embeds:
            raise InputError(
                "diffusion segmentation backend: cfg 'embedded' needs a guidance-distilled base "
                "(FLUX.1-dev); this transformer has no guidance embedding, use cfg 'true' or 'auto'"
            )
        self.last_colours: np.ndarray | None = None

    def _load(self, opts: SegmenterOptions, *, explicit_resolution: bool) -> tuple[Colorizer, str]:
        adapter = resolve(opts.weights, weights_root() / "segmentation", SEGMENTATION_HELP)
        folder = _adapter_folder(adapter, local_files_only=opts.local_files_only)
        try:
            config = AdapterConfig.from_json((folder / ADAPTER_CONFIG).read_text())
        except ValueError as exc:
            raise InputError(f"diffusion segmentation backend: {folder / ADAPTER_CONFIG}: {exc}") from exc
        if opts.base is not None:
            base_value = opts.base
        elif (folder / "base").is_dir():
            base_value = str(folder / "base")
        else:
            base_value = config.base or DEFAULT_FLUX_BASE
        base = resolve(base_value, Path(base_value), SEGMENTATION_HELP)
        components = load_base(base, dtype=self.dtype, local_files_only=opts.local_files_only)
        lora = ConditionLoRA(config)
        try:
            lora.load_weights(folder)
        except ValueError as exc:
            raise InputError(f"diffusion segmentation backend: {exc}") from exc
        settings = ColorizerSettings(
            resolution=opts.resolution if explicit_resolution else config.resolution,
            condition_resolution=config.condition_resolution,
            max_sequence_length=opts.max_sequence_length,
            position_offset=config.position_offset,
        )
        colorizer = Colorizer.from_components(
            components, lora=lora, settings=settings, device=self.device, dtype=self.dtype
        )
        return colorizer, opts.prompt or config.prompt

    def colourise(self, drawing: Drawing) -> np.ndarray:
        """The generated colourisation at the drawing's resolution, ``(H, W, 3)`` uint8."""
        opts = self.options
        h, w = drawing.shape
        side = max(h, w)
        coverage = np.zeros((side, side), dtype=np.float32)
        coverage[:h, :w] = drawing.coverage
        image = resize(coverage_to_image(coverage)[None], self.colorizer.settings.resolution, mode="auto")
        out = self.colorizer.generate(
            image,
            [self.prompt],
            steps=opts.steps,
            guidance=opts.guidance,
            cfg=opts.cfg,
            generator=cpu_generator(opts.seed),
        )
        out = resize(out.float(), side, mode="nearest")
        return to_uint8_rgb(out)[0][:h, :w]

    def segment(self, drawing: Drawing) -> list[VisiblePart]:
        """Visible part instances, ids 0..K-1: disjoint, one 8-connected component each,
        together covering ``drawing.ink``."""
        rgb = self.colourise(drawing)
        self.last_colours = rgb
        instances = colours_to_instances(rgb, drawing.ink, min_area=self.options.min_part_area)
        parts = []
        for k, inst in enumerate(instances):
            kind, face = part_kind(inst.mask, drawing.ink, drawing.stroke_width)
            parts.append(VisiblePart(id=k, mask=inst.mask, kind=kind, face=face))  # type: ignore[arg-type]
        return parts


def _adapter_folder(source: Source, *, local_files_only: bool) -> Path:
    """The local folder holding the adapter files (downloaded into the hub cache for hub ids)."""
    if source.local:
        folder = source.path
        absent = [name for name in (ADAPTER_CONFIG, ADAPTER_FILE) if not (folder / name).is_file()]
        if absent:
            raise missing(SEGMENTATION_HELP, f"{', '.join(absent)} not found in {folder}")
        return folder
    from huggingface_hub import hf_hub_download

    try:
        paths = [
            hf_hub_download(source.value, name, local_files_only=local_files_only)
            for name in (ADAPTER_CONFIG, ADAPTER_FILE)
        ]
    except Exception as exc:  # noqa: BLE001 - the hub raises many types; all mean "not obtainable"
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise missing(
            SEGMENTATION_HELP, f"could not get the adapter from hub id {source.value!r}: {first}"
        ) from exc
    return Path(paths[0]).parent
