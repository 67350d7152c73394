//! The node as a client sees it, without sockets: frames in, queued messages out.

use super::*;
use crate::mavlink::codec::{Decoder, encode_raw_command_ack};

fn node() -> Node {
    test_node(ParamSet::default(), 1)
}

fn gcs() -> MavHeader {
    ground::header(ground::GCS)
}

fn send(n: &mut Node, msg: MavMessage) {
    n.handle(0, ground::frame(msg));
}

fn command(cmd: MavCmd, p: [f32; 7], target: (u8, u8)) -> MavMessage {
    ground::command_long_to(target, cmd, p)
}

fn acks(n: &mut Node) -> Vec<COMMAND_ACK_DATA> {
    n.drain()
        .filter_map(|q| match q.item {
            Outgoing::Msg(MavMessage::COMMAND_ACK(a)) => Some(a),
            _ => None,
        })
        .collect()
}

#[test]
fn every_command_gets_exactly_one_ack_addressed_to_its_sender() {
    let mut n = node();
    let cases = [
        (
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [30.0, 1e5, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            MavCmd::MAV_CMD_DO_SET_PLATES,
            [0.05, f32::NAN, f32::NAN, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            MavCmd::MAV_CMD_DO_SET_PLATES,
            [0.5, f32::NAN, f32::NAN, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN],
        ),
        (
            MavCmd::MAV_CMD_DO_SET_SERVO,
            [1.0, 1500.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
    ];
    for (cmd, p) in cases {
        send(&mut n, command(cmd, p, (1, 1)));
        let a = acks(&mut n);
        assert_eq!(a.len(), 1, "{cmd:?}");
        assert_eq!(a[0].command, cmd);
        assert_eq!((a[0].target_system, a[0].target_component), (255, 190));
    }
    // The servo command is not something this vehicle does.
    send(
        &mut n,
        command(MavCmd::MAV_CMD_DO_SET_SERVO, [0.0; 7], (1, 0)),
    );
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_UNSUPPORTED);
    // Plates beyond their travel are refused.
    send(
        &mut n,
        command(
            MavCmd::MAV_CMD_DO_SET_PLATES,
            [0.5, 0.0, f32::NAN, 0.0, 0.0, 0.0, 0.0],
            (1, 1),
        ),
    );
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
}

#[test]
fn commands_for_another_system_or_component_are_ignored() {
    let mut n = node();
    for target in [(2, 1), (1, 2), (7, 0)] {
        send(
            &mut n,
            command(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                target,
            ),
        );
        assert!(acks(&mut n).is_empty(), "{target:?}");
    }
    assert!(!n.autopilot().armed());
    assert_eq!(n.counters().not_for_us, 3);
}

#[test]
fn an_unknown_command_id_is_answered_unsupported_on_the_wire() {
    let mut n = node();
    n.handle(
        0,
        Frame::UndecodableCommand {
            header: gcs(),
            command: 65000,
            target_system: 1,
            target_component: 1,
            known_command: false,
        },
    );
    let out: Vec<Queued> = n.drain().collect();
    assert_eq!(out.len(), 1);
    let Outgoing::RawAck {
        command, result, ..
    } = out[0].item
    else {
        panic!("{:?}", out[0]);
    };
    assert_eq!(
        (command, result),
        (65000, MavResult::MAV_RESULT_UNSUPPORTED)
    );
    // And the bytes it becomes carry that id.
    let mut bytes = Vec::new();
    encode_raw_command_ack(&mut bytes, n.header(), command, result, 255, 190);
    assert_eq!(u16::from_le_bytes([bytes[10], bytes[11]]), 65000);
    let mut d = Decoder::new();
    d.push(&bytes);
    assert!(d.next_frame().is_some(), "the raw ack passes its CRC");
}

#[test]
fn a_param_set_of_the_wrong_type_or_range_changes_nothing_and_says_why() {
    let mut n = node();
    let set = |name: &str, value: f32, ty: MavParamType| {
        let mut id = [0u8; 16];
        id[..name.len()].copy_from_slice(name.as_bytes());
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: id.into(),
            param_type: ty,
        })
    };
    let before = n.autopilot().params().clone();
    send(
        &mut n,
        set("SV_ALT_P", 3.0, MavParamType::MAV_PARAM_TYPE_INT32),
    );
    send(
        &mut n,
        set("SV_PLATE_TRAVEL", 9.0, MavParamType::MAV_PARAM_TYPE_REAL32),
    );
    send(
        &mut n,
        set("NO_SUCH_PARAM", 1.0, MavParamType::MAV_PARAM_TYPE_REAL32),
    );
    let out: Vec<MavMessage> = n
        .drain()
        .filter_map(|q| match q.item {
            Outgoing::Msg(m) => Some(m),
            Outgoing::RawAck { .. } => None,
        })
        .collect();
    let errors: Vec<MavParamError> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::PARAM_ERROR(e) => Some(e.error),
            _ => None,
        })
        .collect();
    assert_eq!(
        errors,
        [
            MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH,
            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
            MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST
        ]
    );
    // The two known parameters had their unchanged value echoed.
    let echoed = out
        .iter()
        .filter(|m| matches!(m, MavMessage::PARAM_VALUE(_)))
        .count();
    assert_eq!(echoed, 2);
    assert_eq!(n.autopilot().params(), &before);
    // A good set takes effect and is echoed.
    send(
        &mut n,
        set("SV_ALT_P", 9.0, MavParamType::MAV_PARAM_TYPE_REAL32),
    );
    assert_eq!(n.autopilot().params().alt_p, 9.0);
}

