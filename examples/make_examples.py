"""Rebuild the example icons: a layered reference drawing and its flattened line art.

    python examples/make_examples.py

``camera.svg`` is what users feed semlayer: one black compound path of the visible ink
(computed with exact path booleans). ``camera-reference.svg`` holds the layers it was made
from. Both are original drawings made for this project (CC0).
"""

from __future__ import annotations

from pathlib import Path

from semlayer.data.geometry import parse_path_data
from semlayer.data.render import ink_svg

K = 0.5523  # cubic circle constant


def circle(cx: float, cy: float, r: float) -> str:
    k = K * r
    return (
        f"M{cx + r} {cy}C{cx + r} {cy + k} {cx + k} {cy + r} {cx} {cy + r}"
        f"C{cx - k} {cy + r} {cx - r} {cy + k} {cx - r} {cy}"
        f"C{cx - r} {cy - k} {cx - k} {cy - r} {cx} {cy - r}"
        f"C{cx + k} {cy - r} {cx + r} {cy - k} {cx + r} {cy}Z"
    )


def rounded_rect(x0: float, y0: float, x1: float, y1: float, r: float) -> str:
    k = K * r
    return (
        f"M{x0 + r} {y0}L{x1 - r} {y0}C{x1 - r + k} {y0} {x1} {y0 + r - k} {x1} {y0 + r}"
        f"L{x1} {y1 - r}C{x1} {y1 - r + k} {x1 - r + k} {y1} {x1 - r} {y1}"
        f"L{x0 + r} {y1}C{x0 + r - k} {y1} {x0} {y1 - r + k} {x0} {y1 - r}"
        f"L{x0} {y0 + r}C{x0} {y0 + r - k} {x0 + r - k} {y0} {x0 + r} {y0}Z"
    )


CAMERA = [
    rounded_rect(160, 104, 270, 190, 14),   # viewfinder hump, behind the body
    rounded_rect(76, 156, 436, 404, 34),    # body
    circle(256, 284, 96),                   # lens barrel
    circle(256, 284, 56),                   # lens glass
    circle(236, 262, 14),                   # glint
    rounded_rect(356, 186, 406, 220, 10),   # flash
]
STROKE = 10.0


def main() -> None:
    here = Path(__file__).parent
    shapes = [parse_path_data(d) for d in CAMERA]
    (here / "camera.svg").write_text(ink_svg(shapes, STROKE, 512))
    layers = "\n".join(
        f'  <path data-part="{k}" fill="#fff" stroke="#000" stroke-width="{STROKE:g}" '
        f'stroke-linejoin="round" stroke-linecap="round" d="{d}"/>'
        for k, d in enumerate(CAMERA)
    )
    (here / "camera-reference.svg").write_text(
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">\n{layers}\n</svg>\n'
    )


if __name__ == "__main__":
    main()
