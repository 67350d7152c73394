//! The command microservice: COMMAND_LONG and COMMAND_INT in, exactly one COMMAND_ACK out.
//!
//! Vehicle commands become [`vehicle::Command`]s; requests for messages and rates are answered
//! here. NaN parameters mean "use the default" (PX4 convention).

use super::dialect::mavlink_core::MessageData;
use super::dialect::*;
use super::frames::{GlobalAlt as AltRef, global_alt};
use super::mode;
use super::param;
use super::telemetry::{self, MissionSummary, STREAMS, Schedule, stream_index};
use crate::control::PlateMode as DomainPlateMode;
use crate::vehicle::navigator::orbit::OrbitYaw;
use crate::vehicle::{
    AutoMode, Autopilot, Command, FlightMode, Outcome, TargetPoint, geo::GeoPoint,
};

/// PX4's magic number that forces arming or disarming.
const FORCE_MAGIC: f32 = 21196.0;
/// QGroundControl's force-arm value.
const FORCE_ARM_MAGIC: f32 = 2989.0;

/// A command from either message, with its location fields decoded.
#[derive(Clone, Debug)]
pub struct Request {
    /// The command.
    pub command: MavCmd,
    /// param1 … param4.
    pub p: [f32; 4],
    /// param5 as sent (COMMAND_INT's x), for the commands whose param5 is no latitude.
    pub p5: f64,
    /// param7 / z.
    pub p7: f32,
    /// Latitude and longitude, degrees, when the command carries a location (None = unset).
    pub lat_lon: Option<(f64, f64)>,
    /// What the altitude is measured from.
    pub alt_ref: AltRef,
    /// True when COMMAND_LONG's latitude or longitude is ±Inf (not a value, and not NaN's
    /// "unset" either).
    pub infinite_location: bool,
    /// COMMAND_INT's frame, when it is not one of the global frames this vehicle reads x, y
    /// and z in (a local or body frame, or MAV_FRAME_MISSION).
    pub other_frame: Option<MavFrame>,
}

impl Request {
    /// From COMMAND_LONG: location in degrees, altitude AMSL.
    pub fn from_long(c: &COMMAND_LONG_DATA) -> Request {
        let (lat, lon) = (f64::from(c.param5), f64::from(c.param6));
        Request {
            command: c.command,
            p: [c.param1, c.param2, c.param3, c.param4],
            p5: f64::from(c.param5),
            p7: c.param7,
            lat_lon: (lat.is_finite() && lon.is_finite()).then_some((lat, lon)),
            alt_ref: AltRef::MeanSeaLevel,
            infinite_location: lat.is_infinite() || lon.is_infinite(),
            other_frame: None,
        }
    }

    /// From COMMAND_INT: location in degE7 (INT32_MAX = unset), altitude per frame.
    pub fn from_int(c: &COMMAND_INT_DATA) -> Request {
        let unset = c.x == i32::MAX || c.y == i32::MAX;
        Request {
            command: c.command,
            p: [c.param1, c.param2, c.param3, c.param4],
            p5: f64::from(c.x),
            p7: c.z,
            lat_lon: (!unset).then(|| (f64::from(c.x) * 1e-7, f64::from(c.y) * 1e-7)),
            alt_ref: global_alt(c.frame).unwrap_or(AltRef::MeanSeaLevel),
            infinite_location: false,
            other_frame: global_alt(c.frame).is_none().then_some(c.frame),
        }
    }

    /// Whether the command gives a position (x, y or z) in a frame the vehicle does not
    /// read positions in: such a command is answered COMMAND_UNSUPPORTED_MAV_FRAME rather
    /// than its x and y being taken for a latitude and longitude.
    fn position_in_other_frame(&self) -> bool {
        self.other_frame.is_some() && (self.lat_lon.is_some() || self.p7.is_finite())
    }

    /// The location as one more parameter for [`refuse_infinite`]: infinite when COMMAND_LONG
    /// gave an infinite latitude or longitude.
    fn location_as_param(&self) -> f32 {
        if self.infinite_location {
            f32::INFINITY
        } else {
            0.0
        }
    }

