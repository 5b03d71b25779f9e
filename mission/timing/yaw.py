"""Yaw along the trajectory: the nose follows the direction of travel, or faces the POIs.

``travel_yaw``: the heading of the path tangent, ``yaw = atan2(t_y, t_x)`` (ENU, 0 = east, CCW),
its rate ``d(heading)/ds * ds/dt`` (the timing stage caps the speed so that it stays within the
yaw-rate limit). Where the tangent is vertical (takeoff, landing) the heading of the nearest
horizontal motion is held.

``poi_yaw``: while the vehicle is within a POI's radius (horizontal distance) the nose faces
that POI (the nearest one if several), otherwise it follows ``base_yaw`` (the travel heading).
Each pass through a radius is widened in time by half the turn into and out of it, so the turns
happen outside the radius. The target is rate limited forwards and backwards in time and the
two are averaged (lag and lead cancel), then smoothed by a moving average; both steps keep the
rate within the limit. With no POIs this is the travel yaw followed within the yaw-rate limit
(the default ``travel`` mode, which therefore never slows the vehicle down).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

log = logging.getLogger(__name__)


def travel_yaw(tangent_enu: NDArray[np.float64], dtangent_ds: NDArray[np.float64],
               speed_m_s: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Heading of travel (N,) rad, unwrapped, and yaw rate (N,) rad/s.

    Parameters
    ----------
    tangent_enu : unit path tangent ``q'(s)`` (N, 3) ENU.
    dtangent_ds : ``q''(s)`` (N, 3) ENU, 1/m.
    speed_m_s : ``ds/dt`` (N,) m/s.
    """
    tx, ty = tangent_enu[:, 0], tangent_enu[:, 1]
    h2 = tx**2 + ty**2
    horizontal = h2 > 1e-8
    if not np.any(horizontal):
        return np.zeros(len(tx)), np.zeros(len(tx))
    yaw = np.full(len(tx), np.nan)
    yaw[horizontal] = np.arctan2(ty[horizontal], tx[horizontal])
    idx = np.arange(len(tx))
    valid = np.flatnonzero(horizontal)
    # hold the nearest valid heading (previous one, or the first one before any)
    prev = np.maximum.accumulate(np.where(horizontal, idx, -1))
    fill = np.where(prev >= 0, prev, valid[0])
    yaw = np.unwrap(yaw[fill])
    dk = (tx * dtangent_ds[:, 1] - ty * dtangent_ds[:, 0]) / np.maximum(h2, 1e-8)
    rate = np.where(horizontal, dk * speed_m_s, 0.0)
    return yaw, rate


