//! The state estimator: an error-state extended Kalman filter in the spirit of PX4's EKF2.
//!
//! It predicts from the IMU, down-sampled to EKF2_PREDICT_US (PX4's 100 Hz target: with a
//! 250 Hz IMU every second sample, 8 ms), and fuses GPS position and velocity, height (baro
//! and GPS, one of them the reference, EKF2_HGT_REF) and the magnetometer's heading, each
//! behind an innovation gate (EKF2_*_GATE). It aligns tilt and heading at rest, resets
//! position and velocity when GPS fusion starts or restarts, falls back to the other height
//! source when the reference is lost, and holds a fake position when it has no horizontal
//! aiding, as EKF2 does. [`Status`] carries what ESTIMATOR_STATUS reports.
//!
//! Pure and deterministic, on the sensors' time stamps: no clock, no I/O, no MAVLink. May
//! depend on [`crate::sensors`] (the samples it reads) and [`crate::params`] (its figures)
//! only; it knows nothing of the vehicle, the plant or the truth.
//!
//! Depends on: params, sensors.

mod config;
mod filter;

pub use config::Config;

use crate::params::ParamSet;
use crate::sensors::{
    BaroSample, FixType, GpsSample, Home, ImuSample, MagSample, Samples, isa_altitude_m,
};
use filter::{ATT, Cov, GYRO_BIAS, Nominal, POS, VEL};
use nalgebra::{UnitQuaternion, Vector3};

/// A source that has given nothing for this long has stopped, µs (PX4: twice its 500 ms
/// GNSS interval, and the same for the others).
const DATA_TIMEOUT_US: u64 = 1_000_000;
/// Accelerometer samples averaged for the initial tilt.
const ALIGN_SAMPLES: u32 = 25;
/// Tilt counts as aligned once its variance (roll plus pitch) is below (3°)², as EKF2.
const TILT_ALIGNED_VAR: f64 = {
    let three_deg = 3.0 * std::f64::consts::PI / 180.0;
    three_deg * three_deg
};
/// The fake position's noise on the ground, m (EKF2 uses 0.5 m before takeoff).
const FAKE_POS_NOISE_GROUND_M: f64 = 0.5;
/// The attitude's standard deviation a warm start assumes, rad (about 1°).
const WARM_ATT_SD_RAD: f64 = 0.02;
/// The gyro and accelerometer bias standard deviations a warm start assumes (learnt), rad/s
/// and m/s².
const WARM_GYRO_BIAS_SD: f64 = 1e-3;
const WARM_ACCEL_BIAS_SD: f64 = 0.02;
/// The velocity uncertainty an accelerometer's saturation adds, m/s (an impact's worth).
const CLIP_VEL_SD: f64 = 10.0;
/// The random walk of a secondary height source's bias, m/√s.
const HEIGHT_BIAS_NSD: f64 = 0.05;

/// Where the estimator takes its height from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeightSource {
    /// The barometer.
    Baro,
    /// GPS altitude.
    Gps,
}

/// The estimate: the filter's state at its last prediction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Time of the estimate, µs of simulation time.
    pub time_us: u64,
    /// Attitude, body FRD to world NED.
    pub attitude: UnitQuaternion<f64>,
    /// Velocity NED, m/s.
    pub vel_ned: Vector3<f64>,
    /// Position NED relative to home, m.
    pub pos_ned: Vector3<f64>,
    /// Body rates, the last gyro sample less the estimated bias, FRD, rad/s.
    pub omega_frd: Vector3<f64>,
    /// Estimated gyro bias, rad/s.
    pub gyro_bias: Vector3<f64>,
    /// Estimated accelerometer bias, m/s².
    pub accel_bias: Vector3<f64>,
}

/// Innovation test ratios, as ESTIMATOR_STATUS reports them: innovation² / (gate² ·
/// innovation variance); above 1 the measurement was rejected.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TestRatios {
    /// GPS velocity (the largest of its axes).
    pub vel: f64,
    /// GPS horizontal position (the larger of north and east).
    pub pos_horiz: f64,
    /// Height, of the reference source.
    pub pos_vert: f64,
    /// Magnetometer heading.
    pub mag: f64,
}

