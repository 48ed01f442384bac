"""Built-in models and exact surface constructors (textart_addon.core.models)."""
import math

import numpy as np
import pytest

from textart_addon.core import NurbsSurface
from textart_addon.core.errors import GeometryError, InputError
from textart_addon.core import models
from textart_addon.core.models import constructors as C
from textart_addon.core.models.constructors import Curve, _elevate, _insert

ALL = ["cones", "glass", "pawn", "sphere", "sphere_plane", "table", "teapot", "torus"]
MESHES = ["suzanne", "uvsphere"]          # triangle meshes with a UV map (tests/core/test_mesh.py)


def grid(s, n=41, margin=0.0):
    (u0, u1), (v0, v1) = s.domain
    du, dv = margin * (u1 - u0), margin * (v1 - v0)
    return np.meshgrid(np.linspace(u0 + du, u1 - du, n), np.linspace(v0 + dv, v1 - dv, n),
                       indexing="ij")


# ------------------------------------------------------------------------ load / names
def test_names_and_unknown_model():
    assert models.names() == sorted(ALL + MESHES)
    with pytest.raises(InputError) as e:
        models.load("kettle")
    msg = str(e.value)
    assert "kettle" in msg and all(n in msg for n in ALL)


def test_load_returns_fresh_objects():
    a = models.load("teapot")
    a[0].points[:] = 99.0
    b = models.load("teapot")
    assert b[0].points.max() < 4.0
    assert a[0] is not b[0]


@pytest.mark.parametrize("name", ALL)
def test_every_model_finite_named_on_floor(name):
    surfs = models.load(name)
    assert len(surfs) >= 1
    zmin = np.inf
    for s in surfs:
        assert isinstance(s, NurbsSurface)
        assert isinstance(s.name, str) and s.name.startswith(name)
        (u0, u1), (v0, v1) = s.domain
        assert u1 > u0 and v1 > v0
        U, V = grid(s, 25)
        P = s.evaluate(U, V)
        N = s.normal(U, V)
        assert np.all(np.isfinite(P)) and np.all(np.isfinite(N))
        assert np.allclose(np.linalg.norm(N, axis=-1), 1.0, atol=1e-9)
        zmin = min(zmin, s.bbox()[0, 2])
    if name not in ("sphere",):            # the sphere is centred (unit radius about the origin)
        assert abs(zmin) < 1e-9
    assert len({s.name for s in surfs}) == len(surfs)


def test_patch_counts():
    counts = {n: len(models.load(n)) for n in ALL}
    assert counts == {"teapot": 32, "sphere": 1, "torus": 1, "pawn": 1, "glass": 1,
                      "cones": 10, "table": 10, "sphere_plane": 2}


# ------------------------------------------------------------------------ teapot
def test_teapot_patches_and_bbox():
    surfs = models.load("teapot")
    assert len(surfs) == 32
    for s in surfs:
        assert (s.degree_u, s.degree_v) == (3, 3) and s.shape == (4, 4) and not s.is_rational
        assert np.array_equal(s.knots_u, [0, 0, 0, 0, 1, 1, 1, 1])
        assert np.array_equal(s.knots_v, [0, 0, 0, 0, 1, 1, 1, 1])
    lo = np.min([s.bbox(65)[0] for s in surfs], axis=0)
    hi = np.max([s.bbox(65)[1] for s in surfs], axis=0)
    assert np.allclose(lo, [-3.0, -2.0, 0.0], atol=1e-3)
    assert np.allclose(hi, [3.434, 2.0, 3.15], atol=1e-3)


