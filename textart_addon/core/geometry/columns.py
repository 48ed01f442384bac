"""Reductions over the rows of narrow ``(N, k)`` arrays (points, page coordinates), column by
column.

numpy reduces ``a.min(axis=0)`` of a C-ordered ``(N, 3)`` array with an inner loop of 3 elements
per row, ~30x slower than three contiguous 1-D reductions.  These give the same numbers: each
column is reduced alone (min / max are exact).  Norms of rows: :func:`..vnorm.vnorm`.
"""
import numpy as np

__all__ = ["col_min", "col_max"]


def col_min(a):
    """``a.min(axis=0)`` of an ``(N, k)`` array, ``N > 0`` (NaN propagates the same)."""
    a = np.asarray(a)
    return np.array([a[:, k].min() for k in range(a.shape[1])])


def col_max(a):
    """``a.max(axis=0)`` of an ``(N, k)`` array, ``N > 0``."""
    a = np.asarray(a)
    return np.array([a[:, k].max() for k in range(a.shape[1])])

