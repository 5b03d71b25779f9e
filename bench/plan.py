"""Benchmark of the planning pipeline on random sites (``mission.scenario.sitegen.random_site``).

For 10, 30, 100, 300 and 1000 POIs (fixed seeds; the site's area and obstacle count grow with
the number of POIs) it runs ``mission.pipeline.run.plan`` once per size, each in a fresh Python
process so that the peak memory (``ru_maxrss``) belongs to that size alone, and prints:

- the wall time of every stage [s], the total, and the total CPU time of the stages (the fairer
  number when the machine is shared),
- the peak resident memory [MiB],
- path length / tour length (the ordering's tour on the geodesic or euclidean metric, a lower
  bound of the smooth path when geodesic), the minimum clearance [m] against the safety distance,
- with timing: flight duration / its lower bound, the largest horizontal deviation of the timed
  samples from the verified path [m], the achieved |v| |a| |j| maxima against the limits.

Usage::

    .venv/bin/python bench/plan.py                   # the whole series
    .venv/bin/python bench/plan.py --sizes 10 30 100 --bundled
    .venv/bin/python bench/plan.py --json out.json   # also write the rows as JSON

Run on an idle machine: the numbers are wall-clock times.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = (10, 30, 100, 300, 1000)
SEED = 2026
RATE_HZ = 50.0


def measure(scenario: Any, label: str) -> dict[str, Any]:
    """Plan one scenario in this process and return its row."""
    import mission.ordering
    import mission.smooth.optimize
    import mission.smooth.verify
    import mission.timing.jerk_limited
    import mission.world.geodesic
    import mission.world.worldmap  # noqa: F401  (imported before the clock starts: plan time only)
    from mission.pipeline.report import timing_fields
    from mission.pipeline.run import plan

    t0 = time.perf_counter()
    result = plan(scenario)
    wall = time.perf_counter() - t0
    ver = result.verification
    row: dict[str, Any] = {
        "label": label,
        "n_pois": len(scenario.pois),
        "n_obstacles": len(scenario.obstacles),
        "site_m": [round(scenario.bounds.width_m, 1), round(scenario.bounds.height_m, 1)],
        "stage_times_s": dict(result.stage_times_s),
        "stage_cpu_s": dict(result.stage_cpu_s),
        "total_s": wall,
        "total_cpu_s": float(sum(result.stage_cpu_s.values())),
        "metric": str(result.order.metric),
        "tour_length_m": float(result.order.tour_length_m),
        "path_length_m": float(ver.path_length_m),
        "path_over_tour": float(ver.path_length_m) / float(result.order.tour_length_m),
        "min_clearance_m": float(ver.min_clearance_m),
        "safety_distance_m": scenario.vehicle.safety_distance_m,
    }
    if result.trajectory is not None:
        tf = timing_fields(result, RATE_HZ)
        row["duration_s"] = tf["duration_s"]
        row["duration_ratio"] = tf.get("duration_ratio")
        row["achieved"] = tf["achieved"]
        row["limits"] = tf["limits"]
        row["max_deviation_m"] = max_deviation_m(result)
        row["timing_max_deviation_m"] = float(result.timing_summary.max_deviation_m)
    row["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return row


def max_deviation_m(result: Any) -> float:
    """Largest horizontal distance [m] from a timed sample to the verified path polyline.

    The segments around the 8 nearest path samples are tried: a route that crosses or touches
    itself (or a closed one, at its start) has near samples on more than one branch."""
    from scipy.spatial import cKDTree

    traj = result.trajectory
    t_s = np.arange(0.0, float(traj.duration_s), 1.0 / RATE_HZ)
    pos = np.asarray(traj.sample_many(t_s).pos_enu_m, dtype=float)[:, :2]
    path = result.path_xy_m
    _, k = cKDTree(path).query(pos, k=8)
    best = np.full(len(pos), np.inf)
    for j in np.hstack([k - 1, k]).T:
        j = np.clip(j, 0, len(path) - 2)
        a, b = path[j], path[j + 1]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", pos - a, ab) / np.maximum(
            np.einsum("ij,ij->i", ab, ab), 1e-18), 0.0, 1.0)
        d = np.linalg.norm(pos - (a + t[:, None] * ab), axis=1)
        best = np.minimum(best, d)
    return float(best.max())


def _child(args: argparse.Namespace) -> int:
    from mission.scenario.model import Scenario
    from mission.scenario.sitegen import random_site

    if args.file:
        sc = Scenario.from_file(args.file)
        label = Path(args.file).name
    else:
        sc = Scenario.from_dict(random_site(args.one, seed=SEED + args.one),
                                f"random-{args.one}.json")
        label = f"random-{args.one}"
    row = measure(sc, label)
    sys.stdout.write(json.dumps(row, allow_nan=True) + "\n")
    return 0


def _run_child(extra: list[str], timeout_s: float) -> dict[str, Any]:
    cmd = [sys.executable, str(Path(__file__).resolve()), *extra]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {timeout_s:.0f} s"}
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["?"])[-1]
        return {"error": last[:200]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(rows: list[dict[str, Any]]) -> str:
    stages = []
    for r in rows:
        for k in r.get("stage_times_s", {}):
            if k not in stages:
                stages.append(k)
    head = ["case", "POIs", "obst"] + [_short(s) for s in stages] + [
        "total s", "cpu s", "MiB", "path/tour", "clear m", "T/T_lb", "dev cm", "|v|", "|a|", "|j|"]
    lines = [" | ".join(head), " | ".join("---" for _ in head)]
    for r in rows:
        if "error" in r:
            lines.append(" | ".join([r.get("label", "?"), str(r.get("n_pois", "")), "",
                                     f"FAILED: {r['error']}"]))
            continue
        cells = [r["label"], str(r["n_pois"]), str(r["n_obstacles"])]
        cells += [_f(r["stage_times_s"].get(s), 2) for s in stages]
        cells += [_f(r["total_s"], 2), _f(r.get("total_cpu_s"), 2), _f(r["peak_rss_mib"], 0),
                  _f(r["path_over_tour"], 3),
                  _f(r["min_clearance_m"], 3), _f(r.get("duration_ratio"), 3),
                  _f(100 * r["max_deviation_m"], 2) if "max_deviation_m" in r else "-"]
        ach, lim = r.get("achieved"), r.get("limits")
        for key in ("max_speed_m_s", "max_accel_m_s2", "max_jerk_m_s3"):
            cells.append(f"{ach[key]:.2f}/{lim[key]:g}" if ach else "-")
        lines.append(" | ".join(cells))
    return "\n".join(lines)


def growth(rows: list[dict[str, Any]]) -> str:
    """Fitted exponent p of CPU time ~ n^p per stage, from the random series (least squares in
    log; CPU rather than wall time, which a shared machine makes noisy)."""
    ok = [r for r in rows if "error" not in r and r["label"].startswith("random-")]
    if len(ok) < 3:
        return "growth: need >= 3 random sizes"
    n = np.log([r["n_pois"] for r in ok])
    parts = []
    for stage in list(ok[0]["stage_cpu_s"]) + ["total"]:
        t = [r["total_cpu_s"] if stage == "total" else r["stage_cpu_s"].get(stage) for r in ok]
        if any(v is None or v <= 0 for v in t):
            continue
        p = np.polyfit(n, np.log(t), 1)[0]
        parts.append(f"{stage} n^{p:.2f}")
    return "cpu time ~ " + ", ".join(parts)


def _short(stage: str) -> str:
    return {"reachability": "reach s", "world_map": "map s", "ordering": "order s",
            "smooth_path": "spline s", "verification": "verify s", "timing": "timing s",
            "plan_export": "plan s"}.get(stage, stage)


def _f(x: Any, nd: int) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--bundled", action="store_true", help="also the files in missions/")
    ap.add_argument("--timeout-s", type=float, default=1800.0, help="per case")
    ap.add_argument("--json", metavar="FILE", help="write the rows as JSON")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--file", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one is not None or args.file:
        return _child(args)
    rows = []
    cases = [["--file", str(p)] for p in sorted((ROOT / "missions").glob("*.json"))] \
        if args.bundled else []
    cases += [["--one", str(n)] for n in args.sizes]
    for extra in cases:
        row = _run_child(extra, args.timeout_s)
        row.setdefault("label", Path(extra[1]).name if extra[0] == "--file"
                       else f"random-{extra[1]}")
        if extra[0] == "--one":
            row.setdefault("n_pois", int(extra[1]))
        rows.append(row)
        status = row["error"] if "error" in row else f"{row['total_s']:.2f} s"
        sys.stderr.write(f"{row['label']}: {status}\n")
    print(table(rows))
    print()
    print(growth(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2, allow_nan=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
