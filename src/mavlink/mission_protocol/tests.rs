//! The mission protocol as a client sees it, without sockets: frames into a [`Node`], what
//! comes out of its outbox, time advanced by stepping it.

use super::super::codec::Frame;
use super::super::{Dest, Node, Outgoing};
use super::*;
use crate::mavlink::dialect::{
    MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
    MISSION_REQUEST_LIST_DATA, MISSION_SET_CURRENT_DATA, MavCmd, MavMessage, MavMissionResult,
    MavMissionType, MavResult, MissionState,
};
use crate::mavlink::mission_files::{PlanItem, PlanSet};
use crate::params::ParamSet;

use super::super::ground::{self, GCS};

const MAVPROXY: (u8, u8) = (255, 230);
const OTHER: (u8, u8) = (245, 190);
const HOME_LAT_E7: i32 = 473_977_420;
const HOME_LON_E7: i32 = 85_455_940;

fn node() -> Node {
    super::super::test_node(ParamSet::default(), 2)
}

fn send(n: &mut Node, link: usize, from: (u8, u8), msg: MavMessage) {
    n.handle(link, ground::frame_from(from, msg));
}

/// Everything queued, with its destination.
fn out(n: &mut Node) -> Vec<(Dest, MavMessage)> {
    n.drain()
        .filter_map(|q| match q.item {
            Outgoing::Msg(m) => Some((q.dest, m)),
            Outgoing::RawAck { .. } => None,
        })
        .collect()
}

/// Only the mission-protocol replies (no telemetry, no status text).
fn replies(n: &mut Node) -> Vec<MavMessage> {
    out(n)
        .into_iter()
        .map(|(_, m)| m)
        .filter(|m| {
            matches!(
                m,
                MavMessage::MISSION_ACK(_)
                    | MavMessage::MISSION_COUNT(_)
                    | MavMessage::MISSION_REQUEST_INT(_)
                    | MavMessage::MISSION_ITEM_INT(_)
                    | MavMessage::MISSION_CURRENT(_)
                    | MavMessage::MISSION_ITEM_REACHED(_)
            )
        })
        .collect()
}

fn steps(n: &mut Node, seconds: f64) -> Vec<MavMessage> {
    let dt = n.autopilot().flight().dt_s();
    let mut got = Vec::new();
    for _ in 0..(seconds / dt).round() as usize {
        n.step();
        got.extend(replies(n));
    }
    got
}

fn count(n: u16, t: MavMissionType) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        mission_type: t,
        opaque_id: 0,
    })
}

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;

fn wire(it: &PlanItem, seq: u16, t: MavMissionType) -> MavMessage {
    match item_message(it, seq, Kind::from_wire(t).unwrap(), (1, 1)) {
        Some(MavMessage::MISSION_ITEM_INT(mut m)) => {
            m.target_system = 1;
            m.target_component = 1;
            MavMessage::MISSION_ITEM_INT(m)
        }
        other => panic!("{other:?}"),
    }
}

fn item(command: MavCmd, frame: u8, params: [f32; 4], x: i32, y: i32, z: f32) -> PlanItem {
    PlanItem {
        command: command as u16,
        frame,
        params,
        x,
        y,
        z,
        current: 0,
        autocontinue: 1,
    }
}

/// Takeoff to `alt` m, a waypoint `north_e7` degE7 north of home, land.
fn plan(alt: f32, north_e7: i32) -> Vec<PlanItem> {
    let nan = f32::NAN;
    vec![
        item(
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            3,
            [0.0, 0.0, 0.0, nan],
            HOME_LAT_E7,
            HOME_LON_E7,
            alt,
        ),
        item(
            MavCmd::MAV_CMD_NAV_WAYPOINT,
            3,
            [0.0, 0.0, 0.0, nan],
            HOME_LAT_E7 + north_e7,
            HOME_LON_E7,
            alt,
        ),
        item(
            MavCmd::MAV_CMD_NAV_LAND,
            3,
            [0.0, 0.0, 0.0, nan],
            HOME_LAT_E7 + north_e7,
            HOME_LON_E7,
            0.0,
        ),
    ]
}

fn acks(msgs: &[MavMessage]) -> Vec<MavMissionResult> {
    msgs.iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_ACK(a) => Some(a.mavtype),
            _ => None,
        })
        .collect()
}

fn requested(msgs: &[MavMessage]) -> Vec<u16> {
    msgs.iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        })
        .collect()
}

