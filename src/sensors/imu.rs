//! The IMU: a rate gyro and an accelerometer at the shell centre, sampled together.
//!
//! Each axis reads truth + turn-on bias + bias + white noise, as PX4 SITL's Gazebo IMU plugin
//! (gazebo_imu_plugin) models it: white noise of density N (σ = N/√dt per sample), a bias that
//! is a first-order Gauss–Markov process driven by the random walk K with correlation time τ
//! (a pure random walk when τ = 0), and a constant turn-on bias drawn once. The defaults are
//! the figures of PX4 SITL's Gazebo iris (iris.sdf); the rate is PX4 SITL's 250 Hz (SIH steps
//! its IMU every 4 ms, and PX4's Gazebo worlds step, and sample the IMU, every 4 ms).

use super::noise::{GaussMarkov, Noise, stream};
use super::{Failure, Schedule, Truth, Unit, Unsupported, off_or_stuck};
use crate::params::ParamSet;
use nalgebra::Vector3;

/// One IMU sample; a channel that is off gives `None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Time of the sample, µs of simulation time.
    pub time_us: u64,
    /// The interval this sample stands for (the IMU's period), s.
    pub dt_s: f64,
    /// Body rates, FRD, rad/s.
    pub gyro_rad_s: Option<Vector3<f64>>,
    /// Specific force, FRD, m/s².
    pub accel_m_s2: Option<Vector3<f64>>,
    /// The accelerometer read its full range on some axis (SIM_ACC_RANGE): what it gave
    /// is less than what the body felt, as at an impact.
    pub accel_clipped: bool,
}

/// The figures of one inertial channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChannelSpec {
    /// White noise density, unit/√Hz.
    pub noise_density: f64,
    /// Bias random walk, unit·√Hz (unit/s/√Hz).
    pub random_walk: f64,
    /// Bias correlation time, s (0: a pure random walk).
    pub bias_tau_s: f64,
    /// Full-scale range, ± unit per axis: a reading beyond it saturates.
    pub range: f64,
    /// Standard deviation of the turn-on bias, unit.
    pub turn_on_std: f64,
}

/// One inertial channel (gyro or accelerometer), three axes.
#[derive(Clone, Debug)]
struct Channel {
    unit: Unit,
    noise: Noise,
    white_std: f64,
    bias_process: Option<GaussMarkov>,
    random_walk_step: f64,
    turn_on_bias: Vector3<f64>,
    bias: Vector3<f64>,
    failure: Failure,
    last: Vector3<f64>,
    range: f64,
    /// The last reading saturated on some axis.
    clipped: bool,
}

impl Channel {
    fn new(unit: Unit, spec: ChannelSpec, dt_s: f64, seed: u64, stream: u64) -> Channel {
        let mut noise = Noise::new(seed, stream);
        let turn_on_bias = noise.gauss3(spec.turn_on_std);
        let bias_process = (spec.bias_tau_s > 0.0).then(|| {
            GaussMarkov::new(
                spec.random_walk * (spec.bias_tau_s / 2.0).sqrt(),
                spec.bias_tau_s,
                dt_s,
            )
        });
        Channel {
            unit,
            noise,
            white_std: spec.noise_density / dt_s.sqrt(),
            bias_process,
            random_walk_step: spec.random_walk * dt_s.sqrt(),
            turn_on_bias,
            bias: Vector3::zeros(),
            failure: Failure::Ok,
            last: Vector3::zeros(),
            range: spec.range,
            clipped: false,
        }
    }

    /// What the channel reads for `truth`; the noise advances whatever the failure, so that
    /// a failure and its end do not shift the sequence.
    #[inline]
    fn sample(&mut self, truth: Vector3<f64>) -> Option<Vector3<f64>> {
        for i in 0..3 {
            self.bias[i] = match &self.bias_process {
                Some(p) => p.next(self.bias[i], &mut self.noise),
                None => self.bias[i] + self.random_walk_step * self.noise.gauss(),
            };
        }
        let white = self.noise.gauss3(self.white_std);
        let raw = truth + self.turn_on_bias + self.bias + white;
        let reading = raw.map(|v| v.clamp(-self.range, self.range));
        self.clipped = raw != reading;
        match self.failure {
            Failure::Off => None,
            Failure::Stuck => Some(self.last),
            _ => {
                self.last = reading;
                Some(reading)
            }
        }
    }

