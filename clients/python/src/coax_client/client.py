"""Synchronous and asynchronous clients of the Coax v1 HTTP API (docs/model.md §6).

Both clients have the same methods; the async one's are coroutines::

    with Client("http://127.0.0.1:8080") as coax:
        session = coax.create_session(SessionConfig(parameters=[...]))
        answer = coax.observe(session.id, Observation(...))

Errors: a non-2xx answer raises :class:`~coax_client.errors.ApiError` carrying the
problem document (``.status``, ``.problem``); a request that got no answer raises
:class:`~coax_client.errors.TransportError`.

API keys: against a server started with ``--api-keys``, pass ``api_key=`` (or set
``COAX_API_KEY``); every request then carries ``Authorization: Bearer KEY``.

Retries: reads (``GET``) and observations are retried on transport errors and on
429/500/502/503/504, with exponential back-off from ``backoff``; when the answer
has ``Retry-After`` the client waits that long instead (the server asks for whole
seconds), up to ``max_retry_after`` (5 s): an answer asking for more is raised at
once rather than waited for. Retrying an observation is safe: the body is
serialised once and re-sent byte for byte, and the server answers a re-sent last
step with the same body with its stored answer (``applied: 0``) without applying it
twice.

Plans are costly, so a plan is re-sent only when it did not run: the server
refused it with ``Retry-After`` (planner queue full, store unavailable, rate
limit) or the connection was never made. A plan that hit the server's request
timeout (503 without ``Retry-After``), a 500/502/504, or this client's own
timeout is raised, never run again. Creating and deleting a session are never
retried (a lost answer to a create would leave a second session behind).
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import time
from typing import Any, AsyncIterator, Dict, Iterable, Iterator, Literal, Mapping, Optional, Sequence, Union

import httpx

from .errors import ApiError, TransportError
from .events import IDLE_TIMEOUT, AsyncEventStream, EventStream
from .models import (
    Health,
    Observation,
    ObservationResponse,
    PlanRequest,
    PlanResponse,
    SessionConfig,
    SessionList,
    SessionListItem,
    SessionView,
    _Model,
)

__all__ = ["Client", "AsyncClient", "RETRY_STATUSES", "MAX_RETRY_AFTER", "API_KEY_ENV"]

#: Statuses after which a retry-safe request is sent again.
RETRY_STATUSES = frozenset({429, 500, 502, 503, 504})

#: Longest ``Retry-After`` the client waits by default, s (``max_retry_after=``).
MAX_RETRY_AFTER = 5.0

#: The environment variable an API key is read from when ``api_key`` is not given.
API_KEY_ENV = "COAX_API_KEY"

Body = Union[_Model, Mapping[str, Any]]


def _non_finite_field(value: Any, path: str = "") -> Optional[str]:
    """The dotted path (``state.vehicles[1].v``) of the first NaN or infinity in a
    JSON-ready value, or ``None``."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (path or "(the body)")
    if isinstance(value, Mapping):
        for k, v in value.items():
            found = _non_finite_field(v, f"{path}.{k}" if path else str(k))
            if found:
                return found
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = _non_finite_field(v, f"{path}[{i}]")
            if found:
                return found
    return None


def _dumps(obj: Any) -> bytes:
    # NaN and infinities are not JSON: refuse them here, naming the field, rather
    # than send them.
    field = _non_finite_field(obj)
    if field is not None:
        raise ValueError(f"{field}: NaN and infinities cannot be sent (JSON has no such numbers)")
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()


def _body_bytes(body: Body) -> bytes:
    return _dumps(body.to_dict() if isinstance(body, _Model) else dict(body))


def _observation_body(observation: Union[Observation, Mapping[str, Any]]) -> bytes:
    return _body_bytes(observation)


def _batch_body(observations: Iterable[Union[Observation, Mapping[str, Any]]]) -> bytes:
    items = [o.to_dict() if isinstance(o, _Model) else dict(o) for o in observations]
    return _dumps({"observations": items})


def _retry_after(response: httpx.Response) -> Optional[float]:
    """``Retry-After`` in seconds (the delta form; an HTTP date counts as absent)."""
    value = response.headers.get("retry-after")
    if value is None:
        return None
    try:
        seconds = float(value)
    except ValueError:
        return None
    return seconds if math.isfinite(seconds) and seconds >= 0 else None


# When a request is retried (module docs): ``"safe"`` for reads and observations,
# ``"plan"`` for plans, ``"never"`` for creating and deleting.
_Retry = Literal["safe", "plan", "never"]


