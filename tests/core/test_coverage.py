"""Algorithm 1 coverage (core/coverage.py): Bernstein kernels, σ/Ψ, validity (Definitions 1, 2)."""
import numpy as np
import pytest

from textart_addon.core import models
from textart_addon.core.scene.camera import Camera
from textart_addon.core.geometry import bezier as bz
from textart_addon.core.styles.hatch.coverage import (bern_mul, bern_restrict, bernstein,
                                                      positive_intervals, psi_coefficients)
from textart_addon.core.styles.hatch.render import hatch_coverage, _sample_pieces
from textart_addon.core.options import HatchOptions
from textart_addon.core.scene.lights import Light, Scene


def _ev(c, t):
    return bernstein(c.shape[-1] - 1, t) @ c


# ----------------------------------------------------------------------------- kernels
def test_bern_mul_and_elevate_are_exact():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(5, 4))
    b = rng.normal(size=(5, 3))
    t = rng.uniform(size=7)
    ab = bern_mul(a, b)
    assert ab.shape == (5, 6)
    for k in range(5):
        np.testing.assert_allclose(_ev(ab[k], t), _ev(a[k], t) * _ev(b[k], t), atol=1e-12)
    e = bz.elevate(a, 4, axis=-1)
    np.testing.assert_allclose(bernstein(7, t) @ e.T, bernstein(3, t) @ a.T, atol=1e-12)


def test_restrict_reparametrises():
    rng = np.random.default_rng(2)
    c = rng.normal(size=(4, 5, 2))
    a = np.array([0.0, 0.2, 0.5, 0.1])
    b = np.array([1.0, 0.7, 0.6, 0.15])
    r = bern_restrict(c, a, b)
    s = np.linspace(0, 1, 9)
    for k in range(4):
        np.testing.assert_allclose(bernstein(4, s) @ r[k], bernstein(4, a[k] + s * (b[k] - a[k])) @ c[k],
                                   atol=1e-12)


def test_positive_intervals_find_roots():
    # p(t) = (t - 0.3)(t - 0.71)(t - 0.9) * 5 as a cubic in Bernstein form (via sampling + inverse)
    roots = [(0.3, 0.71, 0.9), (0.05, 0.5, 2.0), (-1.0, 3.0, 4.0)]
    t4 = np.linspace(0, 1, 4)
    B = bernstein(3, t4)
    coefs = []
    for r in roots:
        vals = 5 * (t4 - r[0]) * (t4 - r[1]) * (t4 - r[2])
        coefs.append(np.linalg.solve(B, vals))
    coefs.append(-np.ones(4))                # never positive
    idx, lo, hi = positive_intervals(np.array(coefs), depth=12)
    got = {k: [] for k in range(4)}
    for i, a, b in zip(idx, lo, hi):
        got[int(i)].append((a, b))
    np.testing.assert_allclose(got[0], [(0.3, 0.71), (0.9, 1.0)], atol=1e-6)
    np.testing.assert_allclose(got[1], [(0.05, 0.5)], atol=1e-6)
    np.testing.assert_allclose(got[2], [(0.0, 1.0)], atol=0)
    assert got[3] == []


def test_psi_matches_projected_distance_perspective():
    # two random rational quadratic curves in homogeneous page coords: Ψ̃/(W0W1)² = σ − gap² δ̂²
    rng = np.random.default_rng(3)
    X0 = rng.normal(size=(3, 3, 3))
    X1 = rng.normal(size=(3, 3, 3))
    X0[..., 2] = rng.uniform(0.5, 2, size=(3, 3))
    X1[..., 2] = rng.uniform(0.5, 2, size=(3, 3))
    dh = rng.uniform(0.5, 2, size=(3, 3))
    gap2 = 0.7
    psi, _ = psi_coefficients(X0, X1, dh, gap2)
    t = np.linspace(0, 1, 11)
    for k in range(3):
        h0 = bernstein(2, t) @ X0[k]
        h1 = bernstein(2, t) @ X1[k]
        p0 = h0[:, :2] / h0[:, 2:]
        p1 = h1[:, :2] / h1[:, 2:]
        sig = ((p0 - p1) ** 2).sum(1)
        d = bernstein(2, t) @ dh[k]
        ww2 = (h0[:, 2] * h1[:, 2]) ** 2
        np.testing.assert_allclose(_ev(psi[k], t) / ww2, sig - gap2 * d * d, rtol=1e-9, atol=1e-9)


