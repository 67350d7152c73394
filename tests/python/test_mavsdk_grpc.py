"""The classic MAVSDK-Python (``mavsdk-grpc`` from PyPI, imported as ``mavsdk_grpc``) flying
svquad, written as the published PX4 example scripts are.

Most scripts in the wild use this gRPC API: ``System()`` starts the bundled ``mavsdk_server``,
``connect(system_address=…)`` points it at the vehicle's API link, and the plugins are
``drone.action``, ``drone.telemetry``, ``drone.mission``, ``drone.offboard``, ``drone.param``,
``drone.geofence``, ``drone.failure``. Each test body is such a script, unchanged apart from the
import name and the address: the API link of the simulator under test goes to a free loopback
port instead of 14540, and ``mavsdk_server`` listens for gRPC on a free port instead of 50051.
Every ``mavsdk_server`` started is killed and reaped at the end of its test.

MAVSDK times everything in wall time (heartbeats, command retries, mission steps), so the
speed-ups stay moderate. Where a figure is better read on the vehicle's side (ORBIT_EXECUTION_
STATUS, the mode number), a pymavlink observer on the simulator's server link reads it.
"""

import asyncio
import contextlib
import math

import pytest
from mavsdk_grpc import System
from mavsdk_grpc.action import OrbitYawBehavior
from mavsdk_grpc.failure import FailureType, FailureUnit
from mavsdk_grpc.geofence import Circle, FenceType, GeofenceData, GeofenceError, Point, Polygon
from mavsdk_grpc.mission_raw import MissionItem as RawItem
from mavsdk_grpc.mission import MissionItem, MissionPlan
from mavsdk_grpc.offboard import Attitude, OffboardError, PositionNedYaw, VelocityNedYaw
from mavsdk_grpc.telemetry import FixType, FlightMode

from client_support import free_port, isolate_home
from conftest import wait_msg
from flight_support import distance_m, offset_deg, run, start_vehicle, wait_for

SPEEDUP = "4"


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """Nothing this suite starts writes to the real home directory."""
    return isolate_home(monkeypatch, tmp_path)


@contextlib.asynccontextmanager
async def drone_at(api_port):
    """A connected ``System`` with its own mavsdk_server; the server is killed and reaped."""
    drone = System(port=free_port("tcp"))
    try:
        await drone.connect(system_address=f"udpin://127.0.0.1:{api_port}")
        async for state in drone.core.connection_state():
            if state.is_connected:
                break
        async for health in drone.telemetry.health():
            if health.is_global_position_ok and health.is_home_position_ok:
                break
        yield drone
    finally:
        process = drone._server_process
        if process is not None:
            process.kill()
            process.wait(timeout=10)


async def first(generator_factory):
    """The next value of a telemetry stream (as the example scripts read one)."""
    async for value in generator_factory():
        return value


async def take_off(drone, alt_m):
    """The examples' opening: takeoff altitude, arm, takeoff, wait for the hold."""
    await drone.action.set_takeoff_altitude(alt_m)
    await drone.action.arm()
    await drone.action.takeoff()
    await wait_for(
        lambda: first(drone.telemetry.position),
        lambda p: abs(p.relative_altitude_m - alt_m) < 0.3,
        40,
        f"takeoff to {alt_m} m",
        hold_s=0.5,
    )


async def landed_and_disarmed(drone, timeout):
    await wait_for(lambda: first(drone.telemetry.in_air), lambda a: not a, timeout, "landed")
    await wait_for(lambda: first(drone.telemetry.armed), lambda a: not a, 30, "disarmed")


@pytest.mark.timeout(120)
def test_takeoff_and_land(sim, tmp_path):
    _, api_port = start_vehicle(sim, tmp_path, "--speedup", SPEEDUP)

    async def script():
        async with drone_at(api_port) as drone:
            await take_off(drone, 6.0)
            assert await first(drone.telemetry.in_air)
            await drone.action.land()
            await landed_and_disarmed(drone, 60)
            position = await first(drone.telemetry.position)
            assert abs(position.relative_altitude_m) < 0.2, position

    run(script(), 110)


