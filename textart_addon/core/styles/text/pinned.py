"""A text layout pinned over an animation (issue 11: stable animation).

The layout of the first frame -- every glyph's affine font -> (u, v) map, its parametric centre,
the surface it lies on -- is kept as a :class:`PinnedLayout`, keyed by the *identity* of each
surface (its name, the strokes' ``source``) and that surface's parameter domain.  Later frames
re-compose exactly the same glyphs onto their own evaluated surfaces: the same (u, v) placement
on a moved or deformed surface, so the text sticks to it.  Visibility, shading and composition
stay per frame.

The object is small and self-contained (numpy arrays + names): ``to_bytes`` / ``from_bytes`` (an
``.npz`` without pickled objects) and ``save`` / ``load`` carry it to the frame tasks of a farm.
"""
from __future__ import annotations

import io
import json
import warnings
from dataclasses import dataclass, replace

import numpy as np

from ...errors import InputError
from .layout import Layout

__all__ = ["PinnedLayout", "as_pinned", "layout_digest"]

_ARRAYS = ("surface", "glyph", "line", "affine", "center_uv", "line_surface", "line_across",
           "line_mid", "line_length", "line_capacity", "line_scale")
_FORMAT = "textart-pinned-layout-1"


@dataclass(frozen=True)
class PinnedLayout:
    """The :class:`~.layout.Layout` of one frame with the identity of its surfaces.

    ``layout``: the glyphs (``surface`` indexes ``names``); ``names`` (ns,) the surface of every
    index; ``domains`` (ns, 2, 2) their parameter domains ((u0, u1), (v0, v1)) when laid out;
    ``frame``: the frame it comes from (or None)."""
    layout: Layout
    names: tuple
    domains: np.ndarray
    frame: int | None = None

    @property
    def n_glyphs(self):
        return self.layout.n_glyphs

    @property
    def line_height(self):
        return float(self.layout.line_height)

    @classmethod
    def of(cls, layout, names, surfaces, frame=None):
        """Pin ``layout`` laid out on ``surfaces`` named ``names``."""
        dom = np.array([np.asarray(s.domain, dtype=float).reshape(2, 2) for s in surfaces])
        return cls(layout, tuple(str(n) for n in names), dom.reshape(-1, 2, 2),
                   None if frame is None else int(frame))

    # ------------------------------------------------------------------ re-use on a frame
    def layout_for(self, names, surfaces):
        """The pinned glyphs on this frame's ``surfaces`` (named ``names``): a Layout whose
        ``surface`` indexes ``surfaces``; a surface whose parameter domain changed gets its
        glyphs mapped affinely onto the new domain. Glyphs of pinned surfaces missing now are
        dropped, and surfaces not in the pin get no text (one warning each way)."""
        lay = self.layout
        index = {str(n): i for i, n in enumerate(names)}
        remap = np.array([index.get(n, -1) for n in self.names], dtype=np.int64)
        missing = [n for n, r in zip(self.names, remap) if r < 0]
        new = sorted(set(index) - set(self.names))
        if missing:
            warnings.warn(f"the pinned text layout has {len(missing)} surface(s) not in this frame "
                          f"(e.g. {missing[0]!r}): their text is left out.", stacklevel=3)
        if new:
            warnings.warn(f"{len(new)} surface(s) of this frame are not in the pinned text layout "
                          f"(e.g. {new[0]!r}): they get no text (use --frame-layout per-frame).",
                          stacklevel=3)
        g_keep = remap[lay.surface] >= 0
        l_keep = remap[lay.line_surface] >= 0
        A = lay.affine[g_keep].copy()
        cen = lay.center_uv[g_keep].copy()
        gs = remap[lay.surface[g_keep]]
        for k, i in enumerate(remap):
            if i < 0:
                continue
            old = self.domains[k]
            cur = np.asarray(surfaces[i].domain, dtype=float).reshape(2, 2)
            if np.allclose(old, cur, rtol=0, atol=1e-12 * max(1.0, np.abs(old).max())):
                continue
            sel = gs == i
            scale = (cur[:, 1] - cur[:, 0]) / np.where(old[:, 1] != old[:, 0],
                                                       old[:, 1] - old[:, 0], 1.0)
            shift = cur[:, 0] - old[:, 0] * scale
            A[sel] *= scale[None, :, None]
            A[sel, :, 2] += shift
            cen[sel] = cen[sel] * scale + shift
        line_new = np.cumsum(l_keep) - 1              # old line -> new line index
        gi = np.flatnonzero(g_keep)
        return replace(
            lay, surface=gs, glyph=lay.glyph[g_keep], line=line_new[lay.line[g_keep]],
            affine=A, center_uv=cen, chars=[lay.chars[i] for i in gi.tolist()],
            line_surface=remap[lay.line_surface[l_keep]],
            **{k: getattr(lay, k)[l_keep] for k in ("line_across", "line_mid", "line_length",
                                                     "line_capacity", "line_scale")},
            line_text=[t for t, k in zip(lay.line_text, l_keep) if k],
            word_lengths=[w for w, k in zip(lay.word_lengths, l_keep) if k]
            if len(lay.word_lengths) == l_keep.size else [],
            strips=_strips_for(lay.strips, remap, len(surfaces)),
            line_flip=None if lay.line_flip is None else np.asarray(lay.line_flip)[l_keep],
            line_mirror=None if lay.line_mirror is None else np.asarray(lay.line_mirror)[l_keep])

    # ------------------------------------------------------------------ serialisation
    def to_bytes(self):
        """The layout as ``.npz`` bytes (arrays and a JSON header; nothing pickled; not compressed:
        ~95 bytes a glyph, written in ~1 ms per 1,000 glyphs, five times faster than zipped)."""
        lay = self.layout
        head = {"format": _FORMAT, "names": list(self.names), "frame": self.frame,
                "glyph_names": list(lay.glyph_names), "chars": list(lay.chars),
                "line_text": list(lay.line_text), "line_height": float(lay.line_height),
                "font_scale": float(lay.font_scale)}
        arrays = {k: np.asarray(getattr(lay, k)) for k in _ARRAYS}
        for k in ("line_flip", "line_mirror"):
            if getattr(lay, k) is not None:
                arrays[k] = np.asarray(getattr(lay, k), dtype=bool)
        buf = io.BytesIO()
        np.savez(buf, header=np.frombuffer(json.dumps(head).encode(), np.uint8),
                            domains=self.domains, **arrays)
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data):
        """Inverse of :meth:`to_bytes`; bad data raises :class:`InputError`."""
        try:
            with np.load(io.BytesIO(bytes(data)), allow_pickle=False) as z:
                head = json.loads(z["header"].tobytes().decode())
                if head.get("format") != _FORMAT:
                    raise ValueError(f"format {head.get('format')!r}")
                arr = {k: z[k] for k in z.files if k not in ("header", "domains")}
                domains = z["domains"].astype(float)
        except (ValueError, KeyError, OSError, TypeError, UnicodeDecodeError) as e:
            raise InputError(f"not a TextArt pinned layout ({e}).") from None
        lay = Layout(glyph_names=list(head["glyph_names"]), chars=list(head["chars"]),
                     line_text=list(head["line_text"]), line_height=float(head["line_height"]),
                     font_scale=float(head["font_scale"]),
                     line_flip=arr.pop("line_flip", None), line_mirror=arr.pop("line_mirror", None),
                     **{k: arr[k] for k in _ARRAYS})
        n = len(head["names"])
        if domains.shape != (n, 2, 2) or lay.surface.size and (lay.surface.max() >= n
                                                                 or lay.surface.min() < 0):
            raise InputError("not a TextArt pinned layout (inconsistent surfaces).")
        return cls(lay, tuple(head["names"]), domains, head.get("frame"))

    def save(self, path):
        """Write :meth:`to_bytes` to ``path`` (a temporary file renamed into place)."""
        from ...writers import write_text_atomic
        write_text_atomic(path, self.to_bytes(), binary=True)

    @classmethod
    def load(cls, path):
        try:
            with open(path, "rb") as fh:
                return cls.from_bytes(fh.read())
        except OSError as e:
            raise InputError(f"cannot read the pinned layout {path}: {e.strerror or e}.") from None

    def __getstate__(self):                   # pickling (Dask) carries the compact bytes
        return {"b": self.to_bytes()}

    def __setstate__(self, state):
        other = PinnedLayout.from_bytes(state["b"])
        for k in ("layout", "names", "domains", "frame"):
            object.__setattr__(self, k, getattr(other, k))


