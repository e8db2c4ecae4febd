"""Fixtures: a real Coax server on a free loopback port, and clients of it.

The binary is `$COAX_BIN`, else `target/release/coax` or `target/debug/coax` of the
repository that holds these tests. Set `COAX_REQUIRE_PLAN=1` to make a server
without `POST /v1/sessions/{id}/plan` a test failure instead of a skip.
"""

import os
from pathlib import Path

import pytest

from coax_client import Client, ParameterGrid, SessionConfig
from coax_client.server import BinaryNotFound, CoaxServer, find_binary

REPO_ROOT = Path(__file__).resolve().parents[3]


def require_plan() -> bool:
    return os.environ.get("COAX_REQUIRE_PLAN", "0") not in ("", "0", "false", "no")


@pytest.fixture(scope="session")
def coax_server():
    try:
        binary = find_binary(REPO_ROOT)
    except BinaryNotFound as e:
        pytest.fail(str(e), pytrace=False)
    with CoaxServer(binary) as server:
        yield server


@pytest.fixture(scope="session")
def base_url(coax_server):
    return coax_server.url


@pytest.fixture
def client(base_url):
    with Client(base_url, retries=2, backoff=0.01) as c:
        yield c


@pytest.fixture
def velocity_config():
    """Scenario 1's belief grid: 30 desired velocities 0…36 m/s."""
    return SessionConfig(parameters=[ParameterGrid("desired_velocity", 0.0, 36.0, 30)], dt=0.1)


@pytest.fixture
def session(client, velocity_config):
    view = client.create_session(velocity_config)
    yield view
    try:
        client.delete_session(view.id)
    except Exception:
        pass
