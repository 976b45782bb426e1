"""Path data with an error is drawn up to the error, as SVG says and browsers do.

SVG 1.1 (F.2) and SVG 2 (9.5.4): a renderer "shall render a path element up to (but not
including) the path command containing the first error". Renderers differ here: skia's SVG
DOM drops the whole path, resvg draws the good part. Cutting the data at its first error
before any renderer sees it makes every reader of the document (the rasterizer, the curve
reuse, either renderer) draw what a browser shows.
"""

from __future__ import annotations

import re

_ARITY = {"m": 2, "l": 2, "t": 2, "h": 1, "v": 1, "c": 6, "s": 4, "q": 4, "a": 7, "z": 0}
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_WSP = " \t\r\n\f"


def valid_prefix(d: str) -> tuple[str, int | None]:
    """The longest prefix of path data ``d`` that holds only whole, valid segments, and the
    index of the first error (``None`` when ``d`` has none: the prefix is ``d``)."""
    n = len(d)
    i = _skip(d, 0)
    if i == n:
        return d, None
    good = 0  # end of the last complete segment
    command = None
    while True:
        i = _skip(d, i)
        if i == n:
            return d, None
        ch = d[i]
        if ch.lower() in _ARITY:
            if command is None and ch not in "Mm":
                return "", i
            command = ch.lower()
            i += 1
            if command == "z":
                good = i
                continue
            end = _group(d, _skip(d, i), command)
            if end is None:
                return d[:good], i - 1
            good = i = end
            # Further groups of the same command, each optionally after a comma.
            while True:
                j = _skip(d, i)
                if j < n and d[j] == ",":
                    nxt = _group(d, _skip(d, j + 1), command)
                    if nxt is None:
                        return d[:good], j
                else:
                    nxt = _group(d, j, command)
                    if nxt is None:
                        break
                good = i = nxt
            continue
        return d[:good], i


def _skip(d: str, i: int) -> int:
    while i < len(d) and d[i] in _WSP:
        i += 1
    return i


def _group(d: str, i: int, command: str) -> int | None:
    """The end of one parameter group of ``command`` starting at ``i``, else ``None``."""
    arity = _ARITY[command]
    for k in range(arity):
        if k > 0:
            i = _skip(d, i)
            if i < len(d) and d[i] == ",":
                i = _skip(d, i + 1)
        if command == "a" and k in (3, 4):  # the arc's flags: one 0 or 1, no separator needed
            if i < len(d) and d[i] in "01":
                i += 1
                continue
            return None
        m = _NUMBER.match(d, i)
        if m is None:
            return None
        i = m.end()
    return i
