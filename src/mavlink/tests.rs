//! The node as a client sees it, without sockets: frames in, queued messages out.

use super::command::client::{acks, command, node, send};
use super::*;
use crate::mavlink::codec::{Decoder, encode_raw_command_ack};
use crate::mavlink::dialect::{
    FailureUnit, HEARTBEAT_DATA, MavCmd, MavMessage, MavParamError, MavParamType, MavResult,
    MavSysStatusSensor, PARAM_SET_DATA, PLATE_SETPOINT_DATA, SET_ATTITUDE_TARGET_DATA,
    SETUP_SIGNING_DATA,
};

fn gcs() -> MavHeader {
    ground::header(ground::GCS)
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
    // The estimator notices: its position is invalid once it has dead-reckoned for
    // EKF2_NOAID_TOUT (5 s) without GPS.
    let mut steps = 0;
    while prearm_healthy(&mut n) {
        n.step();
        n.drain().for_each(drop);
        steps += 1;
        assert!(steps < 10_000, "the position stayed valid without GPS");
    }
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
    // GPS fusion restarts, and the position counts again after PX4's second of probation.
    let mut steps = 0;
    while !prearm_healthy(&mut n) {
        n.step();
        n.drain().for_each(drop);
        steps += 1;
        assert!(
            steps < 10_000,
            "the position did not come back with the GPS"
        );
    }
    send(&mut n, arm_command());
    assert!(n.autopilot().armed());
    assert!(prearm_healthy(&mut n));
}