    /// The target altitude AMSL, if given.
    fn alt_amsl(&self, ap: &Autopilot) -> Option<f64> {
        let z = f64::from(self.p7);
        z.is_finite().then(|| match self.alt_ref {
            AltRef::MeanSeaLevel => z,
            AltRef::Home => ap.home().alt_amsl_m + z,
            // The ground is flat, at the height of the point the vehicle booted on.
            AltRef::Ground => ap.local_frame().origin.alt_amsl_m + z,
        })
    }
}

/// What a command may touch.
pub struct Context<'a> {
    /// The autopilot.
    pub ap: &'a mut Autopilot,
    /// The schedule of the link the command came on.
    pub schedule: &'a mut Schedule,
    /// The parameter service.
    pub params: &'a mut param::Service,
    /// The mission summary for MISSION_CURRENT.
    pub summary: &'a MissionSummary,
}

/// Refuses a command when a parameter it uses is ±Inf: NaN means "unset" by MAVLink's
/// convention, an infinity means nothing.
fn refuse_infinite(ctx: &mut Context<'_>, what: &str, used: &[f32]) -> Option<MavResult> {
    used.iter().any(|v| v.is_infinite()).then(|| {
        result_of(
            ctx.ap
                .refuse(format!("{what} denied: a parameter is infinite")),
        )
    })
}

fn opt(v: f32) -> Option<f64> {
    v.is_finite().then_some(f64::from(v))
}

/// DO_SET_ROI_LOCATION (or DO_SET_ROI with MAV_ROI_LOCATION): the vehicle faces the point.
fn roi_location(ctx: &mut Context<'_>, req: &Request) -> (MavResult, Vec<MavMessage>) {
    let Some((lat, lon)) = req.lat_lon else {
        let text = "ROI denied: no location".to_string();
        return (result_of(ctx.ap.refuse(text)), Vec::new());
    };
    let alt = req.alt_amsl(ctx.ap).unwrap_or(ctx.ap.home().alt_amsl_m);
    let point = GeoPoint {
        lat_deg: lat,
        lon_deg: lon,
        alt_amsl_m: alt,
    };
    vehicle(ctx, Command::SetRoi(Some(point)))
}

/// DO_CHANGE_ALTITUDE: a reposition to `alt` (in MAV_FRAME `frame`) where the vehicle is,
/// as PX4's navigator makes of it.
fn change_altitude(ctx: &mut Context<'_>, alt: f32, frame: f32) -> (MavResult, Vec<MavMessage>) {
    use crate::mavlink::dialect::num_traits::FromPrimitive;
    if !alt.is_finite() {
        let text = "Change altitude denied: the altitude is not a number".to_string();
        return (result_of(ctx.ap.refuse(text)), Vec::new());
    }
    let Some(reference) = MavFrame::from_f32(frame).and_then(global_alt) else {
        let text = format!("Change altitude denied: frame {frame} is not a global frame");
        ctx.ap.refuse(text);
        return (
            MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
            Vec::new(),
        );
    };
    let alt = f64::from(alt);
    let amsl = match reference {
        AltRef::MeanSeaLevel => alt,
        AltRef::Home => ctx.ap.home().alt_amsl_m + alt,
        AltRef::Ground => ctx.ap.local_frame().origin.alt_amsl_m + alt,
    };
    let target = TargetPoint {
        lat_deg: None,
        lon_deg: None,
        alt_amsl_m: Some(amsl),
    };
    vehicle(
        ctx,
        Command::Reposition {
            target,
            speed_mps: None,
            yaw_rad: None,
        },
    )
}

/// A motor test of motor `instance` (1-based) at `fraction` of full thrust (NaN stops every
/// test) for `timeout_s`.
fn motor_test(
    ctx: &mut Context<'_>,
    instance: f32,
    fraction: f64,
    timeout_s: f32,
) -> (MavResult, Vec<MavMessage>) {
    if fraction.is_nan() {
        let stop = Command::MotorTest {
            motor: 0,
            fraction: None,
            duration_s: 0.0,
        };
        return vehicle(ctx, stop);
    }
    let motor_ok =
        instance.is_finite() && (1.0..=255.0).contains(&instance) && instance.fract() == 0.0;
    if !(motor_ok && timeout_s.is_finite()) || fraction.is_infinite() {
        let text = format!("Motor test denied: motor {instance} for {timeout_s} s is not valid");
        return (result_of(ctx.ap.refuse(text)), Vec::new());
    }
    vehicle(
        ctx,
        Command::MotorTest {
            motor: instance as usize - 1,
            fraction: Some(fraction),
            duration_s: f64::from(timeout_s),
        },
    )
}

