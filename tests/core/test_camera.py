import numpy as np
import pytest

from textart_addon.core.scene.camera import Camera, page_size
from textart_addon.core.errors import RenderError


def _gl_lookat(eye, target, up):
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up); r /= np.linalg.norm(r)
    u = np.cross(r, f)
    V = np.eye(4)
    V[0, :3], V[1, :3], V[2, :3] = r, u, -f
    V[:3, 3] = -V[:3, :3] @ eye
    return V


def test_page_sizes():
    assert page_size("A4") == (210.0, 297.0)
    assert page_size("a4-landscape") == (297.0, 210.0)
    assert page_size("Letter") == (215.9, 279.4)
    assert page_size((100, 50)) == (100.0, 50.0)
    for bad in ("B7", (0, 10), (np.nan, 5)):
        with pytest.raises(RenderError):
            page_size(bad)


def test_ortho_look_at_maps_target_to_centre_and_scales():
    cam = Camera.look_at((0, -10, 0), (0, 0, 0), up=(0, 0, 1), ortho_scale=4.0, page=(200, 100))
    assert cam.is_ortho
    np.testing.assert_allclose(cam.project([0, 0, 0]), [100, 50])
    # larger side 200 mm <-> 4 world units: 50 mm per unit; +x is page right, +z page up
    np.testing.assert_allclose(cam.project([1, 3, 0.5]), [150, 75])
    np.testing.assert_allclose(cam.depth([[0, 0, 0], [0, 2, 0]]), [10, 12])
    np.testing.assert_allclose(cam.view_dirs(np.zeros((2, 3))), [[0, -1, 0]] * 2)
    np.testing.assert_allclose(cam.page_matrix[2], [0, 0, 0, 1])


def test_perspective_fov_and_page_matrix_is_projective():
    cam = Camera.look_at((0, -10, 0), (0, 0, 0), fov_deg=90, page=(200, 200))
    # 90 degrees across 200 mm: a point at 45 degrees lands on the page edge
    np.testing.assert_allclose(cam.project([10, 0, 0]), [200, 100], atol=1e-12)
    np.testing.assert_allclose(cam.project([0, 10, 10]), [100, 150], atol=1e-12)
    pts = np.random.default_rng(0).normal(size=(20, 3))
    XYW = np.c_[pts, np.ones(20)] @ cam.page_matrix.T
    np.testing.assert_allclose(XYW[:, :2] / XYW[:, 2:], cam.project(pts))
    np.testing.assert_allclose(XYW[:, 2], cam.depth(pts))          # W == depth
    v = cam.view_dirs(pts)
    np.testing.assert_allclose(v, (cam.eye - pts) / np.linalg.norm(cam.eye - pts, axis=1)[:, None])


def test_shift_moves_picture_by_fraction_of_larger_side():
    a = Camera.look_at((0, -10, 0), (0, 0, 0), ortho_scale=2, page=(300, 200))
    b = Camera.look_at((0, -10, 0), (0, 0, 0), ortho_scale=2, page=(300, 200), shift=(0.1, -0.2))
    np.testing.assert_allclose(b.project([0.3, 0, 0.2]) - a.project([0.3, 0, 0.2]), [30, -60])


@pytest.mark.parametrize("ortho", [False, True])
def test_from_matrix_matches_gl_projection(ortho):
    eye = np.array([3.0, -7.0, 4.0])
    V = _gl_lookat(eye, np.zeros(3), np.array([0, 0, 1.0]))
    n, f = 0.1, 100.0
    if ortho:
        s = 2.5
        Pm = np.diag([1 / s, 1 / s * 1.5, -2 / (f - n), 1.0]); Pm[2, 3] = -(f + n) / (f - n)
    else:
        t = 1 / np.tan(np.radians(25))
        Pm = np.array([[t, 0, 0.2, 0], [0, t * 1.5, 0, 0],
                       [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)], [0, 0, -1, 0]])
    M = Pm @ V
    cam = Camera.from_matrix(M, page=(300, 200), view_matrix=V if ortho else None)
    pts = np.random.default_rng(1).uniform(-1, 1, (50, 3))
    clip = np.c_[pts, np.ones(50)] @ M.T
    ndc = clip[:, :2] / clip[:, 3:]
    np.testing.assert_allclose(cam.project(pts), (ndc + 1) / 2 * [300, 200], atol=1e-9)
    zc = (np.c_[pts, np.ones(50)] @ V.T)[:, 2]
    np.testing.assert_allclose(cam.depth(pts), -zc, atol=1e-9)
    np.testing.assert_allclose(cam.forward, -eye / np.linalg.norm(eye), atol=1e-9)
    if not ortho:
        np.testing.assert_allclose(cam.eye, eye, atol=1e-9)


