"""PX4 SITL answers the conformance sessions as it did when they were pinned.

The sessions of ``tests/conformance`` (the same ones simlink is held to) run against a fresh PX4
at speed factor 5; every compared row is checked against ``px4_reference.PX4``, measured on the
PX4 version named there, with the row's tolerance. A PX4 upgrade that changes a behaviour fails
here, naming the rows. The GCS-link rows are checked only when 127.0.0.1:14550 is free (one PX4
at a time can send there).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "conformance"))
import conformance_rows as cr  # noqa: E402
import conformance_targets as ct  # noqa: E402
import px4_reference as ref  # noqa: E402

SPEED = float(os.environ.get("PX4_SIM_SPEED_FACTOR", "5"))


def _changed(flat: dict, names: list[str]) -> list[str]:
    return [n for n in names if not cr.compare(n, flat.get(n), ref.PX4[n])]


def test_px4_answers_every_row_as_pinned(px4_factory):
    """A row fails only when a second, fresh PX4 misses it too: PX4's own physics-driven values
    (a reposition's distance in a time window, the land detector's delay) sometimes fall just
    outside a pin in one run; a changed behaviour misses in both."""
    flat = cr.flatten(ct.observe_px4(SPEED, px4_factory))
    checked = [n for n in ref.PX4 if n not in cr.INFO_ONLY
               and (n in flat or not n.startswith("gcs."))]
    assert len(checked) > 100
    first = _changed(flat, checked)
    if not first:
        return
    again = cr.flatten(ct.observe_px4(SPEED, px4_factory))
    both = [n for n in _changed(again, first) if n in again or not n.startswith("gcs.")]
    assert both == [], "\n".join(
        f"{n}: now {flat.get(n)!r} then {again.get(n)!r}, pinned {ref.PX4[n]!r} "
        f"({cr.tolerance(n)})" for n in both)