/// The last innovations (predicted minus measured, PX4's sign).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Innovations {
    /// GPS position, NED, m.
    pub gps_pos: Vector3<f64>,
    /// GPS velocity, NED, m/s.
    pub gps_vel: Vector3<f64>,
    /// Barometric height, m.
    pub baro_hgt: f64,
    /// Heading, rad.
    pub heading: f64,
}

impl Default for Innovations {
    fn default() -> Innovations {
        Innovations {
            gps_pos: Vector3::zeros(),
            gps_vel: Vector3::zeros(),
            baro_hgt: 0.0,
            heading: 0.0,
        }
    }
}

/// How many times each part of the state was reset (PX4's reset counters).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Resets {
    /// Horizontal position.
    pub pos_horiz: u32,
    /// Velocity.
    pub vel: u32,
    /// Vertical position.
    pub pos_vert: u32,
    /// Heading.
    pub yaw: u32,
}

/// What the estimator is doing and how well, as ESTIMATOR_STATUS and EKF2's control status
/// flags report it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Status {
    /// The filter has started (it has had the accelerometer samples to level itself).
    pub initialised: bool,
    /// The tilt has converged (its variance below (3°)²).
    pub tilt_aligned: bool,
    /// The heading has been aligned to the magnetometer.
    pub yaw_aligned: bool,
    /// The GPS has passed its quality checks for EKF2_REQ_GPS_H.
    pub gps_checks_passed: bool,
    /// GPS position and velocity are being fused.
    pub gps_fused: bool,
    /// GPS altitude is being fused.
    pub gps_hgt_fused: bool,
    /// Barometric height is being fused.
    pub baro_hgt_fused: bool,
    /// The magnetometer's heading is being fused.
    pub mag_hdg_fused: bool,
    /// A fake, held position is being fused (no horizontal aiding).
    pub fake_pos_fused: bool,
    /// Position is estimated without aiding (since the last horizontal fusion).
    pub dead_reckoning: bool,
    /// The IMU gives both gyro and accelerometer samples (without them nothing is predicted).
    pub imu_ok: bool,
    /// The height reference in use, if any source is available.
    pub height_ref: Option<HeightSource>,
    /// The innovation test ratios.
    pub test_ratios: TestRatios,
    /// The last innovations.
    pub innovations: Innovations,
    /// Reset counters.
    pub resets: Resets,
    /// Horizontal position accuracy (1σ), m.
    pub pos_horiz_accuracy_m: f64,
    /// Vertical position accuracy (1σ), m.
    pub pos_vert_accuracy_m: f64,
    /// Predictions through which the accelerometer saturated, since the start.
    pub accel_clipped_count: u32,
    /// Horizontal velocity accuracy (1σ), m/s.
    pub vel_horiz_accuracy_m_s: f64,
}

impl Status {
    /// Whether the estimate is fit to fly a position mode on: aligned, and fusing GPS.
    pub fn converged(&self) -> bool {
        self.tilt_aligned && self.yaw_aligned && self.gps_fused
    }
}

/// A height source's bias relative to the reference, tracked by a one-state filter while it
/// is secondary and frozen while it is the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct HeightBias {
    started: bool,
    bias: f64,
    var: f64,
    last_us: u64,
}

impl HeightBias {
    fn track(&mut self, measured_minus_estimate: f64, obs_var: f64, now_us: u64) {
        if !self.started {
            // The first sample since the source became secondary sets the bias.
            *self = HeightBias {
                started: true,
                bias: measured_minus_estimate,
                var: obs_var,
                last_us: now_us,
            };
            return;
        }
        let dt = now_us.saturating_sub(self.last_us) as f64 * 1e-6;
        self.last_us = now_us;
        self.var += HEIGHT_BIAS_NSD * HEIGHT_BIAS_NSD * dt;
        let gain = self.var / (self.var + obs_var);
        self.bias += gain * (measured_minus_estimate - self.bias);
        self.var *= 1.0 - gain;
    }
}

