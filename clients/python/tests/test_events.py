"""Following a session's events (`Client.events`, `AsyncClient.events`) against the
real server: every event in order, `end` stops the iteration, a resume with
`last_event_id` after the client closed the stream, and an automatic reconnect
after the connection is cut in the middle of an event — no event lost, none
delivered twice — and `lagged` from a server whose buffer is smaller than what
the reader missed."""

import asyncio

import httpx
import pytest

from coax_client import (
    ApiError,
    AsyncClient,
    Client,
    EndEvent,
    EndReason,
    LaggedEvent,
    ObservationEvent,
    PlanEvent,
    PlanRequest,
)
from coax_client.server import CoaxServer, find_binary
from coax_client.sse import SseParser

from conftest import REPO_ROOT
from test_client import obs, state


def observations(events):
    return [(e.id, e.payload.step) for e in events if e.kind == "observation"]


def test_the_stream_has_every_observation_and_plan_in_order_and_ends_with_the_delete(client, velocity_config):
    view = client.create_session(velocity_config)
    with client.events(view.id) as stream:
        answer = client.observe(view.id, obs(0))
        client.observe_batch(view.id, [obs(1), obs(2)])
        plan = client.plan(view.id, PlanRequest(mode="probe", state=state(), horizon=2, hold=2))
        client.delete_session(view.id)
        events = list(stream)
    assert [e.kind for e in events] == ["observation"] * 3 + ["plan", "end"]
    assert [e.id for e in events] == [1, 2, 3, 4, 5]
    first = events[0].payload
    assert isinstance(first, ObservationEvent)
    assert first.step == 0 and first.belief == answer.belief and first.entropy == answer.entropy
    planned = events[3].payload
    assert isinstance(planned, PlanEvent) and planned.actions == plan.actions
    end = events[4].payload
    assert isinstance(end, EndEvent) and end.reason == EndReason.DELETED
    assert stream.last_event_id == 5 and stream.reconnects == 0


def test_a_closed_stream_resumes_with_last_event_id_without_loss_or_repeat(client, velocity_config):
    view = client.create_session(velocity_config)
    stream = client.events(view.id)
    for k in range(3):
        client.observe(view.id, obs(k))
    seen = [next(stream) for _ in range(2)]
    stream.close()
    assert observations(seen) == [(1, 0), (2, 1)]
    for k in range(3, 6):
        client.observe(view.id, obs(k))
    with client.events(view.id, last_event_id=stream.last_event_id) as resumed:
        again = [next(resumed) for _ in range(4)]
    assert observations(again) == [(3, 2), (4, 3), (5, 4), (6, 5)]
    client.delete_session(view.id)


class CutStream(httpx.SyncByteStream):
    """The first event stream's body, cut (as a dropped connection is) in the
    middle of its third event: after the third `data:` and ten bytes of it."""

    def __init__(self, inner):
        self.inner = inner

    def __iter__(self):
        got = b""
        for chunk in self.inner:
            at = _third_data(got + chunk)
            if at is not None:
                yield (got + chunk)[len(got):at]
                raise httpx.ReadError("cut by the test")
            got += chunk
            yield chunk

    def close(self):
        self.inner.close()


def _third_data(buffer):
    at = -1
    for _ in range(3):
        at = buffer.find(b"data:", at + 1)
        if at < 0:
            return None
    return at + 10 if len(buffer) >= at + 10 else None


class CutFirstStream(httpx.BaseTransport):
    def __init__(self):
        self.inner = httpx.HTTPTransport()
        self.streams = []

    def handle_request(self, request):
        response = self.inner.handle_request(request)
        if not request.url.path.endswith("/events"):
            return response
        self.streams.append(request.headers.get("last-event-id"))
        if len(self.streams) > 1:
            return response
        return httpx.Response(response.status_code, headers=response.headers,
                              stream=CutStream(response.stream), extensions=response.extensions)


def test_a_stream_cut_mid_event_reconnects_and_misses_or_repeats_nothing(base_url, client, velocity_config):
    view = client.create_session(velocity_config)
    transport = CutFirstStream()
    with Client(base_url, transport=transport, backoff=0.01) as follower:
        stream = follower.events(view.id)
        for k in range(6):
            client.observe(view.id, obs(k))
        got = [next(stream) for _ in range(6)]
        client.delete_session(view.id)
        rest = list(stream)
    assert observations(got) == [(k + 1, k) for k in range(6)]
    assert [e.kind for e in rest] == ["end"]
    # The second connection asked for what came after the second event.
    assert transport.streams == [None, "2"] and stream.reconnects == 1


