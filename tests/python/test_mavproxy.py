"""MAVProxy (the real ``MAVProxy`` 1.8.75 from PyPI) driving svquad through its stdin.

MAVProxy runs as a user would start it (its default module list less the terrain module,
which downloads from the internet; ``--no-state`` so that it writes no logs), with ``HOME`` pointed at a temporary directory (it creates ``~/.mavproxy``, a
terrain cache and a matplotlib config there) and commands typed on its standard input. Each
claim is confirmed from the vehicle's side by a pymavlink observer on the simulator's own UDP
server link, not from MAVProxy's word.

What MAVProxy sends is in /work/shared/research/qgc_mavproxy.md §4. Two client facts shape the
tests (neither is something the vehicle can change):

* ``takeoff ALT`` sends NAV_TAKEOFF with param7 = ALT unchanged; PX4 (and svquad) read param7 as
  an AMSL altitude, so a PX4 user types home AMSL + height (``takeoff 498`` for 10 m over a
  488 m home).
* ``mode NAME`` resolves NAME in pymavlink's PX4 table, then hands the table's (base, main, sub)
  tuple to ``set_mode``, which packs it into param1 and fails with "required argument is not a
  float" before anything is sent (MAVProxy 1.8.75 mavproxy_mode.py cmd_mode + pymavlink 2.4.50
  mavutil.set_mode_px4; research §4.2 "mode LOITER with PX4 fails"). The tests check that the
  names resolve, and when MAVProxy hits that bug they switch with MAVProxy's generic
  ``long MAV_CMD_DO_SET_MODE 1 MAIN SUB``, which it does send.
"""

import os
import queue
import re
import signal
import struct
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import pytest
from pymavlink import mavutil

from client_support import free_port, isolate_home, isolation_args
from conftest import REPO, is_armed, px4_custom_mode, wait_msg


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """Nothing this suite starts writes to the real home directory."""
    return isolate_home(monkeypatch, tmp_path)


MAVPROXY_BUG = "required argument is not a float"
# MAVProxy 1.8.75's default module list without "terrain": that module's start-up
# (ElevationModel -> SRTMDownloader.loadFileList) fetches a file list from terrain.ardupilot.org,
# and these tests talk to 127.0.0.1 only. Nothing else in the list opens a network connection.
MODULES = (
    "log,signing,wp,rally,fence,ftp,param,relay,tuneopt,arm,mode,calibration,rc,auxopt,misc,"
    "cmdlong,battery,output,adsb,layout"
)
NAV_COMMANDS = {16, 17, 18, 19, 20, 21, 22, 93}  # waypoint, loiters, RTL, land, takeoff, delay
PARAMS_PROMPT_S = 5.0  # MAVProxy without the FTP NAK waits ~11 s before PARAM_REQUEST_LIST


def mavproxy_script():
    """mavproxy.py of the Python running the tests (the venv's)."""
    candidate = Path(sys.executable).parent / "mavproxy.py"
    if not candidate.exists():
        pytest.fail(f"{candidate} missing: install tests/python/requirements.txt")
    return candidate


