"""Skeleton graphs: spurs at a flat cap go together, so no hook is left."""

import numpy as np

from semlayer.geometry.skeleton import SkeletonGraph, prune_spurs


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
