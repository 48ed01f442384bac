"""Writers: SVG, PostScript / EPS, PNG (via rsvg-convert).

Every writer validates the whole drawing first, then writes to a temporary file in the target
directory and renames it into place, so a failure never leaves a partial file.  Given a text
stream instead of a path, the text is written to the stream only after it is complete.
Output is deterministic (no timestamps; fixed number formatting).
"""
from __future__ import annotations

import io
import os
import tempfile

import numpy as np

from ..errors import OutputError


def fmt(x, nd=4):
    """Deterministic short decimal: fixed ``nd`` decimals, trailing zeros stripped, no '-0'."""
    s = f"{float(x):.{nd}f}".rstrip("0").rstrip(".")
    if s in ("-0", "", "-"):
        s = "0"
    return s


def check_path(path):
    """Raise :class:`OutputError` unless ``path`` can be written (its directory exists and is
    writable; the path is not a directory)."""
    p = os.fspath(path)
    if not p:
        raise OutputError("output path is empty.")
    d = os.path.dirname(os.path.abspath(p)) or "."
    if os.path.isdir(p):
        raise OutputError(f"cannot write {p}: it is a directory.")
    if not os.path.isdir(d):
        raise OutputError(f"cannot write {p}: directory {d} does not exist.")
    if not os.access(d, os.W_OK):
        raise OutputError(f"cannot write {p}: directory {d} is not writable.")
    return p


def write_text_atomic(path_or_stream, text, binary=False):
    """Write ``text`` (str, or bytes with ``binary``) to a stream or atomically to a path."""
    if hasattr(path_or_stream, "write"):
        path_or_stream.write(text)
        return None
    p = check_path(path_or_stream)
    d = os.path.dirname(os.path.abspath(p)) or "."
    fd, tmp = tempfile.mkstemp(prefix=".textart-", suffix=".tmp", dir=d)
    try:
        with os.fdopen(fd, "wb" if binary else "w", encoding=None if binary else "utf-8",
                       **({} if binary else {"newline": "\n"})) as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, p)
    except OSError as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise OutputError(f"cannot write {p}: {e.strerror or e}.") from None
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return p


# ---------------------------------------------------------------------------- outlines
def _unit_normals(d):
    n = np.linalg.norm(d, axis=1, keepdims=True)
    d = d / np.where(n > 0, n, 1.0)
    return np.stack([-d[:, 1], d[:, 0]], 1), d


def _arc(c, r, a0, a1, n):
    """Points on a circle from angle a0 to a1 (exclusive ends), n steps."""
    if n <= 1:
        return np.zeros((0, 2))
    t = np.linspace(a0, a1, n + 1)[1:-1]
    return c + r * np.stack([np.cos(t), np.sin(t)], 1)


