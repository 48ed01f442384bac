"""The batch CLI's file checks, before any work starts: every input is a readable regular file
within its size limit, every output can be written and names neither an input nor another
output (:mod:`textart_addon.core.files`)."""
from __future__ import annotations

from ..core.files import DEFAULT_LIMITS_MB, check_input_file, check_no_clobber, read_text_file
from ..core.pipeline import frame_path
from ..core.writers import check_path

OUTPUT_FLAGS = ("svg", "ps", "png", "stats", "save", "hpgl", "gcode")
INPUT_FLAGS = (("font", "font"), ("text_file", "text"), ("blend", "scene"), ("mesh", "mesh"))


def _limit(args, kind):
    raised = getattr(args, "max_input_mb", None)
    return max(DEFAULT_LIMITS_MB[kind], raised) if raised else DEFAULT_LIMITS_MB[kind]


def check_files(args, frames=None):
    """Check the inputs and outputs named by ``args``; returns the text to lay out (``--text``,
    or ``--text-file`` read within its limit).  Raises :class:`InputError` / ``OutputError``."""
    first = frames[0] if frames else 0
    outputs = {}
    for name in OUTPUT_FLAGS:
        p = getattr(args, name, None)
        if p:
            outputs["--" + name] = check_path(frame_path(p, first))
    inputs = {}
    for name, kind in INPUT_FLAGS:
        p = getattr(args, name, None)
        if p:
            flag = "--" + name.replace("_", "-")
            inputs[flag] = check_input_file(p, flag, _limit(args, kind))
    check_no_clobber(outputs, inputs)
    text = getattr(args, "text", None)
    if getattr(args, "text_file", None):
        text = read_text_file(args.text_file, "--text-file", _limit(args, "text"))
    return text
