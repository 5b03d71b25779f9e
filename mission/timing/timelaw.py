"""The time law ``s(t)`` of a speed profile ``b(s) = v^2`` on a uniform arc-length grid.

``time_law`` turns the jerk LP's node values (``mission.timing.topp``) into a ``SplineProfile``
(a uniform cubic B-spline of ``b``, node times by Gauss-Legendre); ``SmoothedProfile`` convolves
one in time with a Gaussian whose width fades to zero at the piece's ends; ``ChainProfile``
chains profiles end to end. All share ``Profile1D``'s ``evaluate`` / ``duration_s`` interface.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline


@dataclass(frozen=True)
class SplineProfile:
    """``s(t)`` from ``b(s) = v^2``: node times ``t_s`` (N,) on the uniform arc-length grid
    ``s`` (N,), ``spline`` a C2 cubic spline of ``b(s)``; the same ``evaluate`` / ``duration_s``
    interface as ``Profile1D``. Inside a cell ``s(t)`` is the cubic Hermite of the node
    positions and speeds, and the speed, acceleration and jerk are those of ``b`` there:
    ``sqrt(b)``, ``b'/2``, ``sqrt(b) b''/2``. A cell next to a stop is the full-jerk start
    from rest, ``s = ds tau^3``."""

    t_s: NDArray[np.float64]
    s: NDArray[np.float64]
    v: NDArray[np.float64]
    spline: BSpline

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def b_derivatives(self, s_m: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """``(b, b', b'')`` (M,) at ``s_m`` (M,) within the grid: ``spline`` and its first two
        derivatives, from the four uniform cubic B-spline weights of each point's cell (the
        same numbers as ``spline(s, nu)``, in one pass)."""
        ds = float(self.s[1] - self.s[0])
        c = self.spline.c
        y = (s_m - self.s[0]) / ds
        k = np.clip(np.floor(y).astype(np.int64), 0, len(self.s) - 2)
        x = np.clip(y - k, 0.0, 1.0)
        x2, x3, w = x * x, x * x * x, 1.0 - x
        c0, c1, c2, c3 = c[k], c[k + 1], c[k + 2], c[k + 3]
        b = (c0 * w**3 + c1 * (3 * x3 - 6 * x2 + 4) + c2 * (-3 * x3 + 3 * x2 + 3 * x + 1)
             + c3 * x3) / 6.0
        b1 = (-0.5 * c0 * w * w + c1 * (1.5 * x2 - 2 * x) + c2 * (-1.5 * x2 + x + 0.5)
              + 0.5 * c3 * x2) / ds
        b2 = (c0 * w + c1 * (3 * x - 2) + c2 * (1 - 3 * x) + c3 * x) / (ds * ds)
        return b, b1, b2

    @cached_property
    def _stop_accel(self) -> NDArray[np.float64]:
        """The acceleration ``b'/2`` (N,) at every node of a stop cell (the spline's derivative
        there, point by point), 0 at rest; NaN elsewhere (not used): computed once, read by
        each ``evaluate`` (it was one spline evaluation per sample of a stop cell)."""
        stop = self.v <= 0.0
        cell = stop[:-1] | stop[1:]
        nodes = np.zeros(len(self.s), dtype=bool)
        nodes[:-1] |= cell
        nodes[1:] |= cell
        a = np.full(len(self.s), np.nan)
        a[nodes] = 0.5 * self.spline(self.s[nodes], 1)
        a[stop] = 0.0
        return a

    def _node_accel(self, k: NDArray[np.int64]) -> NDArray[np.float64]:
        """The acceleration ``b'/2`` (M,) at the nodes ``k`` (M,) of stop cells, 0 at rest."""
        return self._stop_accel[k]

    def evaluate(self, t_s: ArrayLike, n: int = 4) -> tuple[NDArray[np.float64], ...]:
        """``(s, sd, sdd, sddd)`` each (M,) at times ``t_s`` (M,), clipped to the duration;
        ``n = 1``: ``(s,)`` alone (the position needs no derivative of ``b``)."""
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=float)), 0.0, self.duration_s)
        k = np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, len(self.t_s) - 2)
        h = self.t_s[k + 1] - self.t_s[k]
        x = (t - self.t_s[k]) / h
        v0, v1 = self.v[k] * h, self.v[k + 1] * h
        h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
        h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
        s = self.s[k] * h00 + v0 * h10 + self.s[k + 1] * h01 + v1 * h11
        s = np.clip(s, self.s[k], self.s[k + 1])
        stop = (self.v[k] <= 0.0) | (self.v[k + 1] <= 0.0)
        if n == 1:
            if np.any(stop):
                s[stop] = self._stop_quintic(stop, k, x, h)[0]
            return (s,)
        b0, b1, b2 = self.b_derivatives(s)
        sd = np.sqrt(np.maximum(b0, 0.0))
        sdd = 0.5 * b1
        sddd = 0.5 * sd * b2
        if np.any(stop):   # from / to rest: the quintic of the end states (a = 0 at rest)
            s[stop], sd[stop], sdd[stop], sddd[stop] = self._stop_quintic(stop, k, x, h)
        return (s, sd, sdd, sddd)[:n]

    def _stop_quintic(self, stop: NDArray[np.bool_], k: NDArray[np.int64],
                      x: NDArray[np.float64], h: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], ...]:
        """``_quintic`` of the stop cells' end states at the samples ``stop`` (M,) of
        ``evaluate`` (cells ``k``, fractions ``x``, cell durations ``h``)."""
        km, xm, hm = k[stop], x[stop], h[stop]
        return _quintic(xm, hm, self.s[km], self.v[km], self._node_accel(km),
                        self.s[km + 1], self.v[km + 1], self._node_accel(km + 1))


