"""Benchmark of 3-D planning (issue 16): overflying low obstacles, the substation, 1000 POIs.

Three tables, every ratio against a reference measured in the same run:

1. **3-D vs unbounded**: each bench site planned as given (obstacle heights: low boxes are
   overflown when that is shorter) and with every obstacle unbounded (the same footprints as walls,
   POIs at the same heights): path lengths and their ratio (< 1: overflying paid), and the ratio
   of the ordering's tours (each on its own metric; the 3-D metric is never longer). The sites are
   the low-box site of the tests (a box across the way between two POIs), a row of low boxes
   between POI pairs (``mission.scenario.sitegen.low_box_site``, ``box_row_site``), random sites
   (``random_site(heights=True)``: walls, tall and low obstacles, POIs at 1-15 m) and hidden-style
   ones (``random_site_3d``: walls and low boxes; bench/sites3d.py flies them).
2. **Substation 3-D vs 2-D**: ``missions/substation.json`` (equipment heights) against the same
   file without any height, ``z_m`` or band (the paper's 2-D case): plan + outputs wall and CPU
   time, and their ratio (target <= 1.5).
3. **1000 POIs** (``random_site(1000, heights=True)``): plan + outputs wall and CPU time
   (target <= 90 s), CPU per stage, peak memory (the whole run's and planning's), the world
   map's cells (``PrismField``) against a voxel EDT over the band at the same step.

Usage::

    .venv/bin/python bench/plan3d.py            # all three
    .venv/bin/python bench/plan3d.py --quick    # tables 1 and 2 only

Each plan runs in a fresh process (peak memory is that plan's). Run on an idle machine.
"""

from __future__ import annotations

import argparse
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

from mission.scenario.sitegen import (  # noqa: E402  (after the path: this checkout's package)
    box_row_site,
    flat,
    low_box_site,
    random_site,
    random_site_3d,
    unbounded,
)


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
    plan_peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    c1 = time.process_time()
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
           "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
           "plan_peak_mib": plan_peak_mib, "outputs_cpu_s": time.process_time() - c1}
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
    sites = [("lowbox", low_box_site()), ("box-row", box_row_site())]
    sites += [(f"random-20 seed {s}", random_site(20, seed=s, heights=True)) for s in range(6)]
    # without POIs on top of boxes: they would sit inside their walls in the unbounded site
    sites += [(f"site3d-10 seed {s}", random_site_3d(s, 10, on_top_share=0.0)) for s in (0, 1, 2)]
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
    r = run("random-1000 3-D", random_site(1000, seed=0, heights=True), cells=True,
            outputs=True)
    print("\n3. 1000 POIs, 3-D, plan + outputs (target <= 90 s)")
    if "error" in r:
        print(f"error: {r['error']}")
        return
    print(f"wall {r['wall_s']:.1f} s, cpu {r['cpu_s']:.1f} s, peak {r['peak_mib']:.0f} MiB "
          f"(planning {r['plan_peak_mib']:.0f} MiB), verified {r['verified']}, length "
          f"{r['length_m']:.0f} m")
    print("cpu s per stage: " + ", ".join(f"{k} {v:.1f}" for k, v in r["stage_cpu_s"].items())
          + f", outputs {r['outputs_cpu_s']:.1f}")
    st = r["stage_cpu_s"]
    planning = st.get("ordering", 0.0) + st.get("smooth_path", 0.0)
    print(f"ordering + smooth path: {planning:.1f} s cpu ({planning / r['cpu_s']:.0%} of the plan)")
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
