"""Fixtures for the MAVLink face's tests (helpers live in ``mavlink_client``: conftest modules
share one module name, so tests import helpers from uniquely named modules)."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from mavlink_client import Client, make_server  # noqa: E402


@pytest.fixture
def served():
    srv = make_server().start()
    client = Client(srv.ports[0])
    try:
        yield srv, client
    finally:
        client.close()
        srv.stop()
