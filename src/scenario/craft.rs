//! One vehicle flown by held commands: a [`FlightLoop`] and what it was last told to do.
//!
//! The headless runner flies a scenario's events on it, and the research interface
//! ([`crate::lab`], the Python package) flies its setpoints on it, so both fly the same
//! vehicle the same way. Deterministic: simulated time only, no I/O.

use super::format::{EventAction, Start};
use super::trace::Row;
use crate::control::{
    ControlOutput, Heading, Horizontal, Measured, PlateMode, PlateSetpoint, Setpoint, Vertical,
};
use crate::flight::{FlightLoop, asks_to_leave_ground, down};
use crate::model::{Divergence, PlantState, Touchdown};
use crate::params::ParamSet;
use nalgebra::{Vector2, Vector3};
use std::f64::consts::TAU;

/// Who drives the motors.
#[derive(Clone, Copy, Debug)]
enum Drive {
    Closed,
    Constant([f64; 4]),
    Sine {
        start_step: u64,
        mean_n: [f64; 4],
        amplitude_n: [f64; 4],
        omega_radps: f64,
        phase_rad: [f64; 4],
    },
}

/// A vehicle and the commands it holds until told otherwise.
#[derive(Clone, Debug)]
pub struct Craft {
    fl: FlightLoop,
    sp: Setpoint,
    target_ne: Vector2<f64>,
    plates: PlateSetpoint,
    drive: Drive,
    hover_n: f64,
    rate_hz: f64,
    steps: u64,
    // What the last step flew, for its row.
    last_sp: Setpoint,
    last_open: bool,
    touchdowns_seen: u64,
}

impl Craft {
    /// A vehicle at `start` (on the ground when its altitude is 0), holding its position and
    /// heading, its plates at their start positions in the mode `params` starts with.
    pub fn new(params: &ParamSet, start: &Start) -> Craft {
        let mut fl = FlightLoop::new(params);
        let start_pos = Vector3::new(start.north_m, start.east_m, -start.altitude_m);
        fl.plant.place(start_pos, start.yaw_rad);
        if start.plates_m != [0.0; 2] {
            fl.plant.set_plates(Vector2::from(start.plates_m));
        }
        if params.ekf2_en == 1 {
            fl.start_sensing(params, crate::sensors::Home::PX4_SITL);
        }
        let sp = Setpoint::hold(start_pos, start.yaw_rad);
        let hover_n = fl.plant.airframe().hover_thrust_n();
        Craft {
            fl,
            sp,
            target_ne: start_pos.xy(),
            plates: PlateSetpoint {
                mode: PlateMode::from_index(params.plate_mode),
                pos_m: start.plates_m,
            },
            drive: Drive::Closed,
            hover_n,
            rate_hz: f64::from(params.rate_hz),
            steps: 0,
            last_sp: sp,
            last_open: false,
            touchdowns_seen: 0,
        }
    }

    /// Takes changed parameters without disturbing the state (the step rate is kept: it
    /// takes effect in a new craft).
    pub fn reconfigure(&mut self, params: &ParamSet) {
        self.fl.reconfigure(params);
        self.hover_n = self.fl.plant.airframe().hover_thrust_n();
    }

    /// The flight loop (plant and controller).
    pub fn flight_loop(&self) -> &FlightLoop {
        &self.fl
    }

    /// Steps taken since the start.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The setpoint the next step flies.
    pub fn setpoint(&self) -> &Setpoint {
        &self.sp
    }

    /// The plate setpoint the next step flies.
    pub fn plate_setpoint(&self) -> &PlateSetpoint {
        &self.plates
    }

    /// Whether the motors are open loop (commanded directly, not by the controller).
    pub fn open_loop(&self) -> bool {
        !matches!(self.drive, Drive::Closed)
    }

    /// Holds `action` from the next step on.
    pub fn apply(&mut self, action: &EventAction) {
        let sp = &mut self.sp;
        match *action {
            EventAction::Attitude {
                roll_rad,
                pitch_rad,
            } => {
                sp.horizontal = Horizontal::Attitude {
                    roll_rad,
                    pitch_rad,
                };
            }
            EventAction::Rates {
                roll_radps,
                pitch_radps,
            } => sp.horizontal = Horizontal::Rates(Vector2::new(roll_radps, pitch_radps)),
            EventAction::Position { north_m, east_m } => {
                if let Some(n) = north_m {
                    self.target_ne.x = n;
                }
                if let Some(e) = east_m {
                    self.target_ne.y = e;
                }
                sp.horizontal = Horizontal::Position {
                    ne_m: self.target_ne,
                    vel_ff_mps: Vector2::zeros(),
                };
            }
            EventAction::Velocity {
                north_mps,
                east_mps,
            } => {
                sp.horizontal = Horizontal::Velocity {
                    ne_mps: Vector2::new(north_mps, east_mps),
                    accel_ff_mps2: Vector2::zeros(),
                };
            }
            EventAction::Altitude(alt_m) => {
                sp.vertical = Vertical::Altitude {
                    alt_m,
                    climb_ff_mps: 0.0,
                };
            }
            EventAction::ClimbRate(rate) => sp.vertical = Vertical::ClimbRate(rate),
            EventAction::Collective(thrust_n) => sp.vertical = Vertical::Collective(thrust_n),
            EventAction::Yaw(yaw) => sp.heading = Heading::Angle(yaw),
            EventAction::YawRate(rate) => sp.heading = Heading::Rate(rate),
            EventAction::Plates { ep1_m, ep2_m } => {
                self.plates.mode = PlateMode::Manual;
                if let Some(r) = ep1_m {
                    self.plates.pos_m[0] = r;
                }
                if let Some(r) = ep2_m {
                    self.plates.pos_m[1] = r;
                }
            }
            EventAction::PlateMode(mode) => self.plates.mode = mode,
            EventAction::Thrusts(t) => self.drive = Drive::Constant(t),
            EventAction::ThrustsSine {
                mean_n,
                amplitude_n,
                freq_hz,
                phase_rad,
            } => {
                self.drive = Drive::Sine {
                    start_step: self.steps,
                    mean_n,
                    amplitude_n,
                    omega_radps: TAU * freq_hz,
                    phase_rad,
                };
            }
            EventAction::ClosedLoop => {
                if self.open_loop() {
                    // The integrators ran on errors the controller had no say over.
                    self.fl.controller.reset();
                }
                self.drive = Drive::Closed;
            }
        }
    }

