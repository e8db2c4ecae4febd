"""The dashboard in a real browser: headless Chromium (Debian's, through
chromium-driver and selenium) against the coax binary on a loopback port.

It starts the server with one API key, drives a short scenario over plain HTTP
(a robot ahead of a human, a background vehicle, an observation every step and a
probe plan every ten), and checks what a person would see: a missing and a wrong
key are told apart in a clear message, the session appears in the list and opens
from the keyboard, the road shows both vehicles and the plan's predicted paths,
and the belief heatmap gains a column per observation while the scenario runs.
It saves a screenshot (docs/ui.png unless UI_SCREENSHOT says otherwise).

Then, through a `Proxy` it can cut, against servers without keys: the session
list's step count following the open session's observations (`list_counts`), the
stream dropped and resumed with Last-Event-ID (`reconnect`), a reader past the
session's buffer (`lagged`), and a server without the stream, which the page polls
(`polling`).

Environment: COAX_BIN (the coax binary), CHROMIUM (default /usr/bin/chromium),
CHROMEDRIVER (default /usr/bin/chromedriver), UI_SCREENSHOT.
"""

import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.common.exceptions import StaleElementReferenceException
from selenium.webdriver.common.keys import Keys

ROOT = Path(__file__).resolve().parents[2]
KEY = "ui-test-key"
STEPS = 80
PLAN_EVERY = 10
DT = 0.1

checks = []


def check(name, ok, detail=""):
    checks.append((name, bool(ok)))
    print(f"{'ok  ' if ok else 'FAIL'} {name}{': ' + detail if detail else ''}", flush=True)
    return ok


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Api:
    def __init__(self, base, key):
        self.base = base
        self.key = key

    def call(self, method, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.base + path, data=data, method=method)
        request.add_header("Authorization", f"Bearer {self.key}")
        if data is not None:
            request.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(request, timeout=30) as response:
                text = response.read()
                return response.status, json.loads(text) if text else None
        except urllib.error.HTTPError as e:
            return e.code, None


class Proxy:
    """A TCP proxy between the browser and the server, which the test can cut:
    `cut()` closes every connection through it and refuses new ones until
    `mend()`, as a dropped network would. With `refuse_events` it answers a request
    for an event stream 404 itself, as a server (or a reverse proxy in front of
    one) without the stream does."""

    def __init__(self, upstream_port):
        self.upstream = ("127.0.0.1", upstream_port)
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.base = f"http://127.0.0.1:{self.port}"
        self.lock = threading.Lock()
        self.sockets = set()
        self.down = False
        self.refuse_events = False
        threading.Thread(target=self.accept, daemon=True).start()

    def accept(self):
        while True:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            with self.lock:
                if self.down:
                    client.close()
                    continue
                try:
                    server = socket.create_connection(self.upstream)
                except OSError:
                    client.close()
                    continue
                self.sockets |= {client, server}
            threading.Thread(target=self.pipe, args=(client, server, True), daemon=True).start()
            threading.Thread(target=self.pipe, args=(server, client, False), daemon=True).start()

    def pipe(self, source, sink, from_browser):
        try:
            while chunk := source.recv(65536):
                if from_browser and self.refuse_events and self.asks_for_events(chunk):
                    source.sendall(b"HTTP/1.1 404 Not Found\r\nContent-Type: text/plain\r\n"
                                   b"Content-Length: 9\r\nConnection: close\r\n\r\nNot Found")
                    break
                sink.sendall(chunk)
        except OSError:
            pass
        self.close(source, sink)

    @staticmethod
    def asks_for_events(chunk):
        # A request's head comes in one write: its first line is enough.
        line = chunk.split(b"\r\n", 1)[0].split(b" ")
        return len(line) == 3 and line[0] == b"GET" and line[1].split(b"?")[0].endswith(b"/events")

    def close(self, *sockets):
        with self.lock:
            for s in sockets:
                self.sockets.discard(s)
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()

    def cut(self):
        with self.lock:
            self.down = True
            live = list(self.sockets)
        self.close(*live)

    def mend(self):
        with self.lock:
            self.down = False

    def stop(self):
        self.listener.close()
        self.cut()


