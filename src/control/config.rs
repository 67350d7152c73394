//! The controller's gains and limits, gathered once from the parameters.

use super::Gains;
use crate::params::ParamSet;

/// Largest acceleration a plate actuator gives its plate, m/s² (about 100 g): far beyond
/// what the plate gains ask for in flight, but it bounds the plate force as SV_THR_MAX bounds
/// the motors', so a plate loop tuned past what its sampling rate allows (SV_EP_D · dt /
/// plate mass > 2) oscillates instead of diverging to infinity.
pub const PLATE_ACCEL_MAX_MPS2: f64 = 1000.0;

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
    /// Largest force of the EP1 and EP2 actuators, N ([`PLATE_ACCEL_MAX_MPS2`] times the
    /// plate's mass).
    pub plate_force_max_n: [f64; 2],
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
            // As the airframe has it: SV_THR_MIN above SV_THR_MAX (each within its own
            // range) raises the maximum to the minimum rather than leave an empty range,
            // which the mixer's clamp cannot take.
            thrust_max_n: p.thrust_max.max(p.thrust_min),
            plate_force_max_n: [p.mass_ep1, p.mass_ep2].map(|w| w * PLATE_ACCEL_MAX_MPS2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Controller, Measured, PlateSetpoint, Setpoint};
    use nalgebra::{UnitQuaternion, Vector2, Vector3};

    #[test]
    fn a_minimum_thrust_above_the_maximum_gives_a_range_the_controller_can_fly() {
        let p = ParamSet {
            thrust_min: 100.0,
            thrust_max: 12.0,
            ..ParamSet::default()
        };
        let cfg = ControllerConfig::from_params(&p);
        assert_eq!((cfg.thrust_min_n, cfg.thrust_max_n), (100.0, 100.0));
        // This update panicked in the mixer's clamp (min > max).
        let mut c = Controller::new(cfg);
        let here = Measured::new(
            Vector3::zeros(),
            Vector3::zeros(),
            &UnitQuaternion::identity(),
            Vector3::zeros(),
            Vector2::zeros(),
            Vector2::zeros(),
        );
        let out = c.update(
            &Setpoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0),
            &PlateSetpoint::default(),
            &here,
            1e-3,
        );
        assert_eq!(out.thrust_cmd_n, [100.0; 4]);
    }

    #[test]
    fn a_plate_loop_tuned_past_its_sampling_limit_stays_finite() {
        // Found by fuzzing: SV_EP_D = 10000 N·s/m on a 0.27 kg plate at 1 kHz (D·dt/m ≈ 37)
        // with the multibody model in a strong wind flung the vehicle to NaN within 10 ms.
        use crate::vehicle::{Autopilot, geo::DEFAULT_HOME};
        let mut p = ParamSet {
            model: 1,
            drag_lin: 10.0,
            wind_n: 50.0,
            wind_e: 50.0,
            wind_d: 20.0,
            ..ParamSet::default()
        };
        let mut ap = Autopilot::new(p.clone(), DEFAULT_HOME, 0.0);
        for _ in 0..24 {
            ap.step();
        }
        p.ep_d = 10_000.0;
        ap.set_params(p.clone());
        let limit = ControllerConfig::from_params(&p).plate_force_max_n;
        for _ in 0..2_000 {
            ap.step();
            let s = ap.state();
            assert!(
                s.pos_ned.iter().chain(&s.vel_ned).all(|v| v.is_finite()),
                "{s:?}"
            );
            for (force, max) in s.plate_force_n.iter().zip(limit) {
                assert!(force.abs() <= max, "{s:?}");
            }
        }
    }
}
