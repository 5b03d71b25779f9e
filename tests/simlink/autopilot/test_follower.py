"""The mission path follower: runs through waypoint chains, respects limits, stops at the end."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from simlink.autopilot.follower import PathFollower
from simlink.autopilot.motion import Limits
from simlink.autopilot.params_px4 import ParamStore

LIMITS = Limits.from_params(ParamStore())
DT = 0.02


def run(points, speed=3.0, t_max=None):
    """Fly the setpoint alone (a perfect vehicle: always at the waypoint when it passes)."""
    length = sum(np.linalg.norm(np.subtract(b, a)) for a, b in zip(points, points[1:],
                                                                   strict=False))
    t_max = t_max or 3.0 * length / speed + 10.0 * len(points) + 10.0
    f = PathFollower(points[0], 0.0, LIMITS, corner_dv_m_s=0.5)
    chain = [np.asarray(p, dtype=float) for p in points[1:]]
    t, out, passes = 0.0, [], 0
    while chain and t < t_max:
        f.set_chain(chain, speed)
        t += DT
        sample, passed, arrived = f.update(t, True)
        out.append(sample)
        if passed:
            passes += 1
            chain.pop(0)
        elif arrived:
            chain.pop(0)
            if chain:
                f = PathFollower(sample.pos_ned_m, t, LIMITS, corner_dv_m_s=0.5)
    assert t < t_max, "the setpoint never reached the end"
    return out, passes, t


def test_runs_through_a_gentle_polyline_without_stopping() -> None:
    pts = [(8.0 * math.cos(a), 8.0 * math.sin(a), -5.0) for a in np.linspace(0, math.pi, 30)]
    out, passes, t = run(pts)
    speeds = np.array([np.linalg.norm(s.vel_ned_m_s) for s in out])
    assert passes == len(pts) - 2                     # every inner point flown through
    assert speeds[len(speeds) // 4: 3 * len(speeds) // 4].min() > 2.5
    assert speeds.max() <= 3.0 * (1 + 1e-4)
    np.testing.assert_allclose(out[-1].pos_ned_m, pts[-1], atol=1e-6)
    assert speeds[-1] == 0.0
    length = sum(np.linalg.norm(np.subtract(b, a)) for a, b in zip(pts, pts[1:], strict=False))
    assert t < length / 3.0 + 4.0


def test_slows_for_a_sharp_corner() -> None:
    out, passes, _ = run([(0, 0, -5), (20, 0, -5), (20, 20, -5)])
    assert passes == 1
    corner = min(out, key=lambda s: np.linalg.norm(s.pos_ned_m - (20, 0, -5)))
    assert np.linalg.norm(corner.vel_ned_m_s) < 0.5 / (2 * math.sin(math.pi / 4)) + 0.05


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(-15, -2)),
                min_size=2, max_size=8), st.floats(1.0, 8.0))
def test_limits_and_no_overshoot(points, speed) -> None:
    pts = [p for i, p in enumerate(points) if i == 0 or np.linalg.norm(
        np.subtract(p, points[i - 1])) > 0.05]
    assume(len(pts) >= 2)
    out, _, t = run(pts, speed)
    points = pts
    pos = np.array([s.pos_ned_m for s in out])
    vel = np.array([s.vel_ned_m_s for s in out])
    acc = np.array([s.acc_ned_m_s2 for s in out])
    np.testing.assert_allclose(pos[-1], points[-1], atol=1e-6)
    assert np.linalg.norm(vel[:, :2], axis=1).max() <= min(speed, LIMITS.xy_max_m_s) * 1.001
    assert np.abs(vel[:, 2]).max() <= max(LIMITS.z_up_m_s, LIMITS.z_down_m_s) * 1.001
    assert np.linalg.norm(acc, axis=1).max() <= max(LIMITS.acc_up_m_s2, LIMITS.acc_hor_m_s2) * 1.5
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert steps.max() <= (speed + 4.0) * DT + 1e-6   # the setpoint never jumps