def _teapot_outward_fraction(s):
    """Fraction of samples whose normal points away from the local interior of the material."""
    group = s.name.split(".")[1]
    U, V = grid(s, 15, margin=0.02)
    S = s.evaluate(U, V)
    N = s.normal(U, V)
    if group in ("body", "lid"):
        c = S * np.array([0.0, 0.0, 1.0])              # nearest axis point
    elif group == "bottom":
        c = np.array([0.0, 0.0, 1.0])                  # centre of the pot
    elif group in ("handle", "spout") and not (group == "spout" and s.name[-1] in "23"):
        # u runs around the tube from y = 0 to y = 0: the chord midpoint is on the tube axis
        c = 0.5 * (s.evaluate(np.zeros_like(U), V) + s.evaluate(np.ones_like(U), V))
    else:
        # rim and spout tip curl over a lip: the centroid of the lip's cross-section
        c = S.mean(axis=1, keepdims=True)
    d = np.einsum("...i,...i", N, S - c)
    return float(np.mean(d > 0))


def test_teapot_normals_point_outward_on_every_patch():
    for s in models.load("teapot"):
        frac = _teapot_outward_fraction(s)
        assert frac > 0.9, (s.name, frac)


def test_teapot_bottom_points_down_and_lid_up():
    surfs = {s.name: s for s in models.load("teapot")}
    for k in range(4):
        assert surfs[f"teapot.bottom.{k}"].normal(0.5, 0.5)[2] < -0.9
        assert surfs[f"teapot.lid.{k}"].normal(0.5, 0.95)[2] > 0.9        # top of the knob
        assert surfs[f"teapot.lid.{k}"].normal(0.5, 1.0)[2] > 0.99        # its pole
        assert surfs[f"teapot.lid.{k + 4}"].normal(0.5, 0.5)[2] > 0.3     # the lid's dome
        assert surfs[f"teapot.rim.{k}"].normal(0.5, 0.5)[2] > 0.9      # top of the lip


def test_teapot_body_u_counterclockwise_v_up():
    s = models.load("teapot")[4]                                     # upper body, first quarter
    d = s.derivatives(0.5, 0.5)
    S = d["S"]
    assert np.cross(S * [1, 1, 0], d["Su"])[2] > 0                   # CCW seen from +z
    assert d["Sv"][2] > 0                                           # v goes up


# ------------------------------------------------------------------------ sphere / torus
def test_sphere_is_exact():
    (s,) = models.load("sphere")
    assert s.is_rational and (s.degree_u, s.degree_v) == (2, 2)
    U, V = grid(s, 101)
    P = s.evaluate(U, V)
    assert np.max(np.abs(np.linalg.norm(P, axis=-1) - 1.0)) < 1e-12
    N = s.normal(U, V)
    assert np.max(np.abs(N - P / np.linalg.norm(P, axis=-1)[..., None])) < 1e-6   # outward (poles: limit)
    assert np.allclose(s.evaluate(0.3, 0.0), [0, 0, -1], atol=1e-15)
    assert np.allclose(s.evaluate(0.3, 1.0), [0, 0, 1], atol=1e-15)


def test_torus_is_exact_and_outward():
    (s,) = models.load("torus")
    R, r = 1.0, 0.35
    U, V = grid(s, 101)
    P = s.evaluate(U, V) - [0, 0, r]
    rho = np.hypot(P[..., 0], P[..., 1])
    dist = np.hypot(rho - R, P[..., 2])                 # distance to the tube's centre circle
    assert np.max(np.abs(dist - r)) < 1e-12
    N = s.normal(U, V)
    centre = np.stack([P[..., 0] * R / rho, P[..., 1] * R / rho, np.zeros_like(rho)], axis=-1)
    assert np.min(np.einsum("...i,...i", N, P - centre)) > 0.999 * r
    assert np.allclose(s.bbox(65), [[-1.35, -1.35, 0.0], [1.35, 1.35, 0.7]], atol=1e-9)


# ------------------------------------------------------------------------ revolution profiles
def _profiles():
    return {"sphere": models.sphere_profile(), "torus": models.torus_profile(),
            "pawn": models.pawn_profile(), "glass": models.glass_profile()}


