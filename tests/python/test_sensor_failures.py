"""Sensor failures and arming on convergence against the real binary, with pymavlink.

MAV_CMD_INJECT_FAILURE breaks the simulated sensors (FAILURE_UNIT_SENSOR_*), and the vehicle
notices through its estimator, as PX4 does (docs/estimator.md, *Failures*). A cold start
(--cold-start) refuses to arm with PX4's "Preflight Fail: ..." words until the estimator has
converged. Times are simulation time (the telemetry's time_boot_ms).
"""

import asyncio
import time

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync, FailureType, FailureUnit
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from pymavlink.dialects.v20 import common

from client_support import isolate_home
from conftest import EKF, arm_and_takeoff, assert_result, command_long, wait_msg, wait_text
from flight_support import run, start_vehicle, wait_for

SPEEDUP = 10.0


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """Nothing this suite starts writes to the real home directory."""
    return isolate_home(monkeypatch, tmp_path)
INJECT = common.MAV_CMD_INJECT_FAILURE
OK, OFF = common.FAILURE_TYPE_OK, common.FAILURE_TYPE_OFF


def inject(conn, unit, kind):
    return command_long(conn, INJECT, unit, kind, 0)


@pytest.mark.timeout(120)
def test_a_cold_start_refuses_to_arm_with_px4s_words_until_the_estimator_converges(sim, dialect):
    m = dialect
    conn = sim("--cold-start", "--speedup", str(SPEEDUP), *EKF).connect()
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
    params.write_text("SYS_FAILURE_EN 1\nEKF2_EN 1\n")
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
    params.write_text("SYS_FAILURE_EN 1\nEKF2_EN 1\n")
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


@pytest.mark.timeout(120)
def test_mavsdk_failure_plugin_gps_off_at_10_m_descends_after_the_dead_reckoning(
    sim, dialect, tmp_path
):
    """The MAVSDK `failure` plugin's GPS OFF at 10 m in a hold: the position-loss fallback
    (a level descent, reported as LAND) after EKF2_NOAID_TOUT, not at once."""
    speedup = 6.0
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", str(speedup), *EKF)
    observer = vehicle.connect()

    async def body():
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{api_port}")
            system = await mavsdk.first_autopilot(timeout_s=5.0)
            telemetry, action = TelemetryAsync(system), ActionAsync(system)
            await ParamAsync(system).set_param_int("SYS_FAILURE_EN", 1)
            await ParamAsync(system).set_param_float("MIS_TAKEOFF_ALT", 10.0)
            await action.arm()
            await action.takeoff()
            await wait_for(
                telemetry.position, lambda p: p.relative_altitude_m > 9.5, 40, "at 10 m"
            )
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.HOLD, 10, "HOLD")
            injected = time.monotonic()
            await FailureAsync(system).inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
            # Still holding for a while: the estimate dead-reckons first.
            await asyncio.sleep(2.0 / speedup)
            assert await telemetry.flight_mode() == FlightMode.HOLD
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.LAND, 15, "LAND")
            fallback_s = (time.monotonic() - injected) * speedup
            print(f"MAVSDK GPS off: LAND about {fallback_s:.1f} s of simulation later")
            assert fallback_s > 3.0, fallback_s
        finally:
            mavsdk.destroy()

    run(body(), 90)
    wait_text(observer, r"Failsafe activated: Autopilot disengaged", 0)
