"""pytest harness for svquad's Python client suites.

Two things live here:

* the ``dialect`` fixture: the pymavlink module generated from ``svquad.xml`` (plus the vendored
  upstream ``common.xml``/``standard.xml``/``minimal.xml``) with pymavlink's own mavgen, made the
  dialect that ``mavutil`` uses;
* the ``sim`` fixture: a factory that starts the real simulator binary on free loopback ports and
  hands out pymavlink connections to it;

plus the helpers the tests share (``wait_msg``, ``command_long``, ``set_mode``, ...). Test modules
import the helpers with ``from conftest import ...``.

Environment:

* ``SVQUAD_BIN``: the simulator binary (default ``<repo>/target/release/svquad``).
"""

import os

# Must precede every pymavlink import: mavutil chooses between pymavlink.dialects.v10 and v20 when
# it is imported (and at every set_dialect call) by looking at this variable.
os.environ["MAVLINK20"] = "1"

import collections  # noqa: E402
import importlib  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import socket  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
import pymavlink.dialects.v20 as _pymavlink_v20  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.generator import mavgen, mavparse  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
# The arguments that fly a simulator on its sensors and EKF (EKF2_EN 1; the default is 0 for
# now): for the tests of the sensors, the estimator and what acts on them.
EKF = ("--params", str(REPO / "tests" / "python" / "ekf.params"))
DIALECT_NAME = "svquad"
DIALECT_XML = REPO / "svquad.xml"
UPSTREAM_DIR = REPO / "dialect" / "mavlink-definitions"
UPSTREAM_XMLS = ("common.xml", "standard.xml", "minimal.xml")

VEHICLE_SYSID = 1
VEHICLE_COMPID = 1
GCS_SYSID = 255
GCS_COMPID = 190  # MAV_COMP_ID_MISSIONPLANNER, what ground stations use

STARTUP_TIMEOUT_S = 20.0
STOP_GRACE_S = 3.0
DEFAULT_TEST_TIMEOUT_S = 120
STDERR_TAIL_LINES = 60

NAN = float("nan")


# --------------------------------------------------------------------------------------------
# The dialect
# --------------------------------------------------------------------------------------------


def generate_dialect(workdir):
    """Generates the pymavlink module of svquad.xml in ``workdir``; makes it mavutil's dialect.

    How the module gets loaded, and why this way:

    * ``mavutil.set_dialect(name)`` and ``mavlink_connection(..., dialect=name)`` only import
      ``pymavlink.dialects.v20.<name>`` (and, failing that, try to generate it *inside
      site-packages* from an XML that must already sit there). ``mavutil`` also calls
      ``set_dialect(current_dialect)`` again by itself when it first sees a MAVLink 2 frame on a
      link that started as MAVLink 1. Handing mavutil a module object by assignment
      (``mavutil.mavlink = module``) would therefore break as soon as anything re-resolves the
      dialect by name.
    * So the generated ``svquad.py`` is written to a temporary directory, and that directory is
      appended to the ``__path__`` of the ``pymavlink.dialects.v20`` package. Python searches a
      package's ``__path__`` list for its submodules, so ``pymavlink.dialects.v20.svquad`` becomes
      importable without writing to site-packages, and every name-based route in mavutil
      (``set_dialect("svquad")``, ``mavlink_connection(dialect="svquad")``, the automatic
      re-selection) resolves to it.
    * ``MAVLINK20=1`` is set before mavutil is imported (top of this file), so mavutil works in
      MAVLink 2 from the start: the svquad messages have ids above 255 and do not exist in
      MAVLink 1.

    mavgen resolves ``<include>`` beside the including file, hence the copy of svquad.xml and the
    vendored upstream XMLs into one directory (the same arrangement dialect/build.rs uses for the
    Rust side, so both sides agree on every CRC_EXTRA).
    """
    workdir = Path(workdir)
    xml_dir = workdir / "xml"
    module_dir = workdir / "module"
    xml_dir.mkdir(parents=True, exist_ok=True)
    module_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(DIALECT_XML, xml_dir / DIALECT_XML.name)
    for name in UPSTREAM_XMLS:
        shutil.copyfile(UPSTREAM_DIR / name, xml_dir / name)

    output = module_dir / f"{DIALECT_NAME}.py"
    opts = mavgen.Opts(
        str(output),
        wire_protocol=mavparse.PROTOCOL_2_0,
        language="Python3",
        validate=True,  # XSD validation of every file (needs lxml, a pymavlink dependency)
        strict_units=True,  # the units attributes must be MAVLink's known unit strings
    )
    if not mavgen.mavgen(opts, [str(xml_dir / DIALECT_XML.name)]) or not output.exists():
        raise RuntimeError(f"mavgen failed to generate {output} from {DIALECT_XML}")

    if str(module_dir) not in _pymavlink_v20.__path__:
        _pymavlink_v20.__path__.append(str(module_dir))
    importlib.invalidate_caches()
    qualified = f"pymavlink.dialects.v20.{DIALECT_NAME}"
    sys.modules.pop(qualified, None)
    module = importlib.import_module(qualified)

    mavutil.set_dialect(DIALECT_NAME)
    if mavutil.mavlink is not module:
        raise RuntimeError("mavutil.set_dialect did not pick up the generated svquad module")
    return module


