//! The plate microservice: PLATE_SETPOINT in (PLATE_STATUS out is a telemetry stream).

use super::dialect::*;
use crate::control::PlateMode as DomainPlateMode;
use crate::vehicle::{Autopilot, Command, Outcome};

/// PLATE_SETPOINT.mode value meaning "keep the mode".
const KEEP_MODE: u8 = 255;

/// Applies a PLATE_SETPOINT: all of it, or nothing (the autopilot says why).
pub fn setpoint(ap: &mut Autopilot, m: &PLATE_SETPOINT_DATA) -> Outcome {
    let mode = match m.mode {
        KEEP_MODE => None,
        0 => Some(DomainPlateMode::Manual),
        1 => Some(DomainPlateMode::Assist),
        2 => Some(DomainPlateMode::Locked),
        other => return ap.refuse(format!("Plates denied: {other} is not a plate mode")),
    };
    // NaN keeps a setpoint; any other non-finite value is refused by the autopilot.
    let keep_or = |v: f32| (!v.is_nan()).then_some(f64::from(v));
    ap.command(Command::SetPlates {
        ep1_m: keep_or(m.ep1),
        ep2_m: keep_or(m.ep2),
        mode,
    })
}
