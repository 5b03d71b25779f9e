"""Fixtures for the vehicle tests: a hovering simulation."""

from __future__ import annotations

import pytest

from simlink.airframe.dynamics import VehicleState
from simlink.airframe.params import PAPER_QUAD
from simlink.control import Setpoint
from simlink.vehicle.sim import Simulation


def hovering(alt_m: float = 5.0, settle_steps: int = 500, **kw) -> Simulation:
    """A simulation armed and settled in hover at ``alt_m`` above the origin, heading north."""
    h = PAPER_QUAD.hover_rpm
    sim = Simulation(initial_state=VehicleState((0.0, 0.0, -alt_m), motor_rpm=(h, h, h, h)), **kw)
    sim.arm()
    sim.set_setpoint(Setpoint.position(0.0, 0.0, -alt_m, 0.0))
    sim.step(settle_steps)
    return sim


@pytest.fixture
def hover_sim() -> Simulation:
    return hovering()


@pytest.fixture
def make_hovering():
    """The :func:`hovering` factory (fixtures, not imports: conftest modules share a name)."""
    return hovering
