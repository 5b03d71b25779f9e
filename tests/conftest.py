"""Shared fixtures: paths to the bundled scenarios, a scenario-file writer."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"

settings.register_profile("ci", deadline=None, max_examples=40, derandomize=True)
settings.register_profile("dev", deadline=None, max_examples=40)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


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
