//! Simulated sensors: IMU (gyro and accelerometer), barometer, magnetometer and GPS, sampled
//! from the plant's true state on simulation time, as PX4 SITL simulates them.
//!
//! Pure and deterministic: no clock, no I/O, no MAVLink. Each sensor draws its noise from its
//! own seeded generator (`SIM_SEED`, one stream per sensor), so the same seed and the same
//! truth give the same samples, bit for bit, and changing one sensor's parameters leaves the
//! others' noise unchanged. May depend on [`crate::model`] (the truth it reads) and
//! [`crate::params`] (its figures) only.
//!
//! Each sensor takes the failures PX4's SITL implements for it (`failure_injection` and the
//! `sensor_*_sim` modules): gyro, accel, mag and baro OFF and STUCK; GPS OFF, STUCK, WRONG and
//! DRIFT. [`Failure::Ok`] restores a sensor; anything else is [`Unsupported`], as PX4 answers
//! MAV_RESULT_UNSUPPORTED.
//!
//! Depends on: params, model.

mod baro;
mod gps;
mod imu;
mod mag;
mod noise;

pub use baro::{Baro, BaroSample, isa_altitude_m, isa_pressure_pa};
pub use gps::{FixType, Gps, GpsSample};
pub use imu::{Imu, ImuSample};
pub use mag::{Mag, MagSample, earth_field_ned};

use crate::model::PlantState;
use crate::params::ParamSet;
use nalgebra::{UnitQuaternion, Vector3};

/// Mean Earth radius PX4 projects with (CONSTANTS_RADIUS_OF_EARTH), m.
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// What the sensors measure: the plant's true state at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Simulation time, s.
    pub time_s: f64,
    /// Position NED relative to home, m.
    pub pos_ned: Vector3<f64>,
    /// Velocity NED, m/s.
    pub vel_ned: Vector3<f64>,
    /// Acceleration NED, m/s² (the plant's velocity change over its last step; zero while the
    /// ground holds the vehicle).
    pub accel_ned: Vector3<f64>,
    /// Attitude, body FRD to world NED.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates FRD, rad/s.
    pub omega_frd: Vector3<f64>,
}

impl From<&PlantState> for Truth {
    fn from(s: &PlantState) -> Truth {
        Truth {
            time_s: s.time_s,
            pos_ned: s.pos_ned,
            vel_ned: s.vel_ned,
            accel_ned: s.accel_ned,
            attitude: s.attitude,
            omega_frd: s.omega_frd,
        }
    }
}

impl Truth {
    /// At rest at `pos_ned`, level, heading `yaw_rad`, at time `time_s`.
    pub fn at_rest(time_s: f64, pos_ned: Vector3<f64>, yaw_rad: f64) -> Truth {
        Truth {
            time_s,
            pos_ned,
            vel_ned: Vector3::zeros(),
            accel_ned: Vector3::zeros(),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad),
            omega_frd: Vector3::zeros(),
        }
    }

    /// Simulation time in whole microseconds, the sensors' clock.
    pub fn time_us(&self) -> u64 {
        (self.time_s.max(0.0) * 1e6).round() as u64
    }

    /// The specific force an accelerometer at the shell centre feels, body FRD, m/s²: the
    /// acceleration less gravity, in the body frame. The plant does not report it, so it is
    /// taken from its acceleration (its velocity difference over the last step).
    pub fn specific_force_frd(&self, gravity_mps2: f64) -> Vector3<f64> {
        let g_ned = Vector3::new(0.0, 0.0, gravity_mps2);
        self.attitude
            .inverse_transform_vector(&(self.accel_ned - g_ned))
    }
}

/// The geodetic point the local NED frame is centred on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Home {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_amsl_m: f64,
}

impl Home {
    /// PX4 SITL's default home, beside Zurich: where a vehicle is when nothing says where.
    pub const PX4_SITL: Home = Home {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_amsl_m: 488.0,
    };

    /// The geodetic position of a local NED offset (a spherical Earth, as PX4's SITL
    /// sensors project).
    pub fn to_geo(&self, ned: &Vector3<f64>) -> (f64, f64, f64) {
        let lat = self.lat_deg + (ned.x / EARTH_RADIUS_M).to_degrees();
        let lon = self.lon_deg
            + (ned.y / (EARTH_RADIUS_M * self.lat_deg.to_radians().cos())).to_degrees();
        (lat, lon, self.alt_amsl_m - ned.z)
    }

    /// The local NED offset of a geodetic position: [`Home::to_geo`]'s inverse.
    pub fn to_ned(&self, lat_deg: f64, lon_deg: f64, alt_amsl_m: f64) -> Vector3<f64> {
        Vector3::new(
            (lat_deg - self.lat_deg).to_radians() * EARTH_RADIUS_M,
            (lon_deg - self.lon_deg).to_radians()
                * EARTH_RADIUS_M
                * self.lat_deg.to_radians().cos(),
            self.alt_amsl_m - alt_amsl_m,
        )
    }
}