#[test]
fn telemetry_streams_at_its_default_rates_from_the_first_step() {
    let mut n = node();
    let mut counts = std::collections::HashMap::new();
    // Steps end at 1 ms … 1.999 s: streams are due at 0, then every interval.
    for _ in 0..1999 {
        n.step();
        for q in n.drain() {
            if let Outgoing::Msg(m) = q.item {
                *counts.entry(m.message_id()).or_insert(0) += 1;
            }
        }
    }
    assert_eq!(counts[&0], 2, "HEARTBEAT at 1 Hz, the first at t = 0");
    assert_eq!(counts[&30], 100, "ATTITUDE at 50 Hz");
    assert_eq!(counts[&53100], 20, "PLATE_STATUS at 10 Hz");
}

#[test]
fn a_stream_of_bad_plate_setpoints_is_reported_as_a_bad_setpoint_once_a_second() {
    let mut n = node();
    let plates = |ep1: f32, mode: u8| {
        MavMessage::PLATE_SETPOINT(PLATE_SETPOINT_DATA {
            target_system: 1,
            target_component: 1,
            ep1,
            ep2: f32::NAN,
            mode,
        })
    };
    n.drain().for_each(drop);
    // 50 Hz for 2.5 s: one notice at 0, 1 and 2 s.
    let mut texts = Vec::new();
    for _ in 0..125 {
        send(&mut n, plates(0.5, 255));
        texts.extend(setpoint_notices(&mut n));
        for _ in 0..20 {
            n.step();
        }
    }
    assert_eq!(texts, ["Setpoint ignored: EP1 0.500 m beyond +-0.150 m"; 3]);
    for (bad, why) in [
        (plates(f32::INFINITY, 255), "EP1 inf is not finite"),
        (plates(f32::NEG_INFINITY, 255), "EP1 -inf is not finite"),
        (plates(0.1, 7), "7 is not a plate mode"),
    ] {
        send(&mut n, bad);
        assert_eq!(
            setpoint_notices(&mut n),
            [format!("Setpoint ignored: {why}")]
        );
    }
    assert_eq!(n.counters().setpoints_ignored, 128);
    assert_eq!(
        n.autopilot().plate_setpoint().pos_m,
        [0.0; 2],
        "nothing applied"
    );
    // A good one is applied, and says nothing.
    send(&mut n, plates(0.1, 255));
    assert!(setpoint_notices(&mut n).is_empty());
    assert_eq!(n.autopilot().plate_setpoint().pos_m[0], 0.1_f32 as f64);
}

/// ATTITUDE messages each of `n`'s links gets over the next `steps` steps.
fn attitudes_per_link(n: &mut Node, steps: usize) -> [usize; 2] {
    let mut counts = [0; 2];
    for _ in 0..steps {
        n.step();
        for q in n.drain() {
            if let (Dest::Link(l), Outgoing::Msg(MavMessage::ATTITUDE(_))) = (q.dest, q.item) {
                counts[l] += 1;
            }
        }
    }
    counts
}

#[test]
fn a_reboot_starts_every_links_streams_again_at_their_default_rates() {
    let mut n = test_node(ParamSet::default(), 2);
    let interval = |us: f32| {
        command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [30.0, us, 0.0, 0.0, 0.0, 0.0, 0.0],
            (1, 1),
        )
    };
    send(&mut n, interval(1e6));
    n.handle(1, ground::frame(interval(-1.0)));
    n.drain().for_each(drop);
    assert_eq!(attitudes_per_link(&mut n, 999), [1, 0], "1 Hz and off");

    let reboot = command(
        MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        (1, 1),
    );
    send(&mut n, reboot);
    let ack = acks(&mut n);
    assert_eq!(ack[0].result, MavResult::MAV_RESULT_ACCEPTED, "{ack:?}");
    assert_eq!(attitudes_per_link(&mut n, 999), [50, 50], "50 Hz on both");

    // Asking for nothing (param1 = 0) is no reboot and keeps the rates.
    send(&mut n, interval(1e6));
    let nothing = command(MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, [0.0; 7], (1, 1));
    send(&mut n, nothing);
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(attitudes_per_link(&mut n, 999), [1, 50]);
}

