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


# ---------------------------------------------------------------------------- bulk numbers
_DIG4 = np.array([list(f"{i:04d}".encode()) for i in range(10000)], dtype=np.uint8)     # (10000, 4)
_TZ4 = np.array([0] + [len(str(i)) - len(str(i).rstrip("0")) for i in range(1, 10000)], dtype=np.int8)


def _byte_table(strings):
    """``(table (k, L) uint8, lengths (k,))`` of a list of short ASCII strings."""
    b = [s.encode("ascii") if isinstance(s, str) else bytes(s) for s in strings]
    L = max([1] + [len(x) for x in b])
    t = np.zeros((len(b), L), np.uint8)
    for i, x in enumerate(b):
        t[i, :len(x)] = np.frombuffer(x, np.uint8) if x else []
    return t, np.array([len(x) for x in b], np.int64)


def _rounded(values, nd):
    """``round(values * 10**nd)`` as int64 exactly as ``f"{x:.{nd}f}"`` rounds (ties of the exact
    binary value to even); None when some value is too large for int64 arithmetic."""
    v = np.asarray(values, dtype=float).reshape(-1)
    y = v * float(10 ** nd)
    ay = np.abs(y)
    if v.size and not np.all(ay < 1e15):
        return None
    r = np.rint(y)
    d = np.abs(y - np.floor(y) - 0.5)
    sus = np.flatnonzero(d <= 1e-9 + 4e-15 * ay)
    R = r.astype(np.int64)
    for i in sus.tolist():   # near a tie in binary: let Python's correctly rounded formatting decide
        R[i] = int(f"{float(v[i]):.{nd}f}".replace(".", ""))
    return R


_CHUNK = 1 << 16


def format_numbers(values, nd=4, pre=None, post=None, pre_table=("",), post_table=("",)):
    """Bulk :func:`fmt` (see :func:`_format_numbers`), in cache-sized chunks."""
    v = np.asarray(values, dtype=float).reshape(-1)
    n = v.size
    if n <= _CHUNK:
        return _format_numbers(v, nd, pre, post, pre_table, post_table)
    pre = np.zeros(n, np.intp) if pre is None else np.asarray(pre, np.intp).reshape(-1)
    post = np.zeros(n, np.intp) if post is None else np.asarray(post, np.intp).reshape(-1)
    bufs, ends, base = [], [], 0
    for a in range(0, n, _CHUNK):
        b, e = _format_numbers(v[a:a + _CHUNK], nd, pre[a:a + _CHUNK], post[a:a + _CHUNK],
                               pre_table, post_table)
        bufs.append(b)
        ends.append(e + base)
        base += len(b)
    return b"".join(bufs), np.concatenate(ends)


