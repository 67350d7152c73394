//! Telemetry: the messages the vehicle builds from its state, those it streams without being
//! asked (at per-link rates) and those it sends when asked (REQUEST_MESSAGE).
//!
//! Each message is one [`Stream`] item — its id, default rate, REQUEST_DATA_STREAM group and
//! builder together — in the file of its topic, as PX4's `streams/` keeps one per stream;
//! [`STREAMS`] registers every item once, and REQUEST_MESSAGE, SET_MESSAGE_INTERVAL,
//! REQUEST_DATA_STREAM and the schedule all read it. Wire units come from [`super::units`].
//! May depend on the dialect and the vehicle's domain types.

mod estimator;
mod identity;
mod mission;
mod plates;
mod position;
mod schedule;
mod sensing;
mod sensors;
mod status;

use super::dialect::{MavDataStream, MavMessage};
use crate::vehicle::Autopilot;

pub use identity::{autopilot_version, base_mode, heartbeat, protocol_version, standard_mode};
pub use mission::{PlanStatus, mission_current, mission_state};
pub use position::home_position;
pub use schedule::Schedule;
pub use status::{extended_sys_state, statustext};

/// What a message is built from: the autopilot, and what the node knows beside it.
#[derive(Clone, Copy)]
pub struct Sources<'a> {
    /// The autopilot.
    pub ap: &'a Autopilot,
    /// The stored plans, as MISSION_CURRENT reports them.
    pub plans: &'a PlanStatus,
    /// Unix time at boot, µs (for SYSTEM_TIME).
    pub unix_start_us: u64,
}

/// How a message is built.
#[derive(Clone, Copy)]
pub enum Build {
    /// From the vehicle's state; None when there is nothing to send now (no position fix,
    /// no orbit…).
    State(fn(&Sources<'_>) -> Option<MavMessage>),
    /// Chosen by REQUEST_MESSAGE's param2 (AVAILABLE_MODES' mode index); None when param2
    /// names nothing. Never streamed.
    Indexed(fn(f32) -> Option<Vec<MavMessage>>),
}

/// One message the vehicle can send from its state.
#[derive(Clone, Copy)]
pub struct Stream {
    /// MAVLink message id.
    pub id: u32,
    /// Default rate, Hz (0 = off until asked); None for the messages sent only on request,
    /// whose rate cannot be set.
    pub default_hz: Option<f64>,
    /// The REQUEST_DATA_STREAM group that sets its rate, if any.
    pub group: Option<MavDataStream>,
    /// The builder.
    pub build: Build,
}

impl Stream {
    /// The message built from `src`, for a message built from the vehicle's state.
    pub fn message(&self, src: &Sources<'_>) -> Option<MavMessage> {
        match self.build {
            Build::State(f) => f(src),
            Build::Indexed(_) => None,
        }
    }

    /// True for the messages that can be streamed (their rate can be set).
    pub fn streamable(&self) -> bool {
        self.default_hz.is_some()
    }
}

/// Every message the vehicle builds, each registered once. The streams come in the order
/// they go out when due together; ids outside this table cannot be requested or streamed.
pub const STREAMS: &[Stream] = &[
    identity::HEARTBEAT,
    status::SYS_STATUS,
    status::SYSTEM_TIME,
    position::GPS_RAW_INT,
    sensors::ATTITUDE,
    sensors::ATTITUDE_QUATERNION,
    position::LOCAL_POSITION_NED,
    position::GLOBAL_POSITION_INT,
    sensors::SERVO_OUTPUT_RAW,
    mission::MISSION_CURRENT,
    position::VFR_HUD,
    position::ALTITUDE,
    status::BATTERY_STATUS,
    position::HOME_POSITION,
    status::EXTENDED_SYS_STATE,
    plates::PLATE_STATUS,
    mission::ORBIT_EXECUTION_STATUS,
    sensors::RC_CHANNELS,
    sensing::HIGHRES_IMU,
    sensing::SCALED_IMU,
    sensing::SCALED_PRESSURE,
    sensing::VIBRATION,
    estimator::ESTIMATOR_STATUS,
    position::ODOMETRY,
    estimator::SIM_STATE,
    identity::CURRENT_MODE,
    // On request only.
    identity::AUTOPILOT_VERSION,
    position::GPS_GLOBAL_ORIGIN,
    identity::PROTOCOL_VERSION,
    identity::AVAILABLE_MODES,
];

/// The registered message `id`.
pub fn find(id: u32) -> Option<&'static Stream> {
    STREAMS.iter().find(|s| s.id == id)
}

/// Index in [`STREAMS`] of message `id`, if it can be streamed.
pub fn stream_index(id: u32) -> Option<usize> {
    STREAMS.iter().position(|s| s.id == id && s.streamable())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_is_registered_once_and_only_on_request_ones_are_indexed() {
        for (i, a) in STREAMS.iter().enumerate() {
            assert!(
                STREAMS[i + 1..].iter().all(|b| b.id != a.id),
                "{} twice",
                a.id
            );
            if matches!(a.build, Build::Indexed(_)) {
                assert!(!a.streamable(), "{} is indexed and streamed", a.id);
            }
            if a.group.is_some() {
                assert!(a.streamable(), "{} has a group but no rate", a.id);
            }
        }
    }
}

#[cfg(test)]
mod sensor_tests;
