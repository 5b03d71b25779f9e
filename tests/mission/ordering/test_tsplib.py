"""TSPLIB reader: EUC_2D rounding reproduces every bundled optimum from its .opt.tour."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mission.ordering.tsplib import (
    TsplibError,
    TsplibInstance,
    euc2d_matrix,
    read_tour,
    tour_length_rounded,
)

DATA = Path(__file__).resolve().parents[3] / "bench" / "data"
OPTIMA = {k: v for k, v in json.loads((DATA / "optima.json").read_text()).items()
          if not k.startswith("_")}


@pytest.mark.parametrize("name", sorted(OPTIMA))
def test_opt_tour_reproduces_the_published_optimum(name: str) -> None:
    inst = TsplibInstance.from_file(DATA / f"{name}.tsp")
    tour = read_tour(DATA / f"{name}.opt.tour")
    assert len(tour) == inst.n
    assert tour_length_rounded(inst.xy, tour) == OPTIMA[name]
    if inst.n <= 500:
        d = inst.distance_matrix()
        assert d[tour, np.roll(tour, -1)].sum() == OPTIMA[name]


def test_euc2d_rounds_each_edge_to_the_nearest_integer() -> None:
    d = euc2d_matrix(np.array([[0.0, 0.0], [0.0, 2.5], [0.0, 2.49]]))
    assert d[0, 1] == 3 and d[0, 2] == 2 and d[1, 2] == 0


def test_bad_files_raise_tsplib_errors(tmp_path: Path) -> None:
    p = tmp_path / "x.tsp"
    p.write_text("NAME : x\nEDGE_WEIGHT_TYPE : GEO\nDIMENSION : 1\nNODE_COORD_SECTION\n"
                 "1 0 0\nEOF\n")
    with pytest.raises(TsplibError, match="GEO"):
        TsplibInstance.from_file(p)
    p.write_text("NAME : x\nEDGE_WEIGHT_TYPE : EUC_2D\nDIMENSION : 3\nNODE_COORD_SECTION\n1 0 0\n"
                 "EOF\n")
    with pytest.raises(TsplibError, match="DIMENSION = 3"):
        TsplibInstance.from_file(p)
    t = tmp_path / "x.opt.tour"
    t.write_text("TOUR_SECTION\n1\n1\n-1\nEOF\n")
    with pytest.raises(TsplibError, match="permutation"):
        read_tour(t)
    with pytest.raises(ValueError):
        TsplibInstance.from_file(tmp_path / "missing.tsp")
