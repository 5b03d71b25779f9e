"""Vehicle profiles in QGroundControl's .params format: parsed, validated, encoded as PX4 does."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from mission.fly.vehicleparams import Param, ParamsFileError, read_params

ROOT = Path(__file__).resolve().parents[3]


def test_the_shipped_px4_profile_parses():
    params = read_params(ROOT / "vehicles" / "px4-sih-paper-quad.params")
    names = {p.name for p in params}
    assert {"MPC_XY_VEL_P_ACC", "MPC_XY_VEL_I_ACC"} <= names
    assert all(p.ptype == 9 and p.value > 0 for p in params)


@pytest.mark.parametrize("line, needle", [
    ("1 1 MPC_XY_P", "expected 5 fields"),
    ("1 1 mpc_xy_p 1.0 9", "parameter name 'mpc_xy_p'"),
    ("1 1 MPC_XY_P abc 9", "MPC_XY_P value = 'abc'"),
    ("1 1 MPC_XY_P nan 9", "MPC_XY_P value = 'nan': not a number of type 9"),
    # found by a hostile-input sweep: Python's float() reads these, QGroundControl does not
    ("1 1 MPC_XY_P 1_000 9", "MPC_XY_P value = '1_000': not a number"),
    ("1 1 MPC_XY_P inf 9", "MPC_XY_P value = 'inf': not a number"),
    ("1 1 MPC_XY_P 1e39 9", "MPC_XY_P value = '1e39': beyond float32 range"),
    # an INT32 beyond int32 failed the upload with struct.error after connecting (exit 70)
    ("1 1 COM_ARM_WO_GPS 2147483648 6", "outside type 6's range [-2147483648, 2147483647]"),
    ("1 1 SYS_AUTOSTART 70000 3", "outside type 3's range [0, 65535]"),
    ("1 1 SYS_AUTOSTART 7 8", "a 64-bit parameter does not fit"),
    ("nan 1 MPC_XY_P 1.0 9", "vehicle id = 'nan': expected an integer in [0, 255]"),
    ("1 0x10 MPC_XY_P 1.0 9", "component id = '0x10'"),
    ("1 1 MPC_XY_P 1.0 12", "MPC_XY_P type = 12"),
    ("1 1 COM_OBL_RC_ACT 1.5 6", "COM_OBL_RC_ACT value = '1.5'"),
])
def test_a_bad_line_names_file_line_and_value(tmp_path, line, needle):
    f = tmp_path / "bad.params"
    f.write_text("# comment\n\n" + line + "\n")
    with pytest.raises(ParamsFileError) as e:
        read_params(f)
    assert needle in str(e.value) and f"{f}:3" in str(e.value)


def test_integers_go_bytewise_and_floats_as_floats():
    i = Param("COM_OBL_RC_ACT", 5, 6)
    assert struct.pack("<f", i.wire_value()) == struct.pack("<i", 5)
    assert i.matches(i.wire_value()) and not i.matches(5.0)
    f = Param("MPC_XY_P", 1.25, 9)
    assert f.wire_value() == 1.25 and f.matches(1.2500001) and not f.matches(1.3)
    u = Param("SOME_UINT32", 2**32 - 1, 5)  # unsigned: all four bytes, not a struct.error
    assert struct.pack("<f", u.wire_value()) == b"\xff\xff\xff\xff"
    assert u.decode(u.wire_value()) == 2**32 - 1 and u.matches(u.wire_value())


def test_mission_fly_rejects_a_bad_profile_before_planning(tmp_path, capsys):
    from mission.cli.main import main

    bad = tmp_path / "p.params"
    bad.write_text("1 1 MPC_XY_P\n")
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / "small.json"), "--sim", "--out", str(out),
               "--vehicle-params", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2 and "expected 5 fields" in err and "Traceback" not in err
    assert not out.exists()
