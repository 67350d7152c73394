//! The mission commands: MISSION_START and DO_SET_MISSION_CURRENT.

use super::{Context, Decision, Reply, Request, carry_out, result_of};
use crate::mavlink::telemetry::{self, PlanStatus};
use crate::vehicle::{Autopilot, Command, Outcome};

/// A whole, non-negative item number in a float parameter.
fn seq_param(v: f32) -> Option<u16> {
    (v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= 65535.0).then_some(v as u16)
}

/// MISSION_START: param1 the first item (negative or NaN = the current one); PX4 also arms.
pub fn start(req: &Request, _: &Autopilot) -> Decision {
    let p = req.p;
    let first = if p[0].is_nan() || p[0] < 0.0 {
        None
    } else {
        match seq_param(p[0]) {
            Some(s) => Some(s),
            None => {
                return Decision::Refuse(format!("Mission start denied: {} is not an item", p[0]));
            }
        }
    };
    Decision::Run(Command::StartMission { first })
}

/// DO_SET_MISSION_CURRENT: param1 the item (-1 = keep the current one), param2 1 = also reset
/// the jumps. Accepted, it is followed by the MISSION_CURRENT it makes.
pub fn set_current(ctx: &mut Context<'_>, req: &Request) -> Reply {
    let p = req.p;
    let refuse =
        |ctx: &mut Context<'_>, text: String| Reply::ack(carry_out(ctx.ap, Decision::Refuse(text)));
    let seq = if p[0] == -1.0 {
        ctx.ap.mission().current()
    } else {
        match seq_param(p[0]) {
            Some(s) => s,
            None => {
                let text = format!("Set mission item denied: {} is not an item", p[0]);
                return refuse(ctx, text);
            }
        }
    };
    // param2: 1 resets the jumps, 0 (or unset) does not, anything else is invalid.
    let reset_jumps = match p[1] {
        1.0 => true,
        v if v == 0.0 || v.is_nan() => false,
        v => {
            return refuse(
                ctx,
                format!("Set mission item denied: reset {v} is not 0 or 1"),
            );
        }
    };
    let o = ctx
        .ap
        .command(Command::SetMissionCurrent { seq, reset_jumps });
    let mut then = Vec::new();
    if o == Outcome::Accepted {
        let plans = PlanStatus {
            current: ctx.ap.mission().current(),
            state: telemetry::mission_state(ctx.ap.mission_state()),
            ..*ctx.plans
        };
        then.push(telemetry::mission_current(ctx.ap, &plans));
    }
    Reply {
        result: result_of(o),
        then,
    }
}

#[cfg(test)]
mod tests {
    use super::super::client::{acks, command4, send};
    use crate::mavlink::Outgoing;
    use crate::mavlink::dialect::mavlink_core::MessageData;
    use crate::mavlink::dialect::{MISSION_CURRENT_DATA, MavCmd, MavMessage, MavResult};

    #[test]
    fn set_mission_current_answers_as_its_definition_says_and_no_mission_is_a_total_of_65535() {
        let mut n = super::super::client::node();
        let id = MISSION_CURRENT_DATA::ID as f32;
        send(
            &mut n,
            command4(MavCmd::MAV_CMD_REQUEST_MESSAGE, [id, 0.0, 0.0, 0.0]),
        );
        let current: Vec<MISSION_CURRENT_DATA> = n
            .drain()
            .filter_map(|q| match q.item {
                Outgoing::Msg(MavMessage::MISSION_CURRENT(c)) => Some(c),
                _ => None,
            })
            .collect();
        assert_eq!(current.len(), 1);
        assert_eq!((current[0].seq, current[0].total), (0, u16::MAX));

        let set_current = |seq: f32, reset: f32| {
            command4(
                MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
                [seq, reset, 0.0, 0.0],
            )
        };
        // No item 0 without a mission: out of range is FAILED.
        send(&mut n, set_current(0.0, 0.0));
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_FAILED);
        // A reset flag other than 0 or 1 is an invalid parameter.
        send(&mut n, set_current(0.0, 5.0));
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
        // Nor is an item number that is no whole number.
        send(&mut n, set_current(0.5, 0.0));
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
    }
}
