"""Synchronous and asynchronous clients of the Coax v1 HTTP API (docs/model.md §6).

Both clients have the same methods; the async one's are coroutines::

    with Client("http://127.0.0.1:8080") as coax:
        session = coax.create_session(SessionConfig(parameters=[...]))
        answer = coax.observe(session.id, Observation(...))

Errors: a non-2xx answer raises :class:`~coax_client.errors.ApiError` carrying the
problem document (``.status``, ``.problem``); a request that got no answer raises
:class:`~coax_client.errors.TransportError`.

Retries: reads (``GET``), observations and plans are retried on transport errors
and on 500/502/503/504, with exponential back-off. Retrying an observation is safe:
the body is serialised once and re-sent byte for byte, and the server answers a
re-sent last step with the same body with its stored answer (``applied: 0``)
without applying it twice. Plans do not change the session. Creating and deleting
a session are never retried (a lost answer to a create would leave a second
session behind).
"""

from __future__ import annotations

import asyncio
import json
import time
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Union

import httpx

from .errors import ApiError, TransportError
from .models import (
    Health,
    Observation,
    ObservationResponse,
    PlanRequest,
    PlanResponse,
    SessionConfig,
    SessionView,
    _Model,
)

__all__ = ["Client", "AsyncClient", "RETRY_STATUSES"]

#: Statuses after which a retry-safe request is sent again.
RETRY_STATUSES = frozenset({500, 502, 503, 504})

Body = Union[_Model, Mapping[str, Any]]


def _body_bytes(body: Body) -> bytes:
    obj = body.to_dict() if isinstance(body, _Model) else dict(body)
    # NaN and infinities are not JSON; refuse them here rather than send them.
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()


def _observation_body(observation: Union[Observation, Mapping[str, Any]]) -> bytes:
    return _body_bytes(observation)


def _batch_body(observations: Iterable[Union[Observation, Mapping[str, Any]]]) -> bytes:
    items = [o.to_dict() if isinstance(o, _Model) else dict(o) for o in observations]
    return json.dumps({"observations": items}, allow_nan=False, separators=(",", ":")).encode()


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
        headers: Optional[Mapping[str, str]] = None,
    ):
        if retries < 0:
            raise ValueError("retries must be >= 0")
        self.base_url = base_url.rstrip("/")
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self._headers = {"accept": "application/json, application/problem+json"}
        self._headers.update(headers or {})

    def _delay(self, attempt: int) -> float:
        return self.backoff * (2**attempt)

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
        headers: extra headers on every request.
        transport: an ``httpx`` transport, for tests.
    """

    def __init__(self, base_url: str, *, transport: Optional[httpx.BaseTransport] = None, **kwargs: Any):
        super().__init__(base_url, **kwargs)
        self._http = httpx.Client(
            base_url=self.base_url, timeout=self.timeout, headers=self._headers, transport=transport
        )

    # -- plumbing ---------------------------------------------------------

    def _request(self, method: str, path: str, content: Optional[bytes] = None, *, retry: bool) -> httpx.Response:
        headers = {"content-type": "application/json"} if content is not None else None
        attempts = 1 + (self.retries if retry else 0)
        for attempt in range(attempts):
            last = attempt == attempts - 1
            try:
                response = self._http.request(method, path, content=content, headers=headers)
            except httpx.TransportError as e:
                if last:
                    raise TransportError(f"{method} {self.base_url}{path}: {e!r}") from e
                time.sleep(self._delay(attempt))
                continue
            if response.status_code in RETRY_STATUSES and not last:
                time.sleep(self._delay(attempt))
                continue
            return self._check(response)
        raise AssertionError("unreachable")  # pragma: no cover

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
        return Health.from_dict(self._request("GET", "/healthz", retry=True).json())

    def readyz(self) -> Health:
        """``GET /readyz``: readiness (the session store answers); 503 raises ApiError."""
        return Health.from_dict(self._request("GET", "/readyz", retry=False).json())

    def metrics(self) -> str:
        """``GET /metrics``: Prometheus text."""
        return self._request("GET", "/metrics", retry=True).text

    def openapi(self) -> Dict[str, Any]:
        """``GET /openapi.json``: the server's OpenAPI document."""
        return self._request("GET", "/openapi.json", retry=True).json()

    # -- sessions ---------------------------------------------------------

    def create_session(self, config: Union[SessionConfig, Mapping[str, Any]]) -> SessionView:
        """``POST /v1/sessions``: create a session; the answer shows the effective
        configuration (every default filled in) and the initial belief. Not retried."""
        r = self._request("POST", "/v1/sessions", _body_bytes(config), retry=False)
        return SessionView.from_dict(r.json())

    def get_session(self, session_id: str) -> SessionView:
        """``GET /v1/sessions/{id}``: configuration, steps, belief, estimate, entropy."""
        return SessionView.from_dict(self._request("GET", _session_path(session_id), retry=True).json())

    def delete_session(self, session_id: str) -> None:
        """``DELETE /v1/sessions/{id}`` (204). Not retried."""
        self._request("DELETE", _session_path(session_id), retry=False)

    def observe(self, session_id: str, observation: Union[Observation, Mapping[str, Any]]) -> ObservationResponse:
        """``POST /v1/sessions/{id}/observations`` with one observation (retried safely)."""
        r = self._request("POST", _session_path(session_id, "/observations"), _observation_body(observation), retry=True)
        return ObservationResponse.from_dict(r.json())

    def observe_batch(
        self, session_id: str, observations: Sequence[Union[Observation, Mapping[str, Any]]]
    ) -> ObservationResponse:
        """``POST …/observations`` with ``{"observations": [...]}``: applied in order,
        all or nothing (retried safely)."""
        r = self._request("POST", _session_path(session_id, "/observations"), _batch_body(observations), retry=True)
        return ObservationResponse.from_dict(r.json())

    def plan(self, session_id: str, request: Union[PlanRequest, Mapping[str, Any]]) -> PlanResponse:
        """``POST /v1/sessions/{id}/plan``: plan from a state; does not change the
        session (retried)."""
        r = self._request("POST", _session_path(session_id, "/plan"), _body_bytes(request), retry=True)
        return PlanResponse.from_dict(r.json())


