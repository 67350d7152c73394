"""Flight logs as PX4 keeps them: one ULog per flight under ``log/YYYY-MM-DD/HH_MM_SS.ulg``,
read by pyulog (the parser Flight Review uses, from PyPI), listed and downloaded over the MAVLink
log protocol by MAVSDK's LogFiles plugin (mavsdk-grpc).

Each test flies a real simulator; what the log holds is compared with the telemetry the vehicle
sent during the same flight, read by a pymavlink observer.
"""

import asyncio
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from client_support import isolate_home
from conftest import EKF, arm_and_takeoff, assert_result, command_long, land, wait_msg
from flight_support import start_vehicle
from test_mavsdk_grpc import drone_at

TOPICS = (
    "vehicle_attitude",
    "vehicle_attitude_setpoint",
    "vehicle_angular_velocity",
    "vehicle_local_position",
    "vehicle_local_position_setpoint",
    "vehicle_global_position",
    "actuator_outputs",
    "actuator_motors",
    "battery_status",
    "vehicle_status",
    "vehicle_land_detected",
    "plate_status",
)


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """mavsdk_server keeps caches under HOME: never the real one."""
    return isolate_home(monkeypatch, tmp_path)


def logs_in(directory):
    return sorted(Path(directory).glob("*/*.ulg"))


def fly_with_plates(conn, dialect):
    """Takeoff to 6 m, EP1 to 0.1 m, land: records LOCAL_POSITION_NED and PLATE_STATUS."""
    m = dialect
    seen = {"LOCAL_POSITION_NED": [], "PLATE_STATUS": []}

    def keep(_conn, msg):
        if msg.get_type() in seen:
            seen[msg.get_type()].append(msg)

    conn.message_hooks.append(keep)
    arm_and_takeoff(conn, 6.0)
    ack = command_long(conn, m.MAV_CMD_DO_SET_PLATES, 0.1, float("nan"), float("nan"))
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "PLATE_STATUS", lambda s: abs(s.ep1_pos - 0.1) < 0.002, timeout=10)
    land(conn)
    conn.message_hooks.remove(keep)
    return seen


def series(ulog, topic, field):
    d = ulog.get_dataset(topic).data
    return d["timestamp"] / 1e6, d[field]


@pytest.mark.timeout(150)
def test_each_flight_is_a_ulog_that_pyulog_reads_and_it_matches_the_telemetry(sim, dialect, tmp_path):
    logdir = tmp_path / "logs"
    conn = sim("--speedup", "10", "--log-dir", str(logdir)).connect()
    seen = fly_with_plates(conn, dialect)
    files = logs_in(logdir)
    assert len(files) == 1, files
    path = files[0]
    assert path.parent.name.count("-") == 2 and len(path.stem.split("_")) == 3, path
    # pyulog's command-line tool reads it (as Flight Review does).
    info = subprocess.run(
        [str(Path(sys.executable).parent / "ulog_info"), str(path)],
        capture_output=True, text=True, timeout=30,
    )
    assert info.returncode == 0, info.stderr
    assert "sys_name: PX4" in info.stdout, info.stdout
    ulog = ULog(str(path))
    names = {d.name for d in ulog.data_list}
    assert set(TOPICS) <= names, names
    assert ulog.initial_parameters["MIS_TAKEOFF_ALT"] == pytest.approx(2.5)
    assert any("Landing detected" in m.message for m in ulog.logged_messages)
    # The position and the plates follow what the telemetry said at the same times.
    t, z = series(ulog, "vehicle_local_position", "z")
    assert len(t) > 50 * 10, f"{len(t)} samples"
    lpn = seen["LOCAL_POSITION_NED"]
    tel_t = np.array([p.time_boot_ms / 1e3 for p in lpn])
    tel_z = np.array([p.z for p in lpn])
    inside = (tel_t > t[0]) & (tel_t < t[-1])
    err = np.abs(np.interp(tel_t[inside], t, z) - tel_z[inside])
    print(f"log vs telemetry: {inside.sum()} samples, z within {err.max():.3f} m")
    assert err.max() < 0.05
    assert -z.min() == pytest.approx(6.0, abs=0.5)
    t, ep1 = series(ulog, "plate_status", "ep1_pos")
    plates = seen["PLATE_STATUS"]
    pt = np.array([p.time_boot_ms / 1e3 for p in plates])
    pe = np.array([p.ep1_pos for p in plates])
    inside = (pt > t[0]) & (pt < t[-1])
    err = np.abs(np.interp(pt[inside], t, ep1) - pe[inside])
    assert err.max() < 0.005, err.max()
    assert ep1.max() == pytest.approx(0.1, abs=0.003)
    t, q0 = series(ulog, "vehicle_attitude", "q[0]")
    assert np.all(np.abs(q0) <= 1.0 + 1e-6) and q0.max() > 0.99
    _, arming = series(ulog, "vehicle_status", "arming_state")
    assert arming[0] == 2 and arming[-1] == 1, "from arming to disarming"


