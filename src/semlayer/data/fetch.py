"""Fetch Iconify JSON icon sets from npm into a cache folder.

Equivalent shell commands, for one set::

    npm pack @iconify-json/twemoji --pack-destination cache/icons
    mkdir -p cache/icons/twemoji && tar -xzf cache/icons/iconify-json-twemoji-*.tgz -C cache/icons/twemoji

which leaves ``cache/icons/twemoji/package/icons.json`` (what the readers look for).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tarfile
from collections.abc import Sequence
from pathlib import Path

from semlayer.data.sources import check_not_reserved
from semlayer.errors import InputError
from semlayer.io.atomic import make_folder


def fetch_sets(
    sets: Sequence[str], cache: str | Path, *, npm: str = "npm", force: bool = False, evaluation: bool = False
) -> dict[str, Path]:
    """``npm pack`` each ``@iconify-json/<set>[@version]`` into ``cache`` and unpack it.

    Returns set -> path of its ``icons.json``. A set already unpacked is kept unless
    ``force``. Raises ``ValueError`` for reserved sets (with ``evaluation``: for the others;
    keep the two in different caches) or a missing npm, :class:`InputError` for a set or
    version npm does not have, ``RuntimeError`` when npm fails otherwise (no network, say).
    """
    cache = Path(cache)
    make_folder(cache)
    exe = shutil.which(npm)
    out: dict[str, Path] = {}
    for spec in sets:
        name, _, version = spec.partition("@")
        check_not_reserved(name, evaluation=evaluation)
        target = cache / name
        icons = target / "package" / "icons.json"
        if icons.is_file() and not force:
            out[name] = icons
            continue
        if exe is None:
            raise ValueError(f"{npm!r} not found on PATH; install Node.js/npm to fetch icon sets")
        package = f"@iconify-json/{name}" + (f"@{version}" if version else "")
        proc = subprocess.run(
            [exe, "pack", package, "--pack-destination", str(cache), "--json"],
            capture_output=True, text=True, check=False,
        )
        if proc.returncode != 0:
            if any(code in proc.stderr for code in ("E404", "npm error 404", "ETARGET")):
                raise InputError(f"no icon set {spec!r} on npm: {package} does not exist (set names are Iconify prefixes, such as twemoji)")
            lines = [line.strip() for line in proc.stderr.splitlines() if line.strip()]
            raise RuntimeError(f"npm pack {package} failed: {' | '.join(lines)[-400:]}")
        try:
            filename = json.loads(proc.stdout)[0]["filename"]
        except (ValueError, LookupError, TypeError):
            raise RuntimeError(f"npm pack {package}: unexpected output {proc.stdout[-200:]!r}") from None
        archive = cache / Path(filename).name
        if target.exists():
            shutil.rmtree(target)
        target.mkdir(parents=True)
        with tarfile.open(archive, "r:gz") as tar:
            tar.extractall(target, filter="data")
        if not icons.is_file():
            raise RuntimeError(f"{archive}: no package/icons.json inside")
        out[name] = icons
    return out
