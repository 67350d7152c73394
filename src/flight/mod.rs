//! The flight loop: the plant, the sensors and estimator, and the controller stepped together
//! at the fixed rate.
//!
//! Synchronous and deterministic: no sockets, no OS clock. Both the headless scenario runner
//! and the autopilot drive a [`FlightLoop`]. It flies on the truth until
//! [`FlightLoop::start_sensing`] gives it sensors and an estimator (EKF2_EN = 1); from then
//! on [`FlightLoop::state`] is the estimate and [`FlightLoop::truth`] the plant's state.
//!
//! Depends on: params, model, control, sensors, estimator.

mod sensing;

pub use sensing::{ImuCorrection, Sensing, Vibration, board_rotation};

use crate::control::{
    ControlOutput, Controller, ControllerConfig, Measured, PlateSetpoint, Setpoint, Vertical,
};
use crate::model::{Airframe, ModelOptions, Plant, PlantInput, PlantState, Variant};
use crate::params::ParamSet;
use crate::sensors::Home;

/// Altitude above which a vehicle that has left the ground counts as flying, m; an
/// altitude target above it asks a vehicle resting on the ground to take off.
pub const AIRBORNE_ALT_M: f64 = 0.3;

/// Whether `sp` asks a vehicle resting on the ground to leave it: an altitude target above
/// [`AIRBORNE_ALT_M`], a climb faster than 0.2 m/s, an upward acceleration above 0.5 m/s²
/// or a collective thrust above `hover_thrust_n`. Anything else leaves it idling there, as
/// an armed autopilot's vehicle does before its takeoff.
pub fn asks_to_leave_ground(sp: &Setpoint, hover_thrust_n: f64) -> bool {
    match sp.vertical {
        Vertical::Altitude { alt_m, .. } => alt_m > AIRBORNE_ALT_M,
        Vertical::ClimbRate(r) => r > 0.2,
        Vertical::Acceleration(a) => a > 0.5,
        Vertical::Collective(n) => n > hover_thrust_n,
    }
}

/// Height above the ground, m, below which a vehicle slower than [`SETTLED_SPEED_MPS`] and
/// not asked to climb counts as down. The altitude loop closes on a target at ground level
/// only from above, ever more slowly (an integral left from the climb holds it a millimetre
/// up for minutes), so, as an autopilot's land detector does, the motors are cut there and
/// the vehicle sets down from at most this high, at under 0.7 m/s.
pub const SETTLED_ALT_M: f64 = 0.02;
/// Speed, m/s, below which a vehicle within [`SETTLED_ALT_M`] of the ground counts as down.
pub const SETTLED_SPEED_MPS: f64 = 0.25;

/// Whether a vehicle in `state` rests on the ground or has settled just above it (within
/// [`SETTLED_ALT_M`], slower than [`SETTLED_SPEED_MPS`]).
pub fn down(state: &PlantState) -> bool {
    state.on_ground
        || (-state.pos_ned.z < SETTLED_ALT_M
            && state.vel_ned.norm_squared() < SETTLED_SPEED_MPS * SETTLED_SPEED_MPS)
}

/// A plant flown by the cascaded controller, one fixed step at a time.
#[derive(Clone, Debug)]
pub struct FlightLoop {
    /// The simulated vehicle body.
    pub plant: Plant,
    /// The flight controller.
    pub controller: Controller,
    last: ControlOutput,
    /// Motors that give no thrust whatever they are commanded (an injected failure).
    failed_motors: [bool; 4],
    /// The sensors and the estimator, when the vehicle flies on its estimate.
    sensing: Option<Box<Sensing>>,
}

impl FlightLoop {
    /// A vehicle on the ground at the origin, configured by `params`.
    pub fn new(params: &ParamSet) -> FlightLoop {
        let dt = 1.0 / f64::from(params.rate_hz);
        FlightLoop {
            plant: Plant::new(
                Airframe::from_params(params),
                ModelOptions::from_params(params),
                Variant::from_index(params.model),
                dt,
            ),
            controller: Controller::new(ControllerConfig::from_params(params)),
            last: ControlOutput::default(),
            failed_motors: [false; 4],
            sensing: None,
        }
    }

    /// From now on the vehicle flies on the estimate of the sensors and estimator `params`
    /// describe (its local frame centred on `home`), started where the plant is now. Call it
    /// after placing the plant.
    pub fn start_sensing(&mut self, params: &ParamSet, home: Home) {
        self.sensing = Some(Box::new(Sensing::new(params, home, self.plant.state())));
    }

    /// From now on the vehicle flies on the truth.
    pub fn stop_sensing(&mut self) {
        self.sensing = None;
    }

