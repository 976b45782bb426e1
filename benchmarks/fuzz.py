"""Fuzz the default pipeline with mutated inputs: every one must either decompose or be
refused as bad input (:class:`semlayer.errors.InputError`), within a time limit.

    python benchmarks/fuzz.py [CASES_DIR] [--runs N] [--seed S] [--timeout SEC] [--keep DIR]

The SVGs are the cases' ``input.svg`` files (default: the dev benchmark), each mutated one to
three times: a number replaced by an extreme or malformed one, a span deleted, duplicated or
cut off, an attribute or element added (huge stroke widths, degenerate transforms, dangling
references, animations, style sheets), a broken path command or viewBox. The bitmaps are
drawn here (a box, a ring, stripes, noise, a flat grey; 8 to 1,000 px; grey, RGB, RGBA,
palette, 1-bit and 16-bit; PNG, JPEG, GIF, BMP, WebP, TIFF, ICO), and most of them then cut
short or overwritten in a few bytes. Prints the tally; with ``--keep``, each input that raised
anything else or ran out of time is written there. Exits 1 if any did.
"""

from __future__ import annotations

import argparse
import collections
import io
import random
import re
import signal
import sys
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_NUMBER = re.compile(r"-?\d+\.?\d*")
_WEIRD = ["0", "-0", "1e308", "-1e308", "1e-308", "nan", "inf", "-inf", "999999999", "-5", "1e-7", "1e5", "", " ", ".", "-",
          "1e", "3.4.5"]
_ATTRIBUTES = [
    'transform="scale(0)"', 'transform="matrix(1 2 3 4 5 6)"', 'transform="rotate(45 1e9 1e9)"', 'stroke-width="1e9"',
    'stroke-width="-3"', 'opacity="0"', 'fill-rule="evenodd"', 'stroke-dasharray="1 1"', 'stroke-dasharray="0 0"',
    'stroke-linecap="square"', 'display="none"', 'visibility="hidden"', 'clip-path="url(#x)"', 'mask="url(#m)"',
    'filter="url(#f)"', 'style="stroke:red;fill:url(#g)"', 'vector-effect="non-scaling-stroke"', 'pathLength="0"',
    'marker-end="url(#m)"',
]
_ELEMENTS = [
    '<circle r="-1"/>', '<rect width="0" height="5"/>', '<ellipse rx="1e9" ry="1"/>',
    '<line x1="0" y1="0" x2="0" y2="0" stroke="#000"/>', '<polyline points="1"/>', '<polygon points="0 0 1e9 1e9 0 1e9"/>',
    "<text>hi</text>", '<use href="#nothing"/>', '<use href="#self" id="self"/>', '<image href="file:///etc/passwd"/>',
    "<style>path{stroke-width:1e9}</style>", '<defs><linearGradient id="g"/></defs>',
    '<animate attributeName="d" to="M0 0" fill="freeze"/>', '<set attributeName="stroke-width" to="1e9" fill="freeze"/>',
]
_PATHS = ["M", "Z", "M0 0", "A1 1 0 1 1", "L", "M1e9 1e9L-1e9 -1e9", "Q", "M0,0 a0,0 0 1,1 0,0", "C1 2", "m.5.5.5.5"]
_VIEW_BOXES = ["0 0 0 0", "0 0 -24 24", "0 0 1e-9 1e-9", "0 0 1e9 1e9", "a b c d", "0 0 24", "0,0,24,24", "nan 0 24 24"]
_GROUPS = ["skewX(89.9)", "scale(1e-6)", "translate(1e9)", "rotate(90)", "scale(-1 1)", "matrix(0 0 0 0 0 0)"]


def mutate_svg(text: str, rng: random.Random) -> str:
    """One random mutation of an SVG document's text."""
    k = rng.randrange(9)
    if k == 0:
        numbers = list(_NUMBER.finditer(text))
        if numbers:
            m = rng.choice(numbers)
            text = text[: m.start()] + rng.choice(_WEIRD) + text[m.end():]
    elif k == 1:
        a = rng.randrange(len(text))
        text = text[:a] + text[a + rng.randrange(1, 20):]
    elif k == 2:
        a = rng.randrange(len(text))
        b = min(len(text), a + rng.randrange(1, 60))
        text = text[:b] + text[a:b] + text[b:]
    elif k == 3:
        i = text.find("<", 5 + rng.randrange(max(1, len(text) - 5)))
        j = text.find(" ", i)
        if i > 0 and j > 0:
            text = text[:j] + " " + rng.choice(_ATTRIBUTES) + text[j:]
    elif k == 4:
        text = text.replace(' d="', ' d="' + rng.choice(_PATHS), 1)
    elif k == 5:
        text = re.sub(r'viewBox="[^"]*"', 'viewBox="' + rng.choice(_VIEW_BOXES) + '"', text, count=1)
    elif k == 6:
        text = text.replace(">", '><g transform="' + rng.choice(_GROUPS) + '">', 1).replace("</svg>", "</g></svg>")
    elif k == 7:
        text = text.replace("</svg>", rng.choice(_ELEMENTS) + "</svg>")
    else:
        text = text[: rng.randrange(len(text))]
    return text


