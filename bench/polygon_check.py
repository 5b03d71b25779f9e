"""Benchmark of polygon validation (``mission.scenario.polygon_check.polygon_problem``).

For star-shaped rings of growing size and "suns" of long thin rays (the sweep's bad case: the
edges' boxes overlap along both axes), all simple so every edge pair has to be cleared, it times the
vectorised check against the pairwise pure-Python self-intersection test it replaced (the
reference, kept below and measured in the same run; skipped above ``--ref-max`` vertices, where
it takes minutes), and prints a table with the ratio. It also times
``Scenario.from_dict`` on a site holding the ring (all validation), and for the suns the numpy
pair test against the numba-compiled one (``auto`` picks the compiled one above 10 M pairs).

Usage::

    .venv/bin/python bench/polygon_check.py                  # 100 .. 100,000 vertices
    .venv/bin/python bench/polygon_check.py --sizes 2000 10000 --ref-max 2000
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def ring(n: int) -> np.ndarray:
    """A simple star-shaped ring of ``n`` vertices about (50, 50), radius 8..12 m."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    r = 10.0 + 2.0 * np.sin(7.0 * a)
    return np.column_stack([50.0 + r * np.cos(a), 50.0 + r * np.sin(a)])


def sun(n: int) -> np.ndarray:
    """A simple star of ``n / 2`` long thin rays (inner radius 1 m, outer 50 m): the edges' boxes
    overlap along both axes, the bad case for the sweep (about n^2 / 4 candidate pairs)."""
    k = max(3, n // 2)
    a = np.linspace(0.0, 2.0 * math.pi, 2 * k, endpoint=False)
    r = np.where(np.arange(2 * k) % 2 == 0, 50.0, 1.0)
    return np.column_stack([50.0 + r * np.cos(a), 50.0 + r * np.sin(a)])


def reference_self_intersects(v: np.ndarray) -> bool:
    """The check ``mission.scenario.model`` used before issue 12: every edge pair, in Python."""
    n = len(v)
    segs = [(v[i], v[(i + 1) % n]) for i in range(n)]

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue
            p1, p2 = segs[i]
            p3, p4 = segs[j]
            d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
            d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
            if d1 * d2 < 0 and d3 * d4 < 0:
                return True
    return False


def site(v: np.ndarray) -> dict:
    return {"name": "bench", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
            "bounds": {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 100},
            "altitude_m": 5, "start": {"x_m": 5, "y_m": 5},
            "pois": [{"id": "P1", "x_m": 90, "y_m": 90}],
            "obstacles": [{"id": "B", "type": "polygon", "vertices_m": v.tolist()}]}


def _time(fn, *args) -> float:
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def main() -> None:
    from mission.scenario.model import Scenario
    from mission.scenario.polygon_check import polygon_problem

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 500, 1000, 2000, 10_000,
                                                            100_000])
    ap.add_argument("--ref-max", type=int, default=2000,
                    help="largest ring the pure-Python reference is run on")
    args = ap.parse_args()
    from mission.scenario.polygon_check import _compiled, _crossing

    _compiled()  # import numba and load the compiled loop before timing it
    _crossing(sun(8), "jit")
    print(f"{'ring':>17} {'reference s':>12} {'vectorised s':>13} {'ratio':>8} "
          f"{'from_dict s':>12} {'numpy s':>8} {'jit s':>7}")
    rows = [(f"ring {n}", ring(n)) for n in args.sizes]
    rows += [(f"sun {n}", sun(n)) for n in args.sizes if n <= 10_000]
    for label, v in rows:
        n = len(v)
        bad = polygon_problem(v)
        assert bad is None, (label, bad)
        new = min(_time(polygon_problem, v) for _ in range(3))
        ref = _time(reference_self_intersects, v) if n <= args.ref_max else float("nan")
        whole = _time(Scenario.from_dict, site(v), "bench.json")
        ratio = f"{ref / new:8.0f}" if math.isfinite(ref) else f"{'-':>8}"
        refs = f"{ref:12.3f}" if math.isfinite(ref) else f"{'(skipped)':>12}"
        extra = ""
        if label.startswith("sun"):
            num = _time(_crossing, v, "numpy") if n <= 4000 else float("nan")
            jit = _time(_crossing, v, "jit")
            extra = f" {num:8.3f} {jit:7.3f}"
        print(f"{label:>17} {refs} {new:13.4f} {ratio} {whole:12.3f}{extra}")


if __name__ == "__main__":
    main()