#[test]
fn a_quiet_link_streams_nothing_and_stays_quiet_after_a_reboot() {
    let mut n = test_node(ParamSet::default(), 1);
    n.add_quiet_link();
    assert_eq!(attitudes_per_link(&mut n, 999), [50, 0]);
    let reboot = command(
        MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        (1, 1),
    );
    n.handle(1, ground::frame(reboot));
    let ack = acks(&mut n);
    assert_eq!(ack[0].result, MavResult::MAV_RESULT_ACCEPTED, "{ack:?}");
    assert_eq!(attitudes_per_link(&mut n, 999), [50, 0]);
}

/// `msg` from the ground station as bytes signed by `signer` (on link 0), then decoded
/// again, as the transport hands it over.
fn signed(signer: &mut signing::Signing, msg: &MavMessage) -> (Frame, Option<Signature>) {
    let mut bytes = Vec::new();
    codec::encode(&mut bytes, gcs(), msg);
    signer.sign(&mut bytes, 0, 0, 0);
    let mut d = Decoder::new();
    d.push(&bytes);
    let frame = d.next_frame().expect("a frame");
    (frame, d.last_signature())
}

fn arm_command() -> MavMessage {
    command(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        (1, 1),
    )
}

#[test]
fn with_a_signing_key_an_unsigned_arm_is_ignored_and_a_signed_one_obeyed() {
    let key = SecretKey::new([0x42; 32]);
    let mut n = node();
    n.set_signing_key(key.clone());
    send(&mut n, arm_command());
    assert!(acks(&mut n).is_empty());
    assert!(!n.autopilot().armed());
    assert_eq!(n.signing_counters().unsigned, 1);

    let mut wrong = signing::Signing::new(Some(SecretKey::new([0x43; 32])), 0);
    let (frame, sig) = signed(&mut wrong, &arm_command());
    n.receive(0, frame, sig);
    assert!(acks(&mut n).is_empty());
    assert_eq!(n.signing_counters().bad_signature, 1);

    let mut gcs_signer = signing::Signing::new(Some(key), 0);
    let (frame, sig) = signed(&mut gcs_signer, &arm_command());
    n.receive(0, frame.clone(), sig.clone());
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
    assert!(n.autopilot().armed());
    // The same signed bytes again are a replay.
    n.receive(0, frame, sig);
    assert!(acks(&mut n).is_empty());
    assert_eq!(n.signing_counters().stale, 1);
}

#[test]
fn everything_the_vehicle_sends_is_signed_once_a_key_is_installed() {
    let mut n = node();
    let mut bytes = Vec::new();
    codec::encode(
        &mut bytes,
        n.header(),
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
    );
    let unsigned_len = bytes.len();
    n.sign(&mut bytes, 0, 0);
    assert_eq!(bytes.len(), unsigned_len, "no key: left as it is");
    n.set_signing_key(SecretKey::new([9; 32]));
    n.sign(&mut bytes, 0, 0);
    assert_eq!(bytes.len(), unsigned_len + 13);
    // A peer with the key accepts it.
    let mut d = Decoder::new();
    d.push(&bytes);
    assert!(d.next_frame().is_some());
    let mut peer = signing::Signing::new(Some(SecretKey::new([9; 32])), 0);
    assert_eq!(
        peer.check(false, d.last_signature().as_ref()),
        signing::Verdict::Accept
    );
}

#[test]
fn setup_signing_installs_a_key_once_and_only_a_signed_one_changes_it() {
    let mut n = node();
    let setup = |key: [u8; 32]| {
        MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
            initial_timestamp: 0,
            target_system: 1,
            target_component: 1,
            secret_key: key,
        })
    };
    send(&mut n, setup([1; 32]));
    assert!(n.signing_required());
    // An unsigned attempt to replace it is ignored.
    send(&mut n, setup([2; 32]));
    let mut old = signing::Signing::new(Some(SecretKey::new([1; 32])), 0);
    let (frame, sig) = signed(&mut old, &arm_command());
    n.receive(0, frame, sig);
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
    // Signed with the current key, an all-zero key turns signing off.
    let (frame, sig) = signed(&mut old, &setup([0; 32]));
    n.receive(0, frame, sig);
    assert!(!n.signing_required());
}

