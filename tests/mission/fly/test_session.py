"""``mission.fly.session``: what is wrong with where or how to fly is said before anything is
planned or written, naming the option and its value; the settings as the CLI derives them."""

from __future__ import annotations

from pathlib import Path

import pytest

from mission.core.errors import MissionError
from mission.fly import session
from mission.scenario.model import Scenario

SMALL = Path(__file__).resolve().parents[3] / "missions" / "small.json"


@pytest.mark.parametrize(("kw", "message"), [
    ({"speed": 0.01}, "--speed = 0.01: must be in [0.05, 1000]"),
    ({"mode": "loiter"}, "--mode = 'loiter': must be one of offboard, mission"),
    ({"connect": "serial:/dev/ttyS0"}, "connection URL = 'serial:/dev/ttyS0': expected"),
    ({"tracking_allowance_m": 9.0}, "--tracking-allowance-m = 9: must be in [0, 5]"),
])
def test_a_bad_argument_fails_before_anything_is_written(tmp_path, kw, message):
    out = tmp_path / "out"
    with pytest.raises(MissionError) as err:
        session.fly(SMALL, out, **kw)
    assert message in str(err.value)
    assert not out.exists()


def test_drag_feed_forward_is_on_for_a_real_autopilot_only():
    sc = Scenario.from_file(SMALL)
    drag = float(sc.vehicle.drag_per_mass_1_s)
    assert drag > 0
    assert session.fly_config(sc, sim=True, speed=None).drag_ff_1_s == 0.0
    assert session.fly_config(sc, sim=False, speed=None).drag_ff_1_s == drag
    assert session.fly_config(sc, sim=True, speed=None, drag_ff="on").drag_ff_1_s == drag
    assert session.fly_config(sc, sim=False, speed=None, drag_ff="off").drag_ff_1_s == 0.0
    # a SITL vehicle faster than real time gets its message streams trimmed
    assert session.fly_config(sc, sim=False, speed=4.0).trim_streams
    assert not session.fly_config(sc, sim=True, speed=4.0).trim_streams
