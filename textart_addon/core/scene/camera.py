"""Camera: world -> page (millimetres, origin bottom-left, y up) and view depth.

Every camera is stored as two linear maps of homogeneous world points ``[x, y, z, 1]``:

* ``page_matrix`` ``(3, 4)``: ``[X, Y, W] = page_matrix @ [x, y, z, 1]``, page point ``(X/W, Y/W)``
  in mm.  ``W == 1`` for orthographic cameras, ``W == depth`` for perspective ones, so rational
  curves project exactly (multiply homogeneous control points by ``page_matrix``).
* ``depth_row`` ``(4,)``: ``depth = depth_row @ [x, y, z, 1]``, the distance along the view axis
  (positive in front of the camera).  This is Blender's depth-pass value (z along the camera axis).

Conventions: ``forward`` is the unit viewing direction (from the eye into the scene); a
``view_dir`` given to :meth:`Camera.from_view` points the other way, *toward the viewer*.
Page sizes are ``(width_mm, height_mm)`` or a name from :data:`PAGE_SIZES` (``'A4'``, ``'A4-landscape'``…).
"""
from __future__ import annotations

import numpy as np

from ..errors import RenderError
from ..geometry.columns import col_max, col_min
from ..geometry.vnorm import vnorm

MM_PER_INCH = 25.4

PAGE_SIZES = {
    "A5": (148.0, 210.0),
    "A4": (210.0, 297.0),
    "A3": (297.0, 420.0),
    "A2": (420.0, 594.0),
    "LETTER": (215.9, 279.4),
    "LEGAL": (215.9, 355.6),
    "SQUARE": (200.0, 200.0),
}


MIN_PAGE_MM, MAX_PAGE_MM = 1.0, 10_000.0      # page sides in mm


def page_size(page) -> tuple[float, float]:
    """Page size in mm from a name (``'A4'``, ``'a3-landscape'``, ``'Letter'``…) or a ``(w, h)`` tuple.

    Raises :class:`RenderError` for unknown names and non-positive or non-finite sizes."""
    if isinstance(page, str):
        key = page.strip().upper().replace(" ", "-")
        landscape = False
        for suffix in ("-LANDSCAPE", "-L"):
            if key.endswith(suffix) and key[: -len(suffix)] in PAGE_SIZES:
                key, landscape = key[: -len(suffix)], True
                break
        if key not in PAGE_SIZES:
            raise RenderError(f"unknown page size {page!r}; use one of "
                              f"{', '.join(sorted(PAGE_SIZES))} (optionally '-landscape') or (width_mm, height_mm).")
        w, h = PAGE_SIZES[key]
        return (h, w) if landscape else (w, h)
    try:
        w, h = (float(x) for x in page)
    except (TypeError, ValueError):
        raise RenderError(f"page size must be a name or (width_mm, height_mm), got {page!r}.") from None
    if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0):
        raise RenderError(f"page size must be positive and finite, got ({w}, {h}) mm.")
    if not (MIN_PAGE_MM <= w <= MAX_PAGE_MM and MIN_PAGE_MM <= h <= MAX_PAGE_MM):
        raise RenderError(f"page size ({w:g}, {h:g}) mm is outside {MIN_PAGE_MM:g}..{MAX_PAGE_MM:g} mm "
                          f"per side (a 10 m plotter roll is the largest page).")
    return (w, h)


def _unit(v, what):
    v = np.asarray(v, dtype=float).reshape(3)
    n = np.linalg.norm(v)
    if not np.isfinite(n) or n < 1e-12:
        raise RenderError(f"{what} must be a non-zero finite 3-vector, got {v.tolist()}.")
    return v / n


def _basis(forward, up):
    """Right-handed camera basis (right, true_up, forward) with ``up`` projected orthogonal."""
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:
        raise RenderError("camera up vector is parallel to the viewing direction.")
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    return right, true_up