def start_server(port, *args):
    binary = os.environ.get("COAX_BIN", str(ROOT / "target/debug/coax"))
    server = subprocess.Popen(
        [binary, "--bind", f"127.0.0.1:{port}", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 30
    while time.time() < deadline:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1):
                return server
        except OSError:
            time.sleep(0.1)
    server.kill()
    sys.exit("dashboard.py: coax did not come up")


def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1440,1180", "--no-proxy-server", "--lang=en"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = Service(executable_path=os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver"))
    return webdriver.Chrome(service=service, options=options)


def wait_for(predicate, timeout=10.0, every=0.05):
    deadline = time.time() + timeout
    while True:
        value = predicate()
        if value or time.time() > deadline:
            return value
        time.sleep(every)


class Scenario:
    """A robot ahead of a human in lane 0 and two background cars in lane 1; the
    human is an IDM driver wanting 25 m/s, the robot takes each probe plan's first
    action (inside 12-30 m/s)."""

    def __init__(self):
        self.robot = {"id": "av", "role": "robot", "lane": 0, "x": 140.0, "v": 20.0, "length": 4.5}
        self.human = {"id": "human", "role": "human", "lane": 0, "x": 100.0, "v": 22.0, "length": 4.5}
        self.cars = [
            {"id": "bg1", "role": "background", "lane": 1, "x": 150.0, "v": 24.0, "length": 4.5},
            {"id": "bg2", "role": "background", "lane": 1, "x": 95.0, "v": 24.0, "length": 12.0},
        ]
        self.robot_action = 0.0

    def state(self):
        return {"vehicles": [dict(self.robot), dict(self.human)] + [dict(c) for c in self.cars]}

    def human_action(self):
        v = self.human["v"]
        gap = max(self.robot["x"] - self.robot["length"] - self.human["x"], 0.5)
        wanted = 2.0 + v * 1.5 + v * (v - self.robot["v"]) / (2 * (1.5 * 2.0) ** 0.5)
        return max(-4.0, min(2.0, 1.5 * (1 - (v / 25.0) ** 4 - (max(wanted, 0.0) / gap) ** 2)))

    def advance(self, human_action):
        robot_action = self.robot_action
        if not 12.0 <= self.robot["v"] + robot_action * DT <= 30.0:
            robot_action = 0.0
        for vehicle, a in [(self.robot, robot_action), (self.human, human_action)] + [(c, 0.0) for c in self.cars]:
            vehicle["x"] += vehicle["v"] * DT + 0.5 * a * DT * DT
            vehicle["v"] = max(0.0, vehicle["v"] + a * DT)