/// Uploads `items` as `from`, answering each request; returns every reply.
fn upload(n: &mut Node, from: (u8, u8), items: &[PlanItem], t: MavMissionType) -> Vec<MavMessage> {
    send(n, 0, from, count(items.len() as u16, t));
    let mut all = Vec::new();
    loop {
        let got = replies(n);
        let next = requested(&got);
        let done = !acks(&got).is_empty();
        all.extend(got);
        if done {
            return all;
        }
        assert_eq!(next.len(), 1, "{all:?}");
        send(n, 0, from, wire(&items[usize::from(next[0])], next[0], t));
    }
}

fn download(n: &mut Node, t: MavMissionType) -> Vec<PlanItem> {
    send(
        n,
        1,
        GCS,
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        }),
    );
    let got = replies(n);
    let Some(MavMessage::MISSION_COUNT(c)) = got.first() else {
        panic!("{got:?}");
    };
    (0..c.count)
        .map(|seq| {
            send(
                n,
                1,
                GCS,
                MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                    seq,
                    target_system: 1,
                    target_component: 1,
                    mission_type: t,
                }),
            );
            match replies(n).as_slice() {
                [MavMessage::MISSION_ITEM_INT(m)] => {
                    assert_eq!((m.seq, m.mission_type), (seq, t));
                    assert_eq!((m.target_system, m.target_component), GCS);
                    plan_item(m)
                }
                other => panic!("{other:?}"),
            }
        })
        .collect()
}

fn same(a: &[PlanItem], b: &[PlanItem]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_as(y))
}

#[test]
fn an_upload_is_requested_from_the_uploader_and_downloads_bit_for_bit() {
    let mut n = node();
    let items = plan(10.0, 1_000);
    let got = upload(&mut n, MAVPROXY, &items, MISSION);
    for m in &got {
        if let MavMessage::MISSION_REQUEST_INT(r) = m {
            assert_eq!((r.target_system, r.target_component), MAVPROXY);
        }
    }
    assert_eq!(requested(&got), vec![0, 1, 2]);
    let Some(MavMessage::MISSION_ACK(a)) = got.last() else {
        panic!("{got:?}");
    };
    assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_ne!(a.opaque_id, 0);
    assert!(same(&download(&mut n, MISSION), &items));
    assert!(download(&mut n, FENCE).is_empty());
    let s = n.mission.plan_status(&n.ap);
    assert_eq!((s.total, s.mission_id), (3, a.opaque_id));
    assert_eq!(s.state, MissionState::MISSION_STATE_NOT_STARTED);
}

#[test]
fn a_stalled_upload_is_retried_then_cancelled_and_the_old_plan_stays() {
    let mut n = node();
    let old = plan(5.0, 500);
    upload(&mut n, GCS, &old, MISSION);
    let new = plan(20.0, 3_000);
    send(&mut n, 0, GCS, count(3, MISSION));
    assert_eq!(requested(&replies(&mut n)), vec![0]);
    send(&mut n, 0, GCS, wire(&new[0], 0, MISSION));
    assert_eq!(requested(&replies(&mut n)), vec![1]);
    // Silence: item 1 is asked for again every RETRY_S, MAX_RETRIES times, then cancelled.
    let got = steps(&mut n, RETRY_S * f64::from(MAX_RETRIES + 2));
    assert_eq!(requested(&got), vec![1; MAX_RETRIES as usize]);
    assert_eq!(
        acks(&got),
        vec![MavMissionResult::MAV_MISSION_OPERATION_CANCELLED]
    );
    assert!(same(&download(&mut n, MISSION), &old));
    // A late item from the stalled partner changes nothing.
    send(&mut n, 0, GCS, wire(&new[1], 1, MISSION));
    assert!(replies(&mut n).is_empty());
    assert!(same(&download(&mut n, MISSION), &old));
}