def _format_numbers(values, nd=4, pre=None, post=None, pre_table=("",), post_table=("",)):
    """Bulk :func:`fmt`: ``(bytes, ends)`` where bytes is the concatenation over i of
    ``pre_table[pre[i]] + fmt(values[i], nd) + post_table[post[i]]`` and ``ends[i]`` the byte
    offset just after number i.  Byte-identical to the per-number Python formatting
    (``1 <= nd <= 4``; other nd and huge values use the Python formatting)."""
    v = np.asarray(values, dtype=float).reshape(-1)
    n = v.size
    pre = np.zeros(n, np.intp) if pre is None else np.asarray(pre, np.intp).reshape(-1)
    post = np.zeros(n, np.intp) if post is None else np.asarray(post, np.intp).reshape(-1)
    R = _rounded(v, nd) if 1 <= nd <= 4 else None
    if R is None:                                   # slow exact path
        pieces = [f"{pre_table[a]}{fmt(x, nd)}{post_table[b]}".encode("ascii")
                  for x, a, b in zip(v.tolist(), pre.tolist(), post.tolist())]
        ends = np.cumsum([len(p) for p in pieces], dtype=np.int64)
        return b"".join(pieces), ends
    if n == 0:
        return b"", np.zeros(0, np.int64)
    neg = (R < 0).astype(np.intp)
    ip, fp = np.divmod(np.abs(R), 10 ** nd)
    D = len(str(int(ip.max())))
    ndig = np.ones(n, np.intp)
    for k in range(1, D):
        ndig += ip >= 10 ** k
    nf = np.where(fp == 0, 0, nd - _TZ4[fp]).astype(np.intp)
    ptab, plen = _byte_table(pre_table)
    qtab, qlen = _byte_table(post_table)
    P, Q, np_, nq = ptab.shape[1], qtab.shape[1], len(plen), len(qlen)
    cols = P + 1 + D + 1 + nd + Q
    # keep-mask and length tables over every (pre, sign, ndig, nf, post) combination
    g = np.meshgrid(np.arange(np_), np.arange(2), np.arange(D + 1), np.arange(nd + 1), np.arange(nq),
                    indexing="ij")
    gp, gs, gd, gf, gq = (x.reshape(-1) for x in g)
    KT = np.concatenate([np.arange(P) < plen[gp][:, None], gs[:, None] == 1,
                         np.arange(D) >= (D - gd)[:, None], gf[:, None] > 0,
                         np.arange(nd) < gf[:, None], np.arange(Q) < qlen[gq][:, None]], axis=1)
    LT = KT.sum(1)
    key = (((pre * 2 + neg) * (D + 1) + ndig) * (nd + 1) + nf) * nq + post
    M = np.empty((n, cols), np.uint8)
    M[:, :P] = ptab[pre]
    M[:, P] = 45                                    # '-'
    C = (D + 3) // 4
    if C == 1:
        M[:, P + 1:P + 1 + D] = _DIG4[ip][:, 4 - D:]
    else:
        chunks, q = [], ip
        for c in range(C - 1):
            q, rch = np.divmod(q, 10000)
            chunks.append(_DIG4[rch])
        chunks.append(_DIG4[q])
        M[:, P + 1:P + 1 + D] = np.concatenate(chunks[::-1], axis=1)[:, 4 * C - D:]
    o = P + 1 + D
    M[:, o] = 46                                    # '.'
    M[:, o + 1:o + 1 + nd] = _DIG4[fp][:, 4 - nd:]
    M[:, o + 1 + nd:] = qtab[post]
    out = M[KT[key]].tobytes()
    ends = np.cumsum(LT[key], dtype=np.int64)
    return out, ends


