//! What the outside reads of the autopilot: its state, mode, home, plates, battery, failures
//! and the status messages it raised.

use super::geo::{GeoPoint, LocalFrame};
use super::{Autopilot, Battery, Failures, FlightMode, LandedState, Severity, StatusEvent};
use crate::control::PlateSetpoint;
use crate::flight::FlightLoop;
use crate::model::PlantState;
use crate::params::ParamSet;
use nalgebra::Vector3;

impl Autopilot {
    /// Simulation time since boot, s.
    pub fn time_s(&self) -> f64 {
        self.flight.plant.state().time_s
    }

    /// The plant's true state; [`Autopilot::state`] is what the vehicle knows of it.
    pub fn truth(&self) -> &PlantState {
        self.flight.truth()
    }

    /// The state the vehicle flies on: its estimate (the truth when EKF2_EN = 0).
    #[inline]
    pub fn state(&self) -> &PlantState {
        self.flight.state()
    }

    /// The flight loop (plant and controller).
    pub fn flight(&self) -> &FlightLoop {
        &self.flight
    }

    /// The parameters in force.
    pub fn params(&self) -> &ParamSet {
        &self.params
    }

    /// True when the motors are armed.
    pub fn armed(&self) -> bool {
        self.commander.armed()
    }

    /// The flight mode.
    pub fn mode(&self) -> FlightMode {
        self.commander.mode()
    }

    /// On the ground, flying, taking off or landing.
    pub fn landed_state(&self) -> LandedState {
        self.landed_state
    }

    /// Home: where RTL returns to and what relative altitudes refer to.
    pub fn home(&self) -> GeoPoint {
        self.commander.home()
    }

    /// Home in the local frame, NED, m.
    pub fn home_ned(&self) -> Vector3<f64> {
        self.commander.home_ned()
    }

    /// Altitude above home, m.
    pub fn alt_above_home_m(&self) -> f64 {
        self.commander.home_ned().z - self.state().pos_ned.z
    }

    /// Heading at home, rad.
    pub fn home_yaw_rad(&self) -> f64 {
        self.commander.home_yaw_rad()
    }

    /// The local NED frame (origin where the vehicle booted).
    pub fn local_frame(&self) -> &LocalFrame {
        &self.frame
    }

    /// The current position as latitude, longitude and AMSL altitude.
    pub fn position_geo(&self) -> GeoPoint {
        self.frame.to_geo(&self.state().pos_ned)
    }

    /// The orbit being flown, in ORBIT.
    pub fn orbit(&self) -> Option<&super::navigator::orbit::Orbit> {
        self.nav
            .orbit
            .as_ref()
            .filter(|_| self.commander.mode() == FlightMode::Orbit)
    }

    /// The region of interest the AUTO modes face, NED, m.
    pub fn roi_ned(&self) -> Option<Vector3<f64>> {
        self.nav.roi_ned
    }

    /// The controller setpoint of the current mode and inputs (what the flight loop flies).
    pub fn controller_setpoint(&self) -> crate::control::Setpoint {
        self.current_setpoint()
    }

    /// The plate setpoint in force.
    pub fn plate_setpoint(&self) -> &PlateSetpoint {
        &self.plates
    }

    /// What is broken (injected failures).
    pub fn failures(&self) -> &Failures {
        &self.failures
    }

    /// True when the vehicle knows its position: on the estimate, when its position and
    /// velocity are valid (PX4's COM_POS_FS_EPH and COM_VEL_FS_EVH checks); on the truth,
    /// when the GPS works.
    pub fn has_position(&self) -> bool {
        self.knows_position()
    }

    /// The battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// When and why the physics diverged, if it has: the vehicle is then frozen where it
    /// was, disarmed, until it is rebooted ([`Command::Reboot`]) or svquad restarts.
    pub fn diverged(&self) -> Option<&crate::model::Divergence> {
        self.flight.plant.diverged()
    }

    /// The geofence in force.
    pub fn fence(&self) -> &super::fence::Fence {
        &self.fence
    }

    /// True when a failsafe is acting.
    pub fn in_failsafe(&self) -> bool {
        self.failsafe.data_link_active()
    }

    /// How many times the vehicle has been rebooted since svquad started: a reboot resets
    /// what lives outside the vehicle too, such as each link's stream rates.
    pub fn reboots(&self) -> u32 {
        self.reboots
    }

    /// The thrust commands of the last step, N.
    pub fn motor_commands(&self) -> [f64; 4] {
        self.last_ctrl
    }

    /// Takes the status messages raised since the last call.
    pub fn take_events(&mut self) -> Vec<StatusEvent> {
        std::mem::take(&mut self.events)
    }

    pub(super) fn say(&mut self, severity: Severity, text: impl Into<String>) {
        self.events.push(StatusEvent {
            severity,
            text: text.into(),
        });
    }

    /// Tells the users something (a STATUSTEXT), from a service acting for the vehicle.
    pub fn notify(&mut self, severity: Severity, text: impl Into<String>) {
        self.say(severity, text);
    }
}
