"""Wall time of the whole ``mission plan`` command, interpreter start to exit, every output.

For each bundled scenario it runs, alternating, ``--repeat`` times each in a fresh process:

- ``mission plan SCENARIO --out DIR --quiet`` (figures drawn by the figure worker while the
  stages run, ``mission.plots.figurejobs``), and
- the reference measured in the same run: the same plan with the figures drawn inline after
  planning (``plan()`` then ``write_outputs(figures=True)``, what the command did before),
- ``--no-figures`` (the floor: planning and the data files alone),

and once more ``mission plan`` with an empty numba cache (``NUMBA_CACHE_DIR`` a new directory:
the first run of a fresh install pays for compiling the ordering kernels).

Prints the median and the minimum wall time [s] and the ratio of the medians to the reference.
Usage::

    .venv/bin/python bench/plan_command.py [--repeat 5] [--scenarios substation small]

Run on an idle machine: these are wall-clock times, and the worker needs the second core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

INLINE = ("import sys; from mission.scenario.model import Scenario; "
          "from mission.pipeline.run import plan, write_outputs; "
          "write_outputs(plan(Scenario.from_file(sys.argv[1])), sys.argv[2], figures=True)")


def _run(cmd: list[str], env: dict[str, str] | None = None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, timeout=600)
    return time.perf_counter() - t0


def measure(scenario: Path, repeat: int) -> dict[str, list[float]]:
    py = sys.executable
    times: dict[str, list[float]] = {"worker": [], "inline (ref)": [], "no figures": []}
    with tempfile.TemporaryDirectory() as d:
        out = str(Path(d) / "out")
        cmds = {"worker": [py, "-m", "mission.cli", "plan", str(scenario), "--out", out,
                           "--quiet"],
                "inline (ref)": [py, "-c", INLINE, str(scenario), out],
                "no figures": [py, "-m", "mission.cli", "plan", str(scenario), "--out", out,
                               "--quiet", "--no-figures"]}
        _run(cmds["worker"])  # warm the numba cache and the page cache
        for _ in range(repeat):
            for name, cmd in cmds.items():
                times[name].append(_run(cmd))
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            times["first run (empty numba cache)"] = [_run(cmds["worker"], env)]
    return times


def table(rows: dict[str, dict[str, list[float]]]) -> str:
    lines = ["| scenario | variant | runs | median s | min s | median / ref |",
             "|---|---|---|---|---|---|"]
    for sc, times in rows.items():
        ref = statistics.median(times["inline (ref)"])
        for name, ts in times.items():
            med = statistics.median(ts)
            lines.append(f"| {sc} | {name} | {len(ts)} | {med:.2f} | {min(ts):.2f} | "
                         f"{med / ref:.3f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenarios", nargs="*", default=["substation", "small"])
    a = ap.parse_args(argv)
    rows = {name: measure(ROOT / "missions" / f"{name}.json", a.repeat)
            for name in a.scenarios}
    load = os.getloadavg()[0]
    print(f"`mission plan` wall time, {os.cpu_count()} cores, load average {load:.1f} at the end")
    print()
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
