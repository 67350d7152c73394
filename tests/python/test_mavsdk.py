"""MAVSDK-Python (the real ``mavsdk`` 4.1.0 from PyPI) flying svquad.

mavsdk 4.x is the native binding: the MAVSDK C++ core runs inside this process (libcmavsdk.so
from the wheel), so there is no mavsdk_server process and no gRPC port. Each test starts its own
simulator with its API link (``--api``) pointed at a free loopback port, and connects a fresh
``Mavsdk`` instance (ground-station configuration, sysid 245/190) with ``udpin://`` on that
port, as a mission script would on 14540. The instance is destroyed at the end of every test,
which closes its socket and stops its threads.

Where a claim is better checked from the vehicle's side (parameter count, plate state), a
pymavlink observer on the simulator's UDP server link watches as well.

MAVSDK's own timeouts are wall time (heartbeat 3 s, commands 0.5 s x 4, mission steps 0.5 s),
so the speed-ups stay moderate.

The behaviour expected of the autopilot is in /work/shared/research/mavsdk.md.
"""

import asyncio
import contextlib
import json
import math
import struct
import time

import pytest
from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk, Vehicle
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError, ActionResult
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync, MavlinkMessage
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.offboard import (
    Attitude,
    OffboardAsync,
    PositionNedYaw,
    VelocityNedYaw,
)
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FixType, FlightMode, LandedState, TelemetryAsync

from client_support import isolate_home
from flight_support import (
    distance_m,
    next_matching,
    offset_deg,
    run,
    start_vehicle,
    wait_for,
)
from conftest import DIALECT_XML, wait_msg, wait_text


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """Nothing this suite starts writes to the real home directory."""
    return isolate_home(monkeypatch, tmp_path)


FIRST_AUTOPILOT_LIMIT_S = 2.0
# Flights: MAVSDK times everything in wall time, the simulator in simulation time.
FLIGHT_SPEEDUP = "6"
OFFBOARD_SPEEDUP = "4"  # MAVSDK streams setpoints at 20 Hz wall: 5 Hz of simulation time

# Collective thrust that balances the weight, normalised (m·g/4 = 4.63 N of 12 N per motor).
HOVER_THRUST = 4.63 / 12.0


# --------------------------------------------------------------------------------------------
# Harness
# --------------------------------------------------------------------------------------------


@contextlib.asynccontextmanager
async def connected(api_port):
    """MAVSDK connected to the vehicle: yields (system, seconds until first_autopilot)."""
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        started = time.monotonic()
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{api_port}")
        system = await mavsdk.first_autopilot(timeout_s=5.0)
        elapsed = time.monotonic() - started
        assert system is not None, "first_autopilot found no autopilot within 5 s"
        yield system, elapsed
    finally:
        mavsdk.destroy()


def same_float(a, b, tol):
    """Equal within ``tol``, NaN equal to NaN."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tol


def param_count(observer):
    """The vehicle's param_count, read by the pymavlink observer (PARAM_REQUEST_READ)."""
    observer.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    value = wait_msg(observer, "PARAM_VALUE", lambda p: p.param_id == "MIS_TAKEOFF_ALT")
    return value.param_count


def vehicle_param(observer, name):
    """A parameter's value as the vehicle reports it to the pymavlink observer."""
    observer.mav.param_request_read_send(1, 1, name.encode(), -1)
    return wait_msg(observer, "PARAM_VALUE", lambda p: p.param_id == name)


async def arm_and_take_off(action, telemetry, alt_m):
    """Arms, takes off with Action (MIS_TAKEOFF_ALT), waits for the hold at ``alt_m``."""
    await action.arm()
    await wait_for(telemetry.armed, bool, 5, "armed")
    await action.takeoff()
    await wait_for(
        telemetry.position,
        lambda p: abs(p.relative_altitude_m - alt_m) <= 0.5,
        30,
        f"takeoff to {alt_m} m",
        hold_s=0.3,
    )
    await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.HOLD, 10, "HOLD after takeoff")
    await wait_for(telemetry.in_air, bool, 5, "in_air")


