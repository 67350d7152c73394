//! The command microservice: COMMAND_LONG and COMMAND_INT in, exactly one COMMAND_ACK out.
//!
//! Each MAV_CMD has one handler, in the file of its topic ([`flight`], [`mission`],
//! [`messages`], [`system`]); [`COMMANDS`] registers them once. A handler says what it needs:
//! a [`Handler::Vehicle`] reads the vehicle and decides on a domain [`Command`] (or a
//! refusal), carried out here; a [`Handler::Node`] answers from the node (messages, rates,
//! parameters). Either way its [`Reply`] becomes the one ACK in [`answer`], followed by the
//! messages it asked for. NaN parameters mean "use the default" (PX4 convention).
//!
//! May depend on the telemetry builders, the parameter service and the vehicle.

mod calibration;
mod flight;
mod messages;
mod mission;
mod system;

use super::dialect::{
    COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, MavCmd, MavFrame, MavMessage, MavResult,
};
use super::frames::{GlobalAlt, global_alt};
use super::param;
use super::telemetry::{PlanStatus, Schedule, Sources};
use super::units::{self, from_deg_e7};
use crate::vehicle::{Autopilot, Command, Outcome};

pub use messages::request_data_stream;

/// A command from either message, with its location fields decoded.
#[derive(Clone, Debug)]
pub struct Request {
    /// The command.
    pub command: MavCmd,
    /// param1 … param4.
    pub p: [f32; 4],
    /// param5 as sent (COMMAND_INT's x), for the commands whose param5 is no latitude.
    pub p5: f64,
    /// param6 as sent (COMMAND_INT's y), for the commands whose param6 is no longitude.
    pub p6: f64,
    /// param7 / z.
    pub p7: f32,
    /// Latitude and longitude, degrees, when the command carries a location (None = unset).
    pub lat_lon: Option<(f64, f64)>,
    /// What the altitude is measured from.
    pub alt_ref: GlobalAlt,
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
            p6: f64::from(c.param6),
            p7: c.param7,
            lat_lon: (lat.is_finite() && lon.is_finite()).then_some((lat, lon)),
            alt_ref: GlobalAlt::MeanSeaLevel,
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
            p6: f64::from(c.y),
            p7: c.z,
            lat_lon: (!unset).then(|| (from_deg_e7(c.x), from_deg_e7(c.y))),
            alt_ref: global_alt(c.frame).unwrap_or(GlobalAlt::MeanSeaLevel),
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
        z.is_finite().then(|| units::amsl(ap, self.alt_ref, z))
    }
}

/// What a node-level handler may touch.
pub struct Context<'a> {
    /// The autopilot.
    pub ap: &'a mut Autopilot,
    /// The schedule of the link the command came on.
    pub schedule: &'a mut Schedule,
    /// The parameter service.
    pub params: &'a mut param::Service,
    /// The stored plans, as MISSION_CURRENT reports them.
    pub plans: &'a PlanStatus,
    /// Unix time at boot, µs (for SYSTEM_TIME).
    pub unix_start_us: u64,
}

impl Context<'_> {
    /// What a message is built from, now.
    fn sources(&self) -> Sources<'_> {
        Sources {
            ap: self.ap,
            plans: self.plans,
            unix_start_us: self.unix_start_us,
        }
    }
}

/// A command's answer: the ACK's result and the messages that follow the ACK.
#[derive(Debug)]
pub struct Reply {
    /// The ACK's result.
    pub result: MavResult,
    /// Sent after the ACK, on the same link.
    pub then: Vec<MavMessage>,
}

impl Reply {
    /// An ACK alone.
    fn ack(result: MavResult) -> Reply {
        Reply {
            result,
            then: Vec::new(),
        }
    }

    /// ACCEPTED, then `then`.
    fn accepted(then: Vec<MavMessage>) -> Reply {
        Reply {
            result: MavResult::MAV_RESULT_ACCEPTED,
            then,
        }
    }
}