def scenario(driver):
    """The keyed server and the scenario of the module documentation."""
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    with tempfile.NamedTemporaryFile("w", suffix=".keys", delete=False) as f:
        f.write(f"ui-test:{KEY}\n")
        keys_file = f.name
    server = start_server(port, "--api-keys", keys_file)
    api = Api(base, KEY)
    try:
        status, view = api.call("POST", "/v1/sessions", {
            "dt": DT,
            "parameters": [{"name": "desired_velocity", "min": 10, "max": 40, "count": 31}],
            "human": {"model": ["features", "idm"]},
        })
        assert status == 201, f"create: {status}"
        session = view["id"]

        driver.get(f"{base}/ui/")
        message = driver.find_element(By.ID, "message")
        check("without a key the page says the server needs one",
              wait_for(lambda: "needs an API key" in message.text), message.text)

        key_input = driver.find_element(By.ID, "key-input")
        key_input.send_keys("wrong-key", Keys.ENTER)
        check("a wrong key is refused with a clear message",
              wait_for(lambda: "refused this API key" in message.text), message.text)

        key_input.send_keys(KEY, Keys.ENTER)
        link_selector = f'.session-link[data-id="{session}"]'
        link = wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, link_selector))
        check("with the right key the message goes and the session appears in the list",
              link and not message.is_displayed(), message.text)
        if not link:
            return
        # Keyboard only: focus the link and press Enter (the list may have been
        # redrawn by its refresh in between: find it again).
        for _ in range(3):
            try:
                driver.find_element(By.CSS_SELECTOR, link_selector).send_keys(Keys.ENTER)
                break
            except StaleElementReferenceException:
                time.sleep(0.1)
        heatmap = driver.find_element(By.ID, "heatmap")
        check("the session opens from the keyboard",
              wait_for(lambda: heatmap.get_attribute("data-columns") == "1"),
              f"columns {heatmap.get_attribute('data-columns')}")
        live = wait_for(lambda: "live" in driver.find_element(By.ID, "stream-status").text)
        check("the event stream is live", live, driver.find_element(By.ID, "stream-status").text)

        world = Scenario()
        samples = []
        plans = 0
        for step in range(STEPS):
            if step % PLAN_EVERY == 0:
                status, plan = api.call("POST", f"/v1/sessions/{session}/plan", {
                    "mode": "probe", "horizon": 3, "hold": 5, "state": world.state()})
                assert status == 200, f"plan: {status}"
                world.robot_action = plan["action"]
                plans += 1
            human_action = world.human_action()
            status, _ = api.call("POST", f"/v1/sessions/{session}/observations", {
                "step": step, "state": world.state(),
                "robot_action": world.robot_action, "human_action": human_action})
            assert status == 200, f"observation {step}: {status}"
            world.advance(human_action)
            if step % 5 == 4:
                want = step + 2
                wait_for(lambda: int(heatmap.get_attribute("data-columns") or 0) >= want, timeout=5)
                samples.append((want, int(heatmap.get_attribute("data-columns") or 0)))
        check("the heatmap gains a column per observation while the scenario runs",
              all(got == want for want, got in samples) and len(samples) == STEPS // 5,
              f"(expected, shown): {samples}")

        roles = {e.get_attribute("data-role") for e in driver.find_elements(By.CSS_SELECTOR, "#road .vehicle")}
        check("the road shows the robot, the human and the background vehicles",
              {"robot", "human", "background"} <= roles, str(sorted(roles)))
        paths = {e.get_attribute("data-role") for e in driver.find_elements(By.CSS_SELECTOR, "#road polyline.predicted")}
        check("the last plan's predicted robot and human paths are drawn",
              paths == {"robot", "human"}, str(sorted(paths)))
        phases = driver.find_elements(By.CSS_SELECTOR, '#plans rect.phase[data-mode="probe"]')
        check("each plan appears in the phase strip", len(phases) == plans, f"{len(phases)} of {plans}")
        models = driver.find_element(By.ID, "models-text").text
        check("the model posterior names both families", "features" in models and "idm" in models, models)

        resources = driver.execute_script(
            "return performance.getEntriesByType('resource').map(e => e.name)"
            ".concat([location.href])")
        foreign = [r for r in resources if not r.startswith(base)]
        check("the page loads nothing from another origin", not foreign, str(foreign))
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"
                  and "401" not in e["message"]]
        check("the browser console has no errors but the refused keys' 401s", not errors,
              json.dumps(errors)[:600])

        # Let the last frame paint, then keep the picture for the README.
        time.sleep(0.5)
        shot = Path(os.environ.get("UI_SCREENSHOT", ROOT / "docs/ui.png"))
        driver.find_element(By.TAG_NAME, "body")
        height = driver.execute_script("return document.documentElement.scrollHeight")
        driver.set_window_size(1440, max(900, min(int(height) + 40, 2400)))
        time.sleep(0.3)
        check("a screenshot is saved", driver.save_screenshot(str(shot)), str(shot))

        status, _ = api.call("DELETE", f"/v1/sessions/{session}")
        stream = driver.find_element(By.ID, "stream-status")
        check("deleting the session ends the stream with a message",
              wait_for(lambda: "deleted" in stream.text), stream.text)
    finally:
        server.terminate()
        server.wait(timeout=10)
        os.unlink(keys_file)


