"""Shader functions shared by both styles (text: paper 000 Eqs. 4.6–4.9; hatching: paper 001 Eqs. 1, 2, 4).

Every shader maps surface samples to an *illumination intensity*, 1 = fully lit, 0 = dark:

* ``'cosine'``     — Eq. 4.6/4.7: ``ω (I_a + I_d <N, L> + I_s <R, V>^α)`` with
  ``R = (N̄ − L)/‖N̄ − L‖``, ``N̄ = 2 N <N, L>`` (the paper's reflection).
* ``'diffuse'``    — paper 001 Eq. 1: ``ω (I_a + I_d <L, n>)``.
* ``'specular'``   — paper 001 Eq. 2: ``ω (I_a + I_d <L, n> + I_s <V, r>^c)``, ``r = 2 <n, L> n − L``.
* ``'silhouette'`` — Eq. 4.8 / paper 001 Eq. 4: ``ω (1 − <V, N>^γ)`` (bright at silhouettes).
* ``'distance'``   — Eq. 4.9: ``ω I_c / (‖L_p − S‖ / d_ref)^γ`` for a point light at ``L_p``;
  ``d_ref`` (``params.distance_ref``, default the nearest sample's distance) keeps values in range.
* a Python callable ``f(points, normals, view_dirs, lights, params) -> (N,)`` for user shaders.

Lights are objects with ``kind`` (``'directional'`` or ``'point'``), ``direction`` (unit vector
*toward* the light), ``position``, ``color`` (RGB) and ``energy`` (see ``core/scene.py``).
Cast shadows: ``params.shadows`` (see :mod:`.shadow`) scales each light's diffuse and specular
terms by the sample's lit fraction, in every shader that uses lights and in :func:`shade_rgb`.
Normals are turned to face the viewer first (``params.two_sided``): only visible sides are drawn.
Dot products are clamped at 0. Results are clipped to ``[0, 1]`` unless ``params.clip`` is False.
"""
from __future__ import annotations

from dataclasses import field, replace

import numpy as np

from ..errors import InputError, RenderError
from ..records import record
from ..geometry.vnorm import vnorm

__all__ = ["ShadingParams", "SHADERS", "shade", "shade_rgb", "light_vectors", "lit_fraction"]

SHADERS = ("cosine", "diffuse", "specular", "silhouette", "distance")


@record
class ShadingParams:
    """Coefficients of the shaders (names follow the papers)."""
    ambient: float = 0.05           # I_a
    diffuse: float = 0.95           # I_d (paper 001: α)
    specular: float = 0.0           # I_s (paper 001: β); 'specular' shader uses specular or 0.5
    shininess: float = 20.0         # α of Eq. 4.6 / c of Eq. 2
    bias: float = 1.0               # ω
    gamma: float = 2.0              # γ of Eqs. 4.8, 4.9 / c of Eq. 4
    distance_ref: float | None = None
    two_sided: bool = True
    clip: bool = True
    # colour terms (Fig. 10): material colours per component, multiplied by the light colour
    ambient_color: tuple = (1.0, 1.0, 1.0)
    diffuse_color: tuple = (1.0, 1.0, 1.0)
    specular_color: tuple = (1.0, 1.0, 1.0)
    # cast shadows: None, or an object with ``lit(light, points, normals) -> (N,)`` lit fractions
    # in [0, 1] (core/scene/shadow.py ShadowCaster, blender/shadow.py BlenderShadowCaster); each
    # light's diffuse and specular terms are multiplied by it, so full shadow = ambient only
    shadows: object = None

    def with_(self, **kw):
        return replace(self, **kw)


def _unit(a):
    n = vnorm(a, axis=-1, keepdims=True)
    return a / np.where(n > 0, n, 1.0)


def light_vectors(light, points):
    """Unit vectors ``(N, 3)`` from the points toward ``light`` and the distances ``(N,)``
    (``inf`` for directional lights)."""
    kind = getattr(light, "kind", "directional")
    if kind == "point":
        pos = np.asarray(light.position, dtype=float)
        d = pos[None, :] - points
        dist = vnorm(d, axis=-1)
        return d / np.maximum(dist, 1e-300)[:, None], dist
    if kind == "directional":
        L = np.asarray(light.direction, dtype=float)
        nl = np.linalg.norm(L)
        if not np.isfinite(nl) or nl == 0:
            raise RenderError("a directional light needs a non-zero direction")
        return np.broadcast_to(L / nl, points.shape).copy(), np.full(points.shape[0], np.inf)
    raise RenderError(f"unknown light kind {kind!r} (use 'directional' or 'point')")


def _prepare(points, normals, view_dirs, params):
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    N = _unit(np.asarray(normals, dtype=float).reshape(-1, 3))
    V = _unit(np.broadcast_to(np.asarray(view_dirs, dtype=float), P.shape).reshape(-1, 3))
    if params.two_sided:
        s = np.sign(np.sum(N * V, axis=-1))
        N = N * np.where(s == 0, 1.0, s)[:, None]
    return P, N, V