@pytest.fixture(scope="session")
def dialect(tmp_path_factory):
    """The generated pymavlink module of svquad.xml, already selected as mavutil's dialect."""
    return generate_dialect(tmp_path_factory.mktemp("svquad-dialect"))


# --------------------------------------------------------------------------------------------
# The simulator process
# --------------------------------------------------------------------------------------------

# Links the harness switches off or pins unless a test passes the option itself: tests get one
# UDP server link on a free port, nothing that pushes to the fixed GCS/API ports, and the UDP
# links a test turns on send from free ports rather than PX4's fixed local ones, so that
# several simulators (and a real ground station) can run side by side.
DEFAULT_ARGS = {
    "--gcs": "off",
    "--api": "off",
    "--tcp": "off",
    "--udp": "127.0.0.1:0",
    "--bind": "127.0.0.1:0",
    # The live view only where a test asks for it (test_web_view.py), never on 8080.
    "--web": "off",
}

_LISTENING = re.compile(r"^svquad: listening (udp|tcp) (\S+):(\d+)$")
_READY = "svquad: ready"
_VIEW = re.compile(r"^svquad: view at (http://\S+/)")


def binary_path():
    """The simulator binary under test."""
    return Path(os.environ.get("SVQUAD_BIN", REPO / "target" / "release" / "svquad"))


def merge_args(extra_args):
    """The command-line arguments: the harness defaults, minus those a test overrides."""
    extra_args = [str(a) for a in extra_args]
    overridden = {a.split("=", 1)[0] for a in extra_args if a.startswith("--")}
    args = []
    for option, value in DEFAULT_ARGS.items():
        if option not in overridden:
            args += [option, value]
    return args + extra_args


def speedup_of(args):
    """The --speedup factor in ``args`` (1.0 when absent)."""
    for i, arg in enumerate(args):
        if arg == "--speedup" and i + 1 < len(args):
            return float(args[i + 1])
        if arg.startswith("--speedup="):
            return float(arg.split("=", 1)[1])
    return 1.0


class SimStartError(RuntimeError):
    """The simulator did not report readiness."""