/// Carries out `cmd` on the vehicle: its outcome is the ACK, nothing follows it.
fn vehicle(ctx: &mut Context<'_>, cmd: Command) -> (MavResult, Vec<MavMessage>) {
    (result_of(ctx.ap.command(cmd)), Vec::new())
}

fn result_of(o: Outcome) -> MavResult {
    match o {
        Outcome::Accepted => MavResult::MAV_RESULT_ACCEPTED,
        Outcome::Denied(_) => MavResult::MAV_RESULT_DENIED,
        Outcome::TemporarilyRejected(_) => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        Outcome::Failed(_) => MavResult::MAV_RESULT_FAILED,
        Outcome::Unsupported => MavResult::MAV_RESULT_UNSUPPORTED,
    }
}

/// MAV_CMD_INJECT_FAILURE's unit (param1), type (param2) and instance (param3, 0 = all) as
/// a command, or why the vehicle cannot simulate it.
fn inject_failure(p: [f32; 4]) -> Result<Command, String> {
    use super::dialect::FailureUnit as DialectFailureUnit;
    use super::dialect::num_traits::FromPrimitive;
    use crate::vehicle::{FailureKind, FailureUnit};
    let instance = p[2];
    if !(0.0..=255.0).contains(&instance) || instance.fract() != 0.0 {
        return Err(format!(
            "Failure injection: instance {instance} is not a number 0…255"
        ));
    }
    let instance = instance as u8;
    // The numbers are the dialect's (common.xml's FAILURE_UNIT and FAILURE_TYPE, and
    // svquad.xml's plate unit), read from the enums rather than written again here.
    let whole = |v: f32| (v >= 0.0 && v.fract() == 0.0 && v <= 255.0).then_some(v as u32);
    let unit = match whole(p[0]).and_then(DialectFailureUnit::from_u32) {
        Some(DialectFailureUnit::FAILURE_UNIT_SENSOR_GPS) => FailureUnit::Gps,
        Some(DialectFailureUnit::FAILURE_UNIT_SYSTEM_MOTOR) => FailureUnit::Motor(instance),
        Some(DialectFailureUnit::FAILURE_UNIT_SVQUAD_PLATE) => FailureUnit::Plate(instance),
        _ => return Err(format!("Failure injection: unit {} is not simulated", p[0])),
    };
    let kind = match whole(p[1]).and_then(FailureType::from_u32) {
        Some(FailureType::FAILURE_TYPE_OK) => FailureKind::Ok,
        Some(FailureType::FAILURE_TYPE_OFF) => FailureKind::Off,
        Some(FailureType::FAILURE_TYPE_STUCK) => FailureKind::Stuck,
        _ => return Err(format!("Failure injection: type {} is not simulated", p[1])),
    };
    Ok(Command::InjectFailure { unit, kind })
}