#[test]
fn when_the_wall_time_is_known_a_retry_also_waits_for_it() {
    // At a high speed-up many seconds of simulation pass while a client takes a breath.
    let mut n = node();
    n.set_wall_time(100.0);
    let items = plan(20.0, 3_000);
    send(&mut n, 0, GCS, count(3, MISSION));
    assert_eq!(requested(&replies(&mut n)), vec![0]);
    send(&mut n, 0, GCS, wire(&items[0], 0, MISSION));
    assert_eq!(requested(&replies(&mut n)), vec![1]);
    // Far more than the whole retry budget of simulation time, within one wall RETRY_S:
    // no request again, no cancel.
    n.set_wall_time(100.0 + 0.9 * RETRY_S);
    let got = steps(&mut n, 3.0 * RETRY_S * f64::from(MAX_RETRIES));
    assert!(requested(&got).is_empty(), "{got:?}");
    assert!(acks(&got).is_empty(), "{got:?}");
    // Once RETRY_S of wall time has passed too, item 1 is asked for again, once.
    n.set_wall_time(100.0 + RETRY_S);
    let got = steps(&mut n, RETRY_S * f64::from(MAX_RETRIES));
    assert_eq!(requested(&got), vec![1]);
    // The client answers late, and the upload completes.
    send(&mut n, 0, GCS, wire(&items[1], 1, MISSION));
    assert_eq!(requested(&replies(&mut n)), vec![2]);
    send(&mut n, 0, GCS, wire(&items[2], 2, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_ACCEPTED]
    );
    assert!(same(&download(&mut n, MISSION), &items));
    // Wall time that runs on with the simulation changes nothing of the sim-time budget:
    // silence is cancelled after MAX_RETRIES requests, as without a wall clock.
    send(&mut n, 0, GCS, count(3, MISSION));
    assert_eq!(requested(&replies(&mut n)), vec![0]);
    let mut cancelled = Vec::new();
    let mut wall = 100.0 + RETRY_S;
    for _ in 0..2 * MAX_RETRIES + 4 {
        wall += RETRY_S / 2.0;
        n.set_wall_time(wall);
        cancelled.extend(steps(&mut n, RETRY_S / 2.0));
    }
    assert_eq!(requested(&cancelled), vec![0; MAX_RETRIES as usize]);
    assert_eq!(
        acks(&cancelled),
        vec![MavMissionResult::MAV_MISSION_OPERATION_CANCELLED]
    );
}

#[test]
fn count_zero_clears_and_too_many_items_are_refused_for_lack_of_space() {
    let mut n = node();
    let old = plan(5.0, 500);
    upload(&mut n, GCS, &old, MISSION);
    send(&mut n, 0, GCS, count(65535, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_NO_SPACE]
    );
    send(&mut n, 0, GCS, count(MAX_ITEMS as u16 + 1, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_NO_SPACE]
    );
    assert!(same(&download(&mut n, MISSION), &old));
    send(&mut n, 0, GCS, count(0, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_ACCEPTED]
    );
    assert!(download(&mut n, MISSION).is_empty());
    assert_eq!(
        n.mission.plan_status(&n.ap).state,
        MissionState::MISSION_STATE_NO_MISSION
    );
}

#[test]
fn an_item_from_the_future_ends_the_upload_and_a_duplicate_is_ignored() {
    let mut n = node();
    let old = plan(5.0, 500);
    upload(&mut n, GCS, &old, MISSION);
    let new = plan(20.0, 3_000);
    send(&mut n, 0, GCS, count(3, MISSION));
    replies(&mut n);
    send(&mut n, 0, GCS, wire(&new[0], 0, MISSION));
    replies(&mut n);
    send(&mut n, 0, GCS, wire(&new[0], 0, MISSION));
    assert!(replies(&mut n).is_empty(), "a duplicate is ignored");
    send(&mut n, 0, GCS, wire(&new[2], 2, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_INVALID_SEQUENCE]
    );
    assert!(same(&download(&mut n, MISSION), &old));
}

#[test]
fn another_partner_is_denied_while_an_upload_runs() {
    let mut n = node();
    let items = plan(10.0, 1_000);
    send(&mut n, 0, GCS, count(3, MISSION));
    replies(&mut n);
    send(&mut n, 1, OTHER, count(1, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_DENIED]
    );
    send(&mut n, 1, OTHER, wire(&items[0], 0, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_DENIED]
    );
    send(
        &mut n,
        1,
        OTHER,
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_ALL,
        }),
    );
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_DENIED]
    );
    // Downloads are served to anyone meanwhile (the stored, empty plan).
    assert!(download(&mut n, MISSION).is_empty());
    // The partner carries on undisturbed.
    for seq in 0..3u16 {
        send(&mut n, 0, GCS, wire(&items[usize::from(seq)], seq, MISSION));
    }
    let got = replies(&mut n);
    assert_eq!(acks(&got), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
    assert!(same(&download(&mut n, MISSION), &items));
}