# --------------------------------------------------------------------------------------------
# Discovery and telemetry
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_first_autopilot_within_2_s_and_telemetry_before_arming(sim, dialect, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path)
    observer = vehicle.connect()
    home_msg = wait_msg(observer, "HOME_POSITION", timeout=10)

    async def body():
        async with connected(api_port) as (system, elapsed):
            assert elapsed <= FIRST_AUTOPILOT_LIMIT_S, f"first_autopilot took {elapsed:.2f} s"
            print(f"first_autopilot after {elapsed:.3f} s")
            assert await system.get_system_id() == 1
            assert await system.has_autopilot()
            assert await system.autopilot_type() == Autopilot.PX4
            assert await system.vehicle_type() == Vehicle.MULTICOPTER
            telemetry = TelemetryAsync(system)

            # health_all_ok before arming (SYS_STATUS bits, LOCAL_POSITION_NED, HOME_POSITION).
            await wait_for(telemetry.health_all_ok, bool, 5, "health_all_ok")
            health = await telemetry.health()
            assert health.is_gyrometer_calibration_ok
            assert health.is_accelerometer_calibration_ok
            assert health.is_magnetometer_calibration_ok
            assert health.is_local_position_ok
            assert health.is_global_position_ok
            assert health.is_home_position_ok
            assert health.is_armable
            assert not await telemetry.armed()

            home = await wait_for(
                telemetry.home, lambda h: h.latitude_deg == h.latitude_deg, 5, "home"
            )
            assert home.latitude_deg == pytest.approx(home_msg.latitude / 1e7, abs=1e-7)
            assert home.longitude_deg == pytest.approx(home_msg.longitude / 1e7, abs=1e-7)
            assert home.absolute_altitude_m == pytest.approx(home_msg.altitude / 1e3, abs=0.01)

            position = await telemetry.position()
            assert (
                distance_m(
                    position.latitude_deg,
                    position.longitude_deg,
                    home.latitude_deg,
                    home.longitude_deg,
                )
                <= 0.5
            )
            assert position.relative_altitude_m == pytest.approx(0.0, abs=0.2)
            assert position.absolute_altitude_m == pytest.approx(home.absolute_altitude_m, abs=0.2)

            attitude = await telemetry.attitude_euler()
            assert abs(attitude.roll_deg) < 1 and abs(attitude.pitch_deg) < 1
            assert -180 <= attitude.yaw_deg <= 360
            quaternion = await telemetry.attitude_quaternion()
            norm = math.sqrt(
                sum(c * c for c in (quaternion.w, quaternion.x, quaternion.y, quaternion.z))
            )
            assert norm == pytest.approx(1.0, abs=1e-3)
            velocity = await telemetry.velocity_ned()
            assert math.hypot(velocity.north_m_s, velocity.east_m_s, velocity.down_m_s) < 0.1

            # EXTENDED_SYS_STATE comes at 1 Hz: the first one may still be on its way.
            await wait_for(
                telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 3, "ON_GROUND"
            )
            assert await telemetry.in_air() is False
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.POSCTL, 3, "POSCTL")

            battery = await wait_for(telemetry.battery, lambda b: b.voltage_v > 0, 5, "battery")
            assert 10.0 < battery.voltage_v < 20.0, battery
            assert 0 < battery.remaining_percent <= 100, battery

            gps = await telemetry.gps_info()
            assert gps.fix_type in (
                FixType.FIX_3D,
                FixType.FIX_DGPS,
                FixType.RTK_FLOAT,
                FixType.RTK_FIXED,
            )
            assert gps.num_satellites >= 6

    run(body(), 40)


