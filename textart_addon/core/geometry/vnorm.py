"""Euclidean norms along one axis, the numbers of ``np.linalg.norm(x, axis=axis)`` without its
extra pass.

For a real float array ``np.linalg.norm(x, axis=a, keepdims=k)`` (numpy 1.26, ``ord=None``) is
``sqrt(add.reduce((x.conj() * x).real, axis=(a,), keepdims=k))``; for real ``x`` ``conj`` is a
copy of ``x`` and ``.real`` the array itself, so ``x * x`` (the same products, the same memory
layout, hence the same reduction order) gives the same bits one temporary sooner.  Only for real
float arrays; anything else goes to ``np.linalg.norm``.
"""
import numpy as np

__all__ = ["vnorm"]


def vnorm(x, axis=-1, keepdims=False):
    """``np.linalg.norm(x, axis=axis, keepdims=keepdims)`` of a real float array (bitwise)."""
    x = np.asarray(x)
    if x.dtype.kind != "f":
        return np.linalg.norm(x, axis=axis, keepdims=keepdims)
    return np.sqrt(np.add.reduce(x * x, axis=(int(axis),), keepdims=keepdims))
