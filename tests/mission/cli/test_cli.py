"""How the CLIs end (issue 12): exactly one line on stderr for an error, exit 2; Ctrl-C at any
point, imports included, is ``interrupted`` and exit 130; a bug is one line and exit 70."""

from __future__ import annotations

import argparse
import importlib.abc
import logging
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from mission.core.clirun import run
from mission.core.errors import MissionError

ROOT = Path(__file__).resolve().parents[3]


class _InterruptOn(importlib.abc.MetaPathFinder):
    """Raises KeyboardInterrupt when ``name`` is imported (Ctrl-C while importing it)."""

    def __init__(self, name: str):
        self.name = name

    def find_spec(self, fullname, path=None, target=None):
        if fullname == self.name:
            raise KeyboardInterrupt
        return None


@pytest.mark.parametrize(("cli", "module"), [
    ("mission.cli.main", "mission.core.clirun"), ("mission.cli.main", "mission.cli.cmd_plan"),
    ("mission.cli.main", "mission.pipeline.run"), ("simlink.cli.main", "simlink.cli.cmd_serve"),
    ("simlink.cli.main", "mission.core.clirun"),
])
def test_ctrl_c_while_importing_is_one_line_exit_130(monkeypatch, capsys, cli, module):
    main = importlib.import_module(cli).main
    # forget the module and the commands that import it, so main() imports them again
    # (monkeypatch puts the originals back afterwards)
    for name in [m for m in sys.modules if m == module or m.startswith(module + ".")
                 or m.startswith(("mission.cli.cmd_", "simlink.cli.cmd_"))]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setattr(sys, "meta_path", [_InterruptOn(module), *sys.meta_path])
    prog = cli.split(".")[0]
    assert main(["plan" if prog == "mission" else "serve", "x.json", "--out", "o"]) == 130
    cap = capsys.readouterr()
    assert cap.err == f"{prog}: interrupted\n" and cap.out == ""


def _boot_s(env) -> float:
    """How long this interpreter takes to start (site and .pth files) before our code runs."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], env=env, check=True, timeout=60)
    return time.perf_counter() - t0


@pytest.mark.parametrize("delay_s", [0.05, 0.3, 0.8])
def test_a_real_sigint_at_any_moment_is_never_a_traceback(tmp_path, delay_s):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    delay_s += 1.5 * _boot_s(env)  # a signal during Python's own startup is not ours to catch
    proc = subprocess.Popen([sys.executable, "-m", "mission.cli.main", "plan",
                             str(ROOT / "missions" / "small.json"), "--out", str(tmp_path / "o")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=_as_in_a_terminal)
    try:
        time.sleep(delay_s)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if "init_import_site" in err:
        pytest.skip("the signal arrived while the interpreter itself was starting")
    assert "Traceback" not in err
    if proc.returncode == 0:  # finished before the signal
        return
    assert proc.returncode in (130, -signal.SIGINT), err
    assert err.strip() in ("", "mission: interrupted"), err
    assert not (tmp_path / "o").exists() and list(tmp_path.iterdir()) == []


def _parser(func):
    def build():
        p = argparse.ArgumentParser(prog="t")
        p.add_argument("-v", "--verbose", action="store_true")
        sub = p.add_subparsers(dest="command", required=True)
        sub.add_parser("go").set_defaults(func=func)
        return p
    return build


def _noisy(fail: BaseException | None):
    def func(args):
        logging.getLogger("mission.x").info("an INFO line")
        logging.getLogger("mission.x").warning("a warning of ours")
        import numpy as np

        with np.errstate(all="warn"):
            np.log(np.zeros(1))  # RuntimeWarning: divide by zero
        warnings.warn("loadtxt: input contained no data", UserWarning, stacklevel=1)
        if fail is not None:
            raise fail
        return 0
    return func


def test_an_error_after_warnings_prints_exactly_one_line(capsys):
    assert run("t", _parser(_noisy(MissionError("x.json: f = 1: bad"))), ["go"],
               (MissionError,)) == 2
    cap = capsys.readouterr()
    assert cap.err == "t: error: x.json: f = 1: bad\n" and cap.out == ""


def test_warnings_of_a_success_are_printed_after_it_and_info_only_with_v(capsys):
    assert run("t", _parser(_noisy(None)), ["go"], (MissionError,)) == 0
    err = capsys.readouterr().err
    assert "a warning of ours" in err and "divide by zero" in err and "INFO" not in err
    assert run("t", _parser(_noisy(None)), ["-v", "go"], (MissionError,)) == 0
    assert "an INFO line" in capsys.readouterr().err


def test_a_multi_line_message_is_printed_on_one_line(capsys):
    assert run("t", _parser(_noisy(MissionError("first\n  second\nthird"))), ["go"],
               (MissionError,)) == 2
    assert capsys.readouterr().err == "t: error: first second third\n"


def test_a_bug_is_one_line_exit_70_and_v_shows_the_traceback(capsys):
    assert run("t", _parser(_noisy(ZeroDivisionError("division by zero"))), ["go"],
               (MissionError,)) == 70
    assert capsys.readouterr().err == ("t: internal error: ZeroDivisionError: division by zero "
                                       "(run with -v for the traceback)\n")
    with pytest.raises(ZeroDivisionError):
        run("t", _parser(_noisy(ZeroDivisionError("x"))), ["-v", "go"], (MissionError,))


def test_ctrl_c_inside_a_command_is_exit_130(capsys):
    assert run("t", _parser(_noisy(KeyboardInterrupt())), ["go"], (MissionError,)) == 130
    assert capsys.readouterr().err == "t: interrupted\n"


def _as_in_a_terminal() -> None:
    """The child's Ctrl-C as in a terminal: a test run started in the background (``cmd &``
    ignores SIGINT, and the ignore is inherited) must not leave the command deaf to it."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
