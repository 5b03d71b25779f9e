"""Fixtures for the autopilot tests (helpers live in ``autopilot_harness``)."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from autopilot_harness import Flight  # noqa: E402


@pytest.fixture
def flight() -> Flight:
    return Flight()
