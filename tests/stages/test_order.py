"""The layer-order ILP: known optima, solver agreement, both objectives."""

import itertools

import numpy as np
import pytest

from semlayer.config import OrderConfig
from semlayer.stages.order import (
    CoverageTerm,
    OrderProblem,
    build_problem,
    objective_value,
    order_layers,
    pair_cues,
    solve,
    tie_break,
)
from semlayer.types import AmodalPart


def box(y0, y1, x0, x1, shape=(60, 60)):
    m = np.zeros(shape, bool)
    m[y0:y1, x0:x1] = True
    return m


def random_terms(rng, n):
    """``3 n`` random coverage terms over ``n`` parts (none covered by itself)."""
    terms = (
        CoverageTerm(int(rng.integers(n)), int(rng.integers(1, 1 << n)), float(rng.normal() * 10))
        for _ in range(3 * n)
    )
    return tuple(t for t in terms if not (t.coverers >> t.part) & 1)


def brute_force(problem):
    return max(objective_value(problem, p) for p in itertools.permutations(range(problem.n)))


def test_known_optimum_of_a_hand_built_problem():
    # Part 0's hidden region is covered by 1 or 2; part 1 must not be covered by 2.
    terms = (
        CoverageTerm(0, 0b110, 5.0),
        CoverageTerm(1, 0b100, -3.0),
        CoverageTerm(2, 0b001, 1.0),
    )
    problem = OrderProblem(3, terms, np.zeros((3, 3)))
    for solver in ("dp", "milp"):
        result = solve(problem, solver=solver)
        # Best: 1 above 0 (+5), 2 below 1 (no -3), 0 above 2 (+1) -> order 2, 0, 1.
        assert result.order == (2, 0, 1)
        assert result.objective == pytest.approx(6.0)


