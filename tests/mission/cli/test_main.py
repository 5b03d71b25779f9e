"""``mission`` imports only the chosen command's module; ``--help`` still lists every command."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mission.cli.main import _COMMANDS, chosen_command, main

ROOT = Path(__file__).resolve().parents[3]

_PROBE = ("import sys; from mission.cli.main import build_parser; build_parser(sys.argv[1:]); "
          "print(' '.join(sorted(m for m in sys.modules if m.startswith('mission.'))))")


def _modules_after_parser(*argv: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", _PROBE, *argv], cwd=ROOT, check=True,
                         capture_output=True, text=True, timeout=120).stdout
    return set(out.split())


@pytest.mark.parametrize("name", sorted(_COMMANDS))
def test_a_command_loads_only_its_own_module(name):
    loaded = _modules_after_parser("-v", name, "x")
    cmds = {m for m in loaded if m.startswith("mission.cli.cmd_")}
    assert cmds == {f"mission.cli.{_COMMANDS[name]}"}


def test_plan_and_order_load_no_flight_code():
    for name in ("plan", "order"):
        loaded = _modules_after_parser(name, "x.json")
        assert not {m for m in loaded if m.startswith(("mission.fly", "mission.mavlink"))}, name


def test_help_without_a_command_loads_and_lists_every_command(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in _COMMANDS:
        assert f"    {name} " in out, name
    assert {m for m in _modules_after_parser("--help")
            if m.startswith("mission.cli.cmd_")} == {f"mission.cli.{m}"
                                                      for m in _COMMANDS.values()}


def test_version_loads_no_command_module(capsys):
    with pytest.raises(SystemExit):
        from mission.cli.main import build_parser

        build_parser(["--version"]).parse_args(["--version"])
    assert capsys.readouterr().out.startswith("smoothcover ")
    assert not {m for m in _modules_after_parser("--version") if m.startswith("mission.cli.cmd_")}
    assert main(["-v", "--version"]) == 0


def test_a_command_help_is_complete(capsys):
    assert main(["-v", "plan", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--no-figures" in out and "--rate-hz" in out


def test_an_unknown_command_names_the_choices(capsys):
    assert main(["nosuch"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'nosuch'" in err and all(n in err for n in _COMMANDS)


@pytest.mark.parametrize(("argv", "want"), [
    (["plan", "x.json"], "plan"), (["-v", "order", "x"], "order"), (["--version"], None),
    (["-h", "plan"], None), ([], None), (["nosuch", "plan"], None),
    (["export-plan", "d"], "export-plan"),
])
def test_chosen_command(argv, want):
    assert chosen_command(argv) == want


def test_the_program_exits_with_main_s_code_and_every_byte_written(tmp_path):
    """``python -m mission.cli`` ends without the interpreter's teardown (``entry``): the exit
    code is main's, stdout arrives whole through a pipe, every output is on disk, and an error
    is still one line and exit 2."""
    import json

    root = ROOT
    out = tmp_path / "o"
    res = subprocess.run([sys.executable, "-m", "mission.cli", "plan",
                          str(root / "missions" / "small.json"), "--out", str(out), "--json"],
                         capture_output=True, text=True, timeout=300, cwd=root)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert sorted(report["files"]) == sorted(p.name for p in out.iterdir())
    assert json.loads((out / "report.json").read_text()) == report
    res = subprocess.run([sys.executable, "-m", "mission.cli", "plan",
                          str(tmp_path / "missing.json"), "--out", str(tmp_path / "p")],
                         capture_output=True, text=True, timeout=120, cwd=root)
    assert res.returncode == 2
    assert len(res.stderr.splitlines()) == 1 and res.stderr.startswith("mission: error:")
    assert not (tmp_path / "p").exists()


_GC_STATE = r'''
import gc, json, sys
import mission.cli.main as m
real = m.main
def main():
    enabled = gc.isenabled()
    rc = real()
    print(json.dumps(enabled))
    return rc
m.main = main
sys.argv = ["mission", *sys.argv[1:]]
m.entry()
'''


def test_the_program_plans_without_the_cyclic_collector_and_keeps_it_elsewhere(tmp_path):
    plan = subprocess.run([sys.executable, "-c", _GC_STATE, "plan",
                           str(ROOT / "missions" / "small.json"), "--quiet", "--no-figures",
                           "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=300, cwd=ROOT, check=True)
    assert plan.stdout.split()[-1] == "false"
    assert (tmp_path / "o" / "report.json").exists()
    other = subprocess.run([sys.executable, "-c", _GC_STATE, "--version"],
                           capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert other.stdout.split()[-1] == "true"
