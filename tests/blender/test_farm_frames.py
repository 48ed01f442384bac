"""Frames on Dask (``textart_addon/farm``): ``--frames A-B --workers N`` against the serial CLI.

An animated NURBS sphere (keyframed rotation, location and a growing z scale, so the surface's
height changes and one layout for all frames matters) is saved once; every CLI run is a
subprocess whose local Dask workers import bpy.  Small pictures (160x120 px, 120 px depth maps,
8 lines) keep each frame well under a second.
"""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "textart_batch.py")
pytest.importorskip("distributed")

from textart_addon.farm.outputs import output_complete  # noqa: E402

FAST = ["--resolution", "120", "--lines", "8"]


def _scene(bpy, hole_frame=None):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    sph = bpy.context.active_object
    for f, rz, x, sz in ((1, 0.0, 0.0, 1.0), (7, 1.2, 0.6, 1.6)):
        sph.rotation_euler = (0.0, 0.0, rz)
        sph.location = (x, 0.0, 0.0)
        sph.scale = (1.0, 1.0, sz)
        for path in ("rotation_euler", "location", "scale"):
            sph.keyframe_insert(path, frame=f)
    if hole_frame is not None:          # the only surface is hidden on that frame: it fails
        for f, hide in ((hole_frame - 1, False), (hole_frame, True), (hole_frame + 1, False)):
            sph.hide_viewport = sph.hide_render = hide
            sph.keyframe_insert("hide_viewport", frame=f)
            sph.keyframe_insert("hide_render", frame=f)
    bpy.ops.object.camera_add(location=(0.5, -7, 1.0), rotation=(np.radians(83), 0, np.radians(4)))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=(np.radians(50), 0, np.radians(-30)))
    sc.render.resolution_x, sc.render.resolution_y = 160, 120
    sc.frame_start, sc.frame_end = 1, 6
    sc.frame_set(1)


@pytest.fixture(scope="module")
def blends(tmp_path_factory):
    import bpy
    d = tmp_path_factory.mktemp("farm")
    out = {}
    for name, hole in (("anim", None), ("hole", 4)):
        _scene(bpy, hole)
        out[name] = str(d / f"{name}.blend")
        bpy.ops.wm.save_as_mainfile(filepath=out[name])
    bad = d / "bad.blend"
    bad.write_bytes(b"not a blend file at all " * 20)
    out["bad"] = str(bad)
    return out


def _cli(args, cwd, **kw):
    return subprocess.run([sys.executable, SCRIPT] + args, cwd=cwd, capture_output=True,
                          text=True, timeout=300, **kw)


def _err_lines(r):
    return [ln for ln in r.stderr.splitlines() if ln.strip()]


@pytest.fixture(scope="module")
def serial(blends, tmp_path_factory):
    d = tmp_path_factory.mktemp("serial")
    r = _cli(["--blend", blends["anim"], "--frames", "1-6", "--svg", "s_####.svg",
              "--stats", "s.json"] + FAST, d)
    assert r.returncode == 0, r.stderr
    return d


@pytest.mark.latest_only     # on bpy 4.5 a Dask worker socket ResourceWarning becomes a warning line (farm)
def test_two_workers_byte_identical_to_serial_then_resume(blends, serial, tmp_path):
    r = _cli(["--blend", blends["anim"], "--frames", "1-6", "--workers", "2", "--svg", "d_####.svg",
              "--stats", "sum.json"] + FAST, tmp_path)
    assert r.returncode == 0, r.stderr
    assert _err_lines(r) == [] and r.stdout == ""          # no Blender chatter, no bar off a tty
    for f in range(1, 7):
        a = (serial / f"s_{f:04d}.svg").read_bytes()
        assert (tmp_path / f"d_{f:04d}.svg").read_bytes() == a, f"frame {f} differs"
    s = json.loads((tmp_path / "sum.json").read_text())
    assert s["rendered"] == [1, 2, 3, 4, 5, 6] and s["failed"] == {} and s["skipped"] == []
    # one layout: frame 1's line height on every frame although the sphere grows
    lh = s["layout"]["line_height"]
    assert s["layout"]["frame"] == 1 and lh > 0
    assert [p["stats"]["line_height"] for p in s["per_frame"]] == [lh] * 6
    serial_st = json.loads((serial / "s.json").read_text())["per_frame"]
    assert [p["line_height"] for p in serial_st] == [lh] * 6
    assert [p["stats"]["glyphs"] for p in s["per_frame"]] == [p["glyphs"] for p in serial_st]
    pids = {p["pid"] for p in s["per_frame"]}
    assert 1 <= len(pids) <= 2
    assert all(p["seconds"]["task"] > 0 for p in s["per_frame"])
    # when each task ran (seconds since the job began; scripts/bench_frames.py's idle / tail)
    assert all(0 <= p["at_s"][0] <= p["at_s"][1] <= s["seconds"]["total"] for p in s["per_frame"])
    lay_end = s["per_frame"][0]["at_s"][1]
    assert all(p["at_s"][0] >= lay_end for p in s["per_frame"][1:])     # they need its layout
    # while frame 1 fixed the layout, the other worker rendered the depth passes of 2 and 3 ahead
    # (same file bytes as serial, checked above)
    # (on a busy machine frame 1 may end first and the frames run on either worker: then they
    # render their own; the prefetch itself is asserted deterministically in
    # test_prefetch_of_a_failing_frame_leaves_the_worker_usable)
    ahead = [p["frame"] for p in s["per_frame"] if p["depth_prefetched"]]
    assert set(ahead) <= {2, 3}, ahead
    # --resume: a deleted and a truncated frame are rendered again, the rest skipped
    (tmp_path / "d_0003.svg").unlink()
    p5 = tmp_path / "d_0005.svg"
    p5.write_bytes(p5.read_bytes()[:500])
    r = _cli(["--blend", blends["anim"], "--frames", "1-6", "--workers", "1", "--resume",
              "--svg", "d_####.svg", "--stats", "sum2.json"] + FAST, tmp_path)
    assert r.returncode == 0, r.stderr
    s2 = json.loads((tmp_path / "sum2.json").read_text())
    assert s2["rendered"] == [3, 5] and s2["skipped"] == [1, 2, 4, 6]
    assert s2["layout"]["line_height"] == lh        # laid out from frame 1, not rewritten
    for f in (3, 5):
        assert (tmp_path / f"d_{f:04d}.svg").read_bytes() == (serial / f"s_{f:04d}.svg").read_bytes()