/// Runs `req`; returns the ACK result and any messages to send after the ACK.
pub fn run(ctx: &mut Context<'_>, req: &Request) -> (MavResult, Vec<MavMessage>) {
    use MavCmd::*;
    let p = req.p;
    let takes_a_position = match req.command {
        MAV_CMD_NAV_TAKEOFF => Some("Takeoff"),
        MAV_CMD_NAV_LAND => Some("Land"),
        MAV_CMD_DO_REPOSITION => Some("Reposition"),
        MAV_CMD_DO_SET_HOME => Some("Set home"),
        MAV_CMD_DO_ORBIT => Some("Orbit"),
        MAV_CMD_DO_SET_ROI_LOCATION => Some("ROI"),
        _ => None,
    };
    if let Some(what) = takes_a_position
        && req.position_in_other_frame()
    {
        let frame = req.other_frame.map_or(0, |f| f as u8);
        ctx.ap.refuse(format!(
            "{what} denied: frame {frame} is not a global frame (x, y are latitude, longitude)"
        ));
        return (
            MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
            Vec::new(),
        );
    }
    match req.command {
        MAV_CMD_COMPONENT_ARM_DISARM => {
            let force = p[1] == FORCE_MAGIC || p[1] == FORCE_ARM_MAGIC;
            if p[0] == 1.0 {
                vehicle(ctx, Command::Arm { force })
            } else if p[0] == 0.0 {
                vehicle(
                    ctx,
                    Command::Disarm {
                        force: p[1] == FORCE_MAGIC,
                    },
                )
            } else {
                (MavResult::MAV_RESULT_DENIED, Vec::new())
            }
        }
        MAV_CMD_NAV_TAKEOFF => {
            if let Some(r) = refuse_infinite(ctx, "Takeoff", &[p[3], req.p7]) {
                return (r, Vec::new());
            }
            let alt = if f64::from(req.p7).is_finite() {
                req.alt_amsl(ctx.ap)
            } else {
                None
            };
            vehicle(
                ctx,
                Command::Takeoff {
                    alt_amsl_m: alt,
                    yaw_rad: opt(p[3]).map(f64::to_radians),
                },
            )
        }
        MAV_CMD_NAV_LAND => {
            if let Some(r) = refuse_infinite(ctx, "Land", &[p[3]]) {
                return (r, Vec::new());
            }
            vehicle(
                ctx,
                Command::Land {
                    yaw_rad: opt(p[3]).map(f64::to_radians),
                },
            )
        }
        MAV_CMD_NAV_RETURN_TO_LAUNCH => vehicle(ctx, Command::ReturnToLaunch),
        MAV_CMD_DO_SET_MODE => {
            let base = p[0];
            if !base.is_finite() || (base as u32) & 1 == 0 {
                return (MavResult::MAV_RESULT_DENIED, Vec::new());
            }
            let (main, sub) = (p[1], p[2]);
            let valid = |v: f32| v.is_finite() && (0.0..=255.0).contains(&v);
            let sub = if valid(sub) { sub as u8 } else { 0 };
            match valid(main)
                .then(|| mode::from_px4(main as u8, sub))
                .flatten()
            {
                Some(m) => vehicle(ctx, Command::SetMode(m)),
                None => (MavResult::MAV_RESULT_DENIED, Vec::new()),
            }
        }
        MAV_CMD_DO_REPOSITION => {
            let location = req.location_as_param();
            if let Some(r) = refuse_infinite(ctx, "Reposition", &[p[0], p[3], req.p7, location]) {
                return (r, Vec::new());
            }
            let target = TargetPoint {
                lat_deg: req.lat_lon.map(|l| l.0),
                lon_deg: req.lat_lon.map(|l| l.1),
                alt_amsl_m: req.alt_amsl(ctx.ap),
            };
            let speed = opt(p[0]).filter(|s| *s > 0.0);
            vehicle(
                ctx,
                Command::Reposition {
                    target,
                    speed_mps: speed,
                    yaw_rad: opt(p[3]),
                },
            )
        }
        MAV_CMD_DO_ORBIT => {
            let location = req.location_as_param();
            if let Some(r) = refuse_infinite(ctx, "Orbit", &[p[0], p[1], req.p7, location]) {
                return (r, Vec::new());
            }
            // ORBIT_YAW_BEHAVIOUR; NaN and UNCHANGED keep the current behaviour.
            let unchanged = OrbitYawBehaviour::ORBIT_YAW_BEHAVIOUR_UNCHANGED as u8 as f32;
            let yaw = if p[2].is_nan() || p[2] == unchanged {
                None
            } else {
                let whole = p[2].fract() == 0.0 && (0.0..=255.0).contains(&p[2]);
                match whole.then(|| OrbitYaw::from_number(p[2] as u8)).flatten() {
                    Some(y) => Some(y),
                    None => {
                        let text = format!("Orbit denied: yaw behaviour {} is unknown", p[2]);
                        return (result_of(ctx.ap.refuse(text)), Vec::new());
                    }
                }
            };
            // The altitude is AMSL whatever the frame, as PX4's Orbit reads it (MAVSDK's
            // do_orbit sends an absolute altitude in a COMMAND_INT of a relative frame).
            let center = TargetPoint {
                lat_deg: req.lat_lon.map(|l| l.0),
                lon_deg: req.lat_lon.map(|l| l.1),
                alt_amsl_m: opt(req.p7),
            };
            // param4 (how far to orbit) is ignored, as by PX4: an orbit goes on until the
            // mode changes.
            vehicle(
                ctx,
                Command::Orbit {
                    radius_m: opt(p[0]),
                    speed_mps: opt(p[1]),
                    yaw,
                    center,
                },
            )
        }
        MAV_CMD_DO_SET_ROI_LOCATION => roi_location(ctx, req),
        MAV_CMD_DO_SET_ROI_NONE => vehicle(ctx, Command::SetRoi(None)),
        MAV_CMD_DO_SET_ROI => {
            use crate::mavlink::dialect::num_traits::FromPrimitive;
            match MavRoi::from_f32(p[0]) {
                Some(MavRoi::MAV_ROI_NONE) => vehicle(ctx, Command::SetRoi(None)),
                Some(MavRoi::MAV_ROI_LOCATION) => roi_location(ctx, req),
                _ => {
                    let text = format!("ROI mode {} is not supported (NONE, LOCATION)", p[0]);
                    (result_of(ctx.ap.unsupported(text)), Vec::new())
                }
            }
        }
        MAV_CMD_DO_CHANGE_ALTITUDE => change_altitude(ctx, p[0], p[1]),
        MAV_CMD_DO_LAND_START => vehicle(ctx, Command::LandStart),
        MAV_CMD_DO_MOTOR_TEST => {
            use crate::mavlink::dialect::num_traits::FromPrimitive;
            if MotorTestThrottleType::from_f32(p[1])
                != Some(MotorTestThrottleType::MOTOR_TEST_THROTTLE_PERCENT)
            {
                let text = format!(
                    "Motor test: throttle type {} is not supported (percent)",
                    p[1]
                );
                return (result_of(ctx.ap.unsupported(text)), Vec::new());
            }
            motor_test(ctx, p[0], f64::from(p[2]) / 100.0, p[3])
        }
        MAV_CMD_ACTUATOR_TEST => {
            // param5 is the output function: MOTOR1 … MOTOR16 are motors 1 … 16.
            let first = ActuatorOutputFunction::ACTUATOR_OUTPUT_FUNCTION_MOTOR1 as u32 as f64;
            let last = ActuatorOutputFunction::ACTUATOR_OUTPUT_FUNCTION_MOTOR16 as u32 as f64;
            if !(first..=last).contains(&req.p5) || req.p5.fract() != 0.0 {
                let text = format!("Actuator test: output function {} is not a motor", req.p5);
                return (result_of(ctx.ap.unsupported(text)), Vec::new());
            }
            // PX4's actuator_test: for a motor 0 is the least thrust and 1 the most; a negative
            // value or NaN stops it.
            let value = f64::from(p[0]);
            let fraction = if value.is_nan() || value < 0.0 {
                f64::NAN
            } else {
                value
            };
            motor_test(ctx, (req.p5 - first + 1.0) as f32, fraction, p[1])
        }
        MAV_CMD_DO_CHANGE_SPEED => {
            let speed = p[1];
            if speed.is_finite() && speed > 0.0 {
                vehicle(
                    ctx,
                    Command::ChangeSpeed {
                        speed_mps: Some(f64::from(speed)),
                    },
                )
            } else if speed == -2.0 {
                vehicle(ctx, Command::ChangeSpeed { speed_mps: None })
            } else if speed == -1.0 {
                (MavResult::MAV_RESULT_ACCEPTED, Vec::new())
            } else {
                (MavResult::MAV_RESULT_DENIED, Vec::new())
            }
        }
        MAV_CMD_DO_SET_HOME => {
            let use_current = p[0] == 1.0;
            let point = match (req.lat_lon, req.alt_amsl(ctx.ap)) {
                (Some((lat, lon)), Some(alt)) => GeoPoint {
                    lat_deg: lat,
                    lon_deg: lon,
                    alt_amsl_m: alt,
                },
                _ if use_current => ctx.ap.home(),
                _ => return (MavResult::MAV_RESULT_DENIED, Vec::new()),
            };
            vehicle(ctx, Command::SetHome { use_current, point })
        }
        MAV_CMD_DO_SET_PLATES => {
            let mode = if p[2].is_nan() {
                None
            } else {
                match p[2] {
                    0.0 => Some(DomainPlateMode::Manual),
                    1.0 => Some(DomainPlateMode::Assist),
                    2.0 => Some(DomainPlateMode::Locked),
                    other => {
                        let text = format!("Plates denied: {other} is not a plate mode");
                        return (result_of(ctx.ap.refuse(text)), Vec::new());
                    }
                }
            };
            // NaN keeps a setpoint; infinities are refused by the autopilot.
            let keep_or = |v: f32| (!v.is_nan()).then_some(f64::from(v));
            vehicle(
                ctx,
                Command::SetPlates {
                    ep1_m: keep_or(p[0]),
                    ep2_m: keep_or(p[1]),
                    mode,
                },
            )
        }
        MAV_CMD_INJECT_FAILURE => match inject_failure(p) {
            Ok(cmd) => vehicle(ctx, cmd),
            Err(text) => (result_of(ctx.ap.unsupported(text)), Vec::new()),
        },
        MAV_CMD_DO_FLIGHTTERMINATION => {
            if p[0] >= 0.5 {
                vehicle(ctx, Command::Disarm { force: true })
            } else {
                (MavResult::MAV_RESULT_ACCEPTED, Vec::new())
            }
        }
        MAV_CMD_REQUEST_MESSAGE => request_message(ctx, p[0], p[1]),
        MAV_CMD_SET_MESSAGE_INTERVAL => set_interval(ctx, p[0], p[1]),
        MAV_CMD_GET_MESSAGE_INTERVAL => {
            let id = p[0];
            match valid_id(id).and_then(stream_index) {
                Some(i) => {
                    let us = ctx
                        .schedule
                        .interval(i)
                        .map_or(-1, |s| (s * 1e6).round() as i32);
                    (
                        MavResult::MAV_RESULT_ACCEPTED,
                        vec![MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                            interval_us: us,
                            message_id: id as u16,
                        })],
                    )
                }
                None => (
                    MavResult::MAV_RESULT_ACCEPTED,
                    vec![MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                        interval_us: 0,
                        message_id: if id.is_finite() { id as u16 } else { 0 },
                    })],
                ),
            }
        }
        MAV_CMD_GET_HOME_POSITION => (
            MavResult::MAV_RESULT_ACCEPTED,
            vec![telemetry::home_position(ctx.ap)],
        ),
        MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
            (MavResult::MAV_RESULT_ACCEPTED, vec![autopilot_version()])
        }
        MAV_CMD_REQUEST_PROTOCOL_VERSION => (
            MavResult::MAV_RESULT_ACCEPTED,
            vec![telemetry::protocol_version()],
        ),
        MAV_CMD_PREFLIGHT_STORAGE => param::storage_command(ctx.ap, ctx.params, p[0]),
        // The checks run every step (SYS_STATUS reports them): there is nothing to start.
        MAV_CMD_RUN_PREARM_CHECKS => (MavResult::MAV_RESULT_ACCEPTED, Vec::new()),
        // param1: 0 asks nothing of the autopilot (PX4 accepts it), 1 reboots it; shutting
        // down and the bootloader have nothing to simulate.
        MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN => match p[0] {
            // param2 asks the same of an onboard computer, which this vehicle does not have.
            0.0 if [1.0, 2.0, 3.0].contains(&p[1]) => {
                (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new())
            }
            0.0 => (MavResult::MAV_RESULT_ACCEPTED, Vec::new()),
            1.0 => vehicle(ctx, Command::Reboot),
            _ => (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new()),
        },
        MAV_CMD_MISSION_START | MAV_CMD_DO_SET_MISSION_CURRENT | MAV_CMD_DO_PAUSE_CONTINUE => {
            mission_command(ctx, req)
        }
        _ => (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new()),
    }
}

