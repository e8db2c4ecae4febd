"""The async client against the same server (plain asyncio.run, no plugin)."""

import asyncio

import httpx
import pytest

from coax_client import ApiError, AsyncClient

from test_client import obs


def test_the_async_client_creates_observes_retries_and_deletes(base_url, velocity_config):
    async def scenario():
        async with AsyncClient(base_url) as coax:
            assert (await coax.healthz()).status == "ok"
            view = await coax.create_session(velocity_config)
            first = await coax.observe(view.id, obs(0))
            replay = await coax.observe(view.id, obs(0))
            batch = await coax.observe_batch(view.id, [obs(1), obs(2)])
            got = await coax.get_session(view.id)
            await coax.delete_session(view.id)
            with pytest.raises(ApiError) as e:
                await coax.get_session(view.id)
            return first, replay, batch, got, e.value

    first, replay, batch, got, missing = asyncio.run(scenario())
    assert first.applied == 1 and replay.applied == 0 and replay.belief == first.belief
    assert batch.applied == 2 and got.steps == 3 and got.last_step == 2
    assert missing.status == 404


class Flaky503(httpx.AsyncBaseTransport):
    def __init__(self):
        self.inner = httpx.AsyncHTTPTransport()
        self.sent = 0

    async def handle_async_request(self, request):
        self.sent += 1
        if self.sent == 1:
            return httpx.Response(503, json={"type": "about:blank", "title": "busy", "status": 503, "detail": ""})
        return await self.inner.handle_async_request(request)


def test_the_async_client_retries_a_503_observation(base_url, velocity_config):
    async def scenario():
        transport = Flaky503()
        async with AsyncClient(base_url) as plain, AsyncClient(base_url, transport=transport, backoff=0.001) as flaky:
            view = await plain.create_session(velocity_config)
            answer = await flaky.observe(view.id, obs(0))
            await plain.delete_session(view.id)
            return transport.sent, answer

    sent, answer = asyncio.run(scenario())
    assert sent == 2 and answer.applied == 1


def test_concurrent_sessions_do_not_interfere(base_url, velocity_config):
    async def one(coax, u_h):
        view = await coax.create_session(velocity_config)
        for k in range(10):
            last = await coax.observe(view.id, obs(k, u_h=u_h))
        await coax.delete_session(view.id)
        return last.estimate.mean["desired_velocity"]

    async def scenario():
        async with AsyncClient(base_url) as coax:
            return await asyncio.gather(one(coax, 0.5), one(coax, -0.5), one(coax, 0.5))

    fast, slow, fast_again = asyncio.run(scenario())
    assert fast == fast_again and fast > slow
