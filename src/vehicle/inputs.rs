//! What the autopilot hears from outside and when: the ground station's heartbeat, the
//! pilot's sticks and the offboard computer's setpoints, each dated on both clocks.
//!
//! The two clocks are the rule of this module, said here once. Everything in the vehicle runs
//! on simulation time, so a speed-up changes nothing, except the timers that wait for a
//! client: a client keeps its pace in wall time whatever the speed-up (MAVSDK streams
//! offboard setpoints at 20 Hz of wall time, 1.5 s of simulation apart at 30×). Those timers
//! (data link, offboard stream, sticks, a takeoff after arming, a mission upload's retries)
//! measure with [`Moment`]s and run out only once their time has passed on both clocks: at
//! 1× nothing changes, and at 30× a client sending at its usual rate is not taken for lost.
//! A vehicle never told the wall time runs on simulation time alone, as in tests and
//! headless runs.
//!
//! Part of the autopilot: [`Autopilot`] takes what it hears here.

use super::navigator::Target;
use super::{Autopilot, OffboardSetpoint, Severity, Sticks};
use crate::params::ParamSet;

/// A moment on both clocks: simulation time, and wall time when the autopilot has been told
/// it (see the module's documentation).
#[derive(Clone, Copy, Debug)]
pub struct Moment {
    pub(super) sim_s: f64,
    pub(super) wall_s: Option<f64>,
}

impl Moment {
    /// The time from `then` to `self`, s, as the slower of the two clocks counts it:
    /// simulation time, or wall time when both moments know it and it has run less.
    pub fn since(self, then: Moment) -> f64 {
        let sim = self.sim_s - then.sim_s;
        match (self.wall_s, then.wall_s) {
            (Some(now), Some(then)) => sim.min(now - then),
            _ => sim,
        }
    }
}

/// Why an offboard setpoint was refused (it changes nothing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SetpointError {
    /// A position, velocity, acceleration or yaw that is not finite.
    #[error("offboard setpoint has a non-finite value")]
    NotFinite,
    /// Beyond 100 km, 100 m/s or 100 m/s².
    #[error("offboard setpoint is out of range")]
    OutOfRange,
    /// A position below home.
    #[error("offboard position is below home")]
    BelowHome,
    /// An attitude or thrust that is not finite.
    #[error("attitude setpoint has a non-finite value")]
    AttitudeNotFinite,
    /// Body rates not finite or beyond 50 rad/s.
    #[error("rate setpoint is not finite or out of range")]
    Rates,
}

/// The last offboard setpoint and when it came.
#[derive(Clone, Copy, Debug)]
pub(super) struct OffboardInput {
    pub setpoint: OffboardSetpoint,
    pub heard: Moment,
    /// Where "keep" axes hold, captured when the setpoint kind started.
    pub anchor: Target,
}

/// The last stick input and when it came.
#[derive(Clone, Copy, Debug)]
pub(super) struct StickInput {
    pub sticks: Sticks,
    pub heard: Moment,
}

/// Everything heard from outside.
#[derive(Clone, Debug, Default)]
pub(super) struct Inputs {
    pub offboard: Option<OffboardInput>,
    pub sticks: Option<StickInput>,
    pub gcs_heartbeat: Option<Moment>,
}

impl Inputs {
    /// Takes an offboard setpoint heard `now`; `here` anchors its "keep" axes when its kind
    /// changes.
    pub fn offboard(
        &mut self,
        setpoint: OffboardSetpoint,
        now: Moment,
        here: Target,
    ) -> Result<(), SetpointError> {
        validate_offboard(&setpoint)?;
        let anchor = match &self.offboard {
            Some(o) if std::mem::discriminant(&o.setpoint) == std::mem::discriminant(&setpoint) => {
                o.anchor
            }
            _ => here,
        };
        self.offboard = Some(OffboardInput {
            setpoint,
            heard: now,
            anchor,
        });
        Ok(())
    }

    /// OFFBOARD was entered at `here`: the "keep" axes hold there.
    pub fn anchor_offboard(&mut self, here: Target) {
        if let Some(o) = self.offboard.as_mut() {
            o.anchor = here;
        }
    }

    /// True when an offboard setpoint came within `timeout_s` of `now`.
    pub fn offboard_fresh(&self, now: Moment, timeout_s: f64) -> bool {
        self.offboard
            .as_ref()
            .is_some_and(|o| now.since(o.heard) <= timeout_s)
    }