def _components(shader, P, N, V, lights, params):
    """Per-light (ambient, diffuse, specular) factors: lists of ``(N,)`` arrays + light colours."""
    out = []
    for light in lights:
        L, dist = light_vectors(light, P)
        nl = np.sum(N * L, axis=-1)
        diff = np.clip(nl, 0.0, None)
        if shader == "cosine":
            Nbar = 2.0 * N * nl[:, None]
            R = _unit(Nbar - L)
        else:                                  # paper 001's classical reflection
            R = _unit(2.0 * nl[:, None] * N - L)
        rv = np.clip(np.sum(R * V, axis=-1), 0.0, None)
        spec = np.where(nl > 0, rv ** params.shininess, 0.0)
        energy = float(getattr(light, "energy", 1.0))
        color = np.asarray(getattr(light, "color", (1.0, 1.0, 1.0)), dtype=float)
        if params.shadows is not None:
            energy = energy * _lit(params.shadows, light, P, N, nl)
        out.append((diff * energy, spec * energy, dist, color))
    return out


def lit_fraction(shadows, light, points, normals):
    """Lit fractions ``(N,)`` in [0, 1] of samples ``points, normals (N, 3)`` from ``light``
    by the cast-shadow test ``shadows`` (``ShadingParams.shadows``), for shaders that do not
    weigh the light by the normal (the hatching's trivariate point-light field)."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    N = np.asarray(normals, dtype=float).reshape(-1, 3)
    return _lit(shadows, light, P, N, np.ones(P.shape[0]))


def _lit(shadows, light, P, N, nl):
    """Lit fractions ``(N,)`` of the samples from ``light`` (only those facing it are tested:
    the others get no diffuse or specular light anyway)."""
    f = np.ones(P.shape[0])
    sel = np.flatnonzero(nl > 0)
    if sel.size:
        v = np.asarray(shadows.lit(light, P[sel], N[sel]), dtype=float).reshape(-1)
        if v.shape[0] != sel.size:
            raise RenderError(f"shadow test returned {v.shape[0]} values for {sel.size} points")
        f[sel] = np.clip(np.where(np.isfinite(v), v, 1.0), 0.0, 1.0)
    return f


def _check(shader, lights):
    if callable(shader):
        return
    if shader not in SHADERS:
        raise InputError(f"unknown shader {shader!r}; choose one of {', '.join(SHADERS)}")
    if shader != "silhouette" and not lights:
        raise RenderError(f"the {shader} shader needs at least one light")
    if shader == "distance" and not any(getattr(l, "kind", "") == "point" for l in lights):
        raise RenderError("the distance shader needs a point light")


def _distance_factor(dist, params):
    finite = np.isfinite(dist)
    if not np.any(finite):
        return np.ones_like(dist)        # a directional light has no distance: not attenuated
    ref = params.distance_ref
    if ref is None:
        ref = float(dist[finite].min()) if np.any(finite) else 1.0
    return np.where(finite, (np.maximum(dist, 1e-300) / ref) ** (-params.gamma), 1.0)


def shade(shader, points, normals, view_dirs, lights, params=None):
    """Scalar intensity ``(N,)`` of ``shader`` at surface samples.

    points, normals ``(N, 3)``; view_dirs ``(N, 3)`` or ``(3,)`` (unit, toward the viewer);
    lights a sequence of light objects; params a :class:`ShadingParams` (defaults if None).
    """
    params = params or ShadingParams()
    _check(shader, lights)
    P, N, V = _prepare(points, normals, view_dirs, params)
    if callable(shader):
        out = np.asarray(shader(P, N, V, lights, params), dtype=float).reshape(-1)
        if out.shape[0] != P.shape[0]:
            raise InputError(f"user shader returned {out.shape[0]} values for {P.shape[0]} points")
    elif shader == "silhouette":
        nv = np.clip(np.abs(np.sum(N * V, axis=-1)), 0.0, 1.0)
        out = params.bias * (1.0 - nv ** params.gamma)
    else:
        spec_w = params.specular if (shader != "specular" or params.specular > 0) else 0.5
        if shader == "diffuse":
            spec_w = 0.0
        total = np.full(P.shape[0], params.ambient)
        comps = _components(shader, P, N, V, lights, params)
        for diff, spec, dist, _color in comps:
            term = params.diffuse * diff + spec_w * spec
            if shader == "distance":
                term = term * _distance_factor(dist, params)
            total = total + term
        out = params.bias * total
    out = np.where(np.isfinite(out), out, 0.0)
    return np.clip(out, 0.0, 1.0) if params.clip else out


def shade_rgb(shader, points, normals, view_dirs, lights, params=None):
    """Colour intensity ``(N, 3)``: each term of :func:`shade` times its material colour and the
    light's colour (Fig. 10 of paper 000: a red specular over a blue diffuse)."""
    params = params or ShadingParams()
    _check(shader, lights)
    P, N, V = _prepare(points, normals, view_dirs, params)
    if callable(shader) or shader == "silhouette":
        s = shade(shader, points, normals, view_dirs, lights, params)
        return s[:, None] * np.asarray(params.diffuse_color, dtype=float)[None, :]
    spec_w = params.specular if (shader != "specular" or params.specular > 0) else 0.5
    if shader == "diffuse":
        spec_w = 0.0
    ca = np.asarray(params.ambient_color, dtype=float)
    cd = np.asarray(params.diffuse_color, dtype=float)
    cs = np.asarray(params.specular_color, dtype=float)
    total = np.broadcast_to(params.ambient * ca, (P.shape[0], 3)).copy()
    for diff, spec, dist, color in _components(shader, P, N, V, lights, params):
        term = params.diffuse * diff[:, None] * cd[None] + spec_w * spec[:, None] * cs[None]
        term = term * color[None, :]
        if shader == "distance":
            term = term * _distance_factor(dist, params)[:, None]
        total = total + term
    out = params.bias * total
    out = np.where(np.isfinite(out), out, 0.0)
    return np.clip(out, 0.0, 1.0) if params.clip else out
