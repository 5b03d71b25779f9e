"""Start-up and import CPU of the ``mission plan`` command's main process.

The modules are the ones the main process of ``mission plan SCENARIO --out DIR`` holds when it
exits (read once per tree from an untimed run, which also fills the bytecode cache). Each timed
run is a fresh interpreter that imports them in that order and prints its CPU time
(``time.process_time()``: interpreter start included), alternating between the variants:

- ``program``: through ``mission.cli.main.entry`` as the console script runs (its ``main``
  swapped for the imports), so with what ``entry`` sets up first (``mission.core.scipydocs``);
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
exit_now = os._exit
def leave(code):
    with open(OUT, "w") as f:
        json.dump([m for m in sys.modules if m.startswith("mission")], f)
    exit_now(code)
OUT = sys.argv.pop(1)
os._exit = leave
sys.argv = ["mission", *sys.argv[1:]]
from mission.cli.main import entry
entry()
'''

_IMPORT = r'''
import importlib, json, os, sys, time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as mission.cli.main.main, before numpy
names = json.load(open(sys.argv[1]))
def load():
    for name in names:
        importlib.import_module(name)
    return 0
if sys.argv[2] == "program":
    exit_now = os._exit
    def leave(code):
        print(time.process_time())
        sys.stdout.flush()
        exit_now(code)
    os._exit = leave
    import mission.cli.main as m
    m.main = load
    m.entry()
load()
print(time.process_time())
'''


def _modules(tree: Tree, scenario: Path, tmp: Path, index: int) -> Path:
    path, out = tmp / f"modules-{index}.json", tmp / f"out-{index}"
    subprocess.run([sys.executable, "-c", _CAPTURE, str(path), "plan", str(scenario), "--out",
                    str(out), "--quiet", "--no-figures"], cwd=tree.root, env=tree.env,
                   check=True, stdout=subprocess.DEVNULL, timeout=600)
    return path


def _cpu_s(tree: Tree, modules: Path, variant: str) -> float:
    out = subprocess.run([sys.executable, "-c", _IMPORT, str(modules), variant], cwd=tree.root,
                         env=tree.env, check=True, capture_output=True, text=True, timeout=300)
    return float(out.stdout.split()[-1])


def measure(scenario: Path, repeat: int, ref: str | None) -> dict[str, list[float]]:
    with trees(ref) as found, tempfile.TemporaryDirectory() as tmp:
        lists = [_modules(tree, scenario, Path(tmp), i) for i, tree in enumerate(found)]
        runs = [(tree, modules, variant) for tree, modules in zip(found, lists, strict=True)
                for variant in (("program", "library") if tree.label == "" else ("program",))]
        times: dict[str, list[float]] = {tree.name(v): [] for tree, _, v in runs}
        for _ in range(repeat):
            for tree, modules, variant in runs:
                times[tree.name(variant)].append(_cpu_s(tree, modules, variant))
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
    print(f"start-up + import CPU of `mission plan {args.scenario.name}`'s main process "
          f"({args.repeat} runs each, interleaved; ratio to "
          f"{'the program of ' + args.ref if args.ref else 'library'})")
    print(table(times, args.ref))
    return 0


if __name__ == "__main__":
    sys.exit(main())
