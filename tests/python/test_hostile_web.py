"""Hostile pages against the live view: the real binary serving on every address (0.0.0.0),
met by a raw HTTP client, a WebSocket client (``websockets``) and a real browser (Chromium), all
on 127.0.0.1.

* The socket opens only for the page's own origin: its scheme and the request's Host, exactly.
  On 0.0.0.0 the view answers any of the machine's addresses as a Host, so a page served from
  another address that names this port would otherwise be let in.
* With ``--web-control`` beyond loopback, the view signs what a page sends: only a page that
  shows the control token svquad printed at start may command. Without it the page is
  read-only, whatever its Origin.
"""

import json
import re
import socket
import time

import pytest
from websockets.sync.client import connect as ws_connect

from test_web_view import browser, view  # noqa: F401 — the browser fixtures

KEY_HEX = "ab" * 32
TOKEN_IN_BANNER = re.compile(r"^svquad: view at http://127\.0\.0\.1:(\d+)/\?token=([0-9A-Za-z_-]+)")
NO_PREFLIGHT_DISARM = "COM_DISARM_PRFLT -1\n"


def raw_http(port, path, headers):
    """The status line and first bytes of a GET with exactly these headers."""
    with socket.create_connection(("127.0.0.1", port), timeout=5) as c:
        lines = [f"GET {path} HTTP/1.1"] + [f"{k}: {v}" for k, v in headers.items()]
        c.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        return c.recv(4096).decode(errors="replace")


def upgrade_headers(port, origin):
    return {
        "Host": f"127.0.0.1:{port}",
        "Origin": origin,
        "Connection": "Upgrade",
        "Upgrade": "websocket",
        "Sec-WebSocket-Version": "13",
        "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
    }


def view_port(s):
    return int(s.web_url.split(":")[2].rstrip("/"))


def banner_token(s):
    """The port and the control token of the view line svquad printed at start."""
    for line in s.stdout_tail:
        m = TOKEN_IN_BANNER.match(line)
        if m:
            return int(m.group(1)), m.group(2)
    raise AssertionError(f"no view line with a token\n{s.describe()}")


def controlled_sim(sim, tmp_path, *args, web="0.0.0.0:0"):
    """A vehicle that requires signing, its view at ``web`` with --web-control."""
    key = tmp_path / "key"
    key.write_text(KEY_HEX + "\n")
    params = tmp_path / "p.params"
    params.write_text(NO_PREFLIGHT_DISARM)
    return sim("--web", web, "--web-control", "--signing-key", key, "--params", params, *args)


def ws_session(port, query="", headers=None):
    """A WebSocket to the view from the page's own origin (a context manager)."""
    return ws_connect(
        f"ws://127.0.0.1:{port}/ws{query}",
        origin=f"http://127.0.0.1:{port}",
        additional_headers=headers,
        open_timeout=10,
    )


def hello(ws):
    """The first message of a session: the view's hello."""
    m = json.loads(ws.recv(timeout=10))
    assert m["type"] == "hello", m
    return m


def answer_to(ws, request_id, timeout_s=10.0):
    """The view's answer (ack or error) to request ``request_id``; snapshots are skipped."""
    while True:
        m = json.loads(ws.recv(timeout=timeout_s))
        if m["type"] in ("ack", "error") and m.get("id") == request_id:
            return m


def armed_in_snapshot(ws):
    while True:
        m = json.loads(ws.recv(timeout=10))
        if m["type"] == "snapshot" and m["details"]:
            return m["details"][0]["armed"]


def test_a_socket_opened_by_another_addresss_page_on_an_any_address_view_gets_403(sim):
    s = sim("--web", "0.0.0.0:0")
    port = view_port(s)
    foreign = raw_http(port, "/ws", upgrade_headers(port, f"http://203.0.113.9:{port}"))
    assert foreign.startswith("HTTP/1.1 403") and "Origin" in foreign, foreign
    # The Host alone is one the view answers, and its own origin opens the socket.
    page = raw_http(port, "/", {"Host": f"203.0.113.9:{port}", "Connection": "close"})
    assert page.startswith("HTTP/1.1 200"), page
    own = raw_http(port, "/ws", upgrade_headers(port, f"http://127.0.0.1:{port}"))
    assert own.startswith("HTTP/1.1 101"), own
    other_scheme = raw_http(port, "/ws", upgrade_headers(port, f"https://127.0.0.1:{port}"))
    assert other_scheme.startswith("HTTP/1.1 403"), other_scheme


def test_web_control_beyond_loopback_arms_only_with_the_token_printed_at_start(sim, tmp_path):
    s = controlled_sim(sim, tmp_path)
    port, token = banner_token(s)
    assert port == view_port(s)
    assert len(token) >= 16, token
    wrong_token = token[:-1] + ("0" if token[-1] != "0" else "1")
    with ws_session(port) as bare, ws_session(port, "?token=" + wrong_token) as wrong:
        for ws, request_id in ((bare, 1), (wrong, 2)):
            assert hello(ws)["may_command"] is False
            ws.send(json.dumps({"id": request_id, "op": "arm"}))
            refused = answer_to(ws, request_id)
            assert refused["type"] == "error" and "token" in refused["error"], refused
        assert armed_in_snapshot(bare) is False
    with ws_session(port, "?token=" + token) as ok:
        assert hello(ok)["may_command"] is True
        ok.send(json.dumps({"id": 3, "op": "arm"}))
        assert answer_to(ok, 3)["result"] == "ACCEPTED"


