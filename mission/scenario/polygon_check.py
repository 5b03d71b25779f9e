"""Is a polygon obstacle well formed? Degenerate rings are found here, before any judge sees them.

A polygon obstacle (``mission.core.geometry.Polygon``) must be a *simple* ring listed once: finite
vertices, at least three, no vertex repeated (a closed ring, last = first, repeats vertex 0; two
equal consecutive vertices make a zero-length edge), not all on one line (zero area), no edge
doubling back on the one before it (a zero-width spike), and no two edges touching or crossing
except neighbours at their shared vertex. A zero-length edge once made the polygon's signed
distance NaN everywhere, so the obstacle vanished from every check (issue 12).

The edge test is vectorised: edges are sorted by their lowest x (or y, whichever gives fewer
pairs), each edge is paired only with the edges whose range on that axis starts within its own
(``numpy.searchsorted``), the pairs are filtered by their boxes and then tested exactly with
orientation signs (touching counts). A 10,000-vertex ring takes tens of milliseconds; the
candidate pairs are generated in chunks, so memory stays bounded. Where long edges overlap along
both axes (a "sun" of thin rays: ~n^2/4 candidate pairs) a numba-compiled loop runs the same
tests without temporaries (numba, already a dependency for the ordering kernels, is imported
only then).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: candidate edge pairs tested at once (bounds the temporaries to a few tens of MB)
_PAIR_CHUNK = 1_000_000
#: above this many candidate pairs (numpy: seconds) the compiled loop tests them, which costs
#: about a second to import numba and load the cached machine code, then ~10 ns a pair
_JIT_PAIRS = 10_000_000
#: a ring whose vertices all lie within this fraction of its size (or ``_FLAT_ABS_M``) of one
#: line is flat
_FLAT = 1e-12
_FLAT_ABS_M = 1e-9
#: a simple ring with less area than this (m^2) is degenerate too
_MIN_AREA_M2 = 1e-9
#: vertices farther than this from the origin (m, per axis) are refused: 10,000 km, beyond any
#: local ENU site, and far below where the orientation products overflow
MAX_COORD_M = 1e7
#: what a point farther than :data:`MAX_COORD_M` is told
TOO_FAR = (f"must be within {MAX_COORD_M:.0e} m of the origin (a local ENU frame; farther "
           "cannot be measured)")


@dataclass(frozen=True)
class PolygonProblem:
    """Why a ring is not a simple polygon: the vertex to blame (index) and the reason."""

    vertex: int | None
    message: str


def polygon_problem(vertices_m: ArrayLike) -> PolygonProblem | None:
    """The first reason ``vertices_m`` (K, 2) is not a simple, non-degenerate polygon, or None.

    Parameters
    ----------
    vertices_m : the ring's vertices (x, y) in order, either winding, listed once (not closed).

    Returns
    -------
    None for a good polygon; otherwise a ``PolygonProblem`` naming the vertex to blame (its
    index in ``vertices_m``, None for the whole ring) and what is wrong, in words a user reads.
    """
    v = np.asarray(vertices_m, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2:
        return PolygonProblem(None, "must be a list of [x, y] pairs")
    n = len(v)
    if n < 3:
        return PolygonProblem(None, "must have at least 3 vertices")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if len(bad):
        return PolygonProblem(int(bad[0]), "must be finite")
    far = np.flatnonzero((np.abs(v) > MAX_COORD_M).any(axis=1))
    if len(far):
        return PolygonProblem(int(far[0]), TOO_FAR)
    with np.errstate(all="ignore"):
        return _shape_problem(v)


def _shape_problem(v: NDArray[np.float64]) -> PolygonProblem | None:
    """The shape checks on finite, bounded vertices (K >= 3, 2), in the order a user fixes them."""
    n = len(v)
    rep = _repeated(v)
    if rep is not None:
        j, i = rep
        if i == 0 and j == n - 1:
            why = ("repeats vertex 0 (a closed ring: list each corner once, the last edge back "
                   "to vertex 0 is implied)")
        elif j == i + 1:
            why = f"repeats vertex {i} (a zero-length edge {i} -> {j})"
        else:
            why = f"repeats vertex {i} (the boundary touches itself there)"
        return PolygonProblem(j, why)
    if _flat(v):
        return PolygonProblem(None, "all vertices lie on one line (the polygon has zero area)")
    spike = _spike(v)
    if spike is not None:
        return PolygonProblem(spike, f"the boundary doubles back on itself at vertex {spike} "
                                     f"(edges {(spike - 1) % n} -> {spike} and {spike} -> "
                                     f"{(spike + 1) % n} overlap: a zero-width spike)")
    cross = _crossing(v)
    if cross is not None:
        i, j = cross
        return PolygonProblem(i, f"edge {i} -> {(i + 1) % n} touches or crosses edge {j} -> "
                                 f"{(j + 1) % n} (must be a simple polygon)")
    if _area(v) <= _MIN_AREA_M2:
        return PolygonProblem(None, f"the polygon has zero area ({_area(v):.3g} m^2)")
    return None


def _repeated(v: NDArray[np.float64]) -> tuple[int, int] | None:
    """(j, i) with i < j and v[j] == v[i], the smallest such j; None if all vertices differ."""
    order = np.lexsort((v[:, 1], v[:, 0]))
    s = v[order]
    same = np.flatnonzero((s[1:] == s[:-1]).all(axis=1))
    if not len(same):
        return None
    best: tuple[int, int] | None = None
    for k in same:
        a, b = int(order[k]), int(order[k + 1])
        i, j = min(a, b), max(a, b)
        # the first occurrence of this point, for a message that names it
        eq = np.flatnonzero((v == v[j]).all(axis=1))
        i = int(eq[0])
        j = int(eq[1])
        if best is None or j < best[0]:
            best = (j, i)
    return best


def _flat(v: NDArray[np.float64]) -> bool:
    """True if every vertex lies within a hair (``_FLAT`` of the ring's size) of one line."""
    c = v - v[0]
    reach = np.hypot(c[:, 0], c[:, 1])
    far = int(np.argmax(reach))
    d = c[far] / reach[far]
    off = np.abs(c[:, 0] * d[1] - c[:, 1] * d[0])
    return bool(off.max() <= max(_FLAT_ABS_M, _FLAT * reach[far]))


def _area(v: NDArray[np.float64]) -> float:
    """Unsigned shoelace area, about the centroid (less cancellation far from the origin)."""
    c = v - v.mean(axis=0)
    x, y = c[:, 0], c[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)


def _spike(v: NDArray[np.float64]) -> int | None:
    """A vertex where the edges into and out of it are collinear and point opposite ways."""
    a = v - np.roll(v, 1, axis=0)  # edge into vertex k
    b = np.roll(v, -1, axis=0) - v  # edge out of vertex k
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = np.einsum("ij,ij->i", a, b)
    scale = np.hypot(a[:, 0], a[:, 1]) * np.hypot(b[:, 0], b[:, 1])
    hit = np.flatnonzero((np.abs(cross) <= 1e-12 * scale) & (dot < 0))
    return int(hit[0]) if len(hit) else None


def _crossing(v: NDArray[np.float64], method: str = "auto") -> tuple[int, int] | None:
    """(i, j), i < j, of two non-neighbouring edges that touch or cross; None if there are none.

    Edge k runs from v[k] to v[(k + 1) % n]. Neighbours share a vertex and meet only there (a
    spike, where they overlap, is found by ``_spike``). The candidate pairs are tested with
    numpy in chunks (``method="numpy"``) or, above ``_JIT_PAIRS`` of them, by a numba-compiled
    loop (``"jit"``: the same tests, no temporaries); ``"auto"`` chooses. Both give the least
    (i, j).
    """
    n = len(v)
    a = v
    b = np.roll(v, -1, axis=0)
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    best = None
    for axis in (0, 1):  # sweep along the axis that gives fewer candidate pairs
        order = np.argsort(lo[:, axis], kind="stable")
        xs = lo[order, axis]
        # for the edge at sorted position p, candidates are sorted positions p+1 .. end[p]-1
        # (their range starts before this one's ends); each unordered pair is generated once
        end = np.searchsorted(xs, hi[order, axis], side="right")
        count = np.maximum(end - np.arange(n) - 1, 0)
        if best is None or count.sum() < best[1].sum():
            best = (order, count)
    order, count = best
    kernel = _compiled() if method == "jit" or (
        method == "auto" and count.sum() > _JIT_PAIRS) else None
    if kernel is not None:
        end = (np.arange(n) + 1 + count).astype(np.int64)
        i, j = kernel(np.ascontiguousarray(a[:, 0]), np.ascontiguousarray(a[:, 1]),
                      np.ascontiguousarray(b[:, 0]), np.ascontiguousarray(b[:, 1]),
                      order.astype(np.int64), end)
        return None if i < 0 else (int(i), int(j))
    found: list[tuple[int, int]] = []
    p = 0
    while p < n:
        # as many edges as fit in one chunk of pairs (at least one)
        csum = np.cumsum(count[p:])
        q = p + max(1, int(np.searchsorted(csum, _PAIR_CHUNK, side="right")))
        cnt = count[p:q]
        total = int(cnt.sum())
        if total:
            first = np.repeat(np.arange(p, q), cnt)
            offs = np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            second = first + 1 + offs
            i, j = order[first], order[second]
            hit = _touch(a, b, lo, hi, i, j, n)
            if hit.any():
                ii, jj = i[hit], j[hit]
                k = int(np.argmin(np.minimum(ii, jj) * n + np.maximum(ii, jj)))
                found.append((int(min(ii[k], jj[k])), int(max(ii[k], jj[k]))))
        p = q
    return min(found) if found else None


_KERNEL: list = []  # the compiled _scan_loop, once numba has been imported (or None)


def _compiled():
    """``_scan_loop`` compiled with numba (imported only now: it costs ~0.5 s), or None."""
    if not _KERNEL:
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is a dependency
            _KERNEL.append(None)
        else:
            _KERNEL.append(numba.njit(cache=True)(_scan_loop))
    return _KERNEL[0]


def _scan_loop(ax, ay, bx, by, order, end):  # pragma: no cover - compiled
    """The sweep's pair tests as one loop (for numba): the least touching (i, j), or (-1, -1)."""
    n = len(ax)
    best_i, best_j = -1, -1
    for p in range(n):
        i = order[p]
        for q in range(p + 1, end[p]):
            j = order[q]
            if (i + 1) % n == j or (j + 1) % n == i:
                continue
            if (max(min(ax[i], bx[i]), min(ax[j], bx[j])) > min(max(ax[i], bx[i]),
                                                                max(ax[j], bx[j]))
                    or max(min(ay[i], by[i]), min(ay[j], by[j])) > min(max(ay[i], by[i]),
                                                                       max(ay[j], by[j]))):
                continue
            d1 = (bx[j] - ax[j]) * (ay[i] - ay[j]) - (by[j] - ay[j]) * (ax[i] - ax[j])
            d2 = (bx[j] - ax[j]) * (by[i] - ay[j]) - (by[j] - ay[j]) * (bx[i] - ax[j])
            d3 = (bx[i] - ax[i]) * (ay[j] - ay[i]) - (by[i] - ay[i]) * (ax[j] - ax[i])
            d4 = (bx[i] - ax[i]) * (by[j] - ay[i]) - (by[i] - ay[i]) * (bx[j] - ax[i])
            if np.sign(d1) * np.sign(d2) <= 0 and np.sign(d3) * np.sign(d4) <= 0:
                lo_k, hi_k = min(i, j), max(i, j)
                if best_i < 0 or lo_k < best_i or (lo_k == best_i and hi_k < best_j):
                    best_i, best_j = lo_k, hi_k
    return best_i, best_j


def _touch(a: NDArray[np.float64], b: NDArray[np.float64], lo: NDArray[np.float64],
           hi: NDArray[np.float64], i: NDArray[np.int64], j: NDArray[np.int64], n: int
           ) -> NDArray[np.bool_]:
    """Do edges i and j (arrays of indices) touch or cross, neighbours excluded?"""
    neighbours = ((i + 1) % n == j) | ((j + 1) % n == i)
    overlap = ((lo[i, 0] <= hi[j, 0]) & (lo[j, 0] <= hi[i, 0])
               & (lo[i, 1] <= hi[j, 1]) & (lo[j, 1] <= hi[i, 1]) & ~neighbours)
    out = np.zeros(len(i), dtype=bool)
    if not overlap.any():
        return out
    k = np.flatnonzero(overlap)
    ii, jj = i[k], j[k]
    p1, p2, p3, p4 = a[ii], b[ii], a[jj], b[jj]
    d1, d2 = _orient(p3, p4, p1), _orient(p3, p4, p2)
    d3, d4 = _orient(p1, p2, p3), _orient(p1, p2, p4)
    # closed test: the boxes overlap (checked above), so collinear edges overlap too
    out[k] = (np.sign(d1) * np.sign(d2) <= 0) & (np.sign(d3) * np.sign(d4) <= 0)
    return out


def _orient(a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
            ) -> NDArray[np.float64]:
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
