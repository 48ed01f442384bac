"""``--frames`` on Dask from the command line: progress bar on a terminal, one summary JSON
(``--stats``), one error line per failing group of frames (exit 2), the other frames written."""
from __future__ import annotations

import os
import sys
import time

from ..core.errors import InputError, TextArtError
from .options import FarmOptions

__all__ = ["run_frames", "FramesFailed", "frame_ranges"]


class FramesFailed(TextArtError):
    """Some frames failed; the others were written (the message names each group)."""


def frame_ranges(frames):
    """``[1, 2, 3, 7]`` -> ``'1-3, 7'``."""
    fs = sorted(int(f) for f in frames)
    out, i = [], 0
    while i < len(fs):
        j = i
        while j + 1 < len(fs) and fs[j + 1] == fs[j] + 1:
            j += 1
        out.append(str(fs[i]) if i == j else f"{fs[i]}-{fs[j]}")
        i = j + 1
    return ", ".join(out)


def failure_message(failed):
    """One line for ``{frame: error}``: frames with the same error are grouped."""
    groups = {}
    for f, msg in sorted(failed.items()):
        groups.setdefault(msg, []).append(f)
    parts = [f"frame{'s' if len(fs) > 1 else ''} {frame_ranges(fs)}: {msg}" for msg, fs in groups.items()]
    return "; ".join(parts)


def _check(args, frames):
    if args.save:
        raise InputError("--save is not available with --workers / --scheduler (each frame is "
                         "rendered in its own process); render the frames, or drop --save.")
    if args.stats and "#" in args.stats:
        raise InputError("with --workers / --scheduler, --stats is one summary JSON: give a name "
                         "without #.")
    if not (args.svg or args.ps or args.png):
        raise InputError("--workers / --scheduler write frames: give --svg, --ps or --png.")


class _Bar:
    """tqdm on a terminal (stderr), nothing otherwise."""

    def __init__(self, total, initial=0):
        self.bar = None
        if total and sys.stderr.isatty():
            try:
                from tqdm import tqdm
                self.bar = tqdm(total=total, unit="frame", desc="textart frames", file=sys.stderr,
                                dynamic_ncols=True)
            except ImportError:
                self.bar = None

    def __call__(self, job, got):
        if self.bar is not None:
            self.bar.update(len(got))
            if job.failed:
                self.bar.set_postfix(failed=len(job.failed))

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run_frames(args, style, frames, t_start=None):
    """Render ``frames`` on Dask (see :class:`~.job.FrameJob`); returns the summary dict.
    Raises :class:`FramesFailed` (after writing the outputs and the summary) when frames
    failed."""
    from .job import FrameJob
    from ..core.pipeline import write_outputs
    _check(args, frames)
    job = FrameJob(args, frames, style, FarmOptions.from_args(args))
    bar = None
    try:
        job.start()
        bar = _Bar(job.total)
        job.wait(progress=bar)
    except KeyboardInterrupt:
        job.cancel()
        raise
    finally:
        if bar is not None:
            bar.close()
        job.close()
    summary = job.summary()
    if t_start is not None:
        summary["seconds"]["command"] = time.perf_counter() - t_start
    if args.stats:
        write_outputs(None, stats=args.stats, stats_data=summary)
    if job.failed:
        raise FramesFailed(failure_message(job.failed)
                           + (f" ({len(job.records)} other frame(s) written)" if job.records else ""))
    return summary
