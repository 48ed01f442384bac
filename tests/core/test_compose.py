"""Exact composition S(C(t)) against independent pointwise evaluation; approximation bounds."""
import numpy as np
import pytest

from textart_addon.core.geometry import bezier as bz
from textart_addon.core.geometry import compose as cp
from textart_addon.core import compose_curve as public_compose_curve
from textart_addon.core.errors import GeometryError
from textart_addon.core.geometry.surface import NurbsSurface

S_DENSE = np.linspace(0.0, 1.0, 57)


def rand_knots(n, p, clamped, rng):
    if clamped:
        return np.concatenate([np.zeros(p + 1), np.sort(rng.uniform(0, 1, n - p - 1)), np.ones(p + 1)])
    return np.sort(rng.uniform(-1, 2, n + p + 1))


def rand_surface(rng, p=3, q=2, nu=7, nv=6, rational=True, clamped=True):
    P = rng.normal(size=(nu, nv, 3)) * [3.0, 2.0, 1.0]
    W = rng.uniform(0.3, 3.0, (nu, nv)) if rational else None
    return NurbsSurface(P, rand_knots(nu, p, clamped, rng), rand_knots(nv, q, clamped, rng), p, q, W)


def to_domain(S, c01):
    (u0, u1), (v0, v1) = S.domain
    c = np.array(c01, dtype=float)
    c[..., 0] = u0 + c[..., 0] * (u1 - u0)
    c[..., 1] = v0 + c[..., 1] * (v1 - v0)
    return c


def check_batch(S, curves, batch, tol_rel=1e-9):
    """Pointwise error of every piece, contiguity of t-ranges and continuity of pieces."""
    size = S.size
    got = batch.evaluate(S_DENSE)                                          # (M, T, 3)
    t = batch.t_range[:, :1] + S_DENSE * (batch.t_range[:, 1:] - batch.t_range[:, :1])
    uv = bz.de_casteljau(curves[batch.curve_index][:, None], t)
    ref = S.evaluate(uv[..., 0], uv[..., 1])
    err = np.abs(got - ref).max() / size
    assert err <= tol_rel, err
    for c in range(curves.shape[0]):
        idx = np.flatnonzero(batch.curve_index == c)
        tr = batch.t_range[idx]
        assert tr[0, 0] == 0.0 and tr[-1, 1] == 1.0
        assert np.array_equal(tr[1:, 0], tr[:-1, 1])
        assert np.all(tr[:, 1] > tr[:, 0])
        ends = got[idx, -1]
        starts = got[idx, 0]
        assert np.abs(ends[:-1] - starts[1:]).max(initial=0) <= 1e-11 * size
    return err


@pytest.mark.parametrize("rational", [False, True])
@pytest.mark.parametrize("clamped", [True, False])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_compose_random(rational, clamped, k):
    rng = np.random.default_rng(100 * k + 10 * rational + clamped)
    S = rand_surface(rng, rational=rational, clamped=clamped)
    C = to_domain(S, rng.uniform(0, 1, (150, k + 1, 2)))
    # keep the curves inside the domain: control points in [0, 1]^2 guarantee it
    B = cp.compose_curves(S, C)
    assert B.degree == (3 + 2) * k
    assert B.homogeneous.shape[1:] == (B.degree + 1, 4)
    assert len(B) > 150                       # random curves cross knot lines
    check_batch(S, C, B)
    Bs = cp.compose_curves(S, C, method="symbolic")
    assert np.array_equal(Bs.t_range, B.t_range)
    check_batch(S, C, Bs, tol_rel=1e-12)