/// SET_ATTITUDE_TARGET asking for a thrust fraction outside 0 … 1 (refused with that reason).
fn bad_thrust(thrust: f32) -> MavMessage {
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q: [1.0, 0.0, 0.0, 0.0],
        thrust,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

fn setpoint_notices(n: &mut Node) -> Vec<String> {
    n.drain()
        .filter_map(|q| match q.item {
            Outgoing::Msg(MavMessage::STATUSTEXT(s)) => Some(s.text.to_str().ok()?.to_string()),
            _ => None,
        })
        .filter(|t| t.starts_with("Setpoint ignored"))
        .collect()
}

#[test]
fn a_stream_of_bad_setpoints_is_reported_once_a_second_per_reason() {
    let mut n = node();
    n.drain().for_each(drop);
    // 50 Hz of the same bad setpoint for 2.5 s: one notice at 0, 1 and 2 s.
    let mut texts = Vec::new();
    for _ in 0..125 {
        send(&mut n, bad_thrust(2.0));
        texts.extend(setpoint_notices(&mut n));
        for _ in 0..20 {
            n.step();
        }
    }
    assert_eq!(texts.len(), 3, "{texts:?}");
    assert!(
        texts.iter().all(|t| t.contains("thrust 2 is outside")),
        "{texts:?}"
    );
    // Another reason is told at once, and so is the first one again after it.
    send(&mut n, bad_thrust(-3.0));
    send(&mut n, bad_thrust(2.0));
    send(&mut n, bad_thrust(2.0));
    let texts = setpoint_notices(&mut n);
    assert_eq!(texts.len(), 2, "{texts:?}");
    assert!(
        texts[0].contains("thrust -3") && texts[1].contains("thrust 2"),
        "{texts:?}"
    );
    // Every one of them was counted.
    assert_eq!(n.counters().setpoints_ignored, 128);
}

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
    for us in [-1.0, 10e6] {
        send(
            &mut n,
            command(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [0.0, us, 0.0, 0.0, 0.0, 0.0, 0.0],
                (1, 1),
            ),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
    }
    // The streams that are off until asked, on.
    for id in [65.0, 105.0, 331.0, 436.0] {
        send(
            &mut n,
            command(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [id, 1e5, 0.0, 0.0, 0.0, 0.0, 0.0],
                (1, 1),
            ),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
    }
    let before = kinds_on_link_0(&mut n, 2000);
    for id in [0, 65, 105, 331, 436] {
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
    assert_eq!(kinds_on_link_0(&mut n, 3000), [0], "only HEARTBEAT is left");
}

#[test]
fn set_mission_current_answers_as_its_definition_says_and_no_mission_is_a_total_of_65535() {
    let mut n = node();
    let request = command(
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        [42.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        (1, 1),
    );
    send(&mut n, request);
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
        command(
            MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
            [seq, reset, 0.0, 0.0, 0.0, 0.0, 0.0],
            (1, 1),
        )
    };
    // No item 0 without a mission: out of range is FAILED.
    send(&mut n, set_current(0.0, 0.0));
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_FAILED);
    // A reset flag other than 0 or 1 is an invalid parameter.
    send(&mut n, set_current(0.0, 5.0));
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
}

#[test]
fn a_command_int_position_in_a_local_frame_is_unsupported_not_read_as_degrees() {
    let mut n = node();
    let home = n.autopilot().home();
    let reposition = |frame: MavFrame, x: i32, y: i32| {
        MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: f32::NAN,
            param2: f32::NAN,
            param3: f32::NAN,
            param4: f32::NAN,
            x,
            y,
            z: 10.0,
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            target_system: 1,
            target_component: 1,
            frame,
            current: 0,
            autocontinue: 0,
        })
    };
    for frame in [
        MavFrame::MAV_FRAME_LOCAL_NED,
        MavFrame::MAV_FRAME_BODY_FRD,
        MavFrame::MAV_FRAME_MISSION,
    ] {
        send(&mut n, reposition(frame, 30, 0));
        let a = acks(&mut n);
        assert_eq!(
            a[0].result,
            MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
            "{frame:?}"
        );
    }
    // In a global frame the same command is read, and refused on the ground for what it is.
    let (lat, lon) = ((home.lat_deg * 1e7) as i32, (home.lon_deg * 1e7) as i32);
    send(
        &mut n,
        reposition(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, lat, lon),
    );
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
}

