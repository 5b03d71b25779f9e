"""VehicleParams: the paper's numbers, derived quantities, validation naming the field."""

from __future__ import annotations

import math

import pytest

from simlink.airframe.params import PAPER_QUAD, VehicleParams
from simlink.errors import ParameterError, SimlinkError


def test_paper_values_and_derived():
    p = PAPER_QUAD
    assert p.mass_kg == 0.5
    assert (p.inertia_xx_kg_m2, p.inertia_yy_kg_m2, p.inertia_zz_kg_m2) == (2.93e-3, 2.32e-3, 4e-3)
    assert p.thrust_coeff_n_rpm2 == 6.11e-8 and p.moment_coeff_n_m_rpm2 == 1.5e-9
    assert p.hover_rpm == pytest.approx(math.sqrt(0.5 * 9.81 / (4 * 6.11e-8)))
    assert p.hover_rpm == pytest.approx(4480, abs=1)
    assert 1.9 <= p.thrust_to_weight <= 2.2
    assert p.arm_length_m == pytest.approx(0.15)


@pytest.mark.parametrize(("field", "value", "expect"), [
    ("mass_kg", -1.0, "mass_kg = -1.0: must be > 0"),
    ("mass_kg", 0.0, "mass_kg"),
    ("inertia_xx_kg_m2", math.nan, "inertia_xx_kg_m2 = nan: must be finite"),
    ("thrust_coeff_n_rpm2", math.inf, "thrust_coeff_n_rpm2"),
    ("drag_xy_n_s_m", -0.1, "drag_xy_n_s_m = -0.1: must be >= 0"),
    ("motor_time_constant_s", "fast", "must be a number"),
    ("rpm_max", 1000.0, "rpm_max"),
    ("rpm_max", 4400.0, "thrust-to-weight"),
    ("rpm_min", 5000.0, "rpm_min"),
])
def test_bad_params_name_the_field(field, value, expect):
    with pytest.raises(ParameterError, match="VehicleParams") as e:
        VehicleParams(**{field: value})
    assert expect in str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, SimlinkError)


def test_frozen():
    with pytest.raises(AttributeError):
        PAPER_QUAD.mass_kg = 1.0  # type: ignore[misc]