class Watched:
    """A session of an open server (no keys, `args` on its command line), shown by
    the browser through a `Proxy`; observations go to the server directly."""

    def __init__(self, driver, *args):
        self.driver = driver
        port = free_port()
        self.server = start_server(port, *args)
        self.proxy = Proxy(port)
        self.api = Api(f"http://127.0.0.1:{port}", "")
        self.world = Scenario()
        self.step = 0
        status, view = self.api.call("POST", "/v1/sessions", {
            "dt": DT, "parameters": [{"name": "desired_velocity", "min": 10, "max": 40, "count": 31}]})
        assert status == 201, f"create: {status}"
        self.id = view["id"]

    def open(self):
        self.driver.get(f"{self.proxy.base}/ui/#/sessions/{self.id}")
        return wait_for(lambda: self.columns() == 1)

    def columns(self):
        return int(self.driver.find_element(By.ID, "heatmap").get_attribute("data-columns") or 0)

    def status(self):
        return self.driver.find_element(By.ID, "stream-status").text

    def shown_step(self):
        terms = self.driver.find_elements(By.CSS_SELECTOR, "#summary dt")
        values = self.driver.find_elements(By.CSS_SELECTOR, "#summary dd")
        return next((v.text for t, v in zip(terms, values) if t.text == "step"), None)

    def listed(self):
        """The text of this session's entry in the session list ("" if absent)."""
        entries = self.driver.find_elements(By.CSS_SELECTOR, f'.session-link[data-id="{self.id}"] .info')
        try:
            return entries[0].text if entries else ""
        except StaleElementReferenceException:
            return ""

    def observe(self, n=1):
        for _ in range(n):
            human_action = self.world.human_action()
            status, _ = self.api.call("POST", f"/v1/sessions/{self.id}/observations", {
                "step": self.step, "state": self.world.state(),
                "robot_action": 0.0, "human_action": human_action})
            assert status == 200, f"observation {self.step}: {status}"
            self.world.advance(human_action)
            self.step += 1

    def close(self):
        self.proxy.stop()
        self.server.terminate()
        self.server.wait(timeout=10)


def list_counts(driver):
    """The open session's step count in the list follows its observations within
    about a second (the list's own refresh is every 5 s), from the stream or, on a
    server without one, from polling."""
    w = Watched(driver)
    try:
        w.open() and wait_for(lambda: w.status() == "Stream: live")
        check("list: the session is listed with 0 steps", wait_for(lambda: w.listed().startswith("0 steps")),
              w.listed())
        got = []
        for n in (3, 5):
            w.observe(n)
            want = f"{w.step} steps"
            got.append((want, wait_for(lambda: w.listed().startswith(want), timeout=2.5) and want,
                        w.listed()))
        check("list: the step count follows the stream's observations within 2.5 s",
              all(want == shown for want, shown, _ in got), str(got))
    finally:
        w.close()


def reconnect(driver):
    """A dropped stream: the page reconnects with Last-Event-ID and the server
    replays what it missed, so the heatmap has one column per observation."""
    w = Watched(driver)
    try:
        live = w.open() and wait_for(lambda: w.status() == "Stream: live")
        check("reconnect: the page is live on a session", live, w.status())
        w.observe(3)
        wait_for(lambda: w.columns() == 4)
        w.proxy.cut()
        check("reconnect: a cut connection is seen", wait_for(lambda: "reconnecting" in w.status()),
              w.status())
        w.observe(5)
        # Long enough for the page to have retried at least once and been refused.
        time.sleep(1.5)
        down = w.columns()
        w.proxy.mend()
        back = wait_for(lambda: w.columns() >= 9 and w.status() == "Stream: live")
        time.sleep(1.0)
        check("reconnect: after the stream is back the heatmap has one column per observation, "
              "none lost, none doubled",
              back and down == 4 and w.columns() == 9 and w.shown_step() == "7",
              f"columns while down {down}, after {w.columns()} (want 4, 9); step {w.shown_step()}; "
              f"{w.status()}")
        w.observe()
        check("reconnect: the resumed stream stays live", wait_for(lambda: w.columns() == 10),
              f"columns {w.columns()}")
    finally:
        w.close()


def lagged(driver):
    """A reader that fell behind a session's buffer (two events here): the page
    says how many it skipped and shows the events still kept (a gap in the
    heatmap)."""
    w = Watched(driver, "--event-buffer", "2")
    try:
        w.open() and wait_for(lambda: w.status() == "Stream: live")
        w.observe()
        wait_for(lambda: w.columns() == 2)
        w.proxy.cut()
        wait_for(lambda: "reconnecting" in w.status())
        # Events 2..7 while the page is away: the buffer keeps 6 and 7.
        w.observe(6)
        w.proxy.mend()
        shown = wait_for(lambda: "skipped 4 events" in w.status())
        check("lagged: the page says how many events it skipped", shown, w.status())
        time.sleep(0.5)
        check("lagged: the heatmap shows the kept events after the gap",
              w.columns() == 4 and w.shown_step() == "6",
              f"columns {w.columns()} (want 4), step {w.shown_step()} (want 6)")
    finally:
        w.close()


