//! The GPS receiver: position and velocity with correlated noise, at PX4 SensorGpsSim's 8 Hz,
//! with its fix type, satellite count (SIM_GPS_USED), accuracies, and a latency.
//!
//! The noise is PX4's: a first-order Gauss–Markov process per axis (SensorGpsSim's
//! coefficients, 0.76 and 0.54 per 8 Hz step, are correlation times of 0.46 s and 0.20 s; its
//! amplitudes give the stationary standard deviations of the defaults, the vertical 1.5 and 1.2
//! times the horizontal). Fewer than four satellites is no fix, with PX4's accuracies of 100.
//! PX4 SITL's receiver has no latency; SIM_GPS_DELAY adds one (the sample then arrives that
//! much after the instant it describes, which its `time_us` gives).
//!
//! Failures, as PX4's failure injection: OFF (no samples), STUCK (the last fix again, stamped
//! now), WRONG (1° north and east, 100 m up; velocity off by 5, −8, 2 m/s N, E, D) and DRIFT
//! (from the moment it starts, the horizontal position is dead-reckoned on a velocity 10 %
//! too fast and turned by 0.1 rad, or 0.5 m/s north when hovering).

use super::noise::{GaussMarkov, Noise, stream};
use super::{Failure, Home, Schedule, Truth, Unit, Unsupported};
use crate::params::ParamSet;
use nalgebra::{Vector2, Vector3};
use std::collections::VecDeque;

/// Most samples held back by the latency (SIM_GPS_DELAY's range at the highest rate).
const MAX_IN_FLIGHT: usize = 64;
/// The drift failure's relative error of speed and direction (PX4's kRelativeGpsDrift).
const RELATIVE_DRIFT: f64 = 0.1;

/// What PX4's SensorGpsSim reports with a fix: HDOP, VDOP and speed accuracy (m/s).
const FIX_HDOP: f64 = 0.7;
const FIX_VDOP: f64 = 1.1;
const FIX_SPEED_ACC: f64 = 0.4;
/// What it reports without one (every accuracy figure).
const NO_FIX_ACCURACY: f64 = 100.0;

/// The receiver's fix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FixType {
    /// No position (fewer than four satellites).
    NoFix,
    /// A 3D position.
    Fix3D,
}

/// One GPS sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsSample {
    /// The instant the sample describes, µs of simulation time (it arrives SIM_GPS_DELAY
    /// later).
    pub time_us: u64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_amsl_m: f64,
    /// Velocity, NED, m/s.
    pub vel_ned: Vector3<f64>,
    /// The fix.
    pub fix_type: FixType,
    /// Satellites used.
    pub satellites_used: u8,
    /// Horizontal position accuracy (1σ), m.
    pub eph_m: f64,
    /// Vertical position accuracy (1σ), m.
    pub epv_m: f64,
    /// Horizontal dilution of precision.
    pub hdop: f64,
    /// Vertical dilution of precision.
    pub vdop: f64,
    /// Speed accuracy (1σ), m/s.
    pub speed_accuracy_m_s: f64,
}

/// The simulated GPS receiver.
#[derive(Clone, Debug)]
pub struct Gps {
    schedule: Schedule,
    home: Home,
    noise: Noise,
    pos_process: [GaussMarkov; 3],
    vel_process: [GaussMarkov; 3],
    pos_noise: Vector3<f64>,
    vel_noise: Vector3<f64>,
    delay_us: u64,
    satellites: u8,
    eph_m: f64,
    epv_m: f64,
    failure: Failure,
    prev: Option<GpsSample>,
    /// Where the drift failure has taken the reported horizontal position, NE, m.
    drift_ne: Option<Vector2<f64>>,
    in_flight: VecDeque<GpsSample>,
}

impl Gps {
    /// The receiver `params` describe (SIM_GPS_*), on a vehicle whose frame is centred on
    /// `home`, seeded by `seed`.
    pub fn new(params: &ParamSet, home: Home, seed: u64) -> Gps {
        let schedule = Schedule::at_rate(params.sim_gps_rate);
        let dt = schedule.period_s();
        let pos = |std| GaussMarkov::new(std, params.sim_gps_p_tau, dt);
        let vel = |std| GaussMarkov::new(std, params.sim_gps_v_tau, dt);
        let (p, pz) = (params.sim_gps_p_noise, params.sim_gps_pz_noise);
        let (v, vz) = (params.sim_gps_v_noise, params.sim_gps_vz_noise);
        Gps {
            schedule,
            home,
            noise: Noise::new(seed, stream::GPS),
            pos_process: [pos(p), pos(p), pos(pz)],
            vel_process: [vel(v), vel(v), vel(vz)],
            pos_noise: Vector3::zeros(),
            vel_noise: Vector3::zeros(),
            delay_us: (params.sim_gps_delay.max(0) as u64) * 1000,
            satellites: params.sim_gps_used.clamp(0, 255) as u8,
            eph_m: params.sim_gps_eph,
            epv_m: params.sim_gps_epv,
            failure: Failure::Ok,
            prev: None,
            drift_ne: None,
            in_flight: VecDeque::with_capacity(MAX_IN_FLIGHT),
        }
    }

