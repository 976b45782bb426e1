"""SMIL animations (``<animate>``, ``<set>``, ``<animateTransform>``) settled to the drawing
they leave behind.

Animated icon sets (Iconify's line-md, for one) draw their strokes in: the static document
hides them (``stroke-dashoffset`` equal to the dash, ``opacity="0"``) and frozen animations
reveal them. A static renderer ignores the animations and sees little or nothing, while a
browser shows the whole icon once the animations end. So the reader applies each frozen
animation's last value to its target and removes the animation elements, and every reader of
the tree (renderer, stroke-width reader, curve reader) sees the icon as it ends up.

Which value wins follows SMIL's priority: of the animations of one attribute that still hold
a value at the end (frozen, or active for ever), the one that began last. Begin times are the
first offset of a ``begin`` list that resolves (clock values, and ``id.begin`` / ``id.end``
with an offset, followed through other animations); an animation that waits for an event
(``click``, ``indefinite``) never starts, and one that repeats for ever keeps no single
value, so both leave the document's own value. Where the animations end on an empty drawing (an
exit animation that draws the icon away), the document is read as it stands instead (the
reader checks that). Animations that would set a reference
(``href``), an event handler or a ``url()`` outside the document are not applied (the
sanitizer checked the document before they are).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

ANIMATIONS = {"animate", "set", "animateTransform", "animateColor", "animateMotion"}
_CLOCK = re.compile(r"^\s*([+-]?\d*\.?\d+(?:[eE][+-]?\d+)?)\s*(h|min|s|ms)?\s*$")
_SYNC = re.compile(r"^\s*([A-Za-z_][\w:-]*(?:\.[\w:-]+)*?)\.(begin|end)\s*(?:([+-])\s*(.+?))?\s*$")
_UNIT = {"h": 3600.0, "min": 60.0, "s": 1.0, "ms": 0.001, None: 1.0}
MAX_DEPTH = 32


def _local(tag: object) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def clock_seconds(value: str | None) -> float | None:
    """A SMIL clock value in seconds (``2s``, ``300ms``, ``1.5``, ``1min``); full and partial
    clock forms ``hh:mm:ss`` too. ``None`` when it is not one."""
    if value is None:
        return None
    m = _CLOCK.match(value)
    if m:
        return float(m.group(1)) * _UNIT[m.group(2)]
    parts = value.strip().split(":")
    if 2 <= len(parts) <= 3:
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            return None
        total = 0.0
        for n in nums:
            total = total * 60.0 + n
        return total
    return None


class _Timing:
    def __init__(self, root: ET.Element) -> None:
        self.ids = {el.get("id"): el for el in root.iter() if el.get("id")}
        self._begin: dict[int, float | None] = {}

    def duration(self, el: ET.Element) -> float | None:
        """Active duration in seconds; ``math.inf`` when it never ends by itself (no
        ``dur`` on a ``<set>``, ``dur="indefinite"``); ``None`` when it repeats for ever."""
        if el.get("repeatCount", "").strip() == "indefinite" or el.get("repeatDur", "").strip() == "indefinite":
            return None
        dur = clock_seconds(el.get("dur"))
        if dur is None or dur <= 0:
            return math.inf
        count = el.get("repeatCount")
        try:
            repeats = float(count) if count else 1.0
        except ValueError:
            repeats = 1.0
        return dur * max(repeats, 0.0)

    def begin(self, el: ET.Element, depth: int = 0) -> float | None:
        key = id(el)
        if key in self._begin:
            return self._begin[key]
        self._begin[key] = None  # a begin that refers back to itself resolves to nothing
        result = None
        if depth <= MAX_DEPTH:
            for item in (el.get("begin") or "0s").split(";"):
                t = self._resolve(item, depth)
                if t is not None:
                    result = t
                    break
        self._begin[key] = result
        return result

    def _resolve(self, item: str, depth: int) -> float | None:
        t = clock_seconds(item)
        if t is not None:
            return t
        m = _SYNC.match(item)
        if not m or m.group(1) not in self.ids:
            return None  # events (click), accessKey, wallclock, "indefinite": never
        ref = self.ids[m.group(1)]
        start = self.begin(ref, depth + 1)
        if start is None:
            return None
        if m.group(2) == "end":
            dur = self.duration(ref)
            if dur is None or math.isinf(dur):
                return None
            start += dur
        if m.group(3):
            offset = clock_seconds(m.group(4))
            if offset is None:
                return None
            start += offset if m.group(3) == "+" else -offset
        return start


_URL = re.compile(r"url\(\s*['\"]?\s*([^'\")\s]*)", re.IGNORECASE)


def _safe(name: str, el: ET.Element) -> bool:
    """Whether applying the animation could bring in what the sanitizer refuses: a
    reference (``href``), an event handler, a namespaced attribute, or a ``url()`` to
    anything but the document itself."""
    if ":" in name or name.lower().endswith("href") or name.lower().startswith("on"):
        return False
    text = " ".join(el.get(k, "") for k in ("values", "to", "from", "by"))
    return all(target.startswith("#") for target in _URL.findall(text))


def _final_value(el: ET.Element) -> str | None:
    values = el.get("values")
    if values is not None and values.strip():
        items = [v.strip() for v in values.split(";")]
        while items and not items[-1]:
            items.pop()
        return items[-1] if items else None
    return el.get("to")


def _set_property(target: ET.Element, name: str, value: str) -> None:
    """Set a presentation attribute, taking it out of the element's ``style`` (which would
    win over the attribute)."""
    style = target.get("style")
    if style:
        kept = [d for d in style.split(";") if d.strip() and d.split(":", 1)[0].strip() != name]
        if kept:
            target.set("style", ";".join(kept))
        else:
            del target.attrib["style"]
    target.set(name, value)


SETTLED = "SMIL animations drawn as they end (frozen end values applied)"
STATIC = "SMIL animations end on an empty drawing (an exit animation); the document is drawn as it stands"


def frame_warning(at: float) -> str:
    return (
        "SMIL animations never rest on a drawing (they loop, or end empty like the document): "
        f"the frame at {at:g} s is drawn"
    )


_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _key_values(el: ET.Element) -> list[str]:
    values = el.get("values")
    if values is not None and values.strip():
        items = [v.strip() for v in values.split(";")]
        while items and not items[-1]:
            items.pop()
        return items
    return [v.strip() for v in (el.get("from"), el.get("to")) if v is not None and v.strip()]


def _value_at(el: ET.Element, fraction: float) -> str | None:
    """The animation's value ``fraction`` (0..1) of the way through one simple duration:
    between key values (``keyTimes``, else evenly spaced) numbers are interpolated linearly
    (splines too: a frame to look at needs no easing), else the earlier value holds
    (``calcMode="discrete"``, or values that do not line up)."""
    items = _key_values(el)
    if not items:
        return None
    if len(items) == 1:
        return items[0]
    times = None
    if el.get("keyTimes"):
        try:
            times = [float(t) for t in el.get("keyTimes", "").split(";") if t.strip()]
        except ValueError:
            times = None
    if times is None or len(times) != len(items):
        times = [k / (len(items) - 1) for k in range(len(items))]
    fraction = min(max(fraction, 0.0), 1.0)
    k = max(i for i, t in enumerate(times) if t <= fraction) if fraction >= times[0] else 0
    if k >= len(items) - 1:
        return items[-1]
    if el.get("calcMode", "linear").strip() == "discrete":
        return items[k]
    a, b = _NUM.findall(items[k]), _NUM.findall(items[k + 1])
    span = times[k + 1] - times[k]
    if len(a) != len(b) or not a or span <= 0:
        return items[k]
    u = (fraction - times[k]) / span
    mixed = iter(f"{float(x) + u * (float(y) - float(x)):.6g}" for x, y in zip(a, b))
    return _NUM.sub(lambda _m: next(mixed), items[k])


def timeline_end(root: ET.Element) -> float:
    """When the animations' first cycle is over: the latest begin plus one simple duration
    (0 without timed animations; at most a minute)."""
    timing = _Timing(root)
    end = 0.0
    for el in root.iter():
        if _local(el.tag) not in ANIMATIONS:
            continue
        start = timing.begin(el)
        dur = clock_seconds(el.get("dur"))
        if start is not None and dur is not None and dur > 0:
            end = max(end, start + dur, dur)  # (a negative begin: already running at 0)
    return min(end, 60.0)


def settle_animations(root: ET.Element, warnings: list[str], *, apply: bool = True, at: float | None = None) -> None:
    """Apply every animation's end state to its target and remove the animation elements
    (see the module text); ``apply=False``: only remove them (the document as it stands);
    ``at``: the state ``at`` seconds in instead of the end (for animations that never rest
    on a drawing; see :func:`frame_warning`). Warns once when the document was animated."""
    found = [(parent, el) for parent in root.iter() for el in list(parent) if _local(el.tag) in ANIMATIONS]
    if not found:
        return
    if not apply:
        for parent, el in found:
            parent.remove(el)
        warnings.append(STATIC)
        return
    if at is not None:
        _apply_frame(root, found, at)
        for parent, el in found:
            parent.remove(el)
        warnings.append(frame_warning(at))
        return
    timing = _Timing(root)
    winners: dict[tuple[int, str], tuple[float, int, ET.Element, ET.Element]] = {}
    skipped = set()
    for order, (parent, el) in enumerate(found):
        kind = _local(el.tag)
        href = (el.get("{http://www.w3.org/1999/xlink}href") or el.get("href") or "").strip()
        target = timing.ids.get(href[1:]) if href.startswith("#") else parent
        name = el.get("attributeName", "transform" if kind == "animateTransform" else "").strip()
        if target is None or not name or kind == "animateMotion":
            skipped.add(kind)
            continue
        if not _safe(name, el):
            skipped.add(f"{kind} of {name}")
            continue
        start = timing.begin(el)
        dur = timing.duration(el)
        if start is None or dur is None:
            continue  # never starts, or repeats for ever: the document's own value stays
        if not math.isinf(dur) and el.get("fill", "remove").strip() != "freeze":
            continue  # ends and lets go
        key = (id(target), name)
        if key not in winners or (start, order) >= winners[key][:2]:
            winners[key] = (start, order, target, el)
    for (_, name), (_, _, target, el) in winners.items():
        value = _final_value(el)
        if value is None:
            continue  # a "by" animation: its end value depends on the base; left out
        if _local(el.tag) == "animateTransform":
            value = f"{el.get('type', 'translate').strip()}({value})"
            if el.get("additive", "replace").strip() == "sum" and target.get("transform"):
                value = f"{target.get('transform')} {value}"
        _set_property(target, name, value)
    for parent, el in found:
        parent.remove(el)
    warnings.append(SETTLED)
    if skipped:
        warnings.append("animations not applied: " + ", ".join(f"<{k}>" for k in sorted(skipped)))


def _apply_frame(root: ET.Element, found: list[tuple[ET.Element, ET.Element]], at: float) -> None:
    """Set each animated attribute to its value ``at`` seconds in: of the animations of one
    attribute that are active or frozen then, in the order they began, each replaces the
    value, or adds to it (an additive ``animateTransform``)."""
    timing = _Timing(root)
    active: dict[tuple[int, str], list[tuple[float, int, ET.Element, ET.Element, str]]] = {}
    for order, (parent, el) in enumerate(found):
        kind = _local(el.tag)
        href = (el.get("{http://www.w3.org/1999/xlink}href") or el.get("href") or "").strip()
        target = timing.ids.get(href[1:]) if href.startswith("#") else parent
        name = el.get("attributeName", "transform" if kind == "animateTransform" else "").strip()
        if target is None or not name or kind == "animateMotion" or not _safe(name, el):
            continue
        start = timing.begin(el)
        simple = clock_seconds(el.get("dur"))
        if start is None or at < start:
            continue
        total = timing.duration(el)
        local = at - start
        if simple is None or simple <= 0 or math.isinf(simple):
            keys = _key_values(el)  # a <set>, or no duration: its (last) value
            value = keys[-1] if keys else None
        elif total is not None and local >= total:
            if el.get("fill", "remove").strip() != "freeze":
                continue
            value = _value_at(el, 1.0 if total % simple == 0 else (total % simple) / simple)
        else:
            value = _value_at(el, (local % simple) / simple)
        if not value:
            continue
        active.setdefault((id(target), name), []).append((start, order, target, el, value))
    for (_, name), runs in active.items():
        runs.sort(key=lambda r: r[:2])
        target = runs[0][2]
        result = target.get(name) if name == "transform" else None
        for _, _, _, el, value in runs:
            if _local(el.tag) == "animateTransform":
                value = f"{el.get('type', 'translate').strip()}({value})"
                if el.get("additive", "replace").strip() == "sum" and result:
                    value = f"{result} {value}"
            result = value
        if result is not None:
            _set_property(target, name, result)
