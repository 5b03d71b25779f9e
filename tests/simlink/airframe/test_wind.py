"""Wind: direction convention, seeded gusts with the configured statistics, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simlink.airframe.wind import WindConfig, WindModel
from simlink.errors import ParameterError


def test_from_speed_direction_is_where_it_blows_from():
    w = WindConfig.from_speed(3.0, 270.0)  # a westerly blows east
    assert np.allclose(w.mean_ned_m_s, (0.0, 3.0, 0.0), atol=1e-12)
    w = WindConfig.from_speed(2.0, 0.0)  # from the north blows south
    assert np.allclose(w.mean_ned_m_s, (-2.0, 0.0, 0.0), atol=1e-12)
    assert WindConfig.from_speed(3.0, gusts=True).gust_sigma_m_s == pytest.approx(1.0)


def test_steady_wind_is_constant():
    m = WindModel(WindConfig.from_speed(3.0), 0.002, seed=1)
    assert all(m.step()[:3] == (0.0, 3.0, 0.0) or np.allclose(m.step()[:3], (0, 3, 0))
               for _ in range(10))


def test_gusts_are_seeded_and_have_the_configured_intensity():
    cfg = WindConfig.from_speed(3.0, gusts=True)
    a = WindModel(cfg, 0.01, seed=7)
    b = WindModel(cfg, 0.01, seed=7)
    c = WindModel(cfg, 0.01, seed=8)
    xa = np.array([a.step() for _ in range(60000)])  # 600 s
    xb = np.array([b.step() for _ in range(100)])
    xc = np.array([c.step() for _ in range(100)])
    assert np.array_equal(xa[:100], xb)
    assert not np.array_equal(xb, xc)
    gust = xa[:, :3] - np.array(cfg.mean_ned_m_s)
    assert np.mean(gust[:, 0]) == pytest.approx(0.0, abs=0.2)
    assert np.std(gust[:, 0]) == pytest.approx(cfg.gust_sigma_m_s, rel=0.25)
    assert np.std(gust[:, 2]) == pytest.approx(0.5 * cfg.gust_sigma_m_s, rel=0.25)
    # correlated: neighbouring samples nearly equal (correlation time 2 s >> 0.01 s)
    assert np.corrcoef(gust[:-1, 0], gust[1:, 0])[0, 1] > 0.99
    assert np.std(xa[:, 6]) == pytest.approx(cfg.torque_sigma_n_m, rel=0.25)


@pytest.mark.parametrize(("kw", "field"), [({"mean_ned_m_s": (1, 2)}, "mean_ned_m_s"),
                                           ({"gust_sigma_m_s": -1.0}, "gust_sigma_m_s"),
                                           ({"gust_time_s": 0.0}, "gust_time_s"),
                                           ({"torque_sigma_n_m": math.nan}, "torque_sigma")])
def test_bad_wind_config(kw, field):
    with pytest.raises(ParameterError, match=field):
        WindConfig(**kw)
    with pytest.raises(ParameterError, match="speed_m_s"):
        WindConfig.from_speed(-3.0)