def _strips_for(strips, remap, n):
    """Per current surface: the pinned surface's (axis_across, cuts), or no strips."""
    out = [(1, np.zeros(0))] * n
    if len(strips) == remap.size:
        for k, i in enumerate(remap.tolist()):
            if i >= 0:
                out[i] = strips[k]
    return out


def layout_digest(layout, names):
    """Short hash of where every glyph is: its surface's name, glyph, (u, v) centre and affine
    map (exact bytes). Frames sharing one pinned layout (same domains) have the same digest."""
    import hashlib
    h = hashlib.sha256()
    order = sorted(set(layout.surface.tolist()), key=lambda i: str(names[i]))
    rank = np.zeros(max(len(names), 1), dtype=np.int64)
    rank[order] = np.arange(len(order))                    # surface by name, not by index
    h.update("\0".join(str(names[i]) for i in order).encode())
    for a in (rank[layout.surface], layout.glyph, layout.center_uv, layout.affine):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def as_pinned(value):
    """A PinnedLayout from the option's value (a PinnedLayout, its bytes, or None)."""
    if value is None or isinstance(value, PinnedLayout):
        return value
    if isinstance(value, (bytes, bytearray, memoryview)):
        return PinnedLayout.from_bytes(value)
    raise InputError(f"pinned_layout must be a PinnedLayout or its bytes, got {type(value).__name__}.")