class Camera:
    """Orthographic or perspective camera mapping world points to page millimetres.

    Build with :meth:`look_at`, :meth:`from_view` or :meth:`from_matrix`; the constructor takes the
    raw maps: ``page_matrix (3,4)``, ``depth_row (4,)``, ``page`` (w_mm, h_mm), ``is_ortho``,
    ``eye (3,)`` (the camera position; for ortho a point on the axis in front of the scene) and
    ``forward (3,)`` (unit, into the scene)."""

    def __init__(self, page_matrix, depth_row, page, is_ortho, eye, forward, up=None):
        self.page_matrix = np.array(page_matrix, dtype=float).reshape(3, 4)
        self.depth_row = np.array(depth_row, dtype=float).reshape(4)
        self.page_size = page_size(page)
        self.is_ortho = bool(is_ortho)
        self.eye = np.array(eye, dtype=float).reshape(3)
        self.forward = _unit(forward, "camera forward direction")
        self.up = None if up is None else _unit(up, "camera up vector")
        if not (np.all(np.isfinite(self.page_matrix)) and np.all(np.isfinite(self.depth_row))):
            raise RenderError("camera matrix contains NaN or infinite values.")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def look_at(cls, eye, target, up=(0, 0, 1), fov_deg=None, ortho_scale=None, page="A4",
                shift=(0.0, 0.0)):
        """Camera at ``eye`` looking at ``target``.

        Give ``fov_deg`` (perspective; full angle across the *larger* page side, Blender's sensor
        fit AUTO) or ``ortho_scale`` (orthographic; world units across the larger page side, as
        Blender's ``ortho_scale``).  Neither: perspective with 40°.  ``shift`` (sx, sy) moves the
        picture like Blender's lens shift, in fractions of the larger page side.  ``target`` maps to
        the page centre (plus shift)."""
        w, h = page_size(page)
        eye = np.asarray(eye, dtype=float).reshape(3)
        target = np.asarray(target, dtype=float).reshape(3)
        forward = _unit(target - eye, "eye - target")
        right, true_up = _basis(forward, _unit(up, "up vector"))
        big = max(w, h)
        cx = w / 2 + float(shift[0]) * big
        cy = h / 2 + float(shift[1]) * big
        R = np.stack([right, true_up, forward])          # rows: camera axes
        t = -R @ eye                                     # camera coords = R p + t
        view = np.zeros((3, 4))
        view[:, :3] = R
        view[:, 3] = t
        if ortho_scale is not None:
            s = float(ortho_scale)
            if not (np.isfinite(s) and s > 0):
                raise RenderError(f"ortho_scale must be positive, got {ortho_scale}.")
            k = big / s
            P = np.array([[k, 0, 0, cx], [0, k, 0, cy], [0, 0, 0, 1.0]])
            P = P @ np.vstack([view, [0, 0, 0, 1.0]])
            return cls(P, view[2], (w, h), True, eye, forward, true_up)
        fov = 40.0 if fov_deg is None else float(fov_deg)
        if not (0.0 < fov < 179.0):
            raise RenderError(f"field of view must be in (0, 179) degrees, got {fov_deg}.")
        k = (big / 2) / np.tan(np.radians(fov) / 2)     # mm per unit of x/z
        P = np.array([[k, 0, cx, 0], [0, k, cy, 0], [0, 0, 1.0, 0]]) @ np.vstack([view, [0, 0, 0, 1.0]])
        return cls(P, view[2], (w, h), False, eye, forward, true_up)

    @classmethod
    def from_matrix(cls, matrix, page="A4", view_matrix=None):
        """Camera from a 4×4 world→clip matrix (OpenGL convention, NDC in [-1, 1], w = -z_camera),
        e.g. Blender's ``cam.calc_matrix_camera(depsgraph, x=W, y=H) @ cam.matrix_world.inverted()``.
        NDC (-1, -1) maps to the page's bottom-left corner, (1, 1) to its top-right.

        Depth: perspective cameras use clip ``w`` (= z along the camera axis, Blender's depth pass).
        Orthographic depth needs the camera position: pass ``view_matrix`` (world→camera 4×4,
        ``matrix_world.inverted()``); without it depth is measured from the near clip plane."""
        M = np.asarray(matrix, dtype=float)
        if M.shape != (4, 4) or not np.all(np.isfinite(M)):
            raise RenderError("camera matrix must be a finite 4x4 array.")
        w, h = page_size(page)
        to_page = np.array([[w / 2, 0, 0, w / 2], [0, h / 2, 0, h / 2], [0, 0, 0, 1.0]])
        P = to_page @ M
        is_ortho = np.allclose(M[3, :3], 0.0, atol=1e-12 * max(1.0, np.abs(M).max()))
        if not is_ortho:
            D = M[3].copy()                      # w = -z_cam = depth
            g = np.linalg.norm(D[:3])
            if g < 1e-12:
                raise RenderError("camera matrix is singular.")
            # Blender's w row is exactly (-R2, -t2) with |R2| = 1, but normalise for safety.
            D /= g
            P /= g
            forward = D[:3]
            A = M[[0, 1, 3], :3]
            try:
                eye = np.linalg.solve(A, -M[[0, 1, 3], 3])
            except np.linalg.LinAlgError:
                raise RenderError("camera matrix is singular.") from None
            true_up = M[1, :3] - np.dot(M[1, :3], forward) * forward
            return cls(P, D, (w, h), False, eye, forward, true_up)
        if abs(M[3, 3]) < 1e-12:
            raise RenderError("camera matrix is singular.")
        M = M / M[3, 3]
        P = to_page @ M
        r0, r1 = M[0, :3], M[1, :3]
        if np.linalg.norm(r0) < 1e-12 or np.linalg.norm(r1) < 1e-12:
            raise RenderError("camera matrix is singular.")
        z_axis = np.cross(r0 / np.linalg.norm(r0), r1 / np.linalg.norm(r1))  # camera +z (toward viewer)
        forward = -z_axis
        if view_matrix is not None:
            V = np.asarray(view_matrix, dtype=float).reshape(4, 4)
            D = -V[2]                        # depth = -z_cam
            forward = D[:3] / np.linalg.norm(D[:3])
            eye = np.linalg.solve(V[:3, :3], -V[:3, 3])
        else:
            a = float(np.dot(M[2, :3], z_axis))  # z_ndc = a z_cam + b, a < 0
            if abs(a) < 1e-15:
                raise RenderError("orthographic camera matrix has no depth row.")
            # depth from the near plane: (z_ndc + 1) / (-a)
            D = -(M[2] + np.array([0, 0, 0, 1.0])) / a
            # a point on the axis at the near plane: solve x_ndc = y_ndc = 0, z_ndc = -1
            eye = np.linalg.lstsq(M[:3, :3], -M[:3, 3] + np.array([0, 0, -1.0]), rcond=None)[0]
        true_up = r1 - np.dot(r1, forward) * forward
        return cls(P, D, (w, h), True, eye, forward, true_up)

    @classmethod
    def from_view(cls, surfaces, view_dir, ortho=False, page="A4", margin_mm=10.0, fov_deg=30.0,
                  samples=24, points=None):
        """Camera looking at the model centre from ``view_dir`` (a direction *toward the viewer*),
        page up = world +z (or +y when the view is along z), the picture fitted into the page
        minus ``margin_mm`` on every side and centred.  Fitting uses the projected hull of
        ``samples × samples`` points per surface (plus its control-point bbox corners are not
        used: the drawn surface is what must fit).  ``points``: ``sample_surfaces(surfaces,
        samples)`` when the caller already has it (it is not modified)."""
        w, h = page_size(page)
        pts = sample_surfaces(surfaces, samples) if points is None else points
        try:
            margin_mm = float(margin_mm)
        except (TypeError, ValueError):
            raise RenderError(f"the page margin must be a number of mm, got {margin_mm!r}.") from None
        if not (np.isfinite(margin_mm) or margin_mm == np.inf) or margin_mm < 0:
            raise RenderError(f"the page margin must be zero or a positive number of mm, got {margin_mm}.")
        avail_w, avail_h = w - 2 * margin_mm, h - 2 * margin_mm
        if avail_w <= 0 or avail_h <= 0:
            raise RenderError(f"margin {margin_mm} mm leaves no room on a {w:g}x{h:g} mm page.")
        probe = cls.view_probe(pts, view_dir, ortho, (w, h), fov_deg)
        eye = probe.eye
        for _ in range(4):          # sampled fit, then make sure nothing between samples sticks out
            P = _fit_matrix(probe.page_matrix, probe.project(pts), w, h, avail_w, avail_h)
            # half the margin stays free for stroke widths (the sampled fit touches the margin)
            extra = overflow_points(surfaces, P, (margin_mm / 2, margin_mm / 2),
                                    (w - margin_mm / 2, h - margin_mm / 2))
            if not len(extra):
                break
            pts = np.concatenate([pts, extra])
        return cls(P, probe.depth_row, (w, h), ortho, eye, probe.forward, probe.up)

    @classmethod
    def view_probe(cls, points, view_dir, ortho=False, page="A4", fov_deg=30.0):
        """The camera :meth:`from_view` starts from, before fitting: looking at the centre of
        ``points (N, 3)``'s bounding box from ``view_dir``, from 3 radii away (ortho, 1 world unit
        across the larger page side) or from where a ``fov_deg`` cone holds the points' bounding
        sphere.  Its picture differs from the fitted one by a scale and a shift only (so its
        aspect ratio is the fitted picture's)."""
        w, h = page_size(page)
        v = _unit(view_dir, "view direction")
        pts = points
        lo, hi = col_min(pts), col_max(pts)
        centre = (lo + hi) / 2
        size = float(np.linalg.norm(hi - lo))
        if not np.isfinite(size) or size <= 1e-12 * max(1.0, float(np.abs(centre).max())):
            raise RenderError("the surfaces have no extent (every one collapses to a point): "
                              "nothing to draw.")
        radius = max(float(vnorm(pts - centre, axis=1).max()), 1e-9)
        up = np.array([0, 0, 1.0]) if abs(v[2]) < 0.999 else np.array([0, 1.0, 0])
        if ortho:
            eye = centre + v * (3.0 * radius)
            return cls.look_at(eye, centre, up, ortho_scale=1.0, page=(w, h))
        dist = radius / np.sin(np.radians(fov_deg) / 2)
        eye = centre + v * dist
        return cls.look_at(eye, centre, up, fov_deg=fov_deg, page=(w, h))

    # ------------------------------------------------------------------ mapping
    def _homog(self, points):
        p = np.asarray(points, dtype=float)
        if p.shape[-1] != 3:
            raise RenderError(f"points must have shape (..., 3), got {p.shape}.")
        return p

    def project_h(self, points):
        """Homogeneous page coordinates ``(..., 3)`` = ``[X, Y, W]`` of world points ``(..., 3)``."""
        p = self._homog(points)
        return p @ self.page_matrix[:, :3].T + self.page_matrix[:, 3]

    def project(self, points):
        """Page coordinates in mm ``(..., 2)`` of world points ``(..., 3)``."""
        XYW = self.project_h(points)
        return XYW[..., :2] / XYW[..., 2:3]

    def depth(self, points):
        """Distance along the view axis ``(...,)`` (positive in front of the camera)."""
        p = self._homog(points)
        return p @ self.depth_row[:3] + self.depth_row[3]

    def project_with_depth(self, points):
        """``(page (..., 2), depth (...,))`` in one call."""
        return self.project(points), self.depth(points)

    def view_dirs(self, points):
        """Unit vectors ``(..., 3)`` from the points toward the viewer."""
        p = self._homog(points)
        if self.is_ortho:
            return np.broadcast_to(-self.forward, p.shape).copy()
        d = self.eye - p
        n = vnorm(d, axis=-1, keepdims=True)
        return d / np.where(n > 0, n, 1.0)

    def facing(self, points, normals):
        """Cosine ``(...,)`` between the normals and the direction toward the viewer: > 0 front-facing,
        < 0 back-facing, ≈ 0 on the silhouette."""
        n = np.asarray(normals, dtype=float)
        return np.sum(self.view_dirs(points) * n, axis=-1)

    def pixel_size_world(self, points, resolution):
        """World-space size ``(...,)`` of one depth-map pixel at the given points (larger page side
        = ``resolution`` pixels)."""
        mm_per_px = max(self.page_size) / float(resolution)
        return mm_per_px / self.mm_per_world(points)

    def mm_per_world(self, points):
        """Page millimetres per world unit ``(...,)`` for a small displacement orthogonal to the
        view axis at the given points."""
        r = self.page_matrix[0, :3]
        k = float(np.linalg.norm(r - np.dot(r, self.forward) * self.forward))
        shape = np.shape(points)[:-1]
        if self.is_ortho:
            return np.full(shape, k)
        return k / np.maximum(self.depth(points), 1e-12)

    def __repr__(self):
        kind = "ortho" if self.is_ortho else "perspective"
        return (f"Camera({kind}, eye={np.round(self.eye, 4).tolist()}, forward="
                f"{np.round(self.forward, 4).tolist()}, page={self.page_size})")


