//! The barometer: static pressure from the ISA troposphere at the vehicle's altitude, as PX4's
//! SensorBaroSim computes it (288 K and 101,325 Pa at sea level, a lapse rate of 6.5 K/km,
//! exponent 5.256), plus white noise (1 Pa RMS in PX4), a drift that grows linearly (zero in
//! PX4, a parameter here) and the offsets SIM_BARO_OFF_P / SIM_BARO_OFF_T. 20 Hz, as PX4.

use super::noise::{Noise, stream};
use super::{Failure, Home, Schedule, Truth, Unit, Unsupported, off_or_stuck};
use crate::params::ParamSet;

/// Temperature at mean sea level of PX4's ISA model, K.
const T_MSL_K: f64 = 288.0;
/// Temperature lapse rate, K/m.
const LAPSE_K_PER_M: f64 = 0.0065;
/// Pressure at mean sea level, Pa.
const P_MSL_PA: f64 = 101_325.0;
/// The troposphere's pressure exponent g/(R·L) as PX4 rounds it.
const EXPONENT: f64 = 5.256;
/// Kelvin of 0 °C.
const ZERO_CELSIUS_K: f64 = 273.15;

/// Static pressure at `alt_amsl_m` in PX4's ISA troposphere, Pa.
pub fn isa_pressure_pa(alt_amsl_m: f64) -> f64 {
    let t = T_MSL_K - LAPSE_K_PER_M * alt_amsl_m;
    P_MSL_PA * (t / T_MSL_K).powf(EXPONENT)
}

/// The altitude at which PX4's ISA troposphere has pressure `pressure_pa`, m AMSL
/// ([`isa_pressure_pa`]'s inverse).
pub fn isa_altitude_m(pressure_pa: f64) -> f64 {
    (1.0 - (pressure_pa / P_MSL_PA).powf(1.0 / EXPONENT)) * T_MSL_K / LAPSE_K_PER_M
}

/// One barometer sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaroSample {
    /// Time of the sample, µs of simulation time.
    pub time_us: u64,
    /// Static pressure, Pa.
    pub pressure_pa: f64,
    /// Temperature, °C.
    pub temperature_c: f64,
}

/// The simulated barometer.
#[derive(Clone, Debug)]
pub struct Baro {
    schedule: Schedule,
    home: Home,
    noise: Noise,
    noise_pa: f64,
    drift_pa_per_s: f64,
    offset_pa: f64,
    offset_c: f64,
    failure: Failure,
    last: Option<BaroSample>,
}

impl Baro {
    /// The barometer `params` describe (SIM_BARO_*), on a vehicle whose frame is centred on
    /// `home`, seeded by `seed`.
    pub fn new(params: &ParamSet, home: Home, seed: u64) -> Baro {
        Baro {
            schedule: Schedule::at_rate(params.sim_baro_rate),
            home,
            noise: Noise::new(seed, stream::BARO),
            noise_pa: params.sim_baro_noise,
            drift_pa_per_s: params.sim_baro_drift,
            offset_pa: params.sim_baro_off_p,
            offset_c: params.sim_baro_off_t,
            failure: Failure::Ok,
            last: None,
        }
    }

    /// A sample if one is due at `now_us`.
    #[inline]
    pub fn step(&mut self, truth: &Truth, now_us: u64) -> Option<BaroSample> {
        if !self.schedule.due(now_us) {
            return None;
        }
        let alt = self.home.alt_amsl_m - truth.pos_ned.z;
        let drift = self.drift_pa_per_s * now_us as f64 * 1e-6;
        let pressure = isa_pressure_pa(alt) + self.noise_pa * self.noise.gauss() + drift;
        let sample = BaroSample {
            time_us: now_us,
            pressure_pa: pressure + self.offset_pa,
            temperature_c: T_MSL_K - LAPSE_K_PER_M * alt - ZERO_CELSIUS_K + self.offset_c,
        };
        match self.failure {
            Failure::Off => None,
            // PX4 publishes the last values again, stamped now.
            Failure::Stuck => self.last.map(|s| BaroSample {
                time_us: now_us,
                ..s
            }),
            _ => {
                self.last = Some(sample);
                Some(sample)
            }
        }
    }

    /// Fails the barometer (OFF, STUCK; OK restores).
    pub fn set_failure(&mut self, failure: Failure) -> Result<(), Unsupported> {
        self.failure = off_or_stuck(Unit::Baro, failure)?;
        Ok(())
    }

    /// The failure in force.
    pub fn failure(&self) -> Failure {
        self.failure
    }
}
