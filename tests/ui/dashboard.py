"""The dashboard in a real browser: headless Chromium (Debian's, through
chromium-driver and selenium) against the coax binary on a loopback port.

It starts the server with one API key, drives a short scenario over plain HTTP
(a robot ahead of a human, a background vehicle, an observation every step and a
probe plan every ten), and checks what a person would see: a missing and a wrong
key are told apart in a clear message, the session appears in the list and opens
from the keyboard, the road shows both vehicles and the plan's predicted paths,
and the belief heatmap gains a column per observation while the scenario runs.
It saves a screenshot (docs/ui.png unless UI_SCREENSHOT says otherwise).

Environment: COAX_BIN (the coax binary), CHROMIUM (default /usr/bin/chromium),
CHROMEDRIVER (default /usr/bin/chromedriver), UI_SCREENSHOT.
"""

import json
import os
import socket
import subprocess
import sys
import tempfile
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


def start_server(port, keys_file):
    binary = os.environ.get("COAX_BIN", str(ROOT / "target/debug/coax"))
    server = subprocess.Popen(
        [binary, "--bind", f"127.0.0.1:{port}", "--api-keys", keys_file],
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


def main():
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    with tempfile.NamedTemporaryFile("w", suffix=".keys", delete=False) as f:
        f.write(f"ui-test:{KEY}\n")
        keys_file = f.name
    server = start_server(port, keys_file)
    api = Api(base, KEY)
    driver = None
    try:
        status, view = api.call("POST", "/v1/sessions", {
            "dt": DT,
            "parameters": [{"name": "desired_velocity", "min": 10, "max": 40, "count": 31}],
            "human": {"model": ["features", "idm"]},
        })
        assert status == 201, f"create: {status}"
        session = view["id"]

        driver = browser()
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
        if driver is not None:
            driver.quit()
        server.terminate()
        server.wait(timeout=10)
        os.unlink(keys_file)


if __name__ == "__main__":
    main()
    failed = sum(1 for _, ok in checks if not ok)
    print(f"ui: {len(checks) - failed} passed, {failed} failed")
    sys.exit(1 if failed or not checks else 0)