@pytest.mark.timeout(120)
def test_goto_location_flies_to_the_point_at_the_altitude(sim, tmp_path):
    _, api_port = start_vehicle(sim, tmp_path, "--speedup", SPEEDUP)

    async def script():
        async with drone_at(api_port) as drone:
            home = await first(drone.telemetry.home)
            await take_off(drone, 5.0)
            lat, lon = offset_deg(home.latitude_deg, home.longitude_deg, 40.0, -20.0)
            await drone.action.goto_location(lat, lon, home.absolute_altitude_m + 12.0, 90.0)
            p = await wait_for(
                lambda: first(drone.telemetry.position),
                lambda p: distance_m(p.latitude_deg, p.longitude_deg, lat, lon) < 0.5
                and abs(p.relative_altitude_m - 12.0) < 0.3,
                60,
                "the goto target",
                hold_s=0.5,
            )
            heading = await first(drone.telemetry.heading)
            assert abs(heading.heading_deg - 90.0) < 3.0, (p, heading)

    run(script(), 110)


@pytest.mark.timeout(180)
def test_mission_then_return_to_launch_lands_at_home(sim, tmp_path):
    _, api_port = start_vehicle(sim, tmp_path, "--speedup", SPEEDUP)

    async def script():
        async with drone_at(api_port) as drone:
            home = await first(drone.telemetry.home)
            points = [offset_deg(home.latitude_deg, home.longitude_deg, n, e) for n, e in ((25, 0), (25, 25))]
            items = [
                MissionItem(
                    lat, lon, 8.0, 6.0, True, float("nan"), float("nan"),
                    MissionItem.CameraAction.NONE, float("nan"), float("nan"),
                    float("nan"), float("nan"), float("nan"), MissionItem.VehicleAction.NONE,
                )
                for lat, lon in points
            ]
            await drone.mission.set_return_to_launch_after_mission(True)
            await drone.mission.upload_mission(MissionPlan(items))
            await drone.action.arm()
            await drone.mission.start_mission()
            async for progress in drone.mission.mission_progress():
                if progress.current == progress.total:
                    break
            assert await drone.mission.is_mission_finished()
            await wait_for(
                lambda: first(drone.telemetry.flight_mode),
                lambda m: m == FlightMode.RETURN_TO_LAUNCH,
                30,
                "RTL after the mission",
            )
            await landed_and_disarmed(drone, 120)
            p = await first(drone.telemetry.position)
            d = distance_m(p.latitude_deg, p.longitude_deg, home.latitude_deg, home.longitude_deg)
            assert d < 1.5, f"landed {d:.2f} m from home"

    run(script(), 170)


@pytest.mark.timeout(150)
def test_offboard_position_velocity_and_attitude(sim, tmp_path):
    _, api_port = start_vehicle(sim, tmp_path, "--speedup", "2")

    async def script():
        async with drone_at(api_port) as drone:
            await take_off(drone, 5.0)
            # Starting offboard before any setpoint is refused, as by PX4.
            with pytest.raises(OffboardError):
                await drone.offboard.start()
            await drone.offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -5.0, 0.0))
            await drone.offboard.start()
            await drone.offboard.set_position_ned(PositionNedYaw(10.0, 5.0, -8.0, 45.0))
            await wait_for(
                lambda: first(drone.telemetry.position_velocity_ned),
                lambda pv: math.dist(
                    (pv.position.north_m, pv.position.east_m, pv.position.down_m), (10, 5, -8)
                ) < 0.3,
                40,
                "the offboard position",
                hold_s=0.5,
            )
            await drone.offboard.set_velocity_ned(VelocityNedYaw(0.0, 2.0, 0.0, 90.0))
            await wait_for(
                lambda: first(drone.telemetry.velocity_ned),
                lambda v: abs(v.east_m_s - 2.0) < 0.15 and abs(v.north_m_s) < 0.15,
                20,
                "2 m/s east",
                hold_s=0.5,
            )
            await drone.offboard.set_position_ned(PositionNedYaw(10.0, 5.0, -8.0, 0.0))
            await asyncio.sleep(4)
            await drone.offboard.set_attitude(Attitude(8.0, 0.0, 0.0, 0.39))
            await wait_for(
                lambda: first(drone.telemetry.attitude_euler),
                lambda a: abs(a.roll_deg - 8.0) < 1.0,
                10,
                "8 degrees of roll",
                hold_s=0.3,
            )
            await drone.offboard.set_position_ned(PositionNedYaw(10.0, 5.0, -8.0, 0.0))
            await drone.offboard.stop()
            await wait_for(
                lambda: first(drone.telemetry.flight_mode),
                lambda m: m == FlightMode.HOLD,
                10,
                "HOLD after offboard",
            )

    run(script(), 140)