/// The estimator.
#[derive(Clone, Debug)]
pub struct Estimator {
    config: Config,
    home: Home,
    x: Nominal,
    p: Cov,
    status: Status,
    time_us: u64,
    in_air: bool,
    // IMU down-sampling: the increments gathered since the last prediction.
    delta_angle: nalgebra::Vector3<f64>,
    delta_vel: nalgebra::Vector3<f64>,
    delta_t: f64,
    last_gyro: Vector3<f64>,
    /// An accelerometer sample since the last prediction saturated.
    clipped: bool,
    // Alignment.
    accel_sum: Vector3<f64>,
    accel_count: u32,
    last_mag: Option<MagSample>,
    last_baro_hgt: Option<f64>,
    // Source bookkeeping, µs.
    last_imu_us: u64,
    last_gps_us: Option<u64>,
    last_baro_us: Option<u64>,
    last_mag_us: Option<u64>,
    gps_good_since_us: Option<u64>,
    last_hor_fuse_us: u64,
    last_hgt_fuse_us: u64,
    gps_pos_rejected_since_us: Option<u64>,
    mag_rejected_since_us: Option<u64>,
    baro_bias: HeightBias,
    gps_hgt_bias: HeightBias,
    fake_pos: nalgebra::Vector2<f64>,
}

impl Estimator {
    /// An estimator configured by `params` (EKF2_*), whose local frame is centred on `home`.
    /// It starts once it has levelled itself on the accelerometer.
    pub fn new(params: &ParamSet, home: Home) -> Estimator {
        Estimator {
            config: Config::from_params(params),
            home,
            x: Nominal {
                q: UnitQuaternion::identity(),
                v: Vector3::zeros(),
                p: Vector3::zeros(),
                gyro_bias: Vector3::zeros(),
                accel_bias: Vector3::zeros(),
            },
            p: Cov::zeros(),
            status: Status::default(),
            time_us: 0,
            in_air: false,
            delta_angle: Vector3::zeros(),
            delta_vel: Vector3::zeros(),
            delta_t: 0.0,
            last_gyro: Vector3::zeros(),
            clipped: false,
            accel_sum: Vector3::zeros(),
            accel_count: 0,
            last_mag: None,
            last_baro_hgt: None,
            last_imu_us: 0,
            last_gps_us: None,
            last_baro_us: None,
            last_mag_us: None,
            gps_good_since_us: None,
            last_hor_fuse_us: 0,
            last_hgt_fuse_us: 0,
            gps_pos_rejected_since_us: None,
            mag_rejected_since_us: None,
            baro_bias: HeightBias::default(),
            gps_hgt_bias: HeightBias::default(),
            fake_pos: nalgebra::Vector2::zeros(),
        }
    }

    /// Starts the filter warm at `at` (a vehicle that starts in the air: a scenario's or a
    /// program's hover start), as if it had flown there a long while with every source fused:
    /// aligned, GPS checks passed and GPS fused, the sensors' biases learnt, the variances at
    /// their converged size.
    pub fn start_at(&mut self, time_us: u64, at: &Estimate) {
        self.x = Nominal {
            q: at.attitude,
            v: at.vel_ned,
            p: at.pos_ned,
            gyro_bias: at.gyro_bias,
            accel_bias: at.accel_bias,
        };
        let c = self.config;
        let mut p = Cov::zeros();
        for k in 0..3 {
            p[(ATT + k, ATT + k)] = WARM_ATT_SD_RAD * WARM_ATT_SD_RAD;
            p[(VEL + k, VEL + k)] = c.gps_vel_noise * c.gps_vel_noise;
            p[(POS + k, POS + k)] = c.gps_pos_noise * c.gps_pos_noise;
            p[(GYRO_BIAS + k, GYRO_BIAS + k)] = WARM_GYRO_BIAS_SD * WARM_GYRO_BIAS_SD;
            p[(filter::ACCEL_BIAS + k, filter::ACCEL_BIAS + k)] =
                WARM_ACCEL_BIAS_SD * WARM_ACCEL_BIAS_SD;
        }
        self.p = p;
        self.time_us = time_us;
        self.last_imu_us = time_us;
        self.last_hor_fuse_us = time_us;
        self.last_hgt_fuse_us = time_us;
        self.gps_good_since_us = Some(time_us.saturating_sub(c.req_gps_h_us));
        self.status.initialised = true;
        self.status.tilt_aligned = true;
        self.status.yaw_aligned = true;
        self.status.gps_checks_passed = true;
        self.status.gps_fused = true;
        self.in_air = true;
    }

