"""Benchmark of simlink's vehicle: simulation speed and trajectory tracking.

1. Speed: physics steps per second against the physics step rate (250 / 500 / 1000 / 2000 Hz),
   with the controller at 250 Hz (the whole vehicle, as ``fly_trajectory`` runs it) and the
   physics alone (disarmed free flight), and the resulting multiple of real time, by wall clock
   and by the process's CPU time (what an idle machine would give when others load this one).
2. Tracking: ``fly_trajectory`` on a trajectory (default: the substation scenario's, planned with
   ``mission.pipeline.run`` or read from ``--trajectory``) in still air and in a 3 m/s wind with
   gusts (several seeds), and in still air with the paper's drag-free model: outcome, position
   RMSE / max error, max tilt, how much more it tilted than the plan asked for nearby, landing
   error, speed.

Usage::

    .venv/bin/python bench/sim.py
    .venv/bin/python bench/sim.py --trajectory out/substation/trajectory.csv
    .venv/bin/python bench/sim.py --json sim-bench.json

Run on an idle machine: the speed numbers are wall-clock.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission.scenario.model import Scenario  # noqa: E402
from mission.timing.trajectory import Trajectory  # noqa: E402
from simlink.airframe.dynamics import VehicleState  # noqa: E402
from simlink.airframe.params import PAPER_QUAD  # noqa: E402
from simlink.airframe.wind import WindConfig  # noqa: E402
from simlink.control import DEFAULT_GAINS, Setpoint  # noqa: E402
from simlink.vehicle.flight import fly_trajectory, tilt_over_plan_deg  # noqa: E402
from simlink.vehicle.sim import Simulation  # noqa: E402
from simlink.vehicle.trajectories import takeoff_circle_land  # noqa: E402

RATES_HZ = (250, 500, 1000, 2000)
SIM_S = 20.0


def speed(physics_hz: float, controlled: bool) -> dict[str, float]:
    """Steps per second flying a figure of position setpoints (or falling, disarmed)."""
    h = PAPER_QUAD.hover_rpm
    sim = Simulation(initial_state=VehicleState((0, 0, -500.0), motor_rpm=(h, h, h, h)),
                     physics_hz=physics_hz, control_hz=250.0)
    n = round(SIM_S * physics_hz)
    chunk = max(1, round(physics_hz / 250))
    if controlled:
        sim.arm()
    t0 = time.perf_counter()
    c0 = time.process_time()
    for k in range(0, n, chunk):
        if controlled and k % (chunk * 250) == 0:
            t = k / physics_hz
            sim.set_setpoint(Setpoint.position(3 * math.sin(t), 3 * math.cos(t), -500.0, t))
        sim.step(chunk)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return {"physics_hz": physics_hz, "controlled": controlled, "steps_per_s": n / wall,
            "x_real_time": SIM_S / wall, "x_real_time_cpu": SIM_S / cpu}


def substation_trajectory(path: str | None) -> tuple[Any, str, Scenario | None]:
    sc = Scenario.from_file(ROOT / "missions" / "substation.json")
    if path:
        return Trajectory.from_csv(path), Path(path).name, sc
    try:
        from mission.pipeline.run import plan

        result = plan(sc)
        return result.trajectory, "substation (planned now)", sc
    except Exception as e:  # noqa: BLE001 (the planner may be unfinished: say so, go on)
        print(f"# could not plan the substation ({type(e).__name__}: {e}); using the synthetic "
              "circle (4 m/s, r = 6 m) instead", file=sys.stderr)
        start = (*sc.start_m, 0.0)
        return takeoff_circle_land(start, speed_m_s=4.0, radius_m=6.0, yaw="travel"), \
            "synthetic circle", sc


def planned_demand(traj: Any) -> dict[str, float]:
    """The acceleration and tilt the trajectory itself asks for (flatness; drag-free and with
    the airframe's drag), sampled at 500 Hz."""
    t = np.arange(0.0, traj.duration_s, 0.002)
    smp = traj.sample_many(t)
    acc = np.asarray(smp.acc_enu_m_s2)
    vel = np.asarray(smp.vel_enu_m_s)
    g = PAPER_QUAD.gravity_m_s2
    axy = np.hypot(acc[:, 0], acc[:, 1])
    tilt = np.degrees(np.arctan2(axy, g + acc[:, 2]))
    k = PAPER_QUAD.drag_xy_n_s_m / PAPER_QUAD.mass_kg
    dxy = np.hypot(acc[:, 0] + k * vel[:, 0], acc[:, 1] + k * vel[:, 1])
    tilt_d = np.degrees(np.arctan2(dxy, g + acc[:, 2]))
    i, j = int(np.argmax(axy)), int(np.argmax(tilt_d))
    return {"max_acc_xy_m_s2": float(axy[i]), "max_acc_at_s": float(t[i]),
            "max_tilt_deg": float(tilt.max()), "max_tilt_drag_deg": float(tilt_d[j]),
            "max_tilt_at_s": float(t[j])}


def tracking(traj: Any, sc: Scenario | None, wind: WindConfig | None, seed: int,
             drag: bool = True) -> dict[str, Any]:
    kw: dict[str, Any] = {"wind": wind, "seed": seed}
    if not drag:  # the paper's model: no drag (and so no drag feed-forward)
        kw["params"] = replace(PAPER_QUAD, drag_xy_n_s_m=0.0, drag_z_n_s_m=0.0)
        kw["gains"] = replace(DEFAULT_GAINS, drag_ff_xy_1_s=0.0, drag_ff_z_1_s=0.0)
    sim = Simulation.from_scenario(sc, **kw) if sc is not None else Simulation(**kw)
    r = fly_trajectory(sim, traj)
    d = r.to_dict()
    d["tilt_over_plan_deg"] = tilt_over_plan_deg(r, sim.params)
    d["wind"] = "calm" if wind is None else f"3 m/s + gusts, seed {seed}"
    if not drag:
        d["wind"] += ", no drag"
    return d


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trajectory", help="trajectory.csv to track (default: plan the substation)")
    ap.add_argument("--seeds", type=int, default=3, help="gust seeds to fly (default 3)")
    ap.add_argument("--json", help="also write the rows as JSON")
    args = ap.parse_args(argv)
    rows: dict[str, Any] = {"speed": [], "tracking": []}
    print("physics_hz  controlled  steps/s   x real time  (by CPU time)")
    for hz in RATES_HZ:
        for controlled in (True, False):
            s = speed(hz, controlled)
            rows["speed"].append(s)
            print(f"{hz:10d}  {str(controlled):10s}  {s['steps_per_s']:8.0f}  "
                  f"{s['x_real_time']:8.1f}     {s['x_real_time_cpu']:8.1f}")
    traj, name, sc = substation_trajectory(args.trajectory)
    print(f"\ntracking {name} ({traj.duration_s:.1f} s), physics 500 Hz, control 250 Hz")
    need = planned_demand(traj)
    rows["planned"] = need
    print(f"the plan itself: max |a_xy| {need['max_acc_xy_m_s2']:.2f} m/s^2 at t = "
          f"{need['max_acc_at_s']:.2f} s; tilt it needs {need['max_tilt_deg']:.1f} deg "
          f"({need['max_tilt_drag_deg']:.1f} deg with drag) at t = {need['max_tilt_at_s']:.2f} s")
    print("wind                      outcome    rmse_m  max_m  tilt_deg  over_plan  land_m  x_rt")
    cases = [(None, 0, True), (None, 0, False)] + [
        (WindConfig.from_speed(3.0, 270.0, gusts=True), s, True) for s in range(args.seeds)]
    for wind, seed, drag in cases:
        d = tracking(traj, sc, wind, seed, drag)
        rows["tracking"].append(d)
        print(f"{d['wind']:25s} {d['outcome']:9s} {d['pos_rmse_m']:7.3f} {d['pos_max_err_m']:6.3f}"
              f" {d['max_tilt_deg']:8.1f} {d['tilt_over_plan_deg']:9.1f}"
              f" {d['landing_error_m']:7.3f} {d['realtime_factor']:5.0f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
