"""Cast shadows (issue 16): shadow-map accuracy against exact ray casts, the shading hook, ink in
the plane's shadow (both styles, rasterised), no self-shadowing acne, options and CLI flags."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from textart_addon.core.errors import InputError, TextArtError
from textart_addon.core.pipeline import build_scene, render
from textart_addon.core.scene import shading
from textart_addon.core.scene.lights import Light
from textart_addon.core.scene.shadow import (ShadowOptions, ShadowMap, ShadowCaster, cast_shadows,
                                             raycast_lit, light_cameras)
from textart_addon.core.scene.visibility import zbuffer
from textart_addon.core.writers.svg import write_svg

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
L45 = (-1.0, 1.0, np.sqrt(2.0))           # toward the light, 45 degrees above the horizon


def _samples(surfaces, n, seed=0):
    rng = np.random.default_rng(seed)
    P, N = [], []
    for s in surfaces:
        (u0, u1), (v0, v1) = s.domain
        u, v = rng.uniform(u0, u1, n), rng.uniform(v0, v1, n)
        P.append(s.evaluate(u, v))
        N.append(s.normal(u, v))
    return np.concatenate(P), np.concatenate(N)


def _exact_and_stable(surfaces, light, P, N, step):
    """Exact answers and which samples are away from shadow boundaries: the exact answer is
    the same after moving the sample ``step`` along its tangent plane in four directions."""
    a = np.where(np.abs(N[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(N, a)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(N, e1)
    Q = np.concatenate([P] + [P + step * e for e in (e1, -e1, e2, -e2)])
    r = raycast_lit(surfaces, light, Q).reshape(5, len(P))
    return r[0], np.all(r[1:] == r[0], axis=0)


@pytest.mark.parametrize("model,light,n", [("teapot", Light.directional((1, -1, 1.5)), 60),
                                           ("table", Light.directional((1, -1, 1.5)), 150),
                                           ("sphere_plane", Light.point((-2.0, 2.0, 5.0)), 1500)])
def test_shadow_map_agrees_with_exact_ray_casts(model, light, n):
    """>= 99 % agreement with exact ray casts toward the light on samples that face it
    (cos > 0.1: away from the attached-shadow terminator) and away from cast-shadow boundaries."""
    sc = build_scene(model=model)
    smap = ShadowMap(sc.surfaces, light, ShadowOptions(enabled=True, resolution=512))
    P, N = _samples(sc.surfaces, n)
    Ld = light.directions(P)
    N = N * np.sign(np.sum(N * Ld, axis=1))[:, None]      # the side facing the light
    face = np.sum(N * Ld, axis=1) > 0.1
    P, N = P[face], N[face]
    v = smap.views[0]
    px = float(np.max(max(v.sx, v.sy) / v.camera.mm_per_world(P)))
    ref, ok = _exact_and_stable(sc.surfaces, light, P, N, 3 * px)
    lit = smap.lit(P, N) > 0.5
    agree = np.mean(lit[ok] == ref[ok])
    assert ok.mean() > 0.8 and 0.05 < 1 - ref.mean() < 0.95      # both kinds of samples present
    assert agree >= 0.99, (model, agree, int(ok.sum()))


def test_light_cameras_kinds():
    sc = build_scene(model="sphere_plane")
    assert len(light_cameras(sc.surfaces, Light.directional((0, 0, 1)))) == 1
    assert light_cameras(sc.surfaces, Light.directional((0, 0, 1)))[0][0].is_ortho
    # a point light far above: one perspective map; inside the model's box: a cube of six
    far = light_cameras(sc.surfaces, Light.point((0, 0, 30)))
    assert len(far) == 1 and not far[0][0].is_ortho
    assert len(light_cameras(sc.surfaces, Light.point((0.0, 0.0, 0.3)))) == 6


def test_cube_map_shadow_under_the_ball():
    """A point light between the ball and the plane: the plane is lit, the ball's underside is
    lit, the plane beyond the ball (seen from the light) is not: every view of the cube used."""
    sc = build_scene(model="sphere_plane")
    light = Light.point((0.0, 0.0, 0.3))
    smap = ShadowMap(sc.surfaces, light, ShadowOptions(enabled=True, resolution=512))
    assert len(smap.views) == 6
    plane = np.array([[2.0, 0.5, 0.0], [-1.0, -3.0, 0.0], [0.3, 0.2, 0.0]])
    f = smap.lit(plane, np.tile([0, 0, 1.0], (3, 1)))
    assert np.all(f > 0.99)
    under = np.array([[0.0, 0.0, 0.5], [0.3, 0.0, 0.5 + 1 - np.sqrt(1 - 0.09)]])
    assert np.all(smap.lit(under, np.tile([0, 0, -1.0], (2, 1))) > 0.99)
    top = np.array([[0.0, 0.0, 2.5]])                   # the ball's top: the ball hides the light
    assert smap.lit(top, np.array([[0, 0, -1.0]]))[0] < 0.01


def test_shade_in_full_shadow_is_ambient_only():
    """Every light-using shader and shade_rgb: in shadow only the ambient term is left."""
    class Dark:
        def lit(self, light, P, N):
            return np.zeros(len(P))
    P = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.1]])
    N = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    V = np.array([0.0, -0.5, 1.0])
    lights = [Light.point((0.5, -0.5, 2.0)), Light.directional((0.3, 0.2, 1.0))]
    base = shading.ShadingParams(ambient=0.1, specular=0.4)
    for sh in ("cosine", "diffuse", "specular", "distance"):
        ls = lights[:1] if sh == "distance" else lights
        s = shading.shade(sh, P, N, V, ls, base.with_(shadows=Dark()))
        assert np.allclose(s, 0.1), sh
        s0 = shading.shade(sh, P, N, V, ls, base)
        assert np.all(s0 > 0.1 + 1e-3), sh
        rgb = shading.shade_rgb(sh, P, N, V, ls, base.with_(shadows=Dark(), ambient_color=(1, 0.5, 0.2)))
        assert np.allclose(rgb, 0.1 * np.array([1, 0.5, 0.2])), sh
    # silhouette has no light term: unchanged
    assert np.allclose(shading.shade("silhouette", P, N, V, lights, base.with_(shadows=Dark())),
                       shading.shade("silhouette", P, N, V, lights, base))

    class Half:
        def lit(self, light, P, N):
            return np.full(len(P), 0.5)
    s = shading.shade("diffuse", P, N, V, lights[1:], base.with_(shadows=Half()))
    s0 = shading.shade("diffuse", P, N, V, lights[1:], base)
    assert np.allclose(s - 0.1, 0.5 * (s0 - 0.1))


def _read_png_gray(path):
    """Gray (h, w) in 0..1 of an 8-bit PNG written by rsvg-convert (filters 0-4)."""
    import struct
    import zlib
    raw = open(path, "rb").read()
    pos, chunks = 8, []
    while pos < len(raw):
        ln = struct.unpack(">I", raw[pos:pos + 4])[0]
        tag, data = raw[pos + 4:pos + 8], raw[pos + 8:pos + 8 + ln]
        if tag == b"IHDR":
            w, h, _, ctype = struct.unpack(">IIBB", data[:10])
        elif tag == b"IDAT":
            chunks.append(data)
        pos += 12 + ln
    bpp = {2: 3, 6: 4, 0: 1, 4: 2}[ctype]
    stride = w * bpp
    buf = np.frombuffer(zlib.decompress(b"".join(chunks)), np.uint8).reshape(h, stride + 1)
    img = np.zeros((h, stride), np.int64)
    prev = np.zeros(stride, np.int64)
    for y in range(h):
        ft, line = buf[y, 0], buf[y, 1:].astype(np.int64)
        if ft == 0:
            out = line
        elif ft == 1:
            out = line.reshape(-1, bpp).cumsum(0).reshape(-1) & 255
        elif ft == 2:
            out = (line + prev) & 255
        else:
            Lr, Pv, O = line.tolist(), prev.tolist(), [0] * stride
            for x in range(stride):
                a = O[x - bpp] if x >= bpp else 0
                b = Pv[x]
                if ft == 3:
                    v = Lr[x] + ((a + b) >> 1)
                else:
                    c = Pv[x - bpp] if x >= bpp else 0
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    v = Lr[x] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))
                O[x] = v & 255
            out = np.array(O, np.int64)
        img[y] = out
        prev = out
    return img.reshape(h, w, bpp)[..., :min(3, bpp)].mean(-1) / 255.0


def _blur(img, sigma_px):
    H, W = img.shape
    fy = np.fft.fftfreq(H)[:, None]
    fx = np.fft.fftfreq(W)[None, :]
    g = np.exp(-2 * (np.pi * sigma_px) ** 2 * (fx ** 2 + fy ** 2))
    return np.real(np.fft.ifft2(np.fft.fft2(img) * g))


def _ink(drawing, tmp_path, name, dpi=50):
    svg, png = tmp_path / f"{name}.svg", tmp_path / f"{name}.png"
    write_svg(drawing, str(svg))
    subprocess.run(["rsvg-convert", "-b", "white", "-d", str(dpi), "-p", str(dpi), "-o", str(png),
                    str(svg)], check=True)
    return 1.0 - _read_png_gray(str(png))


def _mean_at(img, camera, P, dpi):
    """Mean of ``img`` over the raster pixels of world points ``P`` (page y up -> rows down)."""
    k = dpi / 25.4
    q = camera.project(P)
    H, W = img.shape
    c = np.clip((q[:, 0] * k).astype(int), 0, W - 1)
    r = np.clip(((camera.page_size[1] - q[:, 1]) * k).astype(int), 0, H - 1)
    return float(img[r, c].mean())


def _plane_regions(sc):
    """Visible plane points ``(shadow core, lit ring next to it)`` for the 45-degree light."""
    L = np.asarray(L45) / np.linalg.norm(L45)
    g = np.linspace(-3.6, 3.6, 240)
    X = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    P = np.c_[X, np.zeros(len(X))]
    c = np.array([0.0, 0.0, 1.5])
    d = P - c
    dist = np.linalg.norm(d - (d @ L)[:, None] * L[None], axis=1)     # to the shadow axis
    vis = zbuffer(sc.surfaces, sc.camera, resolution=600).visible(P)
    core = vis & (dist < 0.6)
    ring = vis & (dist > 1.35) & (dist < 2.1)
    # the ring part on the shadow's side of the ball (the lit plane "next to" the shadow)
    s = c - 1.5 / L[2] * L                              # shadow centre on the plane
    ring &= np.linalg.norm(P - s, axis=1) < 2.6
    return P[core], P[ring]


@pytest.mark.parametrize("style", ["hatch", "text"])
def test_plane_shadow_ink_density(style, tmp_path):
    """Sphere above a plane, light from above at 45 degrees: blurred ink in the ball's shadow on
    the plane >= 2x the lit plane next to it with shadows, equal within 10 % without."""
    sc = build_scene(model="sphere_plane", light=L45)
    core, ring = _plane_regions(sc)
    assert len(core) > 200 and len(ring) > 200
    dpi = 50
    kw = dict(density=0.004) if style == "hatch" else dict(lines=60)
    ratios = {}
    for on in (False, True):
        opts = dict(kw)
        if on:
            opts["shadows"] = cast_shadows(sc, ShadowOptions(enabled=True))
        d, _ = render(sc, style, **opts)
        ink = _blur(_ink(d, tmp_path, f"{style}{on}", dpi), sigma_px=3.0 * dpi / 25.4)
        ratios[on] = _mean_at(ink, sc.camera, core, dpi) / _mean_at(ink, sc.camera, ring, dpi)
    assert ratios[True] >= 2.0, ratios
    assert abs(ratios[False] - 1.0) <= 0.10, ratios


@pytest.mark.parametrize("style", ["hatch", "text"])
def test_no_acne_on_a_lone_lit_sphere(style, tmp_path):
    """--shadows changes the blurred ink of the lit hemisphere of a lone sphere by <= 2 %."""
    sc = build_scene(model="sphere")
    S = sc.surfaces[0]
    u, v = np.meshgrid(np.linspace(0, 1, 200), np.linspace(0, 1, 200))
    P = S.evaluate(u.ravel(), v.ravel())
    N = S.normal(u.ravel(), v.ravel())
    N *= np.sign(np.sum(N * P, axis=1))[:, None]                    # outward
    L = np.asarray(sc.lights[0].direction)
    vis = zbuffer(sc.surfaces, sc.camera, resolution=600).visible(P)
    P = P[vis & (N @ L > 0.0)]
    dpi = 50
    kw = dict(density=0.004) if style == "hatch" else dict(lines=40)
    inks = []
    for on in (False, True):
        opts = dict(kw)
        if on:
            opts["shadows"] = cast_shadows(sc, ShadowOptions(enabled=True))
        d, _ = render(sc, style, **opts)
        inks.append(_blur(_ink(d, tmp_path, f"{style}{on}", dpi), sigma_px=2.0 * dpi / 25.4))
    a, b = (_mean_at(i, sc.camera, P, dpi) for i in inks)
    assert a > 0.01
    assert abs(b - a) / a <= 0.02, (a, b)


def test_soft_shadow_boundary_is_graded():
    """softness > 0 spreads the shadow edge over a penumbra of about 2 x softness x size; a hard
    map still filters over about one texel."""
    sc = build_scene(model="sphere_plane")
    light = Light.directional(L45)
    L = np.asarray(L45) / np.linalg.norm(L45)
    # a line on the plane across the shadow edge, through the shadow centre
    s = np.array([0.0, 0.0, 1.5]) - 1.5 / L[2] * L
    e = np.array([L[0], L[1], 0.0]) / np.hypot(L[0], L[1])
    t = np.linspace(-3.5, 3.5, 1401)
    P = s[None] + t[:, None] * e[None]
    P = P[np.all(np.abs(P[:, :2]) < 3.9, axis=1)]
    Nz = np.tile([0, 0, 1.0], (len(P), 1))
    exact = raycast_lit(sc.surfaces, light, P)
    hard = ShadowMap(sc.surfaces, light, ShadowOptions(enabled=True, resolution=512)).lit(P, Nz)
    soft = ShadowMap(sc.surfaces, light, ShadowOptions(enabled=True, resolution=512,
                                                        softness=0.02, samples=16)).lit(P, Nz)
    size = ShadowMap(sc.surfaces, light).size
    step = np.linalg.norm(P[1] - P[0])
    partial = lambda f: np.sum((f > 0.02) & (f < 0.98)) * step / 2     # per edge (two edges)
    assert partial(hard) < 0.05 * size / 10
    # PCF disc of radius r = 0.02 size in the light's plane: on the plane (light 45 degrees up)
    # the edge is graded over about 2 r / sin 45
    width = 2 * 0.02 * size / np.sin(np.radians(45))
    assert 0.6 * width < partial(soft) < 1.3 * width, (partial(soft), width)
    assert np.mean((soft > 0.5) == exact) > 0.97
    # monotone-ish: the soft profile has no ragged reversals beyond the sampling noise
    assert np.sum(np.abs(np.diff(soft)) > 0.2) == 0


def test_shadow_options_validation():
    for bad in (dict(resolution=8), dict(softness=-0.1), dict(softness=0.5), dict(bias=-1),
                dict(samples=0), dict(resolution="x")):
        with pytest.raises(InputError):
            ShadowOptions(**bad)
    assert cast_shadows([], None) is None
    assert cast_shadows([], ShadowOptions(enabled=False)) is None
    with pytest.raises(TextArtError):
        cast_shadows([], True)
    with pytest.raises(InputError):
        cast_shadows(build_scene(model="sphere"), "yes")


def _cli(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "textart_batch.py"), *args],
                          capture_output=True, text=True, env=env, cwd=cwd)


def test_cli_shadows_flag(tmp_path):
    out = tmp_path / "s.svg"
    st = tmp_path / "s.json"
    r = _cli("--model", "sphere_plane", "--style", "hatch", "--light", *map(str, L45), "--shadows",
             "--shadow-softness", "0.01", "--svg", str(out), "--stats", str(st))
    assert r.returncode == 0, r.stderr
    on = json.loads(st.read_text())
    r = _cli("--model", "sphere_plane", "--style", "hatch", "--light", *map(str, L45),
             "--svg", str(out), "--stats", str(st))
    off = json.loads(st.read_text())
    assert on["curves"] > 1.1 * off["curves"]          # denser hatching in the shadow
    assert on["shadows"]["maps"] == 1 and "shadows" not in off
    r = _cli("--model", "sphere", "--shadows", "--shadow-softness", "3", "--svg", str(tmp_path / "x.svg"))
    assert r.returncode == 2 and not (tmp_path / "x.svg").exists()
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("textart: error:") and "softness" in lines[0]


def test_mesh_surfaces_cast_and_receive_without_acne():
    """Meshes (UV islands) work as occluders and receivers: the lit side of the built-in UV
    sphere mesh sees no self-shadow (lit fraction ~1 where cos > 0.2, smooth corner normals),
    the far side is in its own shadow, and Suzanne renders with shadows in both styles."""
    from textart_addon.core import models
    surfs = models.load("uvsphere")
    light = Light.directional((1, -1, 1.5))
    smap = ShadowMap(surfs, light, ShadowOptions(enabled=True))
    P, N = [], []
    for s in surfs:
        (u0, u1), (v0, v1) = s.domain
        rng = np.random.default_rng(1)
        u, v = rng.uniform(u0, u1, 4000), rng.uniform(v0, v1, 4000)
        ok = s.inside(u, v)
        P.append(s.evaluate(u[ok], v[ok]))
        N.append(s.normal(u[ok], v[ok]))
    P, N = np.concatenate(P), np.concatenate(N)
    L = np.asarray(light.direction)
    N = N * np.sign(np.sum(N * (P - P.mean(0)), axis=1))[:, None]         # outward
    lit = smap.lit(P, N)
    front, back = N @ L > 0.2, N @ L < -0.2
    assert front.sum() > 500 and np.mean(lit[front] > 0.99) > 0.999
    assert np.mean(lit[back] < 0.01) > 0.99          # (normals facing away: behind the sphere)
    sc = build_scene(model="suzanne", light=(1, -1, 0.6))
    for style, kw in (("hatch", dict(density=0.006)), ("text", dict(lines=20))):
        d0, _ = render(sc, style, **kw)
        d1, _ = render(sc, style, shadows=cast_shadows(sc, True), **kw)
        assert len(d1) > 0 and len(d0) > 0


def test_hatch_point_field_shader_gets_the_shadow_of_its_light():
    """The hatching's trivariate 'point' shader (Fig. 13, distance^4) is darkened where its own
    point light is hidden: full ink tone on the ball's underside, unchanged on its top.""" 
    from textart_addon.core.options import HatchOptions
    from textart_addon.core.styles.hatch.render import delta_function
    sc = build_scene(model="sphere_plane")
    P = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 2.5]])          # the ball's bottom / top
    N = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    tones = []
    for sh in (None, cast_shadows(sc, True)):
        o = HatchOptions.from_kwargs(shader="point", point_light=(0.0, 0.0, 4.0), point_gamma=0.5,
                                     shadows=sh)
        _, tone = delta_function(sc, o)
        tones.append(tone(P, N, None))
    assert tones[0][0] < 0.5 and tones[1][0] == pytest.approx(1.0)
    assert tones[1][1] == pytest.approx(tones[0][1])
