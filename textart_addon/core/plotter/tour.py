"""Pen-up travel of one layer as a travelling-salesman tour of lines (complex px arrays).

A tour is the layer's lines in drawing order; line ``t`` at position ``p`` is drawn from its
start ``A[p]`` to its end ``B[p]``.  Reversing the positions ``i+1 .. j`` draws each of those
lines backwards: the edges ``(B[i], A[i+1])`` and ``(B[j], A[j+1])`` become ``(B[i], B[j])`` and
``(A[i+1], A[j+1])``, everything else keeps its length.  A closed line (ends within ``tol``) may
also start at any of its vertices (its seam).  The steps: :func:`greedy` (nearest vertex first),
:func:`dp_seams` (the exact best seams for an order, dynamic programming), :func:`two_opt`
(neighbour lists from a k-d tree of the line ends: O(n k) per sweep, not O(n^2)) and
:func:`relocate` (seam-aware Or-opt, every line's places scored at once).  Pen-down paths are
never changed: lines are only reordered, reversed or (closed ones) rotated."""
from __future__ import annotations

import time

import numpy as np


def tour_cost(A, B):
    """Pen-up length of the tour: ``sum |A[p+1] - B[p]|``; ``A, B (n,)`` complex."""
    return float(np.abs(A[1:] - B[:-1]).sum()) if len(A) > 1 else 0.0


def two_opt(A, B, neighbours=8, max_sweeps=50, deadline=None):
    """2-opt on the tour of ends ``A, B (n,)`` complex.  Returns ``(perm (n,) int, flip (n,)
    bool, moves)``: position ``p`` of the new tour is old position ``perm[p]``, drawn reversed
    when ``flip[p]``.  Candidates of an edge ``(p, p+1)``: the ``neighbours`` nearest line ends
    of ``B[p]`` (and starts of ``A[p+1]``); first improvement, until a sweep finds none, the
    sweeps run out or ``time.perf_counter() > deadline``."""
    from scipy.spatial import cKDTree
    n = len(A)
    A, B = A.copy(), B.copy()
    perm = np.arange(n)
    flip = np.zeros(n, bool)
    if n < 4:
        return perm, flip, 0
    P = np.concatenate([A, B])                          # point 2-layout: k < n start, else end
    tree = cKDTree(np.stack([P.real, P.imag], 1))
    k = min(neighbours + 1, 2 * n)
    _, nb = tree.query(np.stack([P.real, P.imag], 1), k)
    line = np.concatenate([np.arange(n), np.arange(n)])   # point -> line id
    is_end0 = np.arange(2 * n) >= n                      # point was the line's end originally
    pos = np.arange(n)                                   # line id -> position
    nb = nb.tolist()
    moves = 0
    for _ in range(max_sweeps):
        improved = 0
        for lid in range(n):
            for side in (1, 0):                         # the line's end, then its start
                p = pos[lid]
                cur_end = side == 1
                pt = lid + n * (cur_end != bool(flip[p]))      # point index of that end now
                if cur_end:
                    if p == n - 1:
                        continue
                    x, y = B[p], A[p + 1]
                else:
                    if p == 0:
                        continue
                    x, y = A[p], B[p - 1]
                d_xy = abs(x - y)
                for c in nb[pt]:
                    cl = line[c]
                    q = pos[cl]
                    if cl == lid:
                        continue
                    c_is_end = bool(is_end0[c]) != bool(flip[q])
                    if cur_end and c_is_end:          # new edge B[p]-B[q]
                        i, j = (p, q) if p < q else (q, p)
                    elif not cur_end and not c_is_end:  # new edge A[p]-A[q]
                        i, j = (p - 1, q - 1) if p < q else (q - 1, p - 1)
                    else:
                        continue
                    z = P[c]
                    d_new = abs(x - z)
                    if d_new >= d_xy:
                        break                            # neighbours come nearest first
                    old = (abs(B[i] - A[i + 1]) if i >= 0 else 0.0) + (abs(B[j] - A[j + 1]) if j + 1 < n else 0.0)
                    new = (abs(B[i] - B[j]) if i >= 0 else 0.0) + (abs(A[i + 1] - A[j + 1]) if j + 1 < n else 0.0)
                    if new < old - 1e-9:
                        s = slice(i + 1, j + 1)
                        a_seg = A[s][::-1].copy()
                        A[s] = B[s][::-1]
                        B[s] = a_seg
                        perm[s] = perm[s][::-1].copy()
                        flip[s] = ~flip[s][::-1]
                        pos[perm[s]] = np.arange(i + 1, j + 1)
                        improved += 1
                        break
        moves += improved
        if not improved or (deadline is not None and time.perf_counter() > deadline):
            break
    return perm, flip, moves


def _closed(L, tol):
    return len(L) > 3 and abs(L[0] - L[-1]) <= tol


