//! What the flight controller knows of its vehicle: the sensors sampling the plant and the
//! estimator fusing their samples, and the state the two make, which the controller, and
//! everything above the flight loop, flies on in place of the truth.
//!
//! Between the two sits the IMU's calibration ([`ImuCorrection`]): the gyro offsets
//! (CAL_GYRO0_*OFF) are taken off and the board rotation (SENS_BOARD_*_OFF) applied, as PX4's
//! sensors module corrects the raw `sensor_gyro` and `sensor_accel` into what the EKF gets.

use crate::estimator::{Estimate, Estimator};
use crate::model::{EulerAngles, PlantState};
use crate::params::ParamSet;
use crate::sensors::{Home, ImuSample, Samples, Sensors, Truth};
use nalgebra::{Rotation3, Vector3};

/// The IMU calibration in force: what turns a raw IMU sample into the one the estimator gets,
/// as PX4 corrects it: `board_rotation · (raw − offset)` for the gyro and
/// `board_rotation · raw` for the accelerometer (svquad's accelerometer has no calibration of
/// its own).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuCorrection {
    /// Gyro offsets, rad/s, sensor frame (CAL_GYRO0_XOFF, _YOFF, _ZOFF).
    pub gyro_offset: Vector3<f64>,
    /// The board rotation, sensor to body (SENS_BOARD_X_OFF, _Y_OFF, _Z_OFF, degrees, as
    /// roll, pitch and yaw).
    pub board: Rotation3<f64>,
}

impl ImuCorrection {
    /// The calibration `params` hold.
    pub fn from_params(params: &ParamSet) -> ImuCorrection {
        ImuCorrection {
            gyro_offset: Vector3::new(
                params.cal_gyro0_xoff,
                params.cal_gyro0_yoff,
                params.cal_gyro0_zoff,
            ),
            board: board_rotation(
                params.sens_board_x_off,
                params.sens_board_y_off,
                params.sens_board_z_off,
            ),
        }
    }

    /// No correction at all: the raw samples go through untouched, bit for bit.
    pub fn is_identity(&self) -> bool {
        self.gyro_offset == Vector3::zeros() && self.board == Rotation3::identity()
    }

    /// `raw`, corrected.
    pub fn apply(&self, raw: &ImuSample) -> ImuSample {
        ImuSample {
            gyro_rad_s: raw.gyro_rad_s.map(|g| self.board * (g - self.gyro_offset)),
            accel_m_s2: raw.accel_m_s2.map(|a| self.board * a),
            ..*raw
        }
    }
}

/// The board rotation SENS_BOARD_X_OFF, _Y_OFF and _Z_OFF (degrees) describe: roll, pitch and
/// yaw, as PX4 composes its board offset.
pub fn board_rotation(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Rotation3<f64> {
    if roll_deg == 0.0 && pitch_deg == 0.0 && yaw_deg == 0.0 {
        return Rotation3::identity();
    }
    Rotation3::from_euler_angles(
        roll_deg.to_radians(),
        pitch_deg.to_radians(),
        yaw_deg.to_radians(),
    )
}

/// The sensors, the estimator and the state they give.
#[derive(Clone, Debug)]
pub struct Sensing {
    /// The simulated sensors.
    pub sensors: Sensors,
    /// The estimator.
    pub estimator: Estimator,
    /// The IMU calibration applied to the samples before the estimator gets them.
    correction: ImuCorrection,
    /// The raw IMU sample of the last step, before the calibration (what a calibration
    /// averages, as PX4's calibrations read the raw `sensor_gyro`).
    raw_imu: Option<ImuSample>,
    /// What the sensors gave in the last step, calibrated.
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
            correction: ImuCorrection::from_params(params),
            raw_imu: None,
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
        let mut samples = self.sensors.step(&Truth::from(truth));
        self.raw_imu = samples.imu;
        if !self.correction.is_identity()
            && let Some(raw) = &samples.imu
        {
            samples.imu = Some(self.correction.apply(raw));
        }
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

    /// Takes `correction` as the IMU calibration from the next sample on.
    /// A new gyro offset resets the estimator's gyro bias, as EKF2 resets it on a new gyro
    /// calibration.
    pub fn set_correction(&mut self, correction: ImuCorrection) {
        if correction.gyro_offset != self.correction.gyro_offset {
            self.estimator.reset_gyro_bias();
        }
        self.correction = correction;
    }

    /// The IMU calibration in force.
    pub fn correction(&self) -> &ImuCorrection {
        &self.correction
    }

    /// The raw IMU sample of the last step, before the calibration; `None` when the IMU gave
    /// none.
    pub fn raw_imu(&self) -> Option<&ImuSample> {
        self.raw_imu.as_ref()
    }

    /// What the sensors gave in the last step, calibrated.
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
