"""core/merge.py: exact joining of surfaces that share a whole boundary."""
import numpy as np
import pytest

from textart_addon.core import models
from textart_addon.core.geometry.merge import merge_patches, merged_name
from textart_addon.core.geometry.surface import NurbsSurface

B3 = [0, 0, 0, 0, 1, 1, 1, 1]


def _check_maps(inputs, merged, mp, n=9):
    """Max point error / size and min normal agreement of every input against its merged image."""
    err, ndot = 0.0, 1.0
    for s, m in zip(merged, mp):
        for i, A, c in m:
            src = inputs[i]
            (u0, u1), (v0, v1) = src.domain
            u, v = np.meshgrid(np.linspace(u0, u1, n), np.linspace(v0, v1, n), indexing="ij")
            uu = A[0, 0] * u + A[0, 1] * v + c[0]
            vv = A[1, 0] * u + A[1, 1] * v + c[1]
            e = np.abs(src.evaluate(u, v) - s.evaluate(uu, vv)).max() / src.size
            err = max(err, e)
            a = src.normal(u[1:-1, 1:-1], v[1:-1, 1:-1])
            b = s.normal(uu[1:-1, 1:-1], vv[1:-1, 1:-1])
            ndot = min(ndot, float(np.einsum("...k,...k->...", a, b).min()))
    return err, ndot


def test_teapot_merges_exactly_into_five_surfaces():
    S = models.load("teapot")
    M, G, mp = merge_patches(S, maps=True)
    assert sorted(k for g in G for k in g) == list(range(32))
    names = [m.name for m in M]
    assert names == ["teapot.rim+body", "teapot.handle", "teapot.spout", "teapot.lid",
                     "teapot.bottom"], names
    assert [len(g) for g in G] == [12, 4, 4, 8, 4]
    err, ndot = _check_maps(S, M, mp)
    assert err <= 1e-12, err
    assert ndot > 1 - 1e-9, ndot
    body = M[0]
    # 4 patches around (u) x 3 rows (rim, two body rows) in v, C0 knots of multiplicity 3
    assert body.shape == (13, 10)
    assert body.domain == ((0.0, 4.0), (0.0, 3.0))
    for k in (1.0, 2.0, 3.0):
        assert np.count_nonzero(body.knots_u == k) == 3
    # a closed ring: the first and last control rows coincide (clamped, not periodic)
    np.testing.assert_allclose(body.points[0], body.points[-1], atol=1e-12)


def test_two_patches_every_quarter_turn_and_direction():
    """b joined after a along u and along v, with b given in each of its 4 turned forms."""
    rng = np.random.default_rng(3)
    Pa = rng.normal(size=(4, 5, 3))
    Pb = rng.normal(size=(4, 5, 3))
    Pb[0] = Pa[-1]                                   # shared row: a's u1 = b's u0
    kv = [0, 0, 0, 0, 0.4, 1, 1, 1, 1]
    a = NurbsSurface(Pa, B3, kv, 3, 3, name="a")
    for axis in (0, 1):
        for turns in range(4):
            bP = Pb.copy()
            ku_b, kv_b = np.array(B3, float), np.array(kv, float) * 2 + 5   # other v domain
            A, B = (a, None)
            if axis == 1:                            # the same pair transposed: join along v
                A = NurbsSurface(Pa.transpose(1, 0, 2), kv, B3, 3, 3, name="a")
                bP = bP.transpose(1, 0, 2)
                ku_b, kv_b = kv_b, ku_b
            for _ in range(turns):                   # S'(u, v) = S(v, -u): keeps orientation
                bP = bP.transpose(1, 0, 2)[::-1]
                ku_b, kv_b = -kv_b[::-1], ku_b
            B = NurbsSurface(bP, ku_b, kv_b, 3, 3, name="b")
            M, G, mp = merge_patches([A, B], maps=True)
            assert len(M) == 1 and sorted(G[0]) == [0, 1], (axis, turns)
            err, ndot = _check_maps([A, B], M, mp)
            assert err <= 1e-12 and ndot > 1 - 1e-9, (axis, turns, err, ndot)


