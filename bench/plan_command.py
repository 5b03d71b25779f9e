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

``--ref REV`` adds the same command of the git revision ``REV`` (``git archive`` into a
temporary tree, run from there) beside each variant, warm and on an empty numba cache, so a
change is measured against the code before it in the same run: e.g. ``--ref main``.

Every run gets compiled bytecode as an installed package has it (``PYTHONPYCACHEPREFIX`` in a
temporary directory, filled by an untimed first run; ``PYTHONDONTWRITEBYTECODE`` is dropped):
without it every run would compile our modules from source again (~0.2 s).

Prints the median and the minimum wall time [s], the median CPU time of the process and its
children [s] (the figure worker included; a busy machine inflates it less than the wall time),
the ratio of the medians to the reference, then the median CPU seconds per stage
(``report.json``'s ``stage_cpu_s``; "rest" = process CPU minus the stages: interpreter start,
imports, the figure worker; "wall - stages" = the wall time minus the main process's stage CPU:
start-up, imports, waiting for the helpers and exit, what is not a planning stage), the load
average and a speed probe (a fixed Python loop's CPU time: the machine's speed varies) before
and after. Usage::

    .venv/bin/python bench/plan_command.py [--repeat 5] [--scenarios substation small] [--order]
    .venv/bin/python bench/plan_command.py --repeat 3 --scenarios substation --ref main

Run on an idle machine: these are wall-clock times, and the worker needs the second core.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

INLINE = ("import sys; from mission.scenario.model import Scenario; "
          "from mission.pipeline.run import plan, write_outputs; "
          "write_outputs(plan(Scenario.from_file(sys.argv[1])), sys.argv[2], figures=True)")
COMPILE_FIRST = ("import sys; import mission.ordering._jit as j; j.PYTHON_MAX_NODES = 0; "
                 "from mission.cli.main import main; sys.exit(main(sys.argv[1:]))")
FRESH = "first run (empty numba cache)"
FRESH_REF = "first run, compiling first (before)"

Run = tuple[float, float, dict[str, float]]
"""(wall s, cpu s of the process and its children, report.json's stage_cpu_s or {})"""
Times = dict[str, list[Run]]
"""variant -> runs"""


class Tree:
    """Where a variant's code comes from: this checkout, or a git revision in a temporary
    directory; with its own bytecode cache (as an installed package has one)."""

    def __init__(self, root: Path, label: str, pycache: Path):
        self.root = root
        self.label = label
        self.env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        self.env["PYTHONPYCACHEPREFIX"] = str(pycache)
        self.env["PYTHONPATH"] = str(root)

    def name(self, variant: str) -> str:
        return variant if self.label == "" else f"{variant} [{self.label}]"


