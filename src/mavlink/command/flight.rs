//! The flight commands: arming, takeoff and landing, modes, going places, orbits, regions of
//! interest, speed, home and termination. Each reads the request and the vehicle and decides
//! on one domain command.

use super::{Decision, Request, opt, refuse_infinite};
use crate::mavlink::dialect::{MavFrame, MavResult, MavRoi, OrbitYawBehaviour};
use crate::mavlink::frames::global_alt;
use crate::mavlink::mode;
use crate::mavlink::units;
use crate::vehicle::navigator::orbit::OrbitYaw;
use crate::vehicle::{AutoMode, Autopilot, Command, FlightMode, TargetPoint, geo::GeoPoint};

/// PX4's magic number that forces arming or disarming.
const FORCE_MAGIC: f32 = 21196.0;
/// QGroundControl's force-arm value.
const FORCE_ARM_MAGIC: f32 = 2989.0;

/// COMPONENT_ARM_DISARM: param1 1 arms, 0 disarms; param2 the magic numbers that force it.
pub fn arm_disarm(req: &Request, _: &Autopilot) -> Decision {
    let p = req.p;
    let force = p[1] == FORCE_MAGIC || p[1] == FORCE_ARM_MAGIC;
    if p[0] == 1.0 {
        Decision::Run(Command::Arm { force })
    } else if p[0] == 0.0 {
        Decision::Run(Command::Disarm {
            force: p[1] == FORCE_MAGIC,
        })
    } else {
        Decision::Answer(MavResult::MAV_RESULT_DENIED)
    }
}

/// NAV_TAKEOFF: to param7's altitude (NaN: MIS_TAKEOFF_ALT), facing param4 (degrees).
pub fn takeoff(req: &Request, ap: &Autopilot) -> Decision {
    let p = req.p;
    if let Some(r) = refuse_infinite("Takeoff", &[p[3], req.p7]) {
        return r;
    }
    let alt = if f64::from(req.p7).is_finite() {
        req.alt_amsl(ap)
    } else {
        None
    };
    Decision::Run(Command::Takeoff {
        alt_amsl_m: alt,
        yaw_rad: opt(p[3]).map(f64::to_radians),
    })
}

/// NAV_LAND: where the vehicle is, facing param4 (degrees).
pub fn land(req: &Request, _: &Autopilot) -> Decision {
    let p = req.p;
    if let Some(r) = refuse_infinite("Land", &[p[3]]) {
        return r;
    }
    Decision::Run(Command::Land {
        yaw_rad: opt(p[3]).map(f64::to_radians),
    })
}

/// DO_SET_MODE: param1 the base mode (custom mode on), param2/param3 PX4's main and sub mode.
pub fn set_mode(req: &Request, _: &Autopilot) -> Decision {
    let p = req.p;
    let base = p[0];
    if !base.is_finite() || (base as u32) & 1 == 0 {
        return Decision::Answer(MavResult::MAV_RESULT_DENIED);
    }
    let (main, sub) = (p[1], p[2]);
    let valid = |v: f32| v.is_finite() && (0.0..=255.0).contains(&v);
    let sub = if valid(sub) { sub as u8 } else { 0 };
    match valid(main)
        .then(|| mode::from_px4(main as u8, sub))
        .flatten()
    {
        Some(m) => Decision::Run(Command::SetMode(m)),
        None => Decision::Answer(MavResult::MAV_RESULT_DENIED),
    }
}

/// DO_REPOSITION: a goto, at param1's speed, facing param4 (rad).
pub fn reposition(req: &Request, ap: &Autopilot) -> Decision {
    let p = req.p;
    let location = req.location_as_param();
    if let Some(r) = refuse_infinite("Reposition", &[p[0], p[3], req.p7, location]) {
        return r;
    }
    let target = TargetPoint {
        lat_deg: req.lat_lon.map(|l| l.0),
        lon_deg: req.lat_lon.map(|l| l.1),
        alt_amsl_m: req.alt_amsl(ap),
    };
    Decision::Run(Command::Reposition {
        target,
        speed_mps: opt(p[0]).filter(|s| *s > 0.0),
        yaw_rad: opt(p[3]),
    })
}

