//! The live view's requests, fuzzed: bytes → the page's JSON request → the MAVLink message it
//! becomes → a vehicle, which must keep the same invariants as for any inbound frame.
//!
//! A request the view refuses must be refused with a reason and send nothing; one it accepts
//! must become a message addressed to the vehicle that decodes again.

use crate::{check_outbox, check_params, check_state};
use svquad::mavlink::codec::{Decoder, encode};
use svquad::mavlink::dialect::mavlink_core::MavHeader;
use svquad::mavlink::{Node, NodeConfig};
use svquad::web::control::{Order, Request, Target, order};

/// Requests the fuzzer starts from: every operation, and a few bad ones.
pub const SEEDS: [&str; 14] = [
    r#"{"id":1,"op":"arm"}"#,
    r#"{"id":2,"op":"disarm"}"#,
    r#"{"id":3,"op":"takeoff","alt_m":5}"#,
    r#"{"id":4,"op":"land"}"#,
    r#"{"id":5,"op":"rtl"}"#,
    r#"{"id":6,"op":"hold"}"#,
    r#"{"id":7,"op":"mode","mode":"POSCTL"}"#,
    r#"{"id":8,"op":"goto","n_m":10,"e_m":-5,"alt_m":8}"#,
    r#"{"id":9,"op":"plates","ep1_m":0.1,"ep2_m":-0.05}"#,
    r#"{"id":10,"op":"plate_mode","mode":"assist"}"#,
    r#"{"id":11,"op":"select","vehicle":0}"#,
    r#"{"id":12,"op":"plates","ep1_m":1e300}"#,
    r#"{"id":13,"op":"goto","n_m":1e308,"e_m":1e308}"#,
    r#"{"op":"mode","mode":"AUTO.MISSION","vehicle":18446744073709551615}"#,
];

/// Runs one input: the request (if it parses) sent to a vehicle on the ground, then 200 steps.
pub fn run(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let req = match Request::parse(text) {
        Ok(r) => r,
        Err(refused) => {
            assert!(
                !refused.to_string().is_empty(),
                "a refusal without a reason"
            );
            return;
        }
    };
    let target = Target {
        sysid: 1,
        home_alt_m: svquad::vehicle::geo::DEFAULT_HOME.alt_amsl_m,
        origin: svquad::vehicle::geo::DEFAULT_HOME,
        alt_amsl_m: svquad::vehicle::geo::DEFAULT_HOME.alt_amsl_m,
    };
    let msg = match order(&req.op, &target) {
        Ok(Order::Command(m) | Order::Message(m)) => m,
        Err(why) => {
            assert!(!why.to_string().is_empty(), "a refusal without a reason");
            return;
        }
    };
    let mut buf = Vec::new();
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    encode(&mut buf, header, &msg);
    let mut decoder = Decoder::new();
    decoder.push_datagram(&buf);
    let frame = decoder
        .next_frame()
        .expect("the message a request becomes decodes again");
    let mut node = Node::new(NodeConfig::default());
    node.add_link();
    node.handle(0, frame);
    let mut scratch = Vec::new();
    for _ in 0..200 {
        node.step();
        check_state(&node);
    }
    check_params(&node);
    check_outbox(&mut node, &mut scratch);
}