def _workers_of(pid):
    """The Dask worker processes of the CLI process ``pid``: forked (its own command line) or
    spawned (``spawn_main``); not multiprocessing's resource tracker."""
    import psutil
    try:
        kids = psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []
    out = []
    for k in kids:
        try:
            cmd = " ".join(k.cmdline())
        except psutil.Error:
            continue
        if ("spawn_main" in cmd or SCRIPT in cmd) and "resource_tracker" not in cmd:
            out.append(k)
    return out


@pytest.mark.latest_only        # on a quiet machine the older bpy's frames end before the kill lands
def test_worker_killed_mid_render_frames_all_valid(blends, tmp_path):
    # frames heavy enough (~1 s each) that the killed worker is surely rendering one
    args = ["--blend", blends["anim"], "--frames", "1-6", "--workers", "2", "--retries", "2",
            "--svg", "k_####.svg", "--stats", "sum.json", "--resolution", "900", "--lines", "24"]
    proc = subprocess.Popen([sys.executable, SCRIPT] + args, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = None
    t_end = time.time() + 120
    while time.time() < t_end and proc.poll() is None:
        if (tmp_path / "k_0001.svg").exists():      # layout done: both workers take frames
            time.sleep(0.3)
            ws = _workers_of(proc.pid)
            if len(ws) == 2:
                killed = ws[0].pid
                os.kill(killed, signal.SIGKILL)
                break
        time.sleep(0.05)
    out, err = proc.communicate(timeout=300)
    assert killed is not None, "no worker to kill"
    assert proc.returncode == 0, err
    s = json.loads((tmp_path / "sum.json").read_text())
    assert s["rendered"] == [1, 2, 3, 4, 5, 6] and s["failed"] == {}
    assert sum(s["retries"].values()) >= 1, s["retries"]
    assert killed not in {p["pid"] for p in s["per_frame"] if str(p["frame"]) in s["retries"]}
    for f in range(1, 7):
        assert output_complete("svg", str(tmp_path / f"k_{f:04d}.svg"))
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".textart-")]


def test_failing_frame_bad_blend_bad_scheduler_one_line_each(blends, tmp_path):
    # a frame that fails: the others are written, one line names it, exit 2
    r = _cli(["--blend", blends["hole"], "--frames", "3-5", "--workers", "2", "--svg", "h_####.svg",
              "--stats", "sum.json"] + FAST, tmp_path)
    assert r.returncode == 2
    lines = _err_lines(r)
    assert len(lines) == 1 and lines[0].startswith("textart: error: frame 4: ")
    assert "no visible NURBS surface" in lines[0]
    s = json.loads((tmp_path / "sum.json").read_text())
    assert s["rendered"] == [3, 5] and list(s["failed"]) == ["4"]
    assert not (tmp_path / "h_0004.svg").exists()
    for f in (3, 5):
        assert output_complete("svg", str(tmp_path / f"h_{f:04d}.svg"))
    # a .blend the workers cannot read: one line for all its frames, nothing written
    r = _cli(["--blend", blends["bad"], "--frames", "1-2", "--workers", "1", "--svg", "b_####.svg"],
             tmp_path)
    lines = _err_lines(r)
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("textart: error: frames 1-2: ") and "not a .blend file" in lines[0]
    assert not list(tmp_path.glob("b_*"))
    # no scheduler there: one line, quickly
    t = time.perf_counter()
    r = _cli(["--blend", blends["anim"], "--frames", "1-2", "--scheduler", "tcp://127.0.0.1:9",
              "--connect-timeout", "1", "--svg", "c_####.svg"], tmp_path)
    lines = _err_lines(r)
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("textart: error: cannot use the Dask scheduler at tcp://127.0.0.1:9")
    assert time.perf_counter() - t < 30