# --------------------------------------------------------------------------------------------
# Action, with the takeoff altitude set through the Param plugin
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(150)
def test_action_arm_takeoff_goto_hold_rtl_land_and_disarm(sim, dialect, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", FLIGHT_SPEEDUP)
    observer = vehicle.connect()
    takeoff_alt = 6.0

    async def body():
        async with connected(api_port) as (system, _):
            telemetry, action, param = (
                TelemetryAsync(system),
                ActionAsync(system),
                ParamAsync(system),
            )
            await wait_for(telemetry.health_all_ok, bool, 5, "health_all_ok")

            # MIS_TAKEOFF_ALT through Param, read back by Action (which reads the same param).
            await param.set_param_float("MIS_TAKEOFF_ALT", takeoff_alt)
            assert await action.get_takeoff_altitude() == pytest.approx(takeoff_alt)
            await action.set_return_to_launch_altitude(10.0)
            assert await action.get_return_to_launch_altitude() == pytest.approx(10.0)

            # Arm and disarm on the ground.
            await action.arm()
            await wait_for(telemetry.armed, bool, 5, "armed")
            await action.disarm()
            await wait_for(telemetry.armed, lambda a: not a, 5, "disarmed")

            home = await telemetry.home()
            await arm_and_take_off(action, telemetry, takeoff_alt)
            assert await telemetry.landed_state() == LandedState.IN_AIR

            # goto_location: AMSL altitude, yaw in degrees; PX4 flavour switches to HOLD first.
            lat, lon = offset_deg(home.latitude_deg, home.longitude_deg, 25.0, -15.0)
            goto_amsl = home.absolute_altitude_m + 8.0
            await action.goto_location(lat, lon, goto_amsl, 90.0)
            await wait_for(
                telemetry.position,
                lambda p: (
                    distance_m(p.latitude_deg, p.longitude_deg, lat, lon) <= 1.0
                    and abs(p.absolute_altitude_m - goto_amsl) <= 0.7
                ),
                40,
                "goto_location target",
                hold_s=0.3,
            )
            await wait_for(
                telemetry.heading, lambda h: abs(h.heading_deg - 90.0) <= 5.0, 10, "heading 90"
            )
            assert await telemetry.flight_mode() == FlightMode.HOLD

            # hold: stays put.
            await action.hold()
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.HOLD, 5, "HOLD")
            here = await telemetry.position()
            await asyncio.sleep(0.5)
            later = await telemetry.position()
            assert (
                distance_m(
                    here.latitude_deg, here.longitude_deg, later.latitude_deg, later.longitude_deg
                )
                <= 0.5
            )

            # RTL: back home, lands, disarms by itself.
            await action.return_to_launch()
            await wait_for(
                telemetry.flight_mode,
                lambda m: m == FlightMode.RETURN_TO_LAUNCH,
                5,
                "RETURN_TO_LAUNCH",
            )
            landed = await wait_for(
                telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 60, "RTL landing"
            )
            assert landed == LandedState.ON_GROUND
            position = await telemetry.position()
            assert (
                distance_m(
                    position.latitude_deg,
                    position.longitude_deg,
                    home.latitude_deg,
                    home.longitude_deg,
                )
                <= 1.5
            )
            await wait_for(telemetry.armed, lambda a: not a, 15, "disarm after RTL")

            # land where it is, then disarm (already disarmed by the land detector: still Success).
            await arm_and_take_off(action, telemetry, takeoff_alt)
            await action.land()
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.LAND, 5, "LAND")
            await wait_for(telemetry.in_air, lambda a: not a, 40, "landed")
            await action.disarm()
            await wait_for(telemetry.armed, lambda a: not a, 10, "disarmed after land")

    run(body(), 130)
    assert vehicle_param(observer, "MIS_TAKEOFF_ALT").param_value == pytest.approx(takeoff_alt)


# --------------------------------------------------------------------------------------------
# Offboard
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(150)
def test_offboard_position_velocity_attitude_and_stop_falls_back_to_hold(sim, dialect, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", OFFBOARD_SPEEDUP)

    async def body():
        async with connected(api_port) as (system, _):
            telemetry, action, param = (
                TelemetryAsync(system),
                ActionAsync(system),
                ParamAsync(system),
            )
            offboard = OffboardAsync(system)
            await wait_for(telemetry.health_all_ok, bool, 5, "health_all_ok")
            await param.set_param_float("MIS_TAKEOFF_ALT", 8.0)
            await arm_and_take_off(action, telemetry, 8.0)
            start = await telemetry.position_velocity_ned()
            yaw = (await telemetry.attitude_euler()).yaw_deg

            # Position NED (MAVSDK streams it at 20 Hz from the first set_*).
            target = (start.position.north_m + 8.0, start.position.east_m - 6.0, -10.0)
            await offboard.set_position_ned(PositionNedYaw(*target, yaw))
            await offboard.start()
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.OFFBOARD, 3, "OFFBOARD")
            await wait_for(
                telemetry.position_velocity_ned,
                lambda pv: (
                    math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), target)
                    <= 0.5
                ),
                40,
                "offboard position target",
                hold_s=0.3,
            )

            # Velocity NED: 1.5 m/s north, level.
            await offboard.set_velocity_ned(VelocityNedYaw(1.5, 0.0, 0.0, yaw))
            await wait_for(
                telemetry.velocity_ned,
                lambda v: math.dist((v.north_m_s, v.east_m_s, v.down_m_s), (1.5, 0.0, 0.0)) <= 0.25,
                30,
                "offboard velocity",
                hold_s=0.5,
            )
            assert await telemetry.flight_mode() == FlightMode.OFFBOARD

            # Attitude: 10 degrees of roll with the thrust that keeps the height.
            roll = 10.0
            thrust = HOVER_THRUST / math.cos(math.radians(roll))
            await offboard.set_attitude(Attitude(roll, 0.0, yaw, thrust))
            euler = await wait_for(
                telemetry.attitude_euler,
                lambda a: abs(a.roll_deg - roll) <= 1.5,
                20,
                "offboard attitude roll",
                hold_s=0.5,
            )
            assert abs(euler.pitch_deg) <= 1.5
            assert await offboard.is_active()

            # stop: MAVSDK stops streaming and asks for HOLD.
            await offboard.stop()
            await wait_for(
                telemetry.flight_mode, lambda m: m == FlightMode.HOLD, 5, "HOLD after stop"
            )
            assert not await offboard.is_active()
            assert await telemetry.in_air()
            held = await wait_for(
                telemetry.velocity_ned,
                lambda v: math.hypot(v.north_m_s, v.east_m_s, v.down_m_s) <= 0.3,
                30,
                "hold after offboard",
                hold_s=0.5,
            )
            assert held is not None

    run(body(), 130)


