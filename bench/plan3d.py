"""Benchmark of 3-D planning (issue 16): overflying low obstacles, the substation, 1000 POIs.

Three tables, every ratio against a reference measured in the same run:

1. **3-D vs unbounded**: each bench site planned as given (obstacle heights: low boxes are
   overflown when that is shorter) and with every obstacle unbounded (the same footprints as walls,
   POIs at the same heights): path lengths and their ratio (< 1: overflying paid), and the ratio
   of the ordering's tours (each on its own metric; the 3-D metric is never longer). The sites are
   the low-box site of the tests (a box across the way between two POIs), a row of low boxes
   between POI pairs, and hidden-style random sites (``random_site(heights=True)``: walls, tall
   and low obstacles, POIs at 1-15 m).
2. **Substation 3-D vs 2-D**: ``missions/substation.json`` (equipment heights) against the same
   file without any height, ``z_m`` or band (the paper's 2-D case): plan + outputs wall and CPU
   time, and their ratio (target <= 1.5).
3. **1000 POIs** (``random_site(1000, heights=True)``): plan wall time (target <= 90 s), peak
   memory, the world map's cells (``PrismField``) against a voxel EDT over the band at the same
   step.

Usage::

    .venv/bin/python bench/plan3d.py            # all three
    .venv/bin/python bench/plan3d.py --quick    # tables 1 and 2 only

Each plan runs in a fresh process (peak memory is that plan's). Run on an idle machine.
"""

from __future__ import annotations

import argparse
import copy
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

LOW_BOX = {
    "name": "lowbox", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
    "bounds": {"x_min_m": 0, "x_max_m": 60, "y_min_m": 0, "y_max_m": 40},
    "altitude_m": 5.0, "min_altitude_m": 1.0, "max_altitude_m": 20.0,
    "start": {"x_m": 5.0, "y_m": 20.0}, "end": {"x_m": 55.0, "y_m": 20.0},
    "coverage_radius_m": 2.0,
    "pois": [{"id": "A", "x_m": 15.0, "y_m": 20.0, "z_m": 3.0},
             {"id": "B", "x_m": 45.0, "y_m": 20.0, "z_m": 3.0}],
    "obstacles": [{"id": "box", "type": "polygon",
                   "vertices_m": [[25, 5], [35, 5], [35, 35], [25, 35]], "height_m": 4.0}]}


def box_row() -> dict[str, Any]:
    """Four low boxes (3-5 m) across a corridor, POIs between them, a tall wall at one end."""
    d = copy.deepcopy(LOW_BOX)
    d["name"] = "box-row"
    d["bounds"] = {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 50}
    d["start"], d["end"] = {"x_m": 5.0, "y_m": 25.0}, {"x_m": 95.0, "y_m": 25.0}
    d["pois"] = [{"id": f"P{k}", "x_m": 12.0 + 20.0 * k, "y_m": 25.0, "z_m": 2.0 + k}
                 for k in range(5)]
    d["obstacles"] = [{"id": f"B{k}", "type": "polygon", "height_m": 3.0 + 0.5 * k,
                       "vertices_m": [[18 + 20 * k, 8], [26 + 20 * k, 8], [26 + 20 * k, 42],
                                      [18 + 20 * k, 42]]} for k in range(4)]
    d["obstacles"].append({"id": "W", "type": "polygon",
                           "vertices_m": [[60, 0], [62, 0], [62, 6], [60, 6]]})
    return d


def unbounded(d: dict[str, Any]) -> dict[str, Any]:
    u = copy.deepcopy(d)
    for o in u.get("obstacles", []):
        o.pop("height_m", None)
    return u


def flat(d: dict[str, Any]) -> dict[str, Any]:
    """The paper's 2-D case of a 3-D file: no heights, no z_m, no band."""
    u = unbounded(d)
    for p in u.get("pois", []):
        p.pop("z_m", None)
    u.pop("min_altitude_m", None)
    u.pop("max_altitude_m", None)
    return u