@pytest.mark.timeout(90)
def test_all_params_are_read_and_a_set_one_reads_back(sim, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path)
    observer = vehicle.connect()
    observer.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    count = wait_msg(observer, "PARAM_VALUE", lambda p: p.param_id == "MIS_TAKEOFF_ALT").param_count

    async def script():
        async with drone_at(api_port) as drone:
            all_params = await drone.param.get_all_params()
            names = [p.name for p in all_params.int_params] + [p.name for p in all_params.float_params]
            assert len(names) == len(set(names)) == count, (len(names), count)
            assert "SV_PLATE_TRAVEL" in names and "MC_ORBIT_RAD_MAX" in names
            await drone.param.set_param_float("MPC_XY_CRUISE", 6.5)
            assert await drone.param.get_param_float("MPC_XY_CRUISE") == pytest.approx(6.5)
            await drone.param.set_param_int("SYS_FAILURE_EN", 1)
            assert await drone.param.get_param_int("SYS_FAILURE_EN") == 1

    run(script(), 80)


@pytest.mark.timeout(90)
def test_geofence_upload_of_a_polygon_and_a_zero_radius_circle(sim, dialect, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path)
    observer = vehicle.connect()

    def fence_count():
        fence = dialect.MAV_MISSION_TYPE_FENCE
        observer.mav.mission_request_list_send(1, 1, fence)
        return wait_msg(observer, "MISSION_COUNT", lambda m: m.mission_type == fence, timeout=10).count

    async def script():
        async with drone_at(api_port) as drone:
            home = await first(drone.telemetry.home)
            lat, lon = home.latitude_deg, home.longitude_deg
            corners = [offset_deg(lat, lon, n, e) for n, e in ((30, 30), (30, -30), (-30, -30), (-30, 30))]
            centre = offset_deg(lat, lon, 5, 5)
            polygon = Polygon([Point(a, b) for a, b in corners], FenceType.INCLUSION)
            circle = Circle(Point(*centre), 0.0, FenceType.INCLUSION)
            # MAVSDK's Geofence plugin refuses a zero radius itself, before sending anything.
            with pytest.raises(GeofenceError, match="INVALID_ARGUMENT"):
                await drone.geofence.upload_geofence(GeofenceData([polygon], [circle]))
            assert fence_count() == 0
            # The same fence as raw items reaches the vehicle, which takes it as PX4 does.
            m = dialect
            rel, fence = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_MISSION_TYPE_FENCE
            vertex, disc = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
            items = [
                RawItem(k, rel, vertex, 0, 1, 4.0, 0.0, 0.0, 0.0, round(a * 1e7), round(b * 1e7), 0.0, fence)
                for k, (a, b) in enumerate(corners)
            ]
            x, y = round(centre[0] * 1e7), round(centre[1] * 1e7)
            items.append(RawItem(4, rel, disc, 0, 1, 0.0, 0.0, 0.0, 0.0, x, y, 0.0, fence))
            await drone.mission_raw.upload_geofence(items)
            assert len(await drone.mission_raw.download_geofence()) == 5

    run(script(), 80)
    assert fence_count() == 5


@pytest.mark.timeout(120)
def test_failure_inject_gps_off_loses_the_fix(sim, tmp_path):
    _, api_port = start_vehicle(sim, tmp_path, "--speedup", SPEEDUP)

    async def script():
        async with drone_at(api_port) as drone:
            await drone.param.set_param_int("SYS_FAILURE_EN", 1)
            await take_off(drone, 5.0)
            await drone.failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
            await wait_for(
                lambda: first(drone.telemetry.gps_info),
                lambda g: g.fix_type == FixType.NO_FIX,
                10,
                "no GPS fix",
            )
            await drone.failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
            await wait_for(
                lambda: first(drone.telemetry.gps_info),
                lambda g: g.fix_type == FixType.FIX_3D,
                10,
                "the fix back",
            )

    run(script(), 110)


