//! The message commands: REQUEST_MESSAGE and the older requests for one message, the
//! message intervals, and REQUEST_DATA_STREAM's groups. All of them read the telemetry
//! registry ([`STREAMS`]).

use super::{Context, Reply, Request};
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    HEARTBEAT_DATA, MESSAGE_INTERVAL_DATA, MavDataStream, MavMessage, MavResult,
    REQUEST_DATA_STREAM_DATA,
};
use crate::mavlink::telemetry::{self, Build, STREAMS, Schedule, stream_index};

/// A message id in a float parameter.
fn valid_id(v: f32) -> Option<u32> {
    ((0.0..16_777_216.0).contains(&v) && v.fract() == 0.0).then_some(v as u32)
}

/// REQUEST_MESSAGE: param1 the id of any registered message, built now; param2 what an
/// indexed message takes (AVAILABLE_MODES' mode index).
pub fn request_message(ctx: &mut Context<'_>, req: &Request) -> Reply {
    let Some(id) = valid_id(req.p[0]) else {
        return Reply::ack(MavResult::MAV_RESULT_DENIED);
    };
    match telemetry::find(id).map(|s| s.build) {
        Some(Build::State(build)) => match build(&ctx.sources()) {
            Some(m) => Reply::accepted(vec![m]),
            None => Reply::ack(MavResult::MAV_RESULT_UNSUPPORTED),
        },
        Some(Build::Indexed(build)) => match build(req.p[1]) {
            Some(ms) => Reply::accepted(ms),
            None => Reply::ack(MavResult::MAV_RESULT_DENIED),
        },
        None => Reply::ack(MavResult::MAV_RESULT_UNSUPPORTED),
    }
}

/// SET_MESSAGE_INTERVAL: param1 the stream, param2 the interval in µs (-1 off, 0 default).
pub fn set_interval(ctx: &mut Context<'_>, req: &Request) -> Reply {
    let (id, interval_us) = (req.p[0], req.p[1]);
    let now = ctx.ap.time_s();
    let Some(index) = valid_id(id).and_then(stream_index) else {
        return Reply::ack(MavResult::MAV_RESULT_UNSUPPORTED);
    };
    // The HEARTBEAT keeps its 1 Hz whatever is asked (as PX4 keeps it): a link without one
    // is a link its ground station takes for lost.
    if STREAMS[index].id == HEARTBEAT_DATA::ID || !interval_us.is_finite() {
        return Reply::ack(MavResult::MAV_RESULT_DENIED);
    }
    match interval_us {
        -1.0 => ctx.schedule.set_interval(index, None, now),
        0.0 => ctx.schedule.set_default(index, now),
        // Faster than the physics step cannot be honoured; slower than an hour is off.
        v if v > 0.0 => {
            let s = (f64::from(v) * 1e-6).clamp(1e-3, 3600.0);
            ctx.schedule.set_interval(index, Some(s), now);
        }
        _ => return Reply::ack(MavResult::MAV_RESULT_DENIED),
    }
    Reply::ack(MavResult::MAV_RESULT_ACCEPTED)
}

/// GET_MESSAGE_INTERVAL: param1 the stream; answered by MESSAGE_INTERVAL (-1 off, 0 not a
/// stream).
pub fn get_interval(ctx: &mut Context<'_>, req: &Request) -> Reply {
    let id = req.p[0];
    let interval = match valid_id(id).and_then(stream_index) {
        Some(i) => MESSAGE_INTERVAL_DATA {
            interval_us: ctx
                .schedule
                .interval(i)
                .map_or(-1, |s| (s * 1e6).round() as i32),
            message_id: id as u16,
        },
        None => MESSAGE_INTERVAL_DATA {
            interval_us: 0,
            message_id: if id.is_finite() { id as u16 } else { 0 },
        },
    };
    Reply::accepted(vec![MavMessage::MESSAGE_INTERVAL(interval)])
}

/// GET_HOME_POSITION (deprecated for REQUEST_MESSAGE).
pub fn home_position(ctx: &mut Context<'_>, _: &Request) -> Reply {
    Reply::accepted(vec![telemetry::home_position(ctx.ap)])
}

/// REQUEST_AUTOPILOT_CAPABILITIES (deprecated for REQUEST_MESSAGE).
pub fn autopilot_version(_: &mut Context<'_>, _: &Request) -> Reply {
    Reply::accepted(vec![telemetry::autopilot_version()])
}

/// REQUEST_PROTOCOL_VERSION (deprecated for REQUEST_MESSAGE).
pub fn protocol_version(_: &mut Context<'_>, _: &Request) -> Reply {
    Reply::accepted(vec![telemetry::protocol_version()])
}