@pytest.mark.parametrize("which", ["sphere", "torus", "pawn", "glass"])
def test_revolution_matches_rotated_profile(which):
    prof = _profiles()[which]
    s = C.revolve(prof)
    v = np.linspace(*prof.domain, 37)
    rz = prof.evaluate(v)
    for u in np.linspace(0.0, 1.0, 29):
        P = s.evaluate(np.full_like(v, u), v)
        theta = np.arctan2(P[:, 1], P[:, 0])
        rho = np.hypot(P[:, 0], P[:, 1])
        assert np.allclose(rho, rz[:, 0], atol=1e-12)
        assert np.allclose(P[:, 2], rz[:, 1], atol=1e-12)
        on = rz[:, 0] > 1e-9
        # the angle is the same along the whole profile (the meridian is planar)
        ref = np.arctan2(P[on, 1], P[on, 0])[0]
        assert np.allclose(np.cos(theta[on] - ref), 1.0, atol=1e-12)
    # pointwise against rotating profile points with cos/sin at the circle's exact angles
    for u, ang in ((0.0, 0.0), (0.25, 0.5 * math.pi), (0.5, math.pi), (0.75, 1.5 * math.pi),
                   (0.125, 0.25 * math.pi)):
        P = s.evaluate(np.full_like(v, u), v)
        Q = np.stack([rz[:, 0] * math.cos(ang), rz[:, 0] * math.sin(ang), rz[:, 1]], axis=1)
        assert np.allclose(P, Q, atol=1e-12)


def test_revolve_partial_sweep():
    prof = Curve([(1.0, 0.0), (2.0, 1.0)], [0, 0, 1, 1], 1)
    for angle, nctl in ((math.pi / 3, 3), (math.pi, 5), (1.5 * math.pi, 7), (2.0, 5)):
        s = C.revolve(prof, angle=angle, start=0.2)
        assert s.shape == (nctl, 2)
        U, V = grid(s, 31)
        P = s.evaluate(U, V)
        rho = np.hypot(P[..., 0], P[..., 1])
        assert np.allclose(rho, 1.0 + V, atol=1e-12)
        th0 = math.atan2(*s.evaluate(0.0, 0.5)[[1, 0]])
        th1 = math.atan2(*s.evaluate(1.0, 0.5)[[1, 0]])
        assert abs(th0 - 0.2) < 1e-12
        assert abs(math.remainder(th1 - 0.2 - angle, 2 * math.pi)) < 1e-12
        th = np.unwrap(np.arctan2(P[:, 0, 1], P[:, 0, 0]))
        assert np.all(np.diff(th) > 0)                              # monotone CCW sweep


def test_revolve_rejects_bad_profiles():
    with pytest.raises(GeometryError):
        C.revolve(Curve([(-0.1, 0.0), (1.0, 1.0)], [0, 0, 1, 1], 1))
    with pytest.raises(GeometryError):
        C.revolve(Curve([(1.0, 0.5, 0.0), (1.0, 0.0, 1.0)], [0, 0, 1, 1], 1))
    with pytest.raises(GeometryError):
        C.revolve(Curve([(1.0, 0.0), (1.0, 1.0)], [0, 0, 1, 1], 1), angle=7.0)


def _segments_cross(P):
    """True if the open polyline P (n, 2) intersects itself (non-adjacent segments)."""
    A, B = P[:-1], P[1:]
    n = len(A)
    d = B - A
    for i in range(n - 2):
        j = np.arange(i + 2, n)
        if i == 0 and np.allclose(P[0], P[-1]):
            j = j[j != n - 1]
        e = A[j] - A[i]
        den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
        ok = np.abs(den) > 1e-300
        t = (e[:, 0] * d[j, 1] - e[:, 1] * d[j, 0]) / np.where(ok, den, 1)
        s = (e[:, 0] * d[i, 1] - e[:, 1] * d[i, 0]) / np.where(ok, den, 1)
        if np.any(ok & (t > 0) & (t < 1) & (s > 0) & (s < 1)):
            return True
    return False


