#!/usr/bin/env python3
"""Splits a Coax server's resident memory into sessions and connections.

Creates N sessions over one keep-alive connection, posts 3 observations to each,
then opens N idle keep-alive connections (one GET /healthz each), printing the
server's VmRSS after each phase. Loopback only; standard library only.

    RUST_LOG=warn target/release/coax --bind 127.0.0.1:18933 &
    python3 loadtests/memory-split.py 127.0.0.1 18933 $! 10000
"""

import http.client
import json
import socket
import sys
import time


def rss_mib(pid):
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def main(host, port, pid, n):
    print(f"started: {rss_mib(pid):.1f} MiB")
    conn = http.client.HTTPConnection(host, port)
    config = json.dumps(
        {"parameters": [{"name": "desired_velocity", "min": 0, "max": 36, "count": 30}]}
    )
    headers = {"Content-Type": "application/json"}
    ids = []
    for _ in range(n):
        conn.request("POST", "/v1/sessions", config, headers)
        answer = conn.getresponse()
        assert answer.status == 201, answer.status
        ids.append(json.loads(answer.read())["id"])
    print(f"{n} sessions over one connection: {rss_mib(pid):.1f} MiB")

    def car(name, role, x):
        return {"id": name, "role": role, "lane": 0, "x": x, "v": 20.0}

    state = {"vehicles": [car("l", "background", 100), car("r", "robot", 60), car("h", "human", 20)]}
    for session in ids:
        for step in range(1, 4):
            body = {"step": step, "state": state, "robot_action": 0.5, "human_action": 0.1}
            conn.request("POST", f"/v1/sessions/{session}/observations", json.dumps(body), headers)
            answer = conn.getresponse()
            answer.read()
            assert answer.status == 200, answer.status
    print(f"after 3 observations each: {rss_mib(pid):.1f} MiB")

    sockets = []
    for _ in range(n):
        s = socket.create_connection((host, port))
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: coax\r\n\r\n")
        sockets.append(s)
    for s in sockets:
        s.recv(4096)
    time.sleep(1)
    print(f"plus {n} idle keep-alive connections: {rss_mib(pid):.1f} MiB")
    for s in sockets:
        s.close()


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))
