"""The Generate pipeline in three steps, so the operator can run the middle one in a thread:

1. :func:`prepare` (main thread, bpy): Blender scene -> core Scene, depth map (Cycles / BVH).
2. :func:`compute` (pure core, thread-safe): ``render_text`` / ``render_hatch`` -> Drawing.
3. :func:`finish` (main thread, bpy): Drawing -> objects in the "TextArt" collection.

:func:`generate` chains them synchronously (background mode, scripts, tests, benchmarks).
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field


from ..core.errors import InputError, TextArtError
from ..core.styles import style_for_blender

__all__ = ["Job", "Cancelled", "BackgroundRun", "prepare", "compute", "finish", "generate",
           "last_drawing"]

_LAST = {}      # scene name -> (fingerprint, drawing, camera)


@dataclass
class Job:
    scene: object                       # core Scene
    source_of: dict                     # surface name -> Blender object name
    objects: list                       # Blender source objects (names)
    depth_map: object = None
    style: str = 'TEXT'                 # item of scene.textart.style (core.styles.style_for_blender)
    options: object = None              # the style's options object (None: its defaults)
    visibility: str = 'CYCLES'
    resolution: int = 1000
    seconds: dict = field(default_factory=dict)
    report: list = field(default_factory=list)
    fingerprint: tuple = ()
    line_color: tuple = (0.0, 0.0, 0.0)
    outline: float = 0.0                # outline stroke width in mm; 0: no outlines
    pin_key: str | None = None          # store the result's text layout under this key
    pinned: bool = False                # the text layout was the pinned one


def _recolour(drawing, color):
    """Give black strokes / fills the chosen line colour (the styles draw in black)."""
    color = tuple(float(c) for c in color)
    if color == (0.0, 0.0, 0.0):
        return
    for st in drawing.strokes:
        if st.color == (0.0, 0.0, 0.0):
            st.color = color
        if st.fill == (0.0, 0.0, 0.0):
            st.fill = color


def _settings_fingerprint(settings):
    out = []
    for p in settings.bl_rna.properties:
        if p.identifier in ("rna_type", "last_stats"):
            continue
        v = getattr(settings, p.identifier)
        if hasattr(v, "name") and not isinstance(v, str):
            v = v.name
        elif hasattr(v, "__len__") and not isinstance(v, str):
            v = tuple(v)
        out.append((p.identifier, v))
    return tuple(out)


def _source_objects(context, settings):
    from .convert import drawable, is_instancer
    scene = context.scene
    vl = getattr(context, "view_layer", None)
    if settings.source == 'SELECTED':
        objs = [o for o in context.selected_objects]
    else:
        objs = [o for o in scene.objects if drawable(o, vl)
                and (o.type not in ('CAMERA', 'LIGHT', 'EMPTY') or is_instancer(o))
                and "textart_source" not in o.keys()]
    return objs


def prepare(context, settings, objects=None):
    """Core scene + depth map for the current Blender scene and settings -> :class:`Job`."""
    from . import convert
    from . import depth
    from ..ui.properties import render_options, mesh_options
    t0 = time.perf_counter()
    report = []
    if (settings.style == 'TEXT' and getattr(settings, "text_source", None) == 'STRING'
            and not (settings.text or "").strip()):
        raise InputError("the String text is empty: type a text, or set Text From to Sonnet")
    objs = objects if objects is not None else _source_objects(context, settings)
    if not objs:
        raise InputError("select or show at least one NURBS surface or mesh object")
    page = convert.page_size_for(context.scene, settings.page_long)
    scene, sources = convert.scene_from_context(context, objects=objs,
                                                light_obj=settings.light_object, page=page,
                                                report=report, mesh=mesh_options(settings))
    source_of = dict(zip(scene.names, sources))
    surf_objs = [context.scene.objects[n] for n in dict.fromkeys(sources)]
    t1 = time.perf_counter()
    dm = depth.depth_map_for(context, settings.visibility, scene.camera, surf_objs,
                             settings.resolution, report=report)
    options = render_options(settings)
    from .shadow import caster_for_settings
    caster = caster_for_settings(context, settings, scene)
    if caster is not None:
        options = options.replace(shadows=caster)
    options, pin_key = _pinned_options(context.scene, settings, options, surf_objs)
    t2 = time.perf_counter()
    return Job(scene=scene, source_of=source_of, objects=[o.name for o in surf_objs], depth_map=dm,
               style=settings.style, options=options,
               visibility=settings.visibility, resolution=settings.resolution,
               seconds={"convert": t1 - t0, "depth": t2 - t1}, report=report,
               fingerprint=_settings_fingerprint(settings),
               line_color=tuple(settings.color),
               outline=float(settings.outline_width) if settings.outline else 0.0,
               pin_key=pin_key, pinned=pin_key is None and settings.style == 'TEXT'
               and options.get("pinned_layout") is not None)


# ----------------------------------------------------------------------------- pinned text layout
PIN_KEY = "textart_pinned_layout"       # scene ID properties: the layout (bytes), its key, frame
#: the text options the layout depends on (a change lays the text out anew)
LAYOUT_FIELDS = ("text", "font", "lines", "line_height", "direction", "orient", "flip", "mirror",
                 "margin", "letter_spacing", "word_spacing", "max_word_gap", "align", "repeat",
                 "merge", "merge_tol", "max_glyphs")


def _layout_key(options, objects):
    """Hash of the layout's text options and of the set of source objects."""
    import hashlib
    vals = [repr(options.get(k)) for k in LAYOUT_FIELDS] + sorted(o.name for o in objects)
    return hashlib.sha256("\0".join(vals).encode()).hexdigest()[:24]


