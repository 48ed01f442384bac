"""B-spline basis and NurbsSurface against brute-force Cox–de Boor and finite differences."""
import subprocess
import sys

import numpy as np
import pytest

from textart_addon.core import NurbsSurface, GeometryError
from textart_addon.core.geometry import bspline


def cox_de_boor(k, deg, i, t):
    if deg == 0:
        return ((k[i] <= t) & (t < k[i + 1])).astype(float)
    a = 0 if k[i + deg] == k[i] else (t - k[i]) / (k[i + deg] - k[i]) * cox_de_boor(k, deg - 1, i, t)
    b = 0 if k[i + deg + 1] == k[i + 1] else \
        (k[i + deg + 1] - t) / (k[i + deg + 1] - k[i + 1]) * cox_de_boor(k, deg - 1, i + 1, t)
    return a + b


def random_surface(rng, clamped):
    p, q = rng.integers(1, 5, 2)
    nu, nv = rng.integers(max(p, q) + 1, 9, 2)
    if clamped:
        ku = bspline.clamped_knots(nu, p, (0, 2), np.sort(rng.uniform(0, 2, nu - p - 1)))
        kv = bspline.clamped_knots(nv, q, (-1, 1), np.sort(rng.uniform(-1, 1, nv - q - 1)))
    else:
        ku = np.sort(rng.random(nu + p + 1)) * 3
        kv = np.sort(rng.random(nv + q + 1))
    P = rng.random((nu, nv, 3))
    W = rng.random((nu, nv)) + 0.5
    return NurbsSurface(P, ku, kv, p, q, W)


@pytest.mark.parametrize("seed", range(12))
def test_evaluate_matches_cox_de_boor(seed):
    rng = np.random.default_rng(seed)
    S = random_surface(rng, clamped=seed % 2 == 0)
    (u0, u1), (v0, v1) = S.domain
    u = rng.uniform(u0, u1, 300)
    v = rng.uniform(v0, v1, 300)
    nu, nv = S.shape
    Bu = np.array([cox_de_boor(S.knots_u, S.degree_u, i, u) for i in range(nu)])
    Bv = np.array([cox_de_boor(S.knots_v, S.degree_v, j, v) for j in range(nv)])
    num = np.einsum("ik,jk,ij,ijc->kc", Bu, Bv, S.weights, S.points)
    den = np.einsum("ik,jk,ij->k", Bu, Bv, S.weights)
    assert np.abs(num / den[:, None] - S.evaluate(u, v)).max() < 1e-13


def test_partition_of_unity_and_derivative_sum():
    rng = np.random.default_rng(5)
    k = np.sort(rng.random(12))
    p = 3
    t = rng.uniform(k[p], k[12 - p - 1], 500)
    span = bspline.find_span(k, p, t)
    N = bspline.basis_funs(k, p, span, t)
    D = bspline.basis_funs_derivs(k, p, span, t, 2)
    assert np.abs(N.sum(-1) - 1).max() < 1e-14
    assert np.abs(D[:, 0] - N).max() < 1e-14
    assert np.abs(D[:, 1].sum(-1)).max() < 1e-9      # derivative of 1 is 0


@pytest.mark.parametrize("seed", range(6))
def test_derivatives_match_finite_differences(seed):
    rng = np.random.default_rng(100 + seed)
    S = random_surface(rng, clamped=True)
    (u0, u1), (v0, v1) = S.domain
    # stay away from knots so central differences see one polynomial piece
    u = rng.uniform(u0, u1, 400)
    v = rng.uniform(v0, v1, 400)
    h = 1e-6
    gap_u = np.min(np.abs(u[:, None] - S.knots_u[None]), axis=1) > 10 * h * (u1 - u0)
    gap_v = np.min(np.abs(v[:, None] - S.knots_v[None]), axis=1) > 10 * h * (v1 - v0)
    u, v = u[gap_u & gap_v], v[gap_u & gap_v]
    d = S.derivatives(u, v, order=2)
    hu, hv = h * (u1 - u0), h * (v1 - v0)
    fu = (S.evaluate(u + hu, v) - S.evaluate(u - hu, v)) / (2 * hu)
    fv = (S.evaluate(u, v + hv) - S.evaluate(u, v - hv)) / (2 * hv)
    assert np.abs(d["Su"] - fu).max() <= 1e-5 * np.abs(fu).max()
    assert np.abs(d["Sv"] - fv).max() <= 1e-5 * np.abs(fv).max()
    gu = (S.derivatives(u + hu, v)["Su"] - S.derivatives(u - hu, v)["Su"]) / (2 * hu)
    gv = (S.derivatives(u, v + hv)["Su"] - S.derivatives(u, v - hv)["Su"]) / (2 * hv)
    assert np.abs(d["Suu"] - gu).max() <= 1e-4 * max(np.abs(gu).max(), 1)
    assert np.abs(d["Suv"] - gv).max() <= 1e-4 * max(np.abs(gv).max(), 1)


