//! What a ground station uploads and the vehicle keeps: the mission, the geofence and the
//! rally points, as the mission service hands them over and reads them back.
//!
//! Part of the autopilot (it stores them on [`Autopilot`]); domain types only, never MAVLink.

use super::fence::{Fence, FenceZone};
use super::mission::{Executor, Mission, Progress, RallyPoint};
use super::{AutoMode, Autopilot, FlightMode, MissionState, Severity, failsafe};

impl Autopilot {
    /// The mission, its current item and how far it has got.
    pub fn mission(&self) -> &Executor {
        self.nav.mission()
    }

    /// The mission's state as MISSION_CURRENT reports it.
    pub fn mission_state(&self) -> MissionState {
        match self.nav.mission().progress() {
            Progress::NoMission => MissionState::NoMission,
            Progress::NotStarted => MissionState::NotStarted,
            Progress::Complete => MissionState::Complete,
            Progress::Started if self.commander.mode() == FlightMode::Auto(AutoMode::Mission) => {
                MissionState::Active
            }
            Progress::Started => MissionState::Paused,
        }
    }

    /// Replaces the mission, starting at item `current`. In AUTO.MISSION the new mission is
    /// flown at once from where the vehicle is; an empty one there switches to AUTO.LOITER.
    pub fn set_mission(&mut self, mission: Mission, current: u16) {
        let empty = mission.is_empty();
        self.nav.set_mission(mission, current);
        if self.commander.mode() == FlightMode::Auto(AutoMode::Mission) && empty {
            self.say(Severity::Info, "Mission cleared, holding");
            self.enter_mode(FlightMode::Auto(AutoMode::Loiter));
        }
    }

    /// Replaces the geofence (an empty list removes it). As PX4's navigator, a zone that home
    /// violates (an inclusion zone without it, an exclusion zone around it) is dropped, and so
    /// is one a flying vehicle with a geofence action violates; each drop is told.
    pub fn set_fence(&mut self, zones: &[FenceZone]) {
        self.fence = Fence::new(zones, &self.frame);
        let flying = !self.landed() && self.failsafe.actions().geofence != failsafe::Action::None;
        let here = flying.then(|| self.state().pos_ned.xy());
        let (without_home, without_here) = self
            .fence
            .drop_invalid(self.commander.home_ned().xy(), here);
        if without_home > 0 {
            self.say(
                Severity::Critical,
                "Geofence invalid, doesn't contain Home position",
            );
        }
        if without_here > 0 {
            self.say(
                Severity::Critical,
                "Geofence invalid, doesn't contain current vehicle position",
            );
        }
        self.failsafe.fence_replaced();
    }

    /// Replaces the rally points (stored only: RTL returns home).
    pub fn set_rally(&mut self, points: Vec<RallyPoint>) {
        self.rally = points;
    }

    /// The rally points.
    pub fn rally(&self) -> &[RallyPoint] {
        &self.rally
    }

    /// Takes the indices of the mission items reached since the last call, in order.
    pub fn take_mission_reached(&mut self) -> Vec<u16> {
        std::mem::take(&mut self.nav.mission_reached)
    }
}