def _page_params(limit: Optional[int], cursor: Optional[str]) -> Dict[str, Union[str, int]]:
    params: Dict[str, Union[str, int]] = {}
    if limit is not None:
        params["limit"] = limit
    if cursor is not None:
        params["cursor"] = cursor
    return params


def _session_path(session_id: str, suffix: str = "") -> str:
    if not session_id or "/" in session_id:
        raise ValueError(f"not a session id: {session_id!r}")
    return f"/v1/sessions/{session_id}{suffix}"


class _Base:
    def __init__(
        self,
        base_url: str,
        *,
        timeout: float = 30.0,
        retries: int = 3,
        backoff: float = 0.05,
        max_retry_after: float = MAX_RETRY_AFTER,
        api_key: Optional[str] = None,
        headers: Optional[Mapping[str, str]] = None,
    ):
        if retries < 0:
            raise ValueError("retries must be >= 0")
        if not (max_retry_after >= 0 and math.isfinite(max_retry_after)):
            raise ValueError("max_retry_after must be a finite number >= 0")
        self.base_url = base_url.rstrip("/")
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.max_retry_after = max_retry_after
        self._headers = {"accept": "application/json, application/problem+json"}
        key = api_key if api_key is not None else os.environ.get(API_KEY_ENV)
        if key:
            self._headers["authorization"] = f"Bearer {key}"
        self._headers.update(headers or {})

    def _wait_before_retry(
        self, response: Optional[httpx.Response], error: Optional[httpx.TransportError],
        attempt: int, retry: _Retry,
    ) -> Optional[float]:
        """How long to wait before sending the request again, or ``None`` to stop
        (module docs): the back-off, or the answer's ``Retry-After`` when it asks."""
        if retry == "never" or attempt >= self.retries:
            return None
        backoff = self.backoff * 2.0**attempt
        if error is not None:
            # A plan whose connection was made may be running: never run it twice.
            if retry == "plan" and not isinstance(error, (httpx.ConnectError, httpx.ConnectTimeout)):
                return None
            return backoff
        assert response is not None
        if response.status_code not in RETRY_STATUSES:
            return None
        asked = _retry_after(response)
        if retry == "plan" and asked is None:
            return None  # the request timeout's 503, or a 5xx after the plan started
        if asked is None:
            return backoff
        return max(asked, backoff) if asked <= self.max_retry_after else None

    @staticmethod
    def _check(response: httpx.Response) -> httpx.Response:
        if response.status_code >= 400:
            raise ApiError.from_response(response)
        return response