@dataclass(frozen=True)
class SmoothedProfile:
    """``part``'s time law convolved with a Gaussian of ``sigma_s`` (truncated at 3 sigma,
    ``n_taps`` weights): ``s``, ``sd``, ``sdd``, ``sddd`` are the same weighted averages of the
    part's (the derivatives of a convolution are the convolutions of the derivatives), so
    ``s(t)`` stays on the path, still starts and ends at rest, and the speed, the tangential
    acceleration and jerk never exceed the part's maxima. It rounds each jerk pulse (a
    bang-bang jerk has one flat top per speed change, and the grid-scale ripple on it made
    several local maxima of |j| out of one pulse).

    ``ramp_s = 0``: the kernel trails the time (taps at ``t - 6 sigma .. t``) and the duration
    grows by 6 sigma. ``ramp_s > 0``: the kernel is centred and its width fades to zero over
    the first and last ``ramp_s`` of the part (``sigma(t) = sigma_s S(d / ramp_s)``, ``d``
    the time to the nearer end, ``S`` the quintic smoothstep), so the part's own rest-to-rest
    ends are kept and the duration is the part's: ``s(t) = sum_k w_k s_p(t + sigma(t) x_k)``,
    whose derivatives carry the chain rule's terms in ``sigma'``, ``sigma''`` and ``sigma'''``
    (small while ``sigma_s`` is a small share of ``ramp_s``; the result is checked like any
    other)."""

    part: SplineProfile
    sigma_s: float
    n_taps: int = 9
    ramp_s: float = 0.0

    @property
    def duration_s(self) -> float:
        if self.ramp_s > 0.0:
            return self.part.duration_s
        return self.part.duration_s + 6.0 * self.sigma_s

    def _weights(self) -> NDArray[np.float64]:
        x = np.linspace(-3.0, 3.0, self.n_taps)
        w = np.exp(-0.5 * x * x)
        return w / w.sum()

    def _lead_s(self) -> float:
        """How far the first tap of a time at the full width lies before it (s)."""
        return 3.0 * self.sigma_s if self.ramp_s > 0.0 else 6.0 * self.sigma_s

    def evaluate(self, t_s: ArrayLike, n: int = 4) -> tuple[NDArray[np.float64], ...]:
        """``(s, sd, sdd, sddd)`` each (M,) at times ``t_s`` (M,), clipped to the duration;
        the first ``n`` of them only (each a tap sum of its own: the others are not summed).
        Times whose interior is uniformly spaced at a whole fraction of the tap spacing (the
        5 ms check, the 100 Hz table) take one evaluation of the part per time instead of one
        per tap (``_on_lattice``: the taps then fall on the same lattice); the same numbers."""
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=float)), 0.0, self.duration_s)
        if self.ramp_s <= 0.0:
            return self._uniform(t, n)
        inner = (t >= self.ramp_s) & (t <= self.duration_s - self.ramp_s)
        if np.all(inner):
            return self._uniform(t, n)
        out = tuple(np.zeros(len(t)) for _ in range(n))
        for m, f in ((inner, self._uniform), (~inner, self._ramped)):
            if np.any(m):
                for o, r in zip(out, f(t[m], n), strict=True):
                    o[m] = r
        return out

    def _uniform(self, t: NDArray[np.float64], n: int) -> tuple[NDArray[np.float64], ...]:
        """The tap sum at the full width, on the lattice where ``t`` allows it."""
        if len(t) >= 2 * self.n_taps + 2:
            inner = t[1:-1]
            d = np.diff(inner)
            h = float(d[0])
            r = 6.0 * self.sigma_s / (self.n_taps - 1) / h if h > 0.0 else 0.0
            if (round(r) >= 1 and abs(r - round(r)) < 1e-6
                    and float(np.max(np.abs(d - h))) < 1e-9):
                mid = self._on_lattice(inner, h, round(r), n)
                ends = self._direct(t[[0, -1]], n)
                return tuple(np.concatenate([e[:1], m, e[1:]])
                             for m, e in zip(mid, ends, strict=True))
        return self._direct(t, n)

    def _direct(self, t: NDArray[np.float64], n: int) -> tuple[NDArray[np.float64], ...]:
        """The tap sum at times ``t`` (M,): one evaluation of the part per tap."""
        x = np.linspace(-3.0, 3.0, self.n_taps)
        out = [np.zeros(len(t)) for _ in range(n)]
        # every tap's times in one evaluation of the part (point by point: the same numbers)
        tk = t[None, :] - self._lead_s() + (x[:, None] + 3.0) * self.sigma_s
        inside = (tk > 0.0) & (tk < self.part.duration_s)
        vals = [v.reshape(tk.shape) for v in self.part.evaluate(tk.ravel(), n)]
        for k, wk in enumerate(self._weights()):
            for i, (o, v) in enumerate(zip(out, vals, strict=True)):
                o += wk * (v[k] if i == 0 else np.where(inside[k], v[k], 0.0))
        return tuple(out)

    def _ramped(self, t: NDArray[np.float64], n: int) -> tuple[NDArray[np.float64], ...]:
        """The tap sum within ``ramp_s`` of an end, the width ``sigma(t)`` fading there:
        with ``g1 = 1 + sigma' x``, ``g2 = sigma'' x``, ``g3 = sigma''' x`` at tap ``x``,
        ``sd = sum w v g1``, ``sdd = sum w (a g1^2 + v g2)``,
        ``sddd = sum w (j g1^3 + 3 a g1 g2 + v g3)`` (``v, a, j`` the part's at the tap)."""
        dur, ramp = self.part.duration_s, self.ramp_s
        first = t < 0.5 * dur
        u = np.clip(np.where(first, t, dur - t) / ramp, 0.0, 1.0)
        sign = np.where(first, 1.0, -1.0)
        sig0 = self.sigma_s * u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
        sig1 = sign * self.sigma_s * 30.0 * u * u * (1.0 - u) ** 2 / ramp
        sig2 = self.sigma_s * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / ramp**2
        sig3 = sign * self.sigma_s * 60.0 * (1.0 - 6.0 * u + 6.0 * u * u) / ramp**3
        sig3 = np.where(u >= 1.0, 0.0, sig3)
        x = np.linspace(-3.0, 3.0, self.n_taps)
        out = [np.zeros(len(t)) for _ in range(n)]
        # every tap's times in one evaluation of the part (point by point: the same numbers)
        tk = np.clip(t[None, :] + sig0[None, :] * x[:, None], 0.0, dur)
        if n == 1:
            s_k = self.part.evaluate(tk.ravel(), 1)[0].reshape(tk.shape)
            for k, wk in enumerate(self._weights()):
                out[0] += wk * s_k[k]
            return tuple(out)
        vals = [v.reshape(tk.shape) for v in self.part.evaluate(tk.ravel())]
        for k, (xk, wk) in enumerate(zip(x, self._weights(), strict=True)):
            s, v, a, j = (q[k] for q in vals)
            g1, g2, g3 = 1.0 + sig1 * xk, sig2 * xk, sig3 * xk
            out[0] += wk * s
            out[1] += wk * v * g1
            if n > 2:
                out[2] += wk * (a * g1 * g1 + v * g2)
            if n > 3:
                out[3] += wk * (j * g1**3 + 3.0 * a * g1 * g2 + v * g3)
        return tuple(out)

    def _on_lattice(self, t: NDArray[np.float64], h: float, r: int, n: int
                    ) -> tuple[NDArray[np.float64], ...]:
        """The tap sum at uniform times ``t`` (M,) ``h`` s apart, the taps ``r h`` apart: tap
        ``k`` of time ``m`` is the part at lattice point ``m + k r``."""
        m = len(t)
        tau = t[0] - self._lead_s() + h * np.arange(m + (self.n_taps - 1) * r)
        inside = (tau > 0.0) & (tau < self.part.duration_s)
        vals = self.part.evaluate(tau, n)
        vals = (vals[0], *(np.where(inside, v, 0.0) for v in vals[1:]))
        out = [np.zeros(m) for _ in range(n)]
        for k, wk in enumerate(self._weights()):
            for o, v in zip(out, vals, strict=True):
                o += wk * v[k * r:k * r + m]
        return tuple(out)


