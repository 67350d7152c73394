"""LOG_ERASE against a log folder with files svquad did not write: the real binary, a pymavlink
ground station on 127.0.0.1, and a log folder laid out as an attacker (or a careless user)
would: a file that is no ULog of svquad's, a link to a file elsewhere, a day folder that links
elsewhere, and a file another process is still writing (it holds a lock on it, as svquad's
writer does). The vehicle lists only the log it wrote, and LOG_ERASE deletes only that.
"""

import fcntl

from conftest import wait_msg

# The head of a ULog file as svquad's recorder writes it: the magic, the version, the start
# timestamp, and the information message naming svquad.
ULOG_MAGIC = b"ULog\x01\x12\x35"


def svquad_like_log():
    key = b"char[6] sys_os_name"
    info = bytes([len(key)]) + key + b"svquad"
    message = len(info).to_bytes(2, "little") + b"I" + info
    return ULOG_MAGIC + b"\x01" + (0).to_bytes(8, "little") + message + b"\x00" * 64


def listed(conn, timeout=10.0):
    """The LOG_ENTRYs for a LOG_REQUEST_LIST of every log."""
    conn.mav.log_request_list_send(1, 1, 0, 0xFFFF)
    first = wait_msg(conn, "LOG_ENTRY", timeout=timeout)
    entries = [first]
    while len(entries) < first.num_logs:
        entries.append(wait_msg(conn, "LOG_ENTRY", timeout=timeout))
    return first.num_logs, entries


def test_log_erase_deletes_only_the_logs_svquad_wrote_and_lists(sim, tmp_path):
    logs = tmp_path / "log"
    day = logs / "2026-01-01"
    day.mkdir(parents=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    ours = day / "09_00_00.ulg"
    ours.write_bytes(svquad_like_log())
    foreign = day / "10_00_00.ulg"
    foreign.write_bytes(b"someone else's notes, not a log of svquad's\n")
    target = elsewhere / "precious.ulg"
    target.write_bytes(svquad_like_log())
    linked = day / "11_00_00.ulg"
    linked.symlink_to(target)
    (elsewhere / "2026-01-02").mkdir()
    behind_link = elsewhere / "2026-01-02" / "12_00_00.ulg"
    behind_link.write_bytes(svquad_like_log())
    (logs / "2026-01-02").symlink_to(elsewhere / "2026-01-02")
    in_progress = day / "13_00_00.ulg"
    in_progress.write_bytes(svquad_like_log())
    writer = open(in_progress, "ab")
    fcntl.flock(writer, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        s = sim("--log-dir", str(logs))
        conn = s.connect()
        n, entries = listed(conn)
        assert n == 1, [(e.id, e.size) for e in entries]
        assert entries[0].size == ours.stat().st_size
        conn.mav.log_erase_send(1, 1)
        n, _ = listed(conn)  # answered after the erase: it was done by then
        assert n == 0
        assert not ours.exists()
        for kept in (foreign, linked, target, behind_link, in_progress):
            assert kept.exists() or kept.is_symlink(), f"{kept} was deleted"
        assert target.read_bytes() == svquad_like_log()
    finally:
        writer.close()
