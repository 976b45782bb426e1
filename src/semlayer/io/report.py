"""The ``--json`` report: per part facts and per-stage timings."""

from __future__ import annotations

import numpy as np

from semlayer.types import LayeredIcon


def _bbox_user(mask: np.ndarray, icon: LayeredIcon) -> list[float] | None:
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    lo = icon.canvas.to_user(np.array([[cols[0], rows[0]]], dtype=float))[0]
    hi = icon.canvas.to_user(np.array([[cols[-1] + 1, rows[-1] + 1]], dtype=float))[0]
    return [round(float(v), 4) for v in (lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1])]


def report(icon: LayeredIcon) -> dict:
    """A JSON-ready summary. Areas are in pixels of the silhouette (``canvas`` gives size)."""
    parts = []
    for layer in icon.layers:
        part = layer.part
        visible = int(part.visible.sum())
        amodal = int(part.amodal.sum())
        parts.append(
            {
                "id": part.id,
                "order": layer.order,
                "kind": part.kind,
                "bbox": _bbox_user(part.amodal, icon),
                "visible_area": visible,
                "complete_area": amodal,
                "completion_added_area": amodal - visible,
                "fragments": len(part.fragments) or 1,
                "fragment_ids": list(part.fragments),
                "completion": part.method,
                "nodes": layer.path.node_count,
                **{k: v for k, v in layer.path.stats.items()},
            }
        )
    return {
        "canvas": {
            "width": icon.canvas.width,
            "height": icon.canvas.height,
            "view_box": list(icon.canvas.view_box),
            "user_units_per_pixel": icon.canvas.scale,
        },
        "stroke_width": icon.stroke_width_user,
        "stroke_width_px": icon.drawing.stroke_width,
        "parts": parts,
        "timings": {k: round(v, 6) for k, v in icon.timings.items()},
        "warnings": list(icon.warnings),
        "held_above": [list(pair) for pair in icon.held],
    }
