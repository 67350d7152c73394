//! The controller's gains and limits, gathered once from the parameters.

use super::Gains;
use crate::params::ParamSet;

/// Which position law flies the position modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PositionProfile {
    /// The paper's law with its implied velocity limited to the speed limits (default).
    SpeedLimited,
    /// The paper's pure PID, for reproducing its figures.
    Paper,
}

/// Gains, limits and the few airframe constants the controller needs.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Altitude gains (output: per-motor thrust, N).
    pub alt: Gains,
    /// Roll gains (output: thrust difference, N).
    pub roll: Gains,
    /// Pitch gains.
    pub pitch: Gains,
    /// Yaw gains.
    pub yaw: Gains,
    /// North and east position gains (output: acceleration, m/s²).
    pub xy: Gains,
    /// Plate position gains (output: force, N).
    pub plate: Gains,
    /// Roll and pitch setpoint limit, rad.
    pub att_limit_rad: f64,
    /// Bound of each integral term, output units.
    pub integral_limit: f64,
    /// Plate assist travel at full tilt, m.
    pub assist_travel_m: f64,
    /// Plate travel to each stop, m.
    pub plate_travel_m: f64,
    /// Position law.
    pub profile: PositionProfile,
    /// Horizontal speed limit, m/s.
    pub xy_vel_max_mps: f64,
    /// Climb-rate limit, m/s.
    pub z_vel_max_up_mps: f64,
    /// Descent-rate limit, m/s.
    pub z_vel_max_dn_mps: f64,
    /// Vehicle mass for the hover feed-forward, kg.
    pub mass_kg: f64,
    /// Gravity, m/s².
    pub gravity_mps2: f64,
    /// Motor thrust range, N.
    pub thrust_min_n: f64,
    /// Motor thrust range, N.
    pub thrust_max_n: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig::from_params(&ParamSet::default())
    }
}

impl ControllerConfig {
    /// The controller configuration described by the parameters.
    pub fn from_params(p: &ParamSet) -> ControllerConfig {
        ControllerConfig {
            alt: Gains::new(p.alt_p, p.alt_i, p.alt_d),
            roll: Gains::new(p.roll_p, p.roll_i, p.roll_d),
            pitch: Gains::new(p.pitch_p, p.pitch_i, p.pitch_d),
            yaw: Gains::new(p.yaw_p, p.yaw_i, p.yaw_d),
            xy: Gains::new(p.xy_p, p.xy_i, p.xy_d),
            plate: Gains::new(p.ep_p, p.ep_i, p.ep_d),
            att_limit_rad: p.att_lim,
            integral_limit: p.int_lim,
            assist_travel_m: p.assist_r,
            plate_travel_m: p.plate_travel,
            profile: if p.pos_profile == 1 {
                PositionProfile::Paper
            } else {
                PositionProfile::SpeedLimited
            },
            xy_vel_max_mps: p.xy_vel_max,
            z_vel_max_up_mps: p.z_vel_max_up,
            z_vel_max_dn_mps: p.z_vel_max_dn,
            mass_kg: p.mass_shell + p.mass_ep1 + p.mass_ep2,
            gravity_mps2: p.gravity,
            thrust_min_n: p.thrust_min,
            thrust_max_n: p.thrust_max,
        }
    }
}
