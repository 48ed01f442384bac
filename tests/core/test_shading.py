"""Shaders of paper 000 (Eqs. 4.6–4.9) and paper 001 (Eqs. 1, 2, 4) on analytic configurations."""
from types import SimpleNamespace

import numpy as np
import pytest

from textart_addon.core.errors import InputError, RenderError
from textart_addon.core.scene.shading import ShadingParams, shade, shade_rgb


def sun(d):
    d = np.asarray(d, float)
    return SimpleNamespace(kind="directional", direction=d / np.linalg.norm(d), color=(1, 1, 1), energy=1.0)


def hemisphere(n=2000, seed=0):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    p[:, 2] = np.abs(p[:, 2])
    return p


def test_cosine_is_lambert_plus_ambient_without_specular():
    P = hemisphere()
    V = np.array([0, 0, 1.0])
    prm = ShadingParams(ambient=0.1, diffuse=0.8, specular=0.0)
    I = shade("cosine", P, P, V, [sun((0, 0, 1))], prm)
    assert np.abs(I - (0.1 + 0.8 * P[:, 2])).max() < 1e-12


def test_cosine_specular_peaks_at_mirror_direction():
    P = hemisphere(20000)
    L = np.array([1.0, 0, 1.0]) / np.sqrt(2)
    V = np.array([0, 0, 1.0])
    prm = ShadingParams(ambient=0, diffuse=0, specular=1.0, shininess=50, clip=False)
    I = shade("cosine", P, P, V, [sun(L)], prm)
    best = P[np.argmax(I)]
    half = (L + V) / np.linalg.norm(L + V)          # the normal reflecting L into V
    assert np.degrees(np.arccos(np.clip(best @ half, -1, 1))) < 3.0
    assert I.max() > 0.95


def test_silhouette_shader_is_one_minus_cos_power():
    P = hemisphere()
    V = np.array([0, 0, 1.0])
    I = shade("silhouette", P, P, V, [], ShadingParams(gamma=3.0))
    assert np.abs(I - (1 - P[:, 2] ** 3)).max() < 1e-12


def test_distance_shader_decays_with_distance():
    P = np.array([[0, 0, 1.0], [0, 0, 2.0], [0, 0, 4.0]])
    N = np.tile([0, 0, 1.0], (3, 1))
    light = SimpleNamespace(kind="point", position=(0, 0, 5.0), color=(1, 1, 1), energy=1.0)
    I = shade("distance", P, N, np.array([0, 0, 1.0]), [light],
              ShadingParams(ambient=0, diffuse=1, gamma=2, clip=False))
    # distances 4, 3, 1 -> relative to nearest (1): 1/16, 1/9, 1
    assert np.allclose(I, [1 / 16, 1 / 9, 1.0])


def test_colour_specular_adds_red_to_blue():
    P = hemisphere(5000)
    V = np.array([0, 0, 1.0])
    prm = ShadingParams(ambient=0.05, diffuse=0.6, specular=0.8, shininess=30,
                        diffuse_color=(0.1, 0.2, 1.0), specular_color=(1.0, 0.0, 0.0))
    C = shade_rgb("cosine", P, P, V, [sun((0.3, 0.2, 1))], prm)
    hot = np.argmax(C[:, 0])
    assert C[hot, 0] > 0.7 and C.shape == (5000, 3)
    dim = np.argmin(C[:, 0])
    assert C[dim, 0] < 0.2


def test_errors_and_callable():
    P = hemisphere(10)
    with pytest.raises(InputError, match="unknown shader"):
        shade("phong2", P, P, (0, 0, 1), [sun((0, 0, 1))])
    with pytest.raises(RenderError, match="needs at least one light"):
        shade("cosine", P, P, (0, 0, 1), [])
    I = shade(lambda p, n, v, l, prm: p[:, 0] ** 2, P, P, (0, 0, 1), [])
    assert np.allclose(I, np.clip(P[:, 0] ** 2, 0, 1))
    assert np.all(np.isfinite(shade("cosine", P, np.zeros_like(P), (0, 0, 1), [sun((0, 0, 1))])))
