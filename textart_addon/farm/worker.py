"""Local worker processes the farm starts itself (not through Dask's nannies): inside the
Blender *application* a worker must be a Blender process (``blender -b --python-expr ...``),
because the application's own Python has no importable bpy module and multiprocessing would
start that Python.  The worker joins the job's scheduler as a plain ``distributed.Worker`` (one
thread) and runs the same tasks (:mod:`.task`) as any other worker.

:func:`blender_command` is the application's command line, :func:`python_command` the same for
a Python with the bpy module (tests); :func:`main` runs inside the worker process.
"""
from __future__ import annotations

import os
import sys

__all__ = ["main", "blender_command", "python_command", "in_blender_application"]

_PKG = __name__.rsplit(".farm.", 1)[0]      # textart_addon, or the extension's package name


def in_blender_application():
    """True inside the Blender program (bpy is Blender's own, not the pip ``bpy`` module)."""
    bpy = sys.modules.get("bpy")
    app = getattr(bpy, "app", None)
    return bool(app is not None and not getattr(app, "module", False)
                and getattr(app, "binary_path", ""))


def _expr(address, name):
    """Python source run by a worker process: this process's ``sys.path`` (where TextArt and
    Dask were found), then :func:`main`."""
    paths = [os.path.abspath(p) for p in sys.path if p]
    return (f"import sys; sys.path[:0] = {paths!r}; "
            f"from {_PKG}.farm.worker import main; main({address!r}, {name!r})")


def blender_command(address, name):
    """``blender -b --factory-startup --python-expr ...`` joining the scheduler at ``address``."""
    import bpy
    return [bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1",
            "--python-expr", _expr(address, name)]


def python_command(address, name):
    """``python -c ...`` (a Python with the bpy module) joining the scheduler at ``address``."""
    return [sys.executable, "-c", _expr(address, name)]


def worker_config():
    """Dask settings of a worker process (see :func:`.job._local_config`)."""
    return {"distributed.worker.profile.enabled": False,
            "distributed.admin.tick.interval": "1s",
            "distributed.admin.system-monitor.interval": "2s"}


def main(address, name):
    """Run one single-threaded Dask worker until the scheduler or a signal stops it."""
    import asyncio
    import logging
    import dask
    import distributed
    dask.config.set(worker_config())
    logging.getLogger("distributed").setLevel(logging.CRITICAL)

    async def run():
        async with distributed.Worker(address, nthreads=1, name=name, memory_limit=0) as w:
            await w.finished()
    asyncio.run(run())