class Sim:
    """A running simulator process and the loopback ports it listens on."""

    def __init__(self, args, dialect_module):
        self.dialect = dialect_module
        self.args = list(args)
        self.speedup = speedup_of(self.args)
        self.cmd = [str(binary_path()), *self.args]
        self.udp_ports = []
        self.tcp_ports = []
        # The live view's address, when the simulator serves one (--web).
        self.web_url = None
        self.stdout_tail = collections.deque(maxlen=200)
        self.stderr_tail = collections.deque(maxlen=400)
        self._connections = []
        self._cond = threading.Condition()
        self._ready = False
        self._stdout_closed = False
        self.proc = subprocess.Popen(
            self.cmd,
            cwd=REPO,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            encoding="utf-8",
            errors="replace",  # a stray non-UTF-8 byte must not kill the pipe readers
            bufsize=1,
            env={**os.environ, "RUST_BACKTRACE": os.environ.get("RUST_BACKTRACE", "1")},
        )
        # Both pipes are drained for the whole life of the process, so it never blocks on a
        # full pipe however much it logs.
        self._threads = [
            threading.Thread(target=self._read_stdout, name="svquad-stdout", daemon=True),
            threading.Thread(target=self._read_stderr, name="svquad-stderr", daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    @property
    def udp_port(self):
        """The first UDP server port the simulator reported."""
        return self.udp_ports[0]

    @property
    def tcp_port(self):
        """The first TCP server port the simulator reported (None when TCP is off)."""
        return self.tcp_ports[0] if self.tcp_ports else None

    def _read_stdout(self):
        for line in self.proc.stdout:
            line = line.rstrip("\r\n")
            with self._cond:
                self.stdout_tail.append(line)
                match = _LISTENING.match(line)
                if match and not self._ready:
                    ports = self.udp_ports if match.group(1) == "udp" else self.tcp_ports
                    ports.append(int(match.group(3)))
                elif _VIEW.match(line) and not self._ready:
                    self.web_url = _VIEW.match(line).group(1)
                elif line == _READY:
                    self._ready = True
                    self._cond.notify_all()
        with self._cond:
            self._stdout_closed = True
            self._cond.notify_all()

    def _read_stderr(self):
        for line in self.proc.stderr:
            self.stderr_tail.append(line.rstrip("\r\n"))

    def wait_ready(self, timeout=STARTUP_TIMEOUT_S):
        """Blocks until the simulator printed ``svquad: ready`` with its UDP port."""
        with self._cond:
            self._cond.wait_for(lambda: self._ready or self._stdout_closed, timeout)
            ready = self._ready
        if not ready:
            if self._stdout_closed:
                try:
                    state = f"exited with status {self.proc.wait(timeout=STOP_GRACE_S)}"
                except subprocess.TimeoutExpired:
                    state = "closed its stdout"
                state += f" before printing {_READY!r}"
            else:
                state = f"did not print {_READY!r} within {timeout:.0f} s"
            raise SimStartError(f"{' '.join(self.cmd)} {state}\n{self.describe()}")
        if not self.udp_ports:
            raise SimStartError(
                f"{' '.join(self.cmd)} became ready without a 'svquad: listening udp' line\n"
                f"{self.describe()}"
            )

    def describe(self):
        """The end of the simulator's stdout and stderr, for failure messages."""
        out = "\n".join(list(self.stdout_tail)[-20:])
        err = "\n".join(list(self.stderr_tail)[-STDERR_TAIL_LINES:])
        return f"--- svquad stdout (tail) ---\n{out}\n--- svquad stderr (tail) ---\n{err}"

    def connect(self, timeout=10.0, heartbeat=True, tcp=False):
        """A pymavlink connection to the vehicle, after a heartbeat each way.

        The vehicle answers the address that last spoke to it, so the client speaks first:
        ``udpout:`` to the simulator's UDP server port (or ``tcp:`` to its TCP port), as GCS
        255/190. With ``heartbeat`` a background thread keeps sending GCS heartbeats at 1 Hz of
        *simulation* time (faster in wall time under --speedup), as a ground station would, so
        that no data-link-loss failsafe fires during a test; pass ``heartbeat=False`` to test
        that failsafe. Sends are serialised by a lock, so tests may also stream setpoints from
        helper threads (see ``Streamer``); receiving stays in the test's thread.
        """
        if tcp:
            if self.tcp_port is None:
                raise ValueError("this simulator has no TCP link; start it with --tcp 127.0.0.1:0")
            device = f"tcp:127.0.0.1:{self.tcp_port}"
        else:
            device = f"udpout:127.0.0.1:{self.udp_port}"
        conn = mavutil.mavlink_connection(
            device,
            source_system=GCS_SYSID,
            source_component=GCS_COMPID,
            dialect=DIALECT_NAME,
        )
        self._connections.append(conn)
        if not tcp:
            # Telemetry arrives fast under --speedup; a large buffer keeps the kernel from
            # dropping datagrams (acks included) while Python parses.
            conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)

        lock = threading.Lock()
        unlocked_send = conn.mav.send

        def locked_send(mavmsg, force_mavlink1=False):
            with lock:
                unlocked_send(mavmsg, force_mavlink1=force_mavlink1)

        conn.mav.send = locked_send
        conn.svquad_sim = self
        conn.svquad_acks = []
        conn.svquad_statustexts = []

        def record(_conn, msg):
            kind = msg.get_type()
            if kind == "COMMAND_ACK":
                conn.svquad_acks.append(msg)
            elif kind == "STATUSTEXT":
                conn.svquad_statustexts.append(msg)

        conn.message_hooks.append(record)

        deadline = time.monotonic() + timeout
        while True:
            send_gcs_heartbeat(conn)
            msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.25)
            if msg is not None and is_from_vehicle(msg):
                break
            if self.proc.poll() is not None:
                raise SimStartError(f"simulator exited with {self.proc.poll()}\n{self.describe()}")
            if time.monotonic() > deadline:
                raise AssertionError(
                    f"no HEARTBEAT from {VEHICLE_SYSID}/{VEHICLE_COMPID} on {device} within "
                    f"{timeout} s\n{self.describe()}"
                )
        conn.target_system = VEHICLE_SYSID
        conn.target_component = VEHICLE_COMPID

        if heartbeat:
            conn.svquad_keepalive = Streamer(
                conn, lambda: send_gcs_heartbeat(conn), hz_sim=1.0, name="gcs-heartbeat"
            ).start()
        return conn

    def stop(self):
        """Ends the process (terminate, then kill after a grace period) and its connections."""
        for conn in self._connections:
            keepalive = getattr(conn, "svquad_keepalive", None)
            if keepalive is not None:
                keepalive.stop()
            try:
                conn.close()
            except OSError:
                pass
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=STOP_GRACE_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=STOP_GRACE_S)
        for thread in self._threads:
            thread.join(timeout=STOP_GRACE_S)


