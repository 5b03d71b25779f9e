"""The test tiers stay true: every test listed in ``tests/slow_tests.py`` still exists."""

from __future__ import annotations

import re
from pathlib import Path

from slow_tests import SLOW_TESTS

ROOT = Path(__file__).resolve().parent.parent


def test_every_listed_slow_test_exists():
    for path, name, param, _seconds in SLOW_TESTS:
        text = (ROOT / path).read_text(encoding="utf-8")
        if name is not None:
            assert re.search(rf"^def {re.escape(name)}\(", text, re.M), f"{path}: no {name}"
        if param is not None:
            assert param in text, f"{path}: no parameter {param!r}"