def fmt_many(values, nd=4):
    """``[fmt(x, nd) for x in values]`` in bulk."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0:
        return []
    b, _ = format_numbers(v, nd, post=np.ones(v.size, np.int64), post_table=("", " "))
    return b.decode("ascii").split(" ")[:v.size]


def interleave(seps, buf, ends):
    """``seps[0] + buf[0:ends[0]] + seps[1] + buf[ends[0]:ends[1]] + … + seps[-1]`` (bytes;
    ``len(seps) == len(ends) + 1``; seps are str or bytes)."""
    mv = memoryview(buf)
    e = np.asarray(ends, np.int64).tolist()
    s = [0] + e[:-1]
    parts = [None] * (2 * len(e) + 1)
    enc = [x.encode("utf-8") if isinstance(x, str) else x for x in seps]
    parts[0::2] = enc
    parts[1::2] = [mv[a:b] for a, b in zip(s, e)]
    return b"".join(parts)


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


# ---------------------------------------------------------------------------- bulk paths
def hex_colors(rgb):
    """``[hex_color(c) for c in rgb (S, 3)]`` in bulk."""
    rgb = np.asarray(rgb, dtype=float).reshape(-1, 3)
    if not len(rgb):
        return []
    k = np.rint(255 * rgb).astype(np.int64) @ np.array([65536, 256, 1])
    u, inv = np.unique(k, return_inverse=True)
    hs = ["#%06x" % int(x) for x in u]
    return [hs[i] for i in inv.reshape(-1).tolist()]


class PathItems:
    """Ordered subpaths to write: each is ``n`` points from ``pts`` starting at ``a``, a cubic
    chain or a polyline, closed or not, with ``head``/``tail`` text around its numbers.  Items
    are collected unordered with a sort key ``(rank, sub)`` and written in key order."""

    def __init__(self):
        self.parts = []          # (rank, sub, a, n, cubic, closed, heads, tails)

    def add(self, rank, sub, a, n, cubic, closed, heads, tails):
        m = len(heads)
        f = lambda x, dt: np.broadcast_to(np.asarray(x, dt), (m,)).copy()
        self.parts.append((f(rank, np.int64), f(sub, np.int64), f(a, np.int64), f(n, np.int64),
                           f(cubic, bool), f(closed, bool), list(heads), list(tails)))

    def ordered(self):
        cat = [np.concatenate([p[k] for p in self.parts]) if self.parts else np.zeros(0)
               for k in range(6)]
        heads = [h for p in self.parts for h in p[6]]
        tails = [t for p in self.parts for t in p[7]]
        order = np.lexsort((cat[1], cat[0]))
        ol = order.tolist()
        return ([c[order] for c in cat[2:]], [heads[i] for i in ol], [tails[i] for i in ol])


def render_items(items, pts, coord, pre_table, post_table, codes, preamble="", postamble=""):
    """Bytes of ``preamble + Σ head + numbers + tail + postamble`` over the ordered items.
    ``coord(P (m, 2)) -> (m, 2)`` maps points to output numbers; ``codes(l, cubic, closed) ->
    (pre (m, 2), post (m, 2))`` table indices for the x and y number of each point given its
    index ``l`` in the subpath (dots: a single open polyline point is written twice)."""
    (a, n, cubic, closed), heads, tails = items.ordered()
    dup = (n == 1) & ~closed
    m = n + dup
    cubic = cubic & (n >= 4)
    idx = _ranges(a, m)
    off = np.repeat(np.cumsum(m) - m, m)
    l = np.arange(len(idx)) - off
    idx = np.minimum(idx, np.repeat(a + n - 1, m))
    ic = np.repeat(cubic, m)
    pre, post = codes(l, ic, np.repeat(closed, m))
    vals = coord(pts[idx])
    buf, ends = format_numbers(vals.reshape(-1), 4, pre.reshape(-1), post.reshape(-1), pre_table, post_table)
    cum = np.cumsum(2 * m)
    e = np.where(cum > 0, ends[np.maximum(cum - 1, 0)] if len(ends) else 0, 0)
    seps = [preamble + (heads[0] if heads else "")]
    seps += [t + h for t, h in zip(tails[:-1], heads[1:])]
    seps.append((tails[-1] if tails else "") + postamble)
    return interleave(seps, buf, e)


def _ranges(starts, counts):
    from ..drawing import _ranges as r
    return r(starts, counts)


def outline_items(P, order_rank, var_idx, items, head_fill, tail_fill, head_ol, tail_ol, extra):
    """Add the items of the variable-width strokes ``var_idx`` (fill path unless ``head_fill``
    is None, then the outline polygons with sub-keys 1..k).
    Outline points are appended to ``extra`` (list of arrays) after ``len(P.pts)`` + already
    collected ones."""
    from ..drawing import _flatten
    base = len(P.pts) + sum(len(x) for x in extra)
    for i in var_idx.tolist():
        r = int(order_rank[i])
        a, b = int(P.start[i]), int(P.start[i + 1])
        if P.has_fill[i] and head_fill is not None:
            items.add(r, 0, a, b - a, bool(P.cubic[i]), True, [head_fill(i)], [tail_fill(i)])
        Pf, Wf = _flatten(P.pts[a:b], bool(P.cubic[i]), P.node_widths(i))
        polys = stroke_outline(Pf, Wf, closed=bool(P.closed[i]))
        if not polys:
            continue
        k = len(polys)
        starts, cnt = [], []
        for poly in polys:
            starts.append(base)
            cnt.append(len(poly))
            base += len(poly)
            extra.append(poly)
        hs = [head_ol(i, 0)] + [head_ol(i, j) for j in range(1, k)]
        ts = [tail_ol(i, j, k) for j in range(k)]
        items.add(r, np.arange(1, k + 1), starts, cnt, False, True, hs, ts)


from .svg import write_svg, svg_string          # noqa: E402
from .ps import write_ps, ps_string            # noqa: E402
from .png import write_png, rsvg_available, write_gray_png   # noqa: E402

__all__ = ["write_svg", "write_ps", "write_png", "svg_string", "ps_string", "stroke_outline",
           "rsvg_available", "write_gray_png", "write_text_atomic", "check_path", "fmt",
           "fmt_many", "format_numbers", "hex_colors"]
