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
