"""Name -> factory registries for the stage backends.

A factory takes the stage config's ``options`` as keyword arguments and returns an object
that satisfies the stage's Protocol (see :mod:`semlayer.stages`). Heavy backends register a
factory that imports its module only when called, so the default install never imports torch.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from semlayer.errors import InputError

Factory = Callable[..., Any]

_REGISTRIES: dict[str, dict[str, Factory]] = {
    "segment": {},
    "complete": {},
    "vectorize": {},
}


def register(stage: str, name: str, factory: Factory) -> None:
    """Register ``factory`` as backend ``name`` of ``stage`` (replacing any earlier one)."""
    if stage not in _REGISTRIES:
        raise ValueError(f"unknown stage {stage!r}; expected one of {sorted(_REGISTRIES)}")
    _REGISTRIES[stage][name] = factory


def names(stage: str) -> list[str]:
    _load_builtin()
    return sorted(_REGISTRIES[stage])


def create(stage: str, name: str, **options: Any) -> Any:
    """Build the backend ``name`` of ``stage``; unknown names, and options the backend
    does not take, raise :class:`InputError`."""
    _load_builtin()
    registry = _REGISTRIES[stage]
    if name not in registry:
        raise InputError(
            f"unknown {stage} backend {name!r}; available: {', '.join(sorted(registry))}"
        )
    try:
        return registry[name](**options)
    except TypeError as exc:
        found = re.search(r"unexpected keyword argument '([^']+)'", str(exc))
        if found is None:
            raise
        raise InputError(f"the {stage} backend {name!r} has no option {found.group(1)!r}") from None


_loaded = False


def _load_builtin() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    from semlayer.backends import register_builtin

    register_builtin()
