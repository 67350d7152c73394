//! Plate setpoints: manual, assist (paper eqs 57–58) and locked.

use super::ControllerConfig;

/// How the plates are driven.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlateMode {
    /// The plates follow their setpoints.
    #[default]
    Manual,
    /// The plates follow the attitude, moving mass toward the side the vehicle tilts to.
    Assist,
    /// The plates are held retracted.
    Locked,
}

impl PlateMode {
    /// The mode `SV_PLATE_MODE` numbers `i`: 1 assist, 2 locked, anything else manual.
    pub fn from_index(i: i32) -> PlateMode {
        match i {
            1 => PlateMode::Assist,
            2 => PlateMode::Locked,
            _ => PlateMode::Manual,
        }
    }
}

/// The plate channel's setpoint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlateSetpoint {
    /// Mode.
    pub mode: PlateMode,
    /// EP1 and EP2 setpoints for [`PlateMode::Manual`], m.
    pub pos_m: [f64; 2],
}

/// The plate targets for the current mode and attitude, within the travel.
#[inline]
pub(crate) fn targets(
    sp: &PlateSetpoint,
    roll: f64,
    pitch: f64,
    cfg: &ControllerConfig,
) -> [f64; 2] {
    let travel = cfg.plate_travel_m;
    match sp.mode {
        PlateMode::Manual => sp.pos_m.map(|r| r.clamp(-travel, travel)),
        PlateMode::Locked => [0.0, 0.0],
        PlateMode::Assist => {
            let ra = cfg.assist_travel_m.min(travel);
            let lim = cfg.att_limit_rad;
            [
                (ra * roll / lim).clamp(-ra, ra),
                (-ra * pitch / lim).clamp(-ra, ra),
            ]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assist_moves_mass_toward_the_tilt() {
        let cfg = ControllerConfig::default();
        let sp = PlateSetpoint {
            mode: PlateMode::Assist,
            pos_m: [0.0; 2],
        };
        // Rolled right (right side down): EP1 goes right. Nose down: EP2 goes forward.
        let t = targets(&sp, 0.3, -0.3, &cfg);
        assert!(t[0] > 0.0 && t[1] > 0.0);
        // Full tilt saturates at the assist travel.
        let t = targets(&sp, 1.0, 1.0, &cfg);
        assert_eq!(t, [0.13, -0.13]);
    }

    #[test]
    fn manual_setpoints_are_clamped_to_the_travel_and_locked_retracts() {
        let cfg = ControllerConfig::default();
        let mut sp = PlateSetpoint {
            mode: PlateMode::Manual,
            pos_m: [0.5, -0.05],
        };
        assert_eq!(targets(&sp, 0.0, 0.0, &cfg), [0.15, -0.05]);
        sp.mode = PlateMode::Locked;
        assert_eq!(targets(&sp, 0.2, 0.2, &cfg), [0.0, 0.0]);
    }
}
