"""The live view in a real browser: Debian's Chromium, headless, driven by Playwright.

Each test starts the real binary with ``--web 127.0.0.1:0`` (a free port) and opens the page
it prints. The page must load with no console error and no request leaving 127.0.0.1, draw its
3D canvas (WebGL through SwiftShader), command the vehicle through the same MAVLink path as a
ground station (checked on another link with pymavlink), refuse what it must, and play back a
recorded run.
"""

import io
import json
import math
import os
import re
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest
from PIL import Image
from playwright.sync_api import sync_playwright

from conftest import REPO, binary_path, ground_distance_m, wait_msg

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
# Chromium as this machine runs it: no sandbox for root, WebGL in software (SwiftShader), and
# none of its background connections to Google, which the closed network refuses.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
# Screenshots are kept here for a person to look at.
ARTEFACTS = REPO / "target" / "test-artefacts"


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.fail("Chromium is not installed: scripts/test installs Debian's chromium package")
    with sync_playwright() as p:
        yield launch(p)


def launch(p, attempts=3):
    """Headless Chromium, started again if it dies while starting (seen once, on a loaded
    machine, as TargetClosedError from launch itself)."""
    for attempt in range(attempts):
        try:
            return p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        except Exception:  # noqa: BLE001 — Playwright's errors have no common base to name
            if attempt == attempts - 1:
                raise
            time.sleep(1.0)
    raise AssertionError("unreachable")


class Page:
    """A browser page on the view, recording console errors and every request's host."""

    def __init__(self, browser, url):
        self.url = url
        self.context = browser.new_context(viewport={"width": 1280, "height": 800})
        self.page = self.context.new_page()
        self.errors = []
        self.hosts = set()
        self.page.on(
            "console", lambda m: self.errors.append(m.text) if m.type == "error" else None
        )
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("request", lambda r: self.hosts.add(r.url.split("/")[2]))
        # A page takes some 20 s to load and show its first state on a machine loaded with
        # builds (measured at a load average of 15 on 2 cores), the page before its split
        # into modules as the one after: the limits leave room for that.
        self.page.goto(url, timeout=60000)
        self.page.wait_for_function(
            "() => window.svquad && window.svquad.state !== null", timeout=60000
        )

    def state(self):
        return self.page.evaluate("window.svquad.state")

    def wait(self, js, timeout_s=30.0):
        # As a function, not a string: the page's CSP forbids eval, as it should.
        self.page.wait_for_function(f"() => ({js})", timeout=timeout_s * 1000)

    def answers(self):
        return self.page.evaluate("window.svquad.answers")

    def wait_answer(self, op, timeout_s=10.0):
        """The page's answer to its last request of ``op``."""
        self.wait(
            f"window.svquad.answers.some(a => a.op === {json.dumps(op)} || a.type === 'error')",
            timeout_s,
        )
        return [a for a in self.answers() if a.get("op") == op or a["type"] == "error"][-1]

    def slide(self, slider, value):
        """Moves a range input as a user lets go of it."""
        self.page.locator(f"#{slider}").evaluate(
            "(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); "
            "el.dispatchEvent(new Event('change')); }",
            value,
        )

    def canvas_png(self):
        return self.page.locator("#scene canvas").screenshot()

    def close(self):
        self.context.close()


@pytest.fixture
def view(browser):
    opened = []

    def open_page(url):
        p = Page(browser, url)
        opened.append(p)
        return p

    yield open_page
    for p in opened:
        p.close()


def ground_lines(png):
    """The share of the pixels of the ground between the vehicle and the charts (in the
    canvas's middle, clear of the panels) that are not the page's background colour."""
    image = Image.open(io.BytesIO(png)).convert("RGB")
    w, h = image.size
    region = image.crop((int(0.3 * w), int(0.56 * h), int(0.7 * w), int(0.7 * h)))
    pixels = list(region.get_flattened_data())
    return sum(p != (0x1B, 0x1F, 0x24) for p in pixels) / len(pixels)


def web_sim(sim, *args):
    s = sim("--web", "127.0.0.1:0", *args)
    assert s.web_url and s.web_url.startswith("http://127.0.0.1:"), s.describe()
    return s