def stroke_outline(points, widths, closed=False, arc_step_deg=30.0):
    """Filled outline polygons of a variable-width centreline.

    ``points (n, 2)``, ``widths (n,)`` full widths.  Returns a list of ``(m, 2)`` closed polygons
    (counter-clockwise; fill them with the nonzero rule).  Offsets use per-vertex half-widths with
    the averaged normal at joins (miter clamped to 2× the half-width), round-ish outer joins at
    sharp turns, and round caps on open strokes."""
    P = np.asarray(points, dtype=float)
    W = np.asarray(widths, dtype=float) / 2.0
    # drop consecutive duplicates
    keep = np.ones(len(P), bool)
    if len(P) > 1:
        keep[1:] = np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9
    P, W = P[keep], W[keep]
    if closed and len(P) > 2 and np.linalg.norm(P[0] - P[-1]) < 1e-9:
        P, W = P[:-1], W[:-1]
    W = np.maximum(W, 0.0)
    step = np.radians(arc_step_deg)
    if len(P) == 1:
        r = W[0]
        if r <= 0:
            return []
        n = max(8, int(np.ceil(2 * np.pi / step)))
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return [P[0] + r * np.stack([np.cos(t), np.sin(t)], 1)]
    if closed and len(P) >= 3:
        Pn = np.vstack([P, P[:1]])
        seg = np.diff(Pn, axis=0)                    # n segments, seg i from P[i] to P[i+1]
        nrm, tan = _unit_normals(seg)
        prev = np.roll(np.arange(len(P)), 1)
        left, right = _joins(P, W, nrm[prev], nrm, tan[prev], tan, step)
        return [np.vstack(left), np.vstack(right)[::-1]]
    seg = np.diff(P, axis=0)
    nrm, tan = _unit_normals(seg)
    n_in = np.vstack([nrm[:1], nrm])                  # incoming normal at each vertex
    n_out = np.vstack([nrm, nrm[-1:]])
    t_in = np.vstack([tan[:1], tan])
    t_out = np.vstack([tan, tan[-1:]])
    left, right = _joins(P, W, n_in, n_out, t_in, t_out, step)
    # caps: start (from right side around the back to left), end (left -> right around the front)
    a_end = np.arctan2(n_out[-1, 1], n_out[-1, 0])
    ncap = max(2, int(np.ceil(np.pi / step)))
    end_cap = _arc(P[-1], W[-1], a_end, a_end - np.pi, ncap)
    a_st = np.arctan2(-n_in[0, 1], -n_in[0, 0])
    start_cap = _arc(P[0], W[0], a_st, a_st - np.pi, ncap)
    poly = np.vstack(left + [end_cap, np.vstack(right)[::-1], start_cap])
    return [poly]


def _joins(P, W, n_in, n_out, t_in, t_out, step):
    """Per-vertex offset points on the left and right sides (lists of (k, 2) arrays)."""
    left, right = [], []
    for i in range(len(P)):
        p, w = P[i], W[i]
        a, b = n_in[i], n_out[i]
        m = a + b
        mn = np.linalg.norm(m)
        cross = a[0] * b[1] - a[1] * b[0]          # > 0: turning left
        cosang = float(np.clip(np.dot(a, b), -1, 1))
        if mn < 1e-9:                               # 180° turn
            m = t_in[i]
            mn = 1.0
        m = m / mn
        # miter length 1/cos(half angle), clamped
        c_half = max(np.dot(m, a), 1e-6)
        miter = min(1.0 / c_half, 2.0)
        turn = np.arccos(cosang)
        if turn < np.radians(35):
            left.append((p + w * m * miter)[None])
            right.append((p - w * m * miter)[None])
            continue
        n_arc = max(1, int(np.ceil(turn / step)))
        if cross > 0:          # turning left: outer side is the right
            left.append((p + w * m * miter)[None])
            aa = np.arctan2(-a[1], -a[0])
            bb = np.arctan2(-b[1], -b[0])
            bb = aa + ((bb - aa + np.pi) % (2 * np.pi) - np.pi)
            arc = np.vstack([p - w * a, _arc(p, w, aa, bb, n_arc + 1), p - w * b])
            right.append(arc)
        else:                  # turning right: outer side is the left
            aa = np.arctan2(a[1], a[0])
            bb = np.arctan2(b[1], b[0])
            bb = aa + ((bb - aa + np.pi) % (2 * np.pi) - np.pi)
            arc = np.vstack([p + w * a, _arc(p, w, aa, bb, n_arc + 1), p + w * b])
            left.append(arc)
            right.append((p - w * m * miter)[None])
    return left, right


def hex_color(c):
    r, g, b = (int(round(255 * float(x))) for x in c)
    return f"#{r:02x}{g:02x}{b:02x}"


from .svg import write_svg, svg_string          # noqa: E402
from .ps import write_ps, ps_string            # noqa: E402
from .png import write_png, rsvg_available, write_gray_png   # noqa: E402

__all__ = ["write_svg", "write_ps", "write_png", "svg_string", "ps_string", "stroke_outline",
           "rsvg_available", "write_gray_png", "write_text_atomic", "check_path", "fmt"]
