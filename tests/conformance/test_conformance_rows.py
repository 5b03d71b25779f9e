"""The row comparison itself: tolerances as stated in docs/conformance.md."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conformance_rows as cr  # noqa: E402


def test_noisy_px4_timings_compare_against_px4s_range():
    lo, hi = cr.PX4_RANGES["flight.land_detect_s"]
    assert cr.compare("flight.land_detect_s", (lo + hi) / 2, 100.0)
    assert not cr.compare("flight.land_detect_s", lo - 0.1, lo)
    assert not cr.compare("flight.land_detect_s", None, lo)


def test_durations_within_half_a_second_or_twenty_percent():
    assert cr.compare("flight.qgc_duration_s", 60.0, 70.0)
    assert not cr.compare("flight.qgc_duration_s", 50.0, 70.0)


def test_rates_within_fifteen_percent_and_sent_by_both_or_neither():
    assert cr.compare("api.rates_hz.ATTITUDE", 45.0, 50.0)
    assert not cr.compare("api.rates_hz.ATTITUDE", 25.0, 50.0)
    assert not cr.compare("api.rates_hz.TIMESYNC", 0.0, 0.1)
    assert cr.compare("gcs.rates_hz.MISSION_CURRENT", 0.75, 1.0)
    assert cr.compare("api.rates_hz.HEARTBEAT", 0.9, 1.0)


def test_params_need_type_and_value():
    assert cr.compare("ground.params.X", ["REAL32", 2.5], ["REAL32", 2.5])
    assert not cr.compare("ground.params.X", ["INT32", 2], ["REAL32", 2.0])
    assert not cr.compare("ground.params.X", None, ["REAL32", 2.0])
    assert cr.compare("ground.params.X", None, None)


def test_other_values_exactly_and_lists_like_tuples():
    assert cr.compare("flight.modes_rtl", ["Return", "Hold"], ("Return", "Hold"))
    assert not cr.compare("flight.reposition_ack", 3, 0)


def test_rows_pair_values_and_give_reasons_for_known_differences():
    rows = {r.name: r for r in cr.rows({"ground": {"ftp_list_dir": [129, 3, 6]},
                                        "flight": {"arm_ack": 0}},
                                       {"ground": {"ftp_list_dir": [128, 3, None]},
                                        "flight": {"arm_ack": 0}})}
    assert rows["flight.arm_ack"].same and rows["flight.arm_ack"].reason == ""
    assert not rows["ground.ftp_list_dir"].same
    assert "file system" in rows["ground.ftp_list_dir"].reason
