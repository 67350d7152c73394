"""Hostile UDP peers against a vehicle that requires signing: the real binary, its ``--udp``
server link, a signing ground station (pymavlink) and plain UDP sockets on 127.0.0.1 that write
whatever a spoofer would.

A UDP source address proves nothing: anyone can write a datagram with any source. So with
signing on, the vehicle sends to an address only once a validly signed, fresh frame came from
it. A spoofed source, unsigned or replaying a signed frame it captured, gets nothing (no
telemetry reflected at a victim), and however many there are, they cannot push the real ground
station out of the link's peers.

"Gets nothing" waits QUIET_WALL_S of wall time: the vehicle streams telemetry at tens of
messages a second, so a peer it sends to would hear from it well within that.
"""

import socket
import time

from conftest import wait_msg
from test_signing import (
    ARM_DISARM,
    KEY,
    Encoder,
    arm_msg,
    fresh_timestamp,
    open_link,
    send_expect_ack,
    start,
)

QUIET_WALL_S = 1.5
# As many spoofed sources as a UDP link keeps peers (links.rs MAX_PEERS), and one more.
SPOOFERS = 33


def spoofers(n):
    socks = []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        socks.append(s)
    return socks


def bytes_heard(socks, wall_s):
    """What each socket received over ``wall_s`` seconds, in bytes."""
    heard = [0] * len(socks)
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        for i, s in enumerate(socks):
            try:
                while True:
                    heard[i] += len(s.recv(65536))
            except BlockingIOError:
                pass
        time.sleep(0.02)
    return heard


def test_spoofed_sources_get_nothing_and_cannot_evict_the_signing_ground_station(
    sim, dialect, tmp_path
):
    s = start(sim, tmp_path)
    gcs = open_link(s, KEY)
    port = s.udp_port
    unsigned = Encoder(dialect)
    # A frame the ground station really signed, captured on the way and replayed from
    # elsewhere: its signature is valid, but it is no newer than what its stream sent.
    captured = Encoder(dialect, KEY, link_id=9, timestamp=fresh_timestamp(gcs))
    replayed = captured.frame(dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    gcs.write(replayed)
    wait_msg(gcs, "HEARTBEAT", timeout=5)

    crowd = spoofers(SPOOFERS)
    hb = dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    for k, sock in enumerate(crowd):
        sock.sendto(unsigned.frame(hb), ("127.0.0.1", port))
        sock.sendto(unsigned.frame(arm_msg(dialect, 1)), ("127.0.0.1", port))
        sock.sendto(replayed, ("127.0.0.1", port))
    heard = bytes_heard(crowd, QUIET_WALL_S)
    assert heard == [0] * SPOOFERS, f"spoofed sources were sent bytes: {heard}"

    # The ground station, heard from before all of them (it has sent nothing since), still
    # gets telemetry, and its signed commands are answered.
    wait_msg(gcs, "HEARTBEAT", timeout=5)
    ack = send_expect_ack(gcs, Encoder(dialect, KEY, 3, fresh_timestamp(gcs)).frame(
        dialect.MAVLink_command_long_message(1, 1, ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)))
    assert ack.command == ARM_DISARM
    for sock in crowd:
        sock.close()


def test_a_source_that_signs_validly_is_sent_to_from_its_first_signed_frame(sim, dialect, tmp_path):
    s = start(sim, tmp_path)
    gcs = open_link(s, KEY)
    newcomer = spoofers(1)
    signed = Encoder(dialect, KEY, link_id=5, timestamp=fresh_timestamp(gcs))
    newcomer[0].sendto(
        signed.frame(dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)), ("127.0.0.1", s.udp_port)
    )
    heard = bytes_heard(newcomer, QUIET_WALL_S)
    assert heard[0] > 0, "a validly signed source was not sent to"
    newcomer[0].close()