@dataclass(frozen=True)
class ChainProfile:
    """Profiles one after another in time (each part's clock starts at 0); ``evaluate`` /
    ``duration_s`` like ``Profile1D``."""

    parts: tuple[SplineProfile | SmoothedProfile, ...]

    @property
    def duration_s(self) -> float:
        return float(sum(p.duration_s for p in self.parts))

    def evaluate(self, t_s: ArrayLike, n: int = 4) -> tuple[NDArray[np.float64], ...]:
        """``(s, sd, sdd, sddd)`` each (M,) at times ``t_s`` (M,); the first ``n`` only."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        ends = np.cumsum([p.duration_s for p in self.parts])
        k = np.minimum(np.searchsorted(ends, t, side="right"), len(self.parts) - 1)
        out = [np.zeros(len(t)) for _ in range(n)]
        for i, part in enumerate(self.parts):
            m = k == i
            if np.any(m):
                start = ends[i] - part.duration_s
                for o, r in zip(out, part.evaluate(t[m] - start, n), strict=True):
                    o[m] = r
        return tuple(out)

def _quintic(x: NDArray[np.float64], h: NDArray[np.float64], p0: NDArray[np.float64],
             v0: NDArray[np.float64], a0: NDArray[np.float64], p1: NDArray[np.float64],
             v1: NDArray[np.float64], a1: NDArray[np.float64]
             ) -> tuple[NDArray[np.float64], ...]:
    """The quintic Hermite matching (p, v, a) at both ends of a cell of length ``h`` s, at the
    fractions ``x``: ``(s, sd, sdd, sddd)``."""
    v0, a0, v1, a1 = v0 * h, a0 * h * h, v1 * h, a1 * h * h
    d, e, f = p1 - p0 - v0 - a0 / 2, v1 - v0 - a0, a1 - a0
    c3, c4, c5 = 10 * d - 4 * e + f / 2, -15 * d + 7 * e - f, 6 * d - 3 * e + f / 2
    s = p0 + x * (v0 + x * (a0 / 2 + x * (c3 + x * (c4 + x * c5))))
    sd = (v0 + x * (a0 + x * (3 * c3 + x * (4 * c4 + x * 5 * c5)))) / h
    sdd = (a0 + x * (6 * c3 + x * (12 * c4 + x * 20 * c5))) / h**2
    sddd = (6 * c3 + x * (24 * c4 + x * 60 * c5)) / h**3
    return s, sd, sdd, sddd


def make_uniform_spline(s0: float, ds: float, coef: NDArray[np.float64]) -> BSpline:
    """Cubic B-spline with coefficient ``coef[m]`` centred at ``s0 + (m - 1) ds``."""
    knots = s0 + ds * (np.arange(len(coef) + 4) - 3.0)
    return BSpline(knots, coef, 3, extrapolate=True)


def time_law(s: NDArray[np.float64], b: NDArray[np.float64], stops: NDArray[np.int64]
             ) -> SplineProfile:
    """The time law of ``b(s)`` (N,) on the uniform grid ``s``: a C2 cubic spline of ``b``
    (``make_uniform_spline``) gives the node accelerations ``b'/2``; the node times are
    ``int ds / sqrt(b)`` (4-point Gauss-Legendre per cell; a cell next to a stop, where
    ``b ~ s^(4/3)`` from rest at full jerk, takes ``3 ds / v``)."""
    ds = float(s[1] - s[0])
    # the uniform cubic B-spline with the LP values as coefficients: its b' and b'' at the
    # nodes are exactly the LP's central and second differences (an interpolating spline
    # would amplify a grid-scale zigzag of b'' threefold)
    coef = np.concatenate([[b[0]], b, [b[-1]]])
    spline = make_uniform_spline(float(s[0]), ds, coef)
    v = np.sqrt(np.maximum(spline(s), 0.0))
    v[stops] = 0.0
    gx, gw = np.polynomial.legendre.leggauss(4)
    mid = 0.5 * (s[:-1] + s[1:])
    bq = np.maximum(spline(mid[:, None] + 0.5 * ds * gx[None, :]), 1e-8)
    dt = 0.5 * ds * np.sum(gw[None, :] / np.sqrt(bq), axis=1)
    at_stop = (b[:-1] <= 0.0) | (b[1:] <= 0.0)
    dt[at_stop] = 3.0 * ds / np.maximum(v[:-1] + v[1:], 1e-3)[at_stop]
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return SplineProfile(t, s.astype(float), v, spline)
