//! The magnetometer: the Earth's field at home rotated into the body frame, plus white noise
//! and the offsets SIM_MAG_OFFSET_X/Y/Z, at 50 Hz, as PX4's SensorMagSim.
//!
//! PX4 takes the field from its World Magnetic Model tables at the vehicle's position. Those
//! tables are large, and svquad's vehicle flies within a few kilometres of home, over which the
//! field changes by well under its noise; so the field is three parameters instead
//! (SIM_MAG_DECL, SIM_MAG_INCL, SIM_MAG_STR), whose defaults are the WMM's values at PX4's
//! default home (Zurich, 47.397742° N 8.545594° E), rounded.

use super::noise::{Noise, stream};
use super::{Failure, Schedule, Truth, Unit, Unsupported, off_or_stuck};
use crate::params::ParamSet;
use nalgebra::Vector3;

/// One magnetometer sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagSample {
    /// Time of the sample, µs of simulation time.
    pub time_us: u64,
    /// Magnetic field, body FRD, gauss.
    pub field_gauss: Vector3<f64>,
}

/// The Earth's field, NED, gauss, of declination `decl_deg` (east of north), inclination
/// `incl_deg` (down from horizontal) and strength `strength_gauss`.
pub fn earth_field_ned(decl_deg: f64, incl_deg: f64, strength_gauss: f64) -> Vector3<f64> {
    let (d, i) = (decl_deg.to_radians(), incl_deg.to_radians());
    Vector3::new(i.cos() * d.cos(), i.cos() * d.sin(), i.sin()) * strength_gauss
}

/// The simulated magnetometer.
#[derive(Clone, Debug)]
pub struct Mag {
    schedule: Schedule,
    noise: Noise,
    field_ned: Vector3<f64>,
    noise_gauss: Vector3<f64>,
    offset_gauss: Vector3<f64>,
    failure: Failure,
    last: Option<MagSample>,
}

impl Mag {
    /// The magnetometer `params` describe (SIM_MAG_*), seeded by `seed`.
    pub fn new(params: &ParamSet, seed: u64) -> Mag {
        let (xy, z) = (params.sim_mag_noise, params.sim_mag_noise_z);
        Mag {
            schedule: Schedule::at_rate(params.sim_mag_rate),
            noise: Noise::new(seed, stream::MAG),
            field_ned: earth_field_ned(
                params.sim_mag_decl,
                params.sim_mag_incl,
                params.sim_mag_str,
            ),
            noise_gauss: Vector3::new(xy, xy, z),
            offset_gauss: Vector3::new(
                params.sim_mag_offset_x,
                params.sim_mag_offset_y,
                params.sim_mag_offset_z,
            ),
            failure: Failure::Ok,
            last: None,
        }
    }

    /// The Earth's field the magnetometer sits in, NED, gauss.
    pub fn field_ned(&self) -> Vector3<f64> {
        self.field_ned
    }

    /// A sample if one is due at `now_us`.
    #[inline]
    pub fn step(&mut self, truth: &Truth, now_us: u64) -> Option<MagSample> {
        if !self.schedule.due(now_us) {
            return None;
        }
        let white = Vector3::new(self.noise.gauss(), self.noise.gauss(), self.noise.gauss())
            .component_mul(&self.noise_gauss);
        let body = truth.attitude.inverse_transform_vector(&self.field_ned);
        let sample = MagSample {
            time_us: now_us,
            field_gauss: body + white + self.offset_gauss,
        };
        match self.failure {
            Failure::Off => None,
            Failure::Stuck => self.last.map(|s| MagSample {
                time_us: now_us,
                ..s
            }),
            _ => {
                self.last = Some(sample);
                Some(sample)
            }
        }
    }

    /// Fails the magnetometer (OFF, STUCK; OK restores).
    pub fn set_failure(&mut self, failure: Failure) -> Result<(), Unsupported> {
        self.failure = off_or_stuck(Unit::Mag, failure)?;
        Ok(())
    }

    /// The failure in force.
    pub fn failure(&self) -> Failure {
        self.failure
    }
}