@pytest.mark.parametrize("rational", [False, True])
def test_special_curves_on_knot_lines_corners_tangent(rational):
    rng = np.random.default_rng(7)
    S = rand_surface(rng, p=3, q=3, nu=7, nv=7, rational=rational)
    g = cp.patch_grid(S)
    uk, vl = g.breaks_u[2], g.breaks_v[1]
    u0, u1 = g.breaks_u[0], g.breaks_u[-1]
    v0, v1 = g.breaks_v[0], g.breaks_v[-1]
    d = 0.1
    curves = {
        "along v = v_l": [[u0, vl], [u1, vl]],
        "along u = u_k": [[uk, v0], [uk, v1]],
        "along u_k cubic": [[uk, v0], [uk, 0.3], [uk, 0.7], [uk, v1]],
        "through corner": [[uk - d, vl - d], [uk + d, vl + d]],
        "corner to corner": [[g.breaks_u[1], g.breaks_v[1]], [g.breaks_u[3], g.breaks_v[3]]],
        "domain diagonal": [[u0, v0], [u1, v1]],
        "tangent quadratic": [[uk - d, 0.2], [uk + d, 0.5], [uk - d, 0.8]],
        "tangent cubic": [[uk - d, 0.2], [uk + 2 * d / 3, 0.4], [uk + 2 * d / 3, 0.6], [uk - d, 0.8]],
        "S-shape cubic": [[u0, v0], [u1 * 1.0, 0.2], [u0, 0.8], [u1, v1]],
        "starts on knot": [[uk, vl], [0.9, 0.95], [0.1, 0.7]],
        "degenerate point": [[uk, vl], [uk, vl]],
    }
    for name, c in curves.items():
        c = np.array(c, dtype=float)
        pieces = cp.compose_curve(S, c)
        B = cp.compose_curves(S, c[None])
        check_batch(S, c[None], B)
        assert len(pieces) == len(B)
        # every piece lies inside its patch box
        for i in range(len(B)):
            t = B.t_range[i, 0] + S_DENSE * (B.t_range[i, 1] - B.t_range[i, 0])
            uv = bz.evaluate(c, t)
            (a, b), (e, f) = g.boxes[B.patch_index[i]]
            tol = 1e-9
            assert np.all((uv[:, 0] >= a - tol) & (uv[:, 0] <= b + tol) &
                          (uv[:, 1] >= e - tol) & (uv[:, 1] <= f + tol)), name
    # the tangent quadratic touches u_k at t = 0.5 (a double root, reported once): pieces are
    # one per v-span it crosses plus the split at the tangency
    B = cp.compose_curves(S, np.array([curves["tangent quadratic"]]))
    assert len(B) == 2 + np.count_nonzero((g.breaks_v > 0.2) & (g.breaks_v < 0.8))
    assert np.abs(B.t_range[:, 0] - 0.5).min() < 1e-7


def test_compose_curve_contract():
    rng = np.random.default_rng(3)
    S = rand_surface(rng, p=2, q=2, nu=5, nv=4, rational=True)
    c = to_domain(S, [[0.1, 0.1], [0.4, 0.9], [0.95, 0.3]])
    pieces = public_compose_curve(S, c)
    assert len(pieces) >= 2
    t_prev = 0.0
    for pc in pieces:
        assert pc.points.shape == (4 * 2 + 1, 3)
        assert pc.weights.shape == (9,)
        assert pc.degree == 8
        t0, t1 = pc.t_range
        assert t0 == t_prev
        t_prev = t1
        uv = bz.evaluate(c, t0 + S_DENSE * (t1 - t0))
        ref = S.evaluate(uv[:, 0], uv[:, 1])
        # rational Bézier from points and weights, evaluated independently
        B = bz.bernstein_matrix(8, S_DENSE)
        w = B @ pc.weights
        val = (B @ (pc.points * pc.weights[:, None])) / w[:, None]
        assert np.abs(val - ref).max() <= 1e-9 * S.size
        assert np.abs(pc.evaluate(S_DENSE) - ref).max() <= 1e-9 * S.size
    assert t_prev == 1.0


