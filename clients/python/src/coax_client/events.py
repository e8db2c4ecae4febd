"""Following a session's events (``GET /v1/sessions/{id}/events``): an iterator
(:class:`EventStream`, and :class:`AsyncEventStream` for asyncio) that reconnects
by itself and resumes with ``Last-Event-ID``.

The stream is opened when it is made, so every event after that moment is
delivered (the server sends nothing earlier unless asked with
``last_event_id``). When the connection drops, the server closes it without
``end``, or nothing (not even the server's keep-alive comment, every 15 s) comes
for ``idle_timeout`` seconds, it reconnects, after the server's ``retry`` if it
sent one, asking for the events after the last one delivered: the server replays
those it still keeps (its ``--event-buffer``), so none is lost or delivered twice;
those it no longer keeps come as one ``lagged`` event with their number.
Connecting is retried like a read of the client (its ``retries``, ``backoff`` and
``Retry-After`` rules); past them the error is raised: :class:`TransportError`,
or :class:`ApiError` (a 404 when the session is gone meanwhile). After ``end``
(the session deleted or expired) the iteration stops.
"""

from __future__ import annotations

import asyncio
import time
from typing import TYPE_CHECKING, AsyncIterator, Dict, Iterator, Optional

import httpx

from .errors import ApiError, TransportError
from .sse import Event, SseParser

if TYPE_CHECKING:
    from .client import AsyncClient, Client

__all__ = ["EventStream", "AsyncEventStream", "IDLE_TIMEOUT"]

#: Seconds without a byte after which a stream is taken for dead and reopened:
#: three of the server's 15 s keep-alive periods.
IDLE_TIMEOUT = 45.0


class _Follow:
    """What both streams share: the request, the resume point, the parser."""

    def __init__(self, path: str, last_event_id: Optional[int], idle_timeout: float, timeout: float):
        if last_event_id is not None and last_event_id < 0:
            raise ValueError("last_event_id must be >= 0")
        if not idle_timeout > 0:
            raise ValueError("idle_timeout must be > 0")
        self.path = path
        #: The id of the last event delivered (or the one given to resume after).
        self.last_event_id = last_event_id
        #: How many times the stream has been reopened.
        self.reconnects = 0
        self.ended = False
        self._parser = SseParser()
        self._timeout = httpx.Timeout(timeout, read=idle_timeout)

    def headers(self) -> Dict[str, str]:
        headers = {"accept": "text/event-stream"}
        if self.last_event_id is not None:
            headers["last-event-id"] = str(self.last_event_id)
        return headers

    def take(self, line: str) -> Optional[Event]:
        event = self._parser.feed(line)
        if event is None:
            return None
        if event.id is not None:
            self.last_event_id = event.id
        if event.kind == "end":
            self.ended = True
        return event

    def pause(self) -> float:
        """Forgets a block cut off mid-way and says how many seconds to wait before
        reopening: the server's ``retry``, else none (connecting is retried with
        back-off anyway)."""
        retry = self._parser.retry_ms
        self._parser = SseParser()
        self._parser.retry_ms = retry
        return (retry or 0) / 1000.0


class EventStream(_Follow):
    """Iterates over a session's :class:`~coax_client.sse.Event` s (module docs);
    made by :meth:`Client.events`. Close it (or use it as a context manager) to
    stop following."""

    def __init__(self, client: "Client", path: str, last_event_id: Optional[int], idle_timeout: float):
        super().__init__(path, last_event_id, idle_timeout, client.timeout)
        self._client = client
        self._response: Optional[httpx.Response] = None
        self._lines: Optional[Iterator[str]] = None
        self._connect()

    def _connect(self) -> None:
        client = self._client
        attempt = 0
        while True:
            request = client._http.build_request("GET", self.path, headers=self.headers(), timeout=self._timeout)
            try:
                response = client._http.send(request, stream=True)
            except httpx.TransportError as e:
                wait = client._wait_before_retry(None, e, attempt, "safe")
                if wait is None:
                    raise TransportError(f"GET {client.base_url}{self.path}: {e!r}") from e
            else:
                if response.status_code < 400:
                    self._response, self._lines = response, response.iter_lines()
                    return
                response.read()
                response.close()
                wait = client._wait_before_retry(response, None, attempt, "safe")
                if wait is None:
                    raise ApiError.from_response(response)
            time.sleep(wait)
            attempt += 1

    def _drop(self) -> None:
        if self._response is not None:
            self._response.close()
        self._response = self._lines = None

    def __iter__(self) -> "EventStream":
        return self

    def __next__(self) -> Event:
        while not self.ended:
            if self._lines is None:
                time.sleep(self.pause())
                self.reconnects += 1
                self._connect()
            assert self._lines is not None
            try:
                for line in self._lines:
                    event = self.take(line)
                    if event is not None:
                        if self.ended:
                            self._drop()
                        return event
            except httpx.TransportError:
                pass  # dropped (or idle past idle_timeout): reopen from the last id
            self._drop()
        raise StopIteration

    def close(self) -> None:
        """Stop following: closes the connection."""
        self.ended = True
        self._drop()

    def __enter__(self) -> "EventStream":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class AsyncEventStream(_Follow):
    """The asyncio twin of :class:`EventStream`: ``async for event in stream``;
    made (and connected) by ``await AsyncClient.events(...)``."""

    def __init__(self, client: "AsyncClient", path: str, last_event_id: Optional[int], idle_timeout: float):
        super().__init__(path, last_event_id, idle_timeout, client.timeout)
        self._client = client
        self._response: Optional[httpx.Response] = None
        self._lines: Optional[AsyncIterator[str]] = None

    async def connect(self) -> "AsyncEventStream":
        client = self._client
        attempt = 0
        while True:
            request = client._http.build_request("GET", self.path, headers=self.headers(), timeout=self._timeout)
            try:
                response = await client._http.send(request, stream=True)
            except httpx.TransportError as e:
                wait = client._wait_before_retry(None, e, attempt, "safe")
                if wait is None:
                    raise TransportError(f"GET {client.base_url}{self.path}: {e!r}") from e
            else:
                if response.status_code < 400:
                    self._response, self._lines = response, response.aiter_lines()
                    return self
                await response.aread()
                await response.aclose()
                wait = client._wait_before_retry(response, None, attempt, "safe")
                if wait is None:
                    raise ApiError.from_response(response)
            await asyncio.sleep(wait)
            attempt += 1

    async def _drop(self) -> None:
        if self._response is not None:
            await self._response.aclose()
        self._response = self._lines = None

    def __aiter__(self) -> "AsyncEventStream":
        return self

    async def __anext__(self) -> Event:
        while not self.ended:
            if self._lines is None:
                await asyncio.sleep(self.pause())
                self.reconnects += 1
                await self.connect()
            assert self._lines is not None
            try:
                async for line in self._lines:
                    event = self.take(line)
                    if event is not None:
                        if self.ended:
                            await self._drop()
                        return event
            except httpx.TransportError:
                pass  # dropped (or idle past idle_timeout): reopen from the last id
            await self._drop()
        raise StopAsyncIteration

    async def aclose(self) -> None:
        """Stop following: closes the connection."""
        self.ended = True
        await self._drop()

    async def __aenter__(self) -> "AsyncEventStream":
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()