class _Box:
    """Minimal surface stand-in: a flat-ish patch evaluated on a box."""
    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.domain = ((0.0, 1.0), (0.0, 1.0))

    def evaluate(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        x = self.lo[0] + u * (self.hi[0] - self.lo[0])
        y = self.lo[1] + v * (self.hi[1] - self.lo[1])
        z = self.lo[2] + (u * (1 - v) + v * (1 - u)) * (self.hi[2] - self.lo[2])
        return np.stack([x, y, z], -1)


@pytest.mark.parametrize("ortho", [False, True])
def test_from_view_fits_page_with_margins(ortho):
    s = _Box((-2, -1, 0), (4, 1, 3))
    cam = Camera.from_view([s], (1, -2, 1), ortho=ortho, page="A4-landscape", margin_mm=15)
    u = np.linspace(0, 1, 40)
    q = cam.project(s.evaluate(u[:, None], u[None, :]).reshape(-1, 3))
    lo, hi = q.min(0), q.max(0)
    assert np.all(lo >= 15 - 1e-6) and np.all(hi <= np.array([297, 210]) - 15 + 1e-6)
    # touches the margin on at least one axis and is centred
    slack = np.minimum(lo - 15, np.array([297, 210]) - 15 - hi)
    assert slack.min() < 1e-6
    np.testing.assert_allclose((lo + hi) / 2, [148.5, 105], atol=1e-6)
    # page up is world +z: a higher point projects higher
    c = np.array([1.0, 0, 1.5])
    assert cam.project(c + [0, 0, 0.1])[1] > cam.project(c)[1]
    np.testing.assert_allclose(-cam.forward, np.array([1, -2, 1]) / np.sqrt(6), atol=1e-12)


def test_from_view_along_z_uses_y_up():
    s = _Box((-1, -1, 0), (1, 1, 1))
    cam = Camera.from_view([s], (0, 0, 1), ortho=True, page=(100, 100))
    assert cam.project([0, 0.5, 0.5])[1] > cam.project([0, 0, 0.5])[1]
    assert cam.project([0.5, 0, 0.5])[0] > cam.project([0, 0, 0.5])[0]


def test_bad_camera_input():
    with pytest.raises(RenderError):
        Camera.look_at((0, 0, 0), (0, 0, 0))
    with pytest.raises(RenderError):
        Camera.look_at((0, 0, 5), (0, 0, 0), up=(0, 0, 1))
    with pytest.raises(RenderError):
        Camera.from_matrix(np.full((4, 4), np.nan))


def test_batched_sampling_and_overflow_match_surface_by_surface():
    """sample_surfaces / overflow_points batch the surfaces: the same points, in the same order,
    as one surface at a time (and each surface's own evaluate up to rounding: the basis-matrix
    products sum in another order)."""
    from textart_addon.core.geometry.grids import grid_points
    from textart_addon.core import models
    from textart_addon.core.scene.camera import Camera, sample_surfaces, overflow_points
    for name in ("teapot", "table"):
        S = models.load(name)
        cam = Camera.from_view(S, (1, -2, 1), page=(200, 150))
        got = sample_surfaces(S, 24)
        one = []
        for s in S:
            (u0, u1), (v0, v1) = s.domain
            P = s.evaluate(np.linspace(u0, u1, 24)[:, None], np.linspace(v0, v1, 24)[None, :])
            one.append(P.reshape(-1, 3))
            U, V = np.linspace(u0, u1, 24), np.linspace(v0, v1, 24)
            assert grid_points([s], [(U, V)])[0].tobytes() == got[len(one) * 576 - 576:][:576].tobytes()
        one = np.concatenate(one)
        assert got.shape == one.shape and np.abs(got - one).max() < 1e-13 * np.abs(one).max()
        box = ((60.0, 40.0), (140.0, 110.0))            # cuts through the picture
        got = overflow_points(S, cam.page_matrix, *box)
        one = np.concatenate([overflow_points([s], cam.page_matrix, *box) for s in S])
        assert len(got) > 100 and got.tobytes() == one.tobytes()


def test_overflow_bezier_shortcut_is_bezier_patches():
    """overflow_points takes a one-patch surface's own net: what bezier_patches gives, bit for
    bit; other surfaces (several spans) are not taken."""
    from textart_addon.core import models
    from textart_addon.core.geometry.knots import bezier_patches
    from textart_addon.core.scene.camera import _bezier_net
    n = 0
    for s in models.load("teapot") + models.load("cones"):
        got = _bezier_net(s)
        if got is None:
            continue
        H, B = bezier_patches(s)
        assert got[0].tobytes() == H.tobytes() and got[1].tobytes() == B.tobytes()
        n += 1
    assert n >= 32
    assert _bezier_net(models.load("pawn")[0]) is None and _bezier_net(models.load("torus")[0]) is None