/// A whole, non-negative item number in a float parameter.
fn seq_param(v: f32) -> Option<u16> {
    (v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= 65535.0).then_some(v as u16)
}

/// MISSION_START (300), DO_SET_MISSION_CURRENT (224) and DO_PAUSE_CONTINUE (193).
fn mission_command(ctx: &mut Context<'_>, req: &Request) -> (MavResult, Vec<MavMessage>) {
    let p = req.p;
    match req.command {
        MavCmd::MAV_CMD_MISSION_START => {
            // param1: first item (negative or NaN = the current one); PX4 also arms.
            let first = if p[0].is_nan() || p[0] < 0.0 {
                None
            } else {
                match seq_param(p[0]) {
                    Some(s) => Some(s),
                    None => {
                        let text = format!("Mission start denied: {} is not an item", p[0]);
                        return (result_of(ctx.ap.refuse(text)), Vec::new());
                    }
                }
            };
            let o = ctx.ap.command(Command::StartMission { first });
            (result_of(o), Vec::new())
        }
        MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT => {
            // param1: item (-1 = keep the current one), param2: 1 = also reset the jumps.
            let seq = if p[0] == -1.0 {
                ctx.ap.mission().current()
            } else {
                match seq_param(p[0]) {
                    Some(s) => s,
                    None => {
                        let text = format!("Set mission item denied: {} is not an item", p[0]);
                        return (result_of(ctx.ap.refuse(text)), Vec::new());
                    }
                }
            };
            // param2: 1 resets the jumps, 0 (or unset) does not, anything else is invalid.
            let reset_jumps = match p[1] {
                1.0 => true,
                v if v == 0.0 || v.is_nan() => false,
                v => {
                    let text = format!("Set mission item denied: reset {v} is not 0 or 1");
                    return (result_of(ctx.ap.refuse(text)), Vec::new());
                }
            };
            let o = ctx
                .ap
                .command(Command::SetMissionCurrent { seq, reset_jumps });
            let mut extra = Vec::new();
            if o == Outcome::Accepted {
                let summary = MissionSummary {
                    current: ctx.ap.mission().current(),
                    state: telemetry::mission_state(ctx.ap.mission_state()),
                    ..*ctx.summary
                };
                extra.extend(telemetry::message(
                    MISSION_CURRENT_DATA::ID,
                    ctx.ap,
                    &summary,
                ));
            }
            (result_of(o), extra)
        }
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE => {
            let mode = if p[0] == 0.0 {
                FlightMode::Auto(AutoMode::Loiter)
            } else if p[0] == 1.0 {
                FlightMode::Auto(AutoMode::Mission)
            } else {
                return (MavResult::MAV_RESULT_DENIED, Vec::new());
            };
            let o = ctx.ap.command(Command::SetMode(mode));
            (result_of(o), Vec::new())
        }
        _ => (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new()),
    }
}