# ----------------------------------------------------------------------------- validity
def _scene(name, view=(1, -1.5, 0.8), ortho=False, light=(1, -0.5, 1)):
    S = models.load(name)
    cam = Camera.from_view(S, view, ortho=ortho)
    return Scene(S, cam, [Light.directional(light)])


def _nearest(points, curves, chunk=512):
    out = np.empty(len(points))
    c = curves.astype(np.float64)
    c2 = (c * c).sum(1)
    for i in range(0, len(points), chunk):
        p = points[i:i + chunk]
        d2 = (p * p).sum(1)[:, None] + c2[None] - 2 * p @ c.T
        out[i:i + chunk] = np.sqrt(np.maximum(d2.min(1), 0))
    return out


def _validity_ratio(scene, xi, n=3000, **opt):
    covs, info = hatch_coverage(scene, HatchOptions(density=xi, noise=0.0, **opt))
    M = scene.camera.page_matrix
    pts = np.concatenate([_sample_pieces(c, M, 0.01, 0.25)["page"] for c in covs])
    rng = np.random.default_rng(5)
    P, N, R = [], [], []
    for S in scene.surfaces:
        (u0, u1), (v0, v1) = S.domain
        u = rng.uniform(u0, u1, n // len(scene.surfaces) + 1)
        v = rng.uniform(v0, v1, u.size)
        P.append(S.evaluate(u, v))
        N.append(S.normal(u, v))
    P, N = np.concatenate(P), np.concatenate(N)
    delta = info.delta_fn(P, N, None)
    dist = _nearest(scene.camera.project(P), pts)
    return dist / (2 * xi * info.L * delta)


@pytest.mark.parametrize("name,ortho", [("sphere", True), ("sphere", False), ("teapot", False)])
def test_coverage_is_valid_definition2(name, ortho):
    """Every surface point is within 2ξδ(p) of a drawn curve in the image (Definition 2)."""
    ratio = _validity_ratio(_scene(name, ortho=ortho), 0.01)
    assert ratio.size >= 2900
    assert ratio.max() <= 1.0                 # Definition 2
    # Algorithm 1 stops pairs below 2ξδ̂ apart, so a point is about half a gap from a curve:
    # measured ≈ 0.45-0.6 (δ̂ is the average over the two curves, not δ at the point)
    assert ratio.max() <= 0.75


def test_constant_tolerance_coverage_definition1():
    """δ ≡ const (Fig. 1): distances bounded by the constant; smaller δ, denser."""
    sc = _scene("sphere", ortho=True)
    r1 = _validity_ratio(sc, 0.02, constant=True)
    assert r1.max() <= 1.0 + 0.05
    assert r1.max() > 0.25                    # not over-covered: the bound is nearly reached


def test_curve_count_grows_as_xi_shrinks():
    sc = _scene("teapot")
    counts = []
    for xi in (0.04, 0.02, 0.01, 0.005):
        covs, _ = hatch_coverage(sc, HatchOptions(density=xi, noise=0.0))
        counts.append(sum(c.n_curves for c in covs))
    assert all(b > a for a, b in zip(counts, counts[1:])), counts
    assert counts[-1] > 3 * counts[0]


def test_closed_surface_is_subdivided_even_without_min_level():
    sc = _scene("sphere", ortho=True)
    covs, _ = hatch_coverage(sc, HatchOptions(density=0.02, noise=0.0, min_level=0))
    iso = covs[0].iso_curves()
    assert len(iso) > 10                      # C0 == C1 would otherwise stop at once
    assert iso[0][2] == 0.0 and iso[-1][2] < 1.0   # the duplicate seam curve is not drawn twice


def test_iso_curves_report_partial_intervals():
    sc = _scene("sphere", ortho=True)
    covs, _ = hatch_coverage(sc, HatchOptions(density=0.01, noise=0.0))
    iso = covs[0].iso_curves()
    partial = [e for e in iso if e[3] != [(0.0, 1.0)]]
    assert len(partial) > 5
    for _, d, val, ivs in iso:
        assert d == "u" and 0.0 <= val <= 1.0
        for a, b in ivs:
            assert 0.0 <= a < b <= 1.0 + 1e-12


@pytest.mark.parametrize("d,dim", [(0, 2), (1, 3), (3, 4), (3, 7), (6, 2)])
def test_batched_segment_is_bezier_segment_number_for_number(d, dim):
    """bezier.segment's batch path (coefficient-major de Casteljau, shared a-levels) gives the
    very numbers of its general path, for a < b, a > b, a = b and the whole interval."""
    from textart_addon.core.geometry import bezier as bz
    rng = np.random.default_rng(d * 10 + dim)
    c = rng.normal(size=(3000, d + 1, dim)) * rng.uniform(0.1, 100, (3000, 1, 1))
    a, b = rng.uniform(0, 1, 3000), rng.uniform(0, 1, 3000)
    a[:50], b[50:100], b[100:150] = 0.0, 1.0, a[100:150]
    a[150:200], b[150:200] = 0.0, 1.0
    assert bz.segment(c, a, b).tobytes() == bz._segment_blossom(c, a, b).tobytes()


def test_eval_uniform_matches_curve_by_curve_products():
    """_eval_uniform (one matrix product per sample count) writes, row for row, what the
    Bernstein matrix times each curve's control points gives, first steps left out where asked."""
    from textart_addon.core.styles.hatch.render import _eval_uniform, _bernstein_matrix
    rng = np.random.default_rng(5)
    K = 400
    ctrl = rng.normal(size=(K, 4, 7))
    n = rng.integers(1, 30, K)
    skip = rng.random(K) < 0.6
    cnt = n + 1 - skip
    start = np.cumsum(cnt) - cnt
    got = _eval_uniform(ctrl, n, skip, start, int(cnt.sum()))
    want = np.concatenate([np.matmul(_bernstein_matrix(3, int(n[k])), ctrl[k])[int(skip[k]):]
                           for k in range(K)])
    assert got.tobytes() == want.tobytes()
    page, world = _eval_uniform(ctrl, n, skip, start, int(cnt.sum()), projected=True)
    assert page.tobytes() == (want[:, 4:6] / want[:, 6:7]).tobytes()
    assert world.tobytes() == (want[:, :3] / want[:, 3:4]).tobytes()


def test_runs_and_per_run_reductions_match_the_ufunc_at_forms():
    """_runs' first/last samples and _all_per_run equal np.minimum/maximum/logical_and.at over
    the runs; _drop_specks' run lengths the np.add.at sums (same order, same numbers)."""
    from textart_addon.core.styles.hatch.render import _runs, _all_per_run, _drop_specks
    rng = np.random.default_rng(11)
    for P in (0, 1, 7, 5000):
        flag = rng.random(P) < 0.7
        ch = np.cumsum(rng.random(P) < 0.05)
        idx, r, first, last = _runs(flag, ch)
        nr = int(r.max()) + 1 if r.size else 0
        f0, l0 = np.full(nr, P, dtype=np.intp), np.full(nr, -1, dtype=np.intp)
        np.minimum.at(f0, r, idx)
        np.maximum.at(l0, r, idx)
        assert np.array_equal(first, f0) and np.array_equal(last, l0) and first.dtype == np.intp
        v = rng.random(idx.size) < 0.8
        a0 = np.ones(nr, dtype=bool)
        np.logical_and.at(a0, r, v)
        assert np.array_equal(_all_per_run(r, nr, v), a0)
        page = np.cumsum(rng.normal(size=(P, 2)) * 0.2, axis=0)
        seg = np.zeros(P)
        seg[1:] = np.linalg.norm(np.diff(page, axis=0), axis=1)
        length = np.zeros(nr)
        np.add.at(length, r[idx != first[r]], seg[idx[idx != first[r]]])
        want = flag.copy()
        want[idx[(length < 0.3)[r]]] = False
        assert np.array_equal(_drop_specks(flag, ch, page, 0.3), want if P else flag)