def _rotate(L, v):
    """Closed line ``L`` (last vertex = first) started at its vertex ``v``."""
    ring = L[:-1]
    return np.concatenate([ring[v:], ring[:v], ring[v:v + 1]])


def greedy(lines, tol, start=0j):
    """Nearest-neighbour tour of ``lines`` (complex px arrays) from ``start``: the pen goes to
    the nearest vertex of a closed line not drawn yet (entering it there) or the nearest end of
    an open one.  k-d tree of all such points; drawn lines' points are dropped by rebuilding the
    tree when they are half of it.  Returns the new list."""
    from scipy.spatial import cKDTree
    n = len(lines)
    closed = [_closed(L, tol) for L in lines]
    pts = [L[:-1] if c else L[[0, -1]] for L, c in zip(lines, closed)]
    size = np.array([len(x) for x in pts])
    P = np.concatenate(pts)
    own = np.repeat(np.arange(n), size)
    vix = np.concatenate([np.arange(m) if c else np.array([0, -1]) for m, c in zip(size, closed)])
    done = np.zeros(n, bool)
    live = np.arange(len(P))
    tree = cKDTree(np.stack([P.real, P.imag], 1))
    dead = 0
    out, cur, last = [], start, 0
    for _ in range(n):
        k = 16 + 2 * last
        while True:
            kk = min(k, len(live))
            _, j = tree.query((cur.real, cur.imag), kk)
            cand = live[np.atleast_1d(j)]
            ok = ~done[own[cand]]
            if ok.any():
                c = int(cand[np.argmax(ok)])
                break
            k *= 4
        i = int(own[c])
        done[i] = True
        dead += size[i]
        v = int(vix[c])
        L = lines[i]
        L = (_rotate(L, v) if v else L) if closed[i] else (np.flip(L) if v else L)
        out.append(L)
        cur, last = L[-1], int(size[i])
        if dead > len(live) // 2 and len(out) < n:
            live = live[~done[own[live]]]
            tree = cKDTree(np.stack([P[live].real, P[live].imag], 1))
            dead = 0
    return out


def dp_seams(lines, tol, cap=256):
    """The best seams for the order of ``lines`` (in place), exactly: a closed line is entered
    and left at one of its vertices (at most ``cap`` evenly spaced candidates), an open one in
    either direction; dynamic programming over the tour minimises the total pen-up travel
    ``sum |exit_k - entry_k+1|``.  Returns that travel (px)."""
    n = len(lines)
    if n < 2:
        return 0.0
    states = []
    for L in lines:
        if _closed(L, tol):
            m = len(L) - 1
            v = np.arange(m) if m <= cap else np.unique(np.linspace(0, m - 1, cap).astype(int))
            states.append((L[v], L[v], v))
        else:
            states.append((L[[0, -1]], L[[-1, 0]], np.array([0, -1])))
    cost = np.zeros(len(states[0][0]))
    back = []
    for k in range(1, n):
        M = cost[:, None] + np.abs(states[k - 1][1][:, None] - states[k][0][None, :])
        b = np.argmin(M, 0)
        back.append(b)
        cost = M[b, np.arange(M.shape[1])]
    s = int(np.argmin(cost))
    best = float(cost[s])
    for k in range(n - 1, -1, -1):
        v = int(states[k][2][s])
        if v == -1:
            lines[k] = np.flip(lines[k])
        elif v:
            lines[k] = _rotate(lines[k], v)
        if k:
            s = int(back[k - 1][s])
    return best


def two_opt_lines(lines, neighbours=16, deadline=None):
    """:func:`two_opt` applied to ``lines`` in place; returns the moves."""
    A = np.array([L[0] for L in lines])
    B = np.array([L[-1] for L in lines])
    perm, flip, moves = two_opt(A, B, neighbours, deadline=deadline)
    lines[:] = [np.flip(lines[k]) if f else lines[k] for k, f in zip(perm.tolist(), flip.tolist())]
    return moves


def line_travel(lines):
    """Pen-up length (px) of ``lines`` in their order."""
    if len(lines) < 2:
        return 0.0
    return float(np.abs(np.array([L[0] for L in lines[1:]]) - np.array([L[-1] for L in lines[:-1]])).sum())