# ----------------------------------------------------------------------------- Blender operator
def _addon(bpy):
    import textart_addon
    if not hasattr(bpy.types.Scene, "textart"):
        textart_addon.register()


def test_render_frames_operator_matches_serial(blends, serial, tmp_path):
    import bpy
    _addon(bpy)
    bpy.ops.wm.open_mainfile(filepath=blends["anim"])
    _addon(bpy)
    s = bpy.context.scene.textart
    s.style, s.lines, s.resolution, s.visibility = 'TEXT', 8, 120, 'CYCLES'
    res = bpy.ops.textart.render_frames(filepath=str(tmp_path / "op_####.svg"), workers=2,
                                        frame_start=1, frame_end=3)
    assert res == {'FINISHED'}
    from textart_addon.ui.frames import TEXTART_OT_render_frames as Op
    summ = Op.last_summary
    assert summ["rendered"] == [1, 2, 3] and summ["failed"] == {}
    for f in (1, 2, 3):
        assert (tmp_path / f"op_{f:04d}.svg").read_bytes() == (serial / f"s_{f:04d}.svg").read_bytes()
    assert "3 rendered" in s.last_stats
    assert not list(tmp_path.glob("*.blend"))           # the workers' copy is removed


def test_cancel_stops_workers_keeps_finished_frames(blends, tmp_path):
    import psutil
    from textart_addon.cli.command import build_parser
    from textart_addon.farm.job import FrameJob
    from textart_addon.farm.options import FarmOptions
    args = build_parser().parse_args(["--blend", blends["anim"], "--frames", "1-6",
                                      "--svg", str(tmp_path / "c_####.svg")] + FAST)
    job = FrameJob(args, list(range(1, 7)), "text", FarmOptions(workers=2)).start()
    t_end = time.time() + 120
    while not job.records and time.time() < t_end:
        job.poll(0.2)
    workers = [p for p in _workers_of(os.getpid())]
    assert job.records and workers
    job.cancel()
    s = job.summary()
    assert s["cancelled"] and s["rendered"] and len(s["rendered"]) < 6
    gone, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive                                    # worker processes stopped
    for f in range(1, 7):       # a frame may finish on its worker after the last poll: kept too
        p = tmp_path / f"c_{f:04d}.svg"
        assert p.exists() or f not in s["rendered"]
        if p.exists():
            assert output_complete("svg", str(p))
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".textart-")]


def test_own_worker_processes_as_in_the_blender_application(blends, serial, tmp_path):
    """Inside the Blender program the farm starts its workers itself (``blender -b
    --python-expr``, joining a scheduler-only local cluster); here the same worker entry runs in
    ``python -c`` (the bpy module): frames byte-identical to serial, a killed worker restarted,
    and a worker that cannot start is one clear error."""
    import psutil
    from textart_addon.cli.command import build_parser
    from textart_addon.core.errors import InputError
    from textart_addon.farm import worker
    from textart_addon.farm.job import FrameJob
    from textart_addon.farm.options import FarmOptions
    args = build_parser().parse_args(["--blend", blends["anim"], "--frames", "1-6",
                                      "--svg", str(tmp_path / "w_####.svg")] + FAST)
    job = FrameJob(args, list(range(1, 7)), "text", FarmOptions(workers=2),
                   worker_command=worker.python_command).start()
    first = [p.pid for p, _ in job._procs]
    assert len(first) == 2 and job.cluster is not None
    t_end = time.time() + 240
    while not job.records and time.time() < t_end:
        job.poll(0.1)
    assert job.records, "no frame within 240 s"
    psutil.Process(first[0]).kill()                     # a worker dies: restarted, frames done
    job.wait(interval=0.1, timeout=240)                 # RenderError (cancelled) if not done
    job.close()
    s = job.summary()
    assert s["rendered"] == [1, 2, 3, 4, 5, 6] and s["failed"] == {}
    for f in range(1, 7):
        assert (tmp_path / f"w_{f:04d}.svg").read_bytes() == (serial / f"s_{f:04d}.svg").read_bytes()
    assert job._restarts >= 1 and not job._procs
    assert not any(psutil.pid_exists(p) and psutil.Process(p).status() != "zombie" for p in first)
    # a worker command that fails at once: one sentence with the worker's last stderr line
    bad = FrameJob(args, [1, 2], "text", FarmOptions(workers=1, connect_timeout=60),
                   worker_command=lambda a, n: [sys.executable, "-c", "raise SystemExit('no bpy here')"])
    with pytest.raises(InputError, match="a local worker process could not start: no bpy here"):
        bad.start()
    assert bad.cluster is None and bad.client is None


