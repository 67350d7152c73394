//! The plate microservice: PLATE_SETPOINT in (PLATE_STATUS out is a telemetry stream).

use super::dialect::PLATE_SETPOINT_DATA;
use super::units::{self, KEEP_PLATE_MODE};
use crate::vehicle::{Autopilot, Command};

/// Applies a PLATE_SETPOINT: all of it, or nothing and why (a streamed setpoint is
/// reported as the other setpoints are, not refused as a command).
pub fn setpoint(ap: &mut Autopilot, m: &PLATE_SETPOINT_DATA) -> Result<(), String> {
    let mode = match m.mode {
        KEEP_PLATE_MODE => None,
        n => Some(units::plate_mode(f32::from(n)).map_err(|e| e.to_string())?),
    };
    // NaN keeps a setpoint; any other non-finite value is refused.
    let keep_or = |v: f32| (!v.is_nan()).then_some(f64::from(v));
    let (ep1_m, ep2_m) = (keep_or(m.ep1), keep_or(m.ep2));
    if let Some(why) = ap.plate_setpoint_error(ep1_m, ep2_m) {
        return Err(why.to_string());
    }
    // Checked above, so accepted; anything else the autopilot refuses, it tells itself.
    ap.command(Command::SetPlates { ep1_m, ep2_m, mode });
    Ok(())
}
