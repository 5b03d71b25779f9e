"""Instructions executed by ``mission plan SCENARIO --out DIR`` per process, beside a reference.

The machine's speed varies up to 3x from minute to minute, and a shared machine's load makes
wall and CPU times of one change hard to resolve (tens of ms in seconds). The number of
instructions a run executes does not depend on either: this runs the command (every output)
once per tree under ``valgrind --tool=cachegrind --cache-sim=no`` (~30-50x slower; about a minute
for the substation) after an untimed run that fills the bytecode cache, and prints each
process's instruction count (cachegrind's ``I refs``) and its ratio to the reference's:

- ``main``: the command's process;
- ``child 1``, ``child 2``...: the processes forked from it or from each other, in the order they
  started (on the substation: the figure worker, its twin, the two forked calls of
  ``mission.core.forkcall``). A forked child's count includes what its parent executed up to the
  fork (the counters are copied with the process), so compare children only with children.

With ``--ref REV`` the command of git revision ``REV`` (``git archive`` into a temporary tree)
is the reference; without it, this tree alone. A timing-dependent path (a forked call that timed
out under valgrind and ran inline) would show as a changed process count. Usage::

    .venv/bin/python bench/plan_instructions.py --ref main [--scenario missions/substation.json]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plan_command import ROOT, Tree, trees  # noqa: E402

_PROGRAM = ("import sys; sys.argv = ['mission', *sys.argv[1:]]; "
            "from mission.cli.main import entry; entry()")
_SUMMARY = re.compile(r"^summary:\s+(\d+)", re.MULTILINE)


def counts(tree: Tree, scenario: Path, tmp: Path) -> list[tuple[str, int]]:
    """``[(process, instructions)]`` of one run of the command of ``tree`` under cachegrind."""
    out = tmp / f"out-{id(tree)}"
    cmd = [sys.executable, "-c", _PROGRAM, "plan", str(scenario), "--quiet", "--out", str(out)]
    subprocess.run(cmd, cwd=tree.root, env=tree.env, check=True, timeout=600,
                   stdout=subprocess.DEVNULL)   # untimed: fills the bytecode cache
    shutil.rmtree(out, ignore_errors=True)
    files = tmp / f"cg-{id(tree)}"
    files.mkdir()
    grind = ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--branch-sim=no",
             f"--cachegrind-out-file={files}/%p.out", *cmd]
    proc = subprocess.Popen(grind, cwd=tree.root, env=tree.env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    if proc.wait(timeout=3600) != 0:
        raise SystemExit(f"{tree.label or 'this tree'}: the command failed under valgrind")
    found = {}
    for f in files.glob("*.out"):
        m = _SUMMARY.search(f.read_text())
        if m is not None:
            found[int(f.stem)] = int(m.group(1))
    main = found.pop(proc.pid, None)
    if main is None:
        raise SystemExit("cachegrind wrote no count for the command's process")
    return [("main", main)] + [(f"child {k}", n) for k, (_, n) in
                               enumerate(sorted(found.items()), start=1)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "missions" / "substation.json")
    ap.add_argument("--ref", metavar="REV", help="the git revision REV as the reference")
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("valgrind is not installed: nothing measured")
        return 1
    scenario = args.scenario.resolve()
    with trees(args.ref) as ts, tempfile.TemporaryDirectory() as d:
        got = {t.label: counts(t, scenario, Path(d)) for t in ts}
    here = dict(got[""])
    ref = dict(got[args.ref]) if args.ref else here
    print(f"instructions of `mission plan {scenario.name}` per process "
          f"(cachegrind, one run each; ratio to {args.ref or 'this tree'})\n")
    print("| process | this tree, G | " + (f"{args.ref}, G | ratio |" if args.ref else ""))
    print("|---|---|" + ("---|---|" if args.ref else ""))
    for name, n in got[""]:
        row = f"| {name} | {n / 1e9:.3f} |"
        if args.ref:
            r = ref.get(name)
            row += (f" {r / 1e9:.3f} | {n / r:.3f} |" if r else " - | - |")
        print(row)
    if args.ref and len(here) != len(ref):
        print(f"\nprocess counts differ ({len(here)} against {len(ref)}): a timing-dependent "
              "path ran differently")
    return 0


if __name__ == "__main__":
    sys.exit(main())