# --------------------------------------------------------------------------------------------
# Missions
# --------------------------------------------------------------------------------------------


def mission_items(home_lat, home_lon):
    """Takeoff, two waypoints (one with a speed), land: a small square-ish plan."""
    north_lat, north_lon = offset_deg(home_lat, home_lon, 15.0, 0.0)
    corner_lat, corner_lon = offset_deg(home_lat, home_lon, 15.0, 15.0)
    action = MissionItem.VehicleAction
    return [
        MissionItem(
            home_lat, home_lon, 8.0, vehicle_action=action.TAKEOFF, acceptance_radius_m=1.0
        ),
        MissionItem(north_lat, north_lon, 8.0, speed_m_s=5.0, acceptance_radius_m=1.0),
        MissionItem(corner_lat, corner_lon, 10.0, acceptance_radius_m=1.0),
        MissionItem(corner_lat, corner_lon, 0.0, vehicle_action=action.LAND),
    ]


def assert_same_items(downloaded, uploaded):
    assert len(downloaded) == len(uploaded), (downloaded, uploaded)
    for i, (down, up) in enumerate(zip(downloaded, uploaded, strict=True)):
        where = f"item {i}: downloaded {down}, uploaded {up}"
        assert same_float(down.latitude_deg, up.latitude_deg, 1e-7), where
        assert same_float(down.longitude_deg, up.longitude_deg, 1e-7), where
        assert down.vehicle_action == up.vehicle_action, where
        if up.vehicle_action != MissionItem.VehicleAction.LAND:
            assert same_float(down.relative_altitude_m, up.relative_altitude_m, 1e-3), where
        assert same_float(down.speed_m_s, up.speed_m_s, 1e-3), where
        assert down.is_fly_through == up.is_fly_through, where


@pytest.mark.timeout(150)
def test_mission_upload_download_start_progress_to_finished_and_clear(sim, dialect, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", FLIGHT_SPEEDUP)
    observer = vehicle.connect()

    async def body():
        async with connected(api_port) as (system, _):
            telemetry, action, mission = (
                TelemetryAsync(system),
                ActionAsync(system),
                MissionAsync(system),
            )
            await wait_for(telemetry.health_all_ok, bool, 5, "health_all_ok")
            home = await telemetry.home()
            items = mission_items(home.latitude_deg, home.longitude_deg)

            await mission.upload_mission(MissionPlan(items))
            downloaded = await mission.download_mission()
            assert_same_items(downloaded.mission_items, items)

            progress = mission.subscribe_mission_progress()
            await action.arm()
            await mission.start_mission()
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.MISSION, 5, "MISSION")
            seen = []

            def record(p):
                if not seen or seen[-1] != (p.current, p.total):
                    seen.append((p.current, p.total))
                return p.total == len(items) and p.current == p.total

            await next_matching(progress, record, 90, "mission progress to the end")
            await progress.aclose()
            currents = [c for c, _ in seen]
            assert currents == sorted(currents), f"progress went backwards: {seen}"
            assert await wait_for(mission.is_mission_finished, bool, 10, "is_mission_finished")
            await wait_for(
                telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 40, "landed"
            )
            position = await telemetry.position()
            assert (
                distance_m(
                    position.latitude_deg,
                    position.longitude_deg,
                    items[-1].latitude_deg,
                    items[-1].longitude_deg,
                )
                <= 2.0
            )
            await wait_for(telemetry.armed, lambda a: not a, 15, "disarmed after the land item")

            await mission.clear_mission()
            assert (await mission.download_mission()).mission_items == []

    run(body(), 130)
    observer.mav.mission_request_list_send(1, 1, 0)
    assert wait_msg(observer, "MISSION_COUNT", timeout=5).count == 0