def _all_profiles():
    out = dict(_profiles())
    for key in ("_TABLE_TOP", "_PEDESTAL", "_PLATE"):
        out[key] = models._cubic(getattr(models, key))
    return out


@pytest.mark.parametrize("which", ["pawn", "glass", "torus", "_TABLE_TOP", "_PEDESTAL", "_PLATE"])
def test_profiles_are_simple_and_off_axis(which):
    prof = _all_profiles()[which]
    t = np.linspace(*prof.domain, 4001)
    P = prof.evaluate(t)
    assert not _segments_cross(P)
    inner = P[1:-1, 0] if which != "torus" else P[:, 0]
    assert inner.min() > 1e-4                               # touches the axis only at its ends
    assert np.all(prof.points[:, 0] >= 0)
    speed = np.linalg.norm(np.diff(P, axis=0), axis=1)
    assert speed.max() / speed.mean() < 3.5                # no wild parameter speed for text


def test_glass_wall_is_thin_and_closed_at_both_ends():
    prof = models.glass_profile()
    a, b = prof.evaluate(np.array(prof.domain))
    assert a[0] == 0.0 and b[0] == 0.0 and a[1] == 0.0        # on the axis: closed solid
    assert 0.9 < b[1] < 1.1                                  # inner bowl bottom
    (s,) = models.load("glass")
    box = s.bbox(129)
    assert np.allclose(box[1, 2], 2.0, atol=0.01) and box[0, 2] == 0.0
    assert 0.5 < box[1, 0] < 0.65


def test_pawn_shape():
    (s,) = models.load("pawn")
    box = s.bbox(129)
    assert abs(box[1, 2] - 2.0) < 1e-9 and abs(box[0, 2]) < 1e-12
    assert 0.6 < box[1, 0] < 0.75
    prof = models.pawn_profile()
    P = prof.evaluate(np.linspace(0, 1, 2001))
    head = P[P[:, 1] > 1.45]
    neck = P[(P[:, 1] > 1.26) & (P[:, 1] < 1.4)]
    assert head[:, 0].max() > 0.3 and neck[:, 0].min() < 0.2     # ball head over a neck
    # normals point outward on the side: away from the axis at mid height of the body
    d = s.derivatives(0.1, 0.55)
    n = s.normal(0.1, 0.55)
    assert np.dot(n, d["S"] * [1, 1, 0]) > 0


# ------------------------------------------------------------------------ scenes
def test_cones_on_ground_without_overlap():
    surfs = models.load("cones")
    ground, cones = surfs[0], surfs[1:]
    assert 6 <= len(cones) <= 9
    assert np.allclose(ground.bbox(), [[-5, -5, 0], [5, 5, 0]])
    assert ground.normal(0.5, 0.5)[2] == pytest.approx(1.0)
    bases = []
    for c in cones:
        box = c.bbox(65)
        centre = 0.5 * (box[0] + box[1])
        r = 0.5 * (box[1, 0] - box[0, 0])
        assert abs(box[0, 2]) < 1e-12 and box[1, 2] > 1.0
        assert np.all(box[0, :2] > -5) and np.all(box[1, :2] < 5)
        apex = c.evaluate(0.3, 1.0)
        assert np.allclose(apex[:2], centre[:2], atol=1e-12)
        bases.append((centre[0], centre[1], r))
        n = c.normal(0.2, 0.5)
        S = c.evaluate(0.2, 0.5)
        assert np.dot(n[:2], S[:2] - centre[:2]) > 0 and n[2] > 0
    heights = [c.bbox()[1, 2] for c in cones]
    assert max(heights) - min(heights) > 1.0
    for i in range(len(bases)):
        for j in range(i):
            (x1, y1, r1), (x2, y2, r2) = bases[i], bases[j]
            assert math.hypot(x1 - x2, y1 - y2) > r1 + r2


