"""The timed setpoint trajectory: position, velocity, acceleration and yaw at any time.

A ``Trajectory`` is a table of exact states at nodes (the timing stage fills it at 100 Hz, or
``from_csv`` from a file) with quintic Hermite interpolation of position (matching position,
velocity and acceleration at both nodes of an interval) and cubic Hermite interpolation of the
unwrapped yaw (matching yaw and yaw rate). ``sample(t)`` answers in tens of microseconds and
``sample_many(t)`` is vectorised, so the same object serves offline export and live streaming.

CSV (``trajectory.csv``), one row per sample, header
``t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,ax_m_s2,ay_m_s2,az_m_s2,yaw_rad,yaw_rate_rad_s``:
local ENU metres about the scenario origin; yaw 0 = east, counter-clockwise, wrapped to
(-pi, pi].
"""

from __future__ import annotations

import bisect
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.core.atomic import write_text_atomic
from mission.core.errors import MissionError
from mission.core.frames import wrap_pi

log = logging.getLogger(__name__)

CSV_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "ax_m_s2", "ay_m_s2",
               "az_m_s2", "yaw_rad", "yaw_rate_rad_s")


CSV_LIMITS: dict[str, float] = {
    "x_m": 100_000.0, "y_m": 100_000.0, "z_m": 10_000.0,
    "vx_m_s": 100.0, "vy_m_s": 100.0, "vz_m_s": 100.0,
    "ax_m_s2": 1000.0, "ay_m_s2": 1000.0, "az_m_s2": 1000.0,
    "yaw_rad": 10.0, "yaw_rate_rad_s": 100.0,
}
"""Largest |value| accepted per column of a ``trajectory.csv`` (a quadrotor's envelope, far)."""

MAX_DURATION_S = 4 * 3600.0
"""Longest trajectory read [s] (``mission plan`` plans at most 4 h)."""

MAX_CSV_BYTES = 1024 * 1024 * 1024
"""Largest ``trajectory.csv`` read (4 h at 50 Hz is about 90 MB)."""


class TrajectoryError(MissionError, ValueError):
    """A trajectory table or file is malformed."""


@dataclass(frozen=True)
class TrajectorySample:
    """The setpoint at one time: ENU position (3,) m, velocity (3,) m/s, acceleration (3,)
    m/s^2, yaw (0 = east, CCW, wrapped) rad, yaw rate rad/s."""

    t_s: float
    pos_enu_m: NDArray[np.float64]
    vel_enu_m_s: NDArray[np.float64]
    acc_enu_m_s2: NDArray[np.float64]
    yaw_enu_rad: float
    yaw_rate_enu_rad_s: float


