"""Exception types. Every error a user can cause is an :class:`InputError` (exit code 2)."""

from __future__ import annotations


class SemlayerError(Exception):
    """Base class of all semlayer errors."""


class InputError(SemlayerError, ValueError):
    """The input file or argument is unusable (malformed, empty, too large, unsafe...).

    The message is one line that names the problem; the CLI prints it and exits with 2.
    """


class MissingExtraError(SemlayerError, ImportError):
    """An optional backend needs packages of an extra that is not installed."""

    def __init__(self, extra: str, what: str) -> None:
        super().__init__(
            f"{what} needs the optional dependencies of semlayer[{extra}]; "
            f"install them with: pip install 'semlayer[{extra}]'"
        )
        self.extra = extra


class MissingWeightsError(SemlayerError, FileNotFoundError):
    """A learned backend was selected but its weights are not available locally."""


class TimeLimitExceeded(BaseException):
    """An icon ran past ``semlayer batch --timeout``. A :class:`BaseException`, as
    ``KeyboardInterrupt`` is, so that no ``except Exception`` on the way swallows it."""