def _subsample(lines, closed, sub):
    """``(n, sub)`` complex: up to ``sub`` evenly spaced vertices of each closed line (repeats
    pad short ones); open lines get their start (unused)."""
    R = np.empty((len(lines), sub), complex)
    step = np.arange(sub)
    for k, (L, c) in enumerate(zip(lines, closed)):
        R[k] = L[(step * (len(L) - 2)) // (sub - 1)] if c else L[0]
    return R


def relocate(lines, tol, neighbours=12, sweeps=20, sub=24, deadline=None):
    """Seam-aware Or-opt on ``lines`` (complex px arrays, in place): take a line out of the tour
    and put it between two lines next to one of its ``neighbours`` nearest (by centroid),
    entering a closed line at its best vertex for that place (an open line in its better
    direction), when that shortens the travel.  Each sweep scores every line's places at once
    (closed lines on ``sub`` of their vertices: an upper bound of the cost) and applies the
    best non-overlapping moves, the vertex chosen exactly.  Returns the number of moves."""
    from scipy.spatial import cKDTree
    n = len(lines)
    if n < 4:
        return 0
    closed = np.array([_closed(L, tol) for L in lines])
    S = np.array([L[0] for L in lines])
    E = np.array([L[-1] for L in lines])
    s0, e0 = S.copy(), E.copy()                            # open lines: their own two ends
    R = _subsample(lines, closed, sub)
    cen = np.array([np.mean(L) for L in lines])
    _, nb = cKDTree(np.stack([cen.real, cen.imag], 1)).query(np.stack([cen.real, cen.imag], 1),
                                                                min(neighbours + 1, n))
    nxt = np.append(np.arange(1, n), -1)
    prv = np.arange(-1, n - 1)
    seam = np.zeros(n, int)                                # closed: start vertex; open: 1 = reversed
    moves = 0
    act = np.arange(n)                                     # lines whose places may have changed
    for _ in range(sweeps):
        pv, nx = prv[act], nxt[act]
        ok = (pv >= 0) & (nx >= 0)
        pe, qs = E[np.maximum(pv, 0)], S[np.maximum(nx, 0)]
        Sa, Ea = S[act], E[act]
        g = np.where(ok, np.abs(pe - Sa) + np.abs(Ea - qs) - np.abs(pe - qs), -np.inf)
        act, g = act[g > 1e-9], g[g > 1e-9]
        nba = nb[act]
        I = np.concatenate([prv[nba], nba], 1)               # places (i, j): before / after c
        J = np.concatenate([nba, nxt[nba]], 1)
        kk = act[:, None]
        valid = (I >= 0) & (J >= 0) & (I != kk) & (J != kk)
        X, Y = E[np.maximum(I, 0)], S[np.maximum(J, 0)]
        cc = np.empty(X.shape)
        for c0 in range(0, len(act), 1024):                  # rows in chunks: bounded memory
            c = slice(c0, c0 + 1024)
            Ra = R[act[c]][:, None, :]
            cc[c] = (np.abs(X[c, :, None] - Ra) + np.abs(Ra - Y[c, :, None])).min(2)
        sa, ea = s0[act, None], e0[act, None]
        co = np.minimum(np.abs(X - sa) + np.abs(ea - Y), np.abs(X - ea) + np.abs(sa - Y))
        gain = g[:, None] - (np.where(closed[act, None], cc, co) - np.abs(X - Y))
        gain[~valid] = -np.inf
        b = np.argmax(gain, 1) if len(act) else np.zeros(0, int)
        bg = gain[np.arange(len(act)), b]
        order = np.flatnonzero(bg > 1e-9)
        order = order[np.argsort(-bg[order])]
        touched = np.zeros(n, bool)
        done = 0
        for r in order.tolist():
            k = int(act[r])
            i, j, p, q = int(I[r, b[r]]), int(J[r, b[r]]), int(prv[k]), int(nxt[k])
            if touched[[k, i, j, p, q]].any():
                continue
            x, y = E[i], S[j]
            if closed[k]:
                ring = lines[k][:-1]
                v = int(np.argmin(np.abs(ring - x) + np.abs(ring - y)))
                S[k] = E[k] = ring[v]
            else:
                v = int(abs(x - e0[k]) + abs(s0[k] - y) < abs(x - s0[k]) + abs(e0[k] - y))
                S[k], E[k] = (e0[k], s0[k]) if v else (s0[k], e0[k])
            seam[k] = v
            nxt[p], prv[q] = q, p
            nxt[i], prv[k], nxt[k], prv[j] = k, i, j, k
            touched[[k, i, j, p, q]] = True
            done += 1
        moves += done
        if not done or (deadline is not None and time.perf_counter() > deadline):
            break
        near = touched | touched[nb].any(1)                # places next to a move changed
        act = np.flatnonzero(near | touched[np.maximum(prv, 0)] | touched[np.maximum(nxt, 0)])
    out, k = [], int(np.flatnonzero(prv < 0)[0])
    while k >= 0:
        L = lines[k]
        if seam[k]:
            L = _rotate(L, seam[k]) if closed[k] else np.flip(L)
        out.append(L)
        k = int(nxt[k])
    lines[:] = out
    return moves


__all__ = ["greedy", "dp_seams", "two_opt", "two_opt_lines", "relocate", "line_travel", "tour_cost"]