@pytest.mark.timeout(150)
def test_mavsdk_log_files_lists_and_downloads_the_log_byte_for_byte(sim, dialect, tmp_path):
    logdir = tmp_path / "logs"
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", "10", "--log-dir", str(logdir))
    fly_with_plates(vehicle.connect(), dialect)
    arm_and_takeoff(vehicle.connect(), 3.0)  # a second flight, then land it too
    land(vehicle.connect())
    files = logs_in(logdir)
    assert len(files) == 2
    on_disk = files[0].read_bytes()

    async def script():
        async with drone_at(api_port) as drone:
            entries = await drone.log_files.get_entries()
            assert [e.size_bytes for e in entries] == [f.stat().st_size for f in files]
            target = tmp_path / "downloaded.ulg"
            async for _progress in drone.log_files.download_log_file(entries[0], str(target)):
                pass
            await drone.log_files.erase_all_log_files()
            return target

    target = asyncio.run(asyncio.wait_for(script(), 120))
    assert target.read_bytes() == on_disk
    print(f"downloaded {len(on_disk)} bytes, identical")
    assert logs_in(logdir) == [], "LOG_ERASE deleted the logs"
    assert ULog(str(target)).get_dataset("plate_status")


@pytest.mark.timeout(30)
def test_log_dir_off_writes_no_log(sim, dialect, tmp_path):
    state = tmp_path / "state"
    conn = sim("--speedup", "10", "--log-dir", "off", "--state-dir", str(state)).connect()
    arm_and_takeoff(conn, 3.0)
    land(conn)
    assert not list(state.rglob("*.ulg"))


SENSING_TOPICS = (
    "sensor_combined",
    "vehicle_gps_position",
    "sensor_baro",
    "sensor_mag",
    "estimator_status",
    "estimator_innovations",
    "vehicle_attitude_groundtruth",
    "vehicle_local_position_groundtruth",
)


@pytest.mark.timeout(150)
def test_the_log_holds_the_sensors_the_estimator_and_the_truth_beside_the_estimate(
    sim, dialect, tmp_path
):
    logdir = tmp_path / "logs"
    conn = sim("--speedup", "10", "--log-dir", str(logdir), *EKF).connect()
    arm_and_takeoff(conn, 5.0)
    land(conn)
    files = logs_in(logdir)
    assert len(files) == 1, files
    ulog = ULog(str(files[0]))
    names = {d.name for d in ulog.data_list}
    assert set(SENSING_TOPICS) <= names, sorted(names)
    data = {t: ulog.get_dataset(t).data for t in SENSING_TOPICS}

    # The IMU at rest and in a hover reads about one g, the gyro little.
    sc = data["sensor_combined"]
    accel = np.sqrt(sum(sc[f"accelerometer_m_s2[{i}]"] ** 2 for i in range(3)))
    assert np.median(accel) == pytest.approx(9.81, abs=1.0)
    assert np.median(np.abs(sc["gyro_rad[2]"])) < 0.2
    assert np.all(sc["gyro_integral_dt"] == 4000)  # SIM_IMU_RATE 250 Hz
    gps = data["vehicle_gps_position"]
    assert np.all(gps["fix_type"][-10:] == 3)
    assert np.median(gps["latitude_deg"]) == pytest.approx(47.397742, abs=1e-3)
    assert np.median(gps["altitude_msl_m"]) == pytest.approx(490.0, abs=10.0)
    assert 90_000 < np.median(data["sensor_baro"]["pressure"]) < 102_000
    mag = data["sensor_mag"]
    strength = np.sqrt(mag["x"] ** 2 + mag["y"] ** 2 + mag["z"] ** 2)
    assert np.median(strength) == pytest.approx(0.483, abs=0.05)  # SIM_MAG_STR
    status = data["estimator_status"]
    # Tilt and yaw aligned, GPS fused (EKF2's control_mode_flags bits 0, 1, 2).
    assert np.all(status["control_mode_flags"][-10:] & 0b111 == 0b111)
    assert np.all(status["pos_test_ratio"] < 1.0)
    assert np.isfinite(data["estimator_innovations"]["gps_hpos[0]"]).all()

    # The truth differs from the estimate by the estimator's error: not zero, and small.
    est = ulog.get_dataset("vehicle_local_position").data
    truth = data["vehicle_local_position_groundtruth"]
    err = np.sqrt(sum((est[a] - truth[a]) ** 2 for a in "xyz"))
    assert np.max(err) > 1e-4, "the ground truth is the estimate"
    assert np.sqrt(np.mean(err**2)) < 2.0
    att = ulog.get_dataset("vehicle_attitude").data
    att_truth = data["vehicle_attitude_groundtruth"]
    dot = np.abs(sum(att[f"q[{i}]"] * att_truth[f"q[{i}]"] for i in range(4)))
    angle_deg = np.degrees(2 * np.arccos(np.clip(dot, 0.0, 1.0)))
    assert np.max(angle_deg) > 1e-3
    assert np.median(angle_deg) < 3.0
