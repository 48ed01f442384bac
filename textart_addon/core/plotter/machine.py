"""vpype bridge: pen layers -> :class:`vpype.Document` (CSS px, y down, as vpype works), per-layer
optimisation (vpype's ``linemerge``, ``reloop`` and ``linesort --two-opt`` over blocks, with the
tour improvements of :mod:`.tour`), travel / time figures, and the writers (SVG with vpype's
layers, HPGL with vpype's devices, G-code with vpype-gcode's ``gwrite``)."""
from __future__ import annotations

import io

import numpy as np

from ..errors import InputError, OutputError

PX_PER_MM = 96.0 / 25.4


def vpype_modules():
    """``(vpype, vpype_cli)`` or a clear :class:`InputError` when vpype is not installed."""
    try:
        import vpype
        import vpype_cli
    except ImportError:
        from . import missing_vpype
        raise missing_vpype() from None
    return vpype, vpype_cli


def to_document(layers, page_size, margin=0.0):
    """vpype Document of ``layers`` (list of PenLayer) on a page ``(w, h)`` mm, cropped to the
    page less ``margin`` mm.  Layer properties: ``vp_name``, ``vp_pen_width``, ``vp_color``."""
    vp, _ = vpype_modules()
    w, h = page_size
    doc = vp.Document(page_size=(w * PX_PER_MM, h * PX_PER_MM))
    m = margin * PX_PER_MM
    x0, y0, x1, y1 = m, m, w * PX_PER_MM - m, h * PX_PER_MM - m
    for L in layers:
        lines = []                               # the drawing's order, crossing lines cropped in place
        for P in L.lines:
            if len(P) < 2:
                P = np.vstack([P, P])
            z = (P[:, 0] + 1j * (h - P[:, 1])) * PX_PER_MM
            if z.real.min() >= x0 and z.real.max() <= x1 and z.imag.min() >= y0 and z.imag.max() <= y1:
                lines.append(z)                  # nothing to crop
            else:
                part = vp.LineCollection([z])
                part.crop(x0, y0, x1, y1)        # vpype's crop
                lines.extend(part.lines)
        lc = vp.LineCollection(lines)
        lc.set_property(vp.METADATA_FIELD_NAME, L.name)
        lc.set_property(vp.METADATA_FIELD_PEN_WIDTH, L.pen * PX_PER_MM)
        lc.set_property(vp.METADATA_FIELD_COLOR, vp.Color(*(int(round(255 * c)) for c in L.color)))
        doc.add(lc, L.id, with_metadata=True)
    return doc


def optimize(doc, options):
    """Optimise every layer (in place): vpype ``linemerge`` and ``reloop``, then per layer a
    nearest-vertex greedy tour, vpype's 2-opt over blocks (runs between long jumps), exact
    seams (dynamic programming) and rounds of neighbour-list 2-opt and seam-aware relocation
    until a round gains less than 0.5 % or ``options.optimize_seconds`` pass (see :mod:`.tour`).
    Pen-down paths are unchanged: lines are reordered, reversed or (closed ones) re-seamed.
    ``reloop``'s random seams are seeded (deterministic)."""
    import time
    from . import tour
    _, vpc = vpype_modules()
    t0 = time.perf_counter()
    deadline = t0 + options.optimize_seconds
    tol_mm = options.merge_tolerance
    pipe = f"linemerge --tolerance {tol_mm:g}mm reloop --tolerance {tol_mm:g}mm"
    state = np.random.get_state()
    np.random.seed(0)
    try:
        out = vpc.execute(pipe, doc)
    finally:
        np.random.set_state(state)
    tol = tol_mm * PX_PER_MM
    info = {"pipeline": pipe + " + greedy, block 2-opt, seams, 2-opt, relocate", "layers": {}}
    for lid, lc in out.layers.items():
        lines = lc.lines
        if len(lines) < 2:
            continue
        li = {"lines": len(lines)}
        lines[:] = tour.greedy(lines, tol)
        li["greedy_mm"] = tour.dp_seams(lines, tol) / PX_PER_MM
        li["blocks"] = two_opt_blocks(lc, options.block_gap * PX_PER_MM, options.two_opt_max_blocks)
        cost = tour.dp_seams(lines, tol)
        li["rounds"] = 0
        for _ in range(8):                   # the first round always runs (same result on a busy machine)
            tour.two_opt_lines(lines, deadline=deadline)
            tour.relocate(lines, tol, deadline=deadline)
            new = tour.dp_seams(lines, tol)
            li["rounds"] += 1
            gained = new < cost * (1 - 0.005)
            cost = min(cost, new)
            if not gained or time.perf_counter() > deadline:
                break
        li["after_mm"] = tour.line_travel(lines) / PX_PER_MM
        info["layers"][int(lid)] = li
    info["seconds"] = time.perf_counter() - t0
    return out, info


