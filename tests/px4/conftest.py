"""The PX4 tier: tests against the real PX4 flight stack (SITL with SIH physics).

They need ``PX4_SITL_DIR`` pointing at a PX4 SITL folder with a ``run-sih`` launcher (CI:
``../shared/px4-sitl``; a user: their own ``make px4_sitl`` build wrapped the same way). Without it
every test here skips with one line saying so. Each test gets its own PX4 (fresh work directory,
a free instance), stopped afterwards; run them one at a time (PX4's ports are fixed per instance).
"""

from __future__ import annotations

import os

import pytest

from mission.fly.px4_sitl import ENV_DIR, PAPER_QUAD_PARAMS, Px4Sitl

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

# The PX4 tier's vehicle has no range finder: SIH_DISTSNSR_OVR beyond +-10000 stops SIH
# publishing its own (PX4 02e73e3b simulator_sih/sih.cpp:230). SIH's is unphysical at touchdown:
# its ground pushes back only once thrust is below weight (sih.cpp:518), so the vehicle sinks
# 0-0.6 m below the ground plane, and the range finder then reads that negative distance
# (sih.cpp:678), which EKF2 rejects as out of range (ekf2 sensor_range_finder.cpp:117). EKF2 had
# made the range finder its height reference below 3.5 m (conditional range aid,
# range_height_control.cpp:202) and keeps its terrain estimate "valid" (terrain_control.cpp:131):
# the height estimate then drifts on GNSS and baro biases, and the land detector, which needs
# dist_bottom < 1 m whenever that is valid (MulticopterLandDetector.cpp:250, :315), waits. CI:
# the substation's NAV_LAND, estimate 1.8 m up, no "Landing detected" in 50 s. Measured on this
# SITL (x5, ULog ground truth): with it, the vehicle sank below the plane in all of 65
# landings, "Landing detected" came 1.3-7.3 s after touchdown in 64 (the estimate rising up to
# 0.85 m with dist_bottom still valid) and never in one (the estimate 1.7 m up, dist_bottom
# "valid" at 1.1-2.0 m: the CI case); without it, 1.0-3.5 s in 60, 0 stuck (and the tier's
# flights). A real range finder does not read a negative distance;
# a landing PX4 does not detect on a real vehicle is the flight client's to handle
# (mission/fly/landingwatch.py, tested without PX4).
SITL_PARAMS: dict[str, float] = {"SIH_DISTSNSR_OVR": -10001.0}


def pytest_collection_modifyitems(config, items):
    here = os.path.dirname(__file__)
    for item in items:
        if str(item.fspath).startswith(here):
            item.add_marker(pytest.mark.px4)
            item.add_marker(pytest.mark.flaky(reruns=1, only_rerun=[PX4_STARVED]))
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
