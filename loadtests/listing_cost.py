#!/usr/bin/env python3
"""The cost of a listing page with --store memory (docs/security.md, "Listing").

    python3 loadtests/listing_cost.py BIN PORT N

Starts the server BIN on 127.0.0.1:PORT with keys for tenants a and b, creates N
sessions of b and 10 of a, and prints the median time of 20 `GET /v1/sessions?limit=1`
pages of each tenant, and the median `/healthz` alone and while b lists in a loop
(two clients). Standard library only.
"""
import http.client, json, os, statistics, subprocess, sys, tempfile, threading, time
BIN, PORT, N = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
KEYS = os.path.join(tempfile.mkdtemp(), 'keys')
open(KEYS, 'w').write('a:key-of-tenant-a-0123456789\nb:key-of-tenant-b-0123456789\n')
env = dict(os.environ, COAX_BIND=f'127.0.0.1:{PORT}', COAX_API_KEYS_FILE=KEYS,
           COAX_MAX_SESSIONS=str(N + 100), COAX_LOG_LEVEL='warn')
srv = subprocess.Popen([BIN], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
def conn(): return http.client.HTTPConnection('127.0.0.1', PORT, timeout=60)
for _ in range(200):
    try:
        c = conn(); c.request('GET', '/healthz'); c.getresponse().read(); break
    except OSError: time.sleep(0.1)
CFG = json.dumps({"parameters": [{"name": "desired_velocity", "min": 15, "max": 30, "count": 2}]})
def create(key, n):
    c = conn()
    for _ in range(n):
        c.request('POST', '/v1/sessions', CFG, {'authorization': f'Bearer {key}', 'content-type': 'application/json'})
        r = c.getresponse(); r.read(); assert r.status == 201, r.status
t0 = time.time()
ts = [threading.Thread(target=create, args=('key-of-tenant-b-0123456789', N // 4)) for _ in range(4)]
[t.start() for t in ts]; [t.join() for t in ts]
create('key-of-tenant-a-0123456789', 10)
print(f'created {N} + 10 sessions in {time.time() - t0:.1f} s')
def page_ms(key, n=20):
    c = conn(); out = []
    for _ in range(n):
        s = time.perf_counter()
        c.request('GET', '/v1/sessions?limit=1', headers={'authorization': f'Bearer {key}'})
        r = c.getresponse(); r.read(); assert r.status == 200
        out.append((time.perf_counter() - s) * 1e3)
    return statistics.median(out)
print(f'limit=1 page, tenant with 10 sessions: median {page_ms("key-of-tenant-a-0123456789"):.2f} ms')
print(f'limit=1 page, tenant with {N} sessions: median {page_ms("key-of-tenant-b-0123456789"):.2f} ms')
def health(n=50):
    c = conn(); out = []
    for _ in range(n):
        s = time.perf_counter(); c.request('GET', '/healthz'); c.getresponse().read()
        out.append((time.perf_counter() - s) * 1e3)
    return statistics.median(out)
print(f'/healthz alone: p50 {health():.2f} ms')
stop = False
def lister():
    c = conn()
    while not stop:
        c.request('GET', '/v1/sessions?limit=1', headers={'authorization': 'Bearer key-of-tenant-b-0123456789'})
        c.getresponse().read()
ls = [threading.Thread(target=lister) for _ in range(2)]; [t.start() for t in ls]
time.sleep(0.5)
print(f'/healthz while tenant b lists (2 clients): p50 {health():.2f} ms')
stop = True; [t.join() for t in ls]
srv.terminate(); srv.wait()