def raw_items(home_lat, home_lon):
    """MissionRaw items: takeoff, DO_SET_PLATES, a waypoint, land (PX4: seq 0 is the first)."""
    lat_e7, lon_e7 = round(home_lat * 1e7), round(home_lon * 1e7)
    wp_lat, wp_lon = offset_deg(home_lat, home_lon, 10.0, 0.0)
    wp_lat_e7, wp_lon_e7 = round(wp_lat * 1e7), round(wp_lon * 1e7)
    nan = float("nan")
    rel, mission_frame = 3, 2  # MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_MISSION
    return [
        RawItem(0, rel, 22, 1, 1, 0.0, 0.0, 0.0, nan, lat_e7, lon_e7, 6.0, 0),
        # DO_SET_PLATES: EP1 +0.1 m, EP2 -0.05 m, PLATE_MODE_MANUAL.
        RawItem(1, mission_frame, 46100, 0, 1, 0.1, -0.05, 0.0, 0.0, 0, 0, 0.0, 0),
        RawItem(2, rel, 16, 0, 1, 0.0, 1.0, 0.0, nan, wp_lat_e7, wp_lon_e7, 6.0, 0),
        RawItem(3, rel, 21, 0, 1, 0.0, 0.0, 0.0, nan, wp_lat_e7, wp_lon_e7, 0.0, 0),
    ]


