"""Trajectory: Hermite table sampling, CSV round trip and CSV errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.errors import MissionError
from mission.timing import trajectory as trajectory_mod
from mission.timing.trajectory import (
    CSV_COLUMNS,
    Trajectory,
    TrajectoryError,
    build_table,
    csv_text,
)


def quintic_table(coef: np.ndarray, t: np.ndarray) -> Trajectory:
    """Nodes of the polynomial p(t) = sum c_i t^i (coef (6, 3)) and yaw = 0.3 t."""
    powers = np.arange(6)
    pos = (t[:, None] ** powers) @ coef
    vel = (t[:, None] ** np.clip(powers - 1, 0, None) * powers) @ coef
    acc = (t[:, None] ** np.clip(powers - 2, 0, None) * powers * (powers - 1)) @ coef
    return build_table(t, pos, vel, acc, 0.3 * t, np.full(len(t), 0.3))


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 100_000))
def test_quintic_hermite_reproduces_quintics(seed):
    rng = np.random.default_rng(seed)
    coef = rng.normal(size=(6, 3)) * [[1], [1], [0.5], [0.1], [0.02], [0.004]]
    t_nodes = np.sort(np.concatenate([[0.0, 4.0], rng.uniform(0, 4, 20)]))
    t_nodes = np.unique(t_nodes)
    tr = quintic_table(coef, t_nodes)
    t = rng.uniform(0, 4, 50)
    powers = np.arange(6)
    many = tr.sample_many(t)
    np.testing.assert_allclose(many.pos_enu_m, (t[:, None] ** powers) @ coef, atol=1e-8)
    np.testing.assert_allclose(
        many.acc_enu_m_s2, (t[:, None] ** np.clip(powers - 2, 0, None) * powers * (powers - 1))
        @ coef, atol=1e-6)
    np.testing.assert_allclose(many.yaw_enu_rad, np.angle(np.exp(1j * 0.3 * t)), atol=1e-9)
    for k in range(0, 50, 7):  # scalar sample = vectorised sample
        one = tr.sample(t[k])
        np.testing.assert_allclose(one.pos_enu_m, many.pos_enu_m[k], atol=1e-12)
        np.testing.assert_allclose(one.vel_enu_m_s, many.vel_enu_m_s[k], atol=1e-12)
        assert one.yaw_rate_enu_rad_s == pytest.approx(many.yaw_rate_enu_rad_s[k])



@settings(max_examples=20, deadline=None)
@given(st.integers(0, 100_000))
def test_positions_are_sample_manys_positions_bit_for_bit(seed):
    """``positions(t)`` is ``sample_many(t).pos_enu_m`` byte for byte: times inside, on the
    nodes, at and beyond both ends, and none."""
    rng = np.random.default_rng(seed)
    coef = rng.normal(size=(6, 3)) * [[1], [1], [0.5], [0.1], [0.02], [0.004]]
    t_nodes = np.unique(np.sort(np.concatenate([[0.0, 4.0], rng.uniform(0, 4, 20)])))
    tr = quintic_table(coef, t_nodes)
    t = np.concatenate([rng.uniform(-1, 5, 60), t_nodes, [0.0, 4.0]])
    assert tr.positions(t).tobytes() == tr.sample_many(t).pos_enu_m.tobytes()
    assert tr.positions(np.zeros(0)).shape == (0, 3)

def test_sample_clips_to_the_time_range():
    tr = quintic_table(np.eye(6, 3), np.linspace(0, 2, 11))
    assert tr.duration_s == pytest.approx(2.0)
    np.testing.assert_allclose(tr.sample(-5).pos_enu_m, tr.sample(0).pos_enu_m)
    np.testing.assert_allclose(tr.sample(9).pos_enu_m, tr.sample(2).pos_enu_m)


def test_csv_round_trip(tmp_path):
    t = np.linspace(0, 3, 301)
    tr = quintic_table(np.random.default_rng(1).normal(size=(6, 3)) * 0.1, t)
    out = tmp_path / "trajectory.csv"
    tr.to_csv(out, rate_hz=50)
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(CSV_COLUMNS)
    assert len(lines) == 1 + 151
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.csv"]  # no temp files left
    back = Trajectory.from_csv(out)
    np.testing.assert_allclose(back.t_s, np.arange(151) / 50, atol=1e-6)
    np.testing.assert_allclose(back.pos_enu_m, tr.sample_many(back.t_s).pos_enu_m, atol=2e-6)
    np.testing.assert_allclose(back.yaw_unwrapped_rad, 0.3 * back.t_s, atol=2e-6)


def test_csv_last_row_is_the_end(tmp_path):
    tr = quintic_table(np.eye(6, 3), np.linspace(0, 1.013, 11))
    tr.to_csv(tmp_path / "t.csv", rate_hz=10)
    back = Trajectory.from_csv(tmp_path / "t.csv")
    assert back.t_s[-1] == pytest.approx(1.013, abs=1e-6)


@pytest.mark.parametrize("decimals", [4, 6])
def test_csv_text_is_format_per_value_byte_for_byte(monkeypatch, decimals):
    # the values formatting meets at its edges: signed zeros, tiny values rounding to -0, ties
    # at the last place (decided by the binary value, not by the decimal one), large values
    rng = np.random.default_rng(7)
    edge = [0.0, -0.0, 1e-9, -1e-9, 0.5e-6, -0.5e-6, 2.5e-6, 1.00005, -1.00005, 0.125,
            123456.7890125, -98765.4321, 1e300, -3.4e-320, 5e-5, -5e-5]
    table = np.concatenate([rng.normal(size=(57, 4)) * [1e4, 10.0, 1.0, 1e-5],
                            np.reshape(edge, (-1, 4))])
    monkeypatch.setattr(trajectory_mod, "CSV_CHUNK_ROWS", 8)   # rows across chunk borders
    expect = "a,b,c,d\n" + "".join(",".join(f"{x:.{decimals}f}" for x in row) + "\n"
                                    for row in table)
    assert csv_text(("a", "b", "c", "d"), table, decimals) == expect
    assert csv_text(("a", "b", "c", "d"), table[:0], decimals) == "a,b,c,d\n"


@pytest.mark.parametrize("rate", [0, -1, float("nan"), "50"])
def test_to_csv_rejects_bad_rate(tmp_path, rate):
    tr = quintic_table(np.eye(6, 3), np.linspace(0, 1, 5))
    with pytest.raises(TrajectoryError, match="rate_hz"):
        tr.to_csv(tmp_path / "t.csv", rate_hz=rate)
    assert not (tmp_path / "t.csv").exists()


HEADER = ",".join(CSV_COLUMNS)
ROW0 = "0,0,0,0,0,0,0,0,0,0,0,0"
ROW1 = "0.1,1,0,0,0,0,0,0,0,0,0,0"


@pytest.mark.parametrize("text, words", [
    ("", "empty file"),
    ("t,x\n" + ROW0, "line 1: header"),
    (f"{HEADER}\n{ROW0}\n0.1,1,2\n", "line 3: 3 columns"),
    (f"{HEADER}\n{ROW0}\n0.1,1,0,0,0,0,abc,0,0,0,0,0\n", "line 3: column vz_m_s = 'abc'"),
    (f"{HEADER}\n{ROW0}\n0.1,1,0,0,0,0,0,0,0,nan,0,0\n", "line 3: column az_m_s2 = 'nan'"),
    (f"{HEADER}\n{ROW1}\n{ROW0}\n", "line 3: column t_s = 0: must be greater"),
    (f"{HEADER}\n{ROW0}\n", "at least 2 data rows"),
])
def test_from_csv_errors_name_line_and_column(tmp_path, text, words):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(TrajectoryError, match=words) as e:
        Trajectory.from_csv(f)
    assert "bad.csv" in str(e.value)
    assert isinstance(e.value, MissionError) and isinstance(e.value, ValueError)


def test_from_csv_missing_file(tmp_path):
    with pytest.raises(TrajectoryError, match="cannot read"):
        Trajectory.from_csv(tmp_path / "nope.csv")
