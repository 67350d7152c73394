"""The plates in the tools people use: the shipped pymavlink dialect package, QGroundControl's
MAVLink actions file, and the MAVProxy module (``module load svquad``).

The Python package under python/ is installed into the test environment by scripts/test, as a
user installs it (``pip install ./python``); the tests that use it check they get it from
site-packages, not from the source tree.
"""

import importlib.util
import json
import math
import subprocess
import sys
import time

import pytest

from client_support import isolation_args
from conftest import REPO, command_long, wait_msg
from test_mavproxy import mavproxy, wait_connected  # noqa: F401  (the fixture is used by name)

ACTIONS = REPO / "integrations" / "qgroundcontrol" / "svquad_plates.json"
SHIPPED = REPO / "python" / "svquad" / "mavlink" / "svquad.py"


def plate_status(observer, cond, timeout=10.0):
    return wait_msg(observer, "PLATE_STATUS", cond, timeout=timeout)


# --------------------------------------------------------------------------------------------
# pymavlink: the shipped dialect module
# --------------------------------------------------------------------------------------------


def test_the_shipped_pymavlink_module_is_what_mavgen_makes_of_svquad_xml(tmp_path):
    loader = importlib.machinery.SourceFileLoader("gen_pymavlink", str(REPO / "scripts" / "gen-pymavlink"))
    spec = importlib.util.spec_from_loader("gen_pymavlink", loader)
    gen = importlib.util.module_from_spec(spec)
    loader.exec_module(gen)
    fresh = tmp_path / "svquad.py"
    gen.generate(fresh)
    assert fresh.read_bytes() == SHIPPED.read_bytes(), (
        "python/svquad/mavlink/svquad.py is out of date: run .venv/bin/python scripts/gen-pymavlink"
    )


USER_SCRIPT = """
import sys
from pymavlink import mavutil
from svquad.mavlink import svquad, use
import svquad as package
assert "site-packages" in package.__file__, package.__file__
use()
conn = mavutil.mavlink_connection(sys.argv[1], dialect="svquad", source_system=254)
conn.wait_heartbeat(timeout=10)
conn.mav.command_long_send(1, 1, svquad.MAV_CMD_DO_SET_PLATES, 0, 0.08, float("nan"), float("nan"), 0, 0, 0, 0)
deadline = __import__("time").monotonic() + 10
while __import__("time").monotonic() < deadline:
    m = conn.recv_match(type="PLATE_STATUS", blocking=True, timeout=1)
    if m is not None and abs(m.ep1_pos - 0.08) < 0.002:
        print(f"EP1 {m.ep1_pos:.6f} mode {m.mode}")
        break
else:
    sys.exit("no PLATE_STATUS at 0.08 m")
"""


@pytest.mark.timeout(60)
def test_pip_installed_dialect_talks_to_the_vehicle_without_mavgen(sim, tmp_path):
    vehicle = sim()
    out = subprocess.run(
        [sys.executable, "-c", USER_SCRIPT, f"udpout:127.0.0.1:{vehicle.udp_port}"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=40,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    ep1, mode = out.stdout.split()[1::2]
    assert abs(float(ep1) - 0.08) <= 0.002 and int(mode) == 0, out.stdout


# --------------------------------------------------------------------------------------------
# QGroundControl: the MAVLink actions file
# --------------------------------------------------------------------------------------------


def qgc_actions(path):
    """The actions as QGroundControl's MavlinkActionManager reads the file: the file type and
    version are checked, label, description and mavCmd are required, compId defaults to the
    autopilot (1) and each param1…param7 to 0 (JSON has no NaN)."""
    doc = json.loads(path.read_text())
    assert doc.get("fileType") == "MavlinkActions" and doc.get("version") == 1
    actions = []
    for a in doc["actions"]:
        for key in ("label", "description", "mavCmd"):
            assert key in a, f"{key} missing in {a}"
        params = [float(a.get(f"param{i}", 0.0)) for i in range(1, 8)]
        actions.append((a["label"], int(a["mavCmd"]), int(a.get("compId", 1)), params))
    return actions


@pytest.mark.timeout(90)
def test_each_qgc_action_is_accepted_and_the_plates_go_where_it_says(sim, dialect):
    m = dialect
    conn = sim().connect()
    actions = qgc_actions(ACTIONS)
    labels = [label for label, *_ in actions]
    for wanted in ("EP1 0 cm", "EP1 5 cm", "EP1 10 cm", "EP1 15 cm", "EP2 15 cm", "Assist on", "Assist off", "Lock plates"):
        assert wanted in labels
    modes = {0: m.PLATE_MODE_MANUAL, 1: m.PLATE_MODE_ASSIST, 2: m.PLATE_MODE_LOCKED}
    for label, cmd, comp, p in actions:
        assert cmd == m.MAV_CMD_DO_SET_PLATES, label
        ack = command_long(conn, cmd, *p, target=(1, comp))
        assert ack.result == m.MAV_RESULT_ACCEPTED, (label, ack)
        mode = modes[int(p[2])]
        # Manual: the plates go to the setpoints; locked: to neutral; assist: the controller's.
        want = (p[0], p[1]) if mode == m.PLATE_MODE_MANUAL else (0.0, 0.0)
        status = plate_status(
            conn,
            lambda s: s.mode == mode and math.hypot(s.ep1_pos - want[0], s.ep2_pos - want[1]) < 0.003,
            timeout=10,
        )
        print(f"{label}: EP1 {status.ep1_pos:.3f} EP2 {status.ep2_pos:.3f} mode {status.mode}")


# --------------------------------------------------------------------------------------------
# MAVProxy: module load svquad
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(90)
def test_mavproxy_module_moves_the_plates_and_shows_them(sim, mavproxy, dialect, tmp_path):  # noqa: F811
    m = dialect
    vehicle = sim("--tcp", "127.0.0.1:0", *isolation_args(tmp_path))
    observer = vehicle.connect()
    proxy = mavproxy(f"tcp:127.0.0.1:{vehicle.tcp_port}")
    wait_connected(proxy)
    since = time.monotonic()
    proxy.send("module load svquad")
    proxy.wait_line(r"Loaded module svquad", 10, since=since)
    proxy.send("plates ep1 0.1")
    plate_status(observer, lambda s: abs(s.ep1_setpoint - 0.1) < 1e-6 and abs(s.ep1_pos - 0.1) < 0.003)
    proxy.send("plates ep2 -0.05")
    plate_status(observer, lambda s: abs(s.ep2_pos + 0.05) < 0.003 and abs(s.ep1_setpoint - 0.1) < 1e-6)
    since = time.monotonic()
    proxy.send("plates")
    _, line = proxy.wait_line(r"^Plates: EP1 \+0\.1\d\d m", 10, since=since)
    assert "(set -0.050)" in line and "manual" in line, line
    proxy.send("plates mode assist")
    plate_status(observer, lambda s: s.mode == m.PLATE_MODE_ASSIST)
    since = time.monotonic()
    proxy.send("plates ep1 0.5")  # beyond the travel: the vehicle refuses and says why
    proxy.wait_line(r"Plates denied: EP1 0\.500 m beyond", 10, since=since)
    since = time.monotonic()
    proxy.send("plates ep1 far")
    proxy.wait_line(r"plates: not a number", 10, since=since)