@pytest.mark.timeout(150)
def test_mission_raw_with_do_set_plates_round_trips_and_moves_the_plates(sim, dialect, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", FLIGHT_SPEEDUP)
    observer = vehicle.connect()

    async def body():
        async with connected(api_port) as (system, _):
            telemetry, action, raw = (
                TelemetryAsync(system),
                ActionAsync(system),
                MissionRawAsync(system),
            )
            await wait_for(telemetry.health_all_ok, bool, 5, "health_all_ok")
            home = await telemetry.home()
            items = raw_items(home.latitude_deg, home.longitude_deg)

            await raw.upload_mission(items)
            downloaded = await raw.download_mission()
            assert len(downloaded) == len(items)
            for down, up in zip(downloaded, items, strict=True):
                where = f"downloaded {vars(down)}, uploaded {vars(up)}"
                for field in (
                    "seq",
                    "frame",
                    "command",
                    "current",
                    "autocontinue",
                    "x",
                    "y",
                    "mission_type",
                ):
                    assert getattr(down, field) == getattr(up, field), where
                for field in ("param1", "param2", "param3", "param4", "z"):
                    assert same_float(getattr(down, field), getattr(up, field), 1e-6), where

            progress = raw.subscribe_mission_progress()
            await action.arm()
            await raw.start_mission()
            await next_matching(
                progress, lambda p: p.total == len(items) and p.current == p.total, 90, "the end"
            )
            await progress.aclose()
            assert await wait_for(raw.is_mission_finished, bool, 10, "is_mission_finished")
            await wait_for(
                telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 40, "landed"
            )

            await raw.clear_mission()
            assert await raw.download_mission() == []

    run(body(), 130)
    # The DO_SET_PLATES item moved the plates (seen by the pymavlink observer).
    status = wait_msg(
        observer,
        "PLATE_STATUS",
        lambda s: abs(s.ep1_setpoint - 0.1) <= 1e-4 and abs(s.ep2_setpoint + 0.05) <= 1e-4,
        timeout=10,
    )
    assert status.mode == dialect.PLATE_MODE_MANUAL


# --------------------------------------------------------------------------------------------
# Param
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_param_get_set_float_and_int_and_get_all_matches_param_count(sim, dialect, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path)
    observer = vehicle.connect()
    count = param_count(observer)

    async def body():
        async with connected(api_port) as (system, _):
            param = ParamAsync(system)

            assert await param.get_param_float("NAV_ACC_RAD") == pytest.approx(2.0)
            await param.set_param_float("NAV_ACC_RAD", 3.5)
            assert await param.get_param_float("NAV_ACC_RAD") == pytest.approx(3.5)

            assert await param.get_param_int("SYS_AUTOSTART") == 4001
            assert await param.get_param_int("NAV_DLL_ACT") == 0
            await param.set_param_int("NAV_DLL_ACT", 2)
            assert await param.get_param_int("NAV_DLL_ACT") == 2

            everything = await param.get_all_params()
            names = [p.name for p in everything.int_params + everything.float_params]
            assert len(names) == len(set(names))
            assert len(names) == count, f"get_all_params gave {len(names)}, param_count is {count}"
            assert not everything.custom_params
            ints = {p.name: p.value for p in everything.int_params}
            floats = {p.name: p.value for p in everything.float_params}
            assert ints["NAV_DLL_ACT"] == 2 and ints["SYS_AUTOSTART"] == 4001
            assert floats["NAV_ACC_RAD"] == pytest.approx(3.5)
            assert floats["MIS_TAKEOFF_ALT"] == pytest.approx(2.5)

    run(body(), 45)
    # What the vehicle itself now reports (PX4 byte-wise encoding of the INT32).
    nav_dll_act = vehicle_param(observer, "NAV_DLL_ACT")
    assert nav_dll_act.param_type == dialect.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", nav_dll_act.param_value))[0] == 2
    assert vehicle_param(observer, "NAV_ACC_RAD").param_value == pytest.approx(3.5)


@pytest.mark.timeout(60)
def test_action_reboot_is_denied_while_armed_and_starts_the_vehicle_again_when_disarmed(
    sim, dialect, tmp_path
):
    vehicle, api_port = start_vehicle(sim, tmp_path)
    observer = vehicle.connect()

    async def body():
        async with connected(api_port) as (system, _):
            telemetry, action, param = (
                TelemetryAsync(system),
                ActionAsync(system),
                ParamAsync(system),
            )
            await wait_for(telemetry.health_all_ok, bool, 5, "health_all_ok")
            await param.set_param_float("NAV_ACC_RAD", 3.5)
            await action.arm()
            await wait_for(telemetry.armed, bool, 5, "armed")
            with pytest.raises(ActionError) as denied:
                await action.reboot()
            assert denied.value.result == ActionResult.COMMAND_DENIED, denied.value
            await action.disarm()
            await wait_for(telemetry.armed, lambda a: not a, 5, "disarmed")
            await action.reboot()

    run(body(), 45)
    # The vehicle said so, and kept its parameters.
    wait_text(observer, r"^Rebooted: disarmed at the boot position$")
    assert vehicle_param(observer, "NAV_ACC_RAD").param_value == pytest.approx(3.5)


@pytest.mark.timeout(90)
def test_offboard_holds_at_30x_real_time_while_mavsdk_keeps_streaming(sim, dialect, tmp_path):
    """MAVSDK streams offboard setpoints at 20 Hz of wall time: at 30x real time one comes
    every 1.5 s of simulation time, longer than COM_OF_LOSS_T (1 s). The stream is alive all
    the same (the timers that wait for a client run out on both clocks), so OFFBOARD holds
    through 3 s of wall time, 90 s of flight; once MAVSDK stops streaming, HOLD follows."""
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", "30")

    async def body():
        async with connected(api_port) as (system, _):
            telemetry, action = TelemetryAsync(system), ActionAsync(system)
            offboard = OffboardAsync(system)
            await wait_for(telemetry.health_all_ok, bool, 5, "health_all_ok")
            await arm_and_take_off(action, telemetry, 2.5)
            here = (await telemetry.position_velocity_ned()).position
            yaw = (await telemetry.attitude_euler()).yaw_deg
            await offboard.set_position_ned(PositionNedYaw(here.north_m, here.east_m, -4.0, yaw))
            await offboard.start()
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.OFFBOARD, 3, "OFFBOARD")
            left = time.monotonic() + 3.0
            while time.monotonic() < left:
                mode = await telemetry.flight_mode()
                assert mode == FlightMode.OFFBOARD, f"{mode} while MAVSDK streamed setpoints"
                await asyncio.sleep(0.1)
            pos = (await telemetry.position_velocity_ned()).position
            assert abs(pos.down_m + 4.0) < 0.3, f"at {pos.down_m:.2f} m down, not 4 m up"
            await offboard.stop()
            await wait_for(telemetry.flight_mode, lambda m: m == FlightMode.HOLD, 5, "HOLD")

    run(body(), 60)


