#!/usr/bin/env python3
"""What event streams whose readers never read hold (docs/security.md, "Event
streams"): opens N streams on one session of |Phi| = 64 x 64 (events of ~76 KB)
with plain sockets that never read, posts OBS observations one by one, then prints
the server's VmRSS growth per stream and the bytes its sockets of those streams
hold in the kernel's send queues (`ss -tmn`: Send-Q, and the skmem `tb` send
buffer) and whether the streams are still open after WAIT s (a stalled stream is
closed after --event-stall-secs). Loopback only; standard library and `ss`.

    target/debug/coax --bind 127.0.0.1:18934 --event-stall-secs 10 &
    python3 loadtests/stalled-streams.py 127.0.0.1 18934 $! 100 300 15
"""

import http.client
import json
import re
import socket
import subprocess
import sys
import time


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def send_queues(port, peers):
    """Send-Q bytes and skmem send-buffer sizes of the server's sockets to `peers`."""
    out = subprocess.run(["ss", "-tmnH", "state", "established", f"sport = :{port}"],
                         capture_output=True, text=True, check=True).stdout
    queued, buffers, lines = 0, [], out.splitlines()
    for i, line in enumerate(lines):
        fields = line.split()
        if len(fields) >= 4 and fields[3].rsplit(":", 1)[-1] in peers:
            queued += int(fields[1])
            skmem = " ".join(lines[i:i + 2])
            m = re.search(r"tb(\d+)", skmem)
            if m:
                buffers.append(int(m.group(1)))
    return queued, buffers


def observation(step):
    k = step % 5
    return {"step": step, "state": {"vehicles": [
        {"id": "robot", "role": "robot", "lane": 0, "x": 30.0 + k, "v": 20.0},
        {"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 18.0 + 0.1 * k},
        {"id": "car", "role": "background", "lane": 1, "x": 10.0, "v": 25.0}]},
        "robot_action": -0.5 + 0.1 * k, "human_action": 0.25 - 0.05 * k}


def main(host, port, pid, n, observations, wait):
    conn = http.client.HTTPConnection(host, port)
    headers = {"Content-Type": "application/json"}
    config = {"parameters": [
        {"name": "desired_velocity", "min": 10, "max": 30, "count": 64},
        {"name": "time_gap", "min": 0.5, "max": 3, "count": 64}]}
    conn.request("POST", "/v1/sessions", json.dumps(config), headers)
    answer = conn.getresponse()
    assert answer.status == 201, answer.status
    session = json.loads(answer.read())["id"]
    time.sleep(0.5)
    before = rss_kib(pid)
    streams = []
    for _ in range(n):
        s = socket.create_connection((host, port))
        s.sendall(f"GET /v1/sessions/{session}/events HTTP/1.1\r\nHost: coax\r\n\r\n".encode())
        streams.append(s)
    peers = {str(s.getsockname()[1]) for s in streams}
    time.sleep(0.5)
    opened = rss_kib(pid)
    size = 0
    for step in range(1, observations + 1):
        conn.request("POST", f"/v1/sessions/{session}/observations",
                     json.dumps(observation(step)), headers)
        answer = conn.getresponse()
        body = answer.read()
        assert answer.status == 200, (answer.status, body[:200])
        size = len(json.dumps(json.loads(body)["belief"]))
    time.sleep(2)
    after = rss_kib(pid)
    queued, buffers = send_queues(port, peers)
    print(f"{n} streams, {observations} observations, belief ~{size / 1000:.0f} KB per event")
    print(f"RSS: {before / 1024:.1f} MiB before the streams, {opened / 1024:.1f} MiB with them open, "
          f"{after / 1024:.1f} MiB after the observations: "
          f"+{(after - opened) / n:.0f} KiB per stream")
    print(f"kernel send queues: {queued / n / 1024:.0f} KiB per stream (Send-Q), "
          f"send buffer (skmem tb) {max(buffers, default=0) / 1024:.0f} KiB at most, "
          f"{len(buffers)} sockets")
    time.sleep(wait)
    queued, buffers = send_queues(port, peers)
    print(f"after {wait} s more: {len(buffers)} of {n} stream sockets still open, "
          f"{queued / 1024:.0f} KiB queued, RSS {rss_kib(pid) / 1024:.1f} MiB")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]),
         int(sys.argv[5]), int(sys.argv[6]))
