"""Reductions over the rows of narrow ``(N, k)`` arrays (points, page coordinates), column by
column.

numpy reduces ``a.min(axis=0)`` of a C-ordered ``(N, 3)`` array with an inner loop of 3 elements
per row, ~30x slower than three contiguous 1-D reductions; likewise a norm along a last axis of
length 3.  These give the same numbers: each column is reduced alone (min / max are exact), and
:func:`row_norms` adds the squares in the order ``np.linalg.norm`` does, ``(x² + y²) + z²``.
"""
import numpy as np

__all__ = ["col_min", "col_max", "row_norms"]


def col_min(a):
    """``a.min(axis=0)`` of an ``(N, k)`` array, ``N > 0`` (NaN propagates the same)."""
    a = np.asarray(a)
    return np.array([a[:, k].min() for k in range(a.shape[1])])


def col_max(a):
    """``a.max(axis=0)`` of an ``(N, k)`` array, ``N > 0``."""
    a = np.asarray(a)
    return np.array([a[:, k].max() for k in range(a.shape[1])])


def row_norms(a):
    """``np.linalg.norm(a, axis=1)`` of an ``(N, k)`` float array: the squares summed column by
    column, in order."""
    a = np.asarray(a, dtype=float)
    s = a[:, 0] * a[:, 0]
    for k in range(1, a.shape[1]):
        s += a[:, k] * a[:, k]
    return np.sqrt(s)