    /// Forgets the learnt gyro bias, its uncertainty back to EKF2_GBIAS_INIT, as EKF2 does
    /// (`resetGyroBias`) when the gyro's calibration changes: the bias the new offsets take
    /// off the samples would otherwise be taken off twice.
    pub fn reset_gyro_bias(&mut self) {
        self.x.gyro_bias = Vector3::zeros();
        let var = self.config.gyro_bias_init * self.config.gyro_bias_init;
        filter::reset_block(&mut self.p, GYRO_BIAS, 3, var);
    }

    /// Tells the estimator whether the vehicle is flying (the land detector's verdict): it
    /// chooses the fake position's noise, as in EKF2.
    pub fn set_in_air(&mut self, in_air: bool) {
        self.in_air = in_air;
    }

    /// The estimate now.
    pub fn estimate(&self) -> Estimate {
        Estimate {
            time_us: self.time_us,
            attitude: self.x.q,
            vel_ned: self.x.v,
            pos_ned: self.x.p,
            omega_frd: self.last_gyro - self.x.gyro_bias,
            gyro_bias: self.x.gyro_bias,
            accel_bias: self.x.accel_bias,
        }
    }

    /// The estimator's status.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The variance of the heading (the world-z attitude error), rad².
    pub fn yaw_variance(&self) -> f64 {
        self.p[(ATT + 2, ATT + 2)]
    }

    /// Takes one step's samples: the IMU predicts, then GPS, baro and mag are fused.
    #[inline]
    pub fn update(&mut self, samples: &Samples) {
        if let Some(imu) = &samples.imu {
            self.imu(imu);
        }
        if !self.status.initialised {
            self.remember_for_alignment(samples);
            return;
        }
        if let Some(gps) = &samples.gps {
            self.gps(gps);
        }
        if let Some(baro) = &samples.baro {
            self.baro(baro);
        }
        if let Some(mag) = &samples.mag {
            self.mag(mag);
        }
        if samples.imu.is_some() {
            self.supervise();
        }
    }

    fn remember_for_alignment(&mut self, samples: &Samples) {
        if let Some(m) = samples.mag {
            self.last_mag = Some(m);
        }
        if let Some(b) = samples.baro {
            self.last_baro_hgt = Some(self.baro_height(&b));
            self.last_baro_us = Some(b.time_us);
        }
    }

    /// One IMU sample: gathered into the increments, and a prediction when they span the
    /// prediction interval (EKF2's down-sampler: at least the target less half a sample).
    fn imu(&mut self, imu: &ImuSample) {
        let (Some(gyro), Some(accel)) = (imu.gyro_rad_s, imu.accel_m_s2) else {
            self.status.imu_ok = false;
            return;
        };
        self.status.imu_ok = true;
        self.last_imu_us = imu.time_us;
        self.clipped |= imu.accel_clipped;
        self.last_gyro = gyro;
        if !self.status.initialised {
            self.accel_sum += accel;
            self.accel_count += 1;
            if self.accel_count >= ALIGN_SAMPLES {
                self.initialise(imu.time_us);
            }
            return;
        }
        let dt = imu.dt_s;
        let dtheta = gyro * dt;
        // The velocity increment in the body frame of the interval's start: the sample's
        // specific force rotated back by the angle turned since (to first order), half of
        // this sample's own turn included.
        let turned = self.delta_angle + 0.5 * dtheta;
        self.delta_vel += accel * dt + turned.cross(&(accel * dt));
        self.delta_angle += dtheta;
        self.delta_t += dt;
        if self.delta_t >= self.config.predict_dt_s - 0.5 * dt {
            self.predict(imu.time_us);
        }
    }

