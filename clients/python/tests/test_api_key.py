"""API keys: ``Client(api_key=...)``, ``$COAX_API_KEY`` and the SUMO driver's
``--api-key`` against a server started with ``--api-keys``; without the key each
fails with a 401 that says so."""

import asyncio
import json

import pytest

from coax_client import ApiError, AsyncClient, Client, ParameterGrid, SessionConfig
from coax_client.server import CoaxServer, find_binary

from conftest import REPO_ROOT

KEY = "py-test-key"
CONFIG = SessionConfig(parameters=[ParameterGrid("desired_velocity", 0.0, 36.0, 30)])


@pytest.fixture(scope="module")
def keyed_url(tmp_path_factory):
    keys = tmp_path_factory.mktemp("keys") / "keys.txt"
    keys.write_text(f"py:{KEY}\n")
    with CoaxServer(find_binary(REPO_ROOT), args=["--api-keys", str(keys)]) as server:
        yield server.url


def test_without_a_key_every_v1_call_is_401(keyed_url, monkeypatch):
    monkeypatch.delenv("COAX_API_KEY", raising=False)
    with Client(keyed_url) as coax:
        with pytest.raises(ApiError) as e:
            coax.create_session(CONFIG)
    assert e.value.status == 401 and "API key" in str(e.value)


def test_api_key_lets_the_client_in(keyed_url, monkeypatch):
    monkeypatch.delenv("COAX_API_KEY", raising=False)
    with Client(keyed_url, api_key=KEY) as coax:
        view = coax.create_session(CONFIG)
        assert coax.get_session(view.id).id == view.id
        coax.delete_session(view.id)
    with Client(keyed_url, api_key="wrong") as coax:
        with pytest.raises(ApiError) as e:
            coax.create_session(CONFIG)
        assert e.value.status == 401


def test_the_key_is_read_from_coax_api_key_and_an_explicit_one_wins(keyed_url, monkeypatch):
    monkeypatch.setenv("COAX_API_KEY", KEY)
    with Client(keyed_url) as coax:
        coax.delete_session(coax.create_session(CONFIG).id)
    with Client(keyed_url, api_key="wrong") as coax:
        with pytest.raises(ApiError) as e:
            coax.create_session(CONFIG)
        assert e.value.status == 401


def test_the_async_client_takes_the_key_too(keyed_url, monkeypatch):
    monkeypatch.delenv("COAX_API_KEY", raising=False)

    async def go():
        async with AsyncClient(keyed_url, api_key=KEY) as coax:
            view = await coax.create_session(CONFIG)
            await coax.delete_session(view.id)
        async with AsyncClient(keyed_url) as coax:
            with pytest.raises(ApiError) as e:
                await coax.create_session(CONFIG)
            assert e.value.status == 401

    asyncio.run(go())


def test_the_sumo_driver_without_the_key_stops_at_once_naming_it(keyed_url, monkeypatch, tmp_path, capsys):
    from coax_client.sumo.__main__ import main

    monkeypatch.delenv("COAX_API_KEY", raising=False)
    out = tmp_path / "out"
    code = main(["scenario1", "--server", keyed_url, "--duration", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert "401" in err and "--api-key" in err and "COAX_API_KEY" in err, err
    assert not out.exists(), "it ran SUMO anyway"
    code = main(["scenario1", "--server", keyed_url, "--duration", "1", "--out", str(out), "--api-key", "wrong"])
    err = capsys.readouterr().err
    assert code == 1 and "refused the API key" in err and "wrong" not in err, err


@pytest.mark.sumo
def test_the_sumo_driver_runs_with_api_key_and_with_coax_api_key(keyed_url, monkeypatch, tmp_path):
    from coax_client.sumo.__main__ import main

    monkeypatch.delenv("COAX_API_KEY", raising=False)
    one = tmp_path / "one"
    assert main(["scenario1", "--server", keyed_url, "--duration", "1", "--out", str(one), "--api-key", KEY]) == 0
    assert json.loads((one / "scenario1.json").read_text())["steps"] >= 9
    # The population study's runs (each its own client) carry the key too, and the
    # recorded command does not.
    monkeypatch.setenv("COAX_API_KEY", KEY)
    pop = tmp_path / "pop"
    assert main(["scenario1", "--server", keyed_url, "--duration", "1", "--humans", "1", "--out", str(pop),
                 "--api-key", KEY]) == 0
    doc = json.loads((pop / "population.json").read_text())
    assert all(r["failure"] is None for r in doc["runs"]), doc["runs"]
    assert KEY not in (pop / "population.json").read_text() and KEY not in (pop / "population.md").read_text()