/// The PREARM_CHECK health bit of the SYS_STATUS `n` sends when asked.
fn prearm_healthy(n: &mut Node) -> bool {
    let request = command(
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        (1, 1),
    );
    send(n, request);
    let status = n
        .drain()
        .find_map(|q| match q.item {
            Outgoing::Msg(MavMessage::SYS_STATUS(s)) => Some(s),
            _ => None,
        })
        .expect("SYS_STATUS");
    assert!(
        status
            .onboard_control_sensors_present
            .contains(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK)
    );
    status
        .onboard_control_sensors_health
        .contains(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK)
}

#[test]
fn the_prearm_health_bit_says_whether_the_vehicle_would_arm() {
    let mut n = test_node(
        ParamSet {
            failure_en: 1,
            ..ParamSet::default()
        },
        1,
    );
    assert!(prearm_healthy(&mut n), "ready on the ground at boot");
    let gps = FailureUnit::FAILURE_UNIT_SENSOR_GPS as u32 as f32;
    // No GPS: POSCTL cannot arm, and the bit says so before anyone tries.
    send(
        &mut n,
        command(
            MavCmd::MAV_CMD_INJECT_FAILURE,
            [gps, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            (1, 1),
        ),
    );
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
    n.step();
    n.drain().for_each(drop);
    assert!(!prearm_healthy(&mut n));
    send(&mut n, arm_command());
    assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_DENIED);
    // GPS back: ready again, and armed it stays healthy.
    send(
        &mut n,
        command(
            MavCmd::MAV_CMD_INJECT_FAILURE,
            [gps, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            (1, 1),
        ),
    );
    n.step();
    n.drain().for_each(drop);
    assert!(prearm_healthy(&mut n));
    send(&mut n, arm_command());
    assert!(n.autopilot().armed());
    assert!(prearm_healthy(&mut n));
}

#[test]
fn flight_termination_is_advertised_and_no_onboard_computer_can_be_rebooted() {
    let MavMessage::AUTOPILOT_VERSION(v) = command::autopilot_version() else {
        panic!("not AUTOPILOT_VERSION")
    };
    assert!(
        v.capabilities
            .contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION)
    );
    let mut n = node();
    for (p2, result) in [
        (1.0, MavResult::MAV_RESULT_UNSUPPORTED),
        (3.0, MavResult::MAV_RESULT_UNSUPPORTED),
        (0.0, MavResult::MAV_RESULT_ACCEPTED),
    ] {
        send(
            &mut n,
            command(
                MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
                [0.0, p2, 0.0, 0.0, 0.0, 0.0, 0.0],
                (1, 1),
            ),
        );
        assert_eq!(acks(&mut n)[0].result, result, "param2 = {p2}");
    }
}

#[test]
fn protocol_version_and_the_global_origin_are_answered() {
    let mut n = node();
    let mut got = Vec::new();
    for (cmd, p1) in [
        (MavCmd::MAV_CMD_REQUEST_PROTOCOL_VERSION, 1.0),
        (MavCmd::MAV_CMD_REQUEST_MESSAGE, 300.0),
        (MavCmd::MAV_CMD_REQUEST_MESSAGE, 49.0),
    ] {
        send(
            &mut n,
            command(cmd, [p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 1)),
        );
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
    assert_eq!(origin.latitude, (home.lat_deg * 1e7).round() as i32);
    assert_eq!(origin.altitude, (home.alt_amsl_m * 1e3).round() as i32);
}

#[test]
fn a_terrain_altitude_is_measured_from_the_ground_not_from_home() {
    let mut n = node();
    let boot = n.autopilot().home();
    let set_home = |frame: MavFrame, z: f32| {
        MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: 0.0,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            x: (boot.lat_deg * 1e7) as i32,
            y: (boot.lon_deg * 1e7) as i32,
            z,
            command: MavCmd::MAV_CMD_DO_SET_HOME,
            target_system: 1,
            target_component: 1,
            frame,
            current: 0,
            autocontinue: 0,
        })
    };
    for _ in 0..2 {
        send(
            &mut n,
            set_home(MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 2.0),
        );
        assert_eq!(acks(&mut n)[0].result, MavResult::MAV_RESULT_ACCEPTED);
        let h = n.autopilot().home().alt_amsl_m;
        assert!((h - (boot.alt_amsl_m + 2.0)).abs() < 1e-3, "{h}");
    }
    // Relative to home, the same z stacks up.
    send(
        &mut n,
        set_home(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 2.0),
    );
    acks(&mut n);
    let h = n.autopilot().home().alt_amsl_m;
    assert!((h - (boot.alt_amsl_m + 4.0)).abs() < 1e-3, "{h}");
}
