"""Sensor failures and arming on convergence against the real binary, with pymavlink.

MAV_CMD_INJECT_FAILURE breaks the simulated sensors (FAILURE_UNIT_SENSOR_*), and the vehicle
notices through its estimator, as PX4 does (docs/estimator.md, *Failures*). A cold start
(--cold-start) refuses to arm with PX4's "Preflight Fail: ..." words until the estimator has
converged. Times are simulation time (the telemetry's time_boot_ms).
"""

import time

import pytest
from pymavlink.dialects.v20 import common

from conftest import arm_and_takeoff, assert_result, command_long, wait_msg, wait_text

SPEEDUP = 10.0
INJECT = common.MAV_CMD_INJECT_FAILURE
OK, OFF = common.FAILURE_TYPE_OK, common.FAILURE_TYPE_OFF


def inject(conn, unit, kind):
    return command_long(conn, INJECT, unit, kind, 0)


@pytest.mark.timeout(120)
def test_a_cold_start_refuses_to_arm_with_px4s_words_until_the_estimator_converges(sim, dialect):
    m = dialect
    conn = sim("--cold-start", "--speedup", str(SPEEDUP)).connect()
    refusals = []
    deadline = time.monotonic() + 60.0
    while True:
        since = len(conn.svquad_statustexts)
        ack = command_long(conn, m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if ack.result == m.MAV_RESULT_ACCEPTED:
            break
        text = wait_text(conn, r"^Preflight Fail: ", since)
        if not refusals or refusals[-1] != text:
            refusals.append(text)
        assert time.monotonic() < deadline, refusals
        time.sleep(0.5 / SPEEDUP * 5)
    armed_s = wait_msg(conn, "ATTITUDE").time_boot_ms / 1000
    print(f"cold start: armed at {armed_s:.1f} s of simulation after {refusals}")
    assert "Preflight Fail: Estimator not using GPS" in refusals, refusals
    # EKF2_REQ_GPS_H (10 s) of good GPS and the commander's second of probation.
    assert armed_s > 10.0, armed_s


@pytest.mark.timeout(120)
def test_baro_off_in_a_hover_flies_on_gps_height_and_ok_mends_it(sim, dialect, tmp_path):
    m = dialect
    params = tmp_path / "f.params"
    params.write_text("SYS_FAILURE_EN 1\n")
    conn = sim("--speedup", str(SPEEDUP), "--params", str(params)).connect()
    arm_and_takeoff(conn, 8.0)
    since = len(conn.svquad_statustexts)
    assert_result(inject(conn, m.FAILURE_UNIT_SENSOR_BARO, OFF), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"Failure injected: baro off", since)
    # 20 s of simulation on GPS height: still holding, at its height.
    t0 = wait_msg(conn, "ATTITUDE").time_boot_ms
    wait_msg(conn, "ATTITUDE", lambda a: a.time_boot_ms > t0 + 20_000, timeout=20.0)
    hb = wait_msg(conn, "HEARTBEAT", lambda h: h.get_srcSystem() == 1)
    assert hb.custom_mode >> 16 & 0xFF == 4 and hb.custom_mode >> 24 == 3, "not holding"
    alt = wait_msg(conn, "GLOBAL_POSITION_INT").relative_alt / 1000
    assert abs(alt - 8.0) < 1.5, alt
    assert_result(inject(conn, m.FAILURE_UNIT_SENSOR_BARO, OK), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"Failure cleared: baro ok", since)


@pytest.mark.timeout(60)
def test_sensor_failure_types_px4_does_not_simulate_are_unsupported(sim, dialect, tmp_path):
    m = dialect
    params = tmp_path / "f.params"
    params.write_text("SYS_FAILURE_EN 1\n")
    conn = sim("--speedup", str(SPEEDUP), "--params", str(params)).connect()
    for unit in (
        m.FAILURE_UNIT_SENSOR_GYRO,
        m.FAILURE_UNIT_SENSOR_ACCEL,
        m.FAILURE_UNIT_SENSOR_MAG,
        m.FAILURE_UNIT_SENSOR_BARO,
    ):
        assert inject(conn, unit, m.FAILURE_TYPE_DRIFT).result == m.MAV_RESULT_UNSUPPORTED
    assert inject(conn, m.FAILURE_UNIT_SENSOR_GPS, m.FAILURE_TYPE_GARBAGE).result == (
        m.MAV_RESULT_UNSUPPORTED
    )
    for kind in (m.FAILURE_TYPE_WRONG, m.FAILURE_TYPE_DRIFT, OK):
        assert_result(inject(conn, m.FAILURE_UNIT_SENSOR_GPS, kind), m.MAV_RESULT_ACCEPTED)
