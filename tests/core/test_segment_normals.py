"""segment_points_normals (component-major) against patch_points_normals point by point:
rational and polynomial patches, a degenerate (collapsed) edge included (its normals re-made
from a nearby point in both)."""
import numpy as np
import pytest

from textart_addon.core.styles.hatch.coverage import (column_values, patch_points_normals,
                                                      segment_points_normals)


def _patches(rational, seed=2):
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(6, 4, 4, 4))
    P[..., 0] += np.arange(4)[None, :, None]             # a u direction
    P[..., 1] += np.arange(4)[None, None, :]             # a v direction
    P[..., 3] = rng.uniform(0.5, 2.0, P.shape[:3]) if rational else 1.0
    if rational:
        P[..., :3] *= P[..., 3:]
    P[5, 0, :, :3] = P[5, 0, :1, :3] * P[5, 0, :, 3:] / P[5, 0, :1, 3:]   # collapsed edge u=0
    return P


@pytest.mark.parametrize("rational", [False, True])
def test_segment_points_normals_match_patch_points_normals(rational):
    P = _patches(rational)
    rng = np.random.default_rng(4)
    K, tk = 300, np.linspace(0, 1, 4)
    pid = rng.integers(0, 6, K)
    s = rng.uniform(0, 1, K)
    s[:20] = 0.0                                          # on the collapsed edge of patch 5
    pid[:10] = 5
    X, N = segment_points_normals(P, pid, s, tk, column_values(P, tk), chunk=64)
    X0, N0 = patch_points_normals(P, np.repeat(pid, 4), np.repeat(s, 4), np.tile(tk, K))
    assert X.shape == N.shape == (K * 4, 3)
    assert np.allclose(X, X0, rtol=0, atol=1e-12 * np.abs(X0).max())
    assert np.allclose(N, N0, rtol=0, atol=1e-9)
    assert np.allclose(np.linalg.norm(N, axis=1), 1.0, atol=1e-12)
    assert column_values(P, tk)[0].shape == (4, 4, 6, 4)