@dataclass(frozen=True)
class TrajectorySamples:
    """Setpoints at N times: ``t_s (N,)``, ENU ``pos_enu_m, vel_enu_m_s, acc_enu_m_s2 (N, 3)``,
    ``yaw_enu_rad (N,)`` wrapped, ``yaw_rate_enu_rad_s (N,)``."""

    t_s: NDArray[np.float64]
    pos_enu_m: NDArray[np.float64]
    vel_enu_m_s: NDArray[np.float64]
    acc_enu_m_s2: NDArray[np.float64]
    yaw_enu_rad: NDArray[np.float64]
    yaw_rate_enu_rad_s: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed trajectory from ``t = 0`` to ``duration_s``.

    Nodes: ``t_s (N,)`` strictly increasing from 0; ENU ``pos_enu_m``, ``vel_enu_m_s``,
    ``acc_enu_m_s2 (N, 3)``; ``yaw_unwrapped_rad (N,)`` (continuous), ``yaw_rate_rad_s (N,)``.
    ``phase_end_s`` / ``phase_names``: when each leg (takeoff, path, landing) ends.
    """

    t_s: NDArray[np.float64]
    pos_enu_m: NDArray[np.float64]
    vel_enu_m_s: NDArray[np.float64]
    acc_enu_m_s2: NDArray[np.float64]
    yaw_unwrapped_rad: NDArray[np.float64]
    yaw_rate_rad_s: NDArray[np.float64]
    phase_end_s: tuple[float, ...] = ()
    phase_names: tuple[str, ...] = ()
    _coef: NDArray[np.float64] = field(init=False, repr=False)
    _t_list: list[float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = self.t_s
        if t.ndim != 1 or len(t) < 2 or not np.all(np.diff(t) > 0):
            raise TrajectoryError("trajectory: t_s must have >= 2 strictly increasing times")
        h = np.diff(t)[:, None]
        p0, p1 = self.pos_enu_m[:-1], self.pos_enu_m[1:]
        v0, v1 = self.vel_enu_m_s[:-1] * h, self.vel_enu_m_s[1:] * h
        a0, a1 = self.acc_enu_m_s2[:-1] * h**2, self.acc_enu_m_s2[1:] * h**2
        dp = p1 - p0
        coef = np.stack([p0, v0, a0 / 2,
                         10 * dp - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1,
                         -15 * dp + 8 * v0 + 7 * v1 + 1.5 * a0 - a1,
                         6 * dp - 3 * (v0 + v1) - 0.5 * a0 + 0.5 * a1], axis=1)  # (N-1, 6, 3)
        object.__setattr__(self, "_coef", coef)
        object.__setattr__(self, "_t_list", t.tolist())

    @property
    def duration_s(self) -> float:
        """Total time (s) from the first to the last node."""
        return float(self.t_s[-1] - self.t_s[0])

    # --- sampling ----------------------------------------------------------------------------
    def sample(self, t_s: float) -> TrajectorySample:
        """The setpoint at time ``t_s`` (clipped to [0, duration_s])."""
        tl = self._t_list
        t = min(max(float(t_s), tl[0]), tl[-1])
        k = min(max(bisect.bisect_right(tl, t) - 1, 0), len(tl) - 2)
        h = tl[k + 1] - tl[k]
        x = (t - tl[k]) / h
        c = self._coef[k]
        pos = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))))
        vel = (c[1] + x * (2 * c[2] + x * (3 * c[3] + x * (4 * c[4] + x * 5 * c[5])))) / h
        acc = (2 * c[2] + x * (6 * c[3] + x * (12 * c[4] + x * 20 * c[5]))) / (h * h)
        y0, y1 = float(self.yaw_unwrapped_rad[k]), float(self.yaw_unwrapped_rad[k + 1])
        r0, r1 = float(self.yaw_rate_rad_s[k]) * h, float(self.yaw_rate_rad_s[k + 1]) * h
        yaw = ((2 * x**3 - 3 * x**2 + 1) * y0 + (x**3 - 2 * x**2 + x) * r0
               + (-2 * x**3 + 3 * x**2) * y1 + (x**3 - x**2) * r1)
        rate = ((6 * x**2 - 6 * x) * y0 + (3 * x**2 - 4 * x + 1) * r0
                + (-6 * x**2 + 6 * x) * y1 + (3 * x**2 - 2 * x) * r1) / h
        return TrajectorySample(t, pos, vel, acc, float(wrap_pi(yaw)), rate)

    def sample_many(self, t_s: ArrayLike) -> TrajectorySamples:
        """Setpoints at times ``t_s (N,)`` (each clipped to [0, duration_s])."""
        t, k, h, x, c = self._cells(t_s)
        hh = h[:, None]
        pos = _poly(c, x, (1, 1, 1, 1, 1, 1), 0)
        vel = _poly(c, x, (1, 2, 3, 4, 5), 1) / hh
        acc = _poly(c, x, (2, 6, 12, 20), 2) / hh**2
        xs = x[:, 0]
        y0, y1 = self.yaw_unwrapped_rad[k], self.yaw_unwrapped_rad[k + 1]
        r0, r1 = self.yaw_rate_rad_s[k] * h, self.yaw_rate_rad_s[k + 1] * h
        yaw = ((2 * xs**3 - 3 * xs**2 + 1) * y0 + (xs**3 - 2 * xs**2 + xs) * r0
               + (-2 * xs**3 + 3 * xs**2) * y1 + (xs**3 - xs**2) * r1)
        rate = ((6 * xs**2 - 6 * xs) * y0 + (3 * xs**2 - 4 * xs + 1) * r0
                + (-6 * xs**2 + 6 * xs) * y1 + (3 * xs**2 - 2 * xs) * r1) / h
        return TrajectorySamples(t, pos, vel, acc, np.asarray(wrap_pi(yaw)), rate)

    def positions(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """``sample_many(t_s).pos_enu_m`` (N, 3) alone (the same numbers, without the other
        setpoints)."""
        _, _, _, x, c = self._cells(t_s)
        return _poly(c, x, (1, 1, 1, 1, 1, 1), 0)

    def _cells(self, t_s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int64],
                                              NDArray[np.float64], NDArray[np.float64],
                                              NDArray[np.float64]]:
        """The times ``t`` (N,) clipped to the table, their cells ``k`` (N,), the cells'
        durations ``h`` (N,), the fractions ``x`` (N, 1) and the quintics' coefficients
        (N, 6, 3)."""
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=float)), self.t_s[0], self.t_s[-1])
        k = np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, len(self.t_s) - 2)
        h = (self.t_s[k + 1] - self.t_s[k])
        x = ((t - self.t_s[k]) / h)[:, None]
        return t, k, h, x, self._coef[k]

    # --- files -------------------------------------------------------------------------------
    def to_csv(self, path: str | Path, rate_hz: float = 50.0) -> None:
        """Write ``trajectory.csv`` sampled at ``rate_hz`` (the last row at ``duration_s``),
        atomically (temporary file, then rename)."""
        if not (isinstance(rate_hz, int | float) and math.isfinite(rate_hz) and rate_hz > 0):
            raise TrajectoryError(f"rate_hz = {rate_hz!r}: must be a number > 0")
        n = int(math.floor(self.duration_s * rate_hz + 1e-9)) + 1
        t = self.t_s[0] + np.arange(n) / rate_hz
        if self.t_s[-1] - t[-1] > 1e-9:
            t = np.append(t, self.t_s[-1])
        smp = self.sample_many(t)
        table = np.column_stack([t, smp.pos_enu_m, smp.vel_enu_m_s, smp.acc_enu_m_s2,
                                 smp.yaw_enu_rad, smp.yaw_rate_enu_rad_s])
        write_text_atomic(path, csv_text(CSV_COLUMNS, table, 6))
        log.debug("wrote %s: %d rows at %g Hz", path, len(table), rate_hz)

    @classmethod
    def from_csv(cls, path: str | Path) -> Trajectory:
        """Read a ``trajectory.csv``; errors name the file, line and column."""
        p = Path(path)
        try:
            size = p.stat().st_size
            if size > MAX_CSV_BYTES:
                raise TrajectoryError(f"{p.name}: {size / 2**20:.0f} MiB (limit "
                                      f"{MAX_CSV_BYTES / 2**20:.0f} MiB)")
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise TrajectoryError(f"{p.name}: cannot read: {e}") from e
        lines = text.splitlines()
        if not lines:
            raise TrajectoryError(f"{p.name}: empty file (expected the header "
                                  f"{','.join(CSV_COLUMNS)})")
        header = [h.strip() for h in lines[0].split(",")]
        if tuple(header) != CSV_COLUMNS:
            raise TrajectoryError(f"{p.name}: line 1: header {lines[0]!r}: expected "
                                  f"{','.join(CSV_COLUMNS)}")
        rows: list[list[float]] = []
        for ln, line in enumerate(lines[1:], start=2):
            if not line.strip():
                continue
            cells = line.split(",")
            if len(cells) != len(CSV_COLUMNS):
                raise TrajectoryError(f"{p.name}: line {ln}: {len(cells)} columns, expected "
                                      f"{len(CSV_COLUMNS)}")
            row = []
            for col, cell in zip(CSV_COLUMNS, cells, strict=True):
                try:
                    x = float(cell)
                except ValueError:
                    x = math.nan
                if not math.isfinite(x):
                    raise TrajectoryError(f"{p.name}: line {ln}: column {col} = {cell.strip()!r}:"
                                          " must be a finite number")
                lim = CSV_LIMITS.get(col)
                if lim is not None and abs(x) > lim:
                    raise TrajectoryError(f"{p.name}: line {ln}: column {col} = {cell.strip()}: "
                                          f"must be within +-{lim:g}")
                row.append(x)
            if rows and not row[0] > rows[-1][0]:
                raise TrajectoryError(f"{p.name}: line {ln}: column t_s = {row[0]:g}: must be "
                                      f"greater than the previous row's {rows[-1][0]:g}")
            if rows and row[0] - rows[0][0] > MAX_DURATION_S:
                raise TrajectoryError(f"{p.name}: line {ln}: column t_s = {row[0]:g}: the "
                                      f"trajectory would last {row[0] - rows[0][0]:g} s (limit "
                                      f"{MAX_DURATION_S:g} s)")
            rows.append(row)
        if len(rows) < 2:
            raise TrajectoryError(f"{p.name}: needs at least 2 data rows, found {len(rows)}")
        a = np.array(rows)
        return cls(a[:, 0] - a[0, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], np.unwrap(a[:, 10]),
                   a[:, 11])


CSV_CHUNK_ROWS = 20_000
"""Rows ``csv_text`` formats at a time (bounds its temporaries: 2 M rows would otherwise hold
24 M Python floats at once)."""


def csv_text(header: Sequence[str], table: NDArray[np.float64], decimals: int) -> str:
    """CSV text of ``table`` (N, M): the ``header`` line (M names), then one line per row, each
    value with ``decimals`` places: the bytes of ``f"{x:.{decimals}f}"`` per value joined by
    commas, with a final newline. A chunk of rows at a time through one ``%`` format (the
    same float formatting as ``format``, without a Python call per value: a third of the
    time of a ``str.join`` per row)."""
    row = ",".join([f"%.{int(decimals)}f"] * table.shape[1]) + "\n"
    chunks = [",".join(header) + "\n"]
    for start in range(0, len(table), CSV_CHUNK_ROWS):
        part = table[start:start + CSV_CHUNK_ROWS]
        chunks.append(row * len(part) % tuple(part.ravel().tolist()))
    return "".join(chunks)


def _poly(c: NDArray[np.float64], x: NDArray[np.float64], factors: tuple[int, ...],
          first: int) -> NDArray[np.float64]:
    """Horner sum ``sum_i factors[i] c[:, first + i] x^i`` for coefficients (N, 6, 3)."""
    out = factors[-1] * c[:, first + len(factors) - 1]
    for i in range(len(factors) - 2, -1, -1):
        out = factors[i] * c[:, first + i] + x * out
    return out


def build_table(t_s: ArrayLike, pos_enu_m: ArrayLike, vel_enu_m_s: ArrayLike,
                acc_enu_m_s2: ArrayLike, yaw_rad: ArrayLike, yaw_rate_rad_s: ArrayLike, *,
                phase_end_s: tuple[float, ...] = (), phase_names: tuple[str, ...] = ()
                ) -> Trajectory:
    """A ``Trajectory`` from node arrays (see the class); yaw may be wrapped or not."""
    t = np.asarray(t_s, dtype=float)
    arrs = [np.asarray(x, dtype=float) for x in (pos_enu_m, vel_enu_m_s, acc_enu_m_s2)]
    for name, arr in zip(("pos_enu_m", "vel_enu_m_s", "acc_enu_m_s2"), arrs, strict=True):
        if arr.shape != (len(t), 3):
            raise TrajectoryError(f"build_table: {name} has shape {arr.shape}, expected "
                                  f"({len(t)}, 3)")
    return Trajectory(t - t[0], *arrs, np.unwrap(np.asarray(yaw_rad, dtype=float)),
                      np.asarray(yaw_rate_rad_s, dtype=float), phase_end_s, phase_names)
