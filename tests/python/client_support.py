"""Helpers shared by the real-client suites (MAVSDK, MAVProxy, the QGC sequence, tlogs).

Everything here stays on the loopback interface. Ports are picked by binding port 0 and closing
the socket again, so each test gets its own ports (a tiny race with other processes is possible
but harmless on a test machine: the simulator or the client then fails to bind and says so).
"""

import functools
import socket
import subprocess

from conftest import binary_path


def free_port(kind="udp"):
    """A free loopback port for ``kind`` ("udp" or "tcp")."""
    sock_type = socket.SOCK_DGRAM if kind == "udp" else socket.SOCK_STREAM
    with socket.socket(socket.AF_INET, sock_type) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@functools.lru_cache(maxsize=None)
def _help_text():
    out = subprocess.run(
        [str(binary_path()), "--help"], capture_output=True, text=True, timeout=10, check=False
    )
    return out.stdout + out.stderr


def supports_flag(flag):
    """True when the simulator binary under test documents ``flag`` in its --help."""
    return flag in _help_text()


def isolate_home(monkeypatch, tmp_path):
    """Points HOME and the XDG directories of this test (and what it starts) at ``tmp_path``.

    MAVSDK runs in this process and keeps a component-metadata cache in ~/.cache/mavsdk;
    MAVProxy writes ~/.mavproxy and caches; the simulator's default state directory is
    $XDG_STATE_HOME/svquad. None of them may touch the real home of whoever runs the tests.
    """
    home = tmp_path / "home"
    home.mkdir(exist_ok=True)
    monkeypatch.setenv("HOME", str(home))
    for name, sub in (
        ("XDG_CACHE_HOME", ".cache"),
        ("XDG_CONFIG_HOME", ".config"),
        ("XDG_STATE_HOME", ".local/state"),
        ("XDG_DATA_HOME", ".local/share"),
    ):
        monkeypatch.setenv(name, str(home / sub))
    return home


def isolation_args(tmp_path):
    """Arguments that keep a simulator from writing outside ``tmp_path``.

    Parameter persistence (``--state-dir``, issue 4) would otherwise save what a client sets
    into the user's default state directory. The flag is only passed once the binary has it.
    """
    args = []
    if supports_flag("--state-dir"):
        state = tmp_path / "svquad-state"
        state.mkdir(exist_ok=True)
        args += ["--state-dir", str(state)]
    return args


# --------------------------------------------------------------------------------------------
# Helpers of the robustness suites (test_hostile.py, test_flood.py): raw frames, whole-state
# snapshots (every parameter, a stored plan) and the simulator's memory.
# --------------------------------------------------------------------------------------------

import collections  # noqa: E402
import struct  # noqa: E402
import time  # noqa: E402


def raw_frame(dialect, msg, src=(255, 190), mavlink1=False, seq=0):
    """The bytes of ``msg`` as one MAVLink frame from ``src`` (MAVLink 1 if asked)."""
    encoder = dialect.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    encoder.seq = seq % 256
    return bytes(msg.pack(encoder, force_mavlink1=mavlink1))


def vm_rss_kib(pid):
    """Resident set size of process ``pid`` [KiB], from /proc/PID/status (VmRSS)."""
    with open(f"/proc/{pid}/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError(f"no VmRSS in /proc/{pid}/status")


def download_params(conn, timeout=20.0):
    """Every parameter as {name: (float32 bits of the wire value, wire type)}, listed with
    PARAM_REQUEST_LIST; parameters the list missed are read one by one by index."""
    def bits(v):
        return struct.unpack("<I", struct.pack("<f", v))[0]

    got, count = {}, None
    conn.mav.param_request_list_send(1, 1)
    deadline = time.monotonic() + timeout
    asked_missing = False
    while count is None or len(got) < count:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(f"parameter download: {len(got)} of {count} received")
        msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=min(remaining, 0.5))
        if msg is None:
            if count is not None and not asked_missing:
                seen = {i for i, _ in got.values()}
                for index in sorted(set(range(count)) - seen):
                    conn.mav.param_request_read_send(1, 1, b"", index)
                asked_missing = True
            continue
        if (msg.get_srcSystem(), msg.get_srcComponent()) != (1, 1):
            continue
        count = msg.param_count
        got[msg.param_id] = (msg.param_index, (bits(msg.param_value), msg.param_type))
    return {name: value for name, (_, value) in got.items()}


