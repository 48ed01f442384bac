"""Client side of the frame farm: a :class:`FrameJob` spreads ``--frames`` over Dask workers.

One task per frame (:func:`.task.render_frame`).  Text frames share one layout: the first frame
is rendered first and every other frame's task depends on its task (:func:`.task.
render_after_layout`), whose record carries the line height and the pinned glyphs, so the text
does not jump when the surfaces move.  No call waits without a limit (:data:`RESULT_TIMEOUT`,
:data:`CALL_TIMEOUT`).  A worker that dies has its frames re-run
elsewhere by the scheduler (``distributed.scheduler.allowed-failures`` = ``retries`` on a local
cluster); a frame that fails is recorded with its one-line error and the others go on.

The job is polled (:meth:`FrameJob.poll`), so the CLI's progress loop and Blender's modal
operator drive the same code.
"""
from __future__ import annotations

import logging
import os
import sys
import time
import uuid

from ..core.errors import InputError, RenderError
from .options import FarmOptions
from .outputs import frame_complete, remove_stale_temporaries

__all__ = ["FrameJob", "default_workers"]

# depth passes each idle worker renders ahead while the layout frame renders (a teapot frame:
# depth pass ~0.4 s of ~0.8 s, so two fill the wait)
PREFETCH_FRAMES = 2

# Every call that waits on the cluster has a limit (a worker that dies holding a finished task's
# result makes a plain ``Future.result()`` wait forever: the result is lost with it, and a task
# pinned to that worker is never run again).
RESULT_TIMEOUT = 10.0      # s: fetching a finished task's record from its worker
CALL_TIMEOUT = 30.0        # s: a call to the scheduler (worker list, retry counts, close)


def default_workers():
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _import_distributed():
    try:
        import distributed
        return distributed
    except ImportError as e:
        from .worker import in_blender_application
        where = ("into Blender's own Python (" + sys.executable + " -m pip install ...)"
                 if in_blender_application() else "(the pinned version of requirements.txt)")
        raise InputError(f"rendering frames on workers needs Dask ({e}); install "
                         f"'dask[distributed]' {where}.") from None


def _worker_addresses(dask_scheduler=None):
    """On the scheduler: the addresses of its workers, in the order they joined."""
    return list(dask_scheduler.workers)


def _suspicious(keys, dask_scheduler=None):
    """On the scheduler: times each task's worker died while it ran (its re-runs)."""
    tasks = dask_scheduler.tasks
    return {k: int(getattr(tasks[k], "suspicious", 0)) for k in keys if k in tasks}


def _blend_path(args):
    p = args.blend
    if not p:
        import bpy  # the CLI inside Blender: the open, saved file
        p = bpy.data.filepath
        if not p or bpy.data.is_dirty:
            raise InputError("--workers / --scheduler need --blend FILE (or a saved, unmodified "
                             "open file): the workers open the file themselves.")
    p = os.path.abspath(p)
    if not os.path.isfile(p):
        raise InputError(f"blend file {p} does not exist.")
    if not os.access(p, os.R_OK):
        raise InputError(f"cannot read blend file {p}.")
    return p


def _tail(log, n=300):
    """The last line of a worker's stderr file (one line, at most ``n`` characters)."""
    try:
        log.seek(0)
        lines = [ln for ln in log.read().decode(errors="replace").splitlines() if ln.strip()]
    except OSError:
        lines = []
    return (lines[-1].strip()[-n:] if lines else "it exited at once").rstrip(".")


def _absolute(args):
    """A copy of ``args`` whose file paths are absolute (the workers may run elsewhere)."""
    import copy
    a = copy.copy(args)
    for k in ("svg", "ps", "png", "font", "text_file"):
        if getattr(a, k, None):
            setattr(a, k, os.path.abspath(getattr(a, k)))
    return a


