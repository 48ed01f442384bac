"""Travel optimisation of plotter layers (core/plotter/tour.py): exact seams, 2-opt, seam-aware
relocation, and the teapot text's pen-up travel against its unsorted drawing."""
import itertools

import numpy as np
import pytest

pytest.importorskip("vpype")
pytest.importorskip("scipy")

from textart_addon.core.plotter import tour


def _ring(c, r, m, phase=0.0):
    t = phase + np.linspace(0, 2 * np.pi, m + 1)
    t[-1] = t[0]
    return c + r * np.exp(1j * t)


def _canon(L, tol=1e-9):
    """A line up to rotation (closed) and direction: sorted rounded vertices."""
    P = L[:-1] if abs(L[0] - L[-1]) <= tol and len(L) > 3 else L
    return tuple(sorted((round(z.real, 9), round(z.imag, 9)) for z in P.tolist()))


def _random_lines(rng, n):
    lines = []
    for _ in range(n):
        c = complex(*rng.uniform(0, 100, 2))
        if rng.random() < 0.7:
            lines.append(_ring(c, rng.uniform(0.5, 3), int(rng.integers(6, 20)), rng.uniform(0, 6)))
        else:
            lines.append(c + np.cumsum(rng.normal(0, 1, 5) + 1j * rng.normal(0, 1, 5)))
    return lines


def test_dp_seams_is_exact_against_brute_force():
    rng = np.random.default_rng(3)
    lines = [_ring(complex(*rng.uniform(0, 10, 2)), 1.0, 5, rng.uniform(0, 6)) for _ in range(3)]
    lines.append(np.array([0j, 2 + 1j, 3 + 3j]))
    ref = [L.copy() for L in lines]
    best = tour.dp_seams(lines, 1e-9)
    # brute force: every seam of every ring, both directions of the open line
    opts = [[(L[v], L[v]) for v in range(5)] for L in ref[:3]] + [[(ref[3][0], ref[3][-1]), (ref[3][-1], ref[3][0])]]
    brute = min(sum(abs(c[k][1] - c[k + 1][0]) for k in range(3)) for c in itertools.product(*opts))
    assert abs(best - brute) < 1e-9
    assert abs(tour.line_travel(lines) - brute) < 1e-9
    assert [_canon(L) for L in lines] == [_canon(L) for L in ref]     # only re-seamed


@pytest.mark.parametrize("step", ["greedy", "two_opt", "relocate"])
def test_tour_steps_keep_the_lines_and_never_lengthen(step):
    rng = np.random.default_rng(7)
    lines = _random_lines(rng, 300)
    ref = sorted(_canon(L) for L in lines)
    before = tour.line_travel(lines)
    down = sum(float(np.abs(np.diff(L)).sum()) for L in lines)
    if step == "greedy":
        lines[:] = tour.greedy(lines, 1e-9)
        assert tour.line_travel(lines) < 0.5 * before             # random order -> nearest first
    elif step == "two_opt":
        moves = tour.two_opt_lines(lines)
        assert moves > 0 and tour.line_travel(lines) < 0.6 * before
    else:
        lines[:] = tour.greedy(lines, 1e-9)
        mid = tour.line_travel(lines)
        moves = tour.relocate(lines, 1e-9)
        assert moves > 0 and tour.line_travel(lines) < mid
    assert sorted(_canon(L) for L in lines) == ref                # same lines, pen-down unchanged
    assert abs(sum(float(np.abs(np.diff(L)).sum()) for L in lines) - down) < 1e-6 * down


def test_two_opt_untangles_a_crossing():
    """Four unit segments on a line drawn in a crossing order: 2-opt finds the straight tour."""
    segs = [np.array([0j, 1 + 0j]), np.array([3 + 0j, 2 + 0j]), np.array([1 + 0j, 2 + 0j]), np.array([3 + 0j, 4 + 0j])]
    assert tour.line_travel(segs) == pytest.approx(2 + 1 + 1)
    tour.two_opt_lines(segs)
    assert tour.line_travel(segs) == pytest.approx(0.0)


@pytest.fixture(scope="module")
def teapot_text():
    from textart_addon.core.pipeline import build_scene, render
    from textart_addon.core.styles import get_style
    d, _ = render(build_scene(model="teapot"), "text", get_style("text").options())
    return d


def test_teapot_text_pen_up_at_most_40_percent_of_unsorted(teapot_text):
    """The issue's acceptance at the default 0.3 mm pen: pen-up travel after optimisation
    <= 40 % of the drawing's own order (same passes, unsorted); pen-down kept."""
    from textart_addon.core.plotter import PlotterOptions, plot
    r = plot(teapot_text, PlotterOptions())
    b, a = r.stats["before"], r.stats["after"]
    assert b["pen_up_mm"] > 15000                                 # the unsorted drawing, 17.8 m
    assert a["pen_up_mm"] <= 0.40 * b["pen_up_mm"], (a["pen_up_mm"], b["pen_up_mm"])
    assert abs(a["pen_down_mm"] - b["pen_down_mm"]) <= 0.005 * b["pen_down_mm"]
    assert a["pen_lifts"] < b["pen_lifts"]
