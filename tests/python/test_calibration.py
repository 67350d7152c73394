"""Sensor calibration (MAV_CMD_PREFLIGHT_CALIBRATION) as PX4 SITL runs it.

The gyro and level-horizon calibrations succeed on the resting vehicle, with PX4's ``[cal] ``
progress texts, and their results land in CAL_GYRO0_*OFF and SENS_BOARD_X_OFF / _Y_OFF; the
accelerometer and magnetometer calibrations, which need a vehicle turned over by hand, fail
as PX4 SITL's do. Driven twice: by the official MAVSDK-Python calibration plugin (the native
``mavsdk`` 4.x, as tests/python/test_mavsdk.py drives it), and by pymavlink.

The offsets are checked against what the simulated gyro's bias can be (SIM_GYR_BIAS_ON and its
random walk: a few hundredths of a rad/s at most), never against the model's hidden state.
"""

import contextlib
import re
import time

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.calibration import CalibrationAsync
from mavsdk.plugins.calibration import CalibrationError, CalibrationResult
from pymavlink import mavutil

from client_support import isolate_home
from conftest import EKF, assert_result, command_long, vehicle_texts, wait_msg, wait_text
from flight_support import run, start_vehicle


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """Nothing this suite starts writes to the real home directory."""
    return isolate_home(monkeypatch, tmp_path)


CAL = mavutil.mavlink.MAV_CMD_PREFLIGHT_CALIBRATION
# Largest gyro offset the resting gyro can plausibly show, rad/s.
MAX_GYRO_OFFSET = 0.1
# The accelerometer and magnetometer calibrations take ~30 s and ~40 s of simulation time.
SLOW_SPEEDUP = "10"


@contextlib.asynccontextmanager
async def connected(api_port):
    """MAVSDK (ground-station configuration) connected to the vehicle."""
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{api_port}")
        system = await mavsdk.first_autopilot(timeout_s=5.0)
        assert system is not None, "no autopilot within 5 s"
        yield system
    finally:
        mavsdk.destroy()


def vehicle_param(conn, name):
    """A parameter's value as the vehicle reports it (PARAM_REQUEST_READ)."""
    conn.mav.param_request_read_send(1, 1, name.encode(), -1)
    return wait_msg(conn, "PARAM_VALUE", lambda p: p.param_id == name).param_value


async def results_of(generator):
    """Every (result, progress) the calibration generator yields, to its end."""
    seen = []
    async for result, data in generator:
        seen.append((result, data.progress if data.has_progress else None))
    return seen


@pytest.mark.timeout(90)
def test_mavsdk_gyro_and_level_calibrations_succeed_and_set_px4s_parameters(
    sim, dialect, tmp_path
):
    vehicle, api_port = start_vehicle(sim, tmp_path, *EKF)
    observer = vehicle.connect()

    seen = {}

    async def main():
        async with connected(api_port) as system:
            calibration = CalibrationAsync(system)
            seen["gyro"] = await results_of(calibration.calibrate_gyro())
            seen["level"] = await results_of(calibration.calibrate_level_horizon())

    run(main(), 60)
    gyro, level = seen["gyro"], seen["level"]
    for seen in (gyro, level):
        assert seen[-1][0] == CalibrationResult.SUCCESS, seen
        progress = [p for r, p in seen if r == CalibrationResult.NEXT and p is not None]
        assert progress[0] == 0.0 and progress[-1] == pytest.approx(1.0), seen
    offsets = [vehicle_param(observer, f"CAL_GYRO0_{a}OFF") for a in "XYZ"]
    assert any(o != 0.0 for o in offsets), offsets
    assert all(abs(o) < MAX_GYRO_OFFSET for o in offsets), offsets
    # At rest on flat ground the estimate's tilt is the accelerometer's bias over g
    # (SIM_ACC_BIAS_ON 0.196 m/s², 1.1° a standard deviation): a few degrees at most.
    for name in ("SENS_BOARD_X_OFF", "SENS_BOARD_Y_OFF"):
        assert abs(vehicle_param(observer, name)) < 6.0, name
    texts = vehicle_texts(observer)
    assert "[cal] calibration started: 2 gyro" in texts
    assert "[cal] calibration done: gyro" in texts
    assert "[cal] calibration started: 2 level" in texts
    assert "[cal] calibration done: level" in texts


