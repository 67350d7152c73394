//! The page's controls: its JSON requests, checked, and the MAVLink message each becomes, so
//! that the page commands the vehicle by the same path and checks as any ground station.
//!
//! Pure translation; depends on the dialect, the mode numbers and the local frame's geometry.

use crate::mavlink::dialect::*;
use crate::mavlink::mode;
use crate::vehicle::FlightMode;
use crate::vehicle::geo::{GeoPoint, LocalFrame};
use nalgebra::Vector3;
use serde::Deserialize;

/// A request from the page, as it arrives: `{"id": 7, "op": "goto", "n_m": 10, "e_m": 5}`.
#[derive(Debug, Deserialize, PartialEq)]
pub struct Request {
    /// The page's number for it, echoed in the answer.
    #[serde(default)]
    pub id: u64,
    /// What to do, by its `op` and the fields that op takes.
    #[serde(flatten)]
    pub op: Op,
}

/// What the page asks, with the fields each op takes (any other field is refused).
#[derive(Debug, Deserialize, PartialEq)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum Op {
    /// Show a vehicle in detail, and command it from now on.
    Select {
        /// The vehicle, an index into the fleet.
        vehicle: usize,
    },
    /// Arm.
    Arm {},
    /// Disarm.
    Disarm {},
    /// Take off.
    Takeoff {
        /// Altitude above home, m (default: PX4's `MIS_TAKEOFF_ALT`).
        alt_m: Option<f64>,
    },
    /// Land where it is.
    Land {},
    /// Return to launch.
    Rtl {},
    /// Hold where it is (AUTO.LOITER).
    Hold {},
    /// Switch the flight mode.
    Mode {
        /// A PX4 mode name (POSCTL, AUTO.LOITER, …), any case.
        mode: String,
    },
    /// Fly to a point and hold there, as QGroundControl's "Go to location".
    Goto {
        /// Metres north of the local origin.
        n_m: f64,
        /// Metres east of the local origin.
        e_m: f64,
        /// Altitude above home, m (default: keep the altitude).
        alt_m: Option<f64>,
    },
    /// Plate setpoints; a plate not given keeps its setpoint.
    Plates {
        /// EP1 setpoint, m.
        ep1_m: Option<f64>,
        /// EP2 setpoint, m.
        ep2_m: Option<f64>,
    },
    /// Switch the plate mode.
    PlateMode {
        /// `manual`, `assist` or `locked`.
        mode: String,
    },
}

impl Op {
    /// Every op by the name the page gives it: `select`, then the ops that command a
    /// vehicle.
    pub const NAMES: [&'static str; 11] = [
        "select",
        "arm",
        "disarm",
        "takeoff",
        "land",
        "rtl",
        "hold",
        "mode",
        "goto",
        "plates",
        "plate_mode",
    ];

    /// The ops that command the selected vehicle (all but `select`), as the page's hello
    /// lists them.
    pub fn commands() -> &'static [&'static str] {
        &Op::NAMES[1..]
    }

    /// The op's name, as the page gives it and the answer echoes it.
    pub fn name(&self) -> &'static str {
        match self {
            Op::Select { .. } => "select",
            Op::Arm {} => "arm",
            Op::Disarm {} => "disarm",
            Op::Takeoff { .. } => "takeoff",
            Op::Land {} => "land",
            Op::Rtl {} => "rtl",
            Op::Hold {} => "hold",
            Op::Mode { .. } => "mode",
            Op::Goto { .. } => "goto",
            Op::Plates { .. } => "plates",
            Op::PlateMode { .. } => "plate_mode",
        }
    }
}

