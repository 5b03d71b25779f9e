"""simlink's states figure of a closed-loop flight: :mod:`mission.plots.states` with the
airframe's drag and gravity (the planned roll and pitch are the attitude whose thrust gives the
planned acceleration against ``params``' linear drag in still air, as the controller computes
it). matplotlib (Agg, object API) is imported only when drawing, never by the simulator.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mission.plots import states
from simlink.airframe.params import PAPER_QUAD, VehicleParams
from simlink.vehicle.flight import Planned, TrajectoryLog

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def drag_per_mass_1_s(params: VehicleParams) -> tuple[float, float, float]:
    """The airframe's linear drag over its mass (east, north, up; 1/s)."""
    kxy = params.drag_xy_n_s_m / params.mass_kg
    return kxy, kxy, params.drag_z_n_s_m / params.mass_kg


def planned_roll_pitch(planned: Planned, params: VehicleParams = PAPER_QUAD
                       ) -> NDArray[np.float64]:
    """Roll and pitch (N, 2), radians, that realise the planned accelerations on ``params``
    (flatness, with the airframe's linear drag in still air; drag 0 gives the paper's model)."""
    return states.planned_roll_pitch(planned, drag_per_mass_1_s(params), params.gravity_m_s2)


def states_figure(flown: TrajectoryLog, planned: Planned | None, title: str = "",
                  params: VehicleParams = PAPER_QUAD) -> Figure:
    """The 3 x 3 states figure (a matplotlib Figure on the Agg canvas)."""
    return states.states_figure(flown, planned, title,
                                drag_per_mass_1_s=drag_per_mass_1_s(params),
                                gravity_m_s2=params.gravity_m_s2)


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