    /// The frame's centre this receiver's fixes are offsets from.
    pub fn home(&self) -> Home {
        self.home
    }

    /// A sample if one arrives at `now_us`.
    #[inline]
    pub fn step(&mut self, truth: &Truth, now_us: u64) -> Option<GpsSample> {
        if self.schedule.due(now_us) {
            let measured = self.measure(truth, now_us);
            if let Some(s) = self.fail(measured) {
                if self.in_flight.len() == MAX_IN_FLIGHT {
                    self.in_flight.pop_front();
                }
                self.in_flight.push_back(s);
            }
        }
        let arrived = self
            .in_flight
            .front()
            .is_some_and(|s| s.time_us + self.delay_us <= now_us);
        if arrived {
            self.in_flight.pop_front()
        } else {
            None
        }
    }

    /// What a working receiver reports for `truth`.
    fn measure(&mut self, truth: &Truth, now_us: u64) -> GpsSample {
        for i in 0..3 {
            self.pos_noise[i] = self.pos_process[i].next(self.pos_noise[i], &mut self.noise);
            self.vel_noise[i] = self.vel_process[i].next(self.vel_noise[i], &mut self.noise);
        }
        let (lat, lon, alt) = self.home.to_geo(&(truth.pos_ned + self.pos_noise));
        let fix = self.satellites >= 4;
        let (eph, epv, hdop, vdop, sacc) = if fix {
            (self.eph_m, self.epv_m, FIX_HDOP, FIX_VDOP, FIX_SPEED_ACC)
        } else {
            let a = NO_FIX_ACCURACY;
            (a, a, a, a, a)
        };
        GpsSample {
            time_us: now_us,
            lat_deg: lat,
            lon_deg: lon,
            alt_amsl_m: alt,
            vel_ned: truth.vel_ned + self.vel_noise,
            fix_type: if fix { FixType::Fix3D } else { FixType::NoFix },
            satellites_used: self.satellites,
            eph_m: eph,
            epv_m: epv,
            hdop,
            vdop,
            speed_accuracy_m_s: sacc,
        }
    }

    /// The sample the failure in force lets through, if any.
    fn fail(&mut self, mut s: GpsSample) -> Option<GpsSample> {
        match self.failure {
            Failure::Off => return None,
            Failure::Stuck => {
                return self.prev.map(|p| GpsSample {
                    time_us: s.time_us,
                    ..p
                });
            }
            Failure::Wrong => {
                s.lat_deg += 1.0;
                s.lon_deg += 1.0;
                s.alt_amsl_m += 100.0;
                s.vel_ned += Vector3::new(5.0, -8.0, 2.0);
            }
            Failure::Drift => self.drift(&mut s),
            _ => {}
        }
        self.prev = Some(s);
        Some(s)
    }

    /// PX4's drift failure: the horizontal velocity scaled and turned, the position
    /// dead-reckoned on it from where the drift began.
    fn drift(&mut self, s: &mut GpsSample) {
        let ned = self.home.to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m);
        let from = *self.drift_ne.get_or_insert(Vector2::new(ned.x, ned.y));
        let mut v = Vector2::new(s.vel_ned.x, s.vel_ned.y);
        let speed = v.norm();
        if speed > 1.0 {
            v *= 1.0 + RELATIVE_DRIFT;
        } else if speed > 0.01 {
            v *= 0.5 / speed;
        } else {
            v = Vector2::new(0.5, 0.0);
        }
        let dir = v.normalize();
        v += Vector2::new(dir.y, -dir.x) * speed * RELATIVE_DRIFT;
        let at = from + v * self.schedule.period_s();
        self.drift_ne = Some(at);
        let (lat, lon, _) = self.home.to_geo(&Vector3::new(at.x, at.y, ned.z));
        s.lat_deg = lat;
        s.lon_deg = lon;
        s.vel_ned.x = v.x;
        s.vel_ned.y = v.y;
    }

    /// Fails the receiver (OFF, STUCK, WRONG, DRIFT; OK restores).
    pub fn set_failure(&mut self, failure: Failure) -> Result<(), Unsupported> {
        match failure {
            Failure::Ok | Failure::Off | Failure::Stuck | Failure::Wrong | Failure::Drift => {
                if failure != Failure::Drift {
                    self.drift_ne = None;
                }
                self.failure = failure;
                Ok(())
            }
            _ => Err(Unsupported {
                unit: Unit::Gps,
                failure,
            }),
        }
    }

    /// The failure in force.
    pub fn failure(&self) -> Failure {
        self.failure
    }
}
