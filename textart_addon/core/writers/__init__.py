"""Writers: SVG, PostScript / EPS, PNG (via rsvg-convert).

Every writer validates the whole drawing first, then writes to a temporary file in the target
directory and renames it into place, so a failure never leaves a partial file.  Given a text
stream instead of a path, the text is written to the stream only after it is complete.
Output is deterministic (no timestamps; fixed number formatting).
"""
from __future__ import annotations

import io
import os
import re
import tempfile

import numpy as np

from ..drawing import index_ranges as _ranges
from ..errors import OutputError
from ..files import is_special  # noqa: F401  (re-exported)


_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f\ud800-\udfff\ufffe\uffff]")


def clean_name(name, line=False):
    """``name`` (an object, layer or title string) safe for every writer: characters XML 1.0
    forbids (control characters, lone surrogates, U+FFFE/FFFF) become U+FFFD; with ``line``,
    line breaks become spaces too (PostScript comments end at a newline)."""
    s = _NOT_XML.sub("\ufffd", str(name))
    return " ".join(s.splitlines()) if line else s


def fmt(x, nd=4):
    """Deterministic short decimal: fixed ``nd`` decimals, trailing zeros stripped, no '-0'."""
    s = f"{float(x):.{nd}f}".rstrip("0").rstrip(".")
    if s in ("-0", "", "-"):
        s = "0"
    return s