# --------------------------------------------------------------------------------------------
# MavlinkDirect with the svquad dialect
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_mavlink_direct_loads_svquad_xml_sends_plate_setpoint_and_receives_plate_status(
    sim, dialect, tmp_path
):
    vehicle, api_port = start_vehicle(sim, tmp_path)

    def setpoints(message, ep1, ep2):
        fields = json.loads(message.fields_json)
        return (
            fields.get("ep1_setpoint") is not None
            and abs(fields["ep1_setpoint"] - ep1) <= 1e-4
            and abs(fields["ep2_setpoint"] - ep2) <= 1e-4
        )

    async def body():
        async with connected(api_port) as (system, _):
            direct = MavlinkDirectAsync(system)
            await direct.load_custom_xml(DIALECT_XML.read_text(encoding="utf-8"))

            statuses = direct.subscribe_message("PLATE_STATUS")
            first = await next_matching(statuses, lambda m: True, 5, "PLATE_STATUS")
            assert (first.system_id, first.component_id) == (1, 1)
            fields = json.loads(first.fields_json)
            assert fields["message_id"] == 53100
            for name in (
                "ep1_pos",
                "ep2_pos",
                "ep1_setpoint",
                "ep2_setpoint",
                "com_x",
                "ixx",
                "mode",
                "flags",
            ):
                assert name in fields, fields

            await direct.send_message(
                MavlinkMessage(
                    message_name="PLATE_SETPOINT",
                    target_system_id=1,
                    target_component_id=1,
                    fields_json=json.dumps({"ep1": 0.1, "ep2": -0.05, "mode": 0}),
                )
            )
            status = await next_matching(
                statuses, lambda m: setpoints(m, 0.1, -0.05), 5, "PLATE_STATUS with the setpoint"
            )
            assert json.loads(status.fields_json)["mode"] == 0

            # null is NaN: keep EP1, move EP2 only; mode 255 keeps the mode.
            await direct.send_message(
                MavlinkMessage(
                    message_name="PLATE_SETPOINT",
                    target_system_id=1,
                    target_component_id=1,
                    fields_json=json.dumps({"ep1": None, "ep2": 0.07, "mode": 255}),
                )
            )
            await next_matching(statuses, lambda m: setpoints(m, 0.1, 0.07), 5, "EP2 moved alone")

            # The plates also answer MAV_CMD_DO_SET_PLATES sent through MavlinkDirect.
            ack = await direct.send_command(
                MavlinkMessage(
                    message_name="COMMAND_LONG",
                    target_system_id=1,
                    target_component_id=1,
                    fields_json=json.dumps(
                        {
                            "target_system": 1,
                            "target_component": 1,
                            "command": 46100,
                            "confirmation": 0,
                            "param1": -0.02,
                            "param2": None,  # NaN: keep EP2
                            "param3": None,  # NaN: keep the mode
                            "param4": 0,
                            "param5": 0,
                            "param6": 0,
                            "param7": 0,
                        }
                    ),
                )
            )
            ack_fields = json.loads(ack.fields_json)
            assert ack_fields["command"] == 46100 and ack_fields["result"] == 0, ack_fields
            status = await next_matching(
                statuses, lambda m: setpoints(m, -0.02, 0.07), 5, "DO_SET_PLATES applied"
            )
            assert json.loads(status.fields_json)["mode"] == 0  # still PLATE_MODE_MANUAL
            await statuses.aclose()

    run(body(), 45)