def test_the_token_may_come_as_a_bearer_header_and_a_given_one_is_checked(sim, tmp_path):
    token = "a-token-of-our-own_0123"
    s = controlled_sim(sim, tmp_path, "--web-token", token)
    port, printed = banner_token(s)
    assert printed == token
    with ws_session(port, headers={"Authorization": f"Bearer {token}"}) as ws:
        assert hello(ws)["may_command"] is True


def test_a_short_web_token_stops_the_start_saying_why(tmp_path):
    import subprocess

    from conftest import binary_path

    run = subprocess.run(
        [str(binary_path()), "--web", "0.0.0.0:0", "--web-control", "--web-token", "short",
         "--gcs", "off", "--api", "off", "--tcp", "off", "--state-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=30,
    )
    assert run.returncode != 0, run
    assert "--web-token" in run.stderr and "at least 16" in run.stderr, run.stderr


def test_the_page_opened_at_the_printed_address_commands_and_one_without_the_token_cannot(
    sim, view, tmp_path  # noqa: F811 — the fixture imported above
):
    s = controlled_sim(sim, tmp_path)
    port, token = banner_token(s)
    bare = view(f"http://127.0.0.1:{port}/")
    bare.wait("document.querySelector('button[data-op=arm]').disabled === true", 10)
    assert "token" in bare.page.inner_text("#answer")
    page = view(f"http://127.0.0.1:{port}/?token={token}")
    page.wait("document.querySelector('button[data-op=arm]').disabled === false", 10)
    page.page.click("button[data-op=arm]")
    assert page.wait_answer("arm")["result"] == "ACCEPTED"
    page.wait("window.svquad.state.armed === true", 10)
    assert page.errors == [], page.errors


class Answers:
    """A page's socket read as it comes: every ack and error kept by request id (the first one
    of each), every STATUSTEXT kept in order."""

    def __init__(self, ws):
        self.ws = ws
        self.by_id = {}
        self.texts = []

    def _pump(self, deadline, waiting_for):
        remaining = deadline - time.monotonic()
        assert remaining > 0, f"no {waiting_for}: answers {self.by_id}, texts {self.texts}"
        m = json.loads(self.ws.recv(timeout=remaining))
        if m["type"] in ("ack", "error"):
            self.by_id.setdefault(m.get("id"), m)
        elif m["type"] == "text":
            self.texts.append(m["text"])

    def until_answered(self, request_id, timeout_s=15.0):
        deadline = time.monotonic() + timeout_s
        while request_id not in self.by_id:
            self._pump(deadline, f"answer to request {request_id}")
        return self.by_id[request_id]

    def until_text(self, pattern, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        start = len(self.texts)
        while not any(re.search(pattern, t) for t in self.texts[start:]):
            self._pump(deadline, f"text matching {pattern!r}")


def test_a_command_lost_on_the_way_is_told_so_and_never_takes_a_later_ones_answer(
    sim, tmp_path
):
    """A ground station re-keys the vehicle while the view still signs with the old key: the
    view's ARM is lost (ignored as wrongly signed). Once the key is back, the next answer to an
    ARM is that ARM's, never the lost one's, and the lost one is told it went unanswered."""
    from test_signing import OTHER_KEY, fresh_timestamp, open_link, sign_with

    key = bytes.fromhex(KEY_HEX)
    s = controlled_sim(sim, tmp_path, web="127.0.0.1:0")  # on loopback: no token asked
    gcs = open_link(s, key)
    with ws_session(view_port(s)) as ws:
        hello(ws)
        page = Answers(ws)
        gcs.mav.setup_signing_send(1, 1, list(OTHER_KEY), fresh_timestamp(gcs))
        page.until_text("Signing key installed")
        ws.send(json.dumps({"id": 1, "op": "arm"}))  # signed with the old key: ignored
        # The view answers a plate setpoint once it has queued it, so the ARM before it is
        # queued too, ahead of anything the ground station sends from now on.
        ws.send(json.dumps({"id": 10, "op": "plates", "ep1_m": 0.0}))
        assert page.until_answered(10)["result"] == "SENT"
        sign_with(gcs, OTHER_KEY, link_id=2)
        gcs.mav.signing.timestamp = fresh_timestamp(gcs)
        gcs.mav.setup_signing_send(1, 1, list(key), fresh_timestamp(gcs))
        page.until_text("Signing key installed")
        ws.send(json.dumps({"id": 2, "op": "arm"}))
        lost = page.until_answered(1)
        assert lost["type"] == "error" and "no answer" in lost["error"], page.by_id
        if 2 in page.by_id:  # sent while 1 was in flight: refused, not sent
            assert page.by_id[2]["type"] == "error" and "busy" in page.by_id[2]["error"]
        ws.send(json.dumps({"id": 3, "op": "arm"}))
        accepted = page.until_answered(3)
        assert accepted["type"] == "ack" and accepted["result"] == "ACCEPTED", page.by_id
