"""Exceptions raised by the Coax client."""

from __future__ import annotations

from typing import Any, List, Optional

from .models import FieldError, Problem

__all__ = ["CoaxError", "ApiError", "TransportError"]


class CoaxError(Exception):
    """Base class of every error this client raises."""


class ApiError(CoaxError):
    """The server answered with an error status.

    Attributes:
        status: the HTTP status code (e.g. 404, 409, 422).
        problem: the server's RFC 9457 problem document; when the body was not a
            problem document, one is synthesised from the status and the raw text.
        method, url: the request that failed.
    """

    def __init__(self, status: int, problem: Problem, method: str = "", url: str = ""):
        self.status = status
        self.problem = problem
        self.method = method
        self.url = url
        where = f"{method} {url}: " if method else ""
        fields = "; ".join(f"{e.field}: {e.message}" for e in problem.errors)
        text = f"{where}{status} {problem.title}"
        if problem.detail:
            text += f" — {problem.detail}"
        if fields:
            text += f" [{fields}]"
        super().__init__(text)

    @property
    def detail(self) -> str:
        return self.problem.detail

    @property
    def errors(self) -> List[FieldError]:
        """Per-field validation errors (``[FieldError(field, message)]``)."""
        return self.problem.errors

    @classmethod
    def from_response(cls, response: Any) -> "ApiError":
        """Build from an ``httpx.Response`` with an error status."""
        problem: Optional[Problem] = None
        try:
            body = response.json()
            if isinstance(body, dict):
                problem = Problem.from_dict(body)
        except Exception:  # not JSON
            problem = None
        if problem is None:
            problem = Problem(
                title=getattr(response, "reason_phrase", "") or "error",
                status=response.status_code,
                detail=(response.text or "")[:500],
            )
        if not problem.status:
            problem.status = response.status_code
        return cls(response.status_code, problem, response.request.method, str(response.request.url))


class TransportError(CoaxError):
    """The request did not get an answer (connection refused, reset, timeout), even
    after the retries allowed for it. ``__cause__`` holds the httpx exception."""