fn refused(n: &mut Node, it: PlanItem) -> MavMissionResult {
    send(n, 0, GCS, count(1, MISSION));
    replies(n);
    send(n, 0, GCS, wire(&it, 0, MISSION));
    match acks(&replies(n)).as_slice() {
        [r] => *r,
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_items_are_refused_with_the_code_that_names_the_problem() {
    use MavMissionResult::*;
    let mut n = node();
    let nan = f32::NAN;
    let wp = |frame, x| item(MavCmd::MAV_CMD_NAV_WAYPOINT, frame, [0.0; 4], x, 0, 10.0);
    assert_eq!(
        refused(
            &mut n,
            item(MavCmd::MAV_CMD_DO_DIGICAM_CONTROL, 2, [0.0; 4], 0, 0, 0.0)
        ),
        MAV_MISSION_UNSUPPORTED
    );
    assert_eq!(refused(&mut n, wp(2, 1)), MAV_MISSION_UNSUPPORTED_FRAME);
    assert_eq!(refused(&mut n, wp(4, 1)), MAV_MISSION_UNSUPPORTED_FRAME);
    assert_eq!(
        refused(&mut n, wp(3, 950_000_000)),
        MAV_MISSION_INVALID_PARAM5_X
    );
    assert_eq!(
        refused(
            &mut n,
            item(
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                3,
                [-1.0, 0.0, 0.0, nan],
                1,
                1,
                5.0
            )
        ),
        MAV_MISSION_INVALID_PARAM1
    );
    assert_eq!(
        refused(
            &mut n,
            item(
                MavCmd::MAV_CMD_DO_SET_PLATES,
                2,
                [0.0, 0.0, 7.0, 0.0],
                0,
                0,
                0.0
            )
        ),
        MAV_MISSION_INVALID_PARAM3
    );
    assert_eq!(
        refused(
            &mut n,
            item(
                MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                0,
                [50.0, 0.0, 0.0, 0.0],
                1,
                1,
                0.0
            )
        ),
        MAV_MISSION_UNSUPPORTED,
        "a fence item is no mission item"
    );
    // A jump past the end is found when the plan is complete.
    assert_eq!(
        refused(
            &mut n,
            item(MavCmd::MAV_CMD_DO_JUMP, 2, [3.0, 1.0, 0.0, 0.0], 0, 0, 0.0)
        ),
        MAV_MISSION_INVALID_PARAM1
    );
    assert!(download(&mut n, MISSION).is_empty());
}

#[test]
fn undecodable_items_are_refused_as_unsupported_command_or_frame() {
    let mut n = node();
    for (known_command, expected) in [
        (false, MavMissionResult::MAV_MISSION_UNSUPPORTED),
        (true, MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME),
    ] {
        send(&mut n, 0, GCS, count(2, MISSION));
        replies(&mut n);
        n.handle(
            0,
            Frame::UndecodableMissionItem {
                header: ground::header(GCS),
                seq: 0,
                command: if known_command { 16 } else { 60_000 },
                frame: if known_command { 200 } else { 3 },
                mission_type: 0,
                target_system: 1,
                target_component: 1,
                known_command,
                known_frame: !known_command,
            },
        );
        assert_eq!(acks(&replies(&mut n)), vec![expected]);
    }
}

#[test]
fn the_float_request_is_unsupported_and_a_missing_item_is_an_invalid_sequence() {
    let mut n = node();
    upload(&mut n, GCS, &plan(5.0, 500), MISSION);
    send(
        &mut n,
        0,
        GCS,
        MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq: 0,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        }),
    );
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_UNSUPPORTED]
    );
    send(
        &mut n,
        0,
        GCS,
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 3,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        }),
    );
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_INVALID_SEQUENCE]
    );
}

#[test]
fn a_lost_final_ack_is_sent_again_when_the_last_item_is_repeated() {
    let mut n = node();
    let items = plan(5.0, 500);
    upload(&mut n, GCS, &items, MISSION);
    send(&mut n, 0, GCS, wire(&items[2], 2, MISSION));
    assert_eq!(
        acks(&replies(&mut n)),
        vec![MavMissionResult::MAV_MISSION_ACCEPTED]
    );
}

