//! What the flight controller knows of its vehicle: the sensors sampling the plant and the
//! estimator fusing their samples, and the state the two make, which the controller, and
//! everything above the flight loop, flies on in place of the truth.

use crate::estimator::{Estimate, Estimator};
use crate::model::{EulerAngles, PlantState};
use crate::params::ParamSet;
use crate::sensors::{Home, Samples, Sensors, Truth};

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
}
