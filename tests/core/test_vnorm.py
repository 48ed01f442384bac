"""core/geometry/vnorm: the same bits as np.linalg.norm along an axis (all layouts used)."""
import numpy as np
import pytest

from textart_addon.core.geometry.vnorm import vnorm


@pytest.mark.parametrize("shape,axis", [((1000, 3), -1), ((1000, 3), 1), ((777, 2), 1),
                                        ((50, 9, 3), 2), ((50, 9, 3), 1), ((3, 600), 0),
                                        ((5000, 17), 1), ((4,), 0)])
@pytest.mark.parametrize("keepdims", [False, True])
def test_vnorm_bitwise_equal_to_linalg_norm(shape, axis, keepdims):
    rng = np.random.default_rng(7)
    x = rng.normal(size=shape) * np.exp(rng.normal(size=shape) * 8)
    x.flat[::11] = 0.0
    for a in (x, x[::-1], np.asfortranarray(x), x.T.copy().T, x * np.float32(1),
              np.moveaxis(x, 0, -1).copy() if x.ndim > 1 else x):
        got = vnorm(a, axis=axis, keepdims=keepdims)
        want = np.linalg.norm(a, axis=axis, keepdims=keepdims)
        assert got.shape == want.shape and got.dtype == want.dtype
        assert np.array_equal(got.view(np.uint64) if got.dtype == np.float64 else got,
                              want.view(np.uint64) if want.dtype == np.float64 else want)


def test_vnorm_float32_and_ints_like_linalg_norm():
    x32 = np.arange(30, dtype=np.float32).reshape(10, 3) / 7
    assert vnorm(x32, axis=1).dtype == np.float32
    assert np.array_equal(vnorm(x32, axis=1), np.linalg.norm(x32, axis=1))
    xi = np.arange(30).reshape(10, 3)
    assert np.array_equal(vnorm(xi, axis=1), np.linalg.norm(xi, axis=1))
    # NaN and inf pass through as in np.linalg.norm
    xs = np.array([[np.inf, 1.0, 0.0], [np.nan, 0.0, 1.0]])
    assert np.array_equal(vnorm(xs, axis=1), np.linalg.norm(xs, axis=1), equal_nan=True)


def test_vnorm_on_moved_axes_views():
    """choose_resolution's form: norms of a moveaxis view's second differences."""
    rng = np.random.default_rng(3)
    P = rng.normal(size=(13, 17, 3))
    for axis in (0, 1):
        Q = np.moveaxis(P, axis, 0)
        d = Q[:-2] - 2 * Q[1:-1] + Q[2:]
        assert np.array_equal(vnorm(d, axis=-1).view(np.uint64),
                              np.linalg.norm(d, axis=-1).view(np.uint64))