def random_bitmap(rng: random.Random) -> bytes:
    """A drawn bitmap in a random size, mode and format, often damaged."""
    import numpy as np
    from PIL import Image

    h, w = rng.choice([(8, 8), (9, 300), (300, 9), (64, 64), (512, 512), (16, 16), (1000, 40), (200, 150)])
    a = np.full((h, w), 255, np.uint8)
    k = rng.randrange(6)
    if k == 0:
        a[h // 4: 3 * h // 4, w // 4: 3 * w // 4] = 0
    elif k == 1:
        a[:] = rng.randrange(256)
    elif k == 2:
        a = (np.random.default_rng(rng.randrange(1 << 30)).random((h, w)) * 255).astype(np.uint8)
    elif k == 3:
        a[::2] = 0
    elif k == 4:
        a[h // 2, :] = 0
    else:
        yy, xx = np.mgrid[0:h, 0:w]
        a[np.abs(np.hypot(yy - h / 2, xx - w / 2) - min(h, w) / 3) < max(1, min(h, w) / 20)] = 0
    mode = rng.choice(["L", "RGB", "RGBA", "P", "1", "I;16", "LA"])
    im = Image.fromarray(a.astype(np.uint16) * 257) if mode == "I;16" else Image.fromarray(a).convert(mode)
    fmt = rng.choice(["PNG", "JPEG", "GIF", "BMP", "WEBP", "TIFF", "ICO"])
    if fmt == "JPEG" and im.mode not in ("L", "RGB"):
        im = im.convert("RGB")
    elif fmt == "ICO":
        im = im.convert("RGBA")
    buf = io.BytesIO()
    try:
        im.save(buf, format=fmt)
    except (OSError, ValueError, KeyError):
        buf = io.BytesIO()
        im.convert("RGB").save(buf, format="PNG")
    data = buf.getvalue()
    if rng.random() < 0.6:
        k = rng.randrange(3)
        if k == 0:
            data = data[: rng.randrange(1, len(data))]
        elif k == 1:
            damaged = bytearray(data)
            for _ in range(rng.randrange(1, 10)):
                damaged[rng.randrange(len(damaged))] = rng.randrange(256)
            data = bytes(damaged)
        else:
            data = data + bytes(rng.randrange(256) for _ in range(50))
    return data


class _OutOfTime(Exception):
    pass


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="?", default=str(ROOT / "benchmarks" / "dev"))
    ap.add_argument("--runs", type=int, default=200, help="inputs to try, half SVG, half bitmaps")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds one input may take")
    ap.add_argument("--keep", type=Path, default=None, help="folder for the inputs that failed")
    ap.add_argument("--messages", action="store_true", help="also print each kind of refusal message and its count")
    args = ap.parse_args(argv)

    from semlayer import decompose
    from semlayer.errors import InputError

    svgs = sorted(Path(args.cases).glob("*/input.svg"))
    if not svgs:
        print(f"no */input.svg under {args.cases}", file=sys.stderr)
        return 2
    rng = random.Random(args.seed)
    texts = [p.read_text(encoding="utf-8") for p in svgs]

    def out_of_time(*_):
        raise _OutOfTime()

    previous = signal.signal(signal.SIGALRM, out_of_time)
    tally = {"decomposed": 0, "refused": 0, "unclear message": 0, "failed": 0, "out of time": 0}
    messages: collections.Counter[str] = collections.Counter()
    try:
        for run in range(args.runs):
            if run % 2 == 0:
                text = rng.choice(texts)
                for _ in range(rng.randrange(1, 4)):
                    text = mutate_svg(text, rng)
                data, suffix = text.encode("utf-8"), ".svg"
            else:
                data, suffix = random_bitmap(rng), ".bin"
            signal.setitimer(signal.ITIMER_REAL, args.timeout)
            outcome = None
            try:
                decompose(data).to_svg()
                tally["decomposed"] += 1
            except InputError as exc:
                message = str(exc)
                if _unclear(message):
                    outcome = "unclear message"
                    print(f"unclear message: {message!r}")
                else:
                    tally["refused"] += 1
                    messages[re.sub(r"\d+(\.\d+)?", "N", message)] += 1
            except _OutOfTime:
                outcome = "out of time"
            except Exception:  # noqa: BLE001 - that is what is counted
                outcome = "failed"
                traceback.print_exc(limit=-3)
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            if outcome:
                tally[outcome] += 1
                print(f"{outcome}: run {run} (seed {args.seed})")
                if args.keep:
                    args.keep.mkdir(parents=True, exist_ok=True)
                    (args.keep / f"seed{args.seed}-run{run}{suffix}").write_bytes(data)
    finally:
        signal.signal(signal.SIGALRM, previous)
    print(f"{args.runs} inputs: " + ", ".join(f"{v} {k}" for k, v in tally.items()))
    if args.messages:
        for message, count in messages.most_common():
            print(f"{count:5d}  {message}")
    return 1 if tally["failed"] or tally["out of time"] or tally["unclear message"] else 0


def _unclear(message: str) -> bool:
    """A refusal message that is not one plain line: empty, several lines, or holding a
    Python object's repr (``<_io.BytesIO object at 0x...>``)."""
    return not message.strip() or "\n" in message or bool(re.search(r"object at 0x[0-9a-f]+", message))


if __name__ == "__main__":
    raise SystemExit(main())