def _rational_sphere():
    """Exact unit sphere: quadratic rational, half circle (v) x full circle (u)."""
    s = np.sqrt(0.5)
    circ = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]], float)
    cw = np.array([1, s, 1, s, 1, s, 1, s, 1])
    half = np.array([[0, -1], [1, -1], [1, 0], [1, 1], [0, 1]], float)   # (r, z)
    hw = np.array([1, s, 1, s, 1])
    P = np.zeros((9, 5, 3))
    W = np.zeros((9, 5))
    for i in range(9):
        for j in range(5):
            P[i, j] = (circ[i, 0] * half[j, 0], circ[i, 1] * half[j, 0], half[j, 1])
            W[i, j] = cw[i] * hw[j]
    ku = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float) / 4
    kv = np.array([0, 0, 0, 1, 1, 2, 2, 2], float) / 2
    return NurbsSurface(P, ku, kv, 2, 2, W)


def test_sphere_normals_at_poles_are_finite_and_radial():
    S = _rational_sphere()
    u = np.linspace(0, 1, 41)
    v = np.array([0.0, 1e-9, 0.25, 0.5, 1.0])
    uu, vv = np.meshgrid(u, v, indexing="ij")
    pts = S.evaluate(uu, vv)
    assert np.abs(np.linalg.norm(pts, axis=-1) - 1).max() < 1e-13
    n = S.normal(uu, vv)
    assert np.all(np.isfinite(n))
    assert np.abs(np.linalg.norm(n, axis=-1) - 1).max() < 1e-12
    # outward or inward consistently: |n . p| = 1 including the poles
    dots = np.sum(n * pts, axis=-1)
    assert np.abs(np.abs(dots) - 1).max() < 1e-4
    assert np.all(np.sign(dots) == np.sign(dots.flat[0]))


def test_iso_curve_matches_surface():
    rng = np.random.default_rng(7)
    S = random_surface(rng, clamped=True)
    (u0, u1), (v0, v1) = S.domain
    for direction, val, ts, other in (("u", 0.3 * u0 + 0.7 * u1, np.linspace(v0, v1, 50), "v"),
                                       ("v", 0.5 * (v0 + v1), np.linspace(u0, u1, 50), "u")):
        Q, k, d = S.iso_curve(direction, val)
        H = bspline.curve_eval(Q, k, d, ts)
        C = H[:, :3] / H[:, 3:]
        ref = S.evaluate(val, ts) if direction == "u" else S.evaluate(ts, val)
        assert np.abs(C - ref).max() < 1e-13


def test_bad_input_messages():
    P = np.zeros((4, 4, 3))
    k = [0, 0, 0, 0, 1, 1, 1, 1]
    with pytest.raises(GeometryError, match="needs 9 knots, got 8"):
        NurbsSurface(np.zeros((5, 4, 3)), k, k, 3, 3)
    with pytest.raises(GeometryError, match="at least 4 control points, got 3"):
        NurbsSurface(np.zeros((3, 4, 3)), [0, 0, 0, 0, 1, 1, 1], k, 3, 3)
    bad = P.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(GeometryError, match=r"\[1, 2\] is NaN"):
        NurbsSurface(bad, k, k, 3, 3)
    with pytest.raises(GeometryError, match="positive"):
        NurbsSurface(P, k, k, 3, 3, weights=-np.ones((4, 4)))
    with pytest.raises(GeometryError, match="non-decreasing"):
        NurbsSurface(P, [0, 0, 0, 0, 1, 0.5, 1, 1], k, 3, 3)
    with pytest.raises(GeometryError, match="shape"):
        NurbsSurface(np.zeros((4, 4)), k, k, 3, 3)


def test_core_import_does_not_pull_bpy():
    code = ("import sys; import textart_addon.core, textart_addon.core.geometry.surface; "
            "import importlib, pkgutil, textart_addon.core as c\n"
            "for m in pkgutil.walk_packages(c.__path__, 'textart_addon.core.'):\n"
            "    importlib.import_module(m.name)\n"
            "bad = [m for m in ('bpy', 'mathutils', 'gpu', 'bmesh') if m in sys.modules]\n"
            "print(bad); sys.exit(1 if bad else 0)")
    import os
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    r = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