def test_the_page_loads_clean_draws_and_the_ep1_slider_moves_the_plate(sim, view, dialect):
    s = web_sim(sim)
    conn = s.connect()
    page = view(s.web_url)
    time.sleep(1.0)
    before = page.canvas_png()
    assert ground_lines(before) > 0.003, "no grid drawn on the ground in front of the vehicle"
    page.slide("ep1", 0.1)
    assert page.wait_answer("plates")["result"] == "SENT"
    # Another link sees the plate go where the page put it.
    status = wait_msg(conn, "PLATE_STATUS", lambda m: abs(m.ep1_pos - 0.1) < 0.002, timeout=15)
    assert abs(status.ep1_setpoint - 0.1) < 1e-6
    page.wait("Math.abs(window.svquad.state.ep1 - 0.1) < 0.002", 10)
    time.sleep(0.5)
    after = page.canvas_png()
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    page.page.screenshot(path=str(ARTEFACTS / "web-view-ep1.png"))
    assert before != after, "the canvas did not change when EP1 moved"
    state = page.state()
    assert state["com_y"] > 0.005, state  # EP1 out to the right moves the COM right (+y)
    assert page.errors == [], page.errors
    port = s.web_url.split(":")[2].rstrip("/")
    assert page.hosts == {f"127.0.0.1:{port}"}, page.hosts


def test_arm_take_off_and_land_from_the_page_as_a_ground_station_sees_it(sim, view, dialect):
    s = web_sim(sim, "--speedup", "4")
    conn = s.connect()
    page = view(s.web_url)
    page.page.click("button[data-op=arm]")
    assert page.wait_answer("arm")["result"] == "ACCEPTED"
    wait_msg(conn, "HEARTBEAT", lambda m: m.base_mode & 128, timeout=10)
    page.page.fill("#takeoff-alt", "4")
    page.page.click("button[data-op=takeoff]")
    assert page.wait_answer("takeoff")["result"] == "ACCEPTED"
    wait_msg(conn, "LOCAL_POSITION_NED", lambda m: abs(-m.z - 4.0) < 0.3, timeout=30)
    page.wait("Math.abs(window.svquad.state.alt - 4) < 0.3", 10)
    # The README's picture: in the air, both plates out.
    page.slide("ep1", 0.12)
    page.slide("ep2", -0.08)
    page.wait("Math.abs(window.svquad.state.ep1 - 0.12) < 0.003", 10)
    page.wait("Math.abs(window.svquad.state.ep2 + 0.08) < 0.003", 10)
    time.sleep(2.0)
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    page.page.screenshot(path=str(ARTEFACTS / "web-view.png"))
    page.page.click("button[data-op=land]")
    assert page.wait_answer("land")["result"] == "ACCEPTED"
    wait_msg(conn, "HEARTBEAT", lambda m: not (m.base_mode & 128), timeout=60)
    page.wait("window.svquad.state.armed === false && window.svquad.state.landed === 'on_ground'")
    texts = [t["text"] for t in page.page.evaluate("window.svquad.texts")]
    assert any("Takeoff" in t for t in texts), texts
    assert page.errors == [], page.errors


def test_a_refused_command_shows_its_reason_in_the_page(sim, view, dialect):
    s = web_sim(sim)
    page = view(s.web_url)
    page.page.select_option("#mode", "OFFBOARD")
    a = page.wait_answer("mode")
    # As PX4: no offboard setpoint yet, so the switch is rejected, and the vehicle says why.
    assert a["result"] not in ("ACCEPTED", "IN_PROGRESS"), a
    assert "offboard" in a.get("reason", "").lower(), a
    shown = page.page.inner_text("#answer")
    assert a["result"] in shown and a["reason"] in shown, shown
    assert page.state()["mode"] == "POSCTL"


def test_a_malformed_or_hostile_message_gets_a_clear_error_and_moves_nothing(sim, view, dialect):
    s = web_sim(sim)
    conn = s.connect()
    page = view(s.web_url)
    replies = page.page.evaluate(
        """async () => {
        const ws = new WebSocket(`ws://${location.host}/ws`);
        const got = [];
        ws.onmessage = (e) => { const m = JSON.parse(e.data); if (m.type === 'error') got.push(m.error); };
        await new Promise((r) => { ws.onopen = r; });
        for (const bad of ['not json', '{"op":"plates","ep1_m":"far"}', '{"op":"plates","ep1_m":1e999}',
                           '{"op":"arm","force":true}', '{"op":"launch"}', '[1,2,3]',
                           '{"op":"plates","ep1_m":5}', '{"op":"select","vehicle":7}']) ws.send(bad);
        ws.send(new Uint8Array([0xfd, 9, 0, 0]));
        await new Promise((r) => setTimeout(r, 1500));
        ws.close();
        return got;
    }"""
    )
    assert any(r.startswith("malformed request") for r in replies), replies
    assert any("number out of range" in r for r in replies), replies
    assert any("unknown op 'launch'" in r for r in replies), replies
    assert any("vehicle 7 does not exist" in r for r in replies), replies
    assert any("binary messages" in r for r in replies), replies
    # An out-of-travel plate setpoint reaches the vehicle, which refuses it as it would any
    # client's and says why.
    wait_msg(conn, "STATUSTEXT", lambda m: "Setpoint ignored" in m.text, timeout=10)
    status = wait_msg(conn, "PLATE_STATUS", timeout=5)
    assert status.ep1_pos == 0.0 and status.ep1_setpoint == 0.0
    hb = wait_msg(conn, "HEARTBEAT", timeout=5)
    assert not hb.base_mode & 128
    assert s.proc.poll() is None