/// REQUEST_DATA_STREAM (MAVProxy, ArduPilot-style GCSs): sets the rate of a stream group
/// (each stream names its own). `MAV_DATA_STREAM_ALL` is every stream but HEARTBEAT, which
/// no request stops.
pub fn request_data_stream(schedule: &mut Schedule, r: &REQUEST_DATA_STREAM_DATA, now_s: f64) {
    let all = r.req_stream_id == MavDataStream::MAV_DATA_STREAM_ALL;
    let interval =
        (r.start_stop != 0 && r.req_message_rate != 0).then(|| 1.0 / f64::from(r.req_message_rate));
    for (i, s) in STREAMS.iter().enumerate() {
        let in_group = if all {
            s.streamable() && s.id != HEARTBEAT_DATA::ID
        } else {
            s.group == Some(r.req_stream_id)
        };
        if in_group {
            schedule.set_interval(i, interval, now_s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::client::{acks, command4, node, send};
    use crate::mavlink::dialect::mavlink_core::{Message, MessageData};
    use crate::mavlink::dialect::{
        AUTOPILOT_VERSION_DATA, CURRENT_MODE_DATA, GPS_GLOBAL_ORIGIN_DATA, HEARTBEAT_DATA,
        HIGHRES_IMU_DATA, MavCmd, MavDataStream, MavMessage, MavProtocolCapability, MavResult,
        ODOMETRY_DATA, PROTOCOL_VERSION_DATA, RC_CHANNELS_DATA, REQUEST_DATA_STREAM_DATA,
    };
    use crate::mavlink::units::{deg_e7, mm};
    use crate::mavlink::{Dest, Node, Outgoing};

    /// The message ids link 0 gets over the next `steps` steps, sorted, each once.
    fn kinds_on_link_0(n: &mut Node, steps: usize) -> Vec<u32> {
        let mut ids = std::collections::BTreeSet::new();
        for _ in 0..steps {
            n.step();
            for q in n.drain() {
                if let (Dest::Link(0), Outgoing::Msg(m)) = (q.dest, q.item) {
                    ids.insert(m.message_id());
                }
            }
        }
        ids.into_iter().collect()
    }

    #[test]
    fn the_heartbeat_cannot_be_slowed_or_stopped_and_all_stops_every_other_stream() {
        let mut n = node();
        let heartbeat = HEARTBEAT_DATA::ID as f32;
        for us in [-1.0, 10e6] {
            send(
                &mut n,
                command4(
                    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                    [heartbeat, us, 0.0, 0.0],
                ),
            );
            assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
        }
        // The streams that are off until asked, on.
        let off_until_asked = [
            RC_CHANNELS_DATA::ID,
            HIGHRES_IMU_DATA::ID,
            ODOMETRY_DATA::ID,
            CURRENT_MODE_DATA::ID,
        ];
        for id in off_until_asked {
            send(
                &mut n,
                command4(
                    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                    [id as f32, 1e5, 0.0, 0.0],
                ),
            );
            assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
        }
        let before = kinds_on_link_0(&mut n, 2000);
        for id in off_until_asked.into_iter().chain([HEARTBEAT_DATA::ID]) {
            assert!(before.contains(&id), "{id} missing from {before:?}");
        }
        send(
            &mut n,
            MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
                req_message_rate: 0,
                target_system: 1,
                target_component: 1,
                req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
                start_stop: 0,
            }),
        );
        n.drain().for_each(drop);
        assert_eq!(
            kinds_on_link_0(&mut n, 3000),
            [HEARTBEAT_DATA::ID],
            "only HEARTBEAT is left"
        );
    }

    #[test]
    fn a_message_sent_only_on_request_has_no_rate_to_set() {
        let mut n = node();
        let version = AUTOPILOT_VERSION_DATA::ID as f32;
        send(
            &mut n,
            command4(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [version, 1e5, 0.0, 0.0],
            ),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_UNSUPPORTED);
    }

    #[test]
    fn protocol_version_autopilot_version_and_the_global_origin_are_answered() {
        let mut n = node();
        let mut got = Vec::new();
        for (cmd, p1) in [
            (MavCmd::MAV_CMD_REQUEST_PROTOCOL_VERSION, 1.0),
            (
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                PROTOCOL_VERSION_DATA::ID as f32,
            ),
            (
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                GPS_GLOBAL_ORIGIN_DATA::ID as f32,
            ),
            (
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                AUTOPILOT_VERSION_DATA::ID as f32,
            ),
        ] {
            send(&mut n, command4(cmd, [p1, 0.0, 0.0, 0.0]));
            for q in n.drain() {
                match q.item {
                    Outgoing::Msg(MavMessage::COMMAND_ACK(a)) => {
                        assert_eq!(a.result, MavResult::MAV_RESULT_ACCEPTED, "{cmd:?} {p1}")
                    }
                    Outgoing::Msg(m) => got.push(m),
                    _ => {}
                }
            }
        }
        let versions: Vec<_> = got
            .iter()
            .filter_map(|m| match m {
                MavMessage::PROTOCOL_VERSION(v) => Some((v.version, v.min_version, v.max_version)),
                _ => None,
            })
            .collect();
        assert_eq!(versions, [(200, 100, 200); 2]);
        let home = n.autopilot().home();
        let origin = got
            .iter()
            .find_map(|m| match m {
                MavMessage::GPS_GLOBAL_ORIGIN(o) => Some(o.clone()),
                _ => None,
            })
            .expect("GPS_GLOBAL_ORIGIN");
        assert_eq!(origin.latitude, deg_e7(home.lat_deg));
        assert_eq!(origin.altitude, mm(home.alt_amsl_m));
        // Flight termination is advertised.
        let version = got
            .iter()
            .find_map(|m| match m {
                MavMessage::AUTOPILOT_VERSION(v) => Some(v.capabilities),
                _ => None,
            })
            .expect("AUTOPILOT_VERSION");
        assert!(
            version.contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION)
        );
    }
}