    /// Whether the next step idles on the ground: down, with nothing asking it to climb, the
    /// vehicle idles there as an armed autopilot's does, and the ground carries it.
    fn idles(&self) -> bool {
        matches!(self.drive, Drive::Closed)
            && down(self.fl.state())
            && !asks_to_leave_ground(&self.sp, self.hover_n)
    }

    /// One fixed step. Returns the touchdown it made, if it reached the ground, or the
    /// divergence that ended the flight.
    pub fn step(&mut self) -> Result<Option<Touchdown>, Divergence> {
        let idle = self.idles();
        let fl = &mut self.fl;
        match self.drive {
            Drive::Closed if idle => {
                fl.step_idle(&self.plates);
            }
            Drive::Closed => {
                fl.step(&self.sp, &self.plates);
            }
            Drive::Constant(t) => {
                fl.step_open_loop(t, &self.sp, &self.plates);
            }
            Drive::Sine {
                start_step,
                mean_n,
                amplitude_n,
                omega_radps,
                phase_rad,
            } => {
                let tau = (self.steps - start_step) as f64 / self.rate_hz;
                let mut t = [0.0; 4];
                for i in 0..4 {
                    t[i] = mean_n[i] + amplitude_n[i] * (omega_radps * tau + phase_rad[i]).sin();
                }
                fl.step_open_loop(t, &self.sp, &self.plates);
            }
        }
        self.steps += 1;
        self.last_open = idle || !matches!(self.drive, Drive::Closed);
        self.last_sp = self.sp;
        if let Some(d) = fl.plant.diverged() {
            return Err(*d);
        }
        match fl.plant.touchdowns() {
            (n, Some(t)) if n != self.touchdowns_seen => {
                self.touchdowns_seen = n;
                Ok(Some(*t))
            }
            _ => Ok(None),
        }
    }

    /// The trace row of the state now: what the last step flew, or before the first step
    /// what the first will fly. It records what the vehicle did (the truth), not what it
    /// thought it did.
    pub fn row(&self) -> Row {
        self.row_of(self.fl.truth())
    }

    /// The same row with the state the vehicle knows in place of the truth: its estimate
    /// when it flies on sensors and an estimator (EKF2_EN = 1), the truth otherwise.
    pub fn estimated_row(&self) -> Row {
        self.row_of(self.fl.state())
    }

    fn row_of(&self, s: &PlantState) -> Row {
        if self.steps == 0 {
            let mut c = self.fl.controller.clone();
            let m = Measured::from(self.fl.state());
            let out = c.update(&self.sp, &self.plates, &m, self.fl.dt_s());
            row(s, &out, &self.sp, self.idles() || self.open_loop())
        } else {
            row(s, self.fl.last_output(), &self.last_sp, self.last_open)
        }
    }
}

fn row(s: &PlantState, out: &ControlOutput, sp: &Setpoint, open_loop: bool) -> Row {
    let [roll, pitch, yaw]: [f64; 3] = s.angles.rad.into();
    let nan2 = [f64::NAN; 2];
    let (pos_sp, vel_sp) = match sp.horizontal {
        _ if open_loop => (nan2, nan2),
        Horizontal::Position { ne_m, .. } => (ne_m.into(), nan2),
        Horizontal::Velocity { ne_mps, .. } => (nan2, ne_mps.into()),
        _ => (nan2, nan2),
    };
    let (alt_sp, climb_sp) = match sp.vertical {
        _ if open_loop => (f64::NAN, f64::NAN),
        Vertical::Altitude { alt_m, .. } => (alt_m, f64::NAN),
        Vertical::ClimbRate(rate) => (f64::NAN, rate),
        _ => (f64::NAN, f64::NAN),
    };
    Row {
        t_s: s.time_s,
        pos_ned_m: s.pos_ned.into(),
        vel_ned_mps: s.vel_ned.into(),
        roll_rad: roll,
        pitch_rad: pitch,
        yaw_rad: yaw,
        omega_frd_radps: s.omega_frd.into(),
        plates_m: s.plate_pos_m.into(),
        thrust_n: s.thrust_n,
        com_xy_m: [s.com_frd.x, s.com_frd.y],
        alt_m: -s.pos_ned.z,
        attitude_sp_rad: if open_loop {
            [f64::NAN; 3]
        } else {
            out.attitude_sp_rad
        },
        plates_sp_m: out.plate_sp_m,
        plate_force_n: out.plate_force_n,
        plates_vel_mps: s.plate_vel_mps.into(),
        wind_ned_mps: s.wind_ned.into(),
        pos_sp_ne_m: pos_sp,
        vel_sp_ne_mps: vel_sp,
        alt_sp_m: alt_sp,
        climb_sp_mps: climb_sp,
        open_loop,
    }
}
