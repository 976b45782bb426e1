"""semlayer: give flattened monochrome icons their layers back.

>>> from semlayer import decompose                        # doctest: +SKIP
>>> icon = decompose("examples/cup.svg")                   # doctest: +SKIP
>>> open("cup-layers.svg", "w").write(icon.to_svg())       # doctest: +SKIP
"""

from __future__ import annotations

__version__ = "0.1.0"
__all__ = ["decompose", "PipelineConfig", "InputError", "__version__"]


def __getattr__(name: str):
    if name == "decompose":
        from semlayer.pipeline import decompose

        return decompose
    if name == "PipelineConfig":
        from semlayer.config import PipelineConfig

        return PipelineConfig
    if name == "InputError":
        from semlayer.errors import InputError

        return InputError
    raise AttributeError(f"module 'semlayer' has no attribute {name!r}")