    fn predict(&mut self, now_us: u64) {
        let dt = self.delta_t;
        let dtheta = self.delta_angle - self.x.gyro_bias * dt;
        let dvel = self.delta_vel - self.x.accel_bias * dt;
        let r = *self.x.q.to_rotation_matrix().matrix();
        let dv_world = filter::predict_state(&mut self.x, &dtheta, &dvel, dt, self.config.gravity);
        filter::predict_covariance(&mut self.p, &r, &dv_world, dt, &self.config.process);
        if std::mem::take(&mut self.clipped) {
            // The accelerometer saturated: the velocity change it missed is unknown, so the
            // velocity is let go to be caught by the next GPS fix rather than gated out
            // (EKF2 likewise inflates its process noise on clipping).
            for k in 0..3 {
                self.p[(VEL + k, VEL + k)] += CLIP_VEL_SD * CLIP_VEL_SD;
            }
            self.status.accel_clipped_count += 1;
        }
        self.delta_angle = Vector3::zeros();
        self.delta_vel = Vector3::zeros();
        self.delta_t = 0.0;
        self.time_us = now_us;
    }

    /// Starts the filter: tilt from the mean specific force, heading from the magnetometer
    /// (north without one), height from the barometer, the variances EKF2 starts with.
    fn initialise(&mut self, now_us: u64) {
        let f = self.accel_sum / f64::from(self.accel_count);
        // At rest the specific force is −g in the body: roll and pitch follow.
        let roll = (-f.y).atan2(-f.z);
        let pitch = f.x.atan2((f.y * f.y + f.z * f.z).sqrt());
        let level = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        let yaw = self
            .last_mag
            .map(|m| self.mag_heading_of(&level, &m.field_gauss));
        self.x.q = UnitQuaternion::from_euler_angles(roll, pitch, yaw.unwrap_or(0.0));
        self.x.p = Vector3::new(0.0, 0.0, -self.last_baro_hgt.unwrap_or(0.0));
        let c = &self.config;
        let mut p = Cov::zeros();
        for k in 0..3 {
            p[(ATT + k, ATT + k)] = c.angerr_init * c.angerr_init;
            p[(VEL + k, VEL + k)] = c.gps_vel_noise * c.gps_vel_noise;
            p[(POS + k, POS + k)] = c.gps_pos_noise * c.gps_pos_noise;
            p[(GYRO_BIAS + k, GYRO_BIAS + k)] = c.gyro_bias_init * c.gyro_bias_init;
            p[(filter::ACCEL_BIAS + k, filter::ACCEL_BIAS + k)] =
                c.accel_bias_init * c.accel_bias_init;
        }
        p[(POS + 2, POS + 2)] = c.baro_noise * c.baro_noise;
        self.p = p;
        self.status.initialised = true;
        self.status.yaw_aligned = yaw.is_some();
        self.time_us = now_us;
        self.last_hor_fuse_us = now_us;
        self.last_hgt_fuse_us = now_us;
        self.fake_pos = nalgebra::Vector2::zeros();
    }

    /// The heading that makes `field_body` point along the declination, given the tilt of
    /// `attitude` (its own heading ignored).
    fn mag_heading_of(&self, attitude: &UnitQuaternion<f64>, field_body: &Vector3<f64>) -> f64 {
        let (roll, pitch, _) = attitude.euler_angles();
        let level = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        let m = level.transform_vector(field_body);
        wrap_pi(self.config.mag_decl_rad - m.y.atan2(m.x))
    }

    /// Height above home a baro sample gives (before its bias), m.
    fn baro_height(&self, b: &BaroSample) -> f64 {
        isa_altitude_m(b.pressure_pa) - self.home.alt_amsl_m
    }

    /// Fuses a direct observation of error state `k`: `measured` against `predicted` with
    /// variance `r`, gated at `gate`; returns the test, and whether it was fused.
    fn observe(
        &mut self,
        k: usize,
        measured: f64,
        predicted: f64,
        r: f64,
        gate: f64,
    ) -> (filter::Test, bool) {
        let t = filter::test_direct(&self.p, k, measured - predicted, r, gate);
        if t.ratio > 1.0 {
            return (t, false);
        }
        let dx = filter::fuse_direct(&mut self.p, k, t.innovation, r);
        filter::inject(&mut self.x, &dx);
        (t, true)
    }

    /// Whether a GPS sample passes EKF2's quality checks (EKF2_REQ_*).
    fn gps_quality_ok(&self, g: &GpsSample) -> bool {
        let c = &self.config;
        g.fix_type == FixType::Fix3D
            && i32::from(g.satellites_used) >= c.req_nsats
            && g.eph_m <= c.req_eph
            && g.epv_m <= c.req_epv
            && g.speed_accuracy_m_s <= c.req_sacc
    }