# --------------------------------------------------------------------------------------------
# Failure injection and geofences as a PX4 script does them
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(90)
def test_failure_inject_gps_off_loses_the_fix_and_ok_brings_it_back(sim, dialect, tmp_path):
    """MAVSDK's Failure plugin, ``inject(SENSOR_GPS, OFF, 0)`` with SYS_FAILURE_EN 1, as on PX4
    SITL: accepted, the vehicle reports no fix; ``OK`` gives it back. The barometer, which
    svquad does not simulate, is refused as UNSUPPORTED rather than taken for the GPS."""
    from mavsdk.asyncio.plugins.failure import FailureAsync, FailureError
    from mavsdk.plugins.failure import FailureType, FailureUnit

    vehicle, api_port = start_vehicle(sim, tmp_path)
    observer = vehicle.connect()

    async def body():
        async with connected(api_port) as (system, _):
            param = ParamAsync(system)
            await param.set_param_int("SYS_FAILURE_EN", 1)
            failure = FailureAsync(system)
            telemetry = TelemetryAsync(system)
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
            await wait_for(
                telemetry.gps_info,
                lambda g: g.fix_type == FixType.NO_FIX,
                10,
                "GPS without a fix",
            )
            with pytest.raises(FailureError) as refused:
                await failure.inject(FailureUnit.SENSOR_BARO, FailureType.OFF, 0)
            assert "UNSUPPORTED" in str(refused.value).upper(), refused.value
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
            await wait_for(
                telemetry.gps_info,
                lambda g: g.fix_type == FixType.FIX_3D,
                10,
                "the 3D fix back",
            )

    run(body(), 80)
    raw = wait_msg(observer, "GPS_RAW_INT", timeout=5)
    assert raw.fix_type == dialect.GPS_FIX_TYPE_3D_FIX


@pytest.mark.timeout(90)
def test_geofence_upload_of_a_polygon_and_a_zero_radius_circle_is_taken_as_px4_takes_it(
    sim, dialect, tmp_path
):
    """An inclusion polygon around home plus an inclusion circle of radius 0, uploaded as fence
    items (MAVSDK MissionRaw ``upload_geofence``; MAVSDK's high-level Geofence plugin refuses a
    zero radius itself, INVALID_ARGUMENT, before anything is sent). PX4 accepts such an upload
    and discards the circle, which cannot contain home ("Geofence invalid, doesn't contain Home
    position"); the polygon stays the fence. So does svquad: the upload succeeds, and flying out
    of the polygon breaches it (GF_ACTION 3: return)."""
    from mavsdk.asyncio.plugins.geofence import GeofenceAsync, GeofenceError
    from mavsdk.plugins.geofence import Circle, FenceType, GeofenceData, Point, Polygon

    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", FLIGHT_SPEEDUP)
    observer = vehicle.connect()
    home = wait_msg(observer, "HOME_POSITION", timeout=10)
    lat, lon = home.latitude / 1e7, home.longitude / 1e7
    corners = [offset_deg(lat, lon, n, e) for n, e in ((30, 30), (30, -30), (-30, -30), (-30, 30))]
    m = dialect
    fence_type = m.MAV_MISSION_TYPE_FENCE
    rel = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    vertex = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    items = [
        RawItem(k, rel, vertex, 0, 1, 4.0, 0.0, 0.0, 0.0, round(a * 1e7), round(b * 1e7), 0.0, fence_type)
        for k, (a, b) in enumerate(corners)
    ]
    centre = offset_deg(lat, lon, 5, 5)
    items.append(
        RawItem(
            4, rel, m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 1, 0.0, 0.0, 0.0, 0.0,
            round(centre[0] * 1e7), round(centre[1] * 1e7), 0.0, fence_type,
        )
    )

    async def body():
        async with connected(api_port) as (system, _):
            telemetry = TelemetryAsync(system)
            # What MAVSDK's Geofence plugin does with the same fence: refuses it itself.
            polygon = Polygon([Point(a, b) for a, b in corners], FenceType.INCLUSION)
            circle = Circle(Point(*centre), 0.0, FenceType.INCLUSION)
            with pytest.raises(GeofenceError):
                await GeofenceAsync(system).upload_geofence(GeofenceData([polygon], [circle]))
            raw = MissionRawAsync(system)
            await raw.upload_geofence(items)
            downloaded = await raw.download_geofence()
            assert len(downloaded) == len(items)
            action = ActionAsync(system)
            await arm_and_take_off(action, telemetry, 2.5)
            # Out of the polygon, 60 m north: the breach brings it back home.
            target = offset_deg(lat, lon, 60, 0)
            await action.goto_location(target[0], target[1], home.altitude / 1e3 + 5, 0)
            await wait_for(
                telemetry.flight_mode,
                lambda mode: mode == FlightMode.RETURN_TO_LAUNCH,
                40,
                "RTL after leaving the polygon",
            )

    run(body(), 85)
    # The observer's socket kept what the vehicle said during the upload.
    wait_text(observer, r"^Geofence invalid, doesn't contain Home position$", timeout=5)