# ---------------------------------------------------------------------------- bulk numbers
_I4 = np.arange(10000)
_DIG4 = (48 + (_I4[:, None] // np.array([1000, 100, 10, 1])) % 10).astype(np.uint8)    # (10000, 4) "0000".."9999"
_TZ4 = np.zeros(10000, np.int8)                      # trailing zeros of i (0 for i = 0)
for _p in (10, 100, 1000):
    _TZ4[1:] += (_I4[1:] % _p == 0)
# the same digits with the leading zeros as NUL bytes ("0" keeps its one digit): integer parts
_DIG4Z = np.where(np.arange(4) >= (3 - (_I4 >= 10).astype(int) - (_I4 >= 100) - (_I4 >= 1000))[:, None],
                  _DIG4, 0).astype(np.uint8)
del _I4, _p
_FRAC = {}


def _frac_table(nd):
    """``(10**nd, nd)`` uint8: the ``nd`` decimals of each fraction with the trailing zeros as
    NUL bytes (all NUL for 0)."""
    t = _FRAC.get(nd)
    if t is None:
        f = np.arange(10 ** nd)
        nf = np.where(f == 0, 0, nd - _TZ4[f])
        t = _FRAC[nd] = np.where(np.arange(nd) < nf[:, None], _DIG4[f][:, 4 - nd:], 0).astype(np.uint8)
    return t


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
    ptab, plen = _byte_table(pre_table)
    qtab, qlen = _byte_table(post_table)
    if any("\0" in x for x in list(pre_table) + list(post_table) if isinstance(x, str)):
        raise ValueError("number separators must not contain NUL characters")
    neg = R < 0
    ip, fp = np.divmod(np.abs(R), 10 ** nd)
    D = len(str(int(ip.max())))
    ndig = np.ones(n, np.intp)
    for k in range(1, D):
        ndig += ip >= 10 ** k
    nf = np.where(fp == 0, 0, nd - _TZ4[fp])
    P, Q = ptab.shape[1], qtab.shape[1]
    if nd == 4 and D <= 4 and P <= 3 and Q <= 3:
        out = _words4(ptab, qtab, pre, neg, ip, fp, post)
    else:
        out = _rows(ptab, qtab, pre, neg, ip, fp, post, nd, D, ndig)
    lengths = plen[pre] + neg + ndig + (nf > 0) + nf + qlen[post]
    ends = np.cumsum(lengths, dtype=np.int64)
    return out, ends


def _as_words(rows):
    """``(k, 8)`` uint8 -> ``(k,)`` uint64 with those bytes in memory order."""
    return np.ascontiguousarray(rows, dtype=np.uint8).view(np.uint64).reshape(-1)


_W4 = {}


def _word_tables():
    """uint64 tables of the 4-decimal fast path: integer part ``i < 10000`` in bytes 4..7
    (leading zeros NUL), ``'.'`` + the decimals of ``f < 10000`` in bytes 0..4 (trailing zeros
    NUL, all NUL for 0), the minus sign in byte 3."""
    if not _W4:
        t = np.zeros((10000, 8), np.uint8)
        t[:, 4:] = _DIG4Z
        _W4["int"] = _as_words(t)
        t = np.zeros((10000, 8), np.uint8)
        t[1:, 0] = 46
        t[:, 1:5] = _frac_table(4)
        _W4["frac"] = _as_words(t)
        _W4["minus"] = _as_words(np.array([[0, 0, 0, 45, 0, 0, 0, 0]]))[0]
    return _W4


def _words4(ptab, qtab, pre, neg, ip, fp, post):
    """The text of numbers with 4 decimals, ``|x| < 10000`` and separators of at most 3 bytes:
    two 8-byte words per number, ``[pre, -][integer]`` and ``[. decimals][post]``, gathered
    whole from tables; the NULs deleted."""
    w = _word_tables()
    pt = np.zeros((len(ptab), 8), np.uint8)
    pt[:, :ptab.shape[1]] = ptab
    qt = np.zeros((len(qtab), 8), np.uint8)
    qt[:, 5:5 + qtab.shape[1]] = qtab
    rows = np.empty((len(ip), 2), np.uint64)
    rows[:, 0] = _as_words(pt).take(pre) | w["int"].take(ip) | neg.astype(np.uint64) * w["minus"]
    rows[:, 1] = w["frac"].take(fp) | _as_words(qt).take(post)
    return rows.tobytes().translate(None, b"\0")


def _rows(ptab, qtab, pre, neg, ip, fp, post, nd, D, ndig):
    """The general layout: one row per number, every byte fmt() leaves out a NUL."""
    n, P, Q = len(ip), ptab.shape[1], qtab.shape[1]
    # one row per number: [pre][-][integer digits, right-aligned][.][decimals][post], every byte
    # that fmt() leaves out a NUL; the rows' bytes with the NULs deleted are the text
    M = np.empty((n, P + 1 + D + 1 + nd + Q), np.uint8)
    M[:, :P] = ptab[pre]
    M[:, P] = 45 * neg                              # '-'
    if D <= 4:
        M[:, P + 1:P + 1 + D] = _DIG4Z[ip][:, 4 - D:]
    else:
        C = (D + 3) // 4
        chunks, q = [], ip
        for c in range(C - 1):
            q, rch = np.divmod(q, 10000)
            chunks.append(_DIG4[rch])
        chunks.append(_DIG4[q])
        dig = np.concatenate(chunks[::-1], axis=1)[:, 4 * C - D:]
        M[:, P + 1:P + 1 + D] = dig * (np.arange(D) >= (D - ndig)[:, None])
    o = P + 1 + D
    M[:, o] = 46 * (fp != 0)                        # '.'
    M[:, o + 1:o + 1 + nd] = _frac_table(nd)[fp]
    M[:, o + 1 + nd:] = qtab[post]
    return M.tobytes().translate(None, b"\0")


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
    try:                          # all str (the writers' case): one encode, split at NULs
        enc = "\0".join(seps).encode("utf-8").split(b"\0")
    except TypeError:
        enc = None
    if enc is None or len(enc) != len(seps):     # bytes among them, or NULs inside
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


def temp_dir_for(path):
    """Directory for the temporary file of ``path``: next to it (same file system, so the rename
    is atomic), or the system temp directory for special files (:func:`is_special`)."""
    if is_special(path):
        return tempfile.gettempdir()
    return os.path.dirname(os.path.abspath(path)) or "."


def replace_into(tmp, path):
    """Move the finished temporary file ``tmp`` to ``path``: an atomic rename for regular files;
    for special files (devices, FIFOs) the bytes are copied into it.  Raises ``OSError``."""
    if not is_special(path):
        os.replace(tmp, path)
        return
    import shutil
    try:
        with open(tmp, "rb") as src, open(path, "wb") as dst:
            shutil.copyfileobj(src, dst)
    finally:
        try:
            os.unlink(tmp)
        except OSError:
            pass


def write_text_atomic(path_or_stream, text, binary=False):
    """Write ``text`` (str, or bytes with ``binary``) to a stream or atomically to a path
    (:func:`write_chunks_atomic`)."""
    if hasattr(path_or_stream, "write"):
        path_or_stream.write(text)
        return None
    return write_chunks_atomic(path_or_stream, [text if binary else text.encode("utf-8")])


# ---------------------------------------------------------------------------- outlines
def stroke_outline(points, widths, closed=False, arc_step_deg=30.0, miter_limit=2.0):
    """Filled outline polygons of one variable-width centreline (see :mod:`.outline`).

    ``points (n, 2)``, ``widths (n,)`` full widths.  Returns a list of ``(m, 2)`` closed polygons
    (fill them with the nonzero rule): one for an open stroke (sides, round caps), two rings for
    a closed one, a circle for a single point (none when its width is 0)."""
    from .outline import outlines
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    Wd = np.broadcast_to(np.asarray(widths, dtype=float).reshape(-1), (len(P),))
    q, ps, _, _ = outlines(P, np.array([0, len(P)]), Wd, np.array([bool(closed)]),
                           arc_step_deg=arc_step_deg, miter_limit=miter_limit)
    return [q[ps[j]:ps[j + 1]] for j in range(len(ps) - 1)]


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
    return b"".join(render_items_chunks(items, pts, coord, pre_table, post_table, codes,
                                        preamble, postamble))


CHUNK_POINTS = 1 << 17      # points formatted at a time by the streaming writers (~3 MB of text)


def render_items_chunks(items, pts, coord, pre_table, post_table, codes, preamble="", postamble="",
                        chunk=CHUNK_POINTS):
    """:func:`render_items` as an iterator of byte chunks of about ``chunk`` points each (their
    concatenation is the same bytes), so a writer streams a big drawing to its file with
    bounded memory.  The items are ordered up front; the numbers are formatted per chunk."""
    (a, n, cubic, closed), heads, tails = items.ordered()
    N = len(heads)
    if N == 0:
        yield (preamble + postamble).encode("utf-8")
        return
    m = n + ((n == 1) & ~closed)
    cum = np.cumsum(m)
    i0 = 0
    while i0 < N:
        base = int(cum[i0 - 1]) if i0 else 0
        i1 = min(N, max(int(np.searchsorted(cum, base + chunk, side="right")), i0 + 1))
        yield _render_slice(a[i0:i1], n[i0:i1], cubic[i0:i1], closed[i0:i1], heads[i0:i1],
                            tails[i0:i1], pts, coord, pre_table, post_table, codes,
                            preamble if i0 == 0 else "", postamble if i1 == N else "")
        i0 = i1


def _render_slice(a, n, cubic, closed, heads, tails, pts, coord, pre_table, post_table, codes,
                  preamble, postamble):
    """Bytes of one run of ordered items (see :func:`render_items`)."""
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


def write_chunks_atomic(path, chunks):
    """Write the byte chunks of an iterator to ``path`` atomically (a temporary file next to it,
    renamed into place when every chunk is written; nothing is left behind on failure)."""
    p = check_path(path)
    fd, tmp = tempfile.mkstemp(prefix=".textart-", suffix=".tmp", dir=temp_dir_for(p))
    try:
        with os.fdopen(fd, "wb") as f:
            for c in chunks:
                f.write(c)
        os.chmod(tmp, 0o644)
        replace_into(tmp, p)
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


def outline_items(P, order_rank, var_idx, items, head_fill, tail_fill, head_ol, tail_ol, extra):
    """Add the items of the variable-width strokes ``var_idx`` (fill path unless ``head_fill``
    is None, then the outline polygons with sub-keys 1..k), all strokes at once.
    Outline points are appended to ``extra`` (list of arrays) after ``len(P.pts)`` + already
    collected ones."""
    from .outline import flatten_packed, outlines
    var_idx = np.asarray(var_idx, np.int64)
    base = len(P.pts) + sum(len(x) for x in extra)
    if head_fill is not None:
        fi = var_idx[P.has_fill[var_idx]]
        if fi.size:
            items.add(order_rank[fi], 0, P.start[fi], np.diff(P.start)[fi], P.cubic[fi], True,
                      [head_fill(i) for i in fi.tolist()], [tail_fill(i) for i in fi.tolist()])
    Pf, sf, Wf = flatten_packed(P, var_idx)
    q, ps, owner, sub = outlines(Pf, sf, Wf, P.closed[var_idx])
    if not len(owner):
        return
    extra.append(q)
    own = var_idx[owner]
    k = np.bincount(owner, minlength=len(var_idx))[owner]
    ol, sl, kl = own.tolist(), sub.tolist(), k.tolist()
    items.add(order_rank[own], sub + 1, base + ps[:-1], np.diff(ps), False, True,
              [head_ol(i, j) for i, j in zip(ol, sl)],
              [tail_ol(i, j, kk) for i, j, kk in zip(ol, sl, kl)])


from .svg import write_svg, svg_string          # noqa: E402
from .ps import write_ps, ps_string            # noqa: E402
_PNG = ("write_png", "rsvg_available", "write_gray_png")


def __getattr__(name):
    """The PNG writer (``subprocess`` for rsvg-convert) is imported on first use: an SVG or PS
    run does not pay for it."""
    if name in _PNG:
        from . import png
        return getattr(png, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["write_svg", "write_ps", "write_png", "svg_string", "ps_string", "stroke_outline",
           "rsvg_available", "write_gray_png", "write_text_atomic", "check_path", "fmt",
           "fmt_many", "format_numbers", "hex_colors"]