PlanItem = collections.namedtuple(
    "PlanItem", "command frame p1 p2 p3 p4 x y z current autocontinue", defaults=(0, 1)
)


def plan_item_key(item):
    """An item with its floats as float32 bit patterns (NaN equals NaN, -0 differs from 0)."""
    def bits(v):
        return struct.unpack("<I", struct.pack("<f", float(v)))[0]

    return (
        int(item.command),
        int(item.frame),
        *(bits(p) for p in (item.p1, item.p2, item.p3, item.p4)),
        int(item.x),
        int(item.y),
        bits(item.z),
        int(item.current),
        int(item.autocontinue),
    )


def send_plan_item(conn, item, seq, mission_type=0, target=(1, 1)):
    """One MISSION_ITEM_INT carrying ``item`` as item ``seq``."""
    conn.mav.mission_item_int_send(
        target[0],
        target[1],
        seq,
        int(item.frame),
        int(item.command),
        int(item.current),
        int(item.autocontinue),
        float(item.p1),
        float(item.p2),
        float(item.p3),
        float(item.p4),
        int(item.x),
        int(item.y),
        float(item.z),
        mission_type=mission_type,
    )


def _for_me(conn, msg):
    return (msg.get_srcSystem(), msg.get_srcComponent()) == (1, 1) and (
        msg.target_system == conn.mav.srcSystem
    )


def upload_plan(conn, items, mission_type=0, timeout=15.0):
    """Uploads ``items`` answering each MISSION_REQUEST_INT; returns the final MISSION_ACK."""
    conn.mav.mission_count_send(1, 1, len(items), mission_type=mission_type)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = conn.recv_match(
            type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=0.5
        )
        if msg is None or not _for_me(conn, msg) or msg.mission_type != mission_type:
            continue
        if msg.get_type() == "MISSION_ACK":
            return msg
        send_plan_item(conn, items[msg.seq], msg.seq, mission_type)
    raise AssertionError(f"upload of {len(items)} items did not finish within {timeout} s")


def download_plan(conn, mission_type=0, timeout=5.0):
    """(items, MISSION_COUNT) of a stored plan."""
    from conftest import wait_msg

    conn.mav.mission_request_list_send(1, 1, mission_type=mission_type)
    count = wait_msg(
        conn,
        "MISSION_COUNT",
        lambda c: c.mission_type == mission_type and c.target_system == conn.mav.srcSystem,
        timeout=timeout,
    )
    items = []
    for seq in range(count.count):
        conn.mav.mission_request_int_send(1, 1, seq, mission_type=mission_type)
        msg = wait_msg(
            conn,
            "MISSION_ITEM_INT",
            lambda i, s=seq: i.seq == s
            and i.mission_type == mission_type
            and i.target_system == conn.mav.srcSystem,
            timeout=timeout,
        )
        items.append(
            PlanItem(
                msg.command,
                msg.frame,
                msg.param1,
                msg.param2,
                msg.param3,
                msg.param4,
                msg.x,
                msg.y,
                msg.z,
                msg.current,
                msg.autocontinue,
            )
        )
    conn.mav.mission_ack_send(1, 1, 0, mission_type=mission_type)
    return items, count


def long_msg(dialect, target, command, *params):
    """A COMMAND_LONG message to ``target`` (system, component); params 1..7, missing ones 0."""
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    return dialect.MAVLink_command_long_message(target[0], target[1], command, 0, *p)