def _pinned_options(scene, settings, options, objects):
    """``(options, pin_key)``: with the pinned layout (Layout: Pinned) and a stored layout of
    the same key, the options re-use it (``pin_key`` None); otherwise ``pin_key`` is the key to
    store this Generate's layout under."""
    if settings.style != 'TEXT' or getattr(settings, "frame_layout", 'FIRST') != 'FIRST':
        return options, None
    key = _layout_key(options, objects)
    data = scene.get(PIN_KEY)
    if data is not None and scene.get(PIN_KEY + "_key") == key:
        return options.replace(pinned_layout=bytes(data)), None
    return options, key


def _store_pin(scene, job, drawing):
    pin = drawing.meta.get("text_layout")
    if job.pin_key is None or pin is None:
        return
    scene[PIN_KEY] = pin.to_bytes()
    scene[PIN_KEY + "_key"] = job.pin_key
    scene[PIN_KEY + "_frame"] = int(scene.frame_current)
    scene[PIN_KEY + "_glyphs"] = int(pin.n_glyphs)


def unpin_layout(scene):
    """Forget the pinned text layout of ``scene``."""
    for k in ("", "_key", "_frame", "_glyphs"):
        if PIN_KEY + k in scene.keys():
            del scene[PIN_KEY + k]


def pinned_info(scene):
    """One line for the panel (``"Pinned at frame 1: 812 glyphs"``) or None."""
    if PIN_KEY not in scene.keys():
        return None
    return (f"Pinned at frame {scene.get(PIN_KEY + '_frame', '?')}: "
            f"{scene.get(PIN_KEY + '_glyphs', '?')} glyphs")


def compute(job, progress=None):
    """Run the style on the job's core scene -> ``(Drawing, stats)``. Pure core (no bpy)."""
    import warnings
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:      # missing glyphs, too-wide words
        warnings.simplefilter("always", UserWarning)
        drawing, stats = style_for_blender(job.style).render(job.scene, job.options,
                                                             depth_map=job.depth_map,
                                                             progress=progress)
    if job.outline > 0:
        from ..core.pipeline import add_outline
        stats = dict(stats or {})
        stats["outline"] = add_outline(drawing, job.scene, depth_map=job.depth_map,
                                       width=job.outline)
    _recolour(drawing, job.line_color)
    stats = dict(stats or {})
    secs = dict(stats.get("seconds") or {})
    secs.update(job.seconds)
    secs["style"] = time.perf_counter() - t0
    stats["seconds"] = secs
    from .depth import depth_method
    stats["visibility"] = depth_method(job.depth_map, job.visibility)     # which one really ran
    msgs = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    if msgs:
        stats["warnings"] = list(dict.fromkeys(list(stats.get("warnings") or []) + msgs))
    return drawing, stats


class Cancelled(Exception):
    """Raised by a progress callback to stop a style mid-way (Esc in the modal Generate)."""