@pytest.fixture
def sim(request, dialect):
    """Factory: ``sim(*extra_args)`` starts a simulator and returns its ``Sim``.

    The harness passes ``--gcs off --api off --tcp off --udp 127.0.0.1:0`` unless the test gives
    one of these options itself, and waits for ``svquad: ready``. Every simulator a test started
    is stopped when the test ends, and a failing test's report carries the tail of its stderr.
    """
    binary = binary_path()
    if not binary.exists():
        pytest.fail(
            f"simulator binary {binary} does not exist: run scripts/test, or "
            f"`cargo build --release`, or set SVQUAD_BIN"
        )
    started = []
    request.node.svquad_sims = started

    def start(*extra_args, timeout=STARTUP_TIMEOUT_S):
        args = merge_args(extra_args) + private_state_args(request, extra_args, len(started))
        instance = Sim(args, dialect)
        started.append(instance)
        instance.wait_ready(timeout)
        return instance

    yield start
    for instance in reversed(started):
        instance.stop()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Attaches the simulators' stderr tails to the report of a failed test."""
    outcome = yield
    report = outcome.get_result()
    if report.failed:
        for i, instance in enumerate(getattr(item, "svquad_sims", [])):
            report.sections.append(
                (f"svquad #{i} ({' '.join(instance.args)})", instance.describe())
            )


