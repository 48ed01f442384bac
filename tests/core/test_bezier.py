"""Bézier toolbox: evaluation, subdivision, algebra and the Eq. 4.3 root finder."""
import numpy as np
import pytest

from textart_addon.core.geometry import bezier as bz
from textart_addon.core.errors import GeometryError, TextArtError

RNG = np.random.default_rng(1234)
T = np.linspace(0.0, 1.0, 41)


def horner_power(a, t):
    """Power-basis polynomial a (d+1, dim) at t (T,) -> (T, dim)."""
    out = np.zeros((t.size, a.shape[1]))
    for c in a[::-1]:
        out = out * t[:, None] + c
    return out


def test_bernstein_matrix_partition_of_unity_and_values():
    B = bz.bernstein_matrix(5, T)
    assert B.shape == (41, 6)
    assert np.abs(B.sum(axis=1) - 1).max() < 1e-15
    assert B.min() >= 0
    assert B[10, 2] == pytest.approx(10 * 0.25 ** 2 * 0.75 ** 3, rel=1e-14)


def test_evaluate_agrees_with_de_casteljau_and_power_form():
    c = RNG.normal(size=(7, 5, 3))
    E = bz.evaluate(c, T)
    assert E.shape == (7, 41, 3)
    D = bz.de_casteljau(c[:, None], T[None, :])
    assert np.abs(E - D).max() < 1e-14
    a = bz.bernstein_to_power(c[2])
    assert np.abs(horner_power(a, T) - E[2]).max() < 1e-12
    assert np.abs(bz.power_to_bernstein(a) - c[2]).max() < 1e-12
    assert bz.evaluate(c, 0.3).shape == (7, 3)


@pytest.mark.parametrize("t", [0.0, 0.3, 0.999, 1.0])
def test_subdivide_reproduces_both_halves(t):
    c = RNG.normal(size=(4, 6, 2))
    left, right = bz.subdivide(c, t)
    assert np.abs(bz.evaluate(left, T) - bz.evaluate(c, t * T)).max() < 1e-13
    assert np.abs(bz.evaluate(right, T) - bz.evaluate(c, t + (1 - t) * T)).max() < 1e-13


def test_subdivide_with_per_curve_parameters():
    c = RNG.normal(size=(5, 4, 3))
    t = RNG.uniform(size=5)
    left, right = bz.subdivide(c, t)
    for i in range(5):
        assert np.abs(bz.evaluate(left[i], T) - bz.evaluate(c[i], t[i] * T)).max() < 1e-13
        assert np.abs(right[i, 0] - left[i, -1]).max() == 0


def test_segment_and_split_at():
    c = RNG.normal(size=(3, 4, 2))
    a, b = np.array([0.1, 0.0, 0.7]), np.array([0.35, 1.0, 0.2])   # last one reversed
    s = bz.segment(c, a, b)
    for i in range(3):
        assert np.abs(bz.evaluate(s[i], T) - bz.evaluate(c[i], a[i] + (b[i] - a[i]) * T)).max() < 1e-13
    pieces = bz.split_at(c[0], [0.2, 0.5, 0.9])
    assert pieces.shape == (4, 4, 2)
    edges = [0, 0.2, 0.5, 0.9, 1]
    for j in range(4):
        ref = bz.evaluate(c[0], edges[j] + (edges[j + 1] - edges[j]) * T)
        assert np.abs(bz.evaluate(pieces[j], T) - ref).max() < 1e-13
    with pytest.raises(GeometryError):
        bz.split_at(c[0], [0.5, 0.2])


@pytest.mark.parametrize("r", [1, 2, 5])
def test_elevate_keeps_curve(r):
    c = RNG.normal(size=(6, 4, 4))
    e = bz.elevate(c, r)
    assert e.shape == (6, 4 + r, 4)
    assert np.abs(bz.evaluate(e, T) - bz.evaluate(c, T)).max() < 1e-13
    assert np.abs(bz.elevation_matrix(3, r).sum(axis=1) - 1).max() < 1e-15


def test_product_scalar_times_homogeneous_and_vector_products():
    a = RNG.normal(size=(5, 3, 1))            # scalar quadratics
    b = RNG.normal(size=(5, 7, 4))            # homogeneous sextics
    p = bz.product(a, b)
    assert p.shape == (5, 9, 4)
    assert np.abs(bz.evaluate(p, T) - bz.evaluate(a, T) * bz.evaluate(b, T)).max() < 1e-12
    q = bz.product(b, a)                      # m > n branch
    assert np.abs(q - p).max() < 1e-12
    c = RNG.normal(size=(2, 4, 3))
    s = bz.add(c, b[:2, :, :3])
    assert s.shape == (2, 7, 3)
    assert np.abs(bz.evaluate(s, T) - bz.evaluate(c, T) - bz.evaluate(b[:2, :, :3], T)).max() < 1e-12


def test_derivative_matches_power_form():
    c = RNG.normal(size=(6, 2))
    a = bz.bernstein_to_power(c)
    da = a[1:] * np.arange(1, 6)[:, None]
    assert np.abs(bz.evaluate(bz.derivative(c), T) - horner_power(da, T)).max() < 1e-11
    dda = da[1:] * np.arange(1, 5)[:, None]
    assert np.abs(bz.evaluate(bz.derivative(c, 2), T) - horner_power(dda, T)).max() < 1e-10


