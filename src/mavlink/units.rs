//! Wire units, converted in one place: degE7 latitudes and longitudes, millimetres,
//! centimetres per second, centidegree headings, boot-time stamps, and altitudes in a global
//! frame to AMSL; and the dialect's enums to and from the domain's (`From` and `TryFrom`).
//!
//! May depend on [`super::dialect`], [`super::frames`] and the domain types below MAVLink.

use super::dialect::PlateMode as WirePlateMode;
use super::frames::GlobalAlt;
use crate::control::PlateMode;
use crate::vehicle::Autopilot;

/// degE7 per degree: latitudes and longitudes go on the wire as INT32 ten-millionths.
pub const DEG_E7_PER_DEG: f64 = 1e7;

/// Degrees as degE7 (INT32 latitude or longitude).
pub fn deg_e7(deg: f64) -> i32 {
    (deg * DEG_E7_PER_DEG).round() as i32
}

/// Degrees of a degE7 value.
pub fn from_deg_e7(v: i32) -> f64 {
    f64::from(v) * 1e-7
}

/// Metres as millimetres.
pub fn mm(m: f64) -> i32 {
    (m * 1000.0).round() as i32
}

/// m/s as cm/s, saturated to the INT16 field.
pub fn cm_s(v: f64) -> i16 {
    (v * 100.0).round().clamp(-32767.0, 32767.0) as i16
}

/// A heading (rad) in centidegrees 0…35999.
pub fn cdeg_heading(yaw: f64) -> u16 {
    (yaw.to_degrees().rem_euclid(360.0) * 100.0).round() as u16 % 36000
}

/// Milliseconds since boot, as the 32-bit wire field.
pub fn time_boot_ms(ap: &Autopilot) -> u32 {
    (ap.time_s() * 1000.0).round() as u32
}

/// Microseconds since boot.
pub fn time_usec(ap: &Autopilot) -> u64 {
    (ap.time_s() * 1e6).round() as u64
}

/// Altitude `z` (m) measured from `reference`, as AMSL. The ground is flat, at the height
/// of the point the vehicle booted on.
pub fn amsl(ap: &Autopilot, reference: GlobalAlt, z: f64) -> f64 {
    match reference {
        GlobalAlt::MeanSeaLevel => z,
        GlobalAlt::Home => ap.home().alt_amsl_m + z,
        GlobalAlt::Ground => ap.local_frame().origin.alt_amsl_m + z,
    }
}

/// PLATE_SETPOINT.mode's "keep the current mode" (the field is a bare `u8` so that 255 can be
/// sent; every other value is a PLATE_MODE).
pub const KEEP_PLATE_MODE: u8 = 255;

impl From<WirePlateMode> for PlateMode {
    fn from(m: WirePlateMode) -> PlateMode {
        match m {
            WirePlateMode::PLATE_MODE_MANUAL => PlateMode::Manual,
            WirePlateMode::PLATE_MODE_ASSIST => PlateMode::Assist,
            WirePlateMode::PLATE_MODE_LOCKED => PlateMode::Locked,
        }
    }
}

impl From<PlateMode> for WirePlateMode {
    fn from(m: PlateMode) -> WirePlateMode {
        match m {
            PlateMode::Manual => WirePlateMode::PLATE_MODE_MANUAL,
            PlateMode::Assist => WirePlateMode::PLATE_MODE_ASSIST,
            PlateMode::Locked => WirePlateMode::PLATE_MODE_LOCKED,
        }
    }
}

/// A number that is no PLATE_MODE.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("{0} is not a plate mode")]
pub struct NotAPlateMode(pub f32);

/// The plate mode a wire number names (PLATE_SETPOINT.mode, or DO_SET_PLATES's param3 as a
/// float), through the dialect's enum.
pub fn plate_mode(v: f32) -> Result<PlateMode, NotAPlateMode> {
    use super::dialect::num_traits::FromPrimitive;
    let whole = v.fract() == 0.0 && (0.0..=255.0).contains(&v);
    whole
        .then(|| WirePlateMode::from_u8(v as u8))
        .flatten()
        .map(PlateMode::from)
        .ok_or(NotAPlateMode(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deg_e7_round_trips_to_a_ten_millionth_of_a_degree() {
        for deg in [47.397_742, -122.084_072_3, 0.0, 179.999_999_9, -90.0] {
            assert!((from_deg_e7(deg_e7(deg)) - deg).abs() <= 0.5e-7, "{deg}");
        }
        assert_eq!(deg_e7(47.397_742), 473_977_420);
    }

    #[test]
    fn headings_wrap_into_0_to_35999_centidegrees() {
        assert_eq!(cdeg_heading(0.0), 0);
        assert_eq!(cdeg_heading(-std::f64::consts::FRAC_PI_2), 27000);
        assert_eq!(cdeg_heading(2.0 * std::f64::consts::PI), 0);
        assert_eq!(cm_s(1e6), 32767);
        assert_eq!(mm(-1.2345), -1235);
    }

    #[test]
    fn plate_modes_decode_through_the_dialect_and_others_do_not() {
        assert_eq!(plate_mode(0.0), Ok(PlateMode::Manual));
        assert_eq!(plate_mode(1.0), Ok(PlateMode::Assist));
        assert_eq!(plate_mode(2.0), Ok(PlateMode::Locked));
        for bad in [3.0, 0.5, -1.0, 255.0, f32::NAN, f32::INFINITY] {
            assert!(plate_mode(bad).is_err(), "{bad}");
        }
        for m in [PlateMode::Manual, PlateMode::Assist, PlateMode::Locked] {
            assert_eq!(PlateMode::from(WirePlateMode::from(m)), m);
        }
    }
}