    fn gps(&mut self, g: &GpsSample) {
        let now = self.time_us;
        self.last_gps_us = Some(now);
        if self.gps_quality_ok(g) {
            let since = *self.gps_good_since_us.get_or_insert(now);
            self.status.gps_checks_passed |= now.saturating_sub(since) >= self.config.req_gps_h_us;
        } else {
            self.gps_good_since_us = None;
            self.status.gps_checks_passed = false;
        }
        let c = self.config;
        let ned = self.home.to_ned(g.lat_deg, g.lon_deg, g.alt_amsl_m);
        // The fix describes an instant EKF2_GPS_DELAY before its stamp; carry it forward to the
        // filter's time on the estimated velocity.
        let valid_us = g.time_us.saturating_sub(c.gps_delay_us);
        let lag_s = now.saturating_sub(valid_us) as f64 * 1e-6;
        let vel = g.vel_ned;
        let pos = ned + self.x.v * lag_s;
        let r_pos_h = c.gps_pos_noise.max(g.eph_m).powi(2);
        let r_pos_v = (1.5 * c.gps_pos_noise).max(g.epv_m).powi(2);
        let r_vel = c.gps_vel_noise.max(g.speed_accuracy_m_s).powi(2);
        let usable =
            self.status.gps_checks_passed && self.status.tilt_aligned && self.status.yaw_aligned;
        if !usable {
            self.status.gps_fused = false;
            self.status.gps_hgt_fused = false;
            return;
        }
        if !self.status.gps_fused {
            // Starting (or restarting) GPS fusion: position and velocity reset to the fix.
            self.reset_horizontal_to(&pos, &vel, r_pos_h, r_vel);
            self.status.gps_fused = true;
            self.gps_pos_rejected_since_us = None;
            if self.gps_height_enabled() {
                self.gps_hgt_bias = HeightBias::default();
                if self.config.height_ref == HeightSource::Gps || self.status.height_ref.is_none() {
                    self.reset_height(-pos.z, r_pos_v);
                }
            }
            return;
        }
        // Velocity, then horizontal position, each axis in turn; a gate failed on any axis
        // rejects the lot, as EKF2 does.
        let mut ratios = [0.0; 3];
        if c.gps_ctrl & GPS_CTRL_VEL != 0 {
            for (i, ratio) in ratios.iter_mut().enumerate() {
                let t = filter::test_direct(
                    &self.p,
                    VEL + i,
                    vel[i] - self.x.v[i],
                    r_vel,
                    c.gps_vel_gate,
                );
                *ratio = t.ratio;
                self.status.innovations.gps_vel[i] = -t.innovation;
            }
            self.status.test_ratios.vel = ratios.iter().cloned().fold(0.0, f64::max);
            if self.status.test_ratios.vel <= 1.0 {
                for i in 0..3 {
                    self.observe(VEL + i, vel[i], self.x.v[i], r_vel, f64::INFINITY);
                }
            }
        }
        if c.gps_ctrl & GPS_CTRL_POS != 0 {
            let mut worst: f64 = 0.0;
            for i in 0..2 {
                let t = filter::test_direct(
                    &self.p,
                    POS + i,
                    pos[i] - self.x.p[i],
                    r_pos_h,
                    c.gps_pos_gate,
                );
                worst = worst.max(t.ratio);
                self.status.innovations.gps_pos[i] = -t.innovation;
            }
            self.status.test_ratios.pos_horiz = worst;
            if worst <= 1.0 {
                for i in 0..2 {
                    self.observe(POS + i, pos[i], self.x.p[i], r_pos_h, f64::INFINITY);
                }
                self.last_hor_fuse_us = now;
                self.gps_pos_rejected_since_us = None;
            } else {
                let since = *self.gps_pos_rejected_since_us.get_or_insert(now);
                // Rejected for too long: EKF2 trusts the GPS over itself and resets to it.
                if now.saturating_sub(since) >= c.noaid_timeout_us {
                    self.reset_horizontal_to(&pos, &vel, r_pos_h, r_vel);
                    self.gps_pos_rejected_since_us = None;
                }
            }
        }
        if self.gps_height_enabled() {
            self.fuse_height(HeightSource::Gps, -pos.z, r_pos_v, now);
        }
    }