class AsyncClient(_Base):
    """The asyncio twin of :class:`Client` (``httpx.AsyncClient``); same arguments."""

    def __init__(self, base_url: str, *, transport: Optional[httpx.AsyncBaseTransport] = None, **kwargs: Any):
        super().__init__(base_url, **kwargs)
        self._http = httpx.AsyncClient(
            base_url=self.base_url, timeout=self.timeout, headers=self._headers, transport=transport
        )

    async def _request(
        self, method: str, path: str, content: Optional[bytes] = None, *, retry: bool
    ) -> httpx.Response:
        headers = {"content-type": "application/json"} if content is not None else None
        attempts = 1 + (self.retries if retry else 0)
        for attempt in range(attempts):
            last = attempt == attempts - 1
            try:
                response = await self._http.request(method, path, content=content, headers=headers)
            except httpx.TransportError as e:
                if last:
                    raise TransportError(f"{method} {self.base_url}{path}: {e!r}") from e
                await asyncio.sleep(self._delay(attempt))
                continue
            if response.status_code in RETRY_STATUSES and not last:
                await asyncio.sleep(self._delay(attempt))
                continue
            return self._check(response)
        raise AssertionError("unreachable")  # pragma: no cover

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> "AsyncClient":
        return self

    async def __aexit__(self, *exc: Any) -> None:
        await self.aclose()

    async def healthz(self) -> Health:
        """``GET /healthz``."""
        return Health.from_dict((await self._request("GET", "/healthz", retry=True)).json())

    async def readyz(self) -> Health:
        """``GET /readyz``."""
        return Health.from_dict((await self._request("GET", "/readyz", retry=False)).json())

    async def metrics(self) -> str:
        """``GET /metrics``."""
        return (await self._request("GET", "/metrics", retry=True)).text

    async def openapi(self) -> Dict[str, Any]:
        """``GET /openapi.json``."""
        return (await self._request("GET", "/openapi.json", retry=True)).json()

    async def create_session(self, config: Union[SessionConfig, Mapping[str, Any]]) -> SessionView:
        """``POST /v1/sessions`` (not retried)."""
        r = await self._request("POST", "/v1/sessions", _body_bytes(config), retry=False)
        return SessionView.from_dict(r.json())

    async def get_session(self, session_id: str) -> SessionView:
        """``GET /v1/sessions/{id}``."""
        r = await self._request("GET", _session_path(session_id), retry=True)
        return SessionView.from_dict(r.json())

    async def delete_session(self, session_id: str) -> None:
        """``DELETE /v1/sessions/{id}`` (not retried)."""
        await self._request("DELETE", _session_path(session_id), retry=False)

    async def observe(
        self, session_id: str, observation: Union[Observation, Mapping[str, Any]]
    ) -> ObservationResponse:
        """``POST …/observations`` with one observation (retried safely)."""
        r = await self._request(
            "POST", _session_path(session_id, "/observations"), _observation_body(observation), retry=True
        )
        return ObservationResponse.from_dict(r.json())

    async def observe_batch(
        self, session_id: str, observations: Sequence[Union[Observation, Mapping[str, Any]]]
    ) -> ObservationResponse:
        """``POST …/observations`` with a batch (retried safely)."""
        r = await self._request(
            "POST", _session_path(session_id, "/observations"), _batch_body(observations), retry=True
        )
        return ObservationResponse.from_dict(r.json())

    async def plan(self, session_id: str, request: Union[PlanRequest, Mapping[str, Any]]) -> PlanResponse:
        """``POST /v1/sessions/{id}/plan`` (retried)."""
        r = await self._request("POST", _session_path(session_id, "/plan"), _body_bytes(request), retry=True)
        return PlanResponse.from_dict(r.json())
