"""TextArt's own scene in IRIT's text data format (``.itd``), and the reading of ``aisoshad``'s
output — for ``bench.py compare --irit`` (IRIT itself is not part of TextArt: see the README).

Everything here is our code: the ``.itd`` is written from TextArt's geometry (the 32 Bézier
patches of ``models.load("teapot")``) and TextArt's default camera (``pipeline.build_scene``, as
the batch CLI builds it), following the published format (``[OBJECT name [SURFACE BEZIER nu nv
E3|P3 [x y z] ...]]``, points with ``u`` varying fastest; ``[OBJECT VIEW_MAT [MATRIX 16
numbers]]``, row vectors: ``p' = [x y z 1] M``).

IRIT's view space (what ``aisoshad`` computes its coverage, z-buffer and visibility in):
``x, y`` in ``[-1, 1]`` across the larger page side (its z-buffer maps ``[-1, 1]²`` to
``ZbufSize²`` pixels, so 1000² there is TextArt's ``--resolution 1000`` on the page), ``z``
toward the viewer, scaled at the model centre like ``x`` and ``y`` (its depth tolerances are in
those units).  The perspective of TextArt's camera is the matrix's last column (``w`` = depth).

``rational=False`` writes the patches as polynomial ``E3`` surfaces: IRIT then divides every
transformed control point by its ``w`` (its own handling of a perspective view matrix; the
picture is the projected control net's, within a fraction of a millimetre of the exact one).
``rational=True`` writes ``P3`` surfaces with unit weights: the transform is then exact (rational
curves, as TextArt's ``[X, Y, W]``), at the price of rational arithmetic in IRIT.
"""
from __future__ import annotations

import os
import re
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


# ----------------------------------------------------------------------------- scene -> .itd
def default_scene(model="teapot"):
    """The batch CLI's scene of a built-in model: default view, light, page ('A4-auto'), margin."""
    from textart_addon.core.pipeline import build_scene
    return build_scene(model=model)


def view_matrix(camera, centre):
    """4×4 row-vector matrix: world ``[x y z 1]`` -> IRIT view space (homogeneous), see the module
    docstring.  ``camera``: a TextArt :class:`Camera` (perspective or orthographic); ``centre``:
    the model centre (world), where ``z`` is scaled like ``x`` and ``y`` and is 0."""
    P = np.asarray(camera.page_matrix, dtype=float)          # rows X, Y, W (page mm)
    w, h = camera.page_size
    s = max(w, h) / 2.0                                       # mm per view unit
    rx = (P[0] - (w / 2.0) * P[2]) / s                        # x_view = rx·p / W
    ry = (P[1] - (h / 2.0) * P[2]) / s
    D = np.asarray(camera.depth_row, dtype=float)             # depth along the view axis
    fwd = np.asarray(camera.forward, dtype=float)
    k = float(np.linalg.norm(rx[:3] - (rx[:3] @ fwd) * fwd))  # view units (× depth) per world unit
    d0 = float(D[:3] @ np.asarray(centre, dtype=float) + D[3])
    e4 = np.array([0.0, 0.0, 0.0, 1.0])
    if camera.is_ortho:                                       # W = 1: z = -k (depth - d0)
        rz = -k * (D - d0 * e4)
        rw = e4
    else:                                                     # z = A/W - A/d0, dz/dW = -k/d0 at d0
        A = k * d0
        rz = A * e4 - (A / d0) * D
        rw = D
    return np.stack([rx, ry, rz, rw], axis=1)                 # columns = output coordinates


def light_vector(camera, light_dir):
    """IRIT's light direction (``-l``, view space) for TextArt's directional light ``light_dir``
    (toward the light): the same direction in IRIT's view space (x right, y up, z toward the
    viewer).  With it ``aisoshad`` puts its sparse strokes where TextArt does (the lit front of
    the teapot) and its dense ones at the shadowed side and the silhouettes."""
    L = np.asarray(light_dir, dtype=float)
    L = L / np.linalg.norm(L)
    fwd = np.asarray(camera.forward, dtype=float)
    up = camera.up if camera.up is not None else np.cross(np.cross(fwd, [0, 0, 1.0]), fwd)
    up = np.asarray(up, dtype=float)
    up = up - (up @ fwd) * fwd
    up /= np.linalg.norm(up)
    right = np.cross(fwd, up)
    v = np.array([L @ right, L @ up, -(L @ fwd)])
    return v / np.linalg.norm(v)


def _fmt(x):
    return repr(float(x))


