"""Server-Sent Events as Coax writes them: a line parser (the WHATWG rules for the
fields Coax uses) and :class:`Event`, one parsed event with its typed payload."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Type, Union

from .models import EndEvent, LaggedEvent, ObservationEvent, PlanEvent, _Model

__all__ = ["Event", "SseParser"]

Payload = Union[ObservationEvent, PlanEvent, LaggedEvent, EndEvent, Dict[str, Any]]

_PAYLOADS: Dict[str, Type[_Model]] = {
    "observation": ObservationEvent,
    "plan": PlanEvent,
    "lagged": LaggedEvent,
    "end": EndEvent,
}


@dataclass
class Event:
    """One event of a session's stream.

    Attributes:
        kind: ``observation``, ``plan``, ``lagged`` or ``end`` (another name, from
            a newer server, is passed through).
        id: the session's event number (from 1, +1 per event); ``None`` on
            ``lagged``, which is the reader's own.
        data: the event's JSON object.
    """

    kind: str
    id: Optional[int]
    data: Dict[str, Any]

    @property
    def payload(self) -> Payload:
        """``data`` as its model (:class:`ObservationEvent`, :class:`PlanEvent`,
        :class:`LaggedEvent`, :class:`EndEvent`); the dict for an unknown kind."""
        model = _PAYLOADS.get(self.kind)
        payload: Payload = model.from_dict(self.data) if model else self.data  # type: ignore[assignment]
        return payload


class SseParser:
    """Feed it a stream's lines (without their line ends); it returns each
    complete event at the blank line that ends it.

    An event's ``id`` is the one its own block carries: it becomes the stream's
    last id only once the block is complete, so a block cut off mid-way moves
    nothing and is sent again after a resume. ``retry`` (ms) is kept in
    :attr:`retry_ms`. Comments (``:`` lines, the server's keep-alives) and blocks
    without data are skipped.
    """

    def __init__(self) -> None:
        self.retry_ms: Optional[int] = None
        self._reset()

    def _reset(self) -> None:
        self._kind = ""
        self._id: Optional[str] = None
        self._data: List[str] = []

    def feed(self, line: str) -> Optional[Event]:
        if line == "":
            return self._dispatch()
        if line.startswith(":"):
            return None
        name, _, value = line.partition(":")
        if value.startswith(" "):
            value = value[1:]
        if name == "event":
            self._kind = value
        elif name == "data":
            self._data.append(value)
        elif name == "id" and "\0" not in value:
            self._id = value
        elif name == "retry" and value.isdigit():
            self.retry_ms = int(value)
        return None

    def _dispatch(self) -> Optional[Event]:
        kind, raw_id, data = self._kind or "message", self._id, self._data
        self._reset()
        if not data:
            return None
        try:
            number: Optional[int] = int(raw_id) if raw_id else None
        except ValueError:
            number = None
        text = "\n".join(data)
        try:
            parsed = json.loads(text)
        except ValueError:
            parsed = {"text": text}
        return Event(kind, number, parsed if isinstance(parsed, dict) else {"value": parsed})