fn valid_id(v: f32) -> Option<u32> {
    ((0.0..16_777_216.0).contains(&v) && v.fract() == 0.0).then_some(v as u32)
}

fn request_message(ctx: &mut Context<'_>, id: f32, p2: f32) -> (MavResult, Vec<MavMessage>) {
    let Some(id) = valid_id(id) else {
        return (MavResult::MAV_RESULT_DENIED, Vec::new());
    };
    match id {
        148 => (MavResult::MAV_RESULT_ACCEPTED, vec![autopilot_version()]),
        49 => (
            MavResult::MAV_RESULT_ACCEPTED,
            vec![telemetry::gps_global_origin(ctx.ap)],
        ),
        300 => (
            MavResult::MAV_RESULT_ACCEPTED,
            vec![telemetry::protocol_version()],
        ),
        435 => available_modes(p2),
        _ => match telemetry::message(id, ctx.ap, ctx.summary) {
            Some(m) => (MavResult::MAV_RESULT_ACCEPTED, vec![m]),
            None => (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new()),
        },
    }
}

fn set_interval(ctx: &mut Context<'_>, id: f32, interval_us: f32) -> (MavResult, Vec<MavMessage>) {
    let now = ctx.ap.time_s();
    let Some(index) = valid_id(id).and_then(stream_index) else {
        return (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new());
    };
    // The HEARTBEAT keeps its 1 Hz whatever is asked (as PX4 keeps it): a link without one
    // is a link its ground station takes for lost.
    if STREAMS[index].id == 0 {
        return (MavResult::MAV_RESULT_DENIED, Vec::new());
    }
    if !interval_us.is_finite() {
        return (MavResult::MAV_RESULT_DENIED, Vec::new());
    }
    match interval_us {
        -1.0 => ctx.schedule.set_interval(index, None, now),
        0.0 => ctx.schedule.set_default(index, now),
        // Faster than the physics step cannot be honoured; slower than an hour is off.
        v if v > 0.0 => {
            let s = (f64::from(v) * 1e-6).clamp(1e-3, 3600.0);
            ctx.schedule.set_interval(index, Some(s), now);
        }
        _ => return (MavResult::MAV_RESULT_DENIED, Vec::new()),
    }
    (MavResult::MAV_RESULT_ACCEPTED, Vec::new())
}

