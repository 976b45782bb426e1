"""Big and deep inputs through the default pipeline: each must decompose or be refused as bad
input, within a time limit; the seconds each took are printed.

    python benchmarks/stress.py [--scale S] [--timeout SEC]

The inputs are built here, at sizes a real icon never reaches (``--scale`` multiplies them):
a stroked spiral of 100,000 line segments, a filled disc of 60,000 segments with a hole, a
ring drawn by 50,000 segments, 20,000 dots, groups nested 5,000 deep, a transform list of
10,000 entries, a style sheet of 20,000 rules, a chain of 300 ``<use>`` references,
20,000 sibling paths and a grid of 100 separate rings (100 parts, each on its own for the
order). Prints one line per input (outcome, seconds, message) and exits 1 when
any raised anything but :class:`semlayer.errors.InputError` or ran past ``--timeout``.

Measured (2026-12-20, this machine, one process): see ``docs/measurements.md#fuzzing``.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time

HEAD = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">'
RING = '<circle cx="256" cy="256" r="150" fill="none" stroke="#000" stroke-width="8"/>'


def inputs(scale: float = 1.0) -> dict[str, bytes]:
    """The stress inputs by name, their sizes multiplied by ``scale``."""

    def n(count: int) -> int:
        return max(2, int(count * scale))

    def polyline(points) -> str:
        return "M" + " L".join(f"{x:.3f} {y:.3f}" for x, y in points)

    k = n(100_000)
    spiral = [(256 + (20 + 1.7 * t) * math.cos(t), 256 + (20 + 1.7 * t) * math.sin(t))
              for t in (j / k * 40 * math.pi for j in range(k))]
    k = n(60_000)
    wobbly = [(256 + 200 * (1 + 0.02 * math.sin(j * 0.37)) * math.cos(j / k * 2 * math.pi),
               256 + 200 * (1 + 0.02 * math.sin(j * 0.37)) * math.sin(j / k * 2 * math.pi)) for j in range(k)]
    hole = [(256 + 150 * math.cos(-j / 600 * 2 * math.pi), 256 + 150 * math.sin(-j / 600 * 2 * math.pi)) for j in range(600)]
    k = n(50_000)
    fine = [(256 + 200 * math.cos(j / k * 2 * math.pi), 256 + 200 * math.sin(j / k * 2 * math.pi)) for j in range(k)]
    k = n(20_000)
    dots = "".join(f'<circle cx="{(j * 37) % 509 + 1.5}" cy="{(j * 101) % 509 + 1.5}" r="1.5"/>' for j in range(k))
    depth = n(5_000)
    uses = n(300)
    chain = "".join(f'<g id="u{j}"><use href="#u{j + 1}"/></g>' for j in range(uses)) + f'<g id="u{uses}">{RING}</g>'
    k = n(20_000)
    rules = "".join(f".c{j}{{stroke:#000}}" for j in range(k))
    siblings = "".join(f'<path d="M{j % 500} {j // 500 % 500}h1" stroke="#000"/>' for j in range(n(20_000)))
    side = max(2, int(round(10 * math.sqrt(scale))))
    pitch = 500 / side
    grid = "".join(
        f'<circle cx="{6 + (x + 0.5) * pitch:.2f}" cy="{6 + (y + 0.5) * pitch:.2f}" r="{0.36 * pitch:.2f}" fill="#fff" stroke="#000" stroke-width="4"/>'
        for x in range(side) for y in range(side)
    )
    docs = {
        "spiral of 100,000 segments": f'<path fill="none" stroke="#000" stroke-width="3" d="{polyline(spiral)}"/>',
        "filled disc of 60,000 segments": f'<path fill="#000" d="{polyline(wobbly)}Z {polyline(hole)}Z"/>',
        "ring of 50,000 segments": f'<path fill="none" stroke="#000" stroke-width="6" d="{polyline(fine)}Z"/>',
        "20,000 dots": dots,
        "groups nested 5,000 deep": "<g>" * depth + RING + "</g>" * depth,
        "10,000 transforms": f'<g transform="{" ".join(["translate(0.001 0)"] * n(10_000))}">{RING}</g>',
        "20,000 style rules": f"<style>{rules}</style>{RING}",
        "300 chained uses": f'<defs>{chain}</defs><use href="#u0"/>',
        "20,000 sibling paths": siblings,
        "100 separate rings": grid,
    }
    return {name: (HEAD + body + "</svg>").encode() for name, body in docs.items()}


class _OutOfTime(Exception):
    pass


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=float, default=1.0, help="multiply the inputs' sizes")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds one input may take")
    args = ap.parse_args(argv)

    from semlayer import decompose
    from semlayer.errors import InputError

    def out_of_time(*_):
        raise _OutOfTime()

    previous = signal.signal(signal.SIGALRM, out_of_time)
    bad = 0
    try:
        for name, data in inputs(args.scale).items():
            start = time.perf_counter()
            signal.setitimer(signal.ITIMER_REAL, args.timeout)
            try:
                icon = decompose(data)
                icon.to_svg()
                outcome, message = "decomposed", f"{len(icon.layers)} layers"
            except InputError as exc:
                outcome, message = "refused", str(exc)
            except _OutOfTime:
                outcome, message = "out of time", ""
                bad += 1
            except Exception as exc:  # noqa: BLE001 - that is what is counted
                outcome, message = "failed", f"{type(exc).__name__}: {exc}"[:200]
                bad += 1
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            print(f"{name}: {outcome} in {time.perf_counter() - start:.2f} s ({len(data):,} bytes) {message}")
    finally:
        signal.signal(signal.SIGALRM, previous)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
