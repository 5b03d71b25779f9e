"""Import CPU of the ``mission plan`` command's main process and of its figure worker.

Two tables:

- **main process**: the modules the main process of ``mission plan SCENARIO --out DIR`` holds
  when it exits; a timed run imports them in that order and prints its CPU time
  (``time.process_time()``: interpreter start included);
- **figure worker**: what the worker imports (``mission.plots.figurejobs._MODULES``:
  matplotlib) after the modules the main process held when it forked the worker, which a timed
  run imports first, untimed (the fork's inheritance); it prints the CPU of the worker's imports
  alone.

The module lists are read once per tree from untimed runs (which also fill the bytecode cache).
Each timed run is a fresh interpreter, alternating between the variants:

- ``program``: through ``mission.cli.main.entry`` as the console script runs (its ``main``
  swapped for the imports), so with what ``entry`` sets up first (``mission.core.scipydocs``,
  ``mission.core.mpldocs``: the worker is forked from the program and inherits them);
- ``library``: the same imports in a plain interpreter (``import mission``, tests, notebooks),
  the reference measured in the same run;

and with ``--ref REV`` the program of git revision ``REV`` beside them (``git archive`` into a
temporary tree). Every run gets compiled bytecode as an installed package has it
(``PYTHONPYCACHEPREFIX``; ``PYTHONDONTWRITEBYTECODE`` dropped). Prints the median and minimum
CPU [s] and the ratio of the medians to the reference. The machine's speed varies minute to
minute: compare the ratios of one run, never numbers of two. Usage::

    .venv/bin/python bench/plan_imports.py [--repeat 7] [--scenario missions/substation.json]
    .venv/bin/python bench/plan_imports.py --ref main
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plan_command import ROOT, Tree, trees  # noqa: E402

_CAPTURE = r'''
import json, os, sys
def ours():
    return [m for m in sys.modules if m.startswith("mission")]
exit_now = os._exit
def leave(code):
    if WHAT == "main":
        with open(OUT, "w") as f:
            json.dump(ours(), f)
    exit_now(code)
WHAT, OUT = sys.argv.pop(1), sys.argv.pop(1)
os._exit = leave
import mission.cli.main as m
real = m.main
def main():
    if WHAT == "worker":   # what the main process holds when it forks the worker
        import mission.plots.figurejobs as jobs
        serve = jobs._serve
        def serve_after_saying(*args):
            with open(OUT, "w") as f:
                json.dump(ours(), f)
            return serve(*args)
        jobs._serve = serve_after_saying
    return real()
m.main = main
sys.argv = ["mission", *sys.argv[1:]]
m.entry()
'''

_IMPORT = r'''
import importlib, json, os, sys, time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as mission.cli.main.main, before numpy
names, variant, what = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
start = [0.0]
def load():
    for name in names:
        importlib.import_module(name)
    if what == "worker":   # the fork's inheritance above; the worker's own imports timed
        from mission.plots.figurejobs import _MODULES
        start[0] = time.process_time()
        for name in _MODULES:
            importlib.import_module(name)
    return 0
if variant == "program":
    exit_now = os._exit
    def leave(code):
        print(time.process_time() - start[0])
        sys.stdout.flush()
        exit_now(code)
    os._exit = leave
    import mission.cli.main as m
    m.main = load
    m.entry()
load()
print(time.process_time() - start[0])
'''

WHATS = {"main": "start-up + import CPU of `mission plan {}`'s main process",
         "worker": "import CPU of `mission plan {}`'s figure worker (matplotlib, after the fork)"}


def _modules(tree: Tree, scenario: Path, tmp: Path, index: int, what: str) -> Path:
    path, out = tmp / f"modules-{what}-{index}.json", tmp / f"out-{what}-{index}"
    figures = ["--no-figures"] if what == "main" else []
    subprocess.run([sys.executable, "-c", _CAPTURE, what, str(path), "plan", str(scenario),
                    "--out", str(out), "--quiet", *figures], cwd=tree.root, env=tree.env,
                   check=True, stdout=subprocess.DEVNULL, timeout=600)
    return path


def _cpu_s(tree: Tree, modules: Path, variant: str, what: str) -> float:
    out = subprocess.run([sys.executable, "-c", _IMPORT, str(modules), variant, what],
                         cwd=tree.root, env=tree.env, check=True, capture_output=True, text=True,
                         timeout=300)
    return float(out.stdout.split()[-1])


def measure(scenario: Path, repeat: int, ref: str | None) -> dict[str, dict[str, list[float]]]:
    """CPU seconds per table (:data:`WHATS`) and variant, the runs of both tables interleaved."""
    with trees(ref) as found, tempfile.TemporaryDirectory() as tmp:
        runs = [(what, tree, _modules(tree, scenario, Path(tmp), i, what), variant)
                for what in WHATS for i, tree in enumerate(found)
                for variant in (("program", "library") if tree.label == "" else ("program",))]
        times: dict[str, dict[str, list[float]]] = {what: {} for what in WHATS}
        for what, tree, _, variant in runs:
            times[what][tree.name(variant)] = []
        for _ in range(repeat):
            for what, tree, modules, variant in runs:
                times[what][tree.name(variant)].append(_cpu_s(tree, modules, variant, what))
        return times


def table(times: dict[str, list[float]], ref: str | None) -> str:
    base = statistics.median(times[f"program [{ref}]" if ref else "library"])
    lines = [f"{'variant':24s} {'median s':>9s} {'min s':>7s} {'ratio':>6s}"]
    for name, runs in times.items():
        med = statistics.median(runs)
        lines.append(f"{name:24s} {med:9.3f} {min(runs):7.3f} {med / base:6.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--scenario", type=Path, default=ROOT / "missions" / "substation.json")
    p.add_argument("--ref", help="git revision measured beside this tree (e.g. main)")
    args = p.parse_args(argv)
    times = measure(args.scenario.resolve(), args.repeat, args.ref)
    for what, runs in times.items():
        print(f"{WHATS[what].format(args.scenario.name)} ({args.repeat} runs each, interleaved; "
              f"ratio to {'the program of ' + args.ref if args.ref else 'library'})")
        print(table(runs, args.ref))
    return 0


if __name__ == "__main__":
    sys.exit(main())
