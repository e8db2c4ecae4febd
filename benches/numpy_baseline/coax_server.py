"""A Coax server binary started for one measurement, and the JSON calls made to it.

Standard library only: the baseline's driver must not depend on the Python client
(clients/python), whose own retries and models would sit between the timer and the
server.
"""

from __future__ import annotations

import http.client
import json
import socket
import subprocess
import time


def free_port() -> int:
    """A loopback port nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """`binary serve` on a free loopback port, stopped on exit (a context manager).

    One keep-alive connection carries every request, so a timed plan request pays
    no TCP handshake.
    """

    def __init__(self, binary: str, *args: str):
        self.port = free_port()
        # A numpy search may keep the connection idle for minutes: past the server's
        # default 120 s it would be closed under us.
        idle = ["--idle-timeout-secs", "3600"]
        self.process = subprocess.Popen(
            [binary, "--bind", f"127.0.0.1:{self.port}", "--log-level", "warn", *idle, *args],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=120)
        self._wait_until_healthy()

    def _wait_until_healthy(self, timeout_s: float = 20.0) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            if self.process.poll() is not None:
                raise RuntimeError(f"the server exited with {self.process.returncode}")
            try:
                status, _ = self.call("GET", "/healthz")
                if status == 200:
                    return
            except OSError:
                self.connection.close()
            if time.monotonic() > deadline:
                raise RuntimeError("the server did not answer /healthz")
            time.sleep(0.1)

    def call(self, method: str, path: str, body: dict | None = None) -> tuple[int, object]:
        """One request; returns the status and the decoded JSON body (None if empty)."""
        data = None if body is None else json.dumps(body).encode()
        headers = {"content-type": "application/json"} if data is not None else {}
        self.connection.request(method, path, body=data, headers=headers)
        response = self.connection.getresponse()
        raw = response.read()
        return response.status, (json.loads(raw) if raw and raw[:1] in b"{[" else None)

    def ok(self, method: str, path: str, body: dict | None = None) -> object:
        """`call`, insisting on a 2xx answer."""
        status, answer = self.call(method, path, body)
        if not 200 <= status < 300:
            raise RuntimeError(f"{method} {path}: {status} {answer}")
        return answer

    def __enter__(self) -> "Server":
        return self

    def __exit__(self, *exc) -> None:
        self.connection.close()
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
