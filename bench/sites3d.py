"""Benchmark of hidden-style 3-D sites (issue 16): planned, verified in 3-D, flown on simlink.

Sites: the low-box and box-row sites (``mission.scenario.sitegen.low_box_site``,
``box_row_site``: low boxes across the way, where overflying is shorter) and hidden-style random
sites (``random_site_3d``, seeds 0..N-1: walls unbounded or above the band, low boxes 1-6 m, POIs
from 1 to 15 m, some on top of a box). Per site it prints

- the plan as verified against the exact prisms: least clearance (safety distance 1 m), the
  least coverage margin (radius less the closest approach, over the POI spheres), the band the
  path kept (lowest and highest z) against ``[min_altitude_m, max_altitude_m]``;
- the flight in process (``simlink.vehicle.flight.fly_trajectory``, the machinery of ``simlink
  fly-trajectory``), judged by ``mission fly``'s own judges: least clearance as flown, POIs
  covered as flown (spheres), lowest and highest z on the path leg, max tilt, max tracking error,
  against the tracking tolerance the plan promises (``mission.timing.tracking_error``);
  with ``--mavlink`` also ``mission fly --sim`` (the 50 Hz offboard stream over MAVLink);
- the 3-D path length over the walls path length (``sitegen.unbounded``: the same site with every
  height removed; < 1: overflying the low boxes paid). A POI on top of a box would sit inside its
  wall, so this ratio is measured on the site without those POIs (``on_top_share=0``: the same
  site otherwise), planned both ways.

and the medians over the random sites.

Usage::

    .venv/bin/python bench/sites3d.py                   # 10 random sites of 10 POIs
    .venv/bin/python bench/sites3d.py --sites 4 --pois 8 --mavlink

CPU seconds are this process's (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission.fly.flyreport import _coverage, flown_clearance  # noqa: E402
from mission.pipeline.run import plan  # noqa: E402
from mission.scenario.model import Scenario  # noqa: E402
from mission.scenario.sitegen import (  # noqa: E402
    box_row_site,
    low_box_site,
    random_site_3d,
    unbounded,
)
from mission.timing.tracking_error import tracking_tolerance_m  # noqa: E402
from simlink.vehicle.flight import fly_trajectory  # noqa: E402
from simlink.vehicle.sim import Simulation  # noqa: E402


def _length_m(site: dict[str, Any]) -> float:
    r = plan(Scenario.from_dict(site))
    r.verification.raise_if_failed()
    return float(r.verification.path_length_m)


def measure(name: str, site: dict[str, Any], beside_only: dict[str, Any], *, mavlink: bool,
            workdir: Path) -> dict[str, Any]:
    sc = Scenario.from_dict(site, source=f"{name}.json")
    c0 = time.process_time()
    res = plan(sc)
    cpu = time.process_time() - c0
    v = res.verification
    tol = tracking_tolerance_m(sc.vehicle)
    margin = min(p.radius_m - v.coverage[p.id][0] for p in sc.pois)
    r = fly_trajectory(Simulation.from_scenario(sc), res.trajectory)
    pos = r.log.pos_enu_m
    names, ends = res.trajectory.phase_names, res.trajectory.phase_end_s
    leg = (r.log.t_s >= ends[names.index("takeoff")]) & (r.log.t_s <= ends[names.index("path")])
    cov = _coverage(sc, pos)
    row: dict[str, Any] = {
        "site": name, "pois": len(sc.pois), "plan_cpu_s": round(cpu, 2), "verified": v.ok,
        "clearance_m": round(v.min_clearance_m, 3), "coverage_margin_m": round(margin, 3),
        "band_m": [sc.min_altitude_m, sc.max_altitude_m],
        "path_z_m": [round(x, 2) for x in v.altitude_range_m],
        "tolerance_m": round(tol, 3), "outcome": r.outcome.name,
        "flown_clearance_m": flown_clearance(sc, pos)["distance_m"],
        "flown_covered": f"{cov['covered']}/{cov['total']}",
        "flown_all_covered": cov["all_covered"],
        "flown_z_m": [round(float(pos[leg, 2].min()), 2), round(float(pos[leg, 2].max()), 2)],
        "flown_tilt_deg": round(r.max_tilt_deg, 2), "flown_max_err_m": round(r.pos_max_err_m, 3),
    }
    if mavlink:
        from mission.cli.main import main as mission_main

        src = workdir / f"{name}.json"
        src.write_text(json.dumps(site), encoding="utf-8")
        rc = mission_main(["fly", str(src), "--sim", "--out", str(workdir / name), "--quiet"])
        fl = json.loads((workdir / name / "flight" / "flight.json").read_text())
        row["mavlink"] = {"rc": rc, "outcome": fl["outcome"],
                          "clearance_m": fl["min_clearance"]["distance_m"],
                          "covered": f"{fl['coverage']['covered']}/{fl['coverage']['total']}",
                          "tilt_deg": fl["max_tilt_deg"], "max_err_m": fl["tracking"]["max_m"]}
    a, b = _length_m(beside_only), _length_m(unbounded(beside_only))
    row.update({"length_3d_m": round(a, 1), "length_walls_m": round(b, 1),
                "ratio": round(a / b, 3)})
    return row


def _line(r: dict[str, Any]) -> str:
    ok = (r["verified"] and r["outcome"] == "COMPLETED" and r["flown_all_covered"]
          and r["flown_clearance_m"] >= 1.0 - r["tolerance_m"])
    s = (f"{r['site']:<14} {r['pois']:>4} {str(r['verified']):>5} {r['clearance_m']:>6.3f} "
         f"{r['coverage_margin_m']:>6.3f} {r['path_z_m'][0]:>5.2f}-{r['path_z_m'][1]:<5.2f} "
         f"{r['flown_clearance_m']:>6.3f} {r['flown_covered']:>6} "
         f"{r['flown_z_m'][0]:>5.2f}-{r['flown_z_m'][1]:<5.2f} {r['flown_tilt_deg']:>5.2f} "
         f"{r['flown_max_err_m']:>6.3f} {r['length_3d_m']:>7.1f} {r['length_walls_m']:>7.1f} "
         f"{r['ratio']:>6.3f} {'ok' if ok else 'FAIL'}")
    if "mavlink" in r:
        m = r["mavlink"]
        s += (f"\n{'  over MAVLink':<14} rc {m['rc']} {m['outcome']}: clearance "
              f"{m['clearance_m']:.3f}, covered {m['covered']}, tilt {m['tilt_deg']:.2f}, "
              f"max err {m['max_err_m']:.3f}")
    return s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sites", type=int, default=10, help="random sites (seeds 0..)")
    ap.add_argument("--pois", type=int, default=10, help="POIs beside the obstacles per site")
    ap.add_argument("--mavlink", action="store_true", help="also mission fly --sim each site")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    import logging

    logging.disable(logging.INFO)
    sites = [("lowbox", low_box_site(), low_box_site()),
             ("box-row", box_row_site(), box_row_site())]
    sites += [(f"site3d-{s}", random_site_3d(s, args.pois),
               random_site_3d(s, args.pois, on_top_share=0.0)) for s in range(args.sites)]
    print(f"{'site':<14} {'pois':>4} {'ver':>5} {'clr m':>6} {'cov m':>6} {'path z m':>11} "
          f"{'f clr':>6} {'f cov':>6} {'flown z m':>11} {'tilt':>5} {'err m':>6} "
          f"{'3-D m':>7} {'walls m':>7} {'ratio':>6}")
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for name, site, beside in sites:
            r = measure(name, site, beside, mavlink=args.mavlink, workdir=Path(d))
            rows.append(r)
            print(_line(r), flush=True)
    rnd = [r for r in rows if r["site"].startswith("site3d")]
    if rnd:
        def med(k: str) -> float:
            return float(np.median([r[k] for r in rnd]))
        print(f"median over {len(rnd)} random sites: clearance {med('clearance_m'):.3f} m, "
              f"coverage margin {med('coverage_margin_m'):.3f} m, flown clearance "
              f"{med('flown_clearance_m'):.3f} m, tilt {med('flown_tilt_deg'):.2f} deg, max err "
              f"{med('flown_max_err_m'):.3f} m (tolerance {rnd[0]['tolerance_m']:.3f}), "
              f"3-D / walls {med('ratio'):.3f} (min {min(r['ratio'] for r in rnd):.3f}, "
              f"max {max(r['ratio'] for r in rnd):.3f})")
        mv = [r["mavlink"] for r in rnd if "mavlink" in r]
        if mv:
            print(f"over MAVLink: {sum(m['rc'] == 0 for m in mv)}/{len(mv)} completed, median "
                  f"clearance {np.median([m['clearance_m'] for m in mv]):.3f} m, tilt "
                  f"{np.median([m['tilt_deg'] for m in mv]):.2f} deg (max "
                  f"{max(m['tilt_deg'] for m in mv):.2f}), max err "
                  f"{np.median([m['max_err_m'] for m in mv]):.3f} m (max "
                  f"{max(m['max_err_m'] for m in mv):.3f})")
    fails = [r["site"] for r in rows if not (r["verified"] and r["outcome"] == "COMPLETED"
                                             and r["flown_all_covered"])]
    print(f"{len(rows)} sites, failures: {fails or 'none'}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