/// Why the view refuses a request (nothing is sent to the vehicle).
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// Not a JSON object naming an op.
    #[error("malformed request ({0})")]
    Malformed(#[source] serde_json::Error),
    /// An op the view does not know.
    #[error("unknown op '{0}': one of {names}", names = Op::NAMES.join(", "))]
    UnknownOp(String),
    /// A known op whose fields are missing, unknown or of the wrong type.
    #[error("malformed {op} request ({source})")]
    BadFields {
        /// The op.
        op: &'static str,
        /// serde's words for what is wrong.
        source: serde_json::Error,
    },
    /// `select` is answered by the view itself; it is no order for a vehicle.
    #[error("select chooses the vehicle to command; it is no command to a vehicle")]
    NotACommand,
    /// A value that must be a finite number.
    #[error("{0} must be a finite number")]
    NotFinite(&'static str),
    /// A flight mode PX4 does not have (or no ground station selects).
    #[error("unknown mode '{0}': one of {names}", names = selectable_mode_names())]
    UnknownMode(String),
    /// A plate mode that does not exist.
    #[error("unknown plate mode '{0}': manual, assist or locked")]
    UnknownPlateMode(String),
    /// A plate setpoint with neither plate.
    #[error("plates needs ep1_m, ep2_m or both")]
    NoPlate,
}

/// A request the view could not take: why, and the page's number for it (0 when unreadable).
#[derive(Debug, thiserror::Error)]
#[error("{why}")]
pub struct Refused {
    /// The page's number for the request.
    pub id: u64,
    /// Why it is refused.
    pub why: RequestError,
}

impl Request {
    /// The request the page's JSON `text` is, or why it is none.
    pub fn parse(text: &str) -> Result<Request, Refused> {
        serde_json::from_str(text).map_err(|e| {
            // Only to word the refusal: which op was named, and the request's number.
            #[derive(Deserialize)]
            struct Named {
                #[serde(default)]
                id: u64,
                op: String,
            }
            match serde_json::from_str::<Named>(text) {
                Ok(n) => Refused {
                    id: n.id,
                    why: match Op::NAMES.into_iter().find(|&k| k == n.op) {
                        Some(op) => RequestError::BadFields { op, source: e },
                        None => RequestError::UnknownOp(n.op),
                    },
                },
                Err(_) => Refused {
                    id: 0,
                    why: RequestError::Malformed(e),
                },
            }
        })
    }
}

fn selectable_mode_names() -> String {
    let names: Vec<&str> = mode::SELECTABLE.iter().map(|m| m.name()).collect();
    names.join(", ")
}

/// What the vehicle is to be sent for a request.
#[derive(Debug, PartialEq)]
pub enum Order {
    /// A command, answered by COMMAND_ACK.
    Command(MavMessage),
    /// A message without an answer (PLATE_SETPOINT); its effect shows in the snapshots.
    Message(MavMessage),
}

/// What the translation needs to know of the vehicle: its system id, home and local origin.
#[derive(Clone, Copy, Debug)]
pub struct Target {
    /// System id.
    pub sysid: u8,
    /// Home altitude AMSL, m.
    pub home_alt_m: f64,
    /// The local frame's origin.
    pub origin: GeoPoint,
    /// Current altitude AMSL, m.
    pub alt_amsl_m: f64,
}

fn finite(name: &'static str, x: f64) -> Result<f64, RequestError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(RequestError::NotFinite(name))
    }
}

fn finite_if_given(name: &'static str, v: Option<f64>) -> Result<Option<f64>, RequestError> {
    v.map(|x| finite(name, x)).transpose()
}

fn long(t: &Target, command: MavCmd, p: [f32; 7]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: t.sysid,
        target_component: crate::mavlink::COMPID,
        command,
        confirmation: 0,
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
    })
}

/// A PX4 mode by the name HEARTBEAT's custom mode has in QGroundControl and PX4's shell.
pub fn mode_by_name(name: &str) -> Option<FlightMode> {
    mode::SELECTABLE
        .into_iter()
        .find(|m| m.name().eq_ignore_ascii_case(name))
}

