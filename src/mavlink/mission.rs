//! The mission microservice (mission, fence and rally plans).
//!
//! This first version stores no plans: downloads report empty plans, clears succeed, and
//! uploads are refused with MAV_MISSION_UNSUPPORTED so that no client believes a plan was
//! stored.

use super::command::{Context, Request};
use super::dialect::*;
use super::telemetry::MissionSummary;
use crate::vehicle::Autopilot;

/// Stored plans and transfers in progress.
#[derive(Default)]
pub struct Service {
    outbox: Vec<MavMessage>,
}

fn ack(to: (u8, u8), kind: MavMissionResult, mission_type: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.0,
        target_component: to.1,
        mavtype: kind,
        mission_type,
        opaque_id: 0,
    })
}

impl Service {
    /// What MISSION_CURRENT reports.
    pub fn summary(&self) -> MissionSummary {
        MissionSummary {
            current: 0,
            total: 0,
            state: MissionState::MISSION_STATE_NO_MISSION,
            mission_id: 0,
            fence_id: 0,
            rally_id: 0,
            unix_start_us: 0,
        }
    }

    /// Handles a mission-protocol message; None when `msg` is not one.
    pub fn handle(
        &mut self,
        _ap: &mut Autopilot,
        msg: &MavMessage,
        from: (u8, u8),
    ) -> Option<Vec<MavMessage>> {
        Some(match msg {
            MavMessage::MISSION_REQUEST_LIST(r) => {
                vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: 0,
                    target_system: from.0,
                    target_component: from.1,
                    mission_type: r.mission_type,
                    opaque_id: 0,
                })]
            }
            MavMessage::MISSION_CLEAR_ALL(c) => {
                vec![ack(
                    from,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                    c.mission_type,
                )]
            }
            MavMessage::MISSION_COUNT(c) => {
                vec![ack(
                    from,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    c.mission_type,
                )]
            }
            MavMessage::MISSION_REQUEST_INT(r) => {
                vec![ack(
                    from,
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                    r.mission_type,
                )]
            }
            MavMessage::MISSION_REQUEST(r) => {
                vec![ack(
                    from,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    r.mission_type,
                )]
            }
            _ => return None,
        })
    }

    /// Advances mission execution by one step.
    pub fn step(&mut self, _ap: &mut Autopilot) {}

    /// Messages the mission service raised on its own (MISSION_ITEM_REACHED, …).
    pub fn take_outbox(&mut self) -> Vec<MavMessage> {
        std::mem::take(&mut self.outbox)
    }
}

/// MISSION_START, DO_SET_MISSION_CURRENT, DO_PAUSE_CONTINUE.
pub fn command(ctx: &mut Context<'_>, req: &Request) -> (MavResult, Vec<MavMessage>) {
    let text = format!("{:?} denied: no mission", req.command);
    ctx.ap.refuse(text);
    (MavResult::MAV_RESULT_DENIED, Vec::new())
}
