"""Benchmark: the bundled scenarios flown in PX4 Mission mode on PX4 SITL (SIH, paper airframe).

For each scenario a fresh PX4 (``$PX4_SITL_DIR``, instance ``$PX4_SITL_INSTANCE`` or the first
free one) boots at the scenario's start with its camera trigger on (``TRIG_MODE`` 1), and
``mission fly SCENARIO --mode mission --connect ...`` plans, uploads (mission, fence, rally;
verified by download), arms, starts and watches the flight to the landing. Optionally the same
on simlink (``--simlink``) for a side-by-side table. Prints one row per flight: outcome, items
done, waypoints done, photos (and who reported them), POIs with a photo inside their disc,
flown time, distance to the planned path, tilt, clearance, wall time.

Usage::

    PX4_SITL_DIR=../shared/px4-sitl .venv/bin/python bench/px4_mission.py
    PX4_SITL_DIR=../shared/px4-sitl .venv/bin/python bench/px4_mission.py substation.json \\
        --speed 5 --simlink --json px4-mission.json
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission.cli.main import main as mission_main  # noqa: E402
from mission.fly.px4_sitl import PAPER_QUAD_PARAMS, SIH_NO_RANGE_FINDER, Px4Sitl  # noqa: E402
from mission.scenario.model import Scenario  # noqa: E402


def fly(scenario: Path, out: Path, *, px4: bool, speed: float, params: str | None = None,
        boot: dict[str, float] | None = None, allowance: str = "auto") -> dict[str, Any]:
    """One Mission-mode flight; the flight report plus wall time."""
    args = ["fly", str(scenario), "--mode", "mission", "--out", str(out), "--quiet",
            "--tracking-allowance-m", allowance]
    if params and px4:
        args += ["--vehicle-params", params]
    t0 = time.perf_counter()
    if px4:
        sc = Scenario.from_file(scenario)
        lat, lon, alt = (float(v) for v in sc.origin.to_geodetic([*sc.start_m, 0.0]))
        sitl = Px4Sitl.from_env(home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                                params={**PAPER_QUAD_PARAMS, **SIH_NO_RANGE_FINDER,
                                        "TRIG_MODE": 1, **(boot or {})},
                                speed_factor=speed)
        with sitl:
            rc = mission_main([*args, "--connect", sitl.api_url, "--speed", f"{speed:g}"])
    else:
        rc = mission_main([*args, "--sim", "--speed", f"{speed:g}"])
    wall = time.perf_counter() - t0
    path = out / "flight" / "flight.json"
    rep = json.loads(path.read_text()) if path.exists() else {"outcome": f"exit {rc}"}
    rep["bench_wall_s"] = round(wall, 1)
    return rep


def row(name: str, vehicle: str, rep: dict[str, Any]) -> str:
    m = rep.get("mission") or {}
    ph = m.get("photos") or {}
    tr = rep.get("tracking") or {}
    cl = rep.get("min_clearance") or {}

    def f(v: Any, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    return (f"| {name} | {vehicle} | {rep.get('outcome')} | {m.get('items_done', '-')}/"
            f"{m.get('items', '-')} | {m.get('waypoints_done', '-')}/{m.get('waypoints', '-')} | "
            f"{ph.get('count', rep.get('photos', '-'))} ({ph.get('source', '-')}) | "
            f"{ph.get('pois_photographed', '-')}/{ph.get('pois', '-')} | "
            f"{f(rep.get('flown_duration_s'), '.1f')} | {f(tr.get('rmse_m'), '.2f')} / "
            f"{f(tr.get('max_m'), '.2f')} | {f(rep.get('max_tilt_deg'), '.1f')} | "
            f"{f(cl.get('distance_m'), '.2f')} | {rep.get('bench_wall_s')} |")


def _plan_poi_legs_for(rate_deg_s: float | None, approach_m: float | None) -> None:
    """Make the pipeline's .plan export use this POI bearing rate and slow-leg length (the
    experiment knobs; None keeps the default)."""
    from mission.export import planbuild

    build = planbuild.build_plan

    def patched(scenario: Any, path_xy_m: Any, trajectory: Any = None, *,
                options: Any = None) -> Any:
        opts = options or planbuild.PlanOptions()
        if rate_deg_s:
            opts = replace(opts, poi_yaw_rate_rad_s=math.radians(rate_deg_s))
        if approach_m is not None:
            opts = replace(opts, approach_m=approach_m)
        return build(scenario, path_xy_m, trajectory, options=opts)

    planbuild.build_plan = patched


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["small.json", "substation.json"])
    ap.add_argument("--speed", type=float, default=5.0, help="PX4_SIM_SPEED_FACTOR (default 5)")
    ap.add_argument("--simlink", action="store_true", help="also fly each on simlink")
    ap.add_argument("--json", metavar="FILE", help="write every flight report here")
    ap.add_argument("--keep", metavar="DIR", help="keep each flight's output in DIR/NAME-VEHICLE")
    ap.add_argument("--allowance", default="auto", metavar="M",
                    help="mission fly --tracking-allowance-m (default auto: PX4's measured one "
                         "on PX4, 0 on simlink)")
    ap.add_argument("--poi-yaw-rate-deg", type=float, default=None,
                    help="experiment: plan the legs into POI waypoints for this bearing rate "
                         "(mission.export.planbuild PlanOptions.poi_yaw_rate_rad_s; "
                         "default 22.5 deg/s)")
    ap.add_argument("--approach-m", type=float, default=None,
                    help="experiment: length of the slow leg into a POI's waypoint "
                         "(PlanOptions.approach_m; default "
                         "mission.export.waypoints.APPROACH_M = 3)")
    ap.add_argument("--repeat", type=int, default=1, help="fly each scenario this many times")
    ap.add_argument("--vehicle-params", metavar="FILE",
                    help="upload this PX4 profile before arming (mission fly --vehicle-params)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an extra PX4 parameter at boot")
    args = ap.parse_args(argv)
    print("| scenario | vehicle | outcome | items done | waypoints | photos (reported by) | "
          "POIs photographed | flown s | path distance RMSE / max m | max tilt deg | "
          "min clearance m | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    if args.poi_yaw_rate_deg or args.approach_m is not None:
        _plan_poi_legs_for(args.poi_yaw_rate_deg, args.approach_m)
    reports = {}
    boot = {k.strip(): float(v) for k, v in (kv.split("=", 1) for kv in args.set)}
    for name in args.scenarios:
        path = Path(name) if Path(name).exists() else ROOT / "missions" / name
        runs = [("px4", n) for n in range(args.repeat)] + ([("simlink", 0)] if args.simlink
                                                           else [])
        for vehicle, n in runs:
            tag = f"{path.stem}-{vehicle}" + (f"-{n + 1}" if args.repeat > 1 else "")
            with tempfile.TemporaryDirectory() as d, contextlib.redirect_stderr(io.StringIO()):
                out = Path(args.keep) / tag if args.keep else Path(d) / "o"
                rep = fly(path, out, px4=vehicle == "px4", speed=args.speed,
                          params=args.vehicle_params, boot=boot, allowance=args.allowance)
            reports[tag] = rep
            print(row(path.stem, "PX4 SITL (SIH)" if vehicle == "px4" else "simlink", rep),
                  flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(reports, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
