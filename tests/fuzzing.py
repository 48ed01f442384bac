"""Property-based fuzzing of the engine (Hypothesis): random surfaces, strings and option values
through both styles and every writer.  Used by ``tests/core/test_fuzz.py`` (a fixed budget in CI)
and ``scripts/fuzz.py`` (long campaigns that save failures as replayable JSON cases).

A *case* is a plain JSON-able dict (so a failure can be saved and replayed exactly):
``{"surfaces": [{"points", "knots_u", "knots_v", "degree_u", "degree_v", "weights"}], "style",
"text", "view", "light", "ortho", "options": {...}}``.

Properties checked by :func:`check_case` (each failure is a string naming the property):
no exception other than ``TextArtError``; no NaN/inf in any output; every SVG parses as XML;
every stroke on the page; every reported error bound ≤ the tolerance.
"""
from __future__ import annotations

import json
import math
import re
import warnings
import xml.etree.ElementTree as ET

import numpy as np
from hypothesis import strategies as st

from textart_addon.core import NurbsSurface
from textart_addon.core.errors import TextArtError

PAGE = (120.0, 90.0)
MARGIN = 8.0
TOLERANCE = {"hatch": 0.05}
ON_PAGE_SLACK = 1e-6           # mm; strokes must lie on the page (widths included)


# ---------------------------------------------------------------------------- strategies
def _knots(draw, n, p):
    kind = draw(st.sampled_from(["clamped", "uniform", "repeated"]))
    inner = n - p - 1
    if kind == "uniform":
        return list(map(float, range(n + p + 1)))
    if inner > 0:
        cuts = sorted(draw(st.lists(st.floats(0.05, 0.95), min_size=inner, max_size=inner)))
        if kind == "repeated" and inner >= 2:
            cuts[1] = cuts[0]
            if p >= 2 and inner >= 3:
                cuts[2] = cuts[0]           # multiplicity up to 3 (<= degree)
    else:
        cuts = []
    return [0.0] * (p + 1) + cuts + [1.0] * (p + 1)


