"""The PX4 tier: tests against the real PX4 flight stack (SITL with SIH physics).

They need ``PX4_SITL_DIR`` pointing at a PX4 SITL folder with a ``run-sih`` launcher (CI:
``../shared/px4-sitl``; a user: their own ``make px4_sitl`` build wrapped the same way). Without it
every test here skips with one line saying so. Each test gets its own PX4 (fresh work directory,
a free instance), stopped afterwards; run them one at a time (PX4's ports are fixed per instance).
"""

from __future__ import annotations

import os

import pytest

from mission.fly.px4_sitl import ENV_DIR, PAPER_QUAD_PARAMS, SIH_NO_RANGE_FINDER, Px4Sitl

SKIP_HINT = (f"PX4 tier: set {ENV_DIR} to a PX4 SITL folder with run-sih "
             "(e.g. PX4_SITL_DIR=../shared/px4-sitl) to run it")

# Faster than real time in tests; PX4 scales its own link-loss timeouts by the same factor.
SPEED_FACTOR = float(os.environ.get("PX4_SIM_SPEED_FACTOR", "5"))

# PX4's own words when a sensor's data stopped (e.g. "BARO #0 failed:  TIMEOUT!"): PX4 fails a
# sensor after 300 ms of simulated time without data, i.e. 60 ms of a stalled host at speed
# factor 5, which a shared 2-core VM does now and then (seen once in CI rehearsals: armed, the
# baro timed out, PX4 landed before the first item). That failure is the host's, not the code's:
# a test whose failure message carries it runs once more, on a fresh PX4 (pytest-rerunfailures'
# only_rerun); any other failure fails at once. PX4 words it two ways: "failed:" (its data
# validator, the baro above) and "fail:" (the sensor voter, "Accel #0 fail:  TIMEOUT!": a
# substation flight on a loaded machine on 2026-12-21 then flew past a waypoint inside its radius).
PX4_STARVED = r"#\d+ fail(?:ed)?: +TIMEOUT"

# A waypoint PX4 SITL refuses on height after home's altitude stepped: PX4 02e73e3b corrects
# home's altitude in the air against raw GNSS (commander HomePosition::update), and SIH's GNSS
# altitude is white noise (sigma 0.5 m), so on SITL home steps 1-2 m some 40-115 times a flight
# (flight.json's "home"; PX4 after 02e73e3b corrects only with EKF2_HGT_REF GNSS, and neither
# EKF2_HGT_REF nor EKF2_GPS_CTRL 5 stops it on this build: 102 steps in a substation flight
# with the latter, 2026-12-21). Mission mode's items are heights above home, so PX4 now and
# then passes a waypoint within its radius, refuses it on height and drifts on (CI rehearsal
# 2026-12-21: wp 45 of the substation, 0.38 m off horizontally, then 0.6-0.9 m/s away for 5 s),
# and `mission fly` holds it once it is past PX4's stopping distance (mission.fly.missionfly's
# missed-waypoint rule, tested without PX4). Such a flight, whose failure names a waypoint
# passed and still current, runs once more on a fresh PX4, like a starved host's.
PX4_HOME_STEP_MISS = r"stalled at item \d+ \(NAV_WAYPOINT[^)]*\): came within"

# The PX4 tier's vehicle has no range finder (mission.fly.px4_sitl.SIH_NO_RANGE_FINDER says
# why); the conformance pins (bench/conformance.py --pin) and the PX4 benches use the same.
SITL_PARAMS: dict[str, float] = dict(SIH_NO_RANGE_FINDER)


def pytest_collection_modifyitems(config, items):
    here = os.path.dirname(__file__)
    for item in items:
        if str(item.fspath).startswith(here):
            item.add_marker(pytest.mark.px4)
            item.add_marker(pytest.mark.flaky(reruns=1,
                                              only_rerun=[PX4_STARVED, PX4_HOME_STEP_MISS]))
            if not os.environ.get(ENV_DIR):
                item.add_marker(pytest.mark.skip(reason=SKIP_HINT))


@pytest.fixture
def px4_factory():
    """``start(lat, lon, alt, **kw) -> Px4Sitl`` (started); every one is stopped at teardown."""
    started: list[Px4Sitl] = []

    def start(home_lat_deg: float, home_lon_deg: float, home_alt_m: float, *,
              params: dict | None = None, speed_factor: float | None = SPEED_FACTOR,
              paper_airframe: bool = True) -> Px4Sitl:
        p = dict(SITL_PARAMS)
        p.update(PAPER_QUAD_PARAMS if paper_airframe else {})
        p.update(params or {})
        sitl = Px4Sitl.from_env(home_lat_deg=home_lat_deg, home_lon_deg=home_lon_deg,
                                home_alt_m=home_alt_m, params=p, speed_factor=speed_factor)
        started.append(sitl)
        return sitl.start()

    yield start
    for s in started:
        s.stop()