    /// True when sticks came within `timeout_s` of `now`.
    pub fn sticks_fresh(&self, now: Moment, timeout_s: f64) -> bool {
        self.sticks
            .as_ref()
            .is_some_and(|s| now.since(s.heard) <= timeout_s)
    }

    /// The sticks as flown: the last ones while fresh, else centred with the throttle at
    /// mid-stick (hold).
    pub fn current_sticks(&self, fresh: bool) -> Sticks {
        match &self.sticks {
            Some(s) if fresh => s.sticks,
            _ => Sticks {
                throttle: 0.5,
                ..Sticks::default()
            },
        }
    }
}

impl Autopilot {
    /// Applies a changed parameter set in flight (gains, limits, airframe, options, failsafe
    /// actions).
    pub fn set_params(&mut self, params: ParamSet) {
        self.flight.reconfigure(&params);
        self.battery.reconfigure(
            params.bat_capacity,
            params.bat_n_cells.max(1) as u32,
            params.bat_v_charged,
            params.bat_v_empty,
        );
        self.failsafe.configure(&params);
        self.params = params;
    }

    /// Notes a ground station's heartbeat (for the data-link failsafe).
    pub fn gcs_heartbeat(&mut self) {
        self.inputs.gcs_heartbeat = Some(self.moment());
        if self.failsafe.data_link_regained() {
            self.say(Severity::Info, "Data link regained");
        }
    }

    /// Takes a stick input.
    pub fn manual_control(&mut self, sticks: Sticks) {
        self.inputs.sticks = Some(StickInput {
            sticks,
            heard: self.moment(),
        });
    }

    /// Takes an offboard setpoint; a non-finite or out-of-range one is refused and changes
    /// nothing.
    pub fn offboard_setpoint(&mut self, setpoint: OffboardSetpoint) -> Result<(), SetpointError> {
        let (now, here) = (self.moment(), self.here());
        self.inputs.offboard(setpoint, now, here)
    }

    pub(super) fn offboard_fresh(&self) -> bool {
        self.inputs
            .offboard_fresh(self.moment(), self.params.of_loss_t)
    }

    pub(super) fn sticks_fresh(&self) -> bool {
        self.inputs
            .sticks_fresh(self.moment(), self.params.rc_loss_t)
    }

    /// Tells the autopilot the wall time, s since any fixed origin, for the timers that wait
    /// for a client (the two clocks of this module's documentation).
    pub fn set_wall_time(&mut self, wall_s: f64) {
        self.wall_s = Some(wall_s);
    }

    /// Now, on both clocks.
    pub fn moment(&self) -> Moment {
        Moment {
            sim_s: self.time_s(),
            wall_s: self.wall_s,
        }
    }

    /// The time since `then`, s, as the slower of the two clocks counts it.
    pub fn time_since(&self, then: Moment) -> f64 {
        self.moment().since(then)
    }
}

fn validate_offboard(sp: &OffboardSetpoint) -> Result<(), SetpointError> {
    let finite = |v: Option<f64>| v.is_none_or(f64::is_finite);
    match sp {
        OffboardSetpoint::Local {
            pos,
            vel,
            acc,
            yaw_rad,
            yaw_rate_radps,
            ..
        } => {
            let all = pos.iter().chain(vel).chain(acc).copied();
            if !all.clone().all(finite) || !finite(*yaw_rad) || !finite(*yaw_rate_radps) {
                return Err(SetpointError::NotFinite);
            }
            if pos.iter().flatten().any(|p| p.abs() > 100_000.0)
                || vel.iter().flatten().any(|v| v.abs() > 100.0)
                || acc.iter().flatten().any(|a| a.abs() > 100.0)
            {
                return Err(SetpointError::OutOfRange);
            }
            if pos[2].is_some_and(|z| z > 0.0) {
                return Err(SetpointError::BelowHome);
            }
            Ok(())
        }
        OffboardSetpoint::Attitude { euler_rad, thrust } => {
            if euler_rad.iter().all(|v| v.is_finite()) && thrust.is_finite() {
                Ok(())
            } else {
                Err(SetpointError::AttitudeNotFinite)
            }
        }
        OffboardSetpoint::Rates {
            rates_radps,
            thrust,
        } => {
            if rates_radps.iter().all(|v| v.is_finite() && v.abs() < 50.0) && thrust.is_finite() {
                Ok(())
            } else {
                Err(SetpointError::Rates)
            }
        }
    }
}

#[cfg(test)]
mod tests;