/// DO_ORBIT: param1 radius, param2 speed, param3 ORBIT_YAW_BEHAVIOUR, around the location.
pub fn orbit(req: &Request, _: &Autopilot) -> Decision {
    let p = req.p;
    let location = req.location_as_param();
    if let Some(r) = refuse_infinite("Orbit", &[p[0], p[1], req.p7, location]) {
        return r;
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
                return Decision::Refuse(format!(
                    "Orbit denied: yaw behaviour {} is unknown",
                    p[2]
                ));
            }
        }
    };
    // The altitude is AMSL whatever the frame, as PX4's Orbit reads it (MAVSDK's do_orbit
    // sends an absolute altitude in a COMMAND_INT of a relative frame).
    let center = TargetPoint {
        lat_deg: req.lat_lon.map(|l| l.0),
        lon_deg: req.lat_lon.map(|l| l.1),
        alt_amsl_m: opt(req.p7),
    };
    // param4 (how far to orbit) is ignored, as by PX4: an orbit goes on until the mode
    // changes.
    Decision::Run(Command::Orbit {
        radius_m: opt(p[0]),
        speed_mps: opt(p[1]),
        yaw,
        center,
    })
}

/// DO_SET_ROI_LOCATION (or DO_SET_ROI with MAV_ROI_LOCATION): the vehicle faces the point.
pub fn roi_location(req: &Request, ap: &Autopilot) -> Decision {
    let Some((lat, lon)) = req.lat_lon else {
        return Decision::Refuse("ROI denied: no location".to_string());
    };
    let alt = req.alt_amsl(ap).unwrap_or(ap.home().alt_amsl_m);
    Decision::Run(Command::SetRoi(Some(GeoPoint {
        lat_deg: lat,
        lon_deg: lon,
        alt_amsl_m: alt,
    })))
}

/// DO_SET_ROI (deprecated): param1 the MAV_ROI mode; NONE and LOCATION are simulated.
pub fn roi(req: &Request, ap: &Autopilot) -> Decision {
    use crate::mavlink::dialect::num_traits::FromPrimitive;
    match MavRoi::from_f32(req.p[0]) {
        Some(MavRoi::MAV_ROI_NONE) => Decision::Run(Command::SetRoi(None)),
        Some(MavRoi::MAV_ROI_LOCATION) => roi_location(req, ap),
        _ => Decision::Unsupported(format!(
            "ROI mode {} is not supported (NONE, LOCATION)",
            req.p[0]
        )),
    }
}

/// DO_CHANGE_ALTITUDE: a reposition to param1's altitude (in MAV_FRAME param2) where the
/// vehicle is, as PX4's navigator makes of it.
pub fn change_altitude(req: &Request, ap: &Autopilot) -> Decision {
    use crate::mavlink::dialect::num_traits::FromPrimitive;
    let (alt, frame) = (req.p[0], req.p[1]);
    if !alt.is_finite() {
        return Decision::Refuse(
            "Change altitude denied: the altitude is not a number".to_string(),
        );
    }
    let Some(reference) = MavFrame::from_f32(frame).and_then(global_alt) else {
        return Decision::WrongFrame(format!(
            "Change altitude denied: frame {frame} is not a global frame"
        ));
    };
    let target = TargetPoint {
        lat_deg: None,
        lon_deg: None,
        alt_amsl_m: Some(units::amsl(ap, reference, f64::from(alt))),
    };
    Decision::Run(Command::Reposition {
        target,
        speed_mps: None,
        yaw_rad: None,
    })
}

/// DO_CHANGE_SPEED: param2 the speed; -2 returns to the default, -1 keeps it.
pub fn change_speed(req: &Request, _: &Autopilot) -> Decision {
    let speed = req.p[1];
    if speed.is_finite() && speed > 0.0 {
        Decision::Run(Command::ChangeSpeed {
            speed_mps: Some(f64::from(speed)),
        })
    } else if speed == -2.0 {
        Decision::Run(Command::ChangeSpeed { speed_mps: None })
    } else if speed == -1.0 {
        Decision::Answer(MavResult::MAV_RESULT_ACCEPTED)
    } else {
        Decision::Answer(MavResult::MAV_RESULT_DENIED)
    }
}