def raw_http(port, path, headers):
    """The status line of a GET with exactly these headers."""
    with socket.create_connection(("127.0.0.1", port), timeout=5) as c:
        lines = [f"GET {path} HTTP/1.1"] + [f"{k}: {v}" for k, v in headers.items()]
        c.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        return c.recv(4096).decode(errors="replace")


def test_requests_for_another_host_or_origin_are_refused(sim):
    s = web_sim(sim)
    port = int(s.web_url.split(":")[2].rstrip("/"))
    ok = raw_http(port, "/", {"Host": f"127.0.0.1:{port}", "Connection": "close"})
    assert ok.startswith("HTTP/1.1 200"), ok
    rebound = raw_http(port, "/", {"Host": f"attacker.example:{port}", "Connection": "close"})
    assert rebound.startswith("HTTP/1.1 403") and "DNS rebinding" in rebound, rebound
    upgrade = {
        "Host": f"127.0.0.1:{port}",
        "Origin": "http://attacker.example",
        "Connection": "Upgrade",
        "Upgrade": "websocket",
        "Sec-WebSocket-Version": "13",
        "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
    }
    cross = raw_http(port, "/ws", upgrade)
    assert cross.startswith("HTTP/1.1 403") and "Origin" in cross, cross
    upgrade["Origin"] = f"http://127.0.0.1:{port}"
    same = raw_http(port, "/ws", upgrade)
    assert same.startswith("HTTP/1.1 101"), same
    missing = raw_http(port, "/nothing.js", {"Host": f"127.0.0.1:{port}", "Connection": "close"})
    assert missing.startswith("HTTP/1.1 404"), missing


def test_with_signing_the_page_is_read_only_unless_web_control(sim, view, tmp_path, dialect):
    key = tmp_path / "key"
    key.write_text("ab" * 32 + "\n")
    s = web_sim(sim, "--signing-key", key)
    page = view(s.web_url)
    page.wait("document.querySelector('button[data-op=arm]').disabled === true", 10)
    reply = page.page.evaluate(
        """() => new Promise((done) => {
        const ws = new WebSocket(`ws://${location.host}/ws`);
        ws.onmessage = (e) => { const m = JSON.parse(e.data); if (m.type === 'error') done(m.error); };
        ws.onopen = () => ws.send('{"op":"arm"}');
    })"""
    )
    assert reply.startswith("read-only") and "--web-control" in reply, reply
    time.sleep(0.5)
    assert page.state()["armed"] is False

    s2 = web_sim(sim, "--signing-key", key, "--web-control")
    page2 = view(s2.web_url)
    page2.page.click("button[data-op=arm]")
    assert page2.wait_answer("arm")["result"] == "ACCEPTED"
    page2.wait("window.svquad.state.armed === true", 10)


def test_a_fleet_is_drawn_whole_and_the_selected_vehicle_is_the_one_commanded(sim, view, dialect):
    s = web_sim(sim, "--count", "3", "--shared-links")
    conn = s.connect()
    page = view(s.web_url)
    page.wait("window.svquad.vehicles === 3")
    page.page.select_option("#vehicle", "2")
    page.wait("window.svquad.state && window.svquad.state.sysid === 3", 10)
    page.page.click("button[data-op=arm]")
    assert page.wait_answer("arm")["result"] == "ACCEPTED"
    wait_msg(conn, "HEARTBEAT", lambda m: m.base_mode & 128, timeout=10, src=(3, 1))
    hb1 = wait_msg(conn, "HEARTBEAT", timeout=5, src=(1, 1))
    assert not hb1.base_mode & 128, "vehicle 1 was not the one selected"
    assert page.errors == [], page.errors


