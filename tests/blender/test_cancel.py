"""Cancelling Generate: a progress callback that raises ``run.Cancelled`` stops the core renderer
at that call and nothing reaches the "TextArt" collection (previous results stay); the modal
operator's Esc path, driven headless through ``TEXTART_OT_generate.modal`` with fake events."""
import threading
import types

import numpy as np
import pytest

from test_operators import _scene


def _snapshot(bpy):
    """{object name: (spline count, sum of point coordinates)} of the TextArt collection."""
    coll = bpy.data.collections.get("TextArt")
    out = {}
    for o in (coll.objects if coll else ()):
        tot = 0.0
        for sp in o.data.splines:
            pts = sp.points if sp.type == 'POLY' else sp.bezier_points
            co = np.empty(len(pts) * (4 if sp.type == 'POLY' else 3), np.float32)
            pts.foreach_get("co", co)
            tot += float(co.sum())
        out[o.name] = (len(o.data.splines), tot)
    return out


@pytest.mark.parametrize("style", ["TEXT", "HATCH"])
def test_progress_raising_cancelled_stops_the_renderer(addon, style):
    from textart_addon.blender import run
    bpy = addon
    sc = _scene(bpy)[0]
    s = sc.textart
    s.style, s.visibility = style, 'ZBUFFER'
    full = []
    run.generate(bpy.context, progress=lambda f, m="": full.append((f, m)))
    before = _snapshot(bpy)
    assert len(before) == 2 and all(n > 10 for n, _ in before.values())
    # the renderer reports several stages, in order, ending at 1.0
    fr = [f for f, _ in full]
    assert len({m for _, m in full}) >= 4 and fr == sorted(fr) and fr[-1] == 1.0, full
    s.lines, s.density = 8, 0.006                  # a new run would give other objects
    calls = []

    def progress(f, m=""):
        calls.append((f, m))
        if len(calls) == 2:
            raise run.Cancelled()
    with pytest.raises(run.Cancelled):
        run.generate(bpy.context, progress=progress)
    assert calls == full[:2]                       # stopped at the raising call
    assert _snapshot(bpy) == before                # previous results intact


def test_modal_esc_cancels_then_a_run_finishes(addon, monkeypatch):
    from textart_addon.ui import operators
    from textart_addon.blender import run
    bpy = addon
    Op = operators.TEXTART_OT_generate
    sc = _scene(bpy)[0]
    sc.textart.style, sc.textart.visibility = 'TEXT', 'ZBUFFER'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    before = _snapshot(bpy)
    sc.textart.lines = 8                           # a new run gives other objects
    op = types.SimpleNamespace(_timer=None, _run=None, reports=[])
    op.report = lambda kind, msg: op.reports.append((sorted(kind)[0], msg))
    for name in ("_start", "_cleanup", "_conclude", "_done"):
        setattr(op, name, types.MethodType(getattr(Op, name), op))
    ev = lambda t: types.SimpleNamespace(type=t)        # noqa: E731
    ctx = bpy.context

    # the worker blocks in its first progress call until Esc has been pressed
    gate, entered = threading.Event(), threading.Event()
    orig = run.BackgroundRun.progress

    def gated(self, f, m=""):
        entered.set()
        assert gate.wait(20)
        return orig(self, f, m)
    monkeypatch.setattr(run.BackgroundRun, "progress", gated)
    assert op._start(ctx) == {'RUNNING_MODAL'}
    assert entered.wait(20)
    assert Op.modal(op, ctx, ev('MOUSEMOVE')) == {'PASS_THROUGH'}
    assert Op.modal(op, ctx, ev('TIMER')) == {'RUNNING_MODAL'}
    assert Op.modal(op, ctx, ev('ESC')) == {'RUNNING_MODAL'}      # requested; worker still busy
    gate.set()
    assert op._run.wait(20)
    assert Op.modal(op, ctx, ev('TIMER')) == {'CANCELLED'}
    assert op._run.calls == [(0.0, "depth map")] and op._run.result is None
    assert op.reports == [('WARNING', "TextArt cancelled; previous results are kept")]
    assert _snapshot(bpy) == before

    # without Esc the same path writes the new result
    monkeypatch.undo()
    op.reports.clear()
    assert op._start(ctx) == {'RUNNING_MODAL'}
    assert op._run.wait(60)
    assert Op.modal(op, ctx, ev('TIMER')) == {'FINISHED'}
    after = _snapshot(bpy)
    assert set(after) == set(before) and after != before
    assert op.reports[-1][0] == 'INFO' and "glyphs" in op.reports[-1][1]
