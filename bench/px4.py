"""The same OFFBOARD flight on simlink and on the real PX4 (SITL, SIH physics): side by side.

For each scenario (default: small and substation) the plan is made once, then flown
(1) on simlink in lockstep (``mission fly --sim``'s path) and (2) on a fresh PX4 SITL started at
the scenario's start with the paper airframe (``PAPER_QUAD_PARAMS``) at ``--speed`` x real time,
through the path ``mission fly --connect`` takes (the vehicle's clock, drag feed-forward, the
vehicle profile ``--vehicle-params``). Each flight's report (mission.fly.flyreport) gives: outcome,
tracking RMSE / max against the plan at the same vehicle time, the lag that would minimise the
RMSE, max tilt, flown duration, min clearance as flown, POIs covered, landing distance to the end.
``--write-docs`` puts the table into docs/px4.md between its ``bench:px4`` markers.

Usage (PX4_SITL_DIR points at a PX4 SITL folder with run-sih)::

    PX4_SITL_DIR=../shared/px4-sitl python bench/px4.py
    python bench/px4.py --scenarios small --variants stock,profile --repeat 2
    python bench/px4.py --set MPC_XY_P=1.5 --set MPC_XY_VEL_P_ACC=3 --lead-s 0.05

Variants: ``stock`` (PX4's default gains, no drag feed-forward), ``drag`` (+ drag feed-forward),
``profile`` (+ the shipped profile vehicles/px4-sih-paper-quad.params), and any ``--set``.
Both vehicles fly one plan, made as ``mission fly --connect`` makes it (``--allowance`` 0.5 m,
``--tilt-allowance`` 3 deg; ``--max-tilt-deg`` replaces the latter). Experiments (docs/px4.md,
none helped): ``--swing K_LAT,K_ALONG`` (mission.fly.swingcomp), ``--fixed-yaw``, ``--lead-s``,
``--acc-lead-s``.
Numbers depend on the machine's load (PX4 runs faster than real time; a starved client streams
late): the table prints the achieved setpoint rate with each row.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission.fly.flyreport import build_report  # noqa: E402
from mission.fly.offboard import FlyConfig, OffboardFlight  # noqa: E402
from mission.fly.px4_sitl import PAPER_QUAD_PARAMS, SIH_NO_RANGE_FINDER, Px4Sitl  # noqa: E402
from mission.fly.session import (  # noqa: E402
    PX4_TILT_ALLOWANCE_DEG,
    PX4_TRACKING_ALLOWANCE_M,
    observe_vehicle,
    with_allowance,
    with_tilt_allowance,
)
from mission.fly.vehicle import VehicleLink, open_connection  # noqa: E402
from mission.fly.vehicleparams import read_params  # noqa: E402
from mission.mavlink.flightclock import VehicleClock  # noqa: E402
from mission.pipeline.run import plan  # noqa: E402
from mission.scenario.model import Scenario  # noqa: E402
from simlink.harness.inprocess import SimVehicle  # noqa: E402

log = logging.getLogger("bench.px4")
PROFILE = ROOT / "vehicles" / "px4-sih-paper-quad.params"
DOC = ROOT / "docs" / "px4.md"


def _home(sc: Scenario) -> tuple[float, float, float]:
    lat, lon, _ = sc.origin.to_geodetic([sc.start_m[0], sc.start_m[1]])
    return float(lat), float(lon), sc.origin.alt_amsl_m


def fly_sim(sc: Scenario, traj: Any) -> dict[str, Any]:
    """simlink in lockstep, as ``mission fly --sim`` (no drag feed-forward: simlink adds it)."""
    sim = SimVehicle(sc, None)
    conn = open_connection(sim.url)
    try:
        link = VehicleLink(conn, clock=sim.clock)
        rec = OffboardFlight(link, sc, traj, sim.clock, FlyConfig()).run()
        return build_report(rec, sc, traj, sim_facts=sim.facts())
    finally:
        conn.close()
        sim.close()


def fly_px4(sc: Scenario, traj: Any, *, speed: float, drag_ff: bool, params_file: Path | None,
            boot_params: dict[str, float], lead_s: float, acc_lead_s: float = 0.0,
            swing_s2: tuple[float, float] = (0.0, 0.0), fixed_yaw: bool = False
            ) -> dict[str, Any]:
    """A fresh PX4 SITL at the start; fly as ``mission fly --connect`` does."""
    params = {**PAPER_QUAD_PARAMS, **SIH_NO_RANGE_FINDER}
    params.update(boot_params)
    with Px4Sitl.from_env(home_lat_deg=_home(sc)[0], home_lon_deg=_home(sc)[1],
                          home_alt_m=_home(sc)[2], params=params, speed_factor=speed) as sitl:
        clock = VehicleClock(speed)
        conn = open_connection(sitl.api_url)
        try:
            link = VehicleLink(conn, clock=clock)
            cfg = FlyConfig(drag_ff_1_s=sc.vehicle.drag_per_mass_1_s if drag_ff else 0.0,
                            trim_streams=speed > 1.0, lead_s=lead_s, acc_lead_s=acc_lead_s,
                            swing_comp_s2=swing_s2)
            fl = OffboardFlight(link, sc, _FixedYaw(traj) if fixed_yaw else traj, clock, cfg)
            if params_file is not None:
                fl.vehicle_params = read_params(params_file)
            t = time.perf_counter()
            rec = fl.run()
            rep = build_report(rec, sc, traj, sim_facts=observe_vehicle(link, clock, rec, cfg),
                               wall_time_s=time.perf_counter() - t)
            rep["vehicle_speed_x"] = round(clock.rate, 2)
            return rep
        finally:
            conn.close()


class _FixedYaw:
    """The plan with its heading held at the start's (experiment: how much of the tracking
    error do the plan's yaw turns cost on PX4?). Everything else is the plan's."""

    def __init__(self, traj: Any):
        self._traj = traj
        self._yaw = float(traj.sample(0.0).yaw_enu_rad)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._traj, name)

    def sample(self, t_s: float) -> Any:
        return replace(self._traj.sample(t_s), yaw_enu_rad=self._yaw, yaw_rate_enu_rad_s=0.0)


def row(name: str, vehicle: str, rep: dict[str, Any], safety_m: float) -> str:
    tr, cl, cov = rep["tracking"], rep["min_clearance"], rep["coverage"]
    land = rep.get("landing", {})
    sp = rep.get("setpoints", {})

    def f(x: Any, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    return (f"| {name} | {vehicle} | {rep['outcome']} | {f(tr.get('rmse_m'), '.3f')} | "
            f"{f(tr.get('max_m'), '.3f')} | {f(tr.get('lag_s'), '.2f')} / "
            f"{f(tr.get('rmse_at_lag_m'), '.3f')} | {f(rep['max_tilt_deg'], '.1f')} | "
            f"{rep['flown_duration_s']:.1f} + {f(rep.get('takeoff_wait_s'), '.1f')} | "
            f"{f(cl.get('distance_m'), '.2f')} (>= {safety_m - 0.3:.1f}) | "
            f"{cov['covered']}/{cov['total']} | {f(land.get('distance_to_end_m'), '.2f')} | "
            f"{f(sp.get('achieved_rate_hz'), '.0f')} |")


HEADER = ("| scenario | vehicle | outcome | RMSE m | max m | lag s / RMSE at lag | max tilt deg | "
          "flown s + takeoff wait | min clearance m | POIs | landed from end m | setpoints Hz |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="small,substation")
    ap.add_argument("--variants", default="stock,drag,profile",
                    help="comma list of stock, drag, profile (see the module docstring)")
    ap.add_argument("--speed", type=float, default=5.0, help="PX4_SIM_SPEED_FACTOR")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an extra PX4 parameter at boot (a variant of its own: 'set')")
    ap.add_argument("--lead-s", type=float, default=0.0)
    ap.add_argument("--allowance", type=float, default=PX4_TRACKING_ALLOWANCE_M, metavar="M",
                    help="plan with safety distance + M, both vehicles (default: what "
                         "mission fly --connect plans with, --tracking-allowance-m auto)")
    ap.add_argument("--max-tilt-deg", type=float, default=None,
                    help="plan with this vehicle.max_tilt_deg instead of the scenario's "
                         "(replaces --tilt-allowance)")
    ap.add_argument("--tilt-allowance", type=float, default=PX4_TILT_ALLOWANCE_DEG,
                    metavar="DEG", help="plan with vehicle.max_tilt_deg - DEG, both vehicles "
                    "(default: what mission fly --connect plans with, --tilt-allowance-deg auto)")
    ap.add_argument("--acc-lead-s", type=float, default=0.0)
    ap.add_argument("--swing", default="0,0", metavar="K_LAT,K_ALONG",
                    help="swing pre-compensation gains [s^2] (mission.fly.swingcomp)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--fixed-yaw", action="store_true",
                    help="experiment: stream the start's heading throughout (the plan's yaw "
                         "turns left out)")
    ap.add_argument("--no-sim", action="store_true", help="skip the simlink rows")
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--write-docs", action="store_true", help=f"write the table into {DOC}")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if not os.environ.get("PX4_SITL_DIR"):
        print("set PX4_SITL_DIR to a PX4 SITL folder with run-sih", file=sys.stderr)
        return 2
    boot = {}
    for kv in args.set:
        k, v = kv.split("=", 1)
        boot[k.strip()] = float(v)
    swing = tuple(float(k) for k in args.swing.split(","))
    variants = [v for v in args.variants.split(",") if v]
    if boot:
        variants.append("set")
    lines, results = [HEADER], []
    for name in args.scenarios.split(","):
        sc = Scenario.from_file(ROOT / "missions" / f"{name}.json")
        planned = with_allowance(sc, args.allowance)
        if not args.max_tilt_deg:
            planned = with_tilt_allowance(planned, args.tilt_allowance)
        else:
            planned = replace(planned, vehicle=replace(planned.vehicle,
                                                       max_tilt_deg=args.max_tilt_deg))
        traj = plan(planned).trajectory
        safety = sc.vehicle.safety_distance_m
        runs: list[tuple[str, dict[str, Any]]] = []
        if not args.no_sim:
            runs.append(("simlink (lockstep)", fly_sim(sc, traj)))
        for var in variants:
            for _ in range(args.repeat):
                rep = fly_px4(sc, traj, speed=args.speed, drag_ff=var != "stock",
                              params_file=PROFILE if var == "profile" else None,
                              boot_params=boot if var == "set" else {}, lead_s=args.lead_s,
                              acc_lead_s=args.acc_lead_s, swing_s2=swing,
                              fixed_yaw=args.fixed_yaw)
                label = {"stock": "PX4 stock gains", "drag": "PX4 + drag ff",
                         "profile": "PX4 + drag ff + profile",
                         "set": "PX4 + drag ff + " + " ".join(args.set)}[var]
                if any(swing):
                    label += f" + swing {args.swing}"
                if args.fixed_yaw:
                    label += " + fixed yaw"
                runs.append((f"{label} (x{rep['vehicle_speed_x']:g})", rep))
        for vehicle, rep in runs:
            lines.append(row(name, vehicle, rep, safety))
            print(lines[-1], flush=True)
            if rep["outcome"] != "completed":
                print(f"    {rep['outcome']}: {rep['reason']}", file=sys.stderr, flush=True)
            results.append({"scenario": name, "vehicle": vehicle, "report": rep})
    table = "\n".join(lines)
    print("\n" + table)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    if args.write_docs:
        text = DOC.read_text()
        new = re.sub(r"(<!-- bench:px4 -->\n).*?(\n<!-- /bench:px4 -->)",
                     lambda m: m.group(1) + table + m.group(2), text, flags=re.S)
        DOC.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
