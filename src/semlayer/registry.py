"""Name -> factory registries for the stage backends.

A factory takes the stage config's ``options`` as keyword arguments and returns an object
that satisfies the stage's Protocol (see :mod:`semlayer.stages`). Heavy backends register a
factory that imports its module only when called, so the default install never imports torch.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from collections.abc import Callable
from typing import Any

from semlayer.errors import InputError, SemlayerError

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


def _factory(stage: str, name: str) -> Factory:
    _load_builtin()
    registry = _REGISTRIES[stage]
    if name not in registry:
        raise InputError(
            f"unknown {stage} backend {name!r}; available: {', '.join(sorted(registry))}"
        )
    return registry[name]


def _no_option(stage: str, name: str, option: str) -> InputError:
    return InputError(f"the {stage} backend {name!r} has no option {option!r}")


def create(stage: str, name: str, **options: Any) -> Any:
    """Build the backend ``name`` of ``stage``. Unknown names, options the backend does not
    take, and option values it refuses (a ``ValueError`` of its constructor) raise
    :class:`InputError`: options come from the user."""
    check(stage, name, **options)
    factory = _factory(stage, name)
    try:
        return factory(**options)
    except SemlayerError:
        raise
    except TypeError as exc:
        found = re.search(r"unexpected keyword argument '([^']+)'", str(exc))
        if found is None:
            raise
        raise _no_option(stage, name, found.group(1)) from None
    except ValueError as exc:
        raise InputError(f"the {stage} backend {name!r}: {exc}") from None


def check(stage: str, name: str, **options: Any) -> None:
    """Raise the :class:`InputError` that :func:`create` would for an unknown backend or
    an option it does not take, without building the backend (which may load weights).

    A factory may name what it builds in a ``target`` attribute (a function returning the
    class or function); its signature is checked, and a class that takes any keyword may
    list the ones it takes in an ``OPTIONS`` attribute. Other backends that take any
    keyword check their options themselves, and targets that cannot be imported here (a
    missing extra) pass: :func:`create` reports those."""
    factory = _factory(stage, name)
    target = getattr(factory, "target", None)
    try:
        built = target() if target is not None else factory
        signature = inspect.signature(built)
    except (ImportError, TypeError, ValueError):
        return
    params = signature.parameters.values()
    listed = getattr(built, "OPTIONS", None)
    if any(p.kind is p.VAR_KEYWORD for p in params) and listed is None:
        return
    accepted = {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    accepted.update(listed or ())
    for option in options:
        if option not in accepted:
            raise _no_option(stage, name, option)
    if dataclasses.is_dataclass(built):
        for field in dataclasses.fields(built):
            if field.name in options:
                problem = _type_problem(field, options[field.name])
                if problem:
                    raise InputError(f"the {stage} backend {name!r}: option {field.name!r} must be {problem}, got {options[field.name]!r}")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _type_problem(field: dataclasses.Field, value: Any) -> str | None:
    """What an option of a dataclass backend must be, when ``value`` is not that (judged
    by the field's default, or by its annotation where the default is ``None``)."""
    default = field.default
    if default is dataclasses.MISSING or (value is None and "None" in str(field.type)):
        return None
    if isinstance(default, bool):
        return None if isinstance(value, bool) else "true or false"
    if isinstance(default, int):
        return None if isinstance(value, int) and not isinstance(value, bool) else "an integer"
    if isinstance(default, float):
        return None if _is_number(value) else "a number"
    if isinstance(default, str):
        return None if isinstance(value, str) else "a string"
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)):
            return "a list"
        if default and all(_is_number(v) for v in default) and not all(_is_number(v) for v in value):
            return "a list of numbers"
        return None
    if default is None and value is not None:
        annotation = str(field.type)
        if ("float" in annotation or "int" in annotation) and "str" not in annotation and not _is_number(value):
            return "a number or null"
    return None


_loaded = False


def _load_builtin() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    from semlayer.backends import register_builtin

    register_builtin()