class MavProxy:
    """A MAVProxy process: commands go to its stdin, its stdout is collected line by line."""

    def __init__(self, master, home, extra=()):
        env = {**os.environ, "HOME": str(home), "MPLCONFIGDIR": str(home / "mpl")}
        env.pop("DISPLAY", None)  # no map or console windows
        self.cmd = [
            sys.executable,
            str(mavproxy_script()),
            f"--master={master}",
            "--no-state",
            f"--default-modules={MODULES}",
            *extra,
        ]
        self.proc = subprocess.Popen(
            self.cmd,
            cwd=home,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            start_new_session=True,  # its own process group: stop() ends all of it
        )
        self.lines = []  # (monotonic time, line)
        self._new = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for raw in self.proc.stdout:
            # MAVProxy prints its prompt ("POSCTL> ") before output on the same line.
            line = re.sub(r"^(?:\S+> )+", "", raw.rstrip("\r\n"))
            entry = (time.monotonic(), line)
            self.lines.append(entry)
            self._new.put(entry)

    def send(self, command):
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def output(self):
        return "\n".join(line for _, line in self.lines)

    def wait_line(self, pattern, timeout, since=0.0):
        """The first output line (printed after ``since``) matching the regex ``pattern``."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        for stamp, line in list(self.lines):
            if stamp >= since and regex.search(line):
                return stamp, line
        while (remaining := deadline - time.monotonic()) > 0:
            try:
                stamp, line = self._new.get(timeout=remaining)
            except queue.Empty:
                break
            if stamp >= since and regex.search(line):
                return stamp, line
        tail = "\n".join(line for _, line in self.lines[-30:])
        raise AssertionError(
            f"MAVProxy printed no line matching {pattern!r} in {timeout} s:\n{tail}"
        )

    def stop(self):
        """Closes stdin (MAVProxy exits on EOF); terminates, then kills, its process group."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._signal_group(signal.SIGTERM)
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                self._signal_group(signal.SIGKILL)
                self.proc.wait(timeout=3)
        self._signal_group(signal.SIGKILL)  # any helper process it left behind
        self._reader.join(timeout=3)

    def _signal_group(self, sig):
        try:
            os.killpg(self.proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass


@pytest.fixture
def mavproxy(tmp_path):
    """Factory: ``mavproxy(master, *extra)`` starts MAVProxy with an isolated HOME."""
    started = []

    def start(master, *extra):
        home = tmp_path / f"mavproxy-home-{len(started)}"
        home.mkdir()
        proxy = MavProxy(master, home, extra)
        started.append(proxy)
        return proxy

    yield start
    for proxy in started:
        proxy.stop()


def wait_connected(proxy, timeout=15.0):
    """Waits until MAVProxy found the vehicle and downloaded every parameter; returns the count."""
    detected, _ = proxy.wait_line(r"Detected vehicle 1:1 on link", timeout)
    received, line = proxy.wait_line(r"Received \d+ parameters", timeout)
    count = int(re.search(r"Received (\d+) parameters", line).group(1))
    took = received - detected
    print(f"MAVProxy: parameters {took:.2f} s after detecting the vehicle")
    assert took < PARAMS_PROMPT_S, f"parameter download took {took:.1f} s"
    return count


def vehicle_param_count(observer):
    observer.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    return wait_msg(observer, "PARAM_VALUE", lambda p: p.param_id == "MIS_TAKEOFF_ALT").param_count


def read_param(observer, name):
    observer.mav.param_request_read_send(1, 1, name.encode(), -1)
    return wait_msg(observer, "PARAM_VALUE", lambda p: p.param_id == name)


def int_value(param_value):
    """The INT32 carried byte-wise (PX4 encoding) in PARAM_VALUE.param_value."""
    return struct.unpack("<i", struct.pack("<f", param_value))[0]


def poll_param(observer, name, cond, timeout=10.0):
    """Reads ``name`` from the vehicle until its value satisfies ``cond``."""
    deadline = time.monotonic() + timeout
    while True:
        value = read_param(observer, name)
        if cond(value.param_value) or time.monotonic() > deadline:
            assert cond(value.param_value), f"{name} is {value.param_value} on the vehicle"
            return value
        time.sleep(0.2)


def set_mode(proxy, observer, name):
    """``mode NAME`` in MAVProxy; falls back to ``long DO_SET_MODE`` on MAVProxy's PX4 bug."""
    base, main, sub = mavutil.px4_map[name]
    since = time.monotonic()
    proxy.send(f"mode {name}")
    wanted = px4_custom_mode(main, sub)
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        printed = [line for stamp, line in proxy.lines if stamp >= since]
        assert not any(line.startswith("Unknown mode") for line in printed), printed
        if any(MAVPROXY_BUG in line for line in printed):
            warnings.warn(
                f"MAVProxy 'mode {name}' hit its PX4 tuple bug ({MAVPROXY_BUG}); "
                f"switching with 'long MAV_CMD_DO_SET_MODE 1 {main} {sub}'",
                stacklevel=2,
            )
            proxy.send(f"long MAV_CMD_DO_SET_MODE 1 {main} {sub}")
            break
        try:
            wait_msg(observer, "HEARTBEAT", lambda h: h.custom_mode == wanted, timeout=0.3)
            return
        except AssertionError:
            continue
    wait_msg(observer, "HEARTBEAT", lambda h: h.custom_mode == wanted, timeout=5)
    # MAVProxy names the vehicle's new mode from its heartbeat.
    proxy.wait_line(rf"^Mode {name}$", 5, since=since)


def arm(proxy, observer):
    """``arm throttle``; the vehicle must report itself armed (else: what MAVProxy printed)."""
    since = time.monotonic()
    proxy.send("arm throttle")
    try:
        wait_msg(observer, "HEARTBEAT", is_armed, timeout=5)
    except AssertionError:
        printed = "\n".join(line for stamp, line in proxy.lines if stamp >= since)
        raise AssertionError(
            f"'arm throttle' did not arm the vehicle; MAVProxy printed:\n{printed}"
        ) from None
    proxy.wait_line(r"COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", 5, since=since)


def waypoint_files():
    return sorted((REPO / "missions").glob("*.waypoints"))


def read_waypoints(path):
    """The items of a QGC WPL 110 file, as MAVProxy sends them (every line, home included)."""
    text = path.read_text().splitlines()
    lines = [row.split() for row in text if row.strip() and not row.startswith("#")]
    assert lines[0][:2] == ["QGC", "WPL"], f"{path} is not a QGC WPL file"
    return [[float(v) for v in fields] for fields in lines[1:]]


# --------------------------------------------------------------------------------------------
# The tests
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_mavproxy_over_tcp_downloads_parameters_promptly_and_sets_one(sim, mavproxy, tmp_path):
    vehicle = sim("--tcp", "127.0.0.1:0", *isolation_args(tmp_path))
    observer = vehicle.connect()
    proxy = mavproxy(f"tcp:127.0.0.1:{vehicle.tcp_port}")

    count = wait_connected(proxy)
    assert count == vehicle_param_count(observer)
    output = proxy.output()
    assert "fence breach" not in output, "MAVProxy's fence module saw an unhealthy fence"
    assert "FTP: request timed out" not in output

    # A float and an INT32 parameter; the vehicle confirms both (the INT32 byte-wise).
    since = time.monotonic()
    proxy.send("param set NAV_ACC_RAD 3.5")
    proxy.send("param set NAV_DLL_ACT 2")
    nav_acc_rad = poll_param(observer, "NAV_ACC_RAD", lambda v: v == pytest.approx(3.5))
    assert nav_acc_rad.param_type == mavutil.mavlink.MAV_PARAM_TYPE_REAL32
    nav_dll = poll_param(observer, "NAV_DLL_ACT", lambda v: int_value(v) == 2)
    assert nav_dll.param_type == mavutil.mavlink.MAV_PARAM_TYPE_INT32
    # MAVProxy shows the values it now holds.
    proxy.send("param show NAV_ACC_RAD")
    proxy.wait_line(r"^NAV_ACC_RAD\s+3\.5", 5, since=since)
    proxy.send("param show NAV_DLL_ACT")
    proxy.wait_line(r"^NAV_DLL_ACT\s+2(\.0)?$", 5, since=since)

    # MAVProxy's 'reboot' (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN) starts the vehicle again; what it
    # stores stays.
    since = time.monotonic()
    proxy.send("reboot")
    proxy.wait_line(r"PREFLIGHT_REBOOT_SHUTDOWN: ACCEPTED", 5, since=since)
    proxy.wait_line(r"Rebooted: disarmed at the boot position", 5, since=since)
    assert read_param(observer, "NAV_ACC_RAD").param_value == pytest.approx(3.5)


@pytest.mark.timeout(90)
def test_mavproxy_takeoff_10_takes_off_to_the_minimum_altitude_as_on_px4(sim, mavproxy, tmp_path):
    """MAVProxy's ``takeoff 10`` sends 10 m AMSL, far below a 488 m home: PX4 raises it to
    home + MIS_TAKEOFF_ALT and says "Using minimum takeoff altitude: 2.50 m"; so does svquad,
    and the vehicle climbs to 2.5 m and stays armed."""
    gcs_port = free_port("udp")
    vehicle = sim("--gcs", f"127.0.0.1:{gcs_port}", "--speedup", "2", *isolation_args(tmp_path))
    observer = vehicle.connect()
    proxy = mavproxy(f"udpin:127.0.0.1:{gcs_port}")
    wait_connected(proxy)
    since = time.monotonic()
    arm(proxy, observer)
    proxy.send("takeoff 10")
    proxy.wait_line(r"COMMAND_ACK: NAV_TAKEOFF: ACCEPTED", 5, since=since)
    proxy.wait_line(r"Using minimum takeoff altitude: 2\.50 m", 5, since=since)
    wait_msg(
        observer,
        "GLOBAL_POSITION_INT",
        lambda g: abs(g.relative_alt / 1e3 - 2.5) <= 0.3,
        timeout=30,
        hold_s=1.0,
    )
    assert is_armed(wait_msg(observer, "HEARTBEAT", timeout=5)), "disarmed after the takeoff"


@pytest.mark.timeout(90)
def test_mavproxy_over_udp_modes_arm_takeoff_and_offboard(sim, mavproxy, tmp_path):
    gcs_port = free_port("udp")
    vehicle = sim("--gcs", f"127.0.0.1:{gcs_port}", "--speedup", "2", *isolation_args(tmp_path))
    observer = vehicle.connect()
    proxy = mavproxy(f"udpin:127.0.0.1:{gcs_port}")
    wait_connected(proxy)

    set_mode(proxy, observer, "ALTCTL")
    set_mode(proxy, observer, "POSCTL")

    since = time.monotonic()
    arm(proxy, observer)

    # takeoff: param7 is AMSL for PX4, so home AMSL + 10 m.
    home = wait_msg(observer, "HOME_POSITION", timeout=5)
    target_amsl = home.altitude / 1e3 + 10.0
    proxy.send(f"takeoff {target_amsl:.1f}")
    proxy.wait_line(r"COMMAND_ACK: NAV_TAKEOFF: ACCEPTED", 5, since=since)
    wait_msg(
        observer,
        "GLOBAL_POSITION_INT",
        lambda g: abs(g.relative_alt / 1e3 - 10.0) <= 0.5,
        timeout=30,
        hold_s=1.0,
    )

    # OFFBOARD needs a setpoint stream: MAVProxy's own 'velocity' command, repeated at 10 Hz.
    proxy.send("repeat add 0.1 velocity 0 0 0")
    time.sleep(1.0)
    set_mode(proxy, observer, "OFFBOARD")
    wait_msg(
        observer,
        "HEARTBEAT",
        lambda h: h.custom_mode == px4_custom_mode(6),
        timeout=5,
        hold_s=1.0,
    )
    set_mode(proxy, observer, "POSCTL")
    proxy.send("repeat remove 0")
    lpn = wait_msg(observer, "LOCAL_POSITION_NED", timeout=5)
    assert abs(-lpn.z - 10.0) <= 1.0
    assert is_armed(wait_msg(observer, "HEARTBEAT"))


@pytest.mark.timeout(150)
def test_mavproxy_wp_load_of_a_missions_file_then_flies_it_in_auto(sim, mavproxy, tmp_path):
    files = waypoint_files()
    assert files, "missions/ holds no *.waypoints file yet (QGC WPL 110 missions: issue 4)"
    path = next((f for f in files if "square" in f.name), files[0])
    items = read_waypoints(path)

    vehicle = sim("--tcp", "127.0.0.1:0", "--speedup", "6", *isolation_args(tmp_path))
    observer = vehicle.connect()
    proxy = mavproxy(f"tcp:127.0.0.1:{vehicle.tcp_port}")
    wait_connected(proxy)

    since = time.monotonic()
    proxy.send(f"wp load {path}")
    proxy.wait_line(rf"Loaded {len(items)} waypoints from", 5, since=since)
    # MAVProxy prints this as it sends the last item, before the vehicle has it: the new plan
    # is in once the vehicle announces its item count in MISSION_CURRENT.
    proxy.wait_line(rf"Loaded {len(items)} waypoints in", 15, since=since)
    wait_msg(observer, "MISSION_CURRENT", lambda c: c.total == len(items), timeout=5)
    # The vehicle holds what MAVProxy sent (every file line, the home line included).
    observer.mav.mission_request_list_send(1, 1, 0)
    count = wait_msg(observer, "MISSION_COUNT", timeout=5).count
    assert count == len(items), f"vehicle stores {count} items, the file has {len(items)}"

    # MAVProxy sent the file's home line as seq 0 (it sends every line); the PX4 convention
    # has no home item, so start at the file's first real item, as `wp set 1` does
    # (MISSION_SET_CURRENT; the vehicle echoes MISSION_CURRENT).
    proxy.send("wp set 1")
    wait_msg(observer, "MISSION_CURRENT", lambda c: c.seq == 1, timeout=5)

    set_mode(proxy, observer, "MISSION")
    arm(proxy, observer)
    last = count - 1
    reached = []

    def record(msg):
        reached.append(msg.seq)
        return msg.seq == last

    wait_msg(observer, "MISSION_ITEM_REACHED", record, timeout=120)
    nav = {i for i, item in enumerate(items) if i >= 1 and int(item[3]) in NAV_COMMANDS}
    assert nav <= set(reached), f"reached {reached}, the file's navigation items are {sorted(nav)}"
    jumps = [i for i, item in enumerate(items) if int(item[3]) == 177]  # DO_JUMP
    if not jumps:
        assert reached == sorted(reached), f"items reached out of order: {reached}"
    # The last item lands; the vehicle disarms on the ground.
    wait_msg(observer, "HEARTBEAT", lambda h: not is_armed(h), timeout=60)
    landed = wait_msg(observer, "GLOBAL_POSITION_INT", timeout=5)
    assert abs(landed.relative_alt / 1e3) <= 0.5