def pytest_collection_modifyitems(items):
    """Every test gets a timeout (pytest-timeout), so a wedged simulator cannot hang the suite."""
    for item in items:
        if item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(DEFAULT_TEST_TIMEOUT_S))


# --------------------------------------------------------------------------------------------
# Helpers shared by the tests
# --------------------------------------------------------------------------------------------


def is_from_vehicle(msg):
    """True for messages sent by the autopilot (sysid 1, compid 1)."""
    return msg.get_srcSystem() == VEHICLE_SYSID and msg.get_srcComponent() == VEHICLE_COMPID


def send_gcs_heartbeat(conn):
    """One ground-station HEARTBEAT."""
    m = mavutil.mavlink
    conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, m.MAV_STATE_ACTIVE)


def sim_time_s(msg):
    """The simulation timestamp of a message [s], from time_boot_ms or time_usec."""
    if hasattr(msg, "time_boot_ms"):
        return msg.time_boot_ms / 1e3
    if hasattr(msg, "time_usec"):
        return msg.time_usec / 1e6
    raise ValueError(f"{msg.get_type()} carries no timestamp")


def _msg_clock(msg):
    try:
        return sim_time_s(msg)
    except ValueError:
        return time.monotonic()


def wait_msg(conn, mtype, cond=lambda m: True, timeout=10.0, hold_s=0.0, src=(1, 1)):
    """The first message of type ``mtype`` (a name or a list of names) satisfying ``cond``.

    ``src`` filters on (sysid, compid) (None: any sender). With ``hold_s`` the condition must
    hold on every matching message for that long (simulation time when the message has a
    timestamp). ``timeout`` is wall time. Raises AssertionError, naming the last message seen.
    """
    deadline = time.monotonic() + timeout
    last = None
    held_since = None
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(
                f"no {mtype} satisfying the condition within {timeout} s (hold {hold_s} s); "
                f"last {mtype} seen: {last}"
            )
        msg = conn.recv_match(type=mtype, blocking=True, timeout=min(remaining, 0.5))
        if msg is None:
            continue
        if src is not None and (msg.get_srcSystem(), msg.get_srcComponent()) != tuple(src):
            continue
        last = msg
        if not cond(msg):
            held_since = None
            continue
        if hold_s <= 0:
            return msg
        now = _msg_clock(msg)
        if held_since is None:
            held_since = now
        elif now - held_since >= hold_s:
            return msg


def collect(conn, mtype, duration_s, cond=lambda m: True, timeout=None, src=(1, 1)):
    """Every matching ``mtype`` message over ``duration_s`` of simulation time (from the first)."""
    timeout = timeout if timeout is not None else 10.0 + 2.0 * duration_s
    deadline = time.monotonic() + timeout
    msgs = []
    while time.monotonic() < deadline:
        msg = conn.recv_match(type=mtype, blocking=True, timeout=0.5)
        if msg is None or (
            src is not None and (msg.get_srcSystem(), msg.get_srcComponent()) != tuple(src)
        ):
            continue
        if not cond(msg):
            continue
        msgs.append(msg)
        if sim_time_s(msg) - sim_time_s(msgs[0]) >= duration_s:
            return msgs
    raise AssertionError(
        f"could not collect {duration_s} s of {mtype} within {timeout} s ({len(msgs)} received)"
    )


def drain(conn, wall_s):
    """Reads (and discards) everything for ``wall_s`` seconds; the message hooks still see it."""
    deadline = time.monotonic() + wall_s
    while (remaining := deadline - time.monotonic()) > 0:
        conn.recv_match(blocking=True, timeout=min(remaining, 0.2))


def sim_now_s(conn, timeout=5.0):
    """The vehicle's current simulation time [s] (from the next SYSTEM_TIME/ATTITUDE)."""
    return sim_time_s(wait_msg(conn, ["ATTITUDE", "SYSTEM_TIME"], timeout=timeout))


