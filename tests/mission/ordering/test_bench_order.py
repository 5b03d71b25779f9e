"""bench/order.py runs and prints its table (a tiny configuration: the numbers are for docs)."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

BENCH = Path(__file__).resolve().parents[3] / "bench" / "order.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_order", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_table_and_json(capsys) -> None:
    bench = _bench()
    assert bench.main(["--only", "eil51", "random60", "--ga-generations", "5"]) == 0
    out = capsys.readouterr().out
    assert "eil51" in out and "random60" in out and "memetic gap %" in out
    assert bench.main(["--only", "eil51", "--ga-generations", "5", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["instance"] == "eil51" and rows[0]["optimum"] == 426
    assert 0 <= rows[0]["memetic_gap_pct"] <= 0.5 < rows[0]["paper-ga_gap_pct"]


def test_bench_small_table(capsys) -> None:
    bench = _bench()
    assert bench.main(["--small", "--sizes", "9", "31", "--seeds", "1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["n"] for r in rows] == [9, 31] and rows[0]["instances"] == 3
    assert rows[0]["longer"] == 0 and rows[0]["twins_cpu_s"] > 0
    load = rows[0]["numba_load_cpu_s"]
    assert load > 0 or math.isnan(load)   # NaN: the kernels are not cached
