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

/// A request from the page, as it arrives.
#[derive(Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Request {
    /// The page's number for it, echoed in the answer.
    #[serde(default)]
    pub id: u64,
    /// What to do.
    pub op: String,
    /// `select`: the vehicle to show in detail (and to command).
    pub vehicle: Option<usize>,
    /// `takeoff`: altitude above home, m; `goto`: the same (default: keep the altitude).
    pub alt_m: Option<f64>,
    /// `goto`: metres north of the local origin.
    pub n_m: Option<f64>,
    /// `goto`: metres east of the local origin.
    pub e_m: Option<f64>,
    /// `plates`: EP1 setpoint, m.
    pub ep1_m: Option<f64>,
    /// `plates`: EP2 setpoint, m.
    pub ep2_m: Option<f64>,
    /// `mode`: a PX4 mode name (POSCTL, AUTO.LOITER, …); `plate_mode`: manual, assist or
    /// locked.
    pub mode: Option<String>,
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

/// The request operations that command a vehicle.
pub const OPS: [&str; 10] = [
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

fn finite(name: &str, v: Option<f64>) -> Result<Option<f64>, String> {
    match v {
        Some(x) if !x.is_finite() => Err(format!("{name} must be a finite number")),
        v => Ok(v),
    }
}

fn required(name: &str, op: &str, v: Option<f64>) -> Result<f64, String> {
    finite(name, v)?.ok_or_else(|| format!("{op} needs {name}"))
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

/// The message for request `r` to vehicle `t`, or why there is none.
pub fn order(r: &Request, t: &Target) -> Result<Order, String> {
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
    let cmd = match r.op.as_str() {
        "arm" => long(
            t,
            MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        "disarm" => long(t, MAV_CMD_COMPONENT_ARM_DISARM, [0.0; 7]),
        "takeoff" => {
            // PX4 reads param7 as an altitude AMSL; NaN is its default (MIS_TAKEOFF_ALT).
            let alt = match finite("alt_m", r.alt_m)? {
                Some(a) => (t.home_alt_m + a) as f32,
                None => nan,
            };
            long(t, MAV_CMD_NAV_TAKEOFF, [nan, 0.0, 0.0, nan, nan, nan, alt])
        }
        "land" => long(t, MAV_CMD_NAV_LAND, [0.0, 0.0, 0.0, nan, nan, nan, nan]),
        "rtl" => long(t, MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0; 7]),
        "hold" => set_mode(FlightMode::Auto(crate::vehicle::AutoMode::Loiter)),
        "mode" => {
            let name = r
                .mode
                .as_deref()
                .ok_or("mode needs mode (a PX4 mode name)")?;
            let m = mode_by_name(name).ok_or_else(|| {
                let names: Vec<&str> = mode::SELECTABLE.iter().map(|m| m.name()).collect();
                format!("unknown mode '{name}': one of {}", names.join(", "))
            })?;
            set_mode(m)
        }
        "goto" => {
            let n = required("n_m", "goto", r.n_m)?;
            let e = required("e_m", "goto", r.e_m)?;
            let alt = match finite("alt_m", r.alt_m)? {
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
        "plates" => {
            let ep1 = finite("ep1_m", r.ep1_m)?;
            let ep2 = finite("ep2_m", r.ep2_m)?;
            if ep1.is_none() && ep2.is_none() {
                return Err("plates needs ep1_m, ep2_m or both".into());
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
        "plate_mode" => {
            let m = match r.mode.as_deref() {
                Some("manual") => PlateMode::PLATE_MODE_MANUAL,
                Some("assist") => PlateMode::PLATE_MODE_ASSIST,
                Some("locked") => PlateMode::PLATE_MODE_LOCKED,
                Some(other) => {
                    return Err(format!(
                        "unknown plate mode '{other}': manual, assist or locked"
                    ));
                }
                None => return Err("plate_mode needs mode: manual, assist or locked".into()),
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
        other => {
            return Err(format!(
                "unknown op '{other}': one of select, {}",
                OPS.join(", ")
            ));
        }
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

    fn request(json: &str) -> Request {
        serde_json::from_str(json).unwrap_or_else(|e| panic!("{json}: {e}"))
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
        let err = |json: &str| order(&request(json), &t).unwrap_err();
        assert!(err(r#"{"op":"fly"}"#).starts_with("unknown op 'fly'"));
        assert_eq!(err(r#"{"op":"goto","n_m":1}"#), "goto needs e_m");
        assert!(err(r#"{"op":"mode","mode":"SPORT"}"#).contains("POSCTL"));
        assert_eq!(
            err(r#"{"op":"plates"}"#),
            "plates needs ep1_m, ep2_m or both"
        );
        assert!(err(r#"{"op":"plate_mode","mode":"auto"}"#).contains("manual, assist"));
        // JSON has no NaN nor infinity (serde_json refuses 1e999), but the check stands.
        let mut r = request(r#"{"op":"plates"}"#);
        r.ep1_m = Some(f64::INFINITY);
        assert_eq!(order(&r, &t).unwrap_err(), "ep1_m must be a finite number");
        assert!(serde_json::from_str::<Request>(r#"{"op":"arm","force":1}"#).is_err());
    }
}