def test_compose_batch_methods_agree_and_high_degree():
    rng = np.random.default_rng(5)
    P = rng.normal(size=(4, 4, 4))
    P[..., 3] = rng.uniform(0.5, 2, (4, 4))
    C = rng.uniform(0, 1, (300, 4, 2))
    Hi = cp.compose_batch(P, C, "interp")
    Hs = cp.compose_batch(P, C, "symbolic")
    assert Hi.shape == Hs.shape == (300, 19, 4)
    assert np.abs(bz.evaluate(Hi, S_DENSE) - bz.evaluate(Hs, S_DENSE)).max() < 1e-11
    # degree (5+4)*3 = 27 > 18 goes symbolic under 'auto'
    P2 = rng.normal(size=(6, 5, 4))
    H2 = cp.compose_batch(P2, C[:20])
    uv = bz.evaluate(C[:20], S_DENSE)
    ref = np.einsum("ntA,ntB,ABc->ntc", np.stack([bz.bernstein_matrix(5, x) for x in uv[..., 0]]),
                    np.stack([bz.bernstein_matrix(4, x) for x in uv[..., 1]]), P2)
    assert np.abs(bz.evaluate(H2, S_DENSE) - ref).max() < 1e-12 * np.abs(ref).max()
    # polynomial patch: weights exactly 1
    P[..., 3] = 1.0
    assert np.all(cp.compose_batch(P, C)[..., 3] == 1.0)


def test_compose_errors():
    rng = np.random.default_rng(11)
    S = rand_surface(rng, rational=False)
    with pytest.raises(GeometryError, match=r"needs 2, 3 or 4 control points \(degree 1 to 3\), got 5"):
        cp.compose_curve(S, np.full((5, 2), 0.5))
    with pytest.raises(GeometryError, match=r"shape \(k\+1, 2\), got \(4, 3\)"):
        cp.compose_curve(S, np.zeros((4, 3)))
    with pytest.raises(GeometryError, match="curve 1 leaves the surface's parameter domain"):
        cp.compose_curves(S, np.array([[[0.1, 0.1], [0.2, 0.2]], [[0.5, 0.5], [1.5, 0.5]]]))
    with pytest.raises(GeometryError, match="NaN"):
        cp.compose_curve(S, np.array([[0.1, np.nan], [0.2, 0.2]]))
    with pytest.raises(GeometryError, match="method"):
        cp.compose_batch(np.zeros((4, 4, 4)), np.zeros((1, 2, 2)), "magic")
    # control points outside the domain but the curve inside: accepted (exact bounds)
    c = np.array([[0.0, 0.5], [0.5, 1.2], [1.0, 0.5]])    # v reaches 0.85 only
    assert len(cp.compose_curve(S, c)) >= 1
    assert len(cp.compose_curves(S, np.zeros((0, 4, 2)))) == 0


def page_matrix_perspective():
    return np.array([[30.0, 0.0, 5.0, 100.0],
                     [0.0, 30.0, -4.0, 120.0],
                     [0.02, -0.01, 0.05, 1.0]])


def measured_cubic_error(h, fit, projection=None):
    """Max distance at equal parameters between cubics and the exact pieces (dense)."""
    H = h if projection is None else cp.project_homogeneous(h, projection)
    sr = fit.s_range
    ss = sr[:, :1] + S_DENSE * (sr[:, 1:] - sr[:, :1])
    ex = bz.de_casteljau(H[fit.piece_index][:, None], ss)
    ex = ex[..., :-1] / ex[..., -1:]
    ap = bz.evaluate(fit.cubics, S_DENSE)
    return np.linalg.norm(ap - ex, axis=-1).max(axis=1)


@pytest.mark.parametrize("rational", [False, True])
@pytest.mark.parametrize("proj", [False, True])
@pytest.mark.parametrize("rel", [1e-2, 1e-4])
def test_cubic_approximation_bound(rational, proj, rel):
    rng = np.random.default_rng(21 + rational)
    S = rand_surface(rng, rational=rational)
    C = to_domain(S, rng.uniform(0, 1, (40, 4, 2)))
    B = cp.compose_curves(S, C)
    projection = page_matrix_perspective() if proj else None
    scale = S.size * (30.0 / 10.0 if proj else 1.0)
    tol = rel * scale
    fit = B.to_cubics(tol, projection)
    D = 2 if proj else 3
    assert fit.cubics.shape[1:] == (4, D)
    err = measured_cubic_error(B.homogeneous, fit, projection)
    assert err.max() <= tol
    assert np.all(err <= fit.error_bound * (1 + 1e-9) + 1e-12 * scale)
    counts = fit.counts()
    assert counts.sum() == len(fit.cubics) and counts.min() >= 1
    assert fit.counts_per_curve().sum() == len(fit.cubics)
    assert fit.counts_per_curve().shape == (40,)
    # s-ranges of one piece tile [0, 1] in order; cubics chain continuously
    for i in range(len(B)):
        sr = fit.s_range[fit.piece_index == i]
        assert sr[0, 0] == 0 and sr[-1, 1] == 1 and np.array_equal(sr[1:, 0], sr[:-1, 1])
        cu = fit.cubics[fit.piece_index == i]
        assert np.abs(cu[1:, 0] - cu[:-1, 3]).max(initial=0) <= 1e-9 * scale
    # tighter tolerance needs at least as many cubics
    assert len(B.to_cubics(tol / 10, projection).cubics) >= len(fit.cubics)