/// A failure of a sensor, as MAV_CMD_INJECT_FAILURE names them (FAILURE_TYPE).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// Working (FAILURE_TYPE_OK): clears any failure.
    Ok,
    /// No samples at all.
    Off,
    /// The last sample repeated.
    Stuck,
    /// Random values.
    Garbage,
    /// Plausible but wrong values.
    Wrong,
    /// Samples at a lower rate.
    Slow,
    /// Samples late.
    Delayed,
    /// Samples now and then.
    Intermittent,
    /// Values that walk away from the truth.
    Drift,
}

/// The sensor units failures are injected into (FAILURE_UNIT_SENSOR_*).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// The rate gyro.
    Gyro,
    /// The accelerometer.
    Accel,
    /// The magnetometer.
    Mag,
    /// The barometer.
    Baro,
    /// The GPS receiver.
    Gps,
}

/// A failure this sensor does not simulate (PX4 answers MAV_RESULT_UNSUPPORTED).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the {unit:?} does not simulate the failure {failure:?}")]
pub struct Unsupported {
    /// The unit asked.
    pub unit: Unit,
    /// The failure it does not simulate.
    pub failure: Failure,
}

/// Sampling a sensor every `period_us` of simulation time, the first sample at time zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Schedule {
    period_us: u64,
    next_us: u64,
}

impl Schedule {
    /// Every `1 / rate_hz` seconds (rounded to the microsecond).
    pub(crate) fn at_rate(rate_hz: i32) -> Schedule {
        Schedule {
            period_us: (1e6 / f64::from(rate_hz.max(1))).round() as u64,
            next_us: 0,
        }
    }

    /// Whether a sample is due at `now_us`; if so the next one is scheduled.
    #[inline]
    pub(crate) fn due(&mut self, now_us: u64) -> bool {
        if now_us < self.next_us {
            return false;
        }
        // A late call (a step longer than the period) samples once and resynchronises.
        self.next_us += self.period_us;
        if self.next_us <= now_us {
            self.next_us = now_us + self.period_us;
        }
        true
    }

    /// The sampling interval, s.
    pub(crate) fn period_s(&self) -> f64 {
        self.period_us as f64 * 1e-6
    }
}

/// What the sensors gave in one step: each is `Some` when that sensor delivered a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Samples {
    /// An IMU sample.
    pub imu: Option<ImuSample>,
    /// A barometer sample.
    pub baro: Option<BaroSample>,
    /// A magnetometer sample.
    pub mag: Option<MagSample>,
    /// A GPS sample.
    pub gps: Option<GpsSample>,
}

/// The vehicle's sensor suite: one of each, as on PX4's SITL vehicles.
#[derive(Clone, Debug)]
pub struct Sensors {
    /// Gyro and accelerometer.
    pub imu: Imu,
    /// Barometer.
    pub baro: Baro,
    /// Magnetometer.
    pub mag: Mag,
    /// GPS receiver.
    pub gps: Gps,
}

impl Sensors {
    /// The sensors `params` describe, for a vehicle whose local frame is centred on `home`.
    pub fn new(params: &ParamSet, home: Home) -> Sensors {
        let seed = params.seed as u64;
        Sensors {
            imu: Imu::new(params, seed),
            baro: Baro::new(params, home, seed),
            mag: Mag::new(params, seed),
            gps: Gps::new(params, home, seed),
        }
    }

    /// Samples every sensor that is due at `truth.time_s`.
    #[inline]
    pub fn step(&mut self, truth: &Truth) -> Samples {
        let now_us = truth.time_us();
        Samples {
            imu: self.imu.step(truth, now_us),
            baro: self.baro.step(truth, now_us),
            mag: self.mag.step(truth, now_us),
            gps: self.gps.step(truth, now_us),
        }
    }

    /// Injects `failure` into `unit` ([`Failure::Ok`] restores it).
    pub fn set_failure(&mut self, unit: Unit, failure: Failure) -> Result<(), Unsupported> {
        match unit {
            Unit::Gyro => self.imu.set_gyro_failure(failure),
            Unit::Accel => self.imu.set_accel_failure(failure),
            Unit::Mag => self.mag.set_failure(failure),
            Unit::Baro => self.baro.set_failure(failure),
            Unit::Gps => self.gps.set_failure(failure),
        }
    }

    /// The failure in force on `unit`.
    pub fn failure(&self, unit: Unit) -> Failure {
        match unit {
            Unit::Gyro => self.imu.gyro_failure(),
            Unit::Accel => self.imu.accel_failure(),
            Unit::Mag => self.mag.failure(),
            Unit::Baro => self.baro.failure(),
            Unit::Gps => self.gps.failure(),
        }
    }
}

/// Off and stuck, the failures PX4's SITL implements for gyro, accel, mag and baro: whether
/// `failure` is one of them (or Ok).
pub(crate) fn off_or_stuck(unit: Unit, failure: Failure) -> Result<Failure, Unsupported> {
    match failure {
        Failure::Ok | Failure::Off | Failure::Stuck => Ok(failure),
        _ => Err(Unsupported { unit, failure }),
    }
}

#[cfg(test)]
mod tests;
