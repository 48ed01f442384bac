"""Frame outputs on disk: which files a frame writes, whether they are complete (``--resume``),
and the temporary files a killed worker leaves behind.  No bpy, no Dask."""
from __future__ import annotations

import glob
import os
import struct
import xml.etree.ElementTree as ET
import zlib

from ..core.pipeline import frame_path

__all__ = ["frame_outputs", "output_complete", "frame_complete", "remove_stale_temporaries"]

KINDS = ("svg", "ps", "png")


def frame_outputs(args, frame):
    """``[(kind, path)]`` the CLI writes for ``frame`` (``####`` replaced)."""
    return [(k, frame_path(getattr(args, k), frame)) for k in KINDS if getattr(args, k, None)]


def output_complete(kind, path):
    """True when ``path`` is a whole file of ``kind``: the SVG parses as XML with an ``<svg>``
    root, the PostScript ends with ``%%EOF``, the PNG's chunks are intact up to ``IEND`` (CRCs
    checked)."""
    try:
        if not os.path.isfile(path) or os.path.getsize(path) == 0:
            return False
        if kind == "svg":
            return ET.parse(path).getroot().tag.rsplit("}", 1)[-1] == "svg"
        with open(path, "rb") as f:
            data = f.read()
    except (OSError, ET.ParseError):
        return False
    if kind == "ps":
        return data.startswith(b"%!") and data.rstrip().endswith(b"%%EOF")
    if kind == "png":
        return _png_complete(data)
    return False


def _png_complete(data):
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        return False
    i = 8
    while i + 12 <= len(data):
        n, = struct.unpack(">I", data[i:i + 4])
        tag = data[i + 4:i + 8]
        end = i + 12 + n
        if end > len(data):
            return False
        crc, = struct.unpack(">I", data[end - 4:end])
        if zlib.crc32(data[i + 4:end - 4]) & 0xFFFFFFFF != crc:
            return False
        if tag == b"IEND":
            return end == len(data)
        i = end
    return False


def frame_complete(args, frame):
    """True when every output of ``frame`` exists and is complete (and there is at least one)."""
    outs = frame_outputs(args, frame)
    return bool(outs) and all(output_complete(k, p) for k, p in outs)


def remove_stale_temporaries(args, frames, since):
    """Delete the ``.textart-*`` temporary files (of the kinds this job writes) that were left in
    the output folders by workers killed mid-write, modified at or after ``since`` (epoch
    seconds: this job's start).  Returns the paths removed."""
    dirs = {os.path.dirname(os.path.abspath(p)) for f in frames for _, p in frame_outputs(args, f)}
    removed = []
    for d in sorted(dirs):
        for kind in KINDS:
            for p in glob.glob(os.path.join(glob.escape(d), f".textart-*.{kind}")):
                try:
                    if os.path.getmtime(p) >= since - 1.0:
                        os.unlink(p)
                        removed.append(p)
                except OSError:
                    pass
    return removed
