"""Shared fixtures: paths to the bundled scenarios, a scenario-file writer."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import settings
from slow_tests import SLOW_TESTS

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"

# Hypothesis, deterministic by default: the README's `pytest -q` must pass every time on every
# machine, so every run draws the same examples (``derandomize``, no example database) -- in CI
# and out of it. Bounded: ``max_examples`` per test, the first bug reported only, and shrinking
# capped at SHRINK_S wall seconds (hypothesis's own cap is 5 minutes). No ``deadline``: it is a
# timing assertion, and this suite runs on shared 2-core machines.
# Random exploration is opt-in: HYPOTHESIS_PROFILE=explore draws new random examples on every
# run, EXPLORE_FACTOR times as many per test, and keeps failures in .hypothesis/ to replay them.
PROFILE_ENV = "HYPOTHESIS_PROFILE"
EXPLORE_FACTOR = 5
SHRINK_S = 60
settings.register_profile("ci", deadline=None, max_examples=40, derandomize=True, database=None,
                          report_multiple_bugs=False, print_blob=True)
settings.register_profile("explore", deadline=None, max_examples=40 * EXPLORE_FACTOR,
                          derandomize=False, report_multiple_bugs=False, print_blob=True)
PROFILE = os.environ.get(PROFILE_ENV, "ci")
settings.load_profile(PROFILE)

try:  # an internal of hypothesis, read when shrinking starts; absent in some versions
    from hypothesis.internal.conjecture import engine as _engine
    if hasattr(_engine, "MAX_SHRINKING_SECONDS"):
        _engine.MAX_SHRINKING_SECONDS = min(_engine.MAX_SHRINKING_SECONDS, SHRINK_S)
except ImportError:  # pragma: no cover
    pass


def _is_listed_slow(item) -> bool:
    path = item.nodeid.split("::", 1)[0]
    name = getattr(item, "originalname", item.name)
    callspec = getattr(item, "callspec", None)
    ids = set(callspec.id.split("-")) if callspec is not None else set()
    return any(path == f and (t is None or t == name) and (p is None or p in ids)
               for f, t, p, _ in SLOW_TESTS)


def pytest_collection_modifyitems(config, items):
    """Mark SLOW_TESTS ``slow``; under the explore profile, give every property test
    EXPLORE_FACTOR times the examples its own ``@settings(max_examples=...)`` asks for (that
    decorator overrides a profile)."""
    for item in items:
        if _is_listed_slow(item):
            item.add_marker(pytest.mark.slow)
    if PROFILE != "explore":
        return
    for item in items:
        fn = getattr(item, "obj", None)
        own = getattr(fn, "_hypothesis_internal_use_settings", None)
        if own is not None and getattr(fn, "is_hypothesis_test", False):
            fn._hypothesis_internal_use_settings = settings(
                own, max_examples=own.max_examples * EXPLORE_FACTOR, derandomize=False)


@pytest.fixture
def missions_dir() -> Path:
    return MISSIONS


@pytest.fixture
def write_scenario(tmp_path):
    """Write a scenario dict (or raw text) to a file and return its path."""
    def _write(data, name: str = "site.json") -> Path:
        p = tmp_path / name
        p.write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")
        return p
    return _write