class BackgroundRun:
    """:func:`compute` of a :class:`Job` in a worker thread, cancellable.

    :meth:`progress` is the callback handed to the core renderer: it records the fraction and
    message and raises :class:`Cancelled` once :meth:`cancel` was called, so the renderer stops
    at its next progress call. :meth:`step` is one tick of the operator's modal loop (Blender
    event type in, state out) and has no bpy in it, so tests drive it headless:

    * ``'PASS'``: not an event we handle (the operator passes it through);
    * ``'RUNNING'``: the worker is still computing (``'ESC'`` requests cancellation first);
    * ``'CANCELLED'`` / ``'ERROR'`` (:attr:`error` says why) / ``'DONE'`` (:attr:`result` is
      ``(Drawing, stats)``): the worker has ended.
    """

    def __init__(self, job, compute_fn=None):
        self.job = job
        self.fraction = 0.0
        self.message = ""
        self.result = None
        self.error = None
        self.cancelled = False
        self.calls = []                    # (fraction, message) of every progress call
        self._cancel = threading.Event()
        self._compute = compute_fn or compute
        self._thread = None

    def progress(self, fraction, message=""):
        self.calls.append((float(fraction), str(message)))
        if self._cancel.is_set():
            raise Cancelled()
        self.fraction = float(fraction)
        self.message = str(message)

    def _work(self):
        try:
            self.result = self._compute(self.job, self.progress)
        except Cancelled:
            self.cancelled = True
        except TextArtError as err:
            self.error = str(err)
        except Exception as err:           # report, never leave the modal hanging
            self.error = f"{type(err).__name__}: {err}"

    def start(self):
        self._thread = threading.Thread(target=self._work, name="TextArt", daemon=True)
        self._thread.start()
        return self

    def cancel(self):
        self._cancel.set()

    @property
    def alive(self):
        return self._thread is not None and self._thread.is_alive()

    def wait(self, timeout=None):
        if self._thread is not None:
            self._thread.join(timeout)
        return not self.alive

    def state(self):
        if self.alive:
            return 'RUNNING'
        if self.cancelled:
            return 'CANCELLED'
        if self.error:
            return 'ERROR'
        return 'DONE'

    def step(self, event_type):
        if event_type == 'ESC':
            self.cancel()
        elif event_type != 'TIMER':
            return 'PASS'
        return self.state()


def finish(context, job, drawing, settings):
    """Write the drawing into Blender objects; remember it for the exporters."""
    from . import output
    t0 = time.perf_counter()
    if settings.on_surface and any(st.points3d is None for st in drawing.strokes):
        dm = job.depth_map
        if dm is None:
            from ..core.scene.visibility import zbuffer
            dm = zbuffer(job.scene.surfaces, job.scene.camera, resolution=job.resolution)
        output.lift_strokes(drawing.strokes, job.scene.camera, dm)
        known = set(job.source_of) | set(job.source_of.values())
        if any(st.source not in known for st in drawing.strokes):
            objs_b = [context.scene.objects[n] for n in job.objects]
            output.assign_sources(drawing.strokes, known, output.object_kdtree(context, objs_b))
    objs = output.write_results(context, drawing, job.scene.camera, job.style.lower(),
                                job.source_of, output=settings.output,
                                min_width=settings.min_width,
                                width_scale=settings.world_width_scale,
                                on_surface=settings.on_surface,
                                tolerance=output.style_tolerance(job.style, job.options))
    _LAST[context.scene.name] = (job.fingerprint, drawing, job.scene.camera)
    _store_pin(context.scene, job, drawing)
    t1 = time.perf_counter()
    job.seconds["output"] = t1 - t0
    context.view_layer.update()        # Blender evaluates the new objects (bevels, curves) now,
    job.seconds["evaluate"] = time.perf_counter() - t1     # so the timing shows that cost too
    return objs


def last_drawing(context, settings):
    """The drawing of the last Generate with the same settings, or None."""
    got = _LAST.get(context.scene.name)
    if got and got[0] == _settings_fingerprint(settings):
        return got[1]
    return None


def generate(context, settings=None, objects=None, progress=None, write=True):
    """Synchronous Generate -> ``(objects, drawing, stats, job)``."""
    settings = settings or context.scene.textart
    t0 = time.perf_counter()
    job = prepare(context, settings, objects)
    drawing, stats = compute(job, progress)
    objs = finish(context, job, drawing, settings) if write else []
    secs = stats["seconds"]
    secs.update(job.seconds)
    secs["total"] = time.perf_counter() - t0
    stats["objects"] = [o.name for o in objs]
    stats["skipped"] = [f"{n}: {r}" for n, r in job.report]
    return objs, drawing, stats, job


def drawing_for_export(context, settings):
    """The drawing to export: the last Generate's if the settings are unchanged, else a new one."""
    d = last_drawing(context, settings)
    if d is not None:
        return d
    _, drawing, _, _ = generate(context, settings, write=False)
    return drawing


