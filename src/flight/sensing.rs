//! What the flight controller knows of its vehicle: the sensors sampling the plant and the
//! estimator fusing their samples, and the state the two make, which the controller, and
//! everything above the flight loop, flies on in place of the truth.

use crate::estimator::{Estimate, Estimator};
use crate::model::{EulerAngles, PlantState};
use crate::params::ParamSet;
use crate::sensors::{Home, ImuSample, Samples, Sensors, Truth};
use nalgebra::Vector3;

/// The sensors, the estimator and the state they give.
#[derive(Clone, Debug)]
pub struct Sensing {
    /// The simulated sensors.
    pub sensors: Sensors,
    /// The estimator.
    pub estimator: Estimator,
    /// What the sensors gave in the last step.
    samples: Samples,
    /// The latest of each sensor's samples, whenever it came (for the telemetry, whose rates
    /// are not the sensors').
    latest: Samples,
    /// The plant's state with the estimate in place of the truth's position, velocity,
    /// attitude and body rates.
    known: PlantState,
    /// The IMU's vibration metrics, as PX4's VIBRATION reports them.
    vibration: Vibration,
}

/// The IMU's vibration metrics, as PX4's vehicle_imu computes them at every IMU sample and
/// its VIBRATION stream reports them: low-passed (0.99 / 0.01 per sample) lengths of the
/// change of the gyro and accelerometer readings between samples, and of the cross product
/// of successive delta angles (coning).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vibration {
    /// Gyro delta-angle coning metric, rad² (VIBRATION.vibration_x).
    pub coning: f64,
    /// Gyro high-frequency vibration, rad/s (VIBRATION.vibration_y).
    pub gyro: f64,
    /// Accelerometer high-frequency vibration, m/s² (VIBRATION.vibration_z).
    pub accel: f64,
    prev_gyro: Option<Vector3<f64>>,
    prev_accel: Option<Vector3<f64>>,
}

impl Vibration {
    /// The weight of each new sample in the metrics (PX4's 0.01).
    const GAIN: f64 = 0.01;

    /// Takes one IMU sample.
    #[inline]
    fn update(&mut self, s: &ImuSample) {
        let k = Self::GAIN;
        if let Some(w) = s.gyro_rad_s {
            if let Some(prev) = self.prev_gyro {
                self.gyro = (1.0 - k) * self.gyro + k * (w - prev).norm();
                let coning = (w * s.dt_s).cross(&(prev * s.dt_s)).norm();
                self.coning = (1.0 - k) * self.coning + k * coning;
            }
            self.prev_gyro = Some(w);
        }
        if let Some(a) = s.accel_m_s2 {
            if let Some(prev) = self.prev_accel {
                self.accel = (1.0 - k) * self.accel + k * (a - prev).norm();
            }
            self.prev_accel = Some(a);
        }
    }
}

impl Sensing {
    /// The sensors and estimator `params` describe, for a vehicle whose local frame is centred
    /// on `home`, starting from the plant's state `truth`. A vehicle at rest on the ground
    /// starts its estimator cold: it must level itself and wait for its GPS checks, as on a
    /// real vehicle. One that starts in the air (a scenario's or a program's hover start)
    /// starts it warm, at the true state with the sensors' biases learnt, as after a long
    /// flight.
    pub fn new(params: &ParamSet, home: Home, truth: &PlantState) -> Sensing {
        let mut estimator = Estimator::new(params, home);
        let sensors = Sensors::new(params, home);
        let t = Truth::from(truth);
        if !truth.on_ground {
            let at = Estimate {
                time_us: t.time_us(),
                attitude: t.attitude,
                vel_ned: t.vel_ned,
                pos_ned: t.pos_ned,
                omega_frd: t.omega_frd,
                gyro_bias: sensors.imu.gyro_bias(),
                accel_bias: sensors.imu.accel_bias(),
            };
            estimator.start_at(t.time_us(), &at);
        }
        let mut sensing = Sensing {
            sensors,
            estimator,
            samples: Samples::default(),
            latest: Samples::default(),
            known: *truth,
            vibration: Vibration::default(),
        };
        sensing.sense(truth);
        sensing
    }

    /// Samples the plant at its present state, fuses what came and refreshes the known
    /// state.
    #[inline]
    pub fn sense(&mut self, truth: &PlantState) {
        let samples = self.sensors.step(&Truth::from(truth));
        // The land detector's verdict, from the plant's ground contact.
        self.estimator.set_in_air(!crate::flight::down(truth));
        self.estimator.update(&samples);
        self.samples = samples;
        macro_rules! keep {
            ($($s:ident),*) => {$(
                if samples.$s.is_some() {
                    self.latest.$s = samples.$s;
                }
            )*};
        }
        keep!(imu, baro, mag, gps);
        if let Some(imu) = &samples.imu {
            self.vibration.update(imu);
        }
        let e = self.estimator.estimate();
        let mut known = *truth;
        known.pos_ned = e.pos_ned;
        known.vel_ned = e.vel_ned;
        known.attitude = e.attitude;
        known.angles = EulerAngles::of(&e.attitude);
        known.omega_frd = e.omega_frd;
        self.known = known;
    }

    /// The state the vehicle flies on.
    #[inline]
    pub fn known(&self) -> &PlantState {
        &self.known
    }

    /// What the sensors gave in the last step.
    pub fn samples(&self) -> &Samples {
        &self.samples
    }

    /// Each sensor's latest sample (`None` for one that has given none yet).
    pub fn latest(&self) -> &Samples {
        &self.latest
    }

    /// The IMU's vibration metrics.
    pub fn vibration(&self) -> &Vibration {
        &self.vibration
    }
}