def test_a_resume_past_the_buffer_gets_lagged_then_the_kept_events():
    with CoaxServer(find_binary(REPO_ROOT), args=["--event-buffer", "2"]) as server, Client(server.url) as coax:
        view = coax.create_session({"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]})
        with coax.events(view.id) as stream:
            coax.observe(view.id, obs(0))
            assert next(stream).id == 1
        for k in range(1, 6):
            coax.observe(view.id, obs(k))
        with coax.events(view.id, last_event_id=1) as resumed:
            lagged, *kept = [next(resumed) for _ in range(3)]
        assert lagged.kind == "lagged" and lagged.id is None
        assert isinstance(lagged.payload, LaggedEvent) and lagged.payload.skipped == 3
        assert observations(kept) == [(5, 4), (6, 5)]


def test_the_stream_of_an_unknown_session_is_a_404(client):
    with pytest.raises(ApiError) as e:
        client.events("00000000-0000-4000-8000-000000000000")
    assert e.value.status == 404


def test_a_session_deleted_while_the_stream_is_down_raises_404_at_the_reconnect(base_url, client, velocity_config):
    view = client.create_session(velocity_config)
    with Client(base_url, transport=CutFirstStream(), backoff=0.01) as follower:
        stream = follower.events(view.id)
        for k in range(3):
            client.observe(view.id, obs(k))
        got = [next(stream) for _ in range(2)]
        client.delete_session(view.id)
        with pytest.raises(ApiError) as e:
            next(stream)
    assert observations(got) == [(1, 0), (2, 1)] and e.value.status == 404


class AsyncCutStream(httpx.AsyncByteStream):
    def __init__(self, inner):
        self.inner = inner

    async def __aiter__(self):
        got = b""
        async for chunk in self.inner:
            at = _third_data(got + chunk)
            if at is not None:
                yield (got + chunk)[len(got):at]
                raise httpx.ReadError("cut by the test")
            got += chunk
            yield chunk

    async def aclose(self):
        await self.inner.aclose()


class AsyncCutFirstStream(httpx.AsyncBaseTransport):
    def __init__(self):
        self.inner = httpx.AsyncHTTPTransport()
        self.streams = []

    async def handle_async_request(self, request):
        response = await self.inner.handle_async_request(request)
        if not request.url.path.endswith("/events"):
            return response
        self.streams.append(request.headers.get("last-event-id"))
        if len(self.streams) > 1:
            return response
        return httpx.Response(response.status_code, headers=response.headers,
                              stream=AsyncCutStream(response.stream), extensions=response.extensions)


def test_the_async_stream_reconnects_after_a_cut_and_ends_with_the_delete(base_url, velocity_config):
    async def scenario():
        transport = AsyncCutFirstStream()
        async with AsyncClient(base_url) as coax, AsyncClient(base_url, transport=transport, backoff=0.01) as follower:
            view = await coax.create_session(velocity_config)
            async with await follower.events(view.id) as stream:
                for k in range(6):
                    await coax.observe(view.id, obs(k))
                events = [await stream.__anext__() for _ in range(6)]
                await coax.delete_session(view.id)
                events += [e async for e in stream]
            return transport.streams, stream.reconnects, events

    streams, reconnects, events = asyncio.run(scenario())
    assert observations(events) == [(k + 1, k) for k in range(6)]
    assert events[-1].kind == "end" and events[-1].payload.reason == EndReason.DELETED
    assert streams == [None, "2"] and reconnects == 1


def test_the_parser_keeps_an_id_only_with_its_complete_event():
    parser = SseParser()
    lines = [": keep-alive", "", "retry: 1500", "id: 7", "event: observation", 'data: {"step":', 'data: 3}', ""]
    out = [parser.feed(line) for line in lines]
    events = [e for e in out if e is not None]
    assert len(events) == 1 and events[0].id == 7 and events[0].data == {"step": 3}
    assert parser.retry_ms == 1500
    # A block without its blank line is not an event.
    assert parser.feed("id: 8") is None and parser.feed("data: {}") is None
