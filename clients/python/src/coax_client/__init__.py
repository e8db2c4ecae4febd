"""Python client of Coax, the belief-tracking and planning service for active
probing of human drivers (docs/model.md §6), and a SUMO driver (``coax_client.sumo``).

Quick start::

    from coax_client import Client, SessionConfig, ParameterGrid

    with Client("http://127.0.0.1:8080") as coax:
        s = coax.create_session(SessionConfig(parameters=[
            ParameterGrid("desired_velocity", 0, 36, 30)]))
        print(s.id, s.estimate.map)
"""

from .client import AsyncClient, Client, RETRY_STATUSES
from .errors import ApiError, CoaxError, TransportError
from .events import AsyncEventStream, EventStream
from .sse import Event
from .models import *  # noqa: F401,F403
from .models import __all__ as _models_all

#: The version of the server this client is made with (tests/version.rs).
__version__ = "0.1.0"

__all__ = [
    "Client", "AsyncClient", "RETRY_STATUSES", "ApiError", "CoaxError", "TransportError",
    "Event", "EventStream", "AsyncEventStream", *_models_all,
]