def _dist_points_to_polyline(P, V):
    a, b = V[:-1], V[1:]
    ab = b - a
    L = np.maximum((ab * ab).sum(-1), 1e-300)
    t = np.clip(((P[:, None] - a[None]) * ab[None]).sum(-1) / L, 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(P[:, None] - q, axis=-1).min(axis=1)


@pytest.mark.parametrize("rational", [False, True])
@pytest.mark.parametrize("proj", [False, True])
def test_polyline_approximation_bound(rational, proj):
    rng = np.random.default_rng(31 + rational)
    S = rand_surface(rng, rational=rational)
    C = to_domain(S, rng.uniform(0, 1, (12, 4, 2)))
    B = cp.compose_curves(S, C)
    projection = page_matrix_perspective() if proj else None
    tol = 1e-3 * S.size * (3.0 if proj else 1.0)
    fit = B.to_polylines(tol, projection)
    H = B.homogeneous if projection is None else cp.project_homogeneous(B.homogeneous, projection)
    s = np.linspace(0, 1, 801)
    for i in range(len(B)):
        V = fit.polyline(i)
        ex = bz.evaluate(H[i], s)
        ex = ex[:, :-1] / ex[:, -1:]
        assert np.abs(V[0] - ex[0]).max() <= 1e-9 * tol and np.abs(V[-1] - ex[-1]).max() <= 1e-9 * tol
        assert _dist_points_to_polyline(ex, V).max() <= tol
    assert fit.counts().min() >= 1 and fit.starts[-1] == len(fit.vertices)


def test_cubic_approximation_errors():
    with pytest.raises(GeometryError, match="tolerance must be positive"):
        cp.cubic_approximation(np.ones((1, 4, 4)), 0.0)
    with pytest.raises(GeometryError, match=r"page matrix must have shape \(3, 4\)"):
        cp.cubic_approximation(np.ones((1, 4, 4)), 1.0, np.eye(4))


@pytest.mark.parametrize("rational", [False, True])
def test_compose_to_cubics_matches_two_step_path_and_bound(rational):
    """The fused kernel gives the cubics of compose_curves + to_cubics (same Hermite cubics),
    within the tolerance of the exact projected composition, and world cubics whose end points
    are exact surface points."""
    rng = np.random.default_rng(5 + rational)
    S = rand_surface(rng, rational=rational)
    C = to_domain(S, rng.uniform(0, 1, (60, 4, 2)))
    projection = page_matrix_perspective()
    tol = 1e-3 * S.size * 3.0
    B = cp.compose_curves(S, C)
    ref = B.to_cubics(tol, projection)
    fit = cp.compose_to_cubics(S, C, tol, projection, world=True)
    assert fit.cubics.shape == ref.cubics.shape
    np.testing.assert_allclose(fit.cubics, ref.cubics, atol=1e-9 * S.size * 30)
    np.testing.assert_array_equal(fit.curve_index, ref.curve_index)
    err = measured_cubic_error(B.homogeneous, fit, projection)
    assert err.max() <= tol
    # t ranges tile every curve's [0, 1]; world end points are S(C(t))
    for c in range(C.shape[0]):
        tr = fit.t_range[fit.curve_index == c]
        assert tr[0, 0] == 0 and tr[-1, 1] == 1 and np.allclose(tr[1:, 0], tr[:-1, 1])
    t = fit.t_range[:, 0]
    uv = bz.de_casteljau(C[fit.curve_index], t)
    np.testing.assert_allclose(fit.world[:, 0], S.evaluate(uv[:, 0], uv[:, 1]), atol=1e-9 * S.size)