@pytest.mark.timeout(120)
def test_mavsdk_accelerometer_calibration_fails_as_px4_sitl_for_want_of_other_sides(
    sim, dialect, tmp_path
):
    _, api_port = start_vehicle(sim, tmp_path, "--speedup", SLOW_SPEEDUP)
    errors = []

    async def main():
        async with connected(api_port) as system:
            calibration = CalibrationAsync(system)
            try:
                await results_of(calibration.calibrate_accelerometer())
            except CalibrationError as e:
                errors.append(e)

    run(main(), 90)
    assert errors, "the accelerometer calibration did not fail"
    # MAVSDK fails it on PX4's "[cal] calibration failed: timeout: no motion", the first
    # "calibration failed" text the vehicle sends.
    assert errors[0].result == CalibrationResult.FAILED


def test_pymavlink_gyro_calibration_acks_then_reports_progress_and_sends_the_new_offsets(
    sim, dialect
):
    m = mavutil.mavlink
    conn = sim(*EKF).connect()
    before = len(conn.svquad_statustexts)
    assert_result(command_long(conn, CAL, 1), m.MAV_RESULT_ACCEPTED)
    # PX4's calibrations save their results and announce them: the PARAM_VALUE comes unasked.
    value = wait_msg(conn, "PARAM_VALUE", lambda p: p.param_id == "CAL_GYRO0_ZOFF", timeout=15)
    assert 0 < abs(value.param_value) < MAX_GYRO_OFFSET
    wait_text(conn, r"^\[cal\] calibration done: gyro$", since=before, timeout=10)
    texts = vehicle_texts(conn, before)
    assert texts[0] == "[cal] calibration started: 2 gyro"
    progress = [int(x) for t in texts for x in re.findall(r"^\[cal\] progress <(\d+)>$", t)]
    assert progress[0] == 0 and progress[-1] == 100
    assert progress == sorted(progress)


def test_pymavlink_calibration_is_refused_armed_and_while_busy_and_can_be_cancelled(
    sim, dialect
):
    m = mavutil.mavlink
    conn = sim(*EKF).connect()
    # An accelerometer calibration runs for half a minute: a second request is rejected for
    # now, a cancel (every parameter 0) ends it.
    assert_result(command_long(conn, CAL, 0, 0, 0, 0, 1), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"^\[cal\] calibration started: 2 accel$")
    assert_result(command_long(conn, CAL, 1), m.MAV_RESULT_TEMPORARILY_REJECTED)
    before = len(conn.svquad_statustexts)
    assert_result(command_long(conn, CAL, 0, 0, 0, 0, 0), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"^\[cal\] calibration cancelled$", since=before)
    wait_text(conn, r"^\[cal\] calibration failed: accel$", since=before)
    # The worker is free again a moment later; armed, no calibration starts.
    time.sleep(1.0)
    ack = command_long(conn, m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    assert_result(command_long(conn, CAL, 1), m.MAV_RESULT_TEMPORARILY_REJECTED)


@pytest.mark.timeout(90)
def test_pymavlink_magnetometer_calibration_fails_as_px4_sitl_without_a_rotation(sim, dialect):
    m = mavutil.mavlink
    conn = sim("--speedup", SLOW_SPEEDUP, *EKF).connect()
    before = len(conn.svquad_statustexts)
    assert_result(command_long(conn, CAL, 0, 1), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"^\[cal\] Continue rotation for down 7\.0 s$", since=before, timeout=20)
    wait_text(conn, r"^Failed: This calibration requires rotation\.$", since=before, timeout=20)
    wait_text(conn, r"^\[cal\] calibration failed: mag$", since=before, timeout=5)
    assert vehicle_texts(conn, before)[0] == "[cal] calibration started: 2 mag"


def test_calibrations_px4_sitl_does_not_run_are_unsupported(sim, dialect):
    m = mavutil.mavlink
    conn = sim(*EKF).connect()
    # Barometer (param3), airspeed (param6), ESC (param7).
    for params in ((0, 0, 1), (0, 0, 0, 0, 0, 1), (0, 0, 0, 0, 0, 0, 1)):
        assert_result(command_long(conn, CAL, *params), m.MAV_RESULT_UNSUPPORTED)