    /// The sensors and the estimator, when the vehicle flies on its estimate.
    pub fn sensing(&self) -> Option<&Sensing> {
        self.sensing.as_deref()
    }

    /// The same, to inject failures into.
    pub fn sensing_mut(&mut self) -> Option<&mut Sensing> {
        self.sensing.as_deref_mut()
    }

    /// Samples the sensors at the plant's new state and updates the estimate.
    #[inline]
    fn sense(&mut self) {
        if let Some(s) = &mut self.sensing {
            s.sense(self.plant.state());
        }
    }

    /// Applies changed parameters without disturbing the state (the step rate is kept).
    pub fn reconfigure(&mut self, params: &ParamSet) {
        // The IMU calibration takes effect at once, as PX4's sensors module applies it.
        if let Some(s) = &mut self.sensing {
            s.set_correction(ImuCorrection::from_params(params));
        }
        self.plant.reconfigure(
            Airframe::from_params(params),
            ModelOptions::from_params(params),
            Variant::from_index(params.model),
        );
        self.controller
            .reconfigure(ControllerConfig::from_params(params));
    }

    /// Marks motors as failed: from the next step they give no thrust, whatever the
    /// controller commands (its commands are still reported as its output).
    pub fn set_failed_motors(&mut self, failed: [bool; 4]) {
        self.failed_motors = failed;
    }

    /// What the motors are asked for, with the failed ones silent.
    fn motor_input(&self, thrust_cmd_n: [f64; 4]) -> [f64; 4] {
        let mut t = thrust_cmd_n;
        for (t, &failed) in t.iter_mut().zip(&self.failed_motors) {
            if failed {
                *t = 0.0;
            }
        }
        t
    }

    /// The fixed step, s.
    pub fn dt_s(&self) -> f64 {
        self.plant.dt_s()
    }

    /// The state the vehicle flies on: the estimate once sensing has started (the plant's
    /// state with the estimated position, velocity, attitude and rates), the truth before.
    #[inline]
    pub fn state(&self) -> &PlantState {
        match &self.sensing {
            Some(s) => s.known(),
            None => self.plant.state(),
        }
    }

    /// The plant's true state.
    #[inline]
    pub fn truth(&self) -> &PlantState {
        self.plant.state()
    }

    /// The controller's last output.
    pub fn last_output(&self) -> &ControlOutput {
        &self.last
    }

    /// One closed-loop step: the controller flies `sp` and `plates`, then the plant moves.
    pub fn step(&mut self, sp: &Setpoint, plates: &PlateSetpoint) -> &ControlOutput {
        // What the controller measures: the estimate, or the truth without sensing.
        let measured = Measured::from(self.state());
        let dt = self.plant.dt_s();
        self.last = self.controller.update(sp, plates, &measured, dt);
        self.plant.step(&PlantInput {
            thrust_cmd_n: self.motor_input(self.last.thrust_cmd_n),
            plate_force_n: self.last.plate_force_n,
        });
        self.sense();
        &self.last
    }

    /// One step of a vehicle idling where it rests (disarmed, or armed and not asked to take
    /// off): the motors at their minimum (`SV_THR_MIN`), the flight integrators held at zero,
    /// the plates still driven. Without
    /// it, a vehicle on the ground holding an altitude of zero would be held up by the
    /// altitude loop's hover thrust, its full weight, and the ground would carry none of it.
    pub fn step_idle(&mut self, plates: &PlateSetpoint) -> &ControlOutput {
        let idle = [self.controller.config().thrust_min_n; 4];
        self.step_motors(idle, plates)
    }

    /// One step of a vehicle on the ground whose motors are commanded one by one (idling, or
    /// a motor test), the flight integrators held at zero and the plates driven.
    pub fn step_motors(&mut self, thrust_n: [f64; 4], plates: &PlateSetpoint) -> &ControlOutput {
        self.controller.reset();
        let s = self.state();
        let hold = Setpoint::hold(s.pos_ned, s.euler().2);
        self.step_open_loop(thrust_n, &hold, plates)
    }

    /// One step with the motors commanded directly (controller bypassed); the plate PIDs
    /// still fly `plates`.
    pub fn step_open_loop(
        &mut self,
        thrust_n: [f64; 4],
        sp: &Setpoint,
        plates: &PlateSetpoint,
    ) -> &ControlOutput {
        let measured = Measured::from(self.state());
        let dt = self.plant.dt_s();
        let out = self.controller.update(sp, plates, &measured, dt);
        self.last = ControlOutput {
            thrust_cmd_n: thrust_n,
            ..out
        };
        self.plant.step(&PlantInput {
            thrust_cmd_n: self.motor_input(thrust_n),
            plate_force_n: out.plate_force_n,
        });
        self.sense();
        &self.last
    }
}

#[cfg(test)]
mod tests;