/// The message for `op` to vehicle `t`, or why there is none.
pub fn order(op: &Op, t: &Target) -> Result<Order, RequestError> {
    use MavCmd::*;
    let nan = f32::NAN;
    let set_mode = |m: FlightMode| {
        let (main, sub) = mode::px4_main_sub(m);
        long(
            t,
            MAV_CMD_DO_SET_MODE,
            [
                MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32,
                f32::from(main),
                f32::from(sub),
                0.0,
                0.0,
                0.0,
                0.0,
            ],
        )
    };
    let cmd = match op {
        Op::Arm {} => long(
            t,
            MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        Op::Disarm {} => long(t, MAV_CMD_COMPONENT_ARM_DISARM, [0.0; 7]),
        Op::Takeoff { alt_m } => {
            // PX4 reads param7 as an altitude AMSL; NaN is its default (MIS_TAKEOFF_ALT).
            let alt = match finite_if_given("alt_m", *alt_m)? {
                Some(a) => (t.home_alt_m + a) as f32,
                None => nan,
            };
            long(t, MAV_CMD_NAV_TAKEOFF, [nan, 0.0, 0.0, nan, nan, nan, alt])
        }
        Op::Land {} => long(t, MAV_CMD_NAV_LAND, [0.0, 0.0, 0.0, nan, nan, nan, nan]),
        Op::Rtl {} => long(t, MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0; 7]),
        Op::Hold {} => set_mode(FlightMode::Auto(crate::vehicle::AutoMode::Loiter)),
        Op::Mode { mode } => {
            set_mode(mode_by_name(mode).ok_or_else(|| RequestError::UnknownMode(mode.clone()))?)
        }
        Op::Goto { n_m, e_m, alt_m } => {
            let n = finite("n_m", *n_m)?;
            let e = finite("e_m", *e_m)?;
            let alt = match finite_if_given("alt_m", *alt_m)? {
                Some(a) => t.home_alt_m + a,
                None => t.alt_amsl_m,
            };
            let p = LocalFrame { origin: t.origin }.to_geo(&Vector3::new(n, e, 0.0));
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                target_system: t.sysid,
                target_component: crate::mavlink::COMPID,
                frame: MavFrame::MAV_FRAME_GLOBAL,
                command: MAV_CMD_DO_REPOSITION,
                current: 0,
                autocontinue: 0,
                // Ground speed: the default; switch to the hold mode, as QGC's "Go to location".
                param1: -1.0,
                param2: MavDoRepositionFlags::MAV_DO_REPOSITION_FLAGS_CHANGE_MODE.bits() as f32,
                param3: 0.0,
                param4: nan,
                x: (p.lat_deg * 1e7).round() as i32,
                y: (p.lon_deg * 1e7).round() as i32,
                z: alt as f32,
            })
        }
        Op::Plates { ep1_m, ep2_m } => {
            let ep1 = finite_if_given("ep1_m", *ep1_m)?;
            let ep2 = finite_if_given("ep2_m", *ep2_m)?;
            if ep1.is_none() && ep2.is_none() {
                return Err(RequestError::NoPlate);
            }
            return Ok(Order::Message(MavMessage::PLATE_SETPOINT(
                PLATE_SETPOINT_DATA {
                    target_system: t.sysid,
                    target_component: crate::mavlink::COMPID,
                    ep1: ep1.map_or(nan, |v| v as f32),
                    ep2: ep2.map_or(nan, |v| v as f32),
                    mode: 255,
                },
            )));
        }
        Op::PlateMode { mode } => {
            let m = match mode.as_str() {
                "manual" => PlateMode::PLATE_MODE_MANUAL,
                "assist" => PlateMode::PLATE_MODE_ASSIST,
                "locked" => PlateMode::PLATE_MODE_LOCKED,
                other => return Err(RequestError::UnknownPlateMode(other.to_string())),
            };
            return Ok(Order::Message(MavMessage::PLATE_SETPOINT(
                PLATE_SETPOINT_DATA {
                    target_system: t.sysid,
                    target_component: crate::mavlink::COMPID,
                    ep1: nan,
                    ep2: nan,
                    mode: m as u8,
                },
            )));
        }
        Op::Select { .. } => return Err(RequestError::NotACommand),
    };
    Ok(Order::Command(cmd))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target() -> Target {
        Target {
            sysid: 3,
            home_alt_m: 488.0,
            origin: crate::vehicle::geo::DEFAULT_HOME,
            alt_amsl_m: 498.0,
        }
    }

    fn request(json: &str) -> Op {
        Request::parse(json)
            .unwrap_or_else(|e| panic!("{json}: {e}"))
            .op
    }

    #[test]
    fn each_control_becomes_the_command_a_ground_station_sends() {
        let t = target();
        let Ok(Order::Command(MavMessage::COMMAND_LONG(c))) =
            order(&request(r#"{"op":"takeoff","alt_m":5}"#), &t)
        else {
            panic!("takeoff is a COMMAND_LONG");
        };
        assert_eq!(c.command, MavCmd::MAV_CMD_NAV_TAKEOFF);
        assert_eq!((c.target_system, c.param7), (3, 493.0));
        let Ok(Order::Command(MavMessage::COMMAND_LONG(c))) =
            order(&request(r#"{"op":"mode","mode":"auto.loiter"}"#), &t)
        else {
            panic!("mode is a COMMAND_LONG");
        };
        let custom = ((c.param3 as u32) << 24) | ((c.param2 as u32) << 16);
        assert_eq!(
            mode::from_custom_mode(custom),
            Some(FlightMode::Auto(crate::vehicle::AutoMode::Loiter))
        );
        // Goto 100 m north: the latitude moves by 100 m / (R·π/180) ≈ 0.0008993°.
        let Ok(Order::Command(MavMessage::COMMAND_INT(c))) =
            order(&request(r#"{"op":"goto","n_m":100,"e_m":0}"#), &t)
        else {
            panic!("goto is a COMMAND_INT");
        };
        assert_eq!(c.command, MavCmd::MAV_CMD_DO_REPOSITION);
        let dlat = f64::from(c.x) * 1e-7 - t.origin.lat_deg;
        assert!((dlat - 0.000_899_3).abs() < 1e-6, "{dlat}");
        assert_eq!(c.z, 498.0, "no altitude given: keep the current one");
        let Ok(Order::Message(MavMessage::PLATE_SETPOINT(p))) =
            order(&request(r#"{"op":"plates","ep1_m":0.1}"#), &t)
        else {
            panic!("plates is a PLATE_SETPOINT");
        };
        assert_eq!((p.ep1, p.mode), (0.1, 255));
        assert!(p.ep2.is_nan());
    }

    #[test]
    fn a_bad_request_is_refused_saying_why() {
        let t = target();
        let err = |json: &str| match Request::parse(json) {
            Ok(r) => order(&r.op, &t).unwrap_err().to_string(),
            Err(e) => e.to_string(),
        };
        assert_eq!(
            err(r#"{"op":"fly"}"#),
            "unknown op 'fly': one of select, arm, disarm, takeoff, land, rtl, hold, mode, goto, \
             plates, plate_mode"
        );
        let missing = err(r#"{"op":"goto","n_m":1}"#);
        assert!(
            missing.starts_with("malformed goto request (missing field `e_m`"),
            "{missing}"
        );
        assert!(err(r#"{"op":"mode","mode":"SPORT"}"#).contains("POSCTL"));
        assert_eq!(
            err(r#"{"op":"plates"}"#),
            "plates needs ep1_m, ep2_m or both"
        );
        assert!(err(r#"{"op":"plate_mode","mode":"auto"}"#).contains("manual, assist"));
        let unknown_field = err(r#"{"id":4,"op":"arm","force":1}"#);
        assert!(
            unknown_field.starts_with("malformed arm request (unknown field `force`"),
            "{unknown_field}"
        );
        assert_eq!(
            Request::parse(r#"{"id":4,"op":"arm","force":1}"#)
                .unwrap_err()
                .id,
            4
        );
        assert!(err(r#"{"op":"plates","ep1_m":"far"}"#).starts_with("malformed plates request"));
        assert!(err("[1,2,3]").starts_with("malformed request ("));
        assert!(err(r#"{"op":"#).starts_with("malformed request ("));
        // JSON has no NaN nor infinity (serde_json refuses 1e999), but the check stands.
        let plates = Op::Plates {
            ep1_m: Some(f64::INFINITY),
            ep2_m: None,
        };
        assert_eq!(
            order(&plates, &t).unwrap_err().to_string(),
            "ep1_m must be a finite number"
        );
    }

    #[test]
    fn every_op_is_read_by_the_name_it_is_listed_by() {
        let fields = |name: &str| match name {
            "select" => r#","vehicle":0"#,
            "mode" => r#","mode":"POSCTL""#,
            "plate_mode" => r#","mode":"locked""#,
            "goto" => r#","n_m":1,"e_m":2"#,
            _ => "",
        };
        for name in Op::NAMES {
            let r = Request::parse(&format!(r#"{{"id":9,"op":"{name}"{}}}"#, fields(name)))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!((r.id, r.op.name()), (9, name));
        }
        assert!(!Op::commands().contains(&"select"));
        assert_eq!(Op::commands().len(), Op::NAMES.len() - 1);
    }
}
