"""The flight's states figure, like the paper's Fig. 7: planned (blue) against flown (red).

Three rows: roll / pitch / yaw, velocities (x, y, z) and positions (x, y, z) against time, ENU.
The planned roll and pitch come from the planned acceleration and heading by differential
flatness (the attitude whose thrust produces that acceleration against the airframe's drag in
still air, as the controller computes it).
matplotlib (Agg, object API) is imported here only, never by the simulator.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mission.core.frames import enu_to_ned, yaw_enu_to_ned
from simlink.airframe.params import PAPER_QUAD, VehicleParams
from simlink.control.position import thrust_to_attitude
from simlink.vehicle.flight import Planned, TrajectoryLog

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_BLUE = "#1f5fbf"
_RED = "#d62728"


def planned_roll_pitch(planned: Planned, params: VehicleParams = PAPER_QUAD
                       ) -> NDArray[np.float64]:
    """Roll and pitch (N, 2), radians, that realise the planned accelerations on ``params``
    (flatness, with the airframe's linear drag in still air; drag 0 gives the paper's model)."""
    gravity_m_s2 = params.gravity_m_s2
    kxy = params.drag_xy_n_s_m / params.mass_kg
    kz = params.drag_z_n_s_m / params.mass_kg
    acc = enu_to_ned(planned.acc_enu_m_s2 + planned.vel_enu_m_s * np.array([kxy, kxy, kz]))
    yaw = np.atleast_1d(yaw_enu_to_ned(planned.yaw_enu_rad))
    out = np.empty((len(acc), 2))
    for k, (a, y) in enumerate(zip(acc, yaw, strict=True)):
        qw, qx, qy, qz = thrust_to_attitude(a[0], a[1], a[2] - gravity_m_s2, float(y))
        out[k, 0] = np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        out[k, 1] = np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1))
    return out


def states_figure(flown: TrajectoryLog, planned: Planned | None, title: str = "",
                  params: VehicleParams = PAPER_QUAD) -> Figure:
    """The 3 x 3 states figure (a matplotlib Figure on the Agg canvas)."""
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
        rp = np.degrees(planned_roll_pitch(planned, params))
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


def save_states_png(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` as PNG via a temporary sibling (no partial file); return it."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.tmp")
    fig.savefig(tmp, format="png")
    tmp.replace(p)
    return p


def plot_states(flown: TrajectoryLog, planned: Planned | None, path: str | Path,
                title: str = "", params: VehicleParams = PAPER_QUAD) -> Path:
    """Write :func:`states_figure` to ``path`` (PNG) and return it."""
    return save_states_png(states_figure(flown, planned, title, params), path)