def test_reversed_orientation_and_mismatches_do_not_merge():
    rng = np.random.default_rng(5)
    Pa = rng.normal(size=(4, 4, 3))
    Pb = rng.normal(size=(4, 4, 3))
    Pb[0] = Pa[-1]
    a = NurbsSurface(Pa, B3, B3, 3, 3)
    # b reversed in v only: its normals point the other way -> not merged
    flipped = NurbsSurface(Pb[:, ::-1], B3, B3, 3, 3)
    assert len(merge_patches([a, flipped])[0]) == 2
    # perturbed shared row (beyond tol) -> not merged; within tol -> merged
    Pc = Pb.copy()
    Pc[0, 2] += 1e-6
    assert len(merge_patches([a, NurbsSurface(Pc, B3, B3, 3, 3)])[0]) == 2
    assert len(merge_patches([a, NurbsSurface(Pc, B3, B3, 3, 3)], tol=1e-5)[0]) == 1
    # different v knots -> not merged
    kv = [0, 0, 0, 0, 0.5, 1, 1, 1, 1]
    Pd = rng.normal(size=(4, 5, 3))
    Pe = rng.normal(size=(4, 5, 3))
    Pe[0] = Pd[-1]
    kv2 = [0, 0, 0, 0, 0.3, 1, 1, 1, 1]
    assert len(merge_patches([NurbsSurface(Pd, B3, kv, 3, 3), NurbsSurface(Pe, B3, kv2, 3, 3)])[0]) == 2
    assert len(merge_patches([NurbsSurface(Pd, B3, kv, 3, 3), NurbsSurface(Pe, B3, kv, 3, 3)])[0]) == 1
    # random surfaces: nothing merges, outputs are the inputs
    R = [NurbsSurface(rng.normal(size=(4, 4, 3)), B3, B3, 3, 3) for _ in range(6)]
    M, G = merge_patches(R)
    assert G == [[i] for i in range(6)] and all(m is r for m, r in zip(M, R))


def test_poles_are_not_joined():
    """Two patches meeting only in a collapsed boundary (a pole) stay separate."""
    rng = np.random.default_rng(7)
    Pa = rng.normal(size=(4, 4, 3))
    Pb = rng.normal(size=(4, 4, 3))
    Pa[-1] = 0.0
    Pb[0] = 0.0
    assert len(merge_patches([NurbsSurface(Pa, B3, B3, 3, 3), NurbsSurface(Pb, B3, B3, 3, 3)])[0]) == 2


def test_rational_surfaces_merge_only_with_equal_weights():
    rng = np.random.default_rng(11)
    Pa = rng.normal(size=(3, 3, 3))
    Pb = rng.normal(size=(3, 3, 3))
    Pb[0] = Pa[-1]
    K2 = [0, 0, 0, 1, 1, 1]
    Wa = rng.uniform(0.5, 2.0, size=(3, 3))
    Wb = rng.uniform(0.5, 2.0, size=(3, 3))
    Wb[0] = Wa[-1]
    a = NurbsSurface(Pa, K2, K2, 2, 2, weights=Wa)
    b = NurbsSurface(Pb, K2, K2, 2, 2, weights=Wb)
    M, G, mp = merge_patches([a, b], maps=True)
    assert len(M) == 1 and M[0].is_rational
    err, ndot = _check_maps([a, b], M, mp)
    assert err <= 1e-12 and ndot > 1 - 1e-9
    Wc = Wb.copy()
    Wc[0, 1] *= 1.01
    assert len(merge_patches([a, NurbsSurface(Pb, K2, K2, 2, 2, weights=Wc)])[0]) == 2


def test_merged_names():
    assert merged_name(["teapot.body.0", "teapot.body.1"]) == "teapot.body"
    assert merged_name(["Teapot", "Teapot"]) == "Teapot"
    assert merged_name(["Teapot[0]", "Teapot[3]"]) == "Teapot"        # splines of one object
    assert merged_name(["A[0]", "B[1]"]) == "A[0]+B[1]"
    assert merged_name(["teapot.rim.0", "teapot.body.2"]) == "teapot.rim+body"
    assert merged_name(["p0", "p1"]) == "p0+p1"