def two_opt_blocks(lc, gap, max_blocks):
    """2-opt on a big layer: its (sorted) lines cut into blocks wherever the pen-up jump is
    longer than ``gap`` px, each block a proxy two-point line (its start and end), sorted by
    vpype ``linesort --two-opt``; the blocks are laid back in that order (reversed where vpype
    flipped the proxy).  Layers that would give more than ``max_blocks`` blocks keep the greedy
    order.  Returns the number of blocks (0: not done)."""
    vp, vpc = vpype_modules()
    lines = lc.lines
    if len(lines) < 3:
        return 0
    s = np.array([L[0] for L in lines])
    e = np.array([L[-1] for L in lines])
    cut = np.flatnonzero(np.abs(s[1:] - e[:-1]) > gap) + 1
    a = np.concatenate([[0], cut])
    b = np.append(cut, len(lines))
    if len(a) < 3 or len(a) > max_blocks:
        return 0
    proxy = vp.LineCollection()
    key = {}
    for k, (i, j) in enumerate(zip(a.tolist(), b.tolist())):
        # a tiny unique offset on the proxy's end keeps look-ups exact for coinciding blocks
        p = np.array([lines[i][0], lines[j - 1][-1] + 1e-7 * (k + 1)])
        proxy.append(p)
        key[(p[0], p[1])] = (k, False)
        key[(p[1], p[0])] = (k, True)
    doc = vp.Document()
    doc.add(proxy, 1)
    before = proxy.pen_up_length()[0]
    res = vpc.execute("linesort --two-opt --passes 50", doc).layers[1]
    if res.pen_up_length()[0] >= before:
        return 0
    new = []
    for p in res.lines:
        k, rev = key[(p[0], p[-1])]
        blk = lines[a[k]:b[k]]
        new += [np.flip(L) for L in reversed(blk)] if rev else list(blk)
    lc.lines[:] = new
    return len(a)


def travel(doc, options):
    """Pen-down / pen-up lengths (mm) and the estimated plot time of ``doc``: pen-up travel
    between the lines of each layer (vpype's ``pen_up_length``) plus from home (top-left
    corner) to each layer's first line and back from its last (pen changes at home)."""
    per = {}
    down = up = up_home = 0.0
    lifts = 0
    for lid in sorted(doc.layers):
        lc = doc.layers[lid]
        if not len(lc):
            continue
        d = float(lc.length()) / PX_PER_MM
        u = float(lc.pen_up_length()[0]) / PX_PER_MM
        home = (abs(lc.lines[0][0]) + abs(lc.lines[-1][-1])) / PX_PER_MM
        per[int(lid)] = {"name": str(lc.property("vp_name")), "lines": len(lc), "pen_down_mm": d,
                         "pen_up_mm": u, "pen_width_mm": float(lc.property("vp_pen_width")) / PX_PER_MM}
        down += d
        up += u
        up_home += home
        lifts += len(lc)
    t = down / options.speed_down + (up + up_home) / options.speed_up + 2 * lifts * options.lift_time
    return {"pen_down_mm": down, "pen_up_mm": up, "pen_up_home_mm": up_home, "pen_lifts": lifts,
            "time_s": t, "speeds_mm_s": [options.speed_down, options.speed_up],
            "lift_time_s": options.lift_time, "layers": per}