def child(payload: dict[str, Any]) -> dict[str, Any]:
    """Plan (and with ``outputs`` write) one scenario in this process; its row."""
    import mission.ordering  # noqa: F401  (imports before the clock: plan time only)
    import mission.smooth.optimize  # noqa: F401
    import mission.timing.jerk_limited  # noqa: F401
    from mission.pipeline.run import plan, write_outputs
    from mission.scenario.model import Scenario
    from mission.world.heights import band_m
    from mission.world.prismfield import PrismField

    sc = Scenario.from_dict(payload["scenario"], source=payload["label"])
    t0, c0 = time.perf_counter(), time.process_time()
    result = plan(sc)
    if payload.get("outputs"):
        with tempfile.TemporaryDirectory() as tmp:
            write_outputs(result, Path(tmp) / "out")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    row = {"label": payload["label"], "wall_s": wall, "cpu_s": cpu,
           "length_m": float(result.verification.path_length_m),
           "tour_m": float(result.order.tour_length_m),
           "stage_cpu_s": dict(result.stage_cpu_s),
           "verified": bool(result.verification.ok),
           "min_clearance_m": float(result.verification.min_clearance_m),
           "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    if payload.get("cells"):
        field = PrismField.build(sc)
        lo, hi = band_m(sc)
        ny, nx = field.maps[0].shape
        row["field_cells"] = field.cells
        row["voxel_cells"] = nx * ny * int((hi - 0.0) / field.step_m + 1)
        row["n_classes"] = len(field.maps)
    return row


def run(label: str, scenario: dict[str, Any], **extra: Any) -> dict[str, Any]:
    payload = {"label": label, "scenario": scenario, **extra}
    out = subprocess.run([sys.executable, __file__, "--child"], input=json.dumps(payload),
                         capture_output=True, text=True, cwd=ROOT, timeout=3600)
    if out.returncode != 0:
        return {"label": label, "error": out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def table_overfly() -> None:
    from mission.scenario.sitegen import random_site

    sites = [("lowbox", LOW_BOX), ("box-row", box_row())]
    sites += [(f"random-20 seed {s}", random_site(20, seed=s, heights=True)) for s in range(6)]
    print("\n1. 3-D plan vs the same site with every obstacle unbounded (path length; the "
          "ordering's tour on its metric)")
    print(f"{'site':<20} {'3-D m':>9} {'unbounded m':>12} {'ratio':>7} {'tour ratio':>11} "
          f"{'verified':>9}")
    for name, d in sites:
        a, b = run(name, d), run(name + " unbounded", unbounded(d))
        if "error" in a or "error" in b:
            print(f"{name:<20} error: {a.get('error') or b.get('error')}")
            continue
        print(f"{name:<20} {a['length_m']:>9.1f} {b['length_m']:>12.1f} "
              f"{a['length_m'] / b['length_m']:>7.3f} {a['tour_m'] / b['tour_m']:>11.3f} "
              f"{str(a['verified'] and b['verified']):>9}")


def table_substation() -> None:
    d = json.loads((ROOT / "missions" / "substation.json").read_text())
    a = run("substation 3-D", d, outputs=True)
    b = run("substation 2-D", flat(d), outputs=True)
    print("\n2. substation: plan + outputs, 3-D vs 2-D (target ratio <= 1.5)")
    print(f"{'case':<16} {'wall s':>8} {'cpu s':>8} {'length m':>9} {'verified':>9}")
    for r in (a, b):
        if "error" in r:
            print(f"{r['label']:<16} error: {r['error']}")
            return
        print(f"{r['label']:<16} {r['wall_s']:>8.2f} {r['cpu_s']:>8.2f} {r['length_m']:>9.1f} "
              f"{str(r['verified']):>9}")
    print(f"{'3-D / 2-D':<16} {a['wall_s'] / b['wall_s']:>8.2f} {a['cpu_s'] / b['cpu_s']:>8.2f}")


def table_large() -> None:
    from mission.scenario.sitegen import random_site

    r = run("random-1000 3-D", random_site(1000, seed=0, heights=True), cells=True)
    print("\n3. 1000 POIs, 3-D (target <= 90 s)")
    if "error" in r:
        print(f"error: {r['error']}")
        return
    print(f"wall {r['wall_s']:.1f} s, cpu {r['cpu_s']:.1f} s, peak {r['peak_mib']:.0f} MiB, "
          f"verified {r['verified']}, length {r['length_m']:.0f} m")
    print("cpu s per stage: " + ", ".join(f"{k} {v:.1f}" for k, v in r["stage_cpu_s"].items()))
    print(f"world map: {r['field_cells']:,} cells in {r['n_classes']} height classes; a voxel "
          f"EDT over the band at the same step: {r['voxel_cells']:,} cells "
          f"({r['voxel_cells'] / r['field_cells']:.0f} x)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--quick", action="store_true", help="tables 1 and 2 only")
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(json.loads(sys.stdin.read()))))
        return 0
    table_overfly()
    table_substation()
    if not args.quick:
        table_large()
    return 0


if __name__ == "__main__":
    sys.exit(main())
