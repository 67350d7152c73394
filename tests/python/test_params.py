"""The parameter protocol and parameter persistence, through pymavlink.

Expectations come from /work/shared/spec/mavlink-interface.md (Parameters) and issue 4: the full
download matches ``params/default.params`` (names, count, stable indices, values with INT32
encoded byte-wise as PX4 does); a set is echoed, read back, saved atomically in the state
directory (``--state-dir``) and still in force after a restart; bad sets get PARAM_ERROR and the
old value; PREFLIGHT_STORAGE reads, writes and resets; a corrupt state file stops the start and
is left alone; and no SIGKILL, at any moment of a burst of sets, leaves a state file that does
not load.
"""

import math
import random
import struct
import subprocess
import time

import pytest
from pymavlink import mavutil

from conftest import (
    GCS_COMPID,
    GCS_SYSID,
    REPO,
    DIALECT_NAME,
    assert_result,
    binary_path,
    command_long,
    drain,
    is_from_vehicle,
    wait_msg,
)

DEFAULTS_FILE = REPO / "params" / "default.params"
STATE_FILE = "saved.params"
REAL32 = 9
INT32 = 6


def default_params():
    """(name, text value) of every parameter in params/default.params, in file order."""
    out = []
    for raw in DEFAULTS_FILE.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            name, value = line.split()
            out.append((name, value))
    return out


def f32(x):
    """``x`` rounded to float32, as the wire carries it."""
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def int_bits(param_value):
    """The INT32 carried byte-wise in PARAM_VALUE's float field (PX4 encoding)."""
    return struct.unpack("<i", struct.pack("<f", param_value))[0]


def float_bits(i):
    """The float whose bytes are the INT32 ``i`` (for sending an INT32 byte-wise)."""
    return struct.unpack("<f", struct.pack("<i", int(i)))[0]


def name_of(msg):
    pid = msg.param_id
    return pid.decode(errors="replace") if isinstance(pid, bytes) else pid


def value_of(msg):
    """A PARAM_VALUE's value: int for INT32, float for REAL32."""
    if msg.param_type == INT32:
        return int_bits(msg.param_value)
    return msg.param_value


def state_args(state_dir, *extra):
    return ("--state-dir", str(state_dir), *extra)


def param_set(conn, name, value, ptype):
    wire = float_bits(value) if ptype == INT32 else float(value)
    conn.mav.param_set_send(1, 1, name.encode(), wire, ptype)


def read_param(conn, name, timeout=5.0):
    conn.mav.param_request_read_send(1, 1, name.encode(), -1)
    return wait_msg(conn, "PARAM_VALUE", lambda m: name_of(m) == name, timeout=timeout)


def set_and_echo(conn, name, value, ptype):
    """PARAM_SET and the echoed PARAM_VALUE (with the new value)."""
    param_set(conn, name, value, ptype)
    expected = int(value) if ptype == INT32 else f32(value)
    return wait_msg(
        conn,
        "PARAM_VALUE",
        lambda m: name_of(m) == name and value_of(m) == expected,
        timeout=5,
    )


def saved_lines(state_dir):
    """The NAME VALUE lines of the state file (comments dropped)."""
    path = state_dir / STATE_FILE
    if not path.exists():
        return {}
    out = {}
    for raw in path.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            name, value = line.split()
            out[name] = value
    return out


@pytest.mark.timeout(60)
def test_full_download_matches_params_default_file_with_int32_bytewise(sim, dialect, tmp_path):
    m = dialect
    expected = default_params()
    conn = sim(*state_args(tmp_path / "state")).connect()
    conn.mav.param_request_list_send(1, 0)  # to every component, as QGroundControl does
    got = {}
    deadline = time.monotonic() + 30
    while len(got) < len(expected) and time.monotonic() < deadline:
        msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if msg is None or not is_from_vehicle(msg):
            continue
        assert msg.param_count == len(expected), msg
        assert msg.param_index not in got or name_of(got[msg.param_index]) == name_of(msg)
        got[msg.param_index] = msg
    assert sorted(got) == list(range(len(expected))), f"indices received: {sorted(got)}"
    for index, (name, text) in enumerate(expected):
        msg = got[index]
        assert name_of(msg) == name, f"index {index}: {name_of(msg)} != {name} (stable order)"
        assert msg.param_type in (m.MAV_PARAM_TYPE_REAL32, m.MAV_PARAM_TYPE_INT32), msg
        if msg.param_type == m.MAV_PARAM_TYPE_INT32:
            assert int_bits(msg.param_value) == int(text), f"{name}: {msg.param_value}"
        else:
            assert msg.param_value == f32(text), f"{name}: {msg.param_value} != {text}"
    # The PX4 identity clients rely on: byte-wise, not cast (4001 is not 4001.0).
    autostart = next(v for v in got.values() if name_of(v) == "SYS_AUTOSTART")
    assert autostart.param_type == m.MAV_PARAM_TYPE_INT32
    assert autostart.param_value != 4001.0 and int_bits(autostart.param_value) == 4001
    # Read by index answers the same parameter.
    conn.mav.param_request_read_send(1, 1, b"", 7)
    by_index = wait_msg(conn, "PARAM_VALUE", lambda v: v.param_index == 7, timeout=5)
    assert name_of(by_index) == expected[7][0]


