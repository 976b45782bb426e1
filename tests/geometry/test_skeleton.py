"""Skeleton graphs: spurs at a flat cap go together, so no hook is left."""

import numpy as np

from semlayer.geometry.contours import band_distance
from semlayer.geometry.skeleton import SkeletonGraph, prune_spurs, sharpen_junctions, skeleton_graph, trim_corner_end


def _line(a, b, n=9):
    return np.linspace(a, b, n)


def test_both_branches_of_a_flat_caps_fork_are_pruned():
    # A stroke from x = 0 to x = 20 whose skeleton forks into the two corners of its flat
    # end: removing only one branch would join the other to the line as a hook.
    nodes = np.array([[0.0, 0.0], [20.0, 0.0], [23.0, 3.0], [23.0, -3.0]])
    edges = (
        (0, 1, _line([0.0, 0.0], [20.0, 0.0])),
        (1, 2, _line([20.0, 0.0], [23.0, 3.0])),
        (1, 3, _line([20.0, 0.0], [23.0, -3.0])),
    )
    pruned = prune_spurs(SkeletonGraph(nodes, edges), 6.0)
    assert len(pruned.edges) == 1
    a, b, poly = pruned.edges[0]
    assert {a, b} == {0, 1} and np.allclose(np.abs(poly[:, 1]), 0.0)


def test_a_junction_of_short_spurs_only_keeps_a_line_through_it():
    # A small Y whose three arms are all short: the two longest stay, joined into one line.
    nodes = np.array([[0.0, 0.0], [-4.0, 0.0], [3.0, 0.0], [0.0, 2.0]])
    edges = (
        (0, 1, _line([0.0, 0.0], [-4.0, 0.0])),
        (0, 2, _line([0.0, 0.0], [3.0, 0.0])),
        (0, 3, _line([0.0, 0.0], [0.0, 2.0])),
    )
    pruned = prune_spurs(SkeletonGraph(nodes, edges), 6.0)
    assert len(pruned.edges) == 1
    a, b, poly = pruned.edges[0]
    assert {a, b} == {1, 2} and len(poly) == 17


def test_a_tick_on_a_long_line_is_pruned_and_the_line_joined():
    nodes = np.array([[0.0, 0.0], [20.0, 0.0], [10.0, 0.0], [10.0, 2.0]])
    edges = (
        (0, 2, _line([0.0, 0.0], [10.0, 0.0])),
        (2, 1, _line([10.0, 0.0], [20.0, 0.0])),
        (2, 3, _line([10.0, 0.0], [10.0, 2.0])),
    )
    pruned = prune_spurs(SkeletonGraph(nodes, edges), 6.0)
    assert [(a, b) for a, b, _ in pruned.edges] == [(0, 1)]


def _bar_distance(cap: str) -> tuple[np.ndarray, np.ndarray]:
    """A vertical bar 24 px wide (x 40..64) from y 10 down to y 100, its end ``cap``
    ("flat", "round" or "point"): ``(mask, distance to the outside)``."""
    yy, xx = np.mgrid[0:130, 0:110] + 0.5
    mask = (xx > 40) & (xx < 64) & (yy > 10) & (yy < 100)
    if cap == "round":
        mask |= (xx - 52) ** 2 + (yy - 100) ** 2 < 12**2
    elif cap == "point":  # a tip 24 px long below the bar
        mask |= (yy >= 100) & (np.abs(xx - 52) < 12 * (124 - yy) / 24)
    return mask, band_distance(mask, 14.0)


def test_a_hook_into_a_flat_cuts_corner_is_cut_off():
    mask, dist = _bar_distance("flat")
    line = np.array([[52.0, y] for y in np.arange(14.0, 89.0)] + [[48.0, 93.0], [44.0, 97.0], [41.5, 99.0]])
    kept = trim_corner_end(line, dist, 12.0)
    assert len(kept) < len(line)
    assert abs(kept[-1][0] - 52.0) < 1e-9 and 80 < kept[-1][1] < 89
    # With the surroundings it runs into counted as ink, the same spur is kept: it fills
    # a wedge between two strokes there.
    ink = mask.copy()
    ink[95:, :] = True
    assert len(trim_corner_end(line, dist, 12.0, ink=ink)) == len(line)


def test_round_caps_and_pointed_tips_keep_their_ends():
    _, dist = _bar_distance("round")
    line = np.array([[52.0, y] for y in np.arange(14.0, 101.0)])
    assert len(trim_corner_end(line, dist, 12.0)) == len(line)
    _, dist = _bar_distance("point")
    line = np.array([[52.0, y] for y in np.arange(14.0, 123.0)])
    assert len(trim_corner_end(line, dist, 12.0)) == len(line)
    _, thin = _bar_distance("flat")
    assert len(trim_corner_end(line[:80], np.minimum(thin, 3.0), 3.0)) == 80  # too thin to tell


def _stroked(segments, width: float, size: int = 200) -> np.ndarray:
    from semlayer.stages.rasterize import make_canvas, render_svg

    d = "".join(f"M{a[0]} {a[1]}L{b[0]} {b[1]}" for a, b in segments)
    svg = (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {size} {size}"><path fill="none" stroke="#000" '
        f'stroke-width="{width}" stroke-linecap="round" d="{d}"/></svg>'
    ).encode()
    return render_svg(svg, make_canvas((0, 0, size, size), size)) >= 0.5


def _junctions(graph):
    return graph.nodes[graph.degree() >= 3]


def test_an_arrows_tip_junction_moves_out_to_where_its_head_strokes_meet():
    # Three round-capped strokes ending at (160, 100): thinning joins them short of it.
    w = 16.0
    mask = _stroked((((30, 100), (160, 100)), ((110, 50), (160, 100)), ((110, 150), (160, 100))), w)
    graph = skeleton_graph(mask, prune=w)
    (before,) = _junctions(graph)
    assert np.hypot(*(before - [160.0, 100.0])) > 8.0
    sharp, moved = sharpen_junctions(graph, band_distance(mask, w / 2 + 2), w / 2)
    (after,) = _junctions(sharp)
    assert moved == 1 and np.hypot(*(after - [160.0, 100.0])) < 3.0  # the pixel skeleton, unrefined
    for a, b, poly in sharp.edges:  # every edge still runs from its node to its node
        assert np.allclose(poly[0], sharp.nodes[a]) and np.allclose(poly[-1], sharp.nodes[b])


def test_a_t_junction_and_a_cross_stay_where_they_are():
    # Straight through lines have no crossing ahead of the junction.
    w = 12.0
    for segments in ((((20, 100), (180, 100)), ((100, 100), (100, 180))),
                     (((20, 100), (180, 100)), ((100, 20), (100, 180)))):
        mask = _stroked(segments, w)
        graph = skeleton_graph(mask, prune=w)
        sharp, moved = sharpen_junctions(graph, band_distance(mask, w / 2 + 2), w / 2)
        assert moved == 0 and sharp is graph