@contextlib.contextmanager
def trees(ref: str | None) -> Iterator[list[Tree]]:
    with tempfile.TemporaryDirectory() as d:
        out = [Tree(ROOT, "", Path(d) / "pyc-here")]
        if ref:
            src = Path(d) / "ref"
            src.mkdir()
            archive = subprocess.run(["git", "archive", ref], cwd=ROOT, check=True,
                                     capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
            out.append(Tree(src, ref, Path(d) / "pyc-ref"))
        yield out


def _cpu_children_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(cmd: list[str], tree: Tree, env: dict[str, str] | None = None,
         out_dir: Path | None = None) -> Run:
    if out_dir is not None:
        shutil.rmtree(out_dir, ignore_errors=True)
    c0, t0 = _cpu_children_s(), time.perf_counter()
    subprocess.run(cmd, check=True, cwd=tree.root, env=env or tree.env,
                   stdout=subprocess.DEVNULL, timeout=600)
    wall, cpu = time.perf_counter() - t0, _cpu_children_s() - c0
    stages: dict[str, float] = {}
    report = None if out_dir is None else out_dir / "report.json"
    if report is not None and report.exists():
        stages = {k: float(v) for k, v in json.loads(report.read_text())["stage_cpu_s"].items()}
    return wall, cpu, stages


def _wait_for_warmup(tree: Tree, env: dict[str, str], timeout_s: float = 300.0) -> None:
    """Wait until the background compile a cold run started has released its lock."""
    code = ("import fcntl, sys; from mission.ordering.warmup import lock_path\n"
            "f = open(lock_path(), 'a'); fcntl.flock(f, fcntl.LOCK_EX)\n")
    time.sleep(0.5)   # let it take the lock
    subprocess.run([sys.executable, "-c", code], cwd=tree.root, env=env, check=True,
                   timeout=timeout_s)


def _fresh(tree: Tree, name: str, cmd: list[str], out_dir: Path | None, times: Times) -> None:
    with tempfile.TemporaryDirectory() as cache:
        env = {**tree.env, "NUMBA_CACHE_DIR": cache}
        times[tree.name(name)] = [_run(cmd, tree, env, out_dir)]
        _wait_for_warmup(tree, env)


def _warm_numba(tree: Tree) -> None:
    """Compile the ordering kernels into the cache (as the background warm-up would)."""
    subprocess.run([sys.executable, "-m", "mission.ordering.warmup"], cwd=tree.root,
                   env=tree.env, check=True, timeout=600)


def measure(scenario: Path, repeat: int, ref: str | None) -> Times:
    py = sys.executable
    times: Times = {}
    with trees(ref) as where, tempfile.TemporaryDirectory() as d:
        out = Path(d) / "out"
        args = ["plan", str(scenario.resolve()), "--out", str(out), "--quiet"]
        cmds = {"worker": [py, "-m", "mission.cli", *args],
                "inline (ref)": [py, "-c", INLINE, str(scenario.resolve()), str(out)],
                "no figures": [py, "-m", "mission.cli", *args, "--no-figures"]}
        for tree in where:
            _warm_numba(tree)
            _run(cmds["worker"], tree, out_dir=out)  # bytecode, page cache
            for name in cmds:
                times[tree.name(name)] = []
        for _ in range(repeat):
            for tree in where:
                for name, cmd in cmds.items():
                    times[tree.name(name)].append(_run(cmd, tree, out_dir=out))
        for tree in where:
            _fresh(tree, FRESH, cmds["worker"], out, times)
            if tree.label == "":
                _fresh(tree, FRESH_REF, [py, "-c", COMPILE_FIRST, *args], out, times)
    return times


def measure_order(repeat: int, ref: str | None) -> Times:
    """``mission order`` on 51 nodes: start, 49 POIs of large.json, end."""
    py = sys.executable
    sc = json.loads((ROOT / "missions" / "large.json").read_text())
    sc["pois"] = sc["pois"][:49]
    sc["name"] = "large-49"
    times: Times = {}
    with trees(ref) as where, tempfile.TemporaryDirectory() as d:
        path = Path(d) / "large49.json"
        path.write_text(json.dumps(sc))
        args = ["order", str(path)]
        cmd = [py, "-m", "mission.cli", *args]
        for tree in where:
            _warm_numba(tree)
            _run(cmd, tree)
            times[tree.name("warm")] = [_run(cmd, tree) for _ in range(repeat)]
            _fresh(tree, FRESH, cmd, None, times)
            if tree.label == "":
                _fresh(tree, FRESH_REF, [py, "-c", COMPILE_FIRST, *args], None, times)
    return times


def _ref_of(name: str, ref: str | None) -> str:
    """The variant a variant is compared with: the same variant of ``--ref`` when given, else
    the inline figures (warm) or compiling first (fresh)."""
    base = name.split(" [")[0]
    if ref:
        return f"{base} [{ref}]"
    return {FRESH: FRESH_REF, FRESH_REF: FRESH_REF, "warm": "warm"}.get(base, "inline (ref)")


def table(rows: dict[str, Times], ref: str | None) -> str:
    lines = ["| case | variant | runs | median s | min s | median cpu s | median / ref | "
             "cpu / ref |", "|---|---|---|---|---|---|---|---|"]
    for case, times in rows.items():
        for name, ts in times.items():
            r = times.get(_ref_of(name, ref), ts)
            wall = statistics.median(w for w, _, _ in ts)
            cpu = statistics.median(c for _, c, _ in ts)
            lines.append(f"| {case} | {name} | {len(ts)} | {wall:.2f} | "
                         f"{min(w for w, _, _ in ts):.2f} | {cpu:.2f} | "
                         f"{wall / statistics.median(w for w, _, _ in r):.3f} | "
                         f"{cpu / statistics.median(c for _, c, _ in r):.3f} |")
    return "\n".join(lines)


def stage_table(rows: dict[str, Times]) -> str:
    """Median CPU seconds per stage of every variant that wrote a report."""
    stages: list[str] = []
    for times in rows.values():
        for ts in times.values():
            for _, _, st in ts:
                stages += [k for k in st if k not in stages]
    if not stages:
        return ""
    head = ["case", "variant", *stages, "rest", "total", "wall - stages"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for case, times in rows.items():
        for name, ts in times.items():
            if not all(st for _, _, st in ts):
                continue
            med = {k: statistics.median(st.get(k, 0.0) for _, _, st in ts) for k in stages}
            total = statistics.median(c for _, c, _ in ts)
            rest = statistics.median(c - sum(st.values()) for _, c, st in ts)
            off = statistics.median(w - sum(st.values()) for w, _, st in ts)
            lines.append(f"| {case} | {name} | " + " | ".join(f"{med[k]:.2f}" for k in stages)
                         + f" | {rest:.2f} | {total:.2f} | {off:.2f} |")
    return "\n".join(lines)


SPEED_LOOP = 5_000_000
"""Additions of the machine-speed probe (:func:`speed_probe_s`)."""


def speed_probe_s() -> float:
    """CPU seconds of a fixed pure-Python loop (``SPEED_LOOP`` additions): how fast the machine
    runs right now. This VM's speed varies up to 3x from minute to minute; printed before and
    after the runs, it says at which speed a table was measured (the ratios to the reference
    are what compares across tables)."""
    code = compile(f"x = 0\nfor i in range({SPEED_LOOP}):\n    x += i\n", "probe", "exec")
    t = time.process_time()
    exec(code, {})  # at module level (global names), as the numbers in docs/plan.md were taken
    return time.process_time() - t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenarios", nargs="*", default=["substation", "small"])
    ap.add_argument("--order", action="store_true", help="also `mission order` on 51 nodes")
    ap.add_argument("--ref", metavar="REV", help="also the git revision REV, as the reference")
    a = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    probe0 = speed_probe_s()
    rows = {f"plan {name}": measure(ROOT / "missions" / f"{name}.json", a.repeat, a.ref)
            for name in a.scenarios}
    if a.order:
        rows["order 51 nodes"] = measure_order(a.repeat, a.ref)
    print(f"`mission` wall and CPU time, {os.cpu_count()} cores, load average {load0:.1f} "
          f"before, {os.getloadavg()[0]:.1f} after; speed probe ({SPEED_LOOP:,} Python "
          f"additions) {probe0:.2f} s CPU before, {speed_probe_s():.2f} s after")
    print()
    print(table(rows, a.ref))
    print()
    print("CPU seconds per stage (medians; rest = process and children minus the stages; "
          "wall - stages = wall time minus the stages' CPU):")
    print()
    print(stage_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