@pytest.mark.timeout(90)
def test_a_set_is_echoed_read_back_and_still_set_after_a_restart(sim, dialect, tmp_path):
    state = tmp_path / "state"
    vehicle = sim(*state_args(state))
    conn = vehicle.connect()
    echo = set_and_echo(conn, "SV_ALT_P", 8.5, REAL32)
    assert echo.param_type == REAL32
    echo = set_and_echo(conn, "NAV_DLL_ACT", 2, INT32)
    assert echo.param_type == INT32
    assert read_param(conn, "SV_ALT_P").param_value == 8.5
    assert value_of(read_param(conn, "NAV_DLL_ACT")) == 2
    # Saved at once, atomically: the file holds exactly what the user set.
    assert saved_lines(state) == {"SV_ALT_P": "8.5", "NAV_DLL_ACT": "2"}
    assert not (state / (STATE_FILE + ".tmp")).exists()
    vehicle.stop()

    vehicle = sim(*state_args(state))
    conn = vehicle.connect()
    assert read_param(conn, "SV_ALT_P").param_value == 8.5
    assert value_of(read_param(conn, "NAV_DLL_ACT")) == 2
    assert read_param(conn, "SV_ROLL_P").param_value == f32(5.5), "others keep their defaults"
    # While it runs, the directory is its own: a second simulator is refused.
    result = run_binary("--udp", "127.0.0.1:0", "--state-dir", state)
    assert result.returncode != 0 and "in use" in result.stderr, result.stderr
    vehicle.stop()

    # --params overlays stay underneath what the user saved; --wipe starts from the defaults.
    overlay = tmp_path / "overlay.params"
    overlay.write_text("SV_ALT_P 12\nSV_YAW_P 3\n")
    vehicle = sim(*state_args(tmp_path / "state2"))
    set_and_echo(vehicle.connect(), "SV_ALT_P", 9.0, REAL32)
    vehicle.stop()
    vehicle = sim(*state_args(tmp_path / "state2", "--params", overlay))
    conn = vehicle.connect()
    assert read_param(conn, "SV_ALT_P").param_value == 9.0
    assert read_param(conn, "SV_YAW_P").param_value == 3.0
    vehicle.stop()
    conn = sim(*state_args(tmp_path / "state2", "--wipe")).connect()
    assert read_param(conn, "SV_ALT_P").param_value == f32(10.1)
    assert saved_lines(tmp_path / "state2") == {}


@pytest.mark.timeout(60)
def test_bad_sets_get_param_error_and_the_old_value_and_change_nothing(sim, dialect, tmp_path):
    m = dialect
    state = tmp_path / "state"
    conn = sim(*state_args(state)).connect()
    cases = [
        # name, value, wire type, expected error, echo of the old value expected
        ("NO_SUCH_PARAM", 1.0, REAL32, m.MAV_PARAM_ERROR_DOES_NOT_EXIST, None),
        ("SIM_MODEL", 1.0, REAL32, m.MAV_PARAM_ERROR_TYPE_MISMATCH, 0),
        ("SV_ALT_P", 3.0, INT32, m.MAV_PARAM_ERROR_TYPE_MISMATCH, f32(10.1)),
        ("SV_PLATE_TRAVEL", 99.0, REAL32, m.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, f32(0.15)),
        ("NAV_DLL_ACT", 7, INT32, m.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 0),
        ("SV_ALT_P", math.nan, REAL32, m.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, f32(10.1)),
    ]
    for name, value, ptype, error, old in cases:
        param_set(conn, name, value, ptype)
        err = wait_msg(conn, "PARAM_ERROR", lambda e: name_of(e) == name, timeout=5)
        assert err.error == error, f"{name}: error {err.error}, expected {error}"
        assert (err.target_system, err.target_component) == (GCS_SYSID, GCS_COMPID)
        if old is not None:
            echo = wait_msg(conn, "PARAM_VALUE", lambda v: name_of(v) == name, timeout=5)
            assert value_of(echo) == old, f"{name}: echoed {value_of(echo)}, old value {old}"
    assert saved_lines(state) == {}, "a refused set is not saved"
    assert read_param(conn, "SV_PLATE_TRAVEL").param_value == f32(0.15)