@pytest.mark.parametrize("seed", range(6))
def test_dp_and_milp_reach_the_brute_force_optimum(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    terms = tuple(
        CoverageTerm(int(rng.integers(n)), int(rng.integers(1, 1 << n)), float(rng.normal() * 10))
        for _ in range(3 * n)
    )
    terms = tuple(t for t in terms if not (t.coverers >> t.part) & 1)
    problem = OrderProblem(n, terms, rng.random((n, n)) * 0.01)
    best = brute_force(problem)
    for solver in ("dp", "milp"):
        result = solve(problem, solver=solver)
        assert result.objective == pytest.approx(best, abs=1e-6)
        assert objective_value(problem, result.order) == pytest.approx(best, abs=1e-6)
        assert sorted(result.order) == list(range(n))


def test_square_over_circle_from_masks_both_objectives():
    # Part 0 (a bar) has a completed extension hidden under part 1 (a square).
    bar_amodal = box(20, 30, 5, 45)
    square = box(10, 40, 30, 55)
    bar_visible = bar_amodal & ~square
    parts = [
        AmodalPart(0, bar_visible, bar_amodal, fragments=(0,)),
        AmodalPart(1, square, square, fragments=(1,)),
    ]
    for objective in ("paper", "weighted"):
        result = order_layers(parts, config=OrderConfig(objective=objective, min_overlap=0))
        assert result.order == (0, 1), objective


def test_paper_objective_counts_each_part_once():
    # Covering part 0's extra region by two parts earns no more than by one.
    extra_a = box(0, 10, 0, 10)
    extra_b = box(0, 10, 10, 20)
    visible0 = box(10, 20, 0, 20)
    amodal0 = visible0 | extra_a | extra_b
    problem = build_problem(
        [visible0, extra_a, extra_b],
        [amodal0, extra_a, extra_b],
        objective="paper",
        min_overlap=0,
    )
    reward_terms = [t for t in problem.terms if t.part == 0 and t.weight > 0]
    assert reward_terms == [CoverageTerm(0, 0b110, 1.0)]
    weighted = build_problem([visible0, extra_a, extra_b], [amodal0, extra_a, extra_b], objective="weighted")
    rewards = sorted((t.coverers, t.weight) for t in weighted.terms if t.part == 0 and t.weight > 0)
    assert rewards == [(0b010, 100.0), (0b100, 100.0)]


def test_depth_evidence_decides_when_masks_do_not():
    a = box(0, 20, 0, 20)
    b = box(0, 20, 20, 40)
    parts = [
        AmodalPart(0, a, a, fragments=(0,), above={1: 2.0}),
        AmodalPart(1, b, b, fragments=(1,)),
    ]
    assert order_layers(parts, stroke_width=2.0).order == (1, 0)
    no_evidence = order_layers(parts, config=OrderConfig(evidence_weight=0.0), stroke_width=2.0)
    assert no_evidence.order == (0, 1)  # tie-break: equal areas keep the id order


def frame(y0, y1, x0, x1, width=2, shape=(60, 60)):
    m = box(y0, y1, x0, x1, shape)
    m[y0 + width:y1 - width, x0 + width:x1 - width] = False
    return m


def test_pair_cues_of_a_detail_inside_a_frame():
    outer = frame(0, 60, 0, 60)
    inner = box(20, 40, 20, 40)
    grown = inner | box(20, 40, 40, 50)  # completion added a third of its shape
    parts = [AmodalPart(0, outer, outer, fragments=(0,)), AmodalPart(1, inner, grown, fragments=(1,))]
    cues = pair_cues(parts)
    assert cues["inside"].tolist() == [[0.0, -1.0], [1.0, 0.0]]
    assert cues["completed"][1, 0] == pytest.approx(200 / 600)
    assert cues["completed"][0, 1] == pytest.approx(-200 / 600)
    assert cues["hull"][1, 0] == pytest.approx(1.0)  # the square lies in the frame's hull
    assert cues["hull"][0, 1] == pytest.approx(-1.0)
    same = pair_cues([AmodalPart(0, inner, inner), AmodalPart(1, inner, inner)])
    assert not same["inside"].any()  # equal boxes: neither lies inside the other


def test_a_detail_inside_a_larger_parts_box_goes_above_it():
    # A thin U (smaller area, open at the top, so its filled region does not hold the
    # square) around a solid square (larger area) that no coverage term relates: the
    # tie-break alone would put the smaller U on top.
    outer = frame(0, 60, 0, 60)
    outer[:2, 2:58] = False
    inner = box(15, 45, 15, 45)
    assert outer.sum() < inner.sum()
    parts = [AmodalPart(0, outer, outer, fragments=(0,)), AmodalPart(1, inner, inner, fragments=(1,))]
    assert order_layers(parts, stroke_width=2.0).order == (0, 1)
    plain = OrderConfig(inside_weight=0.0, completed_weight=0.0, hull_weight=0.0)
    assert order_layers(parts, config=plain, stroke_width=2.0).order == (1, 0)
    paper = OrderConfig(objective="paper")
    assert order_layers(parts, config=paper, stroke_width=2.0).order == (1, 0)


def test_a_part_in_anothers_hollow_goes_above_it():
    # A crescent-like C and a disc in its mouth, boxes not nested (the disc sticks out):
    # only the hull cue relates them; the tie-break alone would put the smaller C above.
    c_shape = box(10, 50, 10, 30)
    c_shape[20:40, 16:30] = False
    disc = box(20, 40, 18, 45)
    assert c_shape.sum() < disc.sum()
    parts = [AmodalPart(0, c_shape, c_shape, fragments=(0,)), AmodalPart(1, disc, disc, fragments=(1,))]
    cues = pair_cues(parts)
    assert not cues["inside"].any()
    assert cues["hull"][1, 0] > 0.3
    assert order_layers(parts, stroke_width=2.0).order == (0, 1)
    no_hull = OrderConfig(hull_weight=0.0, completed_weight=0.0)
    assert order_layers(parts, config=no_hull, stroke_width=2.0).order == (1, 0)


def test_hull_mask_matches_the_exact_convex_hull():
    from skimage.morphology import convex_hull_image

    from semlayer.stages.order import _box, _hull_mask

    m = np.zeros((120, 160), bool)
    m[10:90, 20:140] = True
    m[30:90, 40:120] = False  # a U
    m[100:102, 5:150] = True  # and a thin bar below it
    b = _box(m)
    exact = convex_hull_image(m)[b[0]:b[1] + 1, b[2]:b[3] + 1]
    hull = _hull_mask(m, b)
    assert (hull & m[b[0]:b[1] + 1, b[2]:b[3] + 1]).sum() == m.sum()
    assert (hull ^ exact).sum() < 0.01 * exact.sum()


def test_invalid_arguments_raise():
    with pytest.raises(ValueError, match="objective"):
        build_problem([box(0, 1, 0, 1)], [box(0, 1, 0, 1)], objective="nope")
    with pytest.raises(ValueError, match="solver"):
        solve(OrderProblem(2, (), np.zeros((2, 2))), solver="nope")


def test_more_than_64_parts_get_coverage_terms_past_one_word():
    # Found by fuzzing: the pixels' signatures were one int64, which overflowed at part 64.
    # A row of 70 small squares, and a bar under the last three whose hidden middle they cover.
    shape = (20, 300)
    squares = [box(2, 6, 4 * k, 4 * k + 3, shape) for k in range(70)]
    bar_visible = box(10, 14, 0, 300, shape)
    bar_amodal = bar_visible | box(2, 14, 268, 280, shape)
    covers = [box(2, 6, 4 * k, 4 * k + 3, shape) | box(6, 10, 4 * k, 4 * k + 3, shape) for k in (67, 68, 69)]
    visible = squares[:67] + covers + [bar_visible]
    amodal = squares[:67] + covers + [bar_amodal]
    problem = build_problem(visible, amodal, objective="weighted")
    rewards = {t.coverers for t in problem.terms if t.part == 70 and t.weight > 0}
    assert rewards and all(c >> 67 and c < (1 << 70) for c in rewards)
    assert {k for c in rewards for k in range(70) if c >> k & 1} == {67, 68, 69}


def test_past_the_time_limit_the_best_order_found_is_used(monkeypatch):
    import semlayer.stages.order as order_module
    from semlayer.stages.order import NOT_PROVEN, OrderProblem, solve

    rng = np.random.default_rng(0)
    n = 40
    problem = OrderProblem(n, (), rng.random((n, n)))
    monkeypatch.setattr(order_module, "MILP_TIME_LIMIT", 1e-4)
    result = solve(problem, solver="milp")
    assert result.solver == NOT_PROVEN
    assert sorted(result.order) == list(range(n))
    assert result.objective == pytest.approx(objective_value(problem, result.order))


def test_separate_groups_are_ordered_apart_and_interleaved_largest_lowest():
    # 30 parts in 15 disjoint pairs: in each pair the upper part hides the lower one's
    # completion. No term links two pairs; the tie-break alone orders the pairs.
    n = 30
    areas = [1000 - 7 * k for k in range(n)]
    terms = tuple(CoverageTerm(2 * k, 1 << (2 * k + 1), 50.0) for k in range(n // 2))
    problem = OrderProblem(n, terms, tie_break(areas), np.zeros((n, n)))
    result = solve(problem)
    assert result.solver == "15 groups"
    rank = {p: r for r, p in enumerate(result.order)}
    assert all(rank[2 * k + 1] > rank[2 * k] for k in range(n // 2))  # every coverage term earned
    exact = solve(problem, solver="milp")
    assert result.objective == pytest.approx(exact.objective)  # here the greedy merge is exact too


def test_grouped_and_whole_solutions_earn_the_same_coverage():
    rng = np.random.default_rng(3)
    groups = [list(range(0, 6)), list(range(6, 11)), list(range(11, 17))]
    n = 17
    terms = []
    for g in groups:
        for _ in range(8):
            part = int(rng.choice(g))
            others = [j for j in g if j != part]
            coverers = sum(1 << int(j) for j in rng.choice(others, size=int(rng.integers(1, 3)), replace=False))
            terms.append(CoverageTerm(part, coverers, float(rng.normal() * 10)))
    tie = tie_break([int(a) for a in rng.integers(100, 1000, size=n)])
    grouped = solve(OrderProblem(n, tuple(terms), tie, np.zeros((n, n))))
    assert grouped.solver == "3 groups"
    whole = solve(OrderProblem(n, tuple(terms), tie), solver="milp")
    no_tie = OrderProblem(n, tuple(terms), np.zeros((n, n)))
    assert objective_value(no_tie, grouped.order) == pytest.approx(objective_value(no_tie, whole.order))
    assert abs(grouped.objective - whole.objective) < 0.5  # at most the tie-break differs


def test_a_prior_links_parts_into_one_group():
    n = 16
    prior = np.zeros((n, n))
    for k in range(n - 1):
        prior[k, k + 1] = 5.0  # a chain: each above the next
    problem = OrderProblem(n, (), tie_break([1] * n) + prior, prior)
    result = solve(problem)
    assert result.solver == "milp"
    assert result.order == tuple(range(n - 1, -1, -1))


@pytest.mark.parametrize("seed", range(5))
def test_lazy_transitivity_reaches_the_same_optimum(seed):
    from semlayer.stages.order import _solve_milp

    rng = np.random.default_rng(100 + seed)
    n = 9
    terms = random_terms(rng, n)
    problem = OrderProblem(n, terms, rng.random((n, n)) * 3.0)  # strong pairwise: cycles tempt
    exact = solve(problem, solver="dp")
    lazy = _solve_milp(problem, lazy=True)
    assert lazy.solver == "milp"
    assert sorted(lazy.order) == list(range(n))
    assert lazy.objective == pytest.approx(exact.objective, abs=1e-6)
    assert objective_value(problem, lazy.order) == pytest.approx(exact.objective, abs=1e-6)


def test_cycles_of_a_tournament():
    from semlayer.stages.order import _cycles

    above = np.zeros((4, 4), bool)
    for i, j in ((0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)):  # 0 > 1 > 2 > 0, all above 3
        above[i, j] = True
    assert _cycles(above) == [(0, 1, 2)]
    order = np.zeros((4, 4), bool)
    for i in range(4):
        order[i, :i] = True
    assert _cycles(order) == []


def _brute_force_fixed(problem):
    ok = [
        p for p in itertools.permutations(range(problem.n))
        if all(p.index(i) > p.index(j) for i, j in problem.fixed)
    ]
    return max(objective_value(problem, p) for p in ok)


@pytest.mark.parametrize("seed", range(5))
def test_fixed_pairs_are_kept_at_the_best_order_that_keeps_them(seed):
    from semlayer.stages.order import _solve_milp

    rng = np.random.default_rng(200 + seed)
    n = 6
    terms = random_terms(rng, n)
    free = OrderProblem(n, terms, rng.random((n, n)) * 0.01)
    best = solve(free, solver="dp")
    # Hold the free optimum's top part under its bottom part, and one more pair.
    fixed = ((best.order[0], best.order[-1]), (best.order[1], best.order[-2]))
    problem = OrderProblem(n, terms, free.pairwise, None, fixed)
    want = _brute_force_fixed(problem)
    assert want < best.objective  # the pins cost something here
    for result in (solve(problem, solver="dp"), solve(problem, solver="milp"), _solve_milp(problem, lazy=True)):
        rank = {p: r for r, p in enumerate(result.order)}
        assert all(rank[i] > rank[j] for i, j in fixed)
        assert result.objective == pytest.approx(want, abs=1e-6)


def test_fixed_pairs_link_groups_and_survive_the_time_limit(monkeypatch):
    import semlayer.stages.order as order_module
    from semlayer.stages.order import NOT_PROVEN

    # 30 separate parts: a pin links the top and the bottom one of the tie-break.
    n = 30
    areas = [1000 - 7 * k for k in range(n)]
    problem = OrderProblem(n, (), tie_break(areas), np.zeros((n, n)), ((0, 29),))
    result = solve(problem)
    assert result.solver == "29 groups"
    assert result.order.index(0) > result.order.index(29)
    rng = np.random.default_rng(0)
    hard = OrderProblem(40, (), rng.random((40, 40)), None, ((3, 7), (7, 11)))
    monkeypatch.setattr(order_module, "MILP_TIME_LIMIT", 1e-4)
    late = solve(hard, solver="milp")
    assert late.solver == NOT_PROVEN
    assert late.order.index(3) > late.order.index(7) > late.order.index(11)


def test_fixed_pairs_are_checked():
    from semlayer.stages.order import check_fixed, respect_fixed

    assert check_fixed(3, [(2, 0), (2, 0), (1, 0)]) == ((1, 0), (2, 0))
    with pytest.raises(ValueError, match="cycle"):
        check_fixed(3, [(0, 1), (1, 2), (2, 0)])
    with pytest.raises(ValueError, match="does not name"):
        check_fixed(3, [(0, 3)])
    with pytest.raises(ValueError, match="does not name"):
        check_fixed(3, [(1, 1)])
    with pytest.raises(ValueError, match="cycle"):
        solve(OrderProblem(3, (), np.zeros((3, 3)), None, ((0, 1), (1, 0))), solver="dp")
    # The repair moves as little as it can: 0 must lie above 2.
    assert respect_fixed([0, 1, 2, 3], [(0, 2)]) == (1, 2, 0, 3)
    assert respect_fixed([3, 2, 1, 0], [(0, 2)]) == (3, 2, 1, 0)


def test_order_layers_keeps_fixed_pairs_against_the_masks():
    square = box(10, 40, 10, 40)
    circle = box(25, 55, 25, 55)
    parts = [
        AmodalPart(id=0, visible=square, amodal=square),
        AmodalPart(id=1, visible=circle & ~square, amodal=circle),
    ]
    assert order_layers(parts).order == (1, 0)  # the square hides the circle's corner
    assert order_layers(parts, fixed=[(1, 0)]).order == (0, 1)


def test_pins_reach_only_completers_that_take_them():
    from semlayer.stages.complete import accepts_above
    from semlayer.backends.classical.complete import ClassicalCompleter

    class Plain:
        def complete(self, drawing, parts):
            return []

    assert accepts_above(ClassicalCompleter())
    assert not accepts_above(Plain())
    assert not accepts_above(object())