def test_table_scene_layout():
    surfs = {s.name: s for s in models.load("table")}
    top = surfs["table.top"].bbox(129)
    assert np.allclose(top[1, 2], models.TABLE_HEIGHT, atol=1e-9)
    R = top[1, 0]
    assert 0.55 < R < 0.65
    ped = surfs["table.pedestal"].bbox(129)
    assert abs(ped[0, 2]) < 1e-12 and ped[1, 2] <= top[0, 2] + 1e-9
    items = []
    for k in range(4):
        for kind in ("plate", "glass"):
            b = surfs[f"table.{kind}.{k}"].bbox(129)
            assert abs(b[0, 2] - models.TABLE_HEIGHT) < 1e-9        # standing on the top
            c = 0.5 * (b[0, :2] + b[1, :2])
            rad = 0.5 * (b[1, 0] - b[0, 0])
            assert np.hypot(*c) + rad < R                          # on the table
            items.append((c, rad))
    for i in range(len(items)):
        for j in range(i):
            assert np.linalg.norm(items[i][0] - items[j][0]) > items[i][1] + items[j][1]
    g = surfs["table.glass.0"].bbox(129)
    assert 0.15 < g[1, 2] - g[0, 2] < 0.25                         # ~18 cm wine glass


# ------------------------------------------------------------------------ constructors
def test_extrude():
    c = Curve([(0, 0), (1, 2), (3, 1)], [0, 0, 0, 1, 1, 1], 2, [1, 0.5, 1])
    s = C.extrude(c, (0, 0, 2), name="ex")
    assert s.name == "ex" and s.degree_v == 1
    t = np.linspace(0, 1, 11)
    base = c.evaluate(t)
    for v in (0.0, 0.3, 1.0):
        P = s.evaluate(t, np.full_like(t, v))
        assert np.allclose(P[:, :2], base, atol=1e-14) and np.allclose(P[:, 2], 2 * v)
    with pytest.raises(GeometryError):
        C.extrude(c, (0, 0, 0))


def test_elevate_and_insert_are_exact():
    rng = np.random.default_rng(3)
    H = np.concatenate([rng.normal(size=(7, 3)), rng.uniform(0.5, 2, size=(7, 1))], axis=1)
    K = np.array([0, 0, 0, 0.2, 0.5, 0.5, 0.8, 1, 1, 1.0])
    c = Curve.from_homogeneous(H, K, 2)
    t = np.linspace(0, 1, 201)
    H2, K2, p2 = _elevate(H, K, 2, 2)
    assert p2 == 4 and len(H2) == len(K2) - 5
    assert np.array_equal(np.unique(K2, return_counts=True)[1], [5, 3, 4, 3, 5])
    assert np.allclose(Curve.from_homogeneous(H2, K2, 4).evaluate(t), c.evaluate(t), atol=1e-12)
    H3, K3 = _insert(H, K, 2, [0.1, 0.3, 0.65, 0.65])
    assert len(H3) == 11 and np.array_equal(K3, np.sort(np.concatenate([K, [0.1, 0.3, 0.65, 0.65]])))
    assert np.allclose(Curve.from_homogeneous(H3, K3, 2).evaluate(t), c.evaluate(t), atol=1e-13)
    with pytest.raises(GeometryError):
        _insert(H, K, 2, [0.5])            # multiplicity would exceed the degree
    with pytest.raises(GeometryError):
        _insert(H, K, 2, [1.0])