#[test]
fn set_current_answers_mission_current_with_that_item_at_once() {
    let mut n = node();
    upload(&mut n, GCS, &plan(5.0, 500), MISSION);
    steps(&mut n, 0.01);
    let set = |seq| {
        MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
        })
    };
    send(&mut n, 0, GCS, set(2));
    let got = out(&mut n);
    let current: Vec<_> = got
        .iter()
        .filter_map(|(d, m)| match m {
            MavMessage::MISSION_CURRENT(c) => Some((*d, c.seq, c.total)),
            _ => None,
        })
        .collect();
    assert_eq!(current, vec![(Dest::All, 2, 3)]);
    // An item that does not exist: a STATUSTEXT says so, the current item stays.
    send(&mut n, 0, GCS, set(7));
    let got = out(&mut n);
    assert!(
        got.iter()
            .any(|(_, m)| matches!(m, MavMessage::STATUSTEXT(_)))
    );
    assert!(
        !got.iter()
            .any(|(_, m)| matches!(m, MavMessage::MISSION_CURRENT(_)))
    );
    assert_eq!(n.autopilot().mission().current(), 2);
}

#[test]
fn a_fence_polygon_must_have_the_vertices_it_announces() {
    let mut n = node();
    let v = |x, y, count: f32| {
        item(
            MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            0,
            [count, 0.0, 0.0, 0.0],
            x,
            y,
            0.0,
        )
    };
    let short = [
        v(HOME_LAT_E7, HOME_LON_E7, 4.0),
        v(HOME_LAT_E7 + 1000, HOME_LON_E7, 4.0),
        v(HOME_LAT_E7, HOME_LON_E7 + 1000, 4.0),
    ];
    let got = upload(&mut n, GCS, &short, FENCE);
    assert_eq!(
        acks(&got),
        vec![MavMissionResult::MAV_MISSION_INVALID_PARAM1]
    );
    assert!(download(&mut n, FENCE).is_empty());
    let good = [
        v(HOME_LAT_E7 - 1000, HOME_LON_E7 - 1000, 3.0),
        v(HOME_LAT_E7 + 1000, HOME_LON_E7, 3.0),
        v(HOME_LAT_E7, HOME_LON_E7 + 1000, 3.0),
    ];
    let got = upload(&mut n, GCS, &good, FENCE);
    assert_eq!(acks(&got), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
    assert!(same(&download(&mut n, FENCE), &good));
    assert_ne!(n.mission.plan_status(&n.ap).fence_id, 0);
}

#[test]
fn a_flown_mission_reports_each_item_reached_and_ends_complete() {
    let mut n = node();
    // 5 m north at 3 m, then land there.
    upload(&mut n, GCS, &plan(3.0, 450), MISSION);
    let arm = ground::command_long(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
    send(&mut n, 0, GCS, arm);
    let acked: Vec<_> = out(&mut n)
        .into_iter()
        .filter_map(|(_, m)| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
        .collect();
    assert_eq!(acked, vec![MavResult::MAV_RESULT_ACCEPTED]);
    assert!(n.autopilot().armed());
    let got = steps(&mut n, 40.0);
    let reached: Vec<u16> = got
        .iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_ITEM_REACHED(r) => Some(r.seq),
            _ => None,
        })
        .collect();
    assert_eq!(reached, vec![0, 1, 2]);
    let states: Vec<MissionState> = got
        .iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_CURRENT(c) => Some(c.mission_state),
            _ => None,
        })
        .collect();
    assert_eq!(states.first(), Some(&MissionState::MISSION_STATE_ACTIVE));
    assert_eq!(
        states.last(),
        Some(&MissionState::MISSION_STATE_NOT_STARTED)
    );
    assert!(states.contains(&MissionState::MISSION_STATE_COMPLETE));
    assert!(!n.autopilot().armed(), "disarmed after landing");
}

#[test]
fn plans_given_at_start_are_checked_like_an_upload() {
    let mut n = node();
    let mut plans = PlanSet {
        mission: plan(5.0, 500),
        ..PlanSet::default()
    };
    n.load_plans(&plans).unwrap();
    assert!(same(&download(&mut n, MISSION), &plans.mission));
    plans.mission[1].frame = 2;
    let e = n.load_plans(&plans).unwrap_err();
    assert_eq!((e.plan, e.seq), ("mission", 1));
    assert_eq!(
        e.error.code,
        MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
    );
    assert!(e.to_string().starts_with("mission item 1: frame 2"), "{e}");
}