@st.composite
def surfaces(draw):
    """One random NURBS surface as a dict of lists: degrees 1-5, clamped / unclamped / repeated
    knots, weights 1e-6..1e6, collapsed edges (poles), flat, self-intersecting, any scale."""
    pu, pv = draw(st.integers(1, 5)), draw(st.integers(1, 5))
    nu, nv = pu + 1 + draw(st.integers(0, 3)), pv + 1 + draw(st.integers(0, 3))
    scale = 10.0 ** draw(st.integers(-6, 6))
    shape = draw(st.sampled_from(["random", "grid", "flat", "pole", "sphere-ish"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    u, v = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    if shape == "random":
        P = rng.normal(size=(nu, nv, 3))
    elif shape == "sphere-ish":
        th, ph = u * np.pi, v * 2 * np.pi
        P = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    else:
        P = np.stack([u, v, 0.3 * rng.normal(size=u.shape) * (shape != "flat")], -1)
        if shape == "pole":
            P[0, :, :] = P[0, 0, :]                 # a whole boundary collapsed to a point
    P = P * scale + rng.normal(size=3) * scale * draw(st.sampled_from([0.0, 0.5, 3.0]))
    wkind = draw(st.sampled_from(["none", "mild", "extreme"]))
    W = None
    if wkind == "mild":
        W = rng.uniform(0.5, 2.0, size=(nu, nv))
    elif wkind == "extreme":
        W = 10.0 ** rng.uniform(-6, 6, size=(nu, nv))
    return {"points": P.tolist(), "knots_u": _knots(draw, nu, pu), "knots_v": _knots(draw, nv, pv),
            "degree_u": pu, "degree_v": pv, "weights": None if W is None else W.tolist()}


_TEXTS = st.one_of(
    st.text(min_size=1, max_size=40),                                           # any Unicode
    st.text(alphabet=st.characters(min_codepoint=0, max_codepoint=0x1F), min_size=1, max_size=10),
    st.sampled_from(["Shall I compare thee", "a", "ab cd", "😀 emoji", "مرحبا", "e\u0301\u0301",
                     "x" * 60, "\u200b\u200b", "word " * 30]))


def _finite_or_any(lo, hi):
    return st.one_of(st.floats(lo, hi), st.sampled_from([float("nan"), float("inf"), -1.0, 0.0, 1e9]))


@st.composite
def cases(draw):
    style = draw(st.sampled_from(["text", "hatch"]))
    n = draw(st.integers(1, 2))
    view = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
    light = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
    opts = {"shader": draw(st.sampled_from(["cosine", "specular", "silhouette", "diffuse", "distance"])),
            "negative": draw(st.booleans()), "seed": draw(st.integers(0, 1000))}
    if style == "text":
        opts["lines"] = draw(st.integers(1, 5))
        if draw(st.booleans()):
            opts["letter_spacing"] = draw(_finite_or_any(-0.5, 2.0))
        if draw(st.booleans()):
            opts["fill"] = True
    else:
        opts["density"] = draw(st.floats(0.02, 0.1))
        if draw(st.booleans()):
            opts["noise"] = draw(_finite_or_any(0.0, 1.0))
        if draw(st.booleans()):
            opts["mode"] = "width"
        if draw(st.booleans()):
            opts["direction"] = draw(st.sampled_from(["u", "v", "uv"]))
        if draw(st.booleans()):
            opts["output"] = "cubic"
    return {"surfaces": [draw(surfaces()) for _ in range(n)], "style": style,
            "text": draw(_TEXTS) if style == "text" else None, "view": view, "light": light,
            "ortho": draw(st.booleans()), "options": opts}


# ---------------------------------------------------------------------------- running a case
_NUM = re.compile(rb"(?<![A-Za-z])(nan|inf)(?![A-Za-z])", re.I)


def _surface(d):
    return NurbsSurface(d["points"], d["knots_u"], d["knots_v"], d["degree_u"], d["degree_v"],
                        weights=d["weights"])


def render_case(case):
    """``(drawing, stats)`` of a case through the core pipeline (small page, coarse z-buffer)."""
    from textart_addon.core import pipeline
    surfs = [_surface(d) for d in case["surfaces"]]
    scene = pipeline.build_scene(surfaces=surfs, view=case["view"], light=case["light"],
                                 ortho=case["ortho"], page=PAGE, margin_mm=MARGIN)
    o = dict(case["options"])
    kw = dict(shader=o.pop("shader"), negative=o.pop("negative"), seed=o.pop("seed"))
    if case["style"] == "text":
        kw.update(text=case["text"], lines=o.pop("lines"))
        o.setdefault("zbuffer_resolution", 150)
    else:
        kw.update(density=o.pop("density"))
        o.setdefault("zbuffer_resolution", 150)
        o.setdefault("tolerance", TOLERANCE["hatch"])
    return pipeline.render(scene, case["style"], **kw, **o)


def ink_box(drawing):
    """``(2, 2)`` exact ink box of a drawing in page mm: polyline vertices, the exact extremes of
    cubic segments (their control points may lie outside the curve), plus half of each stroke's
    widest width."""
    from textart_addon.core.geometry.bezier import coordinate_bounds
    P = drawing.packed()
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    hw = 0.5 * np.asarray(P.max_width(), float)
    for i in range(len(P)):
        q = P.pts[P.start[i]:P.start[i + 1]]
        if not len(q):
            continue
        if P.cubic[i] and len(q) >= 4 and (len(q) - 1) % 3 == 0:
            k = (len(q) - 1) // 3
            seg = np.stack([q[3 * j:3 * j + 4] for j in range(k)])
            b = coordinate_bounds(seg)
            qlo, qhi = b[:, 0].min(0), b[:, 1].max(0)
        else:
            qlo, qhi = q.min(0), q.max(0)
        w = hw[i] if not (P.has_fill[i] and hw[i] <= 0) else 0.0
        lo, hi = np.minimum(lo, qlo - w), np.maximum(hi, qhi + w)
    return np.stack([lo, hi])


def check_case(case):
    """Run one case; returns ``(outcome, problems)``: outcome ``'drawn'`` / ``'refused'`` (a
    TextArtError: a clear refusal is a correct answer) and the list of broken properties."""
    from textart_addon.core.writers import ps_string, svg_string
    problems = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # user warnings (missing glyphs) are not failures
        try:
            drawing, stats = render_case(case)
        except TextArtError:
            return "refused", []
        except Exception as e:                   # noqa: BLE001 — this is what the fuzzer looks for
            return "crashed", [f"crash: {type(e).__name__}: {e}"]
        try:
            svg = svg_string(drawing).encode("utf-8")
            ps = ps_string(drawing).encode("latin-1", "replace")
        except TextArtError:
            return "refused", []                 # e.g. an empty drawing refused by a writer
        except Exception as e:                   # noqa: BLE001
            return "crashed", [f"writer crash: {type(e).__name__}: {e}"]
    for name, data in (("svg", svg), ("ps", ps)):
        if _NUM.search(data):
            problems.append(f"{name} contains nan/inf")
    try:
        ET.fromstring(svg)
    except ET.ParseError as e:
        problems.append(f"svg is not XML: {e}")
    if len(drawing):
        box = ink_box(drawing)
        W, H = drawing.page_size
        if not (np.all(np.isfinite(box)) and box[0, 0] >= -ON_PAGE_SLACK and box[0, 1] >= -ON_PAGE_SLACK
                and box[1, 0] <= W + ON_PAGE_SLACK and box[1, 1] <= H + ON_PAGE_SLACK):
            problems.append(f"strokes off the page: ink box {np.round(box, 3).tolist()} on {W}x{H} mm")
    tol = case["options"].get("tolerance", TOLERANCE.get(case["style"]))
    eb = stats.get("error_bound")
    if tol is not None and eb is not None and not (math.isfinite(eb) and eb <= tol * (1 + 1e-9)):
        problems.append(f"error bound {eb} above the tolerance {tol}")
    return ("drawn" if not problems else "broken"), problems


def dumps(case):
    return json.dumps(case, allow_nan=True)


def loads(text):
    return json.loads(text)