def _local_config(retries):
    """Dask settings of a local cluster.  Worker processes are forked from this process when it
    has not imported bpy (Linux): they start with Dask and TextArt already imported, and import
    bpy themselves (spawned otherwise: Blender's state must not be copied).  One BLAS thread per
    worker as Dask does, but without its ``MALLOC_TRIM_THRESHOLD_=65536`` (trimming the heap on
    every free costs ~0.35 s of system time per teapot frame).  The worker's statistical
    profiler (a thread taking the GIL every 10 ms) and the 20 ms event-loop health tick are off /
    slowed: a frame task holds the GIL most of the time.  Blender's render threads are left as the
    file sets them (a Cycles depth pass on one thread costs 0.6 CPU-s, on two 0.42: measured)."""
    fork = sys.platform.startswith("linux") and "bpy" not in sys.modules
    return {"distributed.scheduler.allowed-failures": int(retries),
            "distributed.worker.multiprocessing-method": "fork" if fork else "spawn",
            "distributed.worker.profile.enabled": False,
            "distributed.admin.tick.interval": "1s",
            "distributed.admin.system-monitor.interval": "2s",
            "distributed.nanny.pre-spawn-environ": {
                "OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}}


def frame_ranges_of(frames):
    from .cli import frame_ranges
    return frame_ranges(sorted(set(frames))) or "none"


class FrameJob:
    """``frames`` of ``args.blend`` on Dask.  ``style``: the resolved style name; ``options``:
    a :class:`FarmOptions`.  Use :meth:`start`, then :meth:`poll` until :attr:`done`, then
    :meth:`summary` and :meth:`close` (or :meth:`cancel`)."""

    def __init__(self, args, frames, style, options=None, worker_command=None):
        self.options = options or FarmOptions()
        # local workers: None = Dask's worker processes; else ``worker_command(scheduler_address,
        # name) -> argv`` of processes this job starts (the Blender application: .worker)
        self.worker_command = worker_command
        self._procs = []              # (Popen, stderr file) of the worker processes started here
        self._restarts = 0
        self.args = _absolute(args)
        self.frames = [int(f) for f in frames]
        self.style = style
        self.blend = _blend_path(args)
        self.records = {}             # frame -> task record (see task.render_frame)
        self.skipped = []
        self.failed = {}              # frame -> one-line error
        self.retries = {}             # frame -> re-runs after worker deaths
        self.pending = {}             # future -> (frame, role)
        self.layout = None            # {"line_height": ...} once known, {} when not needed
        self.layout_frame = None
        self._layout_fut = None       # the layout frame's task (its record: the frames' input)
        self._round = 0               # layout rounds (a layout frame that fails: the next one)
        self.client = self.cluster = None
        self.cancelled = False
        self.seconds = {}
        self._warm = []
        self._hint = {}               # frame -> worker holding its prefetched depth pass
        self.prefetched = {}          # frame -> prefetch record (see task.prefetch_depth)
        self.stale_removed = []
        self._todo = []
        self._t0 = time.perf_counter()
        self._epoch0 = time.time()
        self._tag = uuid.uuid4().hex[:8]
        self._progress_t = self._stall_check_t = time.perf_counter()
        self._no_workers_since = None

    # ------------------------------------------------------------------ set-up
    def start(self):
        """Check resumable frames, start / reach the cluster, submit the first tasks."""
        if self.options.resume:
            self.skipped = [f for f in self.frames if frame_complete(self.args, f)]
        done = set(self.skipped)
        self._todo = [f for f in self.frames if f not in done]
        t = time.perf_counter()
        self._connect()
        self.seconds["cluster"] = time.perf_counter() - t
        self._t_submit = time.perf_counter()
        pin = getattr(self.args, "frame_layout", None) in (None, "first")   # placement too
        needs_layout = (self.style == "text" and (pin or getattr(self.args, "line_height", None)
                                                  is None) and len(self.frames) > 1 and self._todo)
        if needs_layout:
            workers = self._warm_up()
            self.layout_frame = self.frames[0]
            self._prefetch(workers[1:])         # (before: the frames are sent where it is)
            self._layout_round(self.frames[0], workers[:1])
        else:
            self.layout = {}
            self._submit(self._todo)
        return self

    def _connect(self):
        distributed = _import_distributed()
        import dask
        o = self.options
        if o.scheduler:
            addr = o.scheduler if "://" in o.scheduler else "tcp://" + o.scheduler
            try:
                self.client = distributed.Client(addr, timeout=o.connect_timeout,
                                                 set_as_default=False)
                self.client.wait_for_workers(1, timeout=o.connect_timeout)
            except (OSError, TimeoutError, ValueError) as e:
                self.close()
                why = " ".join(str(e).split()) or type(e).__name__
                raise InputError(f"cannot use the Dask scheduler at {o.scheduler}: {why}.") from None
            return
        n = int(o.workers or default_workers())
        dask.config.set(_local_config(o.retries))
        if self.worker_command is None:
            from .worker import in_blender_application, blender_command
            if in_blender_application():
                self.worker_command = blender_command
        own = self.worker_command is not None       # worker processes started here, not by Dask
        self.cluster = distributed.LocalCluster(
            n_workers=0 if own else n, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None, memory_limit=0,
            # Dask's own log lines (a heartbeat racing the shutdown, a worker that died) are not
            # the user's: the summary records retries and every frame's error
            silence_logs=logging.CRITICAL,
            # the scheduler's HTTP routes on a free port, not 8787 (taken by any other cluster:
            # a warning line on stderr)
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})
        self.client = distributed.Client(self.cluster, set_as_default=False)
        if own:
            try:
                self._start_workers(n)
            except BaseException:
                self.close()
                raise

    def _start_workers(self, n):
        """``n`` worker processes of :attr:`worker_command` joining the local scheduler; one
        clear error when they do not come up within ``--connect-timeout``."""
        import subprocess
        import tempfile
        addr = self.cluster.scheduler_address
        for i in range(n):
            log = tempfile.TemporaryFile()
            cmd = self.worker_command(addr, f"textart-{i}")
            self._procs.append((subprocess.Popen(cmd, stdin=subprocess.DEVNULL,
                                                 stdout=subprocess.DEVNULL, stderr=log), log))
        end = time.perf_counter() + float(self.options.connect_timeout)
        while time.perf_counter() < end:
            try:
                if len(self._workers()) >= n:
                    return
            except (OSError, TimeoutError):     # the scheduler did not answer in time: again
                pass
            dead = [(p, log) for p, log in self._procs if p.poll() is not None]
            if dead:
                raise InputError("a local worker process could not start: " + _tail(dead[0][1])
                                 + f" (command: {self.worker_command(addr, 'W')[0]} ...).")
            time.sleep(0.05)
        raise InputError(f"the local worker processes did not join within "
                         f"{self.options.connect_timeout:g} s (--connect-timeout).")

    def _restart_dead_workers(self):
        """Own worker processes that died are started again (the scheduler already gave their
        frames to the other workers), at most ``--retries`` times per worker; when every one is
        dead for good, the frames left fail with one line."""
        import subprocess
        addr = self.cluster.scheduler_address if self.cluster is not None else None
        limit = int(self.options.retries) * len(self._procs)
        for i, (p, log) in enumerate(self._procs):
            if p.poll() is None or addr is None or self._restarts >= limit:
                continue
            self._restarts += 1
            cmd = self.worker_command(addr, f"textart-{i}-{self._restarts}")
            self._procs[i] = (subprocess.Popen(cmd, stdin=subprocess.DEVNULL,
                                               stdout=subprocess.DEVNULL, stderr=log), log)
        if all(p.poll() is not None for p, _ in self._procs):
            why = "the local worker processes died (" + _tail(self._procs[0][1]) + ")"
            for fut, (frame, role) in list(self.pending.items()):
                if role != "prefetch":
                    self.failed.setdefault(frame, why)
            self.pending.clear()

    def _warm_up(self):
        """Every worker imports bpy and opens the file while the layout frame renders; returns
        the workers' addresses."""
        from .task import warm_up
        workers = self._workers()
        for w in workers:
            self._warm.append(self.client.submit(
                warm_up, self.blend, self.args, workers=[w],
                allow_other_workers=False, pure=False, priority=10,
                key=f"textart-warm-{self._tag}-{w}"))
        return workers

    def _prefetch(self, workers):
        """While the layout frame renders, each other worker renders the depth passes of the
        :data:`PREFETCH_FRAMES` frames it will take first (kept in that worker; those frames are
        sent there, loosely).  Not waited for: the job is done when its frames are."""
        a = self.args
        vis = getattr(a, "visibility", None) or ("zbuffer" if getattr(a, "view", None) else "cycles")
        if str(vis).lower() == "zbuffer":
            return
        from .task import prefetch_depth
        rest = [f for f in self._todo if f != self.layout_frame]
        ahead = [w for _ in range(PREFETCH_FRAMES) for w in workers]
        for w, f in zip(ahead, rest):
            fut = self.client.submit(prefetch_depth, self.args, self.blend, f,
                                     workers=[w], allow_other_workers=False, pure=False,
                                     priority=4, key=self._key(f, "prefetch"))
            self.pending[fut] = (f, "prefetch")
            self._hint[f] = w

    def _workers(self):
        """The scheduler's worker addresses (one call, at most :data:`CALL_TIMEOUT`)."""
        return self.client.run_on_scheduler(_worker_addresses, callback_timeout=CALL_TIMEOUT)

    def _key(self, frame, role):
        return f"textart-{role}-{int(frame)}-{self._tag}-{self._round}"

    def _layout_round(self, frame, workers=None):
        """``frame`` lays the text out (rendered with its outputs unless resumed; on ``workers``,
        loosely) and every other frame left is submitted at once as a task that depends on its
        result (the line height and pinned glyphs in its record): the scheduler starts them when
        the layout is done, moves the record from worker to worker, and computes it again should
        the worker holding it die.  No client round trip, no scatter."""
        from .task import render_frame
        self._round += 1
        self.layout_frame = frame
        outputs = frame in self._todo
        fut = self.client.submit(render_frame, self.args, self.blend, frame, None, outputs,
                                 workers=workers or None,
                                 allow_other_workers=bool(workers),
                                 key=self._key(frame, "layout"), pure=False, priority=5)
        self.pending[fut] = (frame, "frame" if outputs else "layout-only")
        self._layout_fut = fut
        self._submit([f for f in self._todo if f != frame and f not in self.records
                      and f not in self.failed], fut)

    def _submit(self, frames, layout=None):
        """Tasks of ``frames``; ``layout``: the layout frame's future (None: no shared layout)."""
        from .task import render_frame, render_after_layout
        for f in frames:
            w = self._hint.get(f)
            kw = dict(workers=[w] if w else None, allow_other_workers=bool(w),
                      key=self._key(f, "frame"), pure=False, priority=-f)
            if layout is None:
                fut = self.client.submit(render_frame, self.args, self.blend, f, {}, True, **kw)
            else:
                fut = self.client.submit(render_after_layout, self.args, self.blend, f, layout, **kw)
            self.pending[fut] = (f, "frame")

    # ------------------------------------------------------------------ running
    @property
    def done(self):
        """No frame left (a depth pass rendered ahead may still be pending: not waited for)."""
        return all(role == "prefetch" for role in self._roles())

    def _roles(self):
        return [role for _, role in self.pending.values()]

    @property
    def total(self):
        """Frames this job renders (not counting resumed ones)."""
        return len(self._todo)

    @property
    def finished(self):
        return len([f for f in self._todo if f in self.records or f in self.failed])

    def poll(self, timeout=0.0):
        """Handle the tasks finished so far (waiting up to ``timeout`` seconds for one); returns
        the frames completed (rendered or failed) in this call.  Never waits longer than
        ``timeout`` plus the limits :data:`RESULT_TIMEOUT` / :data:`CALL_TIMEOUT`: a result that
        cannot be fetched (its worker died after finishing it) stays pending and is computed
        again by the scheduler."""
        if not self.pending:
            return []
        if self._procs:
            self._restart_dead_workers()
            if not self.pending:
                return []
        futs = list(self.pending)
        end = time.perf_counter() + max(0.0, timeout)
        ready = [f for f in futs if f.done()]
        while not ready and time.perf_counter() < end:
            time.sleep(min(0.02, max(0.0, end - time.perf_counter())))
            ready = [f for f in futs if f.done()]
        if not ready:
            self._check_stalled()
            return []
        got = []
        for fut in ready:
            frame, role = self.pending[fut]
            try:
                rec = self._outcome(fut, frame)
            except Exception:               # noqa: BLE001 - lost with its worker, or too slow
                if role == "prefetch":      # pinned to that worker: never run again
                    self.pending.pop(fut)
                    self.prefetched[frame] = {"ok": False, "error": "its result was lost"}
                    fut.release()
                continue                    # a frame: computed again, handled when it is done
            got.append((fut, frame, role, rec))
        if got:
            self._progress_t = time.perf_counter()
        try:
            susp = self.client.run_on_scheduler(_suspicious, [f.key for f, *_ in got],
                                                callback_timeout=CALL_TIMEOUT) if got else {}
        except Exception:                   # noqa: BLE001 - the counts are informative only
            susp = {}
        out = []
        for fut, frame, role, rec in got:
            if self.pending.pop(fut, None) is None or rec.get("no_layout"):
                continue                    # a task of a layout round given up (resubmitted)
            if susp.get(fut.key):
                self.retries[frame] = self.retries.get(frame, 0) + susp[fut.key]
            if role == "prefetch":
                self.prefetched[frame] = rec
                if rec.get("ok") and rec.get("worker"):
                    self._hint[frame] = rec["worker"]
                fut.release()
                continue
            if role == "layout-only":
                self._layout_done(frame, rec)
                continue
            if rec["ok"]:
                self.records[frame] = rec
            else:
                self.failed[frame] = rec["error"]
            out.append(frame)
            if self.layout is None and frame == self.layout_frame:
                self._layout_done(frame, rec)
            fut.release()
        return out

    def _check_stalled(self):
        """Frames pending, nothing finished for ``--connect-timeout`` seconds and the scheduler
        without a worker all that time: the frames left fail with one line (instead of a job
        that waits forever for workers that are gone)."""
        now = time.perf_counter()
        limit = float(self.options.connect_timeout)
        if now - self._progress_t < limit or now - self._stall_check_t < 1.0:
            return
        self._stall_check_t = now
        try:
            n = len(self._workers())
        except Exception:                   # noqa: BLE001 - the scheduler does not answer
            n = 0
        if n:
            self._no_workers_since = None
            return
        if self._no_workers_since is None:
            self._no_workers_since = now
            return
        if now - self._no_workers_since >= limit:
            why = (f"no Dask worker left for {limit:g} s (--connect-timeout): the workers died "
                   f"or left the cluster")
            for fut, (frame, role) in list(self.pending.items()):
                if role != "prefetch":
                    self.failed.setdefault(frame, why)
            self.pending.clear()

    def _outcome(self, fut, frame):
        """The task record of a finished future (errors of the Dask layer included); raises
        (``TimeoutError``...) when the record cannot be fetched within :data:`RESULT_TIMEOUT`."""
        if fut.status == "finished":
            return fut.result(timeout=RESULT_TIMEOUT)
        if fut.status == "cancelled":
            return {"frame": frame, "ok": False, "error": "cancelled"}
        exc = fut.exception(timeout=RESULT_TIMEOUT)
        name = type(exc).__name__
        if name == "KilledWorker":
            n = self.retries.get(frame, 0)
            msg = (f"its worker died {n + 1 if n else 'too many'} time(s) while rendering it "
                   f"(limit --retries {self.options.retries})")
        else:
            msg = " ".join(str(exc).split()) or name
        return {"frame": frame, "ok": False, "error": msg, "error_type": name}

    def _layout_done(self, frame, rec):
        """The layout from the first frame that rendered; with none yet, the frames waiting for
        it are withdrawn and the next frame lays out (a new round)."""
        from .task import layout_of
        lay = layout_of(rec)
        if rec.get("stats"):
            rec["stats"].pop("pinned_layout", None)     # bytes: not in the summary
        if lay is not None:
            self.layout = lay
            self.seconds["layout"] = time.perf_counter() - self._t_submit
            return
        waiting = [f for f, (_, role) in self.pending.items() if role == "frame"]
        if waiting:
            try:
                self.client.cancel(waiting)
            except Exception:               # noqa: BLE001 - they end at once anyway (no_layout)
                pass
            for f in waiting:
                self.pending.pop(f, None)
        rest = [f for f in self.frames if f > frame]
        if not rest:
            self.layout = {}
            return
        self._layout_round(rest[0])     # (a resumed frame is laid out without writing)

    def wait(self, progress=None, interval=0.5, timeout=None):
        """Poll until done; ``progress(job, frames_just_completed)`` after each change.
        ``timeout`` (seconds, None: no limit): the job is cancelled and :class:`RenderError`
        raised when the frames are not done by then."""
        end = None if timeout is None else time.perf_counter() + float(timeout)
        while not self.done:
            if end is not None and time.perf_counter() > end:
                left = frame_ranges_of(f for f, role in self.pending.values() if role != "prefetch")
                self.cancel()
                raise RenderError(f"the frames were not done within {float(timeout):g} s "
                                  f"(frames {left} still pending); the job was cancelled.")
            got = self.poll(interval)
            if got and progress is not None:
                progress(self, got)
        return self

    # ------------------------------------------------------------------ ending
    def cancel(self):
        """Stop: pending frames are cancelled, local workers stopped (finished frames stay)."""
        self.cancelled = True
        if self.client is not None and self.pending:
            try:
                self.client.cancel(list(self.pending), force=True)
            except Exception:               # noqa: BLE001
                pass
        for fut, (frame, role) in list(self.pending.items()):
            if role == "frame":
                self.failed.setdefault(frame, "cancelled")
        self.pending.clear()
        self.close()

    def close(self):
        """Release the client and stop the local cluster (its worker processes)."""
        self._layout_fut = None
        for obj in (self.client, self.cluster):
            if obj is not None:
                try:
                    obj.close(timeout=CALL_TIMEOUT)
                except Exception:           # noqa: BLE001
                    pass
        self.client = self.cluster = None
        self._stop_workers()
        self._warm.clear()
        self.seconds.setdefault("total", time.perf_counter() - self._t0)
        if not (self.cancelled and self.options.scheduler):   # no task of ours still writes
            self.stale_removed = remove_stale_temporaries(self.args, self.frames, self._epoch0)

    def _stop_workers(self):
        for p, log in self._procs:
            if p.poll() is None:
                p.terminate()
        for p, log in self._procs:
            try:
                p.wait(5)
            except Exception:               # noqa: BLE001 - it did not stop: killed
                p.kill()
                try:
                    p.wait(5)
                except Exception:           # noqa: BLE001 - unkillable (D state): left
                    pass
            log.close()
        self._procs = []

    def _since_start(self, at):
        """``[start, end]`` epoch seconds of a task as seconds since the job began (None: not
        known); worker clocks are this machine's for a local cluster."""
        return None if not at else [round(float(t) - self._epoch0, 4) for t in at]

    def summary(self):
        """One JSON-able dict: frames rendered / skipped / failed, retries, layout, per-frame
        stats and timings."""
        per = []
        for f in self.frames:
            if f in self.skipped:
                per.append({"frame": f, "status": "skipped"})
                continue
            rec = self.records.get(f)
            row = {"frame": f, "status": "ok" if rec else "failed",
                   "retries": self.retries.get(f, 0)}
            if rec:
                row.update(worker=rec.get("worker"), pid=rec.get("pid"),
                           seconds=rec.get("seconds"), cpu_s=(rec.get("cpu") or {}).get("process"),
                           depth_prefetched=bool(rec.get("depth_prefetched")),
                           stats=rec.get("stats"))
                row["at_s"] = self._since_start(rec.get("at"))
                if f in self.prefetched:
                    row["prefetch_s"] = self.prefetched[f].get("seconds")
                    row["prefetch_at_s"] = self._since_start(self.prefetched[f].get("at"))
                    row["prefetch_pid"] = self.prefetched[f].get("pid")
            else:
                row["error"] = self.failed.get(f, "not rendered")
            per.append(row)
        o = self.options
        secs = dict(self.seconds)
        secs.setdefault("total", time.perf_counter() - self._t0)
        return {"frames": self.frames, "rendered": sorted(self.records),
                "skipped": list(self.skipped), "failed": {str(k): v for k, v in sorted(self.failed.items())},
                "retries": {str(k): v for k, v in sorted(self.retries.items())},
                "layout": dict({k: v for k, v in self.layout.items() if k != "pinned_layout"},
                               frame=self.layout_frame, pinned="pinned_layout" in self.layout)
                if self.layout else {},
                "cluster": ({"scheduler": o.scheduler} if o.scheduler else
                            {"local_workers": int(o.workers or default_workers())}),
                "cancelled": self.cancelled, "style": self.style, "blend": self.blend,
                "seconds": secs, "per_frame": per}
