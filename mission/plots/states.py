"""The flight's states figure, like the paper's Fig. 7: planned (blue) against flown (red).

Three rows: roll / pitch / yaw, velocities (x, y, z) and positions (x, y, z) against time, ENU.
The planned roll and pitch come from the planned acceleration and heading by differential
flatness (:mod:`mission.core.attitude`: the attitude whose thrust produces that acceleration
against a linear drag in still air). The same figure is drawn for a flight report
(:func:`mission.fly.flyreport.states_figure`, drag from the plan's vehicle limits) and for
simlink's closed-loop flights (:func:`simlink.plots.figures.states_figure`, drag from the
airframe). matplotlib (Agg, object API) is imported only when drawing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from mission.core.attitude import thrust_to_attitude
from mission.core.frames import enu_to_ned, yaw_enu_to_ned

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from mission.timing.trajectory import TrajectorySamples

STANDARD_GRAVITY_M_S2 = 9.80665
_BLUE = "#1f5fbf"
_RED = "#d62728"


class FlownStates(Protocol):
    """A flown track: ``t_s (N,)``; ENU ``pos_enu_m, vel_enu_m_s (N, 3)``; ``euler_rad (N, 3)``
    (roll, pitch aerospace; yaw ENU). :class:`Flown` and simlink's ``TrajectoryLog`` are ones."""

    @property
    def t_s(self) -> NDArray[np.float64]: ...

    @property
    def pos_enu_m(self) -> NDArray[np.float64]: ...

    @property
    def vel_enu_m_s(self) -> NDArray[np.float64]: ...

    @property
    def euler_rad(self) -> NDArray[np.float64]: ...


@dataclass(frozen=True)
class Flown:
    """A flown track as :class:`FlownStates` (the flight report's telemetry)."""

    t_s: NDArray[np.float64]
    pos_enu_m: NDArray[np.float64]
    vel_enu_m_s: NDArray[np.float64]
    euler_rad: NDArray[np.float64]


def planned_roll_pitch(planned: TrajectorySamples,
                       drag_per_mass_1_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
                       gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> NDArray[np.float64]:
    """Roll and pitch (N, 2), radians, that realise the planned accelerations with a linear drag
    ``drag_per_mass_1_s`` (east, north, up; 1/s) in still air (0: the paper's model)."""
    acc = enu_to_ned(planned.acc_enu_m_s2 + planned.vel_enu_m_s * np.asarray(drag_per_mass_1_s))
    yaw = np.atleast_1d(yaw_enu_to_ned(planned.yaw_enu_rad))
    out = np.empty((len(acc), 2))
    for k, (a, y) in enumerate(zip(acc, yaw, strict=True)):
        qw, qx, qy, qz = thrust_to_attitude(a[0], a[1], a[2] - gravity_m_s2, float(y))
        out[k, 0] = np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        out[k, 1] = np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1))
    return out


def states_figure(flown: FlownStates, planned: TrajectorySamples | None, title: str = "", *,
                  drag_per_mass_1_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
                  gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> Figure:
    """The 3 x 3 states figure (a matplotlib Figure on the Agg canvas); ``planned`` None draws
    the flown track only."""
    # lazy: matplotlib (about a second) only when drawing, never with the simulator
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 9), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 3, sharex=True)
    labels = (("roll (deg)", "pitch (deg)", "yaw ENU (deg)"),
              ("v_x east (m/s)", "v_y north (m/s)", "v_z up (m/s)"),
              ("x east (m)", "y north (m)", "z up (m)"))
    flown_rows = (np.degrees(np.unwrap(flown.euler_rad, axis=0)), flown.vel_enu_m_s,
                  flown.pos_enu_m)
    planned_rows = None
    if planned is not None:
        rp = np.degrees(planned_roll_pitch(planned, drag_per_mass_1_s, gravity_m_s2))
        yaw = np.degrees(np.unwrap(planned.yaw_enu_rad))
        planned_rows = (np.column_stack([rp, yaw]), planned.vel_enu_m_s, planned.pos_enu_m)
    for i in range(3):
        for j in range(3):
            ax = axes[i, j]
            if planned_rows is not None:
                ax.plot(planned.t_s, planned_rows[i][:, j], color=_BLUE, lw=1.2, label="planned")
            ax.plot(flown.t_s, flown_rows[i][:, j], color=_RED, lw=0.9, label="flown")
            ax.set_ylabel(labels[i][j])
            ax.grid(True, alpha=0.3)
            if i == 2:
                ax.set_xlabel("t (s)")
    axes[0, 0].legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
