"""Hostile SETUP_SIGNING against the real binary: a ground station holding the key (pymavlink)
on 127.0.0.1 sends what a buggy or malicious client would.

* ``initial_timestamp = u64::MAX`` must neither panic nor lock every new stream out: the
  vehicle bounds the timestamp, keeps running and answering, and a correctly signed
  SETUP_SIGNING from a new stream still installs its key.
* Installing the key already installed must not forget what each stream has sent: a signed
  frame seen before stays a replay.
"""

from conftest import wait_text
from test_signing import (
    KEY,
    OTHER_KEY,
    Encoder,
    arm_msg,
    fresh_timestamp,
    open_link,
    send_expect_ack,
    send_expect_no_ack,
    signing_timestamp_now,
    start,
)

U64_MAX = 2**64 - 1


def test_setup_signing_at_the_end_of_time_locks_no_one_out_and_a_signed_one_recovers(
    sim, dialect, tmp_path
):
    s = start(sim, tmp_path)
    gcs = open_link(s, KEY)
    since = len(gcs.svquad_statustexts)
    gcs.write(
        Encoder(dialect, KEY, link_id=11, timestamp=fresh_timestamp(gcs)).frame(
            dialect.MAVLink_setup_signing_message(1, 1, list(KEY), U64_MAX)
        )
    )
    wait_text(gcs, r"Signing key installed", since)
    assert s.proc.poll() is None, s.describe()
    # A new stream with a true clock is heard.
    newcomer = Encoder(dialect, KEY, link_id=12, timestamp=signing_timestamp_now())
    assert send_expect_ack(gcs, newcomer.frame(arm_msg(dialect, 0))).result == (
        dialect.MAV_RESULT_ACCEPTED
    )
    # A correctly signed SETUP_SIGNING from another new stream installs another key.
    since = len(gcs.svquad_statustexts)
    rekey = Encoder(dialect, KEY, link_id=13, timestamp=signing_timestamp_now())
    gcs.write(rekey.frame(dialect.MAVLink_setup_signing_message(1, 1, list(OTHER_KEY), 0)))
    other = Encoder(dialect, OTHER_KEY, link_id=14, timestamp=signing_timestamp_now())
    assert send_expect_ack(gcs, other.frame(arm_msg(dialect, 0))).result == (
        dialect.MAV_RESULT_ACCEPTED
    )
    assert s.proc.poll() is None, s.describe()


def test_installing_the_same_key_again_opens_no_window_for_replays(sim, dialect, tmp_path):
    s = start(sim, tmp_path)
    gcs = open_link(s, KEY)
    stream = Encoder(dialect, KEY, link_id=21, timestamp=fresh_timestamp(gcs))
    captured = stream.frame(arm_msg(dialect, 0))
    assert send_expect_ack(gcs, captured).result == dialect.MAV_RESULT_ACCEPTED
    since = len(gcs.svquad_statustexts)
    rekey = Encoder(dialect, KEY, link_id=22, timestamp=fresh_timestamp(gcs))
    gcs.write(rekey.frame(dialect.MAVLink_setup_signing_message(1, 1, list(KEY), 0)))
    wait_text(gcs, r"Signing key installed", since)
    send_expect_no_ack(gcs, captured, "a replay of a signed DISARM after re-keying with the same key")