def test_a_fleet_stands_in_a_row_and_a_click_sends_the_selected_vehicle_where_it_points(
    sim, view, dialect
):
    # As PX4's Gazebo multi-vehicle script spaces its instances: 3 m apart, northwards.
    s = web_sim(sim, "--count", "3", "--shared-links")
    conn = s.connect()
    first = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=10, src=(1, 1))
    third = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=10, src=(3, 1))
    assert abs(ground_distance_m(first.lat, first.lon, third.lat, third.lon) - 6.0) < 0.05
    assert third.lat > first.lat and abs(third.lon - first.lon) <= 1, (first, third)
    page = view(s.web_url)
    page.wait("window.svquad.vehicles === 3")
    page.page.select_option("#vehicle", "2")
    page.wait("window.svquad.state && window.svquad.state.sysid === 3", 10)
    # The page draws the fleet in the first vehicle's frame.
    origin = page.page.evaluate("window.svquad.lastDetail.origin_ned")
    assert abs(origin[0] - 6.0) < 0.01 and abs(origin[1]) < 0.01, origin
    assert abs(page.state()["n"] - 6.0) < 0.05, page.state()
    page.page.click("button[data-op=arm]")
    assert page.wait_answer("arm")["result"] == "ACCEPTED"
    page.page.click("button[data-op=takeoff]")
    page.wait("window.svquad.state.alt > 4.5 && window.svquad.state.mode === 'AUTO.LOITER'", 60)
    page.page.check("#goto-click")
    box = page.page.locator("#scene canvas").bounding_box()
    x, y = box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.62
    aim = page.page.evaluate(f"window.svquad.scene.groundAt({x}, {y})")
    page.page.mouse.click(x, y)
    assert page.wait_answer("goto")["result"] == "ACCEPTED"
    # Vehicle 3 flies, in its own local frame, to the point under the click less its origin.
    want_n, want_e = aim["n"] - origin[0], aim["e"] - origin[1]
    lpn = wait_msg(
        conn,
        "LOCAL_POSITION_NED",
        lambda m: math.hypot(m.x - want_n, m.y - want_e) < 0.5,
        timeout=60,
        src=(3, 1),
    )
    assert abs(-lpn.z - 5.0) < 0.5, lpn
    assert page.errors == [], page.errors


def test_a_page_opened_on_a_vehicle_in_the_air_looks_down_on_it(sim, view, dialect):
    from conftest import arm_and_takeoff

    s = web_sim(sim)
    arm_and_takeoff(s.connect(), 6.0)
    page = view(s.web_url)
    page.wait("window.svquad.state.alt > 5.5")
    camera, target = page.page.evaluate(
        "[window.svquad.scene.camera.position.toArray(), "
        "window.svquad.scene.controls.target.toArray()]"
    )
    assert target[1] > 5.5, target  # it follows the vehicle (three.js y is up)
    assert camera[1] > target[1] + 1.0, (camera, target)
    assert ground_lines(page.canvas_png()) > 0.003, "the ground is not in view"