@pytest.mark.timeout(150)
def test_do_orbit_flies_a_circle_of_the_asked_radius_at_the_asked_speed(sim, tmp_path):
    vehicle, api_port = start_vehicle(sim, tmp_path, "--speedup", SPEEDUP)
    observer = vehicle.connect()

    async def script():
        async with drone_at(api_port) as drone:
            await take_off(drone, 10.0)
            here = await first(drone.telemetry.position)
            centre = offset_deg(here.latitude_deg, here.longitude_deg, 0.0, 15.0)
            await drone.action.do_orbit(
                radius_m=12.0,
                velocity_ms=3.0,
                yaw_behavior=OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER,
                latitude_deg=centre[0],
                longitude_deg=centre[1],
                absolute_altitude_m=here.absolute_altitude_m + 5.0,
            )
            await asyncio.sleep(40 / float(SPEEDUP))
            radii, speeds, alts = [], [], []
            for _ in range(30):
                p = await first(drone.telemetry.position)
                v = await first(drone.telemetry.velocity_ned)
                radii.append(distance_m(p.latitude_deg, p.longitude_deg, *centre))
                speeds.append(math.hypot(v.north_m_s, v.east_m_s))
                alts.append(p.relative_altitude_m)
                await asyncio.sleep(0.1)
            return radii, speeds, alts

    radii, speeds, alts = asyncio.run(asyncio.wait_for(script(), 140))
    print(f"orbit radius {min(radii):.2f}…{max(radii):.2f} m, speed {min(speeds):.2f}…{max(speeds):.2f} m/s")
    assert all(abs(r - 12.0) < 0.5 for r in radii), radii
    assert all(abs(s - 3.0) < 0.3 for s in speeds), speeds
    assert all(abs(a - 15.0) < 0.5 for a in alts), alts
    status = wait_msg(observer, "ORBIT_EXECUTION_STATUS", timeout=10)
    assert status.radius == pytest.approx(12.0)
    heartbeat = wait_msg(observer, "HEARTBEAT", lambda h: h.type != 6, timeout=5)
    assert ((heartbeat.custom_mode >> 16) & 0xFF, heartbeat.custom_mode >> 24) == (3, 1)


@pytest.mark.timeout(90)
def test_each_vehicle_of_a_fleet_is_reached_by_mavsdk_on_its_own_api_port(sim, dialect, tmp_path):
    from test_fleet import consecutive_free_udp_ports

    api = consecutive_free_udp_ports(3)
    vehicle = sim("--count", "3", "--api", f"127.0.0.1:{api}", "--bind", "127.0.0.1:0")
    observer = vehicle.connect()  # on vehicle 1's server link

    async def script():
        homes = []
        for n in range(3):
            async with drone_at(api + n) as drone:
                homes.append(await first(drone.telemetry.home))
                if n == 1:
                    await drone.action.arm()
                    await wait_for(lambda: first(drone.telemetry.armed), bool, 5, "vehicle 2 armed")
        return homes

    homes = asyncio.run(asyncio.wait_for(script(), 80))
    assert len(homes) == 3
    # In a row northwards, 3 m apart, as PX4's Gazebo multi-vehicle script places instances.
    apart = [distance_m(homes[0].latitude_deg, homes[0].longitude_deg, h.latitude_deg,
                        h.longitude_deg) for h in homes]
    assert apart == pytest.approx([0.0, 3.0, 6.0], abs=0.05), apart
    assert homes[0].latitude_deg < homes[1].latitude_deg < homes[2].latitude_deg, homes
    # Only the vehicle on the second API port armed: vehicle 1, on the observer's link, did not.
    heartbeat = wait_msg(observer, "HEARTBEAT", lambda h: h.type != 6, timeout=5)
    assert not heartbeat.base_mode & dialect.MAV_MODE_FLAG_SAFETY_ARMED, "vehicle 1 stayed disarmed"
