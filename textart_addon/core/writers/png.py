"""PNG output: the SVG rasterised by ``rsvg-convert`` (librsvg; scripts/setup.sh installs it),
and a tiny pure-numpy grayscale PNG encoder for debug images (depth maps)."""
from __future__ import annotations

import os
import shutil
import struct
import subprocess
import tempfile
import zlib

import numpy as np

from ..errors import OutputError
from . import check_path
from . import hex_color
from . import write_text_atomic
from . import temp_dir_for
from . import replace_into


def rsvg_available():
    """Path of ``rsvg-convert`` or None."""
    return shutil.which("rsvg-convert")


def write_png(drawing, path, dpi=150, background=None, packed=None):
    """Rasterise ``drawing`` to ``path`` at ``dpi`` with rsvg-convert (atomic; raises
    :class:`OutputError` when rsvg-convert is missing or fails).  ``background``: RGB to put
    behind the drawing (default: the drawing's background, else white)."""
    from .svg import svg_string
    exe = rsvg_available()
    if exe is None:
        raise OutputError("rsvg-convert was not found; install librsvg2-bin (./scripts/setup.sh does) to write PNG files.")
    try:
        dpi = float(dpi)
    except (TypeError, ValueError):
        raise OutputError(f"PNG resolution must be a number of dots per inch, got {dpi!r}.") from None
    if not (np.isfinite(dpi) and 1 <= dpi <= 4800):
        raise OutputError(f"PNG resolution must be between 1 and 4800 dpi, got {dpi:g}.")
    text = svg_string(drawing, packed)
    p = check_path(path)
    bg = background if background is not None else (drawing.background or (1.0, 1.0, 1.0))
    fd, tmp = tempfile.mkstemp(prefix=".textart-", suffix=".png", dir=temp_dir_for(p))
    os.close(fd)
    try:
        r = subprocess.run([exe, "-d", f"{dpi:g}", "-p", f"{dpi:g}", "-f", "png",
                            "-b", hex_color(bg), "-o", tmp],
                           input=text.encode("utf-8"), capture_output=True, timeout=300)
        if r.returncode != 0:
            msg = r.stderr.decode("utf-8", "replace").strip().splitlines()
            raise OutputError(f"rsvg-convert failed: {msg[0].rstrip('.') if msg else 'exit code %d' % r.returncode}.")
        os.chmod(tmp, 0o644)
        replace_into(tmp, p)
    except subprocess.TimeoutExpired:
        raise OutputError("rsvg-convert took more than 300 s.") from None
    except OSError as e:
        raise OutputError(f"cannot write {p}: {e.strerror or e}.") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return p


def gray_png_bytes(img):
    """PNG bytes of ``img (H, W)`` floats in 0..1 (row 0 = top) or uint8."""
    a = np.asarray(img)
    if a.dtype != np.uint8:
        a = (np.clip(np.nan_to_num(a, nan=1.0), 0, 1) * 255 + 0.5).astype(np.uint8)
    H, W = a.shape
    raw = b"".join(b"\x00" + a[i].tobytes() for i in range(H))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def write_gray_png(path, img, bottom_up=False):
    """Write a grayscale image (``bottom_up=True`` for depth maps whose row 0 is the bottom)."""
    a = np.asarray(img)
    if bottom_up:
        a = a[::-1]
    return write_text_atomic(path, gray_png_bytes(a), binary=True)


__all__ = ["write_png", "rsvg_available", "gray_png_bytes", "write_gray_png"]
