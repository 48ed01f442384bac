"""Animation frames on Dask (``--frames 1-240 --workers N`` / ``--scheduler tcp://HOST:PORT``).

* :mod:`.options` — the farm's options and CLI flags (no Dask import),
* :mod:`.job`     — :class:`~.job.FrameJob`, the client: cluster, one task per frame, retries,
  resume, summary,
* :mod:`.task`    — the worker side: bpy, the open .blend, the serial CLI's code path per frame,
* :mod:`.outputs` — which files a frame writes and whether they are complete,
* :mod:`.cli`     — the command line's progress bar, summary JSON and error lines.

Dask is optional for the rest of TextArt: only this package imports it, when a job starts.
"""
from .options import FarmOptions, farm_requested

__all__ = ["FarmOptions", "farm_requested"]
