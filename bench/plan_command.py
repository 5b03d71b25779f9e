"""Wall time of the whole ``mission plan`` command, interpreter start to exit, every output.

For each bundled scenario it runs, alternating, ``--repeat`` times each in a fresh process:

- ``mission plan SCENARIO --out DIR --quiet`` (figures drawn by the figure worker while the
  stages run, ``mission.plots.figurejobs``), and
- the reference measured in the same run: the same plan with the figures drawn inline after
  planning (``plan()`` then ``write_outputs(figures=True)``, what the command did before),
- ``--no-figures`` (the floor: planning and the data files alone),

then the first run of a fresh install, each with a new empty numba cache (``NUMBA_CACHE_DIR``):

- ``mission plan`` as it is (the ordering kernels' Python twins run while a background process
  compiles the cache, ``mission.ordering.warmup``; the bench waits for that compile to end
  before the next run, so it does not load the machine), and
- its reference: the same with the kernels compiled in the foreground (what the command did
  before: ``mission.ordering._jit.PYTHON_MAX_NODES = 0``).

``--order`` adds ``mission order`` on a 51-node scenario (49 POIs of ``missions/large.json``),
warm and on a fresh install, with the same reference.

Prints the median and the minimum wall time [s], the median CPU time of the process and its
children [s] (a busy machine inflates it less than the wall time), the ratio of the medians to
the reference, and the load average before and after. Usage::

    .venv/bin/python bench/plan_command.py [--repeat 5] [--scenarios substation small] [--order]

Run on an idle machine: these are wall-clock times, and the worker needs the second core.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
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
COMPILE_FIRST = ("import sys; import mission.ordering._jit as j; j.PYTHON_MAX_NODES = 0; "
                 "from mission.cli.main import main; sys.exit(main(sys.argv[1:]))")

Times = dict[str, list[tuple[float, float]]]
"""variant -> [(wall s, cpu s), ...]"""


def _cpu_children_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    c0, t0 = _cpu_children_s(), time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, timeout=600)
    return time.perf_counter() - t0, _cpu_children_s() - c0


def _wait_for_warmup(env: dict[str, str], timeout_s: float = 300.0) -> None:
    """Wait until the background compile a cold run started has released its lock."""
    code = ("import fcntl, sys; from mission.ordering.warmup import lock_path\n"
            "f = open(lock_path(), 'a'); fcntl.flock(f, fcntl.LOCK_EX)\n")
    time.sleep(0.5)   # let it take the lock
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, check=True,
                   timeout=timeout_s)


def _fresh(variants: dict[str, list[str]], times: Times) -> None:
    for name, cmd in variants.items():
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            times[name] = [_run(cmd, env)]
            _wait_for_warmup(env)


def measure(scenario: Path, repeat: int) -> Times:
    py = sys.executable
    times: Times = {"worker": [], "inline (ref)": [], "no figures": []}
    with tempfile.TemporaryDirectory() as d:
        out = str(Path(d) / "out")
        args = ["plan", str(scenario), "--out", out, "--quiet"]
        cmds = {"worker": [py, "-m", "mission.cli", *args],
                "inline (ref)": [py, "-c", INLINE, str(scenario), out],
                "no figures": [py, "-m", "mission.cli", *args, "--no-figures"]}
        # compile the ordering kernels into the cache (as the background warm-up would) and
        # warm the page cache
        subprocess.run([py, "-m", "mission.ordering.warmup"], cwd=ROOT, check=True, timeout=600)
        _run(cmds["worker"])
        for _ in range(repeat):
            for name, cmd in cmds.items():
                times[name].append(_run(cmd))
        _fresh({"first run (empty numba cache)": cmds["worker"],
                "first run, compiling first (before)": [py, "-c", COMPILE_FIRST, *args]}, times)
    return times


def measure_order(repeat: int) -> Times:
    """``mission order`` on 51 nodes: start, 49 POIs of large.json, end."""
    py = sys.executable
    sc = json.loads((ROOT / "missions" / "large.json").read_text())
    sc["pois"] = sc["pois"][:49]
    sc["name"] = "large-49"
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "large49.json"
        path.write_text(json.dumps(sc))
        args = ["order", str(path)]
        cmd = [py, "-m", "mission.cli", *args]
        subprocess.run([py, "-m", "mission.ordering.warmup"], cwd=ROOT, check=True, timeout=600)
        _run(cmd)
        times: Times = {"warm": [_run(cmd) for _ in range(repeat)]}
        _fresh({"first run (empty numba cache)": cmd,
                "first run, compiling first (before)": [py, "-c", COMPILE_FIRST, *args]}, times)
    return times


def table(rows: dict[str, Times], ref_of: dict[str, str]) -> str:
    lines = ["| case | variant | runs | median s | min s | median cpu s | median / ref |",
             "|---|---|---|---|---|---|---|"]
    for case, times in rows.items():
        for name, ts in times.items():
            ref = statistics.median(w for w, _ in times[ref_of.get(name, "inline (ref)")])
            med = statistics.median(w for w, _ in ts)
            cpu = statistics.median(c for _, c in ts)
            lines.append(f"| {case} | {name} | {len(ts)} | {med:.2f} | {min(w for w, _ in ts):.2f}"
                         f" | {cpu:.2f} | {med / ref:.3f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenarios", nargs="*", default=["substation", "small"])
    ap.add_argument("--order", action="store_true", help="also `mission order` on 51 nodes")
    a = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    rows = {f"plan {name}": measure(ROOT / "missions" / f"{name}.json", a.repeat)
            for name in a.scenarios}
    if a.order:
        rows["order 51 nodes"] = measure_order(a.repeat)
    fresh_ref = "first run, compiling first (before)"
    ref_of = {"first run (empty numba cache)": fresh_ref, fresh_ref: fresh_ref, "warm": "warm"}
    print(f"`mission` wall time, {os.cpu_count()} cores, load average {load0:.1f} before, "
          f"{os.getloadavg()[0]:.1f} after")
    print()
    print(table(rows, ref_of))
    return 0


if __name__ == "__main__":
    sys.exit(main())