def wait_ack(conn, command, timeout=5.0):
    """The next COMMAND_ACK for ``command`` from the vehicle."""
    return wait_msg(conn, "COMMAND_ACK", lambda m: m.command == command, timeout=timeout)


def command_long(conn, command, *params, target=(1, 1), confirmation=0, timeout=5.0):
    """Sends COMMAND_LONG (params 1..7, missing ones 0) and returns its COMMAND_ACK."""
    if len(params) > 7:
        raise ValueError("COMMAND_LONG has 7 params")
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    conn.mav.command_long_send(target[0], target[1], command, confirmation, *p)
    return wait_ack(conn, command, timeout)


def command_int(
    conn,
    command,
    frame,
    p1=0.0,
    p2=0.0,
    p3=0.0,
    p4=0.0,
    x=0,
    y=0,
    z=0.0,
    target=(1, 1),
    timeout=5.0,
):
    """Sends COMMAND_INT (x, y as integers, e.g. degE7) and returns its COMMAND_ACK."""
    conn.mav.command_int_send(
        target[0],
        target[1],
        frame,
        command,
        0,
        0,
        float(p1),
        float(p2),
        float(p3),
        float(p4),
        int(x),
        int(y),
        float(z),
    )
    return wait_ack(conn, command, timeout)


def result_name(result):
    """MAV_RESULT value as its name, for assertion messages."""
    entry = mavutil.mavlink.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else str(result)


def assert_result(ack, *expected):
    """Asserts that an ACK's result is one of ``expected``."""
    assert ack.result in expected, (
        f"command {ack.command}: got {result_name(ack.result)}, expected one of "
        f"{[result_name(e) for e in expected]}"
    )


def request_message(conn, msg_id, timeout=5.0):
    """MAV_CMD_REQUEST_MESSAGE: returns (ack, message). The message may precede the ACK."""
    m = mavutil.mavlink
    name = m.mavlink_map[msg_id].msgname
    conn.mav.command_long_send(
        VEHICLE_SYSID, VEHICLE_COMPID, m.MAV_CMD_REQUEST_MESSAGE, 0, float(msg_id), 0, 0, 0, 0, 0, 0
    )
    ack = reply = None
    deadline = time.monotonic() + timeout
    while ack is None or (reply is None and ack.result == m.MAV_RESULT_ACCEPTED):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(f"REQUEST_MESSAGE {name}: ack={ack} message={reply}")
        msg = conn.recv_match(
            type=["COMMAND_ACK", name], blocking=True, timeout=min(remaining, 0.5)
        )
        if msg is None or not is_from_vehicle(msg):
            continue
        if msg.get_type() == "COMMAND_ACK":
            if msg.command == m.MAV_CMD_REQUEST_MESSAGE:
                ack = msg
        else:
            reply = msg
    return ack, reply


def get_home(conn, timeout=5.0):
    """HOME_POSITION, requested with MAV_CMD_REQUEST_MESSAGE (242)."""
    ack, home = request_message(conn, mavutil.mavlink.MAVLINK_MSG_ID_HOME_POSITION, timeout)
    assert_result(ack, mavutil.mavlink.MAV_RESULT_ACCEPTED)
    return home


def px4_custom_mode(main, sub=0):
    """HEARTBEAT.custom_mode for a PX4 main/sub mode."""
    return (int(sub) << 24) | (int(main) << 16)