# ---------------------------------------------------------------------------- writers
def svg_text(doc):
    vp, _ = vpype_modules()
    buf = io.StringIO()
    vp.write_svg(buf, doc, page_size=doc.page_size, color_mode="default", set_date=False,
                 source_string="TextArt")
    return buf.getvalue()


def _hpgl_paper(doc, device, page):
    vp, _ = vpype_modules()
    cfg = vp.config_manager.get_plotter_config(device)
    if cfg is None:
        raise InputError(f"unknown HPGL device {device!r} (vpype's devices: "
                         f"{', '.join(sorted(vp.config_manager.config.get('device', {})))}).")
    if page != "auto":
        if cfg.paper_config(page) is None:
            raise InputError(f"HPGL device {device!r} has no paper {page!r} "
                             f"({', '.join(p.name for p in cfg.paper_configs)}).")
        return page
    w, h = sorted(doc.page_size)
    best = None
    for p in cfg.paper_configs:
        if p.paper_size is None:
            continue
        pw, ph = sorted(p.paper_size)
        if pw >= w - 1 and ph >= h - 1 and (best is None or pw * ph < best[0]):
            best = (pw * ph, p.name)
    if best is None:
        raise InputError(f"the page ({doc.page_size[0] / PX_PER_MM:.0f} x {doc.page_size[1] / PX_PER_MM:.0f} mm) "
                         f"fits no paper of HPGL device {device!r}.")
    return best[1]


def hpgl_text(doc, device="hp7475a", page="auto"):
    vp, _ = vpype_modules()
    paper = _hpgl_paper(doc, device, page)
    buf = io.StringIO()
    w, h = doc.page_size
    vp.write_hpgl(buf, doc, page_size=paper, landscape=w > h, center=False, device=device,
                  velocity=None, quiet=True)
    return buf.getvalue()


def gcode_text(doc, profile="gcodemm"):
    """G-code of ``doc`` by vpype-gcode's ``gwrite`` (a vpype plugin) with ``profile``."""
    vp, vpc = vpype_modules()
    try:
        import vpype_gcode  # noqa: F401  (registers its profiles)
    except ImportError:
        raise InputError("G-code output needs the vpype-gcode plugin: pip install vpype-gcode==0.13.0 "
                         "(see requirements.txt).") from None
    profiles = [p for p in vp.config_manager.config.get("gwrite", {}) if p != "default_profile"]
    if profile not in profiles:
        raise InputError(f"unknown G-code profile {profile!r} (vpype-gcode: {', '.join(profiles)}).")
    from vpype_gcode.gwrite import gwrite
    raw = getattr(gwrite.callback, "__wrapped__", None)     # the plugin's own function
    if raw is None:
        raise InputError("this vpype-gcode version has no gwrite function to call (pin vpype-gcode==0.13.0).")
    buf = io.StringIO()
    buf.name = "output.gcode"
    import contextlib
    with contextlib.redirect_stderr(io.StringIO()):            # the profile's info line
        raw(doc, buf, profile, ())
    return buf.getvalue()


def layer_document(doc, lid):
    """A Document with only layer ``lid`` of ``doc`` (for one file per pen)."""
    vp, _ = vpype_modules()
    one = vp.Document(page_size=doc.page_size)
    one.add(doc.layers[lid].clone(doc.layers[lid].lines), lid, with_metadata=True)
    one.layers[lid].metadata = dict(doc.layers[lid].metadata)
    return one


__all__ = ["to_document", "optimize", "travel", "svg_text", "hpgl_text", "gcode_text",
           "layer_document", "PX_PER_MM", "vpype_modules"]