def polling(driver):
    """A server without the event stream (its 404 is not session-not-found): the
    page polls the session and still gains a column per observation."""
    w = Watched(driver)
    w.proxy.refuse_events = True
    try:
        w.open()
        check("polling: without a stream the page says it polls",
              wait_for(lambda: "polling" in w.status()), w.status())
        got = []
        for k in range(3):
            w.observe()
            got.append(wait_for(lambda: w.columns() == k + 2, timeout=5) and w.columns())
        check("polling: the heatmap gains a column per observation", got == [2, 3, 4], f"columns {got}")
    finally:
        w.close()


DRAW = """
const [state, done] = arguments;
import("/ui/road.js").then((m) => {
  const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
  svg.style.width = "1000px";
  document.body.append(svg);
  const started = performance.now();
  const drawn = m.road(svg, state, null);
  const lanes = [...svg.querySelectorAll("rect.lane")].map((r) => Number(r.dataset.lane));
  const ms = performance.now() - started;
  svg.remove();
  done({ ms, lanes, drawn });
}).catch((e) => done({ error: String(e) }));
"""


def lanes(driver):
    """Lanes: the server refuses one past its range, and the page draws only the
    lanes present, at most 12 rows, whatever the numbers it is sent (it once drew
    every lane from the lowest to the highest: lanes 0 and 10^8 made 3*10^8
    elements, and one past 2^53 an endless loop)."""
    w = Watched(driver)
    try:
        state = w.world.state()
        state["vehicles"][2]["lane"] = 100_000_000
        status, _ = w.api.call("POST", f"/v1/sessions/{w.id}/observations", {
            "step": 0, "state": state, "robot_action": 0.0, "human_action": 0.0})
        check("lanes: an observation with lane 10^8 is refused (422)", status == 422, f"status {status}")
        if status != 422:
            # The page would hang on it (the old code): open a session without it.
            w.close()
            w = Watched(driver)
        w.open() and wait_for(lambda: w.status() == "Stream: live")
        for vehicle, lane in zip(w.world.cars, (100, -100)):
            vehicle["lane"] = lane
        w.observe()
        # Read in one script, so that a redraw between finding a row and reading it
        # cannot leave a stale element.
        rows = lambda: sorted(int(v) for v in driver.execute_script(
            "return [...document.querySelectorAll('#road rect.lane')]"
            ".map((r) => r.getAttribute('data-lane'))"))
        shown = wait_for(lambda: rows() == [-100, 0, 100])
        check("lanes: the road draws only the lanes present (-100, 0, 100), not the 201 between",
              shown, f"{len(rows())} rows")

        driver.set_script_timeout(20)
        hostile = {"vehicles": [
            {"id": "av", "role": "robot", "lane": 7, "x": 140.0, "v": 20.0},
            {"id": "human", "role": "human", "lane": 0, "x": 100.0, "v": 22.0},
            {"id": "far", "role": "background", "lane": 100_000, "x": 120.0, "v": 20.0},
        ] + [{"id": f"c{k}", "role": "background", "lane": 3 * k - 30, "x": 110.0, "v": 20.0}
             for k in range(30)]}
        got = driver.execute_async_script(DRAW, hostile)
        check("lanes: sent 32 lanes up to 10^5, the road module draws at most 12 rows, "
              "the robot's and the human's among them, at once",
              "error" not in got and len(got["lanes"]) <= 12 and {0, 7} <= set(got["lanes"])
              and got["ms"] < 1000, json.dumps(got)[:300])
        if "error" not in got and len(got["lanes"]) <= 12:
            # Past 2^53 `lane++` is a no-op: the old loop never ended.
            hostile["vehicles"][2]["lane"] = 2 ** 60
            hostile["vehicles"][3]["lane"] = -(2 ** 60)
            got = driver.execute_async_script(DRAW, hostile)
            check("lanes: lanes of +-2^60 are drawn at once too", "error" not in got
                  and got["ms"] < 1000 and len(got["lanes"]) <= 12, json.dumps(got)[:300])
    finally:
        w.close()


def main():
    driver = browser()
    try:
        scenario(driver)
        list_counts(driver)
        reconnect(driver)
        lagged(driver)
        polling(driver)
        lanes(driver)
    finally:
        driver.quit()


if __name__ == "__main__":
    main()
    failed = sum(1 for _, ok in checks if not ok)
    print(f"ui: {len(checks) - failed} passed, {failed} failed")
    sys.exit(1 if failed or not checks else 0)