    fn set_failure(&mut self, failure: Failure) -> Result<(), Unsupported> {
        self.failure = off_or_stuck(self.unit, failure)?;
        Ok(())
    }

    /// The channel's total bias now (turn-on plus the wandering part).
    fn total_bias(&self) -> Vector3<f64> {
        self.turn_on_bias + self.bias
    }
}

/// The simulated IMU.
#[derive(Clone, Debug)]
pub struct Imu {
    schedule: Schedule,
    gravity_mps2: f64,
    gyro: Channel,
    accel: Channel,
}

impl Imu {
    /// The IMU `params` describe (SIM_IMU_RATE, SIM_GYR_*, SIM_ACC_*), seeded by `seed`.
    pub fn new(params: &ParamSet, seed: u64) -> Imu {
        let schedule = Schedule::at_rate(params.sim_imu_rate);
        let dt = schedule.period_s();
        let gyro = ChannelSpec {
            noise_density: params.sim_gyr_noise,
            random_walk: params.sim_gyr_rw,
            bias_tau_s: params.sim_gyr_bias_tc,
            turn_on_std: params.sim_gyr_bias_on,
            range: params.sim_gyr_range,
        };
        let accel = ChannelSpec {
            noise_density: params.sim_acc_noise,
            random_walk: params.sim_acc_rw,
            bias_tau_s: params.sim_acc_bias_tc,
            turn_on_std: params.sim_acc_bias_on,
            range: params.sim_acc_range,
        };
        Imu {
            schedule,
            gravity_mps2: params.gravity,
            gyro: Channel::new(Unit::Gyro, gyro, dt, seed, stream::GYRO),
            accel: Channel::new(Unit::Accel, accel, dt, seed, stream::ACCEL),
        }
    }

    /// The IMU's sampling interval, s.
    pub fn period_s(&self) -> f64 {
        self.schedule.period_s()
    }

    /// A sample if one is due at `now_us` (none while both channels are off).
    #[inline]
    pub fn step(&mut self, truth: &Truth, now_us: u64) -> Option<ImuSample> {
        if !self.schedule.due(now_us) {
            return None;
        }
        let gyro = self.gyro.sample(truth.omega_frd);
        let accel = self
            .accel
            .sample(truth.specific_force_frd(self.gravity_mps2));
        (gyro.is_some() || accel.is_some()).then_some(ImuSample {
            time_us: now_us,
            dt_s: self.schedule.period_s(),
            gyro_rad_s: gyro,
            accel_m_s2: accel,
            accel_clipped: accel.is_some() && self.accel.clipped,
        })
    }

    /// Fails the gyro (OFF, STUCK; OK restores).
    pub fn set_gyro_failure(&mut self, failure: Failure) -> Result<(), Unsupported> {
        self.gyro.set_failure(failure)
    }

    /// Fails the accelerometer (OFF, STUCK; OK restores).
    pub fn set_accel_failure(&mut self, failure: Failure) -> Result<(), Unsupported> {
        self.accel.set_failure(failure)
    }

    /// The gyro's failure in force.
    pub fn gyro_failure(&self) -> Failure {
        self.gyro.failure
    }

    /// The accelerometer's failure in force.
    pub fn accel_failure(&self) -> Failure {
        self.accel.failure
    }

    /// The gyro's true bias now, rad/s (for tests and ground truth).
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.gyro.total_bias()
    }

    /// The accelerometer's true bias now, m/s² (for tests and ground truth).
    pub fn accel_bias(&self) -> Vector3<f64> {
        self.accel.total_bias()
    }
}
