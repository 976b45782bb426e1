"""Atomic file output: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from semlayer.errors import InputError


def _temporary(path: Path, data: bytes) -> str:
    """A temporary file beside ``path`` holding ``data``, with the usual file mode."""
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual file mode
    except BaseException:
        _unlink(tmp)
        raise
    return tmp


def _unlink(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass


def write_atomic(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one."""
    write_all_atomic([(path, data)])


def write_all_atomic(items: Sequence[tuple[str | Path, bytes | str]]) -> None:
    """Write several files so that either all are written or none is: every temporary file
    is written first, and only then are they renamed into place. A file that cannot be
    written (a folder in the way, no permission, a full disk) raises :class:`InputError`
    naming it, and nothing is left behind."""
    temps: list[tuple[str, Path]] = []
    try:
        for path, data in items:
            path = Path(path)
            if path.is_dir():
                raise InputError(f"cannot write {path}: it is a folder")
            try:
                temps.append((_temporary(path, data.encode("utf-8") if isinstance(data, str) else data), path))
            except OSError as exc:
                raise InputError(f"cannot write {path}: {exc.strerror or exc}") from None
        for k, (tmp, path) in enumerate(temps):
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise InputError(f"cannot write {path}: {exc.strerror or exc}") from None
            temps[k] = ("", path)
    finally:
        for tmp, _ in temps:
            if tmp:
                _unlink(tmp)


def make_folder(path: str | Path) -> Path:
    """Create the output folder ``path`` (and its parents) if need be; a file in the way or
    a folder that cannot be made raises :class:`InputError` naming it."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        blocker = next((p for p in (path, *path.parents) if p.exists() and not p.is_dir()), None)
        if blocker == path:
            raise InputError(f"output {path} exists and is not a folder") from None
        if blocker is not None:
            raise InputError(f"cannot make the folder {path}: {blocker} is a file") from None
        raise InputError(f"cannot make the folder {path}: {exc.strerror or exc}") from None
    return path