class Client(_Base):
    """Blocking client (one ``httpx.Client`` with connection keep-alive).

    Args:
        base_url: e.g. ``"http://127.0.0.1:8080"``.
        timeout: per-request timeout, s.
        retries: extra attempts of a retry-safe request (module docs).
        backoff: first retry delay, s; doubled each further attempt.
        max_retry_after: longest ``Retry-After`` waited for, s; an answer asking
            for more is raised (default :data:`MAX_RETRY_AFTER`, 5 s).
        api_key: sent as ``Authorization: Bearer``; default ``$COAX_API_KEY``,
            none when that is unset or empty.
        headers: extra headers on every request.
        transport: an ``httpx`` transport, for tests.
    """

    def __init__(self, base_url: str, *, transport: Optional[httpx.BaseTransport] = None, **kwargs: Any):
        super().__init__(base_url, **kwargs)
        self._http = httpx.Client(
            base_url=self.base_url, timeout=self.timeout, headers=self._headers, transport=transport
        )

    # -- plumbing ---------------------------------------------------------

    def _request(
        self, method: str, path: str, content: Optional[bytes] = None, *, retry: _Retry,
        params: Optional[Mapping[str, Union[str, int]]] = None,
    ) -> httpx.Response:
        headers = {"content-type": "application/json"} if content is not None else None
        attempt = 0
        while True:
            try:
                response = self._http.request(method, path, content=content, headers=headers, params=params)
            except httpx.TransportError as e:
                wait = self._wait_before_retry(None, e, attempt, retry)
                if wait is None:
                    raise TransportError(f"{method} {self.base_url}{path}: {e!r}") from e
            else:
                wait = self._wait_before_retry(response, None, attempt, retry)
                if wait is None:
                    return self._check(response)
            time.sleep(wait)
            attempt += 1

    def close(self) -> None:
        """Close the connection pool."""
        self._http.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- operations -------------------------------------------------------

    def healthz(self) -> Health:
        """``GET /healthz``: liveness."""
        return Health.from_dict(self._request("GET", "/healthz", retry="safe").json())

    def readyz(self) -> Health:
        """``GET /readyz``: readiness (the session store answers); 503 raises ApiError."""
        return Health.from_dict(self._request("GET", "/readyz", retry="never").json())

    def metrics(self) -> str:
        """``GET /metrics``: Prometheus text."""
        return self._request("GET", "/metrics", retry="safe").text

    def openapi(self) -> Dict[str, Any]:
        """``GET /openapi.json``: the server's OpenAPI document."""
        doc: Dict[str, Any] = self._request("GET", "/openapi.json", retry="safe").json()
        return doc

    # -- sessions ---------------------------------------------------------

    def create_session(self, config: Union[SessionConfig, Mapping[str, Any]]) -> SessionView:
        """``POST /v1/sessions``: create a session; the answer shows the effective
        configuration (every default filled in) and the initial belief. Not retried."""
        r = self._request("POST", "/v1/sessions", _body_bytes(config), retry="never")
        return SessionView.from_dict(r.json())

    def list_sessions(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> SessionList:
        """``GET /v1/sessions``: one page of the caller's sessions, newest first
        (``limit`` 1…500, the server's default 50; ``cursor``: the previous page's
        ``next_cursor``). Renews no session."""
        r = self._request("GET", "/v1/sessions", retry="safe", params=_page_params(limit, cursor))
        return SessionList.from_dict(r.json())

    def iter_sessions(self, limit: Optional[int] = None) -> Iterator[SessionListItem]:
        """Every session of the caller, newest first, fetched a page of ``limit``
        at a time as the iteration needs them."""
        cursor: Optional[str] = None
        while True:
            page = self.list_sessions(limit, cursor)
            yield from page.sessions
            if page.next_cursor is None:
                return
            cursor = page.next_cursor

    def events(
        self, session_id: str, last_event_id: Optional[int] = None, *, idle_timeout: float = IDLE_TIMEOUT
    ) -> EventStream:
        """``GET /v1/sessions/{id}/events``: follow the session's events
        (:mod:`coax_client.events`: opened now, reconnects with
        ``Last-Event-ID``, stops after ``end``). ``last_event_id`` resumes after
        that event. Use as a context manager, or ``close()`` it."""
        return EventStream(self, _session_path(session_id, "/events"), last_event_id, idle_timeout)

    def get_session(self, session_id: str) -> SessionView:
        """``GET /v1/sessions/{id}``: configuration, steps, belief, estimate, entropy."""
        return SessionView.from_dict(self._request("GET", _session_path(session_id), retry="safe").json())

    def delete_session(self, session_id: str) -> None:
        """``DELETE /v1/sessions/{id}`` (204). Not retried."""
        self._request("DELETE", _session_path(session_id), retry="never")

    def observe(self, session_id: str, observation: Union[Observation, Mapping[str, Any]]) -> ObservationResponse:
        """``POST /v1/sessions/{id}/observations`` with one observation (retried safely)."""
        r = self._request("POST", _session_path(session_id, "/observations"), _observation_body(observation), retry="safe")
        return ObservationResponse.from_dict(r.json())

    def observe_batch(
        self, session_id: str, observations: Sequence[Union[Observation, Mapping[str, Any]]]
    ) -> ObservationResponse:
        """``POST …/observations`` with ``{"observations": [...]}``: applied in order,
        all or nothing (retried safely)."""
        r = self._request("POST", _session_path(session_id, "/observations"), _batch_body(observations), retry="safe")
        return ObservationResponse.from_dict(r.json())

    def plan(self, session_id: str, request: Union[PlanRequest, Mapping[str, Any]]) -> PlanResponse:
        """``POST /v1/sessions/{id}/plan``: plan from a state; does not change the
        session (retried)."""
        r = self._request("POST", _session_path(session_id, "/plan"), _body_bytes(request), retry="plan")
        return PlanResponse.from_dict(r.json())


class AsyncClient(_Base):
    """The asyncio twin of :class:`Client` (``httpx.AsyncClient``); same arguments."""

    def __init__(self, base_url: str, *, transport: Optional[httpx.AsyncBaseTransport] = None, **kwargs: Any):
        super().__init__(base_url, **kwargs)
        self._http = httpx.AsyncClient(
            base_url=self.base_url, timeout=self.timeout, headers=self._headers, transport=transport
        )

    async def _request(
        self, method: str, path: str, content: Optional[bytes] = None, *, retry: _Retry,
        params: Optional[Mapping[str, Union[str, int]]] = None,
    ) -> httpx.Response:
        headers = {"content-type": "application/json"} if content is not None else None
        attempt = 0
        while True:
            try:
                response = await self._http.request(method, path, content=content, headers=headers, params=params)
            except httpx.TransportError as e:
                wait = self._wait_before_retry(None, e, attempt, retry)
                if wait is None:
                    raise TransportError(f"{method} {self.base_url}{path}: {e!r}") from e
            else:
                wait = self._wait_before_retry(response, None, attempt, retry)
                if wait is None:
                    return self._check(response)
            await asyncio.sleep(wait)
            attempt += 1

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> "AsyncClient":
        return self

    async def __aexit__(self, *exc: Any) -> None:
        await self.aclose()

    async def healthz(self) -> Health:
        """``GET /healthz``."""
        return Health.from_dict((await self._request("GET", "/healthz", retry="safe")).json())

    async def readyz(self) -> Health:
        """``GET /readyz``."""
        return Health.from_dict((await self._request("GET", "/readyz", retry="never")).json())

    async def metrics(self) -> str:
        """``GET /metrics``."""
        return (await self._request("GET", "/metrics", retry="safe")).text

    async def openapi(self) -> Dict[str, Any]:
        """``GET /openapi.json``."""
        doc: Dict[str, Any] = (await self._request("GET", "/openapi.json", retry="safe")).json()
        return doc

    async def create_session(self, config: Union[SessionConfig, Mapping[str, Any]]) -> SessionView:
        """``POST /v1/sessions`` (not retried)."""
        r = await self._request("POST", "/v1/sessions", _body_bytes(config), retry="never")
        return SessionView.from_dict(r.json())

    async def list_sessions(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> SessionList:
        """``GET /v1/sessions``: one page (see :meth:`Client.list_sessions`)."""
        r = await self._request("GET", "/v1/sessions", retry="safe", params=_page_params(limit, cursor))
        return SessionList.from_dict(r.json())

    async def iter_sessions(self, limit: Optional[int] = None) -> AsyncIterator[SessionListItem]:
        """Every session of the caller, newest first, a page at a time
        (``async for s in coax.iter_sessions()``)."""
        cursor: Optional[str] = None
        while True:
            page = await self.list_sessions(limit, cursor)
            for s in page.sessions:
                yield s
            if page.next_cursor is None:
                return
            cursor = page.next_cursor

    async def events(
        self, session_id: str, last_event_id: Optional[int] = None, *, idle_timeout: float = IDLE_TIMEOUT
    ) -> AsyncEventStream:
        """``GET /v1/sessions/{id}/events``, opened before it returns (see
        :meth:`Client.events`): ``async with await coax.events(id) as stream:
        async for event in stream: ...``."""
        stream = AsyncEventStream(self, _session_path(session_id, "/events"), last_event_id, idle_timeout)
        return await stream.connect()

    async def get_session(self, session_id: str) -> SessionView:
        """``GET /v1/sessions/{id}``."""
        r = await self._request("GET", _session_path(session_id), retry="safe")
        return SessionView.from_dict(r.json())

    async def delete_session(self, session_id: str) -> None:
        """``DELETE /v1/sessions/{id}`` (not retried)."""
        await self._request("DELETE", _session_path(session_id), retry="never")

    async def observe(
        self, session_id: str, observation: Union[Observation, Mapping[str, Any]]
    ) -> ObservationResponse:
        """``POST …/observations`` with one observation (retried safely)."""
        r = await self._request(
            "POST", _session_path(session_id, "/observations"), _observation_body(observation), retry="safe"
        )
        return ObservationResponse.from_dict(r.json())

    async def observe_batch(
        self, session_id: str, observations: Sequence[Union[Observation, Mapping[str, Any]]]
    ) -> ObservationResponse:
        """``POST …/observations`` with a batch (retried safely)."""
        r = await self._request(
            "POST", _session_path(session_id, "/observations"), _batch_body(observations), retry="safe"
        )
        return ObservationResponse.from_dict(r.json())

    async def plan(self, session_id: str, request: Union[PlanRequest, Mapping[str, Any]]) -> PlanResponse:
        """``POST /v1/sessions/{id}/plan`` (retried)."""
        r = await self._request("POST", _session_path(session_id, "/plan"), _body_bytes(request), retry="plan")
        return PlanResponse.from_dict(r.json())
