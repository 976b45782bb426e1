"""The paper's generative backends (``pip install 'semlayer[diffusion]'``), for users with a GPU.

* ``segment`` backend ``diffusion``: segmentation as colourisation, an EasyControl-style
  condition LoRA on a FLUX.1-dev transformer (:mod:`.flux_condition`, :mod:`.colorize`);
  25 flow-matching steps, guidance 4.5, at 512 px; colours -> instances with the paper's
  refinement (:mod:`.masks`).
* ``complete`` backend ``diffusion``: pix2gestalt-style amodal completion, a latent-diffusion
  UNet on ``concat(z_t, z_occ, m_vis)`` with CLIP image cross-attention (:mod:`.gestalt`);
  50 DDIM steps at 256 px, with the paper's post-processing.

Select them with ``--backend segment=diffusion --backend complete=diffusion`` and set options
with ``--option segment.KEY=VALUE`` (see :class:`.options.SegmenterOptions` and
:class:`.options.CompleterOptions`), or in Python::

    cfg = PipelineConfig().with_backends(segment="diffusion", complete="diffusion")
    cfg = replace(cfg, segment=replace(cfg.segment, options={"weights": "/models/seg"}))

Weights layout (``$SEMLAYER_WEIGHTS``, default ``~/.cache/semlayer/weights``)::

    segmentation/                  `semlayer train segmentation --out` writes this
      adapter_config.json
      condition_lora.safetensors
      base/                        optional FLUX.1-dev in diffusers layout (else option base=)
    completion/                    `semlayer train completion --out` writes this
      unet/ vae/ image_encoder/ scheduler/ semlayer_completion.json

Without torch the factories raise :class:`~semlayer.errors.MissingExtraError`; without
weights, :class:`~semlayer.errors.MissingWeightsError` saying what to obtain and where to
put it. ``tiny=true`` builds tiny random models instead (tests, smoke runs; output is noise).
This module imports no torch until a factory is called.
"""

from __future__ import annotations

from typing import Any

from semlayer.backends.diffusion._deps import require_extra


def make_segmenter(**options: Any):
    """The ``diffusion`` segmentation backend (:class:`.segmenter.DiffusionSegmenter`)."""
    require_extra("the diffusion segmentation backend")
    from semlayer.backends.diffusion.segmenter import DiffusionSegmenter

    return DiffusionSegmenter(**options)


def make_completer(**options: Any):
    """The ``diffusion`` completion backend (:class:`.completer.DiffusionCompleter`)."""
    require_extra("the diffusion completion backend")
    from semlayer.backends.diffusion.completer import DiffusionCompleter

    return DiffusionCompleter(**options)


__all__ = ["make_segmenter", "make_completer"]