def itd_text(surfaces, camera, rational=False, name="TEXTART"):
    """The ``.itd`` document (str): every surface as ``[SURFACE BEZIER 4 4 E3|P3 ...]`` (each
    must be a single Bézier patch: clamped knots, no interior knot) plus the VIEW_MAT."""
    out = [f"[OBJECT {name}"]
    for i, s in enumerate(surfaces):
        P = np.asarray(s.points, dtype=float)                  # (nu, nv, 3)
        nu, nv = P.shape[:2]
        if len(s.knots_u) != 2 * nu or len(s.knots_v) != 2 * nv:
            raise ValueError(f"surface {i} is not a single Bézier patch")
        W = np.asarray(getattr(s, "weights", np.ones((nu, nv))), dtype=float)
        if getattr(s, "is_rational", False) and not rational:
            raise ValueError(f"surface {i} is rational: write it with rational=True")
        out.append(f"    [OBJECT SRF{i}")
        out.append(f"        [SURFACE BEZIER {nu} {nv} {'P3' if rational else 'E3'}")
        for j in range(nv):                                    # u varies fastest
            for k in range(nu):
                p = P[k, j]
                if rational:
                    wk = W[k, j]
                    out.append("            [" + " ".join(_fmt(x) for x in (wk, *(wk * p))) + "]")
                else:
                    out.append("            [" + " ".join(_fmt(x) for x in p) + "]")
        out.append("        ]")
        out.append("    ]")
    out.append("]")
    pts = np.concatenate([np.asarray(x.points, float).reshape(-1, 3) for x in surfaces])
    M = view_matrix(camera, (pts.min(0) + pts.max(0)) / 2)
    out.append("[OBJECT MATRICES")
    out.append("    [OBJECT VIEW_MAT")
    out.append("        [MATRIX")
    for r in range(4):
        out.append("            " + " ".join(_fmt(x) for x in M[r]))
    out.append("        ]")
    out.append("    ]")
    out.append("]")
    return "\n".join(out) + "\n"


def write_itd(path, model="teapot", rational=False, scene=None):
    """Write the built-in ``model``'s scene (or ``scene``) as ``.itd`` to ``path``; returns
    ``(scene, light_vector)``."""
    scene = scene or default_scene(model)
    cam = scene.camera
    text = itd_text(scene.surfaces, cam, rational=rational)
    with open(path, "w", encoding="ascii") as f:
        f.write(text)
    light = scene.meta.get("light") or scene.directional_lights[0].direction
    return scene, light_vector(cam, light)


# ----------------------------------------------------------------------------- aisoshad's output
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_CURVE = re.compile(r"\[CURVE\s+(BSPLINE|BEZIER)\s+(\d+)(?:\s+(\d+))?\s+([EP])(\d)")
_BRACKET = re.compile(r"\[([^\[\]]*)\]")


def read_curves(text):
    """The curve objects of an ``.itd`` document (``aisoshad``'s output), in file order: a list of
    dicts ``points (n, d)`` (Euclidean; rational ones divided by their weight), ``knots`` (None for
    a Bézier curve), ``order``, ``iso`` (the ``IsoParam`` attribute or None) and ``width`` (True
    when the object carries a ``width`` attribute: ``aisoshad`` writes each surface's first
    visible piece again after every piece, with that attribute)."""
    out = []
    for chunk in text.split("[OBJECT")[1:]:
        m = _CURVE.search(chunk)
        if not m:
            continue
        head = chunk[:m.start()]
        iso = re.search(r"\[IsoParam\s+(" + _NUM + r")\]", head, re.I)
        kind, n, k, rat, dim = m.group(1), int(m.group(2)), m.group(3), m.group(4), int(m.group(5))
        body = _BRACKET.findall(chunk[m.end():])
        if kind == "BSPLINE":
            order = int(k)
            kv = body[0].split()
            if not kv or kv[0].upper() != "KV":
                raise ValueError("B-spline curve without a knot vector")
            knots = np.array([float(x) for x in kv[1:]])
            pts = body[1:1 + n]
        else:
            order, knots, pts = n, None, body[:n]
        P = np.array([[float(x) for x in p.split()] for p in pts])
        if P.shape != (n, dim + (rat == "P")):
            raise ValueError(f"curve with {P.shape} points, expected {(n, dim + (rat == 'P'))}")
        if rat == "P":
            P = P[:, 1:] / P[:, :1]
        out.append({"points": P, "knots": knots, "order": order,
                    "iso": float(iso.group(1)) if iso else None,
                    "width": re.search(r"\[width\s", head, re.I) is not None})
    return out


