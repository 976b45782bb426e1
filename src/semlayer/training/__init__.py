"""Training of the generative backends (``semlayer train``; needs ``semlayer[diffusion]``).

* :mod:`.datasets` reads the two data sets (no torch);
* :mod:`.loop` is the shared accelerate loop with checkpoints and exact resume;
* :mod:`.segmentation` trains the colourisation LoRA, :mod:`.completion` the completion UNet;
* :mod:`.synthetic` writes tiny data sets in the same format (tests, smoke runs);
* :mod:`.cli` is ``semlayer train``.
"""
