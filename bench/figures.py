"""CPU time of the plan's figures, drawn in one process as the figure worker draws them.

The scenario is planned once (here); its figure jobs (``mission.plots.figurejobs.result_jobs``:
plain data) are pickled, and each round runs, alternating, a fresh process per tree that imports
the figure modules and draws every job in order, as the worker does for one plan, then draws
them ``--warm`` more times. Printed per figure: the median CPU seconds of the first drawing of
the plan (what the worker pays: every layer the site figures share rendered once, by the first
figure that needs it) and of a warm drawing (the same figure again in the same process), for
this checkout and for the reference measured in the same run (``--ref REV``: the git revision
``REV``, ``git archive``'d into a temporary tree, as ``bench/plan_command.py`` does; the
figure jobs' data classes must pickle across the two), with the ratios; and the import of the
figure modules (matplotlib's, mostly). CPU time, not wall time: the machine's speed varies, so
compare only numbers of one run. Usage::

    .venv/bin/python bench/figures.py --ref main [--rounds 5] [--warm 3] [--scenario substation]
"""

from __future__ import annotations

import argparse
import json
import pickle
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plan_command import ROOT, Tree, trees  # noqa: E402

CHILD = r"""
import json, pickle, sys, time
t = time.process_time()
from mission.plots import figurejobs as fj
for name in fj._MODULES:
    __import__(name)
out = {"import": time.process_time() - t}
jobs = pickle.load(open(sys.argv[1], "rb"))
for j in jobs:
    t = time.process_time(); fj.draw(j); out["first " + j.file] = time.process_time() - t
warm = {j.file: [] for j in jobs}
for _ in range(int(sys.argv[2])):
    for j in jobs:
        t = time.process_time(); fj.draw(j); warm[j.file].append(time.process_time() - t)
out.update(("warm " + f, sorted(v)[len(v) // 2]) for f, v in warm.items())
print(json.dumps(out))
"""


def _jobs(scenario: Path, path: Path) -> list[str]:
    from mission.pipeline.run import plan
    from mission.plots.figurejobs import result_jobs
    from mission.scenario.model import Scenario

    jobs = result_jobs(plan(Scenario.from_file(scenario)), 50.0)
    path.write_bytes(pickle.dumps(jobs))
    return [j.file for j in jobs]


def _child(tree: Tree, jobs: Path, warm: int) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", CHILD, str(jobs), str(warm)], cwd=tree.root,
                         env=tree.env, check=True, capture_output=True, text=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", metavar="REV", required=True, help="the reference git revision")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--warm", type=int, default=3)
    ap.add_argument("--scenario", default="substation")
    a = ap.parse_args()
    with trees(a.ref) as where, tempfile.TemporaryDirectory() as d:
        jobs = Path(d) / "jobs.pkl"
        files = _jobs(ROOT / "missions" / f"{a.scenario}.json", jobs)
        for tree in where:
            _child(tree, jobs, 1)   # untimed: fills the bytecode cache
        runs: dict[str, list[dict[str, float]]] = {t.label: [] for t in where}
        for _ in range(a.rounds):
            for tree in where:
                runs[tree.label].append(_child(tree, jobs, a.warm))
    here, ref = runs[""], runs[a.ref]

    def med(rows: list[dict[str, float]], key: str) -> float:
        return statistics.median(r[key] for r in rows)

    print(f"{a.scenario}: CPU s per figure, median of {a.rounds} rounds (ref = {a.ref})\n")
    print("| figure | first ref | first | ratio | warm ref | warm | ratio |")
    print("|---|---|---|---|---|---|---|")
    tot = {k: 0.0 for k in ("fr", "f", "wr", "w")}
    for f in files:
        v = {"fr": med(ref, "first " + f), "f": med(here, "first " + f),
             "wr": med(ref, "warm " + f), "w": med(here, "warm " + f)}
        for k in tot:
            tot[k] += v[k]
        print(f"| {f} | {v['fr']:.3f} | {v['f']:.3f} | {v['f'] / v['fr']:.2f} | {v['wr']:.3f} | "
              f"{v['w']:.3f} | {v['w'] / v['wr']:.2f} |")
    print(f"| **all** | {tot['fr']:.3f} | {tot['f']:.3f} | {tot['f'] / tot['fr']:.2f} | "
          f"{tot['wr']:.3f} | {tot['w']:.3f} | {tot['w'] / tot['wr']:.2f} |")
    ir, i = med(ref, "import"), med(here, "import")
    print(f"| import | {ir:.3f} | {i:.3f} | {i / ir:.2f} | | | |")


if __name__ == "__main__":
    main()
