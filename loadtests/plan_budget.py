#!/usr/bin/env python3
"""The work budget against one long plan (docs/security.md, "What the work budget bounds").

    python3 loadtests/plan_budget.py BIN PORT

Starts the server BIN on 127.0.0.1:PORT with `--max-plan-work 1` and prints the 422
that names the probe plan's W (|Φ| 4096, |U^H| = |U^R| = 101, K = 2, hold 5, three
vehicles), then on a default server times three such plans one after another: wall
time and the process's CPU time (/proc). Standard library only.
"""
import json, os, subprocess, sys, time, urllib.request, urllib.error
binary, port = sys.argv[1], int(sys.argv[2])
cfg = {"parameters": [{"name": "desired_velocity", "min": 10, "max": 36, "count": 4096}],
       "human": {"actions": {"min": -4, "max": 2, "count": 101}},
       "robot": {"actions": {"min": -3, "max": 2, "count": 101}}}
state = {"vehicles": [
    {"id": "robot", "role": "robot", "lane": 0, "x": 60.0, "v": 20.0},
    {"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 20.0},
    {"id": "car", "role": "background", "lane": 1, "x": 10.0, "v": 25.0}]}
plan = {"mode": "probe", "state": state, "horizon": 2, "hold": 5}
def post(path, body):
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", json.dumps(body).encode(),
                                 {"content-type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=120) as r:
            return r.status, json.load(r)
    except urllib.error.HTTPError as e:
        return e.code, json.load(e)
def cpu(pid):
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
def serve(*flags):
    p = subprocess.Popen([binary, "--bind", f"127.0.0.1:{port}", *flags],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for _ in range(100):
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1); return p
        except Exception:
            time.sleep(0.1)
    raise SystemExit("no server")
p = serve("--max-plan-work", "1")
_, s = post("/v1/sessions", cfg)
status, body = post(f"/v1/sessions/{s['id']}/plan", plan)
print("422?", status, body.get("detail"))
p.terminate(); p.wait()
p = serve()
_, s = post("/v1/sessions", cfg)
for i in range(3):
    c0, t0 = cpu(p.pid), time.monotonic()
    status, body = post(f"/v1/sessions/{s['id']}/plan", plan)
    t, c = time.monotonic() - t0, cpu(p.pid) - c0
    print(f"plan {i}: {status} wall {t:.2f} s, process CPU {c:.2f} s, micros {body['stats']['micros']}")
p.terminate(); p.wait()
