"""Start a local ``coax`` server process (for tests and ``--embedded`` runs).

The binary is found by :func:`find_binary`: ``$COAX_BIN``, else
``target/release/coax`` then ``target/debug/coax`` in the first directory, walking
up from the given start (default: the working directory), that has them, else
``coax`` on ``$PATH``.

The server is started on ``127.0.0.1:0`` with JSON logs; the port it bound is read
from its ``listening`` log line, so no port is guessed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Union

import httpx

__all__ = ["CoaxServer", "find_binary", "BinaryNotFound"]


class BinaryNotFound(RuntimeError):
    pass


def find_binary(start: Optional[Union[str, Path]] = None) -> Path:
    """The ``coax`` binary to run (module docs)."""
    env = os.environ.get("COAX_BIN")
    if env:
        path = Path(env)
        if not path.is_file():
            raise BinaryNotFound(f"COAX_BIN={env} is not a file")
        return path
    starts = [Path(start).resolve()] if start else []
    starts.append(Path.cwd().resolve())
    for base in starts:
        for d in [base, *base.parents]:
            for profile in ("release", "debug"):
                candidate = d / "target" / profile / "coax"
                if candidate.is_file() and os.access(candidate, os.X_OK):
                    return candidate
    on_path = shutil.which("coax")
    if on_path:
        return Path(on_path)
    raise BinaryNotFound(
        "no coax binary (not $COAX_BIN, not target/release/coax or target/debug/coax here or in a "
        "parent directory, not coax on $PATH): run from the Coax repository after "
        "`cargo build --release -p coax`, or pass --coax-bin PATH (or set COAX_BIN)"
    )


class CoaxServer:
    """A ``coax`` child process on a free loopback port; use as a context manager.

    Attributes after :meth:`start`: ``url`` (``http://127.0.0.1:PORT``), ``port``,
    ``process``; ``logs`` holds the server's output lines.
    """

    def __init__(
        self,
        binary: Optional[Union[str, Path]] = None,
        args: Sequence[str] = (),
        env: Optional[Dict[str, str]] = None,
        startup_timeout: float = 20.0,
    ):
        self.binary = Path(binary) if binary else find_binary()
        if not (self.binary.is_file() and os.access(self.binary, os.X_OK)):
            raise BinaryNotFound(f"{self.binary} is not an executable coax binary")
        self.args = list(args)
        self.env = env
        self.startup_timeout = startup_timeout
        self.process: Optional["subprocess.Popen[bytes]"] = None
        self.port: Optional[int] = None
        self.url: Optional[str] = None
        self.logs: List[str] = []
        self._port_seen = threading.Event()
        self._reader: Optional[threading.Thread] = None

    def _read_output(self) -> None:
        assert self.process is not None and self.process.stdout is not None
        for raw in self.process.stdout:
            line = raw.decode(errors="replace").rstrip("\n")
            self.logs.append(line)
            if self.port is None:
                try:
                    record = json.loads(line)
                except ValueError:
                    continue
                fields = record.get("fields", {}) if isinstance(record, dict) else {}
                if fields.get("message") == "listening" and "addr" in fields:
                    self.port = int(str(fields["addr"]).rsplit(":", 1)[1])
                    self._port_seen.set()

    def start(self) -> "CoaxServer":
        env = dict(os.environ)
        env.setdefault("RUST_LOG", "info")
        env.update(self.env or {})
        cmd = [str(self.binary), "--bind", "127.0.0.1:0", "--log-format", "json", *self.args]
        self.process = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env
        )
        self._reader = threading.Thread(target=self._read_output, name="coax-server-logs", daemon=True)
        self._reader.start()
        deadline = time.monotonic() + self.startup_timeout
        while not self._port_seen.wait(0.05):
            if self.process.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError("coax did not start:\n" + "\n".join(self.logs[-20:]))
        self.url = f"http://127.0.0.1:{self.port}"
        while True:
            try:
                if httpx.get(self.url + "/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            if self.process.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError("coax did not answer /healthz:\n" + "\n".join(self.logs[-20:]))
            time.sleep(0.05)

    def stop(self) -> None:
        """Terminate the server (SIGTERM, then SIGKILL after 5 s)."""
        if self.process is None:
            return
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5)
        if self._reader is not None:
            self._reader.join(2)

    def __enter__(self) -> "CoaxServer":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()