# ------------------------------------------------------------------ roots (Eq. 4.3)
def bern_from_roots(rs, lead=1.0, shift=0.0):
    """Bernstein coefficients of lead * prod(t - r) + shift."""
    p = np.array([lead])
    for r in rs:
        p = np.convolve(p, [1.0, -r])             # highest power first
    p = p[::-1].copy()
    p[0] += shift
    return bz.power_to_bernstein(p[:, None])[:, 0]


@pytest.mark.parametrize("rs", [(0.2,), (0.1, 0.8), (0.05, 0.5, 0.95), (0.3, 0.31, 0.9),
                                (0.0, 0.5), (0.25, 1.0), (0.0, 0.4, 1.0), (-0.5, 0.6, 1.7)])
def test_roots_simple(rs):
    b = bern_from_roots(rs)
    r = bz.roots(b)
    want = sorted(x for x in rs if 0 <= x <= 1)
    got = r[np.isfinite(r)]
    assert len(got) == len(want)
    assert np.abs(got - want).max() < 1e-13


def test_roots_double_and_triple():
    r = bz.roots(bern_from_roots((0.4, 0.4)))
    assert np.isfinite(r).sum() == 1 and abs(r[0] - 0.4) < 1e-7
    r = bz.roots(bern_from_roots((0.4, 0.4, 0.8)))
    got = r[np.isfinite(r)]
    assert len(got) == 2 and abs(got[0] - 0.4) < 1e-7 and abs(got[1] - 0.8) < 1e-13
    r = bz.roots(bern_from_roots((0.5, 0.5, 0.5)))
    assert np.isfinite(r).sum() == 1 and abs(r[0] - 0.5) < 1e-5


def test_roots_tangency_to_level():
    # u(t) = 4 t (1 - t) touches the level 1 at t = 0.5 only; crosses 0.75 twice
    b = np.array([0.0, 2.0, 0.0])
    r = bz.roots(b, 1.0)
    assert np.isfinite(r).sum() == 1 and abs(r[0] - 0.5) < 1e-7
    r = bz.roots(b, 0.75)
    assert np.abs(r - [0.25, 0.75]).max() < 1e-14
    # level just above the maximum: no root
    assert np.isfinite(bz.roots(b, 1.0 + 1e-9)).sum() == 0


def test_roots_near_degenerate_leading_coefficient():
    # cubic with leading coefficient 1e-17 relative: effectively the quadratic (t-.3)(t-.6)
    for lead in (1e-17, -1e-12, 1e-8):
        p = np.array([0.18, -0.9, 1.0, lead])          # power form, low to high
        b = bz.power_to_bernstein(p[:, None])[:, 0]
        r = bz.roots(b)
        got = r[np.isfinite(r)]
        assert len(got) == 2
        # true roots of the cubic inside [0, 1]
        ref = np.roots(p[::-1])
        ref = np.sort(ref[np.abs(ref.imag) < 1e-12].real)
        ref = ref[(ref >= 0) & (ref <= 1)]
        assert np.abs(got - ref).max() < 1e-12


def test_roots_constant_and_batch_levels():
    assert np.isfinite(bz.roots([0.3, 0.3, 0.3, 0.3], 0.3)).sum() == 0   # lies on the line
    r = bz.roots(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 1.5, 3.0, 4.0]))
    assert r.shape == (4, 3)
    assert np.allclose(r[:3, 0], [0, 0.5, 1], atol=1e-14) and np.isnan(r[3]).all()
    assert np.isnan(r[:, 1:]).all()


def test_roots_random_against_numpy():
    b = RNG.uniform(-1, 1, size=(500, 4))
    r = bz.roots(b)
    for i in range(500):
        p = bz.bernstein_to_power(b[i][:, None])[:, 0]
        ref = np.roots(p[::-1])
        ref = np.sort(ref[np.abs(ref.imag) < 1e-9].real)
        ref = ref[(ref >= 1e-9) & (ref <= 1 - 1e-9)]
        got = r[i][np.isfinite(r[i])]
        assert len(got) == len(ref), (b[i], got, ref)
        if len(ref):
            assert np.abs(got - ref).max() < 1e-8
            fv = bz.evaluate(b[i][:, None], got)[:, 0]
            assert np.abs(fv).max() < 1e-14


def test_roots_rejects_degree_4():
    with pytest.raises(GeometryError, match="degree 1 to 3"):
        bz.roots(np.zeros(5))
    assert issubclass(GeometryError, TextArtError)


def test_coordinate_bounds_exact():
    c = RNG.normal(size=(20, 4, 2))
    bnd = bz.coordinate_bounds(c)
    dense = bz.evaluate(c, np.linspace(0, 1, 20001))
    assert np.all(bnd[:, 0] <= dense.min(axis=1) + 1e-15)
    assert np.all(bnd[:, 1] >= dense.max(axis=1) - 1e-15)
    assert np.abs(bnd[:, 0] - dense.min(axis=1)).max() < 1e-7
    assert np.abs(bnd[:, 1] - dense.max(axis=1)).max() < 1e-7
