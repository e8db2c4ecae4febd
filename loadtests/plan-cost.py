#!/usr/bin/env python3
"""Plan time against the planner's work estimate over a grid of sizes (docs/planner.md,
"Work budget"): starts the given coax binary on a loopback port with one planner
thread, creates a session per size and prints the median of 3 plan times and the
time per unit of the old and the new estimate. Bounded: 9 sizes, 27 plans.

    python3 loadtests/plan-cost.py target/release/coax
"""
import json, subprocess, time, urllib.request, os, statistics, sys
PORT=18945
env=dict(os.environ, COAX_BIND=f"127.0.0.1:{PORT}", COAX_MAX_PLAN_WORK="1e15", COAX_PLANNER_THREADS="1", COAX_REQUEST_TIMEOUT_SECS="120")
srv=subprocess.Popen([sys.argv[1] if len(sys.argv) > 1 else "target/release/coax"],env=env,stdout=subprocess.DEVNULL,stderr=subprocess.DEVNULL)
def post(path, body):
    req=urllib.request.Request(f"http://127.0.0.1:{PORT}{path}",data=json.dumps(body).encode(),headers={"content-type":"application/json"})
    with urllib.request.urlopen(req, timeout=300) as r: return json.load(r)
def E(n,K): return sum(n*min((n-1)*k+1, n**k) for k in range(K))
def state(v):
    veh=[{"id":"robot","role":"robot","lane":0,"x":60.0,"v":20.0},{"id":"human","role":"human","lane":0,"x":0.0,"v":20.0}]
    for i in range(v-2):
        veh.append({"id":f"c{i}","role":"background","lane":1+(i%2),"x":-200.0+40.0*(i//2),"v":22.0})
    return {"vehicles":veh}
try:
    for _ in range(100):
        try: urllib.request.urlopen(f"http://127.0.0.1:{PORT}/healthz",timeout=1); break
        except Exception: time.sleep(0.1)
    grid=[(h,uh,v,K,hold) for (h,uh,v,K,hold) in [
        (5,25,2,5,10),(5,25,64,2,20),(30,9,16,4,5),(30,51,2,3,10),(60,25,16,2,30),(100,25,8,5,5),(200,25,2,2,10),(200,25,48,2,5),(10,25,32,6,5),(5,25,2,3,10),(5,25,64,3,10),(100,25,64,3,10)]]
    for (h,uh,v,K,hold) in grid:
        sid=post("/v1/sessions",{"parameters":[{"name":"desired_velocity","min":10,"max":36,"count":h}],"human":{"actions":{"min":-4,"max":2,"count":uh}}})["id"]
        ts=[post(f"/v1/sessions/{sid}/plan",{"mode":"probe","state":state(v),"horizon":K,"hold":hold})["stats"]["micros"] for _ in range(3)]
        t=statistics.median(ts)
        e=E(9,K)
        old=h*h*uh*hold*e
        new=hold*e*(4e4 + h*h*uh + 15*h*v*v)
        print(f"h={h} uh={uh} V={v} K={K} hold={hold}: {t/1e3:.1f} ms; old {old:.3g} ({t*1e3/old:.3g} ns/unit); new {new:.3g} ({t*1e3/new:.3g} ns/unit)", flush=True)
finally:
    srv.terminate()
