"""mission.params: the fence ceiling is the band's top above home, the return height clears the
site below it, and the file is QGroundControl's format (tab-separated, read back the same)."""

from __future__ import annotations

import numpy as np
from sites3d import low_box

from mission.export.paramsfile import INT32, REAL32, Param, params_text, read_params
from mission.export.siteparams import site_params

ACROSS = np.column_stack([np.linspace(5.0, 55.0, 501), np.full(501, 20.0), np.full(501, 5.0)])


def test_ceiling_is_the_band_top_and_return_clears_the_box_below_it():
    sc = low_box(4.0)  # band 1-20 m
    site = site_params(sc, ACROSS)
    got = {p.name: p for p in site.params()}
    assert got["GF_MAX_VER_DIST"].value == sc.max_altitude_m == 20.0
    assert got["RTL_RETURN_ALT"].value == 4.0 + sc.vehicle.safety_distance_m + 1.0
    assert got["RTL_RETURN_ALT"].value < got["GF_MAX_VER_DIST"].value
    assert all(p.ptype == REAL32 for p in got.values())  # PX4's types: QGC skips a mismatch
    assert site.path_top_m == 5.0 and site.notes() == []


def test_a_path_close_under_the_ceiling_and_an_unsafe_return_are_said(tmp_path):
    high = ACROSS.copy()
    high[250, 2] = 19.5
    site = site_params(low_box(None), high)
    notes = " ".join(site.notes())
    assert "0.50 m under the fence ceiling" in notes and "not safe" in notes
    f = tmp_path / "mission.params"
    f.write_text(site.file_text("lowbox"))
    assert "WARNING: PX4's Return is not safe" in f.read_text()


def test_the_file_is_tab_separated_and_reads_back(tmp_path):
    params = [Param("GF_MAX_VER_DIST", 30.0, REAL32), Param("RTL_RETURN_ALT", 16.1, REAL32),
              Param("GF_ACTION", 2, INT32)]
    text = params_text(params, ["a comment"], vehicle_id=2)
    rows = [ln.split("\t") for ln in text.splitlines() if not ln.startswith("#")]
    assert rows == [["2", "1", "GF_MAX_VER_DIST", "30.0", "9"],
                    ["2", "1", "RTL_RETURN_ALT", "16.1", "9"], ["2", "1", "GF_ACTION", "2", "6"]]
    assert text.startswith("# a comment\n")
    f = tmp_path / "x.params"
    f.write_text(text)
    assert read_params(f) == params


def test_a_path_at_the_ceiling_is_said_to_be_refused_by_px4():
    flat = ACROSS.copy()
    flat[:, 2] = 20.0  # the band's top of the low-box site
    notes = " ".join(site_params(low_box(4.0), flat).notes())
    assert "refuses to start a mission" in notes and "max_altitude_m" in notes


def test_the_plans_params_file_is_for_the_scenarios_vehicle(tmp_path, missions_dir):
    """QGroundControl loads a .params file into the vehicle its Vehicle-Id column names only:
    `mission plan` writes the scenario's vehicle.mav_sys_id (default 1, PX4's default)."""
    import json

    from mission.cli.main import main

    doc = json.loads((missions_dir / "small.json").read_text())
    for sys_id, vehicle in ((1, {}), (3, {"mav_sys_id": 3})):
        doc["vehicle"] = {**doc.get("vehicle", {}), **vehicle}
        scen = tmp_path / f"s{sys_id}.json"
        scen.write_text(json.dumps(doc))
        out = tmp_path / f"out{sys_id}"
        assert main(["plan", str(scen), "--out", str(out), "--quiet", "--no-figures"]) == 0
        text = (out / "mission.params").read_text()
        rows = [ln.split("\t") for ln in text.splitlines() if not ln.startswith("#")]
        assert rows and all(r[0] == str(sys_id) and r[1] == "1" for r in rows)
        assert f"the Vehicle-Id column, {sys_id}, must be the vehicle's MAV_SYS_ID" in text
        assert {p.name for p in read_params(out / "mission.params")} == {"GF_MAX_VER_DIST",
                                                                         "RTL_RETURN_ALT"}
