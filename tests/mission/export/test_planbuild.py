"""build_plan / export_plan with the waypoints thinned ahead (``route=``, what the pipeline
computes in a forked child during the timing stage) and without."""

from __future__ import annotations

import numpy as np
from qgc_paths import bundled

from mission.core.forkcall import ForkCall
from mission.export.planbuild import PlanOptions, build_plan, export_plan
from mission.export.waypoints import thin_path


def test_a_route_thinned_ahead_gives_the_same_plan() -> None:
    sc, xy = bundled("substation.json")
    ahead = ForkCall(thin_path, sc, xy).result()   # forked where it can be, else inline
    assert build_plan(sc, xy, route=ahead).to_json() == build_plan(sc, xy).to_json()


def test_the_route_passed_is_the_route_used() -> None:
    sc, xy = bundled("small.json")
    other = thin_path(sc, xy, approach_m=0.0)
    ex = export_plan(sc, xy, route=other)
    assert ex.route is other
    default = export_plan(sc, xy)
    assert len(default.route.waypoints) != len(other.waypoints)
    assert ex.plan.to_json() == export_plan(sc, xy, options=PlanOptions(approach_m=0.0)
                                            ).plan.to_json()
    assert np.array_equal(default.route.xy_m, thin_path(sc, xy).xy_m)