def test_ruled_between_incompatible_curves():
    # a rational quarter circle (degree 2) and a cubic with an interior knot, different domains
    a = Curve([(1, 0, 0), (1, 1, 0), (0, 1, 0)], [0, 0, 0, 1, 1, 1], 2, [1, math.sqrt(0.5), 1])
    b = Curve([(2, 0, 1), (2.5, 1, 1), (1.5, 2, 1), (0.5, 2.5, 1), (0, 2, 1)],
              [3, 3, 3, 3, 4, 5, 5, 5, 5], 3)
    s = C.ruled(a, b, name="r")
    assert (s.degree_u, s.degree_v) == (3, 1)
    t = np.linspace(0, 1, 51)
    A = a.evaluate(t)
    B = b.evaluate(3 + 2 * t)
    assert np.allclose(s.evaluate(t, np.zeros_like(t)), A, atol=1e-12)
    assert np.allclose(s.evaluate(t, np.ones_like(t)), B, atol=1e-12)
    assert np.allclose(np.linalg.norm(s.evaluate(t, 0 * t)[:, :2], axis=1), 1.0, atol=1e-12)
    # polynomial curves: the ruled surface is the straight blend
    b2 = Curve([(0, 0, 2), (1, 0, 3), (2, 0, 2)], [0, 0, 0, 1, 1, 1], 2)
    a2 = Curve([(0, 0, 0), (2, 0, 0)], [0, 0, 1, 1], 1)
    s2 = C.ruled(a2, b2)
    for v in (0.25, 0.5):
        assert np.allclose(s2.evaluate(t, np.full_like(t, v)),
                           (1 - v) * a2.evaluate(t) + v * b2.evaluate(t), atol=1e-12)


def test_plane_patches():
    for deg in (1, 3):
        p = C.plane((1, 2, 3), (4, 0, 0), (0, 2, 0), degree=deg, name="pl")
        assert p.shape == (deg + 1, deg + 1)
        assert np.allclose(p.evaluate(0.25, 0.75), [2.0, 3.5, 3.0], atol=1e-14)
        d = p.derivatives(0.3, 0.6)
        assert np.allclose(d["Su"], [4, 0, 0]) and np.allclose(d["Sv"], [0, 2, 0])
        assert np.allclose(p.normal(0.1, 0.9), [0, 0, 1])
    with pytest.raises(GeometryError):
        C.plane(edge_u=(1, 0, 0), edge_v=(2, 0, 0))


def test_transform_keeps_exactness_and_orientation():
    (s,) = models.load("sphere")
    M = C.translation((1, 2, 3)) @ C.rotation((1, 1, 0), 0.7) @ C.scaling(2.0)
    t = C.transform(s, M, name="big")
    assert t.name == "big" and s.name == "sphere"
    U, V = grid(t, 31)
    P = t.evaluate(U, V)
    assert np.max(np.abs(np.linalg.norm(P - [1, 2, 3], axis=-1) - 2.0)) < 1e-12
    N = t.normal(U, V)
    assert np.min(np.einsum("...i,...i", N, P - [1, 2, 3])) > 0
    m = C.transform(s, C.scaling((-1, 1, 1)))                       # mirror: u reversed
    P = m.evaluate(U, V)
    assert np.max(np.abs(np.linalg.norm(P, axis=-1) - 1.0)) < 1e-12
    assert np.min(np.einsum("...i,...i", m.normal(U, V), P)) > 0
    R = C.rotation((0, 0, 1), math.pi / 2)
    assert np.allclose(R[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    with pytest.raises(GeometryError):
        C.rotation((0, 0, 0), 1.0)


def test_teapot_surfaces_are_the_constructors():
    """load('teapot'): every attribute equals a constructor-built surface's, and no array is
    shared between surfaces."""
    from textart_addon.core.geometry.surface import NurbsSurface
    S = models.load("teapot")
    nets = models.teapot_patches()
    assert len(S) == 32
    ids = set()
    for s, net in zip(S, nets):
        r = NurbsSurface(net, [0, 0, 0, 0, 1, 1, 1, 1], [0, 0, 0, 0, 1, 1, 1, 1], 3, 3, name=s.name)
        assert type(s) is NurbsSurface and set(vars(s)) == set(vars(r))
        for k, b in vars(r).items():
            a = getattr(s, k)
            if isinstance(b, np.ndarray):
                assert a.dtype == b.dtype and np.array_equal(a, b), k
                ids.add(id(a))
            else:
                assert a == b, k
    assert len(ids) == 32 * 4                        # points, weights, knots_u, knots_v each own
    S[1].knots_u[:] = 0.5
    assert S[0].knots_u[0] == 0 and S[2].knots_u[0] == 0