@pytest.mark.parametrize("role", ["prefetch", "layout"])
def test_worker_dying_after_finishing_a_task_does_not_hang_the_job(blends, serial, tmp_path, role):
    """A worker dies right after finishing a task, before the client fetched its result: a depth
    pass rendered ahead (pinned to that worker: its result is lost for good; a plain
    ``Future.result()`` waited forever -- the hang of the test above in CI; this test hung so
    before the fix), or the layout frame (the other frames depend on its record: it is computed
    again elsewhere; the layout used to be scattered to every worker, and a scatter racing a
    worker's death hung for good in the killed-worker CLI test).  The poll returns and every
    frame is rendered, as serially."""
    import threading
    import psutil
    from textart_addon.cli.command import build_parser
    from textart_addon.farm import worker
    from textart_addon.farm.job import FrameJob
    from textart_addon.farm.options import FarmOptions
    args = build_parser().parse_args(["--blend", blends["anim"], "--frames", "1-6",
                                      "--svg", str(tmp_path / "l_####.svg")] + FAST)
    job = FrameJob(args, list(range(1, 7)), "text", FarmOptions(workers=2),
                   worker_command=worker.python_command).start()
    try:
        ahead = [f for f, (_, r) in job.pending.items() if r == "prefetch"]
        watch = ahead if role == "prefetch" else [job._layout_fut]
        assert watch
        t_end = time.time() + 240
        while not any(f.status == "finished" for f in watch) and time.time() < t_end:
            time.sleep(0.002)
        fut = next(f for f in watch if f.status == "finished")      # not polled yet
        who = job.client.who_has([fut])[fut.key]
        assert who
        addr = who[0]
        psutil.Process(job.client.run(os.getpid, workers=[addr])[addr]).kill()
        polled = threading.Event()
        th = threading.Thread(target=lambda: (job.poll(0.0), polled.set()), daemon=True)
        th.start()
        assert polled.wait(60), "poll() hung on a result lost with its worker"
        job.wait(interval=0.1, timeout=240)
    finally:
        job.close()
    s = job.summary()
    assert s["rendered"] == [1, 2, 3, 4, 5, 6] and s["failed"] == {}
    assert s["layout"]["frame"] == 1 and s["layout"]["pinned"]
    for f in range(1, 7):
        assert (tmp_path / f"l_{f:04d}.svg").read_bytes() == (serial / f"s_{f:04d}.svg").read_bytes()


def test_blender_application_worker_command(monkeypatch):
    import types
    from textart_addon.farm import worker
    fake = types.SimpleNamespace(app=types.SimpleNamespace(module=False,
                                                           binary_path="/opt/blender/blender"))
    monkeypatch.setitem(sys.modules, "bpy", fake)
    assert worker.in_blender_application()
    cmd = worker.blender_command("tcp://127.0.0.1:5555", "textart-0")
    assert cmd[:5] == ["/opt/blender/blender", "-b", "--factory-startup", "--python-exit-code", "1"]
    assert cmd[5] == "--python-expr"
    assert "from textart_addon.farm.worker import main; main('tcp://127.0.0.1:5555', 'textart-0')" in cmd[6]
    compile(cmd[6], "<expr>", "exec")
    monkeypatch.setitem(sys.modules, "bpy", types.SimpleNamespace(
        app=types.SimpleNamespace(module=True, binary_path="")))
    assert not worker.in_blender_application()


def test_prefetch_of_a_failing_frame_leaves_the_worker_usable(blends, serial, tmp_path):
    """A depth pass rendered ahead for a frame that fails (nothing visible on frame 4) must not
    leave the worker's open scene on that frame: its next frame renders as serially."""
    from textart_addon.cli.command import build_parser
    from textart_addon.farm import task
    args = build_parser().parse_args(["--blend", blends["hole"], "--frames", "3-5",
                                      "--svg", str(tmp_path / "p_####.svg")] + FAST)
    bad = task.prefetch_depth(args, blends["hole"], 4)
    assert not bad["ok"] and "no visible NURBS surface" in bad["error"]
    rec = task.render_frame(args, blends["hole"], 5, None, True)
    assert rec["ok"], rec["error"]
    good = task.prefetch_depth(args, blends["hole"], 3)
    assert good["ok"]
    rec = task.render_frame(args, blends["hole"], 3, None, True)
    assert rec["ok"] and rec["depth_prefetched"]
