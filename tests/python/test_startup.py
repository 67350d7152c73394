"""Start-up mistakes against the real binary: each stops the start with one line that says
which flag or link is wrong, before `svquad: ready` (scripts wait for that line)."""

import socket

import pytest

from test_params import run_binary


def assert_refused(result, expected):
    """The start failed with exit status 1, said ``expected`` on stderr, and never said it was
    ready."""
    assert result.returncode == 1, result
    assert "svquad: ready" not in result.stdout, result.stdout
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("Error: ") and expected in last, result.stderr


@pytest.mark.timeout(30)
def test_a_port_in_use_is_named_with_its_link(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        result = run_binary("--udp", f"127.0.0.1:{port}", "--state-dir", tmp_path / "s")
    assert_refused(result, f"cannot open link udp 127.0.0.1:{port}: Address already in use")
    assert "--instance" in result.stderr


@pytest.mark.timeout(30)
def test_a_telemetry_log_that_cannot_be_written_stops_the_start_before_ready(tmp_path):
    log = tmp_path / "no" / "such" / "dir" / "x.tlog"
    result = run_binary("--udp", "127.0.0.1:0", "--state-dir", tmp_path / "s", "--tlog", log)
    assert_refused(result, f"--tlog {log}: No such file or directory")


@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    "args, expected",
    [
        (["--speedup", "-3"], "--speedup: '-3' is not a positive number or 'max'"),
        (["--duration", "-1"], "--duration: -1 is not a positive number of seconds"),
        (["--home", "47,8"], "--home: '47,8' has 2 field(s), not the 4 of LAT,LON,ALT,YAW"),
        (["--udp", "example.org:14600"], "--udp: 'example.org:14600' is not an address"),
    ],
    ids=["speedup", "duration", "home", "address"],
)
def test_a_bad_flag_value_is_named(tmp_path, args, expected):
    assert_refused(run_binary(*args, "--state-dir", tmp_path / "s"), expected)


@pytest.mark.timeout(30)
def test_localhost_is_127_0_0_1(tmp_path):
    result = run_binary(
        "--udp", "localhost:0", "--state-dir", tmp_path / "s", "--duration", "0.1"
    )
    assert result.returncode == 0, result.stderr
    assert "svquad: listening udp 127.0.0.1:" in result.stdout, result.stdout


@pytest.mark.timeout(30)
def test_saved_parameters_that_break_a_rule_with_params_stop_the_start(tmp_path):
    """SV_THR_MAX 5, saved over MAVLink in an earlier run, and SV_THR_MIN 10 from --params
    are each in range but together an upside-down thrust range: the start says so and how to
    get out of it, rather than flying a vehicle pinned at one thrust."""
    state = tmp_path / "s"
    state.mkdir()
    (state / "saved.params").write_text("SV_THR_MAX 5\n")
    overlay = tmp_path / "o.params"
    overlay.write_text("SV_THR_MIN 10\n")
    result = run_binary(
        "--udp", "127.0.0.1:0", "--state-dir", state, "--params", overlay, "--duration", "0.1"
    )
    assert_refused(result, "SV_THR_MIN (10) must be at most SV_THR_MAX (5)")
    assert "--wipe" in result.stderr
    # A --params file alone that does the same names its line.
    overlay.write_text("SV_THR_MAX 5\nSV_THR_MIN 10\n")
    result = run_binary("--udp", "127.0.0.1:0", "--state-dir", tmp_path / "t", "--params", overlay)
    assert_refused(result, f"{overlay}: line 2: SV_THR_MIN (10) must be at most SV_THR_MAX (5)")