def test_a_replay_of_the_papers_ep1_step_reads_its_roll_at_5_s(view, tmp_path):
    out = tmp_path / "ep1"
    subprocess.run(
        [
            str(binary_path()),
            "scenario",
            str(REPO / "scenarios" / "paper" / "ep1_step_15cm.toml"),
            "--out",
            str(out),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    proc = subprocess.Popen(
        [str(binary_path()), "view", str(out), "--web", "127.0.0.1:0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        m = re.match(r"^svquad: view at (http://127\.0\.0\.1:\d+/) \(replay of ", line)
        assert m, line + proc.stderr.read() if proc.poll() is not None else line
        page = view(m.group(1))
        page.wait("window.svquad.mode === 'replay' && window.svquad.replay !== null")
        state = page.page.evaluate("window.svquad.seek(5.0)")
        assert abs(state["t"] - 5.0) < 1e-9, state
        assert abs(state["roll"] - 0.160) <= 0.02 * 0.160, state
        assert abs(state["ep1"] - 0.15) < 0.005, state
        # The page plays on from there.
        page.page.evaluate("window.svquad.play()")
        page.wait("window.svquad.state.t > 5.5", 10)
        assert page.errors == [], page.errors
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_view_refuses_what_is_not_a_trace(tmp_path):
    r = subprocess.run(
        [str(binary_path()), "view", str(tmp_path), "--web", "127.0.0.1:0"],
        capture_output=True,
        text=True,
        timeout=20,
        env={**os.environ},
    )
    assert r.returncode == 1
    assert "not a trace.csv, nor a folder holding one" in r.stderr, r.stderr


def test_the_default_view_port_in_use_only_skips_the_view_and_a_given_one_is_an_error(tmp_path):
    base = [str(binary_path()), "--gcs", "off", "--api", "off", "--tcp", "off"]
    base += ["--state-dir", str(tmp_path), "--speedup", "max", "--duration", "1"]
    busy = None
    for instance in range(200, 254):
        busy = socket.socket()
        try:
            busy.bind(("127.0.0.1", 8080 + instance))
            break
        except OSError:
            busy.close()
            busy = None
    assert busy is not None, "no free port in 8280…8333 to occupy"
    with busy:
        busy.listen()
        port = 8080 + instance
        r = subprocess.run(
            base + ["--instance", str(instance)], capture_output=True, text=True, timeout=30
        )
        assert r.returncode == 0, r.stderr
        assert f"svquad: no live view: 127.0.0.1:{port}" in r.stdout, r.stdout
        r = subprocess.run(
            base + ["--web", f"127.0.0.1:{port}"], capture_output=True, text=True, timeout=30
        )
        assert r.returncode == 1
        assert f"--web 127.0.0.1:{port}: cannot listen" in r.stderr, r.stderr


def test_a_flood_of_page_messages_costs_the_flight_nothing(sim, view, dialect):
    """20,000 messages down the WebSocket as fast as the browser sends them, malformed and
    valid ones mixed, while the vehicle hovers: heartbeats keep coming, the vehicle holds its
    altitude, and the view answers every malformed one."""
    s = web_sim(sim)
    conn = s.connect()
    from conftest import arm_and_takeoff

    arm_and_takeoff(conn, 3.0)
    page = view(s.web_url)
    result = page.page.evaluate(
        """async () => {
        const ws = new WebSocket(`ws://${location.host}/ws`);
        let errors = 0;
        ws.onmessage = (e) => { if (JSON.parse(e.data).type === 'error') errors += 1; };
        await new Promise((r) => { ws.onopen = r; });
        const t0 = performance.now();
        for (let i = 0; i < 20000; i++) {
            ws.send(i % 2 ? '{"op":' : `{"op":"plates","ep1_m":${(i % 100) / 1000}}`);
        }
        while (errors < 10000 && performance.now() - t0 < 60000) {
            await new Promise((r) => setTimeout(r, 100));
        }
        const seconds = (performance.now() - t0) / 1000;
        ws.close();
        return { errors, seconds };
    }"""
    )
    assert result["errors"] == 10000, result
    for _ in range(3):
        wait_msg(conn, "HEARTBEAT", timeout=2.5)
    lpn = wait_msg(conn, "LOCAL_POSITION_NED", timeout=5)
    assert abs(-lpn.z - 3.0) < 0.5, lpn
    assert s.proc.poll() is None


def test_a_vehicle_whose_system_id_is_shared_is_not_commanded_from_the_page(sim, view, dialect):
    # Past 254 the ids start again at 1: vehicle 254 is system 1, as vehicle 0 is.
    s = web_sim(sim, "--count", "256")
    page = view(s.web_url)
    page.wait("window.svquad.vehicles === 256")
    page.page.select_option("#vehicle", "254")
    page.wait("window.svquad.selected === 254 && window.svquad.state.sysid === 1", 10)
    page.page.click("button[data-op=arm]")
    a = page.wait_answer("arm")
    assert a["type"] == "error" and "shares system id 1 with vehicle 0" in a["error"], a
    time.sleep(0.5)
    assert page.page.evaluate("window.svquad.state.armed") is False


def test_the_mission_fence_and_home_reach_the_page_and_a_click_on_the_ground_is_a_goto(
    sim, view, dialect
):
    s = web_sim(sim, "--mission", REPO / "missions" / "rtl.plan")
    conn = s.connect()
    from conftest import arm_and_takeoff

    page = view(s.web_url)
    page.wait("window.svquad.snapshots > 2")
    detail = page.page.evaluate(
        "(() => { const d = window.svquad.lastDetail; return d && "
        "{ mission: d.mission.length, fence: d.fence.map(z => [z.inclusion, z.ne.length]), "
        "home: d.home_ned }; })()"
    )
    # rtl.plan: its waypoints, an inclusion circle of 150 m and an exclusion square.
    assert detail["mission"] >= 3, detail
    assert sorted(detail["fence"]) == [[False, 4], [True, 64]], detail
    assert detail["home"] == [0.0, 0.0, 0.0], detail
    arm_and_takeoff(conn, 5.0)
    page.page.check("#goto-click")
    box = page.page.locator("#scene canvas").bounding_box()
    # Below the middle of the view the camera looks at the ground.
    page.page.mouse.click(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.62)
    a = page.wait_answer("goto")
    assert a["result"] == "ACCEPTED", a
    page.wait(
        "window.svquad.lastDetail.target_ned && "
        "Math.hypot(window.svquad.lastDetail.target_ned[0], window.svquad.lastDetail.target_ned[1]) > 0.5",
        10,
    )
    target = page.page.evaluate("window.svquad.lastDetail.target_ned")
    assert abs(-target[2] - 5.0) < 0.5, target  # at the altitude it flew


# Records every field of a message read through it, and every field read that the message
# lacks; "[]" stands for each element of an array, whose indices and methods are not fields.
WATCH_READS_JS = """
(message) => {
    const join = (path, key) => (path ? `${path}.${key}` : key);
    const read = new Set();
    const missing = new Set();
    const watch = (v, path) => {
        if (v === null || typeof v !== 'object') return v;
        return new Proxy(v, {
            get(target, key, receiver) {
                const x = Reflect.get(target, key, receiver);
                if (typeof key !== 'string') return x;
                if (Array.isArray(target)) return /^[0-9]+$/.test(key) ? watch(x, `${path}[]`) : x;
                const p = join(path, key);
                (Object.hasOwn(target, key) ? read : missing).add(p);
                return watch(x, p);
            },
        });
    };
    return { watched: watch(message, ''), read, missing };
}
"""

# Every field of a message, and the arrays in it that are empty (whose elements' fields it
# cannot show).
FIELDS_JS = """
(message) => {
    const join = (path, key) => (path ? `${path}.${key}` : key);
    const sent = new Set();
    const empty = [];
    const walk = (v, path) => {
        if (Array.isArray(v)) {
            if (!v.length) empty.push(path);
            v.forEach((x) => walk(x, `${path}[]`));
        } else if (v !== null && typeof v === 'object') {
            for (const [key, x] of Object.entries(v)) {
                sent.add(join(path, key));
                walk(x, join(path, key));
            }
        }
    };
    walk(message, '');
    return { sent, empty };
}
"""


def test_the_page_reads_every_field_of_the_snapshot_rust_sends_and_no_other(sim, view, dialect):
    """The snapshot is defined once, by its serde types in src/web/feed.rs; web/feed.js is the
    page's only reader of it. Its `readSnapshot` runs here on a real snapshot from the binary,
    every field watched: a field it reads that Rust does not send fails this, and so does a
    field sent that it neither reads nor names in its UNUSED with a reason."""
    # rtl.plan gives the vehicle a mission and a fence: no array in the snapshot is empty, so
    # the fields of the fence's zones are in it too.
    s = web_sim(sim, "--mission", REPO / "missions" / "rtl.plan")
    page = view(s.web_url)
    got = page.page.evaluate(
        f"""async () => {{
        const {{ readSnapshot, UNUSED }} = await import('/feed.js');
        const message = await new Promise((done) => {{
            const ws = new WebSocket(`ws://${{location.host}}/ws`);
            ws.onmessage = (e) => {{
                const m = JSON.parse(e.data);
                if (m.type === 'snapshot' && m.details.length) {{ ws.close(); done(m); }}
            }};
        }});
        const {{ sent, empty }} = ({FIELDS_JS})(message);
        const {{ watched, read, missing }} = ({WATCH_READS_JS})(message);
        readSnapshot(watched);
        return {{ sent: [...sent], empty, read: [...read], missing: [...missing],
                 unused: Object.keys(UNUSED) }};
    }}"""
    )
    sent, read, unused = set(got["sent"]), set(got["read"]), set(got["unused"])
    # app.js reads `type` of every message, to hand a snapshot to readSnapshot.
    read.add("type")
    assert got["empty"] == [], f"empty arrays: their elements' fields go unchecked: {got}"
    assert {"poses[].ned", "details[].alt_m", "details[].fence[].ne"} <= sent, sorted(sent)
    assert got["missing"] == [], f"the page reads fields Rust does not send: {got['missing']}"
    assert sorted(sent - read - unused) == [], "sent, but neither read nor in feed.js's UNUSED"
    assert sorted(unused - sent) == [], "feed.js's UNUSED names fields Rust does not send"
    assert sorted(unused & read) == [], "feed.js's UNUSED names fields the page reads"
    assert page.errors == [], page.errors