/// REQUEST_DATA_STREAM (MAVProxy, ArduPilot-style GCSs): sets the rate of a stream group.
/// `MAV_DATA_STREAM_ALL` is every stream but HEARTBEAT, which no request stops.
pub fn request_data_stream(schedule: &mut Schedule, r: &REQUEST_DATA_STREAM_DATA, now_s: f64) {
    use MavDataStream::*;
    let all: Vec<u32> = STREAMS.iter().map(|s| s.id).filter(|id| *id != 0).collect();
    let ids: &[u32] = match r.req_stream_id {
        MAV_DATA_STREAM_ALL => &all,
        MAV_DATA_STREAM_RAW_SENSORS => &[105],
        MAV_DATA_STREAM_EXTENDED_STATUS => &[1, 24, 42, 147, 245],
        MAV_DATA_STREAM_RC_CHANNELS => &[36, 65],
        MAV_DATA_STREAM_POSITION => &[32, 33],
        MAV_DATA_STREAM_EXTRA1 => &[30, 31, 53100],
        MAV_DATA_STREAM_EXTRA2 => &[74],
        MAV_DATA_STREAM_EXTRA3 => &[2, 141, 242],
        _ => &[],
    };
    for id in ids {
        if let Some(i) = stream_index(*id) {
            if r.start_stop == 0 || r.req_message_rate == 0 {
                schedule.set_interval(i, None, now_s);
            } else {
                schedule.set_interval(i, Some(1.0 / f64::from(r.req_message_rate)), now_s);
            }
        }
    }
}

