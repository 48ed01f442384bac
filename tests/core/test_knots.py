"""Knot insertion and Bézier extraction leave curves and surfaces unchanged."""
import numpy as np
import pytest

from textart_addon.core.geometry import bezier as bz
from textart_addon.core.geometry import bspline as bs
from textart_addon.core.geometry import knots as kn
from textart_addon.core.errors import GeometryError
from textart_addon.core.geometry.surface import NurbsSurface

RNG = np.random.default_rng(99)


def rand_knots(n, p, kind, rng=RNG):
    if kind == "clamped":
        inner = np.sort(rng.uniform(0, 1, n - p - 1))
        return np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])
    if kind == "unclamped":
        return np.sort(rng.uniform(-1, 2, n + p + 1))
    if kind == "multiple":          # clamped with a repeated interior knot of multiplicity p
        inner = np.sort(np.concatenate([[0.5] * p, rng.uniform(0, 1, max(0, n - 2 * p - 1))]))
        return np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])
    return bs.uniform_knots(n, p)   # uniform, floating (periodic style)


def rational_eval(H, U, p, t):
    h = bs.curve_eval(H, U, p, t)
    return h[..., :3] / h[..., 3:]


def rand_rational(n):
    P = RNG.normal(size=(n, 3))
    w = RNG.uniform(0.3, 3.0, n)
    return np.concatenate([P * w[:, None], w[:, None]], axis=1)


@pytest.mark.parametrize("p", [1, 2, 3, 5])
@pytest.mark.parametrize("kind", ["clamped", "unclamped", "uniform", "multiple"])
def test_insert_knot_curve_unchanged(p, kind):
    n = 2 * p + 3
    H = rand_rational(n)
    U = rand_knots(n, p, kind)
    a, b = U[p], U[n]
    t = np.linspace(a, b, 201)
    ref = rational_eval(H, U, p, t)
    scale = np.abs(ref).max()
    for x in (a, b, a + 0.37 * (b - a), U[p + 1]):
        s = int(np.count_nonzero(U == x))
        for r in range(1, p - s + 1):
            Q, V = kn.insert_knot(H, U, p, x, r)
            assert Q.shape == (n + r, 4) and V.size == U.size + r
            assert np.count_nonzero(V == x) == s + r
            assert np.abs(rational_eval(Q, V, p, t) - ref).max() <= 1e-12 * scale


def test_insert_knot_errors():
    U = np.array([0, 0, 0, 0.5, 1, 1, 1.0])
    P = RNG.normal(size=(4, 2))
    with pytest.raises(GeometryError, match="multiplicity 3, more than the degree 2"):
        kn.insert_knot(P, U, 2, 0.5, 2)
    with pytest.raises(GeometryError, match="outside the curve's domain"):
        kn.insert_knot(P, U, 2, 1.5)
    with pytest.raises(GeometryError, match="a degree-2 curve with 5 control points needs 8 knots, got 7"):
        kn.insert_knot(RNG.normal(size=(5, 2)), U, 2, 0.3)
    with pytest.raises(GeometryError, match="needs at least 4 control points, got 3"):
        kn.insert_knot(RNG.normal(size=(3, 2)), np.arange(7.0), 3, 3.0)


def test_refine_knots_many_values():
    p, n = 3, 8
    P = RNG.normal(size=(n, 3))
    U = rand_knots(n, p, "clamped")
    new = [0.1, 0.1, 0.2, 0.55, 0.9]
    Q, V = kn.refine_knots(P, U, p, new)
    t = np.linspace(0, 1, 301)
    assert Q.shape == (n + 5, 3)
    assert np.abs(bs.curve_eval(Q, V, p, t) - bs.curve_eval(P, U, p, t)).max() < 1e-12