def _eval_bspline(P, knots, order, t):
    """Points of the B-spline (control points ``P (n, d)``) at parameters ``t (m,)`` (Cox–de
    Boor, right-open spans, the last parameter in the last non-empty span)."""
    n = P.shape[0]
    if knots is None:                                         # Bézier: clamped [0, 1]
        knots = np.concatenate([np.zeros(order), np.ones(order)])
    t = np.clip(t, knots[order - 1], knots[n])
    B = np.zeros((t.size, knots.size - 1))
    for i in range(knots.size - 1):
        B[:, i] = (knots[i] <= t) & (t < knots[i + 1])
    last = np.nonzero(knots[:-1] < knots[1:])[0]
    B[t >= knots[n], :] = 0.0
    B[t >= knots[n], last[last < n].max()] = 1.0
    for p in range(1, order):
        Bn = np.zeros((t.size, knots.size - 1 - p))
        for i in range(knots.size - 1 - p):
            d1 = knots[i + p] - knots[i]
            d2 = knots[i + p + 1] - knots[i + 1]
            if d1 > 0:
                Bn[:, i] += (t - knots[i]) / d1 * B[:, i]
            if d2 > 0:
                Bn[:, i] += (knots[i + p + 1] - t) / d2 * B[:, i + 1]
        B = Bn
    return B[:, :n] @ P


def summarize_output(text, samples=64):
    """What ``aisoshad`` drew: ``objects`` (curve objects in the file), ``pieces`` (distinct
    visible pieces: the repeated first piece of each surface counted once), ``drawn_curves``
    (distinct isocurves with a visible piece: pieces of one surface with the same ``IsoParam``
    are one curve), ``length`` (total length of the distinct pieces in the picture plane, view
    units), ``diagonal`` (of the bounding box of everything drawn) and ``length_per_diagonal``."""
    curves = read_curves(text)
    pieces, keys = [], set()
    surface = 0
    prev_head = None
    pending = []
    for c in curves:
        if c["width"]:                       # the repeat of the current surface's first piece
            h = c["points"].tobytes()
            if prev_head is not None and h != prev_head:
                surface += 1
            prev_head = h
            for p in pending:
                keys.add((surface, p["iso"] if p["iso"] is not None else p["points"].tobytes()))
            pending = []
        else:
            pieces.append(c)
            pending.append(c)
    for p in pending:                        # (no repeat follows: a file not from aisoshad)
        keys.add((surface + 1, p["iso"] if p["iso"] is not None else p["points"].tobytes()))
    length = 0.0
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for c in pieces:
        kn = c["knots"]
        n = c["points"].shape[0]
        a, b = (0.0, 1.0) if kn is None else (kn[c["order"] - 1], kn[n])
        xy = _eval_bspline(c["points"], kn, c["order"], np.linspace(a, b, samples))[:, :2]
        length += float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
        lo, hi = np.minimum(lo, xy.min(0)), np.maximum(hi, xy.max(0))
    diag = float(np.linalg.norm(hi - lo)) if pieces else 0.0
    return {"objects": len(curves), "pieces": len(pieces), "drawn_curves": len(keys),
            "length": length, "diagonal": diag,
            "length_per_diagonal": length / diag if diag > 0 else 0.0}


def summarize_svg(text):
    """The same measures of a TextArt SVG of polylines (``<path d="M x y L x y ...">``, mm):
    ``strokes``, ``length``, ``diagonal``, ``length_per_diagonal``."""
    length = 0.0
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    n = 0
    for d in re.findall(r'<path[^>]*?\sd="([^"]*)"', text):
        for sub in re.split(r"(?=[Mm])", d):
            if not sub.strip():
                continue
            if re.search(r"[CcQqSsTtAaHhVvZz]", sub):
                raise ValueError("summarize_svg reads polylines only (--hatch-output polyline)")
            if sub.strip()[0] == "m" or re.search(r"[l]", sub):
                raise ValueError("summarize_svg reads absolute coordinates only")
            xy = np.array([float(x) for x in re.findall(_NUM, sub)]).reshape(-1, 2)
            if len(xy) < 2:
                continue
            n += 1
            length += float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
            lo, hi = np.minimum(lo, xy.min(0)), np.maximum(hi, xy.max(0))
    diag = float(np.linalg.norm(hi - lo)) if n else 0.0
    return {"strokes": n, "length": length, "diagonal": diag,
            "length_per_diagonal": length / diag if diag > 0 else 0.0}
