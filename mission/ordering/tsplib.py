"""TSPLIB instances: the ``.tsp`` (EUC_2D) and ``.opt.tour`` readers and TSPLIB's edge rounding.

Format (Reinelt, "TSPLIB - a traveling salesman problem library", 1991): ``KEY : value`` header
lines, then ``NODE_COORD_SECTION`` with lines ``index x y`` (1-based) or ``TOUR_SECTION`` with
1-based indices ended by ``-1``, then ``EOF``. EUC_2D distances are rounded to the nearest
integer, ``floor(d + 0.5)``, edge by edge, before they are summed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mission.core.errors import MissionError


class TsplibError(MissionError, ValueError):
    """A TSPLIB file is malformed or of a kind this reader does not handle."""


@dataclass(frozen=True)
class TsplibInstance:
    """A symmetric EUC_2D instance: ``xy (n, 2)`` coordinates as given in the file (unitless)."""

    name: str
    xy: np.ndarray
    edge_weight_type: str = "EUC_2D"

    @property
    def n(self) -> int:
        return int(self.xy.shape[0])

    def distance_matrix(self) -> np.ndarray:
        """TSPLIB EUC_2D distances (n, n) float64: every edge rounded, ``floor(d + 0.5)``."""
        return euc2d_matrix(self.xy)

    @classmethod
    def from_file(cls, path: str | Path) -> TsplibInstance:
        """Read a ``.tsp`` file with ``EDGE_WEIGHT_TYPE : EUC_2D``."""
        p = Path(path)
        header, body = _read(p, "NODE_COORD_SECTION")
        kind = header.get("EDGE_WEIGHT_TYPE", "")
        if kind != "EUC_2D":
            raise TsplibError(f"{p.name}: EDGE_WEIGHT_TYPE = {kind!r}: only EUC_2D is supported")
        dim = _dimension(p, header)
        rows: list[tuple[float, float]] = []
        for lineno, line in body:
            parts = line.split()
            if len(parts) != 3:
                raise TsplibError(f"{p.name}: line {lineno}: expected 'index x y', got {line!r}")
            try:
                rows.append((float(parts[1]), float(parts[2])))
            except ValueError as e:
                raise TsplibError(f"{p.name}: line {lineno}: bad coordinate in {line!r}") from e
        if len(rows) != dim:
            raise TsplibError(f"{p.name}: DIMENSION = {dim} but {len(rows)} coordinates given")
        return cls(name=header.get("NAME", p.stem), xy=np.array(rows, dtype=np.float64))


def read_tour(path: str | Path) -> np.ndarray:
    """A ``.opt.tour`` file's tour as 0-based node indices (n,) int64."""
    p = Path(path)
    header, body = _read(p, "TOUR_SECTION")
    ids: list[int] = []
    for lineno, line in body:
        for tok in line.split():
            try:
                v = int(tok)
            except ValueError as e:
                raise TsplibError(f"{p.name}: line {lineno}: bad node index {tok!r}") from e
            if v == -1:
                break
            ids.append(v - 1)
    tour = np.array(ids, dtype=np.int64)
    if "DIMENSION" in header and len(tour) != _dimension(p, header):
        raise TsplibError(f"{p.name}: DIMENSION = {header['DIMENSION']} but the tour has "
                          f"{len(tour)} nodes")
    if len(tour) and sorted(tour.tolist()) != list(range(len(tour))):
        raise TsplibError(f"{p.name}: the tour is not a permutation of 1..{len(tour)}")
    return tour


def euc2d_matrix(xy: np.ndarray) -> np.ndarray:
    """TSPLIB EUC_2D distance matrix (n, n) float64 of points ``xy (n, 2)``: nint(d) per edge."""
    diff = xy[:, None, :] - xy[None, :, :]
    return np.floor(np.hypot(diff[..., 0], diff[..., 1]) + 0.5)


def tour_length_rounded(xy: np.ndarray, tour: np.ndarray) -> int:
    """Closed-tour length with TSPLIB's EUC_2D rounding (each edge rounded, then summed)."""
    a = xy[tour]
    b = xy[np.roll(tour, -1)]
    d = np.hypot(*(a - b).T)
    return int(np.sum(np.floor(d + 0.5)))


def _dimension(p: Path, header: dict[str, str]) -> int:
    try:
        dim = int(header["DIMENSION"])
    except (KeyError, ValueError) as e:
        raise TsplibError(f"{p.name}: DIMENSION missing or not an integer") from e
    if dim < 1:
        raise TsplibError(f"{p.name}: DIMENSION = {dim}: must be >= 1")
    return dim


def _read(p: Path, section: str) -> tuple[dict[str, str], list[tuple[int, str]]]:
    try:
        lines = p.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as e:
        raise TsplibError(f"{p.name}: cannot read: {e}") from e
    header: dict[str, str] = {}
    body: list[tuple[int, str]] = []
    in_body = False
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if in_body:
            if line == "EOF" or (line[0].isalpha() and ":" in line):
                break
            body.append((lineno, line))
        elif line.startswith(section):
            in_body = True
        elif ":" in line:
            key, _, value = line.partition(":")
            header[key.strip().upper()] = value.strip()
        elif line == "EOF":
            break
    if not in_body:
        raise TsplibError(f"{p.name}: no {section}")
    if not body:
        raise TsplibError(f"{p.name}: empty {section}")
    return header, body
