"""Fuzz the CLIs with malformed scenarios and ``.plan`` files (issue 12).

Every case ends in exactly one of two ways: success with a verified plan (``mission plan``:
report.json says verified, the written path.csv passes the exact-geometry judge again, the
directory holds exactly the files the report lists; ``mission upload --check``: the plan reads
back with the counts printed), or exit 2 with exactly one line on stderr that names the file
and no output directory left behind. Anything else -- a traceback, exit 70, two lines, a
partial directory, a case running past its bound -- fails with the seed and case number.

Deterministic by default (seed 0, 700 scenario cases and 700 .plan cases, about a minute);
``SMOOTHCOVER_FUZZ_SEED=N`` and ``SMOOTHCOVER_FUZZ_CASES=N`` explore further.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import os
import random
import re
import shutil
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mission.cli.main import main

SEED = int(os.environ.get("SMOOTHCOVER_FUZZ_SEED", "0"))
CASES = int(os.environ.get("SMOOTHCOVER_FUZZ_CASES", "700"))
CASE_BOUND_S = 120  # a case still running after this long is a hang

BASE = {"name": "fuzz", "origin": {"lat_deg": 22.5, "lon_deg": 114.0, "alt_amsl_m": 5.0},
        "bounds": {"x_min_m": 0, "x_max_m": 20, "y_min_m": 0, "y_max_m": 20},
        "altitude_m": 3.0, "start": {"x_m": 2, "y_m": 2}, "end": {"x_m": 10, "y_m": 3},
        "coverage_radius_m": 2.0,
        "pois": [{"id": "A", "x_m": 12, "y_m": 10}, {"id": "B", "lat_deg": 22.50012,
                                                     "lon_deg": 114.00005, "radius_m": 3}],
        "obstacles": [{"id": "C", "type": "circle", "x_m": 4, "y_m": 17, "radius_m": 1.0},
                      {"id": "W", "type": "polygon",
                       "vertices_m": [[15, 2], [18, 2], [18, 5], [15, 5]]}],
        "vehicle": {"max_speed_m_s": 4.0, "safety_distance_m": 1.0},
        "planner": {"seed": 1, "control_spacing_m": 2.0}}

_DEEP = "\u0000DEEP\u0000"
_LITERALS = {"\u0000NAN\u0000": "NaN", "\u0000INF\u0000": "-Infinity",
             "\u0000BIG\u0000": "9" * 400, "\u0000HUGE\u0000": "1e999", _DEEP: "[" * 70 + "]" * 70}
_VALUES: list[Any] = [None, True, False, 0, -1, 1, 2, 1.5, 0.5, 7, 1e-9, 1e9, 1e308, -1e308,
                      2**63, "", "x", "A", [], {}, [1, 2], [[0, 0], [1, 0], [0, 1]],
                      [[0, 0], [1, 0], [1, 0], [0, 1]], {"x_m": 1}, {"lat_deg": 91, "lon_deg": 0},
                      *_LITERALS]


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _get(node: Any, path: tuple) -> Any:
    for k in path:
        node = node[k]
    return node


def _mutate_tree(rng: random.Random, data: Any) -> Any:
    paths = [p for p in _paths(data) if p]
    path = rng.choice(paths)
    parent, key = _get(data, path[:-1]), path[-1]
    kind = rng.random()
    value = parent[key]
    if kind < 0.35:
        parent[key] = copy.deepcopy(rng.choice(_VALUES))
    elif kind < 0.55 and isinstance(value, int | float) and not isinstance(value, bool):
        parent[key] = value * 10.0 ** rng.randint(-12, 12) * rng.choice((1, 1, -1))
    elif kind < 0.7:
        del parent[key]
    elif kind < 0.8 and isinstance(parent, dict):
        parent[rng.choice(("zz", "Name", "radius", "x"))] = 1
    elif kind < 0.9 and isinstance(parent, list):
        parent.extend(copy.deepcopy(parent[: rng.randint(1, 3)]))
    else:
        parent[key] = [value] if rng.random() < 0.5 else {"v": value}
    return data


def _text(data: Any) -> str:
    text = json.dumps(data)
    for marker, literal in _LITERALS.items():
        text = text.replace(json.dumps(marker), literal)
    return text


def _mutate_text(rng: random.Random, text: str) -> str:
    kind = rng.random()
    if kind < 0.3:
        keys = list(re.finditer(r'"(\w+)": ', text))
        if keys:
            m = rng.choice(keys)
            return text[:m.start()] + f'"{m[1]}": 1, ' + text[m.start():]  # a duplicate key
    if kind < 0.6:
        return text[: rng.randrange(len(text))]  # truncated
    pos = rng.randrange(len(text))
    return text[:pos] + rng.choice(list('{}[],:"\\x0-.e') + ["\u00e9", "\ufeff"]) + text[pos:]


def _case_text(rng: random.Random, base: Any) -> str:
    data = copy.deepcopy(base)
    for _ in range(rng.choice((1, 1, 1, 2, 3))):
        data = _mutate_tree(rng, data)
    text = _text(data)
    if rng.random() < 0.2:
        text = _mutate_text(rng, text)
    return text


class _HangError(Exception):
    pass


@contextlib.contextmanager
def _bounded(seconds: int):
    def on_alarm(*_):
        raise _HangError
    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def _judge_error(rc: int, out: str, err: str, name: str, what: str) -> None:
    lines = err.splitlines()
    assert rc == 2, f"{what}: exit {rc}: {err[-800:]}"
    assert len(lines) == 1 and lines[0].startswith("mission: error: "), f"{what}: {err[-800:]}"
    assert name in lines[0], f"{what}: the error does not name {name}: {lines[0]}"
    assert out == "", f"{what}: stdout on error: {out[:300]}"


def _judge_plan(case: Path, out_dir: Path) -> None:
    from mission.scenario.model import Scenario
    from mission.smooth.verify import verify_path

    report = json.loads((out_dir / "report.json").read_text())
    assert report["verified"] is True
    assert {p.name for p in out_dir.iterdir()} == set(report["files"])
    sc = Scenario.from_file(case)
    xy = np.loadtxt(out_dir / "path.csv", delimiter=",", skiprows=1, ndmin=2)[:, 1:3]
    ver = verify_path(sc, xy)
    assert ver.ok, f"{case.name}: a written plan fails verification: {ver.failures}"


def test_fuzz_scenarios_through_mission_plan(tmp_path) -> None:
    rng = random.Random(SEED)
    outcomes = {"ok": 0, "error": 0}
    for i in range(CASES):
        case = tmp_path / "case.json"
        case.write_text(_case_text(rng, BASE), encoding="utf-8", errors="surrogateescape")
        out_dir = tmp_path / "out"
        what = f"seed {SEED} case {i}: {case.read_text()[:400]}"
        try:
            with _bounded(CASE_BOUND_S):
                rc, out, err = _run(["plan", str(case), "--out", str(out_dir), "--quiet",
                                     "--no-figures"])
        except _HangError:
            pytest.fail(f"{what}: still running after {CASE_BOUND_S} s")
        if rc == 0:
            assert err == "" or "Traceback" not in err, what
            _judge_plan(case, out_dir)
            outcomes["ok"] += 1
            shutil.rmtree(out_dir)
        else:
            _judge_error(rc, out, err, "case.json", what)
            assert not out_dir.exists(), f"{what}: partial output left behind"
            outcomes["error"] += 1
        assert sorted(p.name for p in tmp_path.iterdir()) == ["case.json"], what
    assert outcomes["ok"] >= 1 and outcomes["error"] >= CASES // 2, outcomes


@pytest.fixture(scope="module")
def base_plan(tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("fuzzplan")
    (d / "site.json").write_text(json.dumps(BASE))
    rc, _, err = _run(["plan", str(d / "site.json"), "--out", str(d / "out"), "--quiet",
                       "--no-figures"])
    assert rc == 0, err
    return json.loads((d / "out" / "mission.plan").read_text())


def test_fuzz_plan_files_through_upload_check(tmp_path, base_plan) -> None:
    from mission.export.qgcplan import QgcPlan

    rng = random.Random(SEED + 1)
    outcomes = {"ok": 0, "error": 0}
    for i in range(CASES):
        case = tmp_path / "case.plan"
        case.write_text(_case_text(rng, base_plan), encoding="utf-8", errors="surrogateescape")
        what = f"seed {SEED} case {i}: {case.read_text()[:400]}"
        with _bounded(CASE_BOUND_S):
            rc, out, err = _run(["upload", str(case), "--check"])
        if rc == 0:
            plan = QgcPlan.read(case)
            first = out.splitlines()[0]
            assert first.startswith(f"case.plan: valid; would upload {len(plan.items)} mission"), \
                what
            outcomes["ok"] += 1
        else:
            _judge_error(rc, out, err, "case.plan", what)
            outcomes["error"] += 1
    assert outcomes["ok"] >= 1 and outcomes["error"] >= CASES // 2, outcomes
