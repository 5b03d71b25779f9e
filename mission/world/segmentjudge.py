"""Clearance of 3-D segments from the obstacle prisms, exact up to :data:`TOL_M`
(:class:`SegmentJudge`: the layered lattice's joins, string pulling and path checks in
``mission.world.geodesic3d``)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mission.core.geometry import Obstacle
from mission.core.prisms import prism_distance
from mission.scenario.model import Scenario
from mission.world.geodesic import _Exact
from mission.world.heights import obstacle_tops_m
from mission.world.prismfield import height_classes

TOL_M = 0.02  # pieces of a segment shorter than this that are not provably clear: not clear
_MAX_DEPTH = 14


class SegmentJudge:
    """Clearance of 3-D segments from the obstacle prisms, exact up to ``TOL_M`` (``clear``).

    A segment whose ground track clears every footprint by ``req`` clears every prism (one
    closed-form 2-D check over all obstacles); the others are judged per height class
    (``prismfield.height_classes``: at most 8, a class as tall as its
    tallest, which is conservative), the closed-form 2-D segment-to-footprint distance ``d2``
    (``_Exact``) gives a lower bound on the 3-D distance of a piece whose lowest point is ``dz``
    above the class's top: ``hypot(d2, dz)`` (``d2`` alone when it is not above). Pieces the
    bound cannot clear are halved, down to ``TOL_M``; a piece that short still not cleared
    fails, or with ``exact`` is judged against the class's members at their own tops (the exact
    prism distance of its midpoint less half its length) and fails if that does not clear it
    either. So a segment passes only if it clears, and fails only if it comes within ``req +
    TOL_M`` of the class's top (with ``exact``: of its own obstacles). The points' joins and the
    final check of a path are ``exact``: a POI on top of a low box merged into a taller class is
    joined (it used to be refused by the class's top: no path on a valid site); string pulling
    keeps the class's top (cheaper, and the plans as before).
    """

    def __init__(self, scenario: Scenario):
        self.footprints = _Exact(tuple(scenario.obstacles))
        self.classes = []
        for top, idx in height_classes(obstacle_tops_m(scenario)):
            obs = tuple(scenario.obstacles[k] for k in idx)
            box = np.array([o.bbox_m() for o in obs], dtype=float)
            self.classes.append((top, _Exact(obs), box[:, :2].min(axis=0), box[:, 2:].max(axis=0),
                                 (obs, box)))

    def clear(self, a: NDArray[np.float64], b: NDArray[np.float64], req_m: float,
              tol_m: float = TOL_M, *, exact: bool = False) -> NDArray[np.bool_]:
        """(S,) whether each segment a[s]-b[s] (S, 3) keeps ``req_m`` from every prism; a
        piece shorter than ``tol_m`` not proven clear fails the segment (a coarser ``tol_m``:
        fewer halvings, more segments that graze the limit fail); with ``exact`` such a piece is
        judged against the class's members at their own tops first."""
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.atleast_2d(np.asarray(b, dtype=float))
        ok = np.ones(len(a), dtype=bool)
        if len(a) == 0:
            return ok
        # a segment whose ground track clears every footprint clears every prism: one check
        flat = self.footprints.distance_m(a[:, :2], b[:, :2], req_m + 1e-6) >= req_m
        if flat.all():
            return ok
        lo = np.minimum(a, b)
        hi = np.maximum(a, b)
        ok &= ~flat  # only the others are looked at per class, then cleared again below
        for top, judge, box_lo, box_hi, members in self.classes:
            # whole segments above the class's top + req, or beside its bounding box: clear
            near = ok & (lo[:, 2] - top < req_m)
            near &= np.all((lo[:, :2] <= box_hi + req_m) & (hi[:, :2] >= box_lo - req_m), axis=1)
            if near.any():
                ok &= self._clear_class(a, b, req_m, top, judge, near, tol_m,
                                        members if exact else ())
        return ok | flat

    def _clear_class(self, a: NDArray[np.float64], b: NDArray[np.float64], req: float,
                     top: float, exact: _Exact, todo: NDArray[np.bool_], tol_m: float,
                     members: tuple[tuple[Obstacle, ...], NDArray[np.float64]] | tuple[()]
                     ) -> NDArray[np.bool_]:
        ok = np.ones(len(a), dtype=bool)
        owner = np.flatnonzero(todo)
        pa, pb = a[owner], b[owner]
        for _ in range(_MAX_DEPTH + 1):
            if len(owner) == 0:
                break
            d2 = exact.distance_m(pa[:, :2], pb[:, :2], req + 1e-6)
            dz = np.minimum(pa[:, 2], pb[:, 2]) - top
            bound = np.where(dz > 0, np.hypot(np.maximum(d2, 0.0), dz), d2)
            open_ = ~(bound >= req)
            if not math.isfinite(top):
                ok[owner[open_]] = False
                break
            length = np.linalg.norm(pb - pa, axis=1)
            short = open_ & (length < tol_m)
            if short.any() and members:  # the class is as tall as its tallest: the members
                k = np.flatnonzero(short)
                d = _members_distance(members, 0.5 * (pa[k] + pb[k]), req + 0.5 * length[k]
                                      ) - 0.5 * length[k]
                cleared = k[d >= req]
                short[cleared] = False
                open_[cleared] = False
            ok[owner[short]] = False
            split = open_ & ~short & ok[owner]
            owner, pa, pb = owner[split], pa[split], pb[split]
            mid = 0.5 * (pa + pb)
            owner = np.concatenate([owner, owner])
            pa, pb = np.vstack([pa, mid]), np.vstack([mid, pb])
        else:
            ok[owner] = False
        return ok


def _members_distance(members: tuple[tuple[Obstacle, ...], NDArray[np.float64]],
                      pts_m: NDArray[np.float64], reach_m: NDArray[np.float64]
                      ) -> NDArray[np.float64]:
    """The prism distance (P,) of points (P, 3) to the nearest of ``members`` (obstacles and
    their bounding boxes (K, 4)), exact where it is below ``reach_m`` (P,): an obstacle whose box
    is farther than ``reach_m`` from every point is skipped (its prism is at least as far as its
    box), one with a non-finite box never is (its NaN is a failure)."""
    obs, box = members
    x, y = pts_m[:, 0:1], pts_m[:, 1:2]
    gap = np.hypot(np.maximum(np.maximum(box[:, 0] - x, x - box[:, 2]), 0.0),
                   np.maximum(np.maximum(box[:, 1] - y, y - box[:, 3]), 0.0))  # (P, K)
    keep = np.flatnonzero(np.any(~(gap > reach_m[:, None]), axis=0))
    if len(keep) == 0:
        return np.full(len(pts_m), np.inf)
    return prism_distance([obs[i] for i in keep], pts_m)