def px4_mode_of(custom_mode):
    """(main, sub) of a PX4 HEARTBEAT.custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def set_mode(conn, name, timeout=10.0, check=True):
    """Switches to PX4 mode ``name`` via DO_SET_MODE, with the tuple from ``conn.mode_mapping()``.

    Returns the ACK; with ``check`` also asserts ACCEPTED and waits for a HEARTBEAT in the mode.
    """
    mapping = conn.mode_mapping()
    assert mapping is not None and name in mapping, f"{name} not in mode_mapping() {mapping}"
    base, main, sub = mapping[name]
    ack = command_long(conn, mavutil.mavlink.MAV_CMD_DO_SET_MODE, base, main, sub)
    if check:
        assert_result(ack, mavutil.mavlink.MAV_RESULT_ACCEPTED)
        wanted = px4_custom_mode(main, sub)
        wait_msg(conn, "HEARTBEAT", lambda m: m.custom_mode == wanted, timeout=timeout)
    return ack


def is_armed(heartbeat):
    """True when a HEARTBEAT reports SAFETY_ARMED."""
    return bool(heartbeat.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def wait_armed(conn, armed=True, timeout=10.0):
    """Waits for a HEARTBEAT with the given armed state."""
    return wait_msg(conn, "HEARTBEAT", lambda m: is_armed(m) == armed, timeout=timeout)


def arm(conn, force=False):
    """Arms (COMPONENT_ARM_DISARM 1, force code 2989 if asked) and waits for an armed HEARTBEAT."""
    m = mavutil.mavlink
    ack = command_long(conn, m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 2989 if force else 0)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_armed(conn, True)
    return ack


def disarm(conn, force=False):
    """Disarms (force code 21196 if asked); returns the ACK without checking it."""
    m = mavutil.mavlink
    return command_long(conn, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)


def local_alt_m(lpn):
    """Height above the local origin [m] from LOCAL_POSITION_NED."""
    return -lpn.z


def wait_alt(conn, alt_m, tol_m=0.5, timeout=60.0, hold_s=1.0):
    """Waits until LOCAL_POSITION_NED z is within ``tol_m`` of ``-alt_m`` for ``hold_s``."""
    return wait_msg(
        conn,
        "LOCAL_POSITION_NED",
        lambda m: abs(local_alt_m(m) - alt_m) <= tol_m,
        timeout=timeout,
        hold_s=hold_s,
    )


def takeoff(conn, alt_m, timeout=60.0):
    """NAV_TAKEOFF to ``alt_m`` above home (param7 = home AMSL + alt_m); waits for the height.

    Returns HOME_POSITION.
    """
    m = mavutil.mavlink
    home = get_home(conn)
    ack = command_long(
        conn, m.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, home.altitude / 1e3 + alt_m
    )
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_alt(conn, alt_m, timeout=timeout)
    return home


def arm_and_takeoff(conn, alt_m, timeout=60.0):
    """Arms, then takes off to ``alt_m``; returns HOME_POSITION."""
    arm(conn)
    return takeoff(conn, alt_m, timeout)


def wait_landed(conn, timeout=60.0):
    """Waits for EXTENDED_SYS_STATE.landed_state ON_GROUND."""
    on_ground = mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND
    return wait_msg(
        conn, "EXTENDED_SYS_STATE", lambda m: m.landed_state == on_ground, timeout=timeout
    )


def land(conn, timeout=90.0):
    """NAV_LAND where the vehicle is; waits for ON_GROUND and the automatic disarm."""
    m = mavutil.mavlink
    ack = command_long(conn, m.MAV_CMD_NAV_LAND, 0, 0, 0, NAN, NAN, NAN, NAN)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_landed(conn, timeout)
    wait_armed(conn, False, timeout=30.0)


EARTH_RADIUS_M = 6_371_000.0


def offset_latlon_e7(lat_e7, lon_e7, north_m, east_m):
    """The point ``north_m``/``east_m`` away, as degE7 integers (flat-earth, fine below 1 km)."""
    lat = math.radians(lat_e7 / 1e7)
    dlat = math.degrees(north_m / EARTH_RADIUS_M)
    dlon = math.degrees(east_m / (EARTH_RADIUS_M * math.cos(lat)))
    return round(lat_e7 + dlat * 1e7), round(lon_e7 + dlon * 1e7)


def ground_distance_m(lat1_e7, lon1_e7, lat2_e7, lon2_e7):
    """Horizontal distance between two degE7 points [m] (flat-earth, fine below 1 km)."""
    lat = math.radians((lat1_e7 + lat2_e7) / 2e7)
    north = math.radians((lat2_e7 - lat1_e7) / 1e7) * EARTH_RADIUS_M
    east = math.radians((lon2_e7 - lon1_e7) / 1e7) * EARTH_RADIUS_M * math.cos(lat)
    return math.hypot(north, east)


def wrap_pi(angle):
    """An angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def quaternion_from_euler(roll, pitch, yaw):
    """[w, x, y, z] for ZYX Euler angles [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def rate_hz(msgs):
    """Message rate [Hz] over a list of timestamped messages, in simulation time."""
    span = sim_time_s(msgs[-1]) - sim_time_s(msgs[0])
    assert span > 0, "messages span no simulation time"
    return (len(msgs) - 1) / span


class Streamer:
    """Calls ``send()`` periodically from a background thread, at ``hz_sim`` of simulation time.

    The wall-clock period is divided by the simulator's speed-up, so a stream keeps its rate as
    the vehicle sees it. Use as a context manager around the part of a test that needs a
    setpoint stream (offboard), or ``start()``/``stop()``.
    """

    def __init__(self, conn, send, hz_sim=20.0, name="stream"):
        speedup = getattr(getattr(conn, "svquad_sim", None), "speedup", 1.0)
        self.period_s = max(1.0 / (hz_sim * speedup), 0.002)
        self._send = send
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.error = None

    def _run(self):
        while not self._stop.is_set():
            try:
                self._send()
            except OSError as error:  # the connection was closed under us: end quietly
                self.error = error
                return
            self._stop.wait(self.period_s)

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        return False


# --------------------------------------------------------------------------------------------
# Parameter persistence (issue 4)
# --------------------------------------------------------------------------------------------


def private_state_args(request, extra_args, n):
    """``--state-dir`` for the ``n``-th simulator of a test that gives none: a fresh directory
    of its own under the test's tmp_path.

    svquad saves the parameters a client sets in a state directory (by default
    ``$XDG_STATE_HOME/svquad/instance-N``) and locks it while it runs. A private one per
    simulator means no test reads what another test (or the user) saved, none leaves anything
    behind, and two simulators of one test never contend for the same directory. Tests about
    persistence pass their own ``--state-dir`` (and restart on it).
    """
    given = {str(a).split("=", 1)[0] for a in extra_args}
    if "--state-dir" in given:
        return []
    state = request.getfixturevalue("tmp_path") / f"svquad-state-{n}"
    return ["--state-dir", str(state)]


@pytest.fixture(autouse=True)
def _private_state_home(tmp_path, monkeypatch):
    """Points XDG_STATE_HOME at the test's tmp_path, so that a simulator a test runs directly
    (not through ``sim``) without ``--state-dir`` uses a default state directory of its own,
    never the user's ``~/.local/state/svquad`` (which a running svquad may hold locked)."""
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "xdg-state"))


def vehicle_texts(conn, since=0):
    """Texts of the vehicle's STATUSTEXTs in the connection's log, from index ``since`` on."""
    return [t.text for t in conn.svquad_statustexts[since:] if is_from_vehicle(t)]


def wait_text(conn, pattern, since=0, timeout=5.0):
    """The first vehicle STATUSTEXT (after index ``since`` of the log) matching ``pattern``."""
    deadline = time.monotonic() + timeout
    while True:
        for text in vehicle_texts(conn, since):
            if re.search(pattern, text):
                return text
        if time.monotonic() > deadline:
            raise AssertionError(
                f"no STATUSTEXT matching {pattern!r} within {timeout} s; "
                f"got {vehicle_texts(conn, since)}"
            )
        drain(conn, 0.05)
