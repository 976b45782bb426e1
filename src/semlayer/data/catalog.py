"""Normalised icons of a source, cached, deduplicated and split into dev / tune / train.

The split is a pure function of the icon set and the icon's *family*: icons linked by a
shared name stem (skin-tone variants) or by identical geometry (duplicates under another
name) form one family, and a family never straddles two splits. Exact geometry duplicates
are dropped (the first name in sort order stays).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from semlayer.data.normalize import (
    NORMALIZER_VERSION,
    FilterConfig,
    ReferenceIcon,
    ReferencePart,
    Rejected,
    geometry_key,
    name_stem,
    part_keys,
    normalize_icon,
)
from semlayer.data.sources import IconSVG, SetInfo, find_icon_sets, iter_icons

SPLITS: tuple[str, ...] = ("dev", "tune", "train", "eval")
"""``eval``: every icon of a set reserved for independent evaluation (never trained or tuned on)."""
SPLIT_FRACTIONS: dict[str, tuple[float, float]] = {
    "flat-color-icons": (0.4, 0.4),
}
"""Per set: the shares of families in ``dev`` and ``tune`` (the rest is ``train``)."""
DEFAULT_FRACTIONS: tuple[float, float] = (0.1, 0.1)


def unit_hash(text: str) -> float:
    """A deterministic number in [0, 1) from ``text`` (SHA-256 based).

    >>> round(unit_hash("twemoji/duck"), 6) == round(unit_hash("twemoji/duck"), 6)
    True
    """
    return int(hashlib.sha256(text.encode("utf-8")).hexdigest()[:13], 16) / float(16**13)


def split_of(set_name: str, family: str) -> str:
    """``"dev"``, ``"tune"`` or ``"train"`` for a family (its smallest stem) of a set;
    ``"eval"`` for every icon of a reserved set."""
    from semlayer.data.sources import RESERVED_SETS

    if set_name in RESERVED_SETS:
        return "eval"
    dev, tune = SPLIT_FRACTIONS.get(set_name, DEFAULT_FRACTIONS)
    u = unit_hash(f"split/{set_name}/{family}")
    if u < dev:
        return "dev"
    if u < dev + tune:
        return "tune"
    return "train"


@dataclass(frozen=True)
class CatalogEntry:
    """A deduplicated reference icon with its split and its place in selection order."""

    icon: ReferenceIcon
    stem: str
    family: str
    geometry: str
    split: str
    rank: float
    """Selection order within a set and split (a hash of the icon key)."""


# ---------------------------------------------------------------------------------------
# Normalisation with a cache


def _record(result: ReferenceIcon | Rejected) -> dict:
    if isinstance(result, Rejected):
        return {"name": result.name, "rejected": result.reason}
    return {
        "name": result.name,
        "view_box": list(result.view_box),
        "parts": [{"d": p.d, "fill": p.fill, "element": p.element} for p in result.parts],
    }


def _from_record(set_name: str, rec: dict, info: SetInfo) -> ReferenceIcon | Rejected:
    if "rejected" in rec:
        return Rejected(set=set_name, name=rec["name"], reason=rec["rejected"])
    return ReferenceIcon(
        set=set_name,
        name=rec["name"],
        view_box=tuple(rec["view_box"]),  # type: ignore[arg-type]
        parts=tuple(ReferencePart(**p) for p in rec["parts"]),
        info=info,
    )


WORKER_DIED = "the worker process died normalising it (a crash in a native library, or killed for lack of memory)"


def _died_normalising(args: tuple[IconSVG, FilterConfig]) -> Rejected:
    return Rejected(set=args[0].set, name=args[0].name, reason=WORKER_DIED)


def _normalize_one(args: tuple[IconSVG, FilterConfig]) -> ReferenceIcon | Rejected:
    icon, config = args
    return normalize_icon(icon, config=config)


def _cache_file(cache_dir: Path, set_name: str, icons_path: Path, config: FilterConfig) -> Path:
    stat = icons_path.stat()
    tag = hashlib.sha256(
        json.dumps([NORMALIZER_VERSION, asdict(config), str(icons_path.resolve()), stat.st_size, int(stat.st_mtime)]).encode()
    ).hexdigest()[:12]
    return cache_dir / f"{set_name}-{tag}.jsonl"


def normalize_source(
    source: str | Path,
    *,
    sets: Sequence[str] | None = None,
    config: FilterConfig | None = None,
    cache_dir: str | Path | None = None,
    jobs: int | None = None,
    progress: bool = False,
    evaluation: bool = False,
) -> list[ReferenceIcon | Rejected]:
    """Normalise every icon of ``sets`` under ``source`` (results cached per set;
    ``evaluation``: the reserved sets, see :func:`semlayer.data.sources.check_not_reserved`).

    The cache (one JSONL file per set and normaliser version) makes later runs instant.
    ``jobs`` worker processes (default: all cores).
    """
    config = config or FilterConfig()
    found = find_icon_sets(source)
    if sets:
        chosen = list(sets)
    else:
        from semlayer.data.sources import RESERVED_SETS

        chosen = [s for s in sorted(found) if (s in RESERVED_SETS) == evaluation]
    out: list[ReferenceIcon | Rejected] = []
    for set_name in chosen:
        if set_name not in found:
            raise ValueError(f"{source}: icon set {set_name!r} not found; available: {', '.join(sorted(found))}")
        icons = list(iter_icons(source, sets=[set_name], evaluation=evaluation))
        info = icons[0].info if icons else SetInfo(prefix=set_name)
        cache = _cache_file(Path(cache_dir), set_name, found[set_name], config) if cache_dir else None
        if cache is not None and cache.is_file():
            with cache.open("r", encoding="utf-8") as fh:
                out.extend(_from_record(set_name, json.loads(line), info) for line in fh if line.strip())
            continue
        results = run_parallel(_normalize_one, [(ic, config) for ic in icons], jobs=jobs,
                                progress=progress, desc=f"normalise {set_name}", died=_died_normalising)
        if cache is not None:
            from semlayer.io.atomic import write_atomic

            cache.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(cache, "".join(json.dumps(_record(r), sort_keys=True) + "\n" for r in results))
        out.extend(results)
    return out


def _worker_died(item):
    raise RuntimeError("a worker process died (a crash in a native library, or killed for lack of memory)")


def run_parallel(fn, items: list, *, jobs: int | None, progress: bool, desc: str, died=None) -> list:
    """``[fn(item) for item in items]`` on ``jobs`` processes (in order), with a tqdm bar.
    An item whose worker process dies gets ``died(item)`` (default: raise ``RuntimeError``)
    instead (:func:`semlayer.parallel.run_isolated`), and the others go on."""
    jobs = jobs or os.cpu_count() or 1
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(items), desc=desc, unit="icon")
    results = []
    if jobs <= 1 or len(items) < 16:
        for item in items:
            results.append(fn(item))
            if bar:
                bar.update(1)
    else:
        from semlayer.parallel import run_isolated

        results = run_isolated(fn, items, jobs, died=died or _worker_died, report=(lambda r: bar.update(1)) if bar else None)
    if bar:
        bar.close()
    return results


# ---------------------------------------------------------------------------------------
# Deduplication and split


def build_catalog(icons: Iterable[ReferenceIcon | Rejected]) -> list[CatalogEntry]:
    """Deduplicate accepted icons and assign splits; sorted by (set, split, rank)."""
    icons = list(icons)
    all_names: dict[str, set[str]] = {}
    for i in icons:
        all_names.setdefault(i.set, set()).add(i.name)
    accepted = [i for i in icons if isinstance(i, ReferenceIcon)]
    by_set: dict[str, list[ReferenceIcon]] = {}
    for icon in accepted:
        by_set.setdefault(icon.set, []).append(icon)
    entries: list[CatalogEntry] = []
    for set_name, members in sorted(by_set.items()):
        members = sorted(members, key=lambda i: i.name)
        names = all_names[set_name]
        stems = [name_stem(i.name, names=names) for i in members]
        geoms = [geometry_key(i) for i in members]
        parent = list(range(len(members)))

        def find(a: int) -> int:
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        def union(a: int, b: int) -> None:
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)

        first_by: dict[tuple[str, str], int] = {}
        for idx, (stem, geom) in enumerate(zip(stems, geoms)):
            for key in (("s", stem), ("g", geom)):
                if key in first_by:
                    union(first_by[key], idx)
                else:
                    first_by[key] = idx
        # Near duplicates: icons sharing at least half of their parts' exact geometry.
        pkeys = [set(part_keys(i)) for i in members]
        holders: dict[str, list[int]] = {}
        for idx, keys in enumerate(pkeys):
            for key in keys:
                holders.setdefault(key, []).append(idx)
        shared: dict[tuple[int, int], int] = {}
        for idxs in holders.values():
            if len(idxs) > 50:
                continue  # a ubiquitous part (a common background) says nothing
            for a_i, a in enumerate(idxs):
                for b in idxs[a_i + 1:]:
                    shared[(a, b)] = shared.get((a, b), 0) + 1
        for (a, b), n in shared.items():
            if n >= max(2, 0.5 * min(len(pkeys[a]), len(pkeys[b]))):
                union(a, b)
        family_stem: dict[int, str] = {}
        for idx, stem in enumerate(stems):
            root = find(idx)
            family_stem[root] = min(family_stem.get(root, stem), stem)
        # One icon per stem (skin-tone variants), per geometry and per set of part shapes;
        # base names (name == stem) go first, then name order.
        seen: set[tuple] = set()
        for idx in sorted(range(len(members)), key=lambda i: (members[i].name != stems[i], members[i].name)):
            icon = members[idx]
            keys = {("s", stems[idx]), ("g", geoms[idx]), ("p", frozenset(pkeys[idx]))}
            if keys & seen:
                continue
            seen |= keys
            family = family_stem[find(idx)]
            entries.append(
                CatalogEntry(
                    icon=icon,
                    stem=stems[idx],
                    family=family,
                    geometry=geoms[idx],
                    split=split_of(set_name, family),
                    rank=unit_hash(f"order/{set_name}/{icon.name}"),
                )
            )
    entries.sort(key=lambda e: (e.icon.set, SPLITS.index(e.split), e.rank))
    return entries


def load_catalog(
    source: str | Path,
    *,
    sets: Sequence[str] | None = None,
    config: FilterConfig | None = None,
    cache_dir: str | Path | None = None,
    jobs: int | None = None,
    progress: bool = False,
    evaluation: bool = False,
) -> list[CatalogEntry]:
    """:func:`normalize_source` then :func:`build_catalog`."""
    return build_catalog(
        normalize_source(
            source, sets=sets, config=config, cache_dir=cache_dir, jobs=jobs, progress=progress, evaluation=evaluation
        )
    )