    fn gps_height_enabled(&self) -> bool {
        self.config.gps_ctrl & GPS_CTRL_HGT != 0
    }

    fn baro(&mut self, b: &BaroSample) {
        let now = self.time_us;
        if !self.config.baro_ctrl {
            return;
        }
        self.last_baro_us = Some(now);
        let h = self.baro_height(b);
        let r = self.config.baro_noise * self.config.baro_noise;
        self.fuse_height(HeightSource::Baro, h, r, now);
    }

    /// Fuses height `h` (m above home) from `source` with variance `r`: the reference as it
    /// is, a secondary source less the bias it is tracked to have.
    fn fuse_height(&mut self, source: HeightSource, h: f64, r: f64, now: u64) {
        let reference = self.status.height_ref;
        let bias = match source {
            HeightSource::Baro => &mut self.baro_bias,
            HeightSource::Gps => &mut self.gps_hgt_bias,
        };
        let is_ref = reference == Some(source);
        if !is_ref {
            bias.track(h - (-self.x.p.z), r, now);
        }
        let b = bias.bias;
        let measured = h - b;
        let gate = self.config.baro_gate;
        if now.saturating_sub(self.last_hgt_fuse_us) >= self.config.noaid_timeout_us && is_ref {
            // No height fused for too long: reset to the reference.
            self.reset_height(measured, r);
        }
        // −p_z is the height: observe p_z against −(h − b).
        let (t, fused) = self.observe(POS + 2, -measured, self.x.p.z, r, gate);
        match source {
            HeightSource::Baro => {
                self.status.innovations.baro_hgt = -t.innovation;
                self.status.baro_hgt_fused = fused;
            }
            HeightSource::Gps => self.status.gps_hgt_fused = fused,
        }
        if is_ref {
            self.status.test_ratios.pos_vert = t.ratio;
            if fused {
                self.last_hgt_fuse_us = now;
            }
        }
    }

    fn mag(&mut self, m: &MagSample) {
        let now = self.time_us;
        self.last_mag_us = Some(now);
        let heading = self.mag_heading_of(&self.x.q, &m.field_gauss);
        if !self.status.yaw_aligned {
            self.reset_yaw(heading);
            self.status.yaw_aligned = true;
            return;
        }
        let c = self.config;
        // The heading error is a rotation about the world's z axis: the world-z attitude error.
        let (_, _, yaw) = self.x.q.euler_angles();
        let y = wrap_pi(heading - yaw);
        let r = c.head_noise * c.head_noise;
        let t = filter::test_direct(&self.p, ATT + 2, y, r, c.hdg_gate);
        self.status.test_ratios.mag = t.ratio;
        self.status.innovations.heading = -y;
        if t.ratio <= 1.0 {
            let dx = filter::fuse_direct(&mut self.p, ATT + 2, y, r);
            filter::inject(&mut self.x, &dx);
            self.status.mag_hdg_fused = true;
            self.mag_rejected_since_us = None;
        } else {
            self.status.mag_hdg_fused = false;
            let since = *self.mag_rejected_since_us.get_or_insert(now);
            if now.saturating_sub(since) >= c.noaid_timeout_us {
                self.reset_yaw(heading);
                self.mag_rejected_since_us = None;
            }
        }
    }