/// DO_SET_HOME: param1 1 = here, else the location given.
pub fn set_home(req: &Request, ap: &Autopilot) -> Decision {
    let use_current = req.p[0] == 1.0;
    let point = match (req.lat_lon, req.alt_amsl(ap)) {
        (Some((lat, lon)), Some(alt)) => GeoPoint {
            lat_deg: lat,
            lon_deg: lon,
            alt_amsl_m: alt,
        },
        _ if use_current => ap.home(),
        _ => return Decision::Answer(MavResult::MAV_RESULT_DENIED),
    };
    Decision::Run(Command::SetHome { use_current, point })
}

/// DO_FLIGHTTERMINATION: param1 ≥ 0.5 stops the motors at once.
pub fn flight_termination(req: &Request, _: &Autopilot) -> Decision {
    if req.p[0] >= 0.5 {
        Decision::Run(Command::Disarm { force: true })
    } else {
        Decision::Answer(MavResult::MAV_RESULT_ACCEPTED)
    }
}

/// DO_PAUSE_CONTINUE: param1 0 holds, 1 goes on with the mission.
pub fn pause_continue(req: &Request, _: &Autopilot) -> Decision {
    let mode = if req.p[0] == 0.0 {
        FlightMode::Auto(AutoMode::Loiter)
    } else if req.p[0] == 1.0 {
        FlightMode::Auto(AutoMode::Mission)
    } else {
        return Decision::Answer(MavResult::MAV_RESULT_DENIED);
    };
    Decision::Run(Command::SetMode(mode))
}

#[cfg(test)]
mod tests {
    use super::super::client::{acks, node, send};
    use crate::mavlink::dialect::{COMMAND_INT_DATA, MavCmd, MavFrame, MavMessage, MavResult};
    use crate::mavlink::units::deg_e7;

    #[test]
    fn a_command_int_position_in_a_local_frame_is_unsupported_not_read_as_degrees() {
        let mut n = node();
        let home = n.autopilot().home();
        let reposition = |frame: MavFrame, x: i32, y: i32| {
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                param1: f32::NAN,
                param2: f32::NAN,
                param3: f32::NAN,
                param4: f32::NAN,
                x,
                y,
                z: 10.0,
                command: MavCmd::MAV_CMD_DO_REPOSITION,
                target_system: 1,
                target_component: 1,
                frame,
                current: 0,
                autocontinue: 0,
            })
        };
        for frame in [
            MavFrame::MAV_FRAME_LOCAL_NED,
            MavFrame::MAV_FRAME_BODY_FRD,
            MavFrame::MAV_FRAME_MISSION,
        ] {
            send(&mut n, reposition(frame, 30, 0));
            let a = acks(&mut n);
            assert_eq!(
                a[0].result,
                MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
                "{frame:?}"
            );
        }
        // In a global frame the same command is read, and refused on the ground for what it
        // is.
        let (lat, lon) = (deg_e7(home.lat_deg), deg_e7(home.lon_deg));
        send(
            &mut n,
            reposition(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, lat, lon),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
    }

    #[test]
    fn a_terrain_altitude_is_measured_from_the_ground_not_from_home() {
        let mut n = node();
        let boot = n.autopilot().home();
        let set_home = |frame: MavFrame, z: f32| {
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                param1: 0.0,
                param2: 0.0,
                param3: 0.0,
                param4: 0.0,
                x: deg_e7(boot.lat_deg),
                y: deg_e7(boot.lon_deg),
                z,
                command: MavCmd::MAV_CMD_DO_SET_HOME,
                target_system: 1,
                target_component: 1,
                frame,
                current: 0,
                autocontinue: 0,
            })
        };
        for _ in 0..2 {
            send(
                &mut n,
                set_home(MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 2.0),
            );
            assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
            let h = n.autopilot().home().alt_amsl_m;
            assert!((h - (boot.alt_amsl_m + 2.0)).abs() < 1e-3, "{h}");
        }
        // Relative to home, the same z stacks up.
        send(
            &mut n,
            set_home(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 2.0),
        );
        acks(&mut n);
        let h = n.autopilot().home().alt_amsl_m;
        assert!((h - (boot.alt_amsl_m + 4.0)).abs() < 1e-3, "{h}");
    }
}