@pytest.mark.parametrize("p", [1, 2, 3, 4])
@pytest.mark.parametrize("kind", ["clamped", "unclamped", "uniform", "multiple"])
def test_bezier_segments_reproduce_curve(p, kind):
    n = 2 * p + 4
    H = rand_rational(n)
    U = rand_knots(n, p, kind)
    segs, iv = kn.bezier_segments(H, U, p)
    distinct = np.unique(U[(U >= U[p]) & (U <= U[n])])
    assert segs.shape == (distinct.size - 1, p + 1, 4)
    assert np.array_equal(iv[:, 0], distinct[:-1]) and np.array_equal(iv[:, 1], distinct[1:])
    s = np.linspace(0, 1, 51)
    for j in range(len(iv)):
        t = iv[j, 0] + s * (iv[j, 1] - iv[j, 0])
        h = bz.evaluate(segs[j], s)
        ref = rational_eval(H, U, p, t)
        assert np.abs(h[:, :3] / h[:, 3:] - ref).max() <= 1e-12 * np.abs(ref).max()


def rand_surface(p, q, nu, nv, kind_u, kind_v, rational, rng=RNG):
    P = rng.normal(size=(nu, nv, 3))
    W = rng.uniform(0.4, 2.5, (nu, nv)) if rational else None
    return NurbsSurface(P, rand_knots(nu, p, kind_u, rng), rand_knots(nv, q, kind_v, rng), p, q, W)


@pytest.mark.parametrize("direction", ["u", "v"])
@pytest.mark.parametrize("rational", [False, True])
def test_insert_knot_surface(direction, rational):
    S = rand_surface(3, 2, 7, 6, "clamped", "unclamped", rational)
    (u0, u1), (v0, v1) = S.domain
    x = (u0 + 0.3 * (u1 - u0)) if direction == "u" else (v0 + 0.6 * (v1 - v0))
    Q, U, V = kn.insert_knot_surface(S.homogeneous, S.knots_u, S.knots_v, 3, 2, x, direction, 2)
    w = Q[..., 3]
    T = NurbsSurface(Q[..., :3] / w[..., None], U, V, 3, 2, w)
    uu, vv = np.meshgrid(np.linspace(u0, u1, 31), np.linspace(v0, v1, 29), indexing="ij")
    ref = S.evaluate(uu, vv)
    assert np.abs(T.evaluate(uu, vv) - ref).max() <= 1e-12 * np.abs(ref).max()
    with pytest.raises(GeometryError, match="'u' or 'v'"):
        kn.insert_knot_surface(S.homogeneous, S.knots_u, S.knots_v, 3, 2, x, "w")


@pytest.mark.parametrize("kinds", [("clamped", "clamped"), ("unclamped", "uniform"),
                                   ("multiple", "clamped"), ("uniform", "multiple")])
@pytest.mark.parametrize("rational", [False, True])
def test_patch_grid_reproduces_surface(kinds, rational):
    S = rand_surface(3, 2, 8, 7, kinds[0], kinds[1], rational)
    g = kn.patch_grid(S)
    nsu, nsv = g.shape
    assert g.patches.shape == (nsu * nsv, 4, 3, 4)
    s = np.linspace(0, 1, 13)
    ss, tt = np.meshgrid(s, s, indexing="ij")
    worst = 0.0
    for k in range(len(g.patches)):
        (a, b), (c, d) = g.boxes[k]
        Bu = bz.bernstein_matrix(3, s)
        Bv = bz.bernstein_matrix(2, s)
        h = np.einsum("ia,jb,abc->ijc", Bu, Bv, g.patches[k])
        ref = S.evaluate(a + ss * (b - a), c + tt * (d - c))
        worst = max(worst, np.abs(h[..., :3] / h[..., 3:] - ref).max() / np.abs(ref).max())
    assert worst <= 1e-12
    # locate: interior knot goes to the patch above, outside goes to the edge
    iu = g.locate(g.breaks_u[1], g.breaks_v[0] - 5.0)
    assert iu == 1 * nsv + 0
    P, boxes = kn.bezier_patches(S)
    assert P is g.patches and boxes is g.boxes


def test_patch_grid_cache_follows_changes():
    S = rand_surface(2, 2, 4, 4, "clamped", "clamped", False)
    g1 = kn.patch_grid(S)
    assert kn.patch_grid(S) is g1
    S.points = S.points + 1.0
    g2 = kn.patch_grid(S)
    assert g2 is not g1
    assert np.abs(g2.patches[..., :3] - g1.patches[..., :3] - 1.0).max() < 1e-12