    /// Once per IMU sample: timeouts, the height reference, the fake position, accuracies.
    fn supervise(&mut self) {
        let now = self.time_us;
        let fresh = |t: Option<u64>| t.is_some_and(|t| now.saturating_sub(t) < DATA_TIMEOUT_US);
        if !fresh(self.last_gps_us) {
            self.status.gps_fused = false;
            self.status.gps_hgt_fused = false;
        }
        if !fresh(self.last_baro_us) {
            self.status.baro_hgt_fused = false;
        }
        if !fresh(self.last_mag_us) {
            self.status.mag_hdg_fused = false;
        }
        // The height reference: the configured source when it is there, else the other.
        let baro_ok = self.config.baro_ctrl && fresh(self.last_baro_us);
        let gps_ok = self.status.gps_fused && self.gps_height_enabled();
        let wanted = match self.config.height_ref {
            HeightSource::Baro if baro_ok => Some(HeightSource::Baro),
            HeightSource::Gps if gps_ok => Some(HeightSource::Gps),
            _ if baro_ok => Some(HeightSource::Baro),
            _ if gps_ok => Some(HeightSource::Gps),
            _ => None,
        };
        if wanted != self.status.height_ref {
            // The source that stops being the reference tracks its bias afresh.
            match self.status.height_ref {
                Some(HeightSource::Baro) => self.baro_bias.started = false,
                Some(HeightSource::Gps) => self.gps_hgt_bias.started = false,
                None => {}
            }
        }
        self.status.height_ref = wanted;
        // No horizontal aiding for EKF2_NOAID_TOUT: hold a fake position, as EKF2 does, so
        // that velocity and tilt stay bounded.
        let aided = self.status.gps_fused;
        self.status.dead_reckoning = !aided && self.status.tilt_aligned;
        let unaided_for = now.saturating_sub(self.last_hor_fuse_us);
        if !aided && (unaided_for >= self.config.noaid_timeout_us || !self.status.tilt_aligned) {
            if !self.status.fake_pos_fused {
                self.fake_pos = self.x.p.xy();
            }
            self.status.fake_pos_fused = true;
            self.fuse_fake_position();
        } else {
            self.status.fake_pos_fused = false;
        }
        let tilt_var = self.p[(ATT, ATT)] + self.p[(ATT + 1, ATT + 1)];
        self.status.tilt_aligned |= tilt_var < TILT_ALIGNED_VAR;
        self.status.pos_horiz_accuracy_m = (self.p[(POS, POS)] + self.p[(POS + 1, POS + 1)]).sqrt();
        self.status.pos_vert_accuracy_m = self.p[(POS + 2, POS + 2)].sqrt();
        self.status.vel_horiz_accuracy_m_s =
            (self.p[(VEL, VEL)] + self.p[(VEL + 1, VEL + 1)]).sqrt();
    }

    fn fuse_fake_position(&mut self) {
        // Only at the prediction rate: the fake fix is a constraint, not a sensor.
        if self.delta_t != 0.0 {
            return;
        }
        let noise = if self.in_air {
            self.config.noaid_noise
        } else {
            FAKE_POS_NOISE_GROUND_M
        };
        let r = noise * noise;
        for i in 0..2 {
            let fake = self.fake_pos[i];
            self.observe(POS + i, fake, self.x.p[i], r, f64::INFINITY);
        }
    }

    fn reset_horizontal_to(
        &mut self,
        pos: &Vector3<f64>,
        vel: &Vector3<f64>,
        pos_var: f64,
        vel_var: f64,
    ) {
        self.x.p.x = pos.x;
        self.x.p.y = pos.y;
        self.x.v = *vel;
        filter::reset_block(&mut self.p, POS, 2, pos_var);
        filter::reset_block(&mut self.p, VEL, 3, vel_var);
        self.status.resets.pos_horiz += 1;
        self.status.resets.vel += 1;
        self.last_hor_fuse_us = self.time_us;
    }

    fn reset_height(&mut self, h: f64, var: f64) {
        self.x.p.z = -h;
        filter::reset_block(&mut self.p, POS + 2, 1, var);
        self.status.resets.pos_vert += 1;
        self.last_hgt_fuse_us = self.time_us;
    }

    fn reset_yaw(&mut self, yaw: f64) {
        let (roll, pitch, _) = self.x.q.euler_angles();
        self.x.q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        let var = self.config.head_noise * self.config.head_noise;
        filter::reset_block(&mut self.p, ATT + 2, 1, var);
        self.status.resets.yaw += 1;
    }
}

/// EKF2_GPS_CTRL's bits: horizontal position, altitude, 3D velocity.
const GPS_CTRL_POS: i32 = 1;
const GPS_CTRL_HGT: i32 = 2;
const GPS_CTRL_VEL: i32 = 4;

/// `a` wrapped into [−π, π).
fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

#[cfg(test)]
mod tests;