/// What a vehicle command's handler decided from the request and the vehicle's state.
#[derive(Debug)]
pub enum Decision {
    /// Carry out this command; its outcome is the ACK.
    Run(Command),
    /// Refused, and why (the vehicle tells the user; DENIED).
    Refuse(String),
    /// Not something this vehicle does, and why (told the user; UNSUPPORTED).
    Unsupported(String),
    /// A position or altitude in a frame the vehicle does not read it in, and why (told the
    /// user; COMMAND_UNSUPPORTED_MAV_FRAME).
    WrongFrame(String),
    /// Answered at once with this result; nothing is told.
    Answer(MavResult),
}

/// What a handler needs, and so how it is called.
#[derive(Clone, Copy)]
pub enum Handler {
    /// Reads the request and the vehicle, and decides.
    Vehicle(fn(&Request, &Autopilot) -> Decision),
    /// Answers from the node: messages, rates, parameters.
    Node(fn(&mut Context<'_>, &Request) -> Reply),
}

/// One command the vehicle answers.
#[derive(Clone, Copy)]
pub struct Entry {
    /// The command.
    pub command: MavCmd,
    /// For the commands that take a position (x, y, z), their name in a refusal: the frame
    /// is checked before the handler runs.
    pub position_of: Option<&'static str>,
    /// The handler.
    pub handler: Handler,
}

const fn vehicle(command: MavCmd, f: fn(&Request, &Autopilot) -> Decision) -> Entry {
    Entry {
        command,
        position_of: None,
        handler: Handler::Vehicle(f),
    }
}

const fn positional(
    command: MavCmd,
    what: &'static str,
    f: fn(&Request, &Autopilot) -> Decision,
) -> Entry {
    Entry {
        command,
        position_of: Some(what),
        handler: Handler::Vehicle(f),
    }
}

const fn node(command: MavCmd, f: fn(&mut Context<'_>, &Request) -> Reply) -> Entry {
    Entry {
        command,
        position_of: None,
        handler: Handler::Node(f),
    }
}

/// Every command the vehicle answers, each registered once; any other is UNSUPPORTED.
pub const COMMANDS: &[Entry] = {
    use MavCmd::*;
    &[
        vehicle(MAV_CMD_COMPONENT_ARM_DISARM, flight::arm_disarm),
        positional(MAV_CMD_NAV_TAKEOFF, "Takeoff", flight::takeoff),
        positional(MAV_CMD_NAV_LAND, "Land", flight::land),
        vehicle(MAV_CMD_NAV_RETURN_TO_LAUNCH, |_, _| {
            Decision::Run(Command::ReturnToLaunch)
        }),
        vehicle(MAV_CMD_DO_SET_MODE, flight::set_mode),
        positional(MAV_CMD_DO_REPOSITION, "Reposition", flight::reposition),
        positional(MAV_CMD_DO_ORBIT, "Orbit", flight::orbit),
        positional(MAV_CMD_DO_SET_ROI_LOCATION, "ROI", flight::roi_location),
        vehicle(MAV_CMD_DO_SET_ROI_NONE, |_, _| {
            Decision::Run(Command::SetRoi(None))
        }),
        vehicle(MAV_CMD_DO_SET_ROI, flight::roi),
        vehicle(MAV_CMD_DO_CHANGE_ALTITUDE, flight::change_altitude),
        vehicle(MAV_CMD_DO_LAND_START, |_, _| {
            Decision::Run(Command::LandStart)
        }),
        vehicle(MAV_CMD_DO_CHANGE_SPEED, flight::change_speed),
        positional(MAV_CMD_DO_SET_HOME, "Set home", flight::set_home),
        vehicle(MAV_CMD_DO_FLIGHTTERMINATION, flight::flight_termination),
        vehicle(MAV_CMD_DO_PAUSE_CONTINUE, flight::pause_continue),
        vehicle(MAV_CMD_MISSION_START, mission::start),
        node(MAV_CMD_DO_SET_MISSION_CURRENT, mission::set_current),
        vehicle(MAV_CMD_DO_MOTOR_TEST, system::motor_test),
        vehicle(MAV_CMD_ACTUATOR_TEST, system::actuator_test),
        vehicle(MAV_CMD_DO_SET_PLATES, system::set_plates),
        vehicle(MAV_CMD_INJECT_FAILURE, system::inject_failure),
        vehicle(MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, system::reboot_shutdown),
        vehicle(
            MAV_CMD_PREFLIGHT_CALIBRATION,
            calibration::preflight_calibration,
        ),
        // The checks run every step (SYS_STATUS reports them): there is nothing to start.
        vehicle(MAV_CMD_RUN_PREARM_CHECKS, |_, _| {
            Decision::Answer(MavResult::MAV_RESULT_ACCEPTED)
        }),
        node(MAV_CMD_PREFLIGHT_STORAGE, system::storage),
        node(MAV_CMD_REQUEST_MESSAGE, messages::request_message),
        node(MAV_CMD_SET_MESSAGE_INTERVAL, messages::set_interval),
        node(MAV_CMD_GET_MESSAGE_INTERVAL, messages::get_interval),
        node(MAV_CMD_GET_HOME_POSITION, messages::home_position),
        node(
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
            messages::autopilot_version,
        ),
        node(MAV_CMD_REQUEST_PROTOCOL_VERSION, messages::protocol_version),
    ]
};

/// The ACK result of a vehicle outcome.
fn result_of(o: Outcome) -> MavResult {
    match o {
        Outcome::Accepted => MavResult::MAV_RESULT_ACCEPTED,
        Outcome::Denied(_) => MavResult::MAV_RESULT_DENIED,
        Outcome::TemporarilyRejected(_) => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        Outcome::Failed(_) => MavResult::MAV_RESULT_FAILED,
        Outcome::Unsupported => MavResult::MAV_RESULT_UNSUPPORTED,
    }
}

/// Carries out a vehicle handler's decision: the ACK's result.
fn carry_out(ap: &mut Autopilot, d: Decision) -> MavResult {
    match d {
        Decision::Run(cmd) => result_of(ap.command(cmd)),
        Decision::Refuse(text) => result_of(ap.refuse(text)),
        Decision::Unsupported(text) => result_of(ap.unsupported(text)),
        Decision::WrongFrame(text) => {
            ap.refuse(text);
            MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME
        }
        Decision::Answer(result) => result,
    }
}

/// Runs `req` with its registered handler.
pub fn run(ctx: &mut Context<'_>, req: &Request) -> Reply {
    let Some(entry) = COMMANDS.iter().find(|e| e.command == req.command) else {
        return Reply::ack(MavResult::MAV_RESULT_UNSUPPORTED);
    };
    if let Some(what) = entry.position_of
        && req.position_in_other_frame()
    {
        let frame = req.other_frame.map_or(0, |f| f as u8);
        let text = format!(
            "{what} denied: frame {frame} is not a global frame (x, y are latitude, longitude)"
        );
        return Reply::ack(carry_out(ctx.ap, Decision::WrongFrame(text)));
    }
    match entry.handler {
        Handler::Vehicle(decide) => {
            let d = decide(req, ctx.ap);
            Reply::ack(carry_out(ctx.ap, d))
        }
        Handler::Node(f) => f(ctx, req),
    }
}

/// Answers `req` from `to` (system, component): exactly one COMMAND_ACK, addressed to the
/// sender, then whatever the handler sends after it. The one place a command is acknowledged.
pub fn answer(ctx: &mut Context<'_>, req: &Request, to: (u8, u8)) -> Vec<MavMessage> {
    let reply = run(ctx, req);
    let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: req.command,
        result: reply.result,
        progress: 0,
        result_param2: 0,
        target_system: to.0,
        target_component: to.1,
    });
    std::iter::once(ack).chain(reply.then).collect()
}

/// Refuses a command when a parameter it uses is ±Inf: NaN means "unset" by MAVLink's
/// convention, an infinity means nothing.
fn refuse_infinite(what: &str, used: &[f32]) -> Option<Decision> {
    used.iter()
        .any(|v| v.is_infinite())
        .then(|| Decision::Refuse(format!("{what} denied: a parameter is infinite")))
}

/// A parameter, if set (finite).
fn opt(v: f32) -> Option<f64> {
    v.is_finite().then_some(f64::from(v))
}

/// A client's view of a node, for the tests of the handlers: frames in, ACKs out.
#[cfg(test)]
pub(in crate::mavlink) mod client {
    use crate::mavlink::dialect::{COMMAND_ACK_DATA, MavCmd, MavMessage};
    use crate::mavlink::{Node, Outgoing, ground, test_node};
    use crate::params::ParamSet;

