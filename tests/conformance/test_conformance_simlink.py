"""simlink answers the conformance sessions as PX4 SITL does, row by row (no PX4 needed).

The expected values are PX4's own, measured by ``bench/conformance.py --pin`` and written down in
``px4_reference.py`` (its header names the date and the PX4 version). Only the rows where simlink
was measured the same are pinned here (``SAME_ROWS``); every other row is listed, with its
reason, in ``docs/conformance.md`` (``conformance_rows.KNOWN_DIFFERENCES``). When simlink closes
a gap, rerun the bench with ``--pin`` and the row joins ``SAME_ROWS``. The same sessions run
against PX4 in ``tests/px4/test_px4_conformance.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conformance_rows as cr  # noqa: E402
import conformance_targets as ct  # noqa: E402
import px4_reference as ref  # noqa: E402

pytestmark = pytest.mark.slow   # one loopback session, about a minute of wall time


@pytest.fixture(scope="module")
def simlink_flat():
    return cr.flatten(ct.observe_simlink(speed=5.0))


@pytest.mark.parametrize("row", ref.SAME_ROWS)
def test_simlink_row_is_px4s(simlink_flat, row):
    assert row in simlink_flat, f"simlink's sessions no longer observe {row}"
    assert cr.compare(row, simlink_flat[row], ref.PX4[row]), (
        f"{row}: simlink {simlink_flat[row]!r}, PX4 {ref.PX4[row]!r} "
        f"(tolerance {cr.tolerance(row)})")


def test_every_row_not_pinned_is_a_listed_difference():
    """A row PX4 has that is neither pinned nor informational carries a reason in the report."""
    unexplained = [n for n in ref.PX4 if n not in ref.SAME_ROWS and n not in cr.INFO_ONLY
                   and not cr.reason(n)]
    assert unexplained == []