def poi_yaw(t_s: NDArray[np.float64], pos_enu_m: NDArray[np.float64],
            base_yaw_rad: NDArray[np.float64], poi_xy_m: NDArray[np.float64],
            poi_radius_m: NDArray[np.float64], max_yaw_rate_rad_s: float, *,
            smooth_s: float = 0.5) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Yaw (N,) rad unwrapped and yaw rate (N,) rad/s facing POIs inside their radius.

    Parameters
    ----------
    t_s : sample times (N,) s, increasing (the filter runs on a uniform grid of about the
        median spacing and is interpolated back).
    pos_enu_m : positions (N, 3) ENU m.
    base_yaw_rad : yaw (N,) rad outside every POI radius (the travel heading), unwrapped.
    poi_xy_m, poi_radius_m : POIs (M, 2) ENU m and their radii (M,) m.
    max_yaw_rate_rad_s : the limit on ``|yaw rate|``.
    smooth_s : moving-average window (s).
    """
    n = len(t_s)
    if n < 2:
        return base_yaw_rad.copy(), np.zeros(n)
    target = base_yaw_rad.copy()
    if len(poi_xy_m):
        d = pos_enu_m[:, None, :2] - poi_xy_m[None, :, :]
        dist = np.linalg.norm(d, axis=2)
        inside = dist <= poi_radius_m[None, :]
        near = np.where(inside.any(axis=1), np.argmin(np.where(inside, dist, np.inf), axis=1),
                        -1)
        bearing = np.arctan2(-d[:, :, 1], -d[:, :, 0])  # (N, M) from the vehicle to each POI
        dt = max(float(np.median(np.diff(t_s))), 1e-4)
        face = np.full(n, -1)
        # Each pass inside a radius, widened in time by half the turn in and out plus the
        # smoothing window, so the turns happen outside and the nose faces the POI inside.
        runs = np.flatnonzero(np.diff(np.concatenate([[-1], near, [-1]])))
        for a, b in zip(runs[:-1], runs[1:], strict=True):
            k = int(near[a])
            if k < 0:
                continue
            turn_in = abs(_wrap(bearing[a, k] - base_yaw_rad[a]))
            turn_out = abs(_wrap(bearing[b - 1, k] - base_yaw_rad[b - 1]))
            pad_in = int(np.ceil((turn_in / max_yaw_rate_rad_s + smooth_s) / (2 * dt)))
            pad_out = int(np.ceil((turn_out / max_yaw_rate_rad_s + smooth_s) / (2 * dt)))
            lo, hi = max(0, a - pad_in), min(n, b + pad_out)
            free = face[lo:hi] < 0
            face[lo:hi][free] = k
            face[a:b] = k
        mask = (face >= 0) & (dist[np.arange(n), np.maximum(face, 0)] > 1e-3)
        target = np.where(mask, bearing[np.arange(n), np.maximum(face, 0)], base_yaw_rad)
    target = np.unwrap(target)
    dt = max(float(np.median(np.diff(t_s))), 1e-4)
    tu = np.linspace(t_s[0], t_s[-1], max(2, int(np.ceil((t_s[-1] - t_s[0]) / dt)) + 1))
    dt = float(tu[1] - tu[0])
    tgt = np.interp(tu, t_s, target)
    step = max_yaw_rate_rad_s * dt
    fwd = _rate_limit(tgt, step)
    bwd = _rate_limit(tgt[::-1], step)[::-1]
    yu = 0.5 * (fwd + bwd)
    w = max(1, int(round(smooth_s / dt)))
    if w > 1 and len(yu) > w:
        pad = np.concatenate([np.full(w, yu[0]), yu, np.full(w, yu[-1])])
        yu = np.convolve(pad, np.ones(w) / w, mode="same")[w:-w]
    ru = np.gradient(yu, tu)
    yaw = np.interp(t_s, tu, yu)
    rate = np.interp(t_s, tu, ru)
    log.debug("poi yaw: max rate %.3f rad/s (limit %.3f)", np.max(np.abs(rate)),
              max_yaw_rate_rad_s)
    return yaw, rate


def _wrap(x: float) -> float:
    return float((x + np.pi) % (2 * np.pi) - np.pi)


def _rate_limit(x: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """Follow ``x`` (N >= 1,) changing by at most ``step`` per sample (forward in index):
    ``out[0] = x[0]``, ``out[i] = out[i - 1] + min(max(x[i] - out[i - 1], -step), step)``.

    Where ``out[i - 1]`` is ``x[i - 1]`` (the target followed exactly: 99 % of the substation's
    samples) the next value is known before the loop, for every sample at once; the loop runs
    only where ``out`` lags (the same operations in the same order: the same numbers, as
    ``mission.timing.sweep.capped_sweep`` does for the speed caps)."""
    n = len(x)
    xs = x.tolist()
    out = list(xs)
    from_x = x[:-1] + np.minimum(np.maximum(x[1:] - x[:-1], -step), step)
    # from x[j] the step misses x[j + 1]: compared bit for bit (a zero of the other sign
    # is not the target: the recurrence would go on from it)
    lost = np.flatnonzero(from_x.view(np.int64) != x[1:].view(np.int64)).tolist()
    from_xl = from_x.tolist()
    i = 0   # out[i] is xs[i] here
    for j in lost:
        if j < i:
            continue
        i = j + 1
        o = out[i] = from_xl[j]
        while i < n - 1:   # floats, not numpy scalars (ten times faster, the same numbers)
            o = o + min(max(xs[i + 1] - o, -step), step)
            i += 1
            out[i] = o
            if o == xs[i] and (o != 0.0 or math.copysign(1.0, o) == math.copysign(1.0, xs[i])):
                break   # back on the target (a zero of the same sign)
        if i >= n - 1:
            break
    return np.array(out)