def _fit_matrix(page_matrix, q, w, h, avail_w, avail_h):
    """The page matrix ``(3, 4)`` that scales and centres the projected points ``q (N, 2)`` (of
    ``page_matrix``) into the ``avail_w × avail_h`` middle of a ``w × h`` page."""
    q = q - np.array([w / 2, h / 2])
    qlo, qhi = col_min(q), col_max(q)
    ext = np.maximum(qhi - qlo, 1e-12)
    k = min(avail_w / ext[0], avail_h / ext[1])
    mid = (qlo + qhi) / 2 * k
    # scale about the page centre, then translate the hull's centre to the page centre
    S = np.array([[k, 0, 0], [0, k, 0], [0, 0, 1.0]])
    T = np.array([[1, 0, w / 2 - mid[0]], [0, 1, h / 2 - mid[1]], [0, 0, 1.0]])
    C = np.array([[1, 0, -w / 2], [0, 1, -h / 2], [0, 0, 1.0]])
    return T @ S @ C @ page_matrix


def overflow_points(surfaces, page_matrix, lo, hi, depth=5, slack=1e-3):
    """World points ``(K, 3)`` of the surfaces whose page images may leave the box ``[lo, hi]``
    (mm) under ``page_matrix``, found with a guarantee: each Bézier patch is projected exactly
    (homogeneous control net through the projective page map); a patch whose control points all
    lie in front of the camera and inside the box is inside (convex hull property); the others
    are split 2 × 2 down to ``depth`` levels and the corners of what is left that project more
    than ``slack`` mm outside the box are returned.  Empty when the whole picture is inside."""
    from ..geometry import bezier as bz
    from ..geometry.knots import bezier_patches
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    M = np.asarray(page_matrix, float)
    # the patches of every surface, one batch per net shape (a patch's test and split depend on
    # it alone; per surface the surviving patches keep their order, see below)
    groups = {}
    for k, s in enumerate(surfaces):
        if getattr(s, "knots_u", None) is None:
            continue          # not a NURBS surface: other kinds bound their own image (mesh: its vertices)
        H, boxes = _bezier_net(s) or bezier_patches(s)    # (P, p+1, q+1, 4), (P, 2, 2)
        Q = H @ M.T                                       # homogeneous page nets (P, p+1, q+1, 3)
        groups.setdefault(Q.shape[1:], []).append((k, Q, boxes))
    left = {}
    for items in groups.values():
        Q = np.concatenate([it[1] for it in items])
        boxes = np.concatenate([it[2] for it in items])
        sid = np.concatenate([np.full(len(it[1]), it[0]) for it in items])
        for level in range(depth + 1):
            W = Q[..., 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                xy = Q[..., :2] / W[..., None]
            inside = ((W > 0).all(axis=(1, 2)) & (xy >= lo).all(axis=(1, 2, 3))
                      & (xy <= hi).all(axis=(1, 2, 3)))
            Q, boxes, sid = Q[~inside], boxes[~inside], sid[~inside]
            if not len(Q) or level == depth:
                break
            Q, boxes = _split_patches(bz, Q, boxes)
            sid = np.concatenate([sid, sid, sid, sid])    # the order of _split_patches' quarters
        # a stable sort by surface: each surface's patches in the order of splitting it alone
        order = np.argsort(sid, kind="stable")
        boxes, sid = boxes[order], sid[order]
        for k in np.unique(sid):
            left[int(k)] = boxes[sid == k]
    out = []
    for k in sorted(left):
        s, boxes = surfaces[k], left[k]
        u = boxes[:, 0, :].reshape(-1, 2)
        v = boxes[:, 1, :].reshape(-1, 2)
        P = s.evaluate(np.repeat(u, 2, axis=1).reshape(-1), np.tile(v, (1, 2)).reshape(-1))
        out.append(np.asarray(P, float).reshape(-1, 3))
    if not out:
        return np.zeros((0, 3))
    P = np.concatenate(out)
    P = P[np.all(np.isfinite(P), axis=1)]
    X = P @ np.asarray(page_matrix, float)[:, :3].T + np.asarray(page_matrix, float)[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        q = X[:, :2] / X[:, 2:3]
    far = (X[:, 2] <= 0) | np.any(q < lo - slack, axis=1) | np.any(q > hi + slack, axis=1)
    return P[far]


def _bezier_net(s):
    """``(patches (1, p+1, q+1, 4), boxes (1, 2, 2))`` of a surface that is one Bézier patch
    (clamped knots, one span each way): its own homogeneous net (what
    :func:`~textart_addon.core.geometry.knots.bezier_patches` returns for it, without the knot
    refinement); None for any other surface."""
    p, q, ku, kv = s.degree_u, s.degree_v, s.knots_u, s.knots_v
    if not (len(ku) == 2 * p + 2 and len(kv) == 2 * q + 2 and ku[0] == ku[p] and ku[p + 1] == ku[-1]
            and kv[0] == kv[q] and kv[q + 1] == kv[-1]):
        return None
    box = np.array([[[ku[p], ku[p + 1]], [kv[q], kv[q + 1]]]], dtype=float)
    return np.asarray(s.homogeneous, dtype=float)[None], box


def _split_patches(bz, Q, boxes):
    """Each patch ``(N, p+1, q+1, d)`` split in four (halves in u then v) with its parameter box."""
    a, b = bz.subdivide(np.swapaxes(Q, 1, 2))             # along u
    Q2 = np.concatenate([np.swapaxes(a, 1, 2), np.swapaxes(b, 1, 2)])
    um = boxes[:, 0].mean(axis=1)
    bu = np.concatenate([boxes.copy(), boxes.copy()])
    n = len(boxes)
    bu[:n, 0, 1] = um
    bu[n:, 0, 0] = um
    a, b = bz.subdivide(Q2)                               # along v
    vm = bu[:, 1].mean(axis=1)
    bv = np.concatenate([bu.copy(), bu.copy()])
    m = len(bu)
    bv[:m, 1, 1] = vm
    bv[m:, 1, 0] = vm
    return np.concatenate([a, b]), bv


def sample_surfaces(surfaces, samples=24):
    """``(N, 3)`` points on a uniform ``samples × samples`` parameter grid of every surface
    (the non-finite ones left out)."""
    from ..geometry.grids import grid_points           # the grids in batches
    lines, grids = {}, []
    for s in surfaces:
        (u0, u1), (v0, v1) = s.domain
        for d in ((u0, u1), (v0, v1)):
            if d not in lines:
                lines[d] = np.linspace(d[0], d[1], samples)
        grids.append((lines[(u0, u1)], lines[(v0, v1)]))
    pts = grid_points(list(surfaces), grids)
    P = np.concatenate([np.asarray(x, dtype=float).reshape(-1, 3) for x in pts]) if pts else np.zeros((0, 3))
    ok = np.isfinite(P[:, 0]) & np.isfinite(P[:, 1]) & np.isfinite(P[:, 2])
    if not ok.all():
        P = P[ok]
    if len(P) == 0:
        raise RenderError("no surfaces to look at.")
    return P


__all__ = ["Camera", "PAGE_SIZES", "page_size", "sample_surfaces", "overflow_points", "MM_PER_INCH"]