@pytest.mark.timeout(60)
def test_preflight_storage_reads_writes_and_resets(sim, dialect, tmp_path):
    m = dialect
    state = tmp_path / "state"
    conn = sim(*state_args(state)).connect()
    set_and_echo(conn, "SV_YAW_P", 3.5, REAL32)
    # Reset: defaults back, the changed value re-sent, nothing saved any more.
    ack = command_long(conn, m.MAV_CMD_PREFLIGHT_STORAGE, 2)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    assert read_param(conn, "SV_YAW_P").param_value == f32(4.2)
    assert saved_lines(state) == {}
    # Read: what is in the state file now is loaded (here: edited from outside).
    (state / STATE_FILE).write_text("SV_YAW_P 2.25\n")
    ack = command_long(conn, m.MAV_CMD_PREFLIGHT_STORAGE, 0)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    assert read_param(conn, "SV_YAW_P").param_value == 2.25
    # A file that does not parse is not loaded: FAILED, and nothing changes.
    (state / STATE_FILE).write_text("SV_YAW_P oops\n")
    ack = command_long(conn, m.MAV_CMD_PREFLIGHT_STORAGE, 0)
    assert_result(ack, m.MAV_RESULT_FAILED)
    assert read_param(conn, "SV_YAW_P").param_value == 2.25
    assert (state / STATE_FILE).read_text() == "SV_YAW_P oops\n", "left as it was"
    # Write: the values in force are saved.
    ack = command_long(conn, m.MAV_CMD_PREFLIGHT_STORAGE, 1)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    assert saved_lines(state) == {"SV_YAW_P": "2.25"}


def run_binary(*args, timeout=15.0):
    return subprocess.run(
        [str(binary_path()), "--gcs", "off", "--api", "off", "--tcp", "off", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
        env={"PATH": "/usr/bin:/bin", "RUST_BACKTRACE": "0"},
    )


@pytest.mark.timeout(60)
def test_a_corrupt_state_file_stops_the_start_with_a_clear_error_and_is_left_untouched(tmp_path):
    state = tmp_path / "state"
    state.mkdir()
    garbage = "SV_ALT_P 8\nSV_ROLL_P ??\n"
    (state / STATE_FILE).write_text(garbage)
    result = run_binary("--udp", "127.0.0.1:0", "--state-dir", state)
    assert result.returncode != 0
    assert str(state / STATE_FILE) in result.stderr and "line 2" in result.stderr, result.stderr
    assert "svquad: ready" not in result.stdout
    assert (state / STATE_FILE).read_text() == garbage
    # An unreadable one (not text) is refused the same way.
    (state / STATE_FILE).write_bytes(b"\xff\xfe\x00garbage")
    result = run_binary("--udp", "127.0.0.1:0", "--state-dir", state)
    assert result.returncode != 0 and "unreadable" in result.stderr, result.stderr
    assert (state / STATE_FILE).read_bytes() == b"\xff\xfe\x00garbage"


KILL_ITERATIONS = 30


@pytest.mark.timeout(180)
def test_sigkill_during_a_burst_of_sets_never_leaves_a_state_file_that_fails_to_load(
    sim, dialect, tmp_path
):
    """Kills the simulator at random moments while a client sets parameters as fast as it
    can; after every kill the state directory must load (the next start proves it) and hold
    only values that were sent."""
    state = tmp_path / "state"
    rng = random.Random(4)
    real_values = [round(5.0 + 0.01 * k, 2) for k in range(200)]
    sent_real = set()
    sent_int = set()
    for iteration in range(KILL_ITERATIONS + 1):
        vehicle = sim(*state_args(state, "--speedup", "5"))  # raises if the state does not load
        saved = saved_lines(state)
        assert set(saved) <= {"SV_ALT_P", "NAV_DLL_ACT"}, saved
        if "SV_ALT_P" in saved:
            # Saved as the decimal it was sent as (not the float's 5.010000228…).
            assert float(saved["SV_ALT_P"]) in sent_real, saved
        if "NAV_DLL_ACT" in saved:
            assert int(saved["NAV_DLL_ACT"]) in sent_int, saved
        if iteration == KILL_ITERATIONS:
            break
        conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{vehicle.udp_port}",
            source_system=GCS_SYSID,
            source_component=GCS_COMPID,
            dialect=DIALECT_NAME,
        )
        try:
            deadline = time.monotonic() + rng.uniform(0.0, 0.4)
            k = 0
            while time.monotonic() < deadline:
                v = rng.choice(real_values)
                sent_real.add(v)
                param_set(conn, "SV_ALT_P", v, REAL32)
                d = k % 4
                sent_int.add(d)
                param_set(conn, "NAV_DLL_ACT", d, INT32)
                k += 1
                if k % 20 == 0:
                    conn.recv_match(blocking=False)  # keep the socket buffer from filling
            vehicle.proc.kill()  # SIGKILL: no chance to finish a write
            vehicle.proc.wait(timeout=5)
        finally:
            conn.close()
    # The last start loaded; over MAVLink the vehicle reports what the file holds.
    conn = vehicle.connect()
    saved = saved_lines(state)
    assert "SV_ALT_P" in saved, "the bursts were never saved: the test did not test anything"
    assert read_param(conn, "SV_ALT_P").param_value == f32(float(saved["SV_ALT_P"]))
    assert not (state / (STATE_FILE + ".tmp")).exists(), "a leftover temporary file is removed"
    drain(conn, 0.1)