/// AUTOPILOT_VERSION with the capabilities clients look for.
pub fn autopilot_version() -> MavMessage {
    let caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2;
    // Version 1.15.0, type OFFICIAL (255): QGroundControl's PX4 plugin wants at least 1.4.1.
    let sw = (1u32 << 24) | (15 << 16) | 255;
    let mut custom = [0u8; 8];
    custom.copy_from_slice(b"svquad\0\0");
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: caps,
        uid: 0x5351_5541_4400_0001,
        flight_sw_version: sw,
        middleware_sw_version: sw,
        os_sw_version: 0,
        board_version: 0,
        vendor_id: 0,
        product_id: 0,
        flight_custom_version: custom,
        middleware_custom_version: [0; 8],
        os_custom_version: [0; 8],
        uid2: [0; 18],
    })
}

/// AVAILABLE_MODES: one mode (`index` 1…n) or all of them (`index` 0).
fn available_modes(index: f32) -> (MavResult, Vec<MavMessage>) {
    let n = mode::SELECTABLE.len();
    let one = |i: usize| {
        let m = mode::SELECTABLE[i];
        let name = m.name();
        let mut bytes = [0u8; 35];
        bytes[..name.len()].copy_from_slice(name.as_bytes());
        MavMessage::AVAILABLE_MODES(AVAILABLE_MODES_DATA {
            custom_mode: mode::px4_custom_mode(m),
            properties: MavModeProperty::empty(),
            number_modes: n as u8,
            mode_index: (i + 1) as u8,
            standard_mode: telemetry::standard_mode(m),
            mode_name: bytes.into(),
        })
    };
    if !index.is_finite() || index < 0.0 {
        return (MavResult::MAV_RESULT_DENIED, Vec::new());
    }
    let i = index as usize;
    if i == 0 {
        (MavResult::MAV_RESULT_ACCEPTED, (0..n).map(one).collect())
    } else if i <= n {
        (MavResult::MAV_RESULT_ACCEPTED, vec![one(i - 1)])
    } else {
        (MavResult::MAV_RESULT_DENIED, Vec::new())
    }
}