    /// A vehicle with one link, at the default home.
    pub fn node() -> Node {
        test_node(ParamSet::default(), 1)
    }

    /// Sends `msg` from the ground station on link 0.
    pub fn send(n: &mut Node, msg: MavMessage) {
        n.handle(0, ground::frame(msg));
    }

    /// COMMAND_LONG `cmd` with `p` to `target`.
    pub fn command(cmd: MavCmd, p: [f32; 7], target: (u8, u8)) -> MavMessage {
        ground::command_long_to(target, cmd, p)
    }

    /// COMMAND_LONG `cmd` with param1…param4 `p` (the rest 0) to the autopilot.
    pub fn command4(cmd: MavCmd, p: [f32; 4]) -> MavMessage {
        command(cmd, [p[0], p[1], p[2], p[3], 0.0, 0.0, 0.0], (1, 1))
    }

    /// The COMMAND_ACKs queued, drained with everything else.
    pub fn acks(n: &mut Node) -> Vec<COMMAND_ACK_DATA> {
        n.drain()
            .filter_map(|q| match q.item {
                Outgoing::Msg(MavMessage::COMMAND_ACK(a)) => Some(a),
                _ => None,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::COMMANDS;
    use super::client::{acks, command, node, send};
    use crate::mavlink::dialect::{MavCmd, MavResult};

    #[test]
    fn every_command_gets_exactly_one_ack_addressed_to_its_sender() {
        let mut n = node();
        let cases = [
            (
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ),
            (
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ),
            (
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [30.0, 1e5, 0.0, 0.0, 0.0, 0.0, 0.0],
            ),
            (
                MavCmd::MAV_CMD_DO_SET_PLATES,
                [0.05, f32::NAN, f32::NAN, 0.0, 0.0, 0.0, 0.0],
            ),
            (
                MavCmd::MAV_CMD_DO_SET_PLATES,
                [0.5, f32::NAN, f32::NAN, 0.0, 0.0, 0.0, 0.0],
            ),
            (
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN],
            ),
            (
                MavCmd::MAV_CMD_DO_SET_SERVO,
                [1.0, 1500.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ),
        ];
        for (cmd, p) in cases {
            send(&mut n, command(cmd, p, (1, 1)));
            let a = acks(&mut n);
            assert_eq!(a.len(), 1, "{cmd:?}");
            assert_eq!(a[0].command, cmd);
            assert_eq!((a[0].target_system, a[0].target_component), (255, 190));
        }
        // The servo command is not something this vehicle does.
        send(
            &mut n,
            command(MavCmd::MAV_CMD_DO_SET_SERVO, [0.0; 7], (1, 0)),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_UNSUPPORTED);
        // Plates beyond their travel are refused.
        send(
            &mut n,
            command(
                MavCmd::MAV_CMD_DO_SET_PLATES,
                [0.5, 0.0, f32::NAN, 0.0, 0.0, 0.0, 0.0],
                (1, 1),
            ),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
    }

    #[test]
    fn every_registered_command_is_answered_once_whatever_its_parameters() {
        let mut n = node();
        for (i, entry) in COMMANDS.iter().enumerate() {
            assert!(
                COMMANDS[i + 1..].iter().all(|e| e.command != entry.command),
                "{:?} registered twice",
                entry.command
            );
            for p in [[f32::NAN; 7], [0.0; 7], [f32::INFINITY; 7]] {
                send(&mut n, command(entry.command, p, (1, 1)));
                let a = acks(&mut n);
                assert_eq!(a.len(), 1, "{:?} {p:?}", entry.command);
                assert_eq!(a[0].command, entry.command);
            }
        }
    }
}
