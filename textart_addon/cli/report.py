"""Warnings for the user, as the CLI prints them: one ``textart: warning: …`` line each, never
Python's raw ``file:line: UserWarning`` form; repeats of one kind
(:class:`~textart_addon.core.errors.TextArtWarning` with a ``group``) become one summary line."""
from __future__ import annotations

import contextlib
import sys
import warnings

from ..core.errors import TextArtWarning

MAX_ITEMS = 8


def _one_line(text):
    return " ".join(str(text).split())


def summary_lines(records):
    """``warnings.WarningMessage`` records -> the lines to print (order of first appearance)."""
    groups, plain = {}, []
    for r in records:
        m = r.message
        if isinstance(m, TextArtWarning) and m.group:
            groups.setdefault(m.group, [])
            if m.item is not None and m.item not in groups[m.group]:
                groups[m.group].append(m.item)
            if m.group not in plain:
                plain.append(m.group)
        else:
            text = _one_line(m)
            if text not in plain:
                plain.append(text)
    out = []
    for key in plain:
        if key in groups:
            items = [i for i in groups[key] if i != "more"]
            more = "more" in groups[key] or len(items) > MAX_ITEMS
            shown = ", ".join(items[:MAX_ITEMS]) + (", …" if more else "")
            out.append(f"textart: warning: {key}: {shown}." if shown else f"textart: warning: {key}.")
        else:
            out.append(f"textart: warning: {key.rstrip('.')}.")
    return out


@contextlib.contextmanager
def user_warnings(stream=None):
    """Collect every warning raised inside the block and print the summary lines on ``stream``
    (stderr) when it ends, whether it succeeded or failed."""
    with warnings.catch_warnings(record=True) as records:
        warnings.simplefilter("always")
        try:
            yield records
        finally:
            for line in summary_lines(records):
                print(line, file=stream or sys.stderr)


@contextlib.contextmanager
def quiet_stdout():
    """Keep Blender's own log lines ("Read blend: …", "Saved: '…'", render progress), which its C
    code writes to file descriptor 1, off standard output for the duration of the block
    (``TEXTART_DEBUG=1`` keeps them).  Python's ``sys.stdout`` is redirected with it."""
    import os
    if os.environ.get("TEXTART_DEBUG"):
        yield
        return
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
