"""The stages that fork a child (mission.core.forkcall), run forked and inline in one fresh
process, for tests that compare the two: ``python forked_stages.py STAGE SITE`` prints one JSON
line ``{"forked": digest, "inline": digest, "hows": [...]}``, the digests covering every number
the stage returns, ``hows`` saying where each ForkCall of the forked run was computed.

A test runner's process may run threads (and numpy's BLAS pool), where every ForkCall is inline
by design; this one runs none (BLAS single-threaded, as the CLI sets it).

STAGE: ``geodesic`` (``shortest_paths_3d``: the distances and every pair's path) or ``plan``
(``mission.pipeline.run.plan``: the order, path, trajectory samples and ``.plan``). SITE: a
scenario file, or ``ringed`` (a 3-D site whose planar route leaves a POI unjoined: the layered
lattice's second pass runs).
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
MISSIONS = ROOT / "missions"

HOWS: list[str] = []


def forked_stage(stage: str, site: str, timeout_s: float = 300.0) -> dict[str, Any]:
    """Run this script for ``stage`` and ``site`` in a fresh interpreter; its JSON answer."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    res = subprocess.run([sys.executable, str(Path(__file__)), stage, site], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=timeout_s)
    assert res.returncode == 0, res.stdout + res.stderr
    return json.loads(res.stdout.splitlines()[-1])


def ringed() -> Any:
    """POI A (6 m up) ringed by 3 m walls, 60 POIs in a tight cluster 25 m away: the layered
    lattice's near-only pass (limit ~18 m) leaves A unjoined, the footprints wall it in."""
    from mission.scenario.model import Scenario
    from mission.scenario.sitegen import low_box_site

    d = copy.deepcopy(low_box_site())
    ring = [[[10, 15], [20, 15], [20, 16], [10, 16]], [[10, 24], [20, 24], [20, 25], [10, 25]],
            [[10, 16], [11, 16], [11, 24], [10, 24]], [[19, 16], [20, 16], [20, 24], [19, 24]]]
    d["obstacles"] = [{"id": f"r{k}", "type": "polygon", "vertices_m": v, "height_m": 3.0}
                      for k, v in enumerate(ring)]
    d["pois"][0]["z_m"] = 6.0
    d["pois"] += [{"id": f"P{k}", "x_m": 38.0 + 1.5 * (k % 10), "y_m": 13.0 + 1.5 * (k // 10),
                   "z_m": 3.0} for k in range(60)]
    return Scenario.from_dict(d, source="ringed.json")


def geodesic(sc: Any) -> str:
    import numpy as np

    from mission.ordering.order import route_points_m
    from mission.world.geodesic3d import shortest_paths_3d

    pts = route_points_m(sc)
    paths = shortest_paths_3d(sc, pts)
    h = hashlib.sha256(np.ascontiguousarray(paths.dist_m).tobytes())
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            h.update(paths.path(i, j).tobytes())
    return h.hexdigest()


def plan(sc: Any) -> str:
    import numpy as np

    from mission.pipeline.run import plan as run_plan

    r = run_plan(sc)
    smp = r.trajectory.sample_many(np.arange(0.0, float(r.trajectory.duration_s), 0.02))
    h = hashlib.sha256(np.asarray(r.order.dist_m).tobytes())
    for part in (r.order.node_path, *r.order.legs, r.path_s_m, r.path_enu_m, smp.pos_enu_m,
                 smp.vel_enu_m_s):
        h.update(np.ascontiguousarray(part).tobytes())
    h.update(r.qgc_plan.to_json().encode())
    return h.hexdigest()


def main() -> None:
    os.environ["OPENBLAS_NUM_THREADS"] = "1"   # before numpy: no BLAS thread pool
    from mission.core import forkcall
    from mission.scenario.model import Scenario

    stage, site = sys.argv[1], sys.argv[2]
    sc = ringed() if site == "ringed" else Scenario.from_file(site)
    run = {"geodesic": geodesic, "plan": plan}[stage]
    result = forkcall.ForkCall.result

    def noted(self: forkcall.ForkCall) -> object:
        value = result(self)
        HOWS.append(self.how)
        return value

    forkcall.ForkCall.result = noted   # type: ignore[method-assign]
    forked = run(sc)
    hows = list(HOWS)
    forkcall.fork_refusal = lambda: "inline for the comparison"
    inline = run(sc)
    print(json.dumps({"forked": forked, "inline": inline, "hows": hows,
                      "inline_hows": HOWS[len(hows):]}))


if __name__ == "__main__":
    main()
