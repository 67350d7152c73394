//! Property tests of the parameter and mission microservices: random traffic from one or two
//! clients, interleaved with steps, checked frame by frame against small models of what the
//! vehicle must answer and keep.

use super::dialect::{
    MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
    MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA, MavCmd, MavFrame, MavMessage,
    MavMissionResult, MavMissionType, MavParamType, PARAM_REQUEST_LIST_DATA,
    PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
};
use super::ground::{self, GCS};
use super::mission_protocol::{MAX_RETRIES, RETRY_S};
use super::{Dest, Node, Outgoing};
use crate::mavlink::mission_files::PlanItem;
use crate::params::{DEFS, ParamSet, ParamType, ParamValue};
use crate::vehicle::mission::MAX_ITEMS;
use proptest::prelude::*;
use proptest::test_runner::Config;

/// Cases per property: enough to find the interesting interleavings, few enough that the
/// suite runs in seconds (`cargo test --release`).
fn config(cases: u32) -> Config {
    Config {
        cases,
        // A failure prints its minimal input; no regression files in the source tree.
        failure_persistence: None,
        ..Config::default()
    }
}

/// `msg` from `from` on `link`; returns everything the vehicle queued in answer.
fn send(n: &mut Node, link: usize, from: (u8, u8), msg: MavMessage) -> Vec<(Dest, MavMessage)> {
    n.handle(link, ground::frame_from(from, msg));
    queued(n)
}

fn queued(n: &mut Node) -> Vec<(Dest, MavMessage)> {
    n.drain()
        .filter_map(|q| match q.item {
            Outgoing::Msg(m) => Some((q.dest, m)),
            Outgoing::RawAck { .. } => None,
        })
        .collect()
}

/// `count` steps; returns everything queued meanwhile.
fn steps(n: &mut Node, count: usize) -> Vec<(Dest, MavMessage)> {
    let mut got = Vec::new();
    for _ in 0..count {
        n.step();
        got.extend(queued(n));
    }
    got
}

// ----- Parameters -----

/// One thing a client does to the parameter service.
#[derive(Clone, Debug)]
enum ParamOp {
    /// PARAM_SET of the 16-byte field `id` to `value` sent as `ty`, addressed to `target`.
    Set {
        id: [u8; 16],
        value: f32,
        ty: MavParamType,
        target: u8,
    },
    /// PARAM_REQUEST_READ by name (index -1).
    ReadName { id: [u8; 16] },
    /// PARAM_REQUEST_READ by index (empty name).
    ReadIndex { index: i16 },
    /// PARAM_REQUEST_LIST.
    List,
    /// Steps (time for a list download).
    Step { count: usize },
}

fn id_field(bytes: &[u8]) -> [u8; 16] {
    let mut id = [0u8; 16];
    let n = bytes.len().min(16);
    id[..n].copy_from_slice(&bytes[..n]);
    id
}

fn known_name() -> impl Strategy<Value = &'static str> {
    prop::sample::select(DEFS.iter().map(|d| d.name).collect::<Vec<_>>())
}

/// Names: declared ones (some exactly 16 characters, so without a NUL), their prefixes, longer
/// names cut to 16 bytes, a declared name followed by a NUL and junk, random bytes.
fn param_id() -> impl Strategy<Value = [u8; 16]> {
    prop_oneof![
        6 => known_name().prop_map(|n| id_field(n.as_bytes())),
        1 => (known_name(), "[A-Z0-9_]{1,8}")
            .prop_map(|(n, s)| id_field(format!("{n}{s}").as_bytes())),
        1 => (known_name(), 0usize..16)
            .prop_map(|(n, k)| id_field(&n.as_bytes()[..k.min(n.len())])),
        1 => (known_name(), "[A-Z]{1,4}")
            .prop_map(|(n, s)| id_field(format!("{n}\0{s}").as_bytes())),
        1 => "[A-Z0-9_]{16}".prop_map(|s| id_field(s.as_bytes())),
        1 => prop::array::uniform16(any::<u8>()),
    ]
}

/// Wire values of every kind: special floats, random bit patterns, plain numbers, integers
/// sent byte-wise (as INT32 parameters travel).
fn wire_value() -> impl Strategy<Value = f32> {
    prop_oneof![
        prop::sample::select(vec![
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            0.0,
            -0.0,
        ]),
        any::<u32>().prop_map(f32::from_bits),
        -2000.0f32..2000.0,
        (-10i32..100_000).prop_map(|i| f32::from_bits(i as u32)),
        (-10i32..100).prop_map(|i| i as f32),
    ]
}

/// A declared parameter set to a value inside its range, with its own wire type.
fn valid_set() -> impl Strategy<Value = ParamOp> {
    (0..DEFS.len(), 0.0f64..=1.0).prop_map(|(i, frac)| {
        let d = &DEFS[i];
        let v = d.min + frac * (d.max - d.min);
        let (value, ty) = match d.kind {
            ParamType::Real => (v as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
            ParamType::Int => (
                f32::from_bits(v.round() as i32 as u32),
                MavParamType::MAV_PARAM_TYPE_INT32,
            ),
        };
        ParamOp::Set {
            id: id_field(d.name.as_bytes()),
            value,
            ty,
            target: 1,
        }
    })
}

fn param_op() -> impl Strategy<Value = ParamOp> {
    let ty = prop_oneof![
        4 => Just(MavParamType::MAV_PARAM_TYPE_REAL32),
        4 => Just(MavParamType::MAV_PARAM_TYPE_INT32),
        1 => prop::sample::select(vec![
            MavParamType::MAV_PARAM_TYPE_UINT8,
            MavParamType::MAV_PARAM_TYPE_INT16,
            MavParamType::MAV_PARAM_TYPE_UINT32,
            MavParamType::MAV_PARAM_TYPE_REAL64,
        ]),
    ];
    let target = prop_oneof![8 => Just(1u8), 1 => Just(0u8), 1 => Just(2u8)];
    prop_oneof![
        4 => valid_set(),
        6 => (param_id(), wire_value(), ty, target)
            .prop_map(|(id, value, ty, target)| ParamOp::Set { id, value, ty, target }),
        2 => param_id().prop_map(|id| ParamOp::ReadName { id }),
        2 => prop_oneof![Just(-1i16), 0i16..DEFS.len() as i16 + 3, any::<i16>()]
            .prop_map(|index| ParamOp::ReadIndex { index }),
        1 => Just(ParamOp::List),
        2 => (1usize..12).prop_map(|count| ParamOp::Step { count }),
    ]
}

/// The index of the parameter a 16-byte name field names: the bytes up to the first NUL must
/// be a declared name.
fn model_index(id: &[u8; 16]) -> Option<usize> {
    let end = id.iter().position(|b| *b == 0).unwrap_or(16);
    DEFS.iter().position(|d| d.name.as_bytes() == &id[..end])
}

/// Pairs of parameters whose values must stay in order (lower, upper, whether they may be
/// equal), as the README lists them.
const IN_ORDER: [(&str, &str, bool); 4] = [
    ("SV_THR_MIN", "SV_THR_MAX", true),
    ("BAT1_V_EMPTY", "BAT1_V_CHARGED", false),
    ("BAT_CRIT_THR", "BAT_LOW_THR", false),
    ("BAT_EMERGEN_THR", "BAT_CRIT_THR", false),
];

/// What a PARAM_SET must do to the values in `model`: `Ok` with the new value, or `Err`
/// (refused) for a wrong type, a value out of range, or one out of order with another.
fn model_set(
    model: &[ParamValue],
    index: usize,
    value: f32,
    ty: MavParamType,
) -> Result<ParamValue, ()> {
    let typed = model_typed(index, value, ty)?;
    let mut next = model.to_vec();
    next[index] = typed;
    let at = |name: &str| next[DEFS.iter().position(|d| d.name == name).unwrap()].as_f64();
    let in_order = IN_ORDER.iter().all(|&(lower, upper, may_equal)| {
        let (lo, hi) = (at(lower), at(upper));
        if may_equal { lo <= hi } else { lo < hi }
    });
    if in_order { Ok(typed) } else { Err(()) }
}

/// The value a PARAM_SET of parameter `index` carries, if its type and range are right.
fn model_typed(index: usize, value: f32, ty: MavParamType) -> Result<ParamValue, ()> {
    let d = &DEFS[index];
    let typed = match (d.kind, ty) {
        // The decimal the float was written from (a limit's float stands for the limit).
        (ParamType::Real, MavParamType::MAV_PARAM_TYPE_REAL32) => {
            ParamValue::Real(format!("{value}").parse().unwrap())
        }
        (ParamType::Int, MavParamType::MAV_PARAM_TYPE_INT32) => {
            ParamValue::Int(value.to_bits() as i32)
        }
        _ => return Err(()),
    };
    let v = typed.as_f64();
    if v.is_finite() && d.min <= v && v <= d.max {
        Ok(typed)
    } else {
        Err(())
    }
}

/// The bits PARAM_VALUE must carry for `v`.
fn wire_bits(v: ParamValue) -> u32 {
    match v {
        ParamValue::Real(r) => (r as f32).to_bits(),
        ParamValue::Int(i) => i as u32,
    }
}

/// The PARAM_VALUEs (index, value bits, count) and the number of PARAM_ERRORs in `got`.
fn param_replies(got: &[(Dest, MavMessage)]) -> (Vec<(u16, u32, u16)>, usize) {
    let mut values = Vec::new();
    let mut errors = 0;
    for (_, m) in got {
        match m {
            MavMessage::PARAM_VALUE(v) => {
                values.push((v.param_index, v.param_value.to_bits(), v.param_count))
            }
            MavMessage::PARAM_ERROR(_) => errors += 1,
            _ => {}
        }
    }
    (values, errors)
}

/// Every parameter holds a finite value of its declared type within its declared range.
fn assert_in_range(params: &ParamSet) -> Result<(), TestCaseError> {
    for (i, d) in DEFS.iter().enumerate() {
        let v = params.get(i).unwrap();
        prop_assert_eq!(v.kind(), d.kind, "{} changed type", d.name);
        let x = v.as_f64();
        prop_assert!(
            x.is_finite() && d.min <= x && x <= d.max,
            "{} = {} is outside {} … {}",
            d.name,
            x,
            d.min,
            d.max
        );
    }
    prop_assert_eq!(params.conflict(), None);
    Ok(())
}

/// Runs `ops` against a fresh vehicle and the model: each set or read of a declared parameter
/// is answered by exactly one PARAM_VALUE with the model's value; a refused or unknown one by
/// one PARAM_ERROR, changing nothing; frames for another system by nothing. Values stay in
/// range, the count never changes, and the final parameters are the model's. Returns the
/// indices the last list download sent.
fn run_params(ops: &[ParamOp]) -> Result<Option<Vec<u16>>, TestCaseError> {
    let mut n = super::test_node(ParamSet::default(), 1);
    let mut model: Vec<ParamValue> = DEFS.iter().map(|d| d.default_value()).collect();
    let count = DEFS.len() as u16;
    // Indices streamed since the last PARAM_REQUEST_LIST.
    let mut listed: Option<Vec<u16>> = None;
    for op in ops {
        let before = n.autopilot().params().clone();
        match *op {
            ParamOp::Set {
                id,
                value,
                ty,
                target,
            } => {
                let got = send(
                    &mut n,
                    0,
                    GCS,
                    MavMessage::PARAM_SET(PARAM_SET_DATA {
                        param_value: value,
                        target_system: target,
                        target_component: 1,
                        param_id: id.into(),
                        param_type: ty,
                    }),
                );
                let (values, errors) = param_replies(&got);
                let index = model_index(&id);
                if target == 2 {
                    prop_assert!(values.is_empty() && errors == 0, "{got:?}");
                    prop_assert_eq!(n.autopilot().params(), &before);
                    continue;
                }
                match index.map(|i| (i, model_set(&model, i, value, ty))) {
                    Some((i, Ok(v))) => {
                        model[i] = v;
                        prop_assert_eq!(values, vec![(i as u16, wire_bits(v), count)]);
                        prop_assert_eq!(errors, 0);
                    }
                    Some((i, Err(()))) => {
                        prop_assert_eq!(values, vec![(i as u16, wire_bits(model[i]), count)]);
                        prop_assert_eq!(errors, 1);
                        prop_assert_eq!(n.autopilot().params(), &before, "a refused set");
                    }
                    None => {
                        prop_assert!(values.is_empty(), "{values:?}");
                        prop_assert_eq!(errors, 1);
                        prop_assert_eq!(n.autopilot().params(), &before, "an unknown name");
                    }
                }
            }
            ParamOp::ReadName { id } => {
                let got = send(&mut n, 0, GCS, read(-1, id));
                let (values, errors) = param_replies(&got);
                match model_index(&id) {
                    Some(i) => {
                        prop_assert_eq!(values, vec![(i as u16, wire_bits(model[i]), count)]);
                        prop_assert_eq!(errors, 0);
                    }
                    None => prop_assert_eq!((values.len(), errors), (0, 1)),
                }
            }
            ParamOp::ReadIndex { index } => {
                let got = send(&mut n, 0, GCS, read(index, [0; 16]));
                let (values, errors) = param_replies(&got);
                match usize::try_from(index).ok().filter(|i| *i < DEFS.len()) {
                    Some(i) => {
                        prop_assert_eq!(values, vec![(i as u16, wire_bits(model[i]), count)]);
                        prop_assert_eq!(errors, 0);
                    }
                    None => prop_assert_eq!((values.len(), errors), (0, 1)),
                }
            }
            ParamOp::List => {
                let got = send(
                    &mut n,
                    0,
                    GCS,
                    MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
                        target_system: 1,
                        target_component: 1,
                    }),
                );
                prop_assert_eq!(param_replies(&got), (Vec::new(), 0));
                listed = Some(Vec::new());
            }
            ParamOp::Step { count: k } => {
                let (values, errors) = param_replies(&steps(&mut n, k));
                prop_assert_eq!(errors, 0);
                for (i, bits, c) in values {
                    prop_assert_eq!(c, count);
                    prop_assert_eq!(bits, wire_bits(model[usize::from(i)]), "listed #{}", i);
                    if let Some(l) = listed.as_mut() {
                        l.push(i);
                    }
                }
            }
        }
        assert_in_range(n.autopilot().params())?;
    }
    // Time for any list download to finish.
    let (values, _) = param_replies(&steps(&mut n, DEFS.len()));
    if let Some(l) = listed.as_mut() {
        l.extend(values.iter().map(|v| v.0));
    }
    for (i, m) in model.iter().enumerate() {
        prop_assert_eq!(n.autopilot().params().get(i), Some(*m), "{}", DEFS[i].name);
    }
    Ok(listed)
}

fn read(index: i16, id: [u8; 16]) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: index,
        target_system: 1,
        target_component: 1,
        param_id: id.into(),
    })
}

proptest! {
    #![proptest_config(config(512))]

    /// Any PARAM_SET / PARAM_REQUEST_READ / PARAM_REQUEST_LIST traffic is answered as the
    /// model says, keeps every value in range and ends in the model's state.
    #[test]
    fn param_traffic_follows_the_model(ops in prop::collection::vec(param_op(), 1..40)) {
        run_params(&ops)?;
    }

    /// After the last PARAM_REQUEST_LIST, whatever sets come in between, every parameter is
    /// sent exactly once, in index order, with the count the table has.
    #[test]
    fn a_param_list_sends_every_parameter_once(
        mut ops in prop::collection::vec(param_op(), 0..20),
        tail in prop::collection::vec(
            prop_oneof![valid_set(), (1usize..6).prop_map(|count| ParamOp::Step { count })],
            0..12,
        ),
    ) {
        ops.push(ParamOp::List);
        ops.extend(tail);
        let listed = run_params(&ops)?.unwrap();
        let all: Vec<u16> = (0..DEFS.len() as u16).collect();
        prop_assert_eq!(listed, all);
    }
}

// ----- Missions -----

/// The two clients that upload: a ground station on link 0, an API on link 1.
const PARTNERS: [(u8, u8); 2] = [GCS, (245, 190)];
/// Who downloads to check what is stored (downloads need no state).
const CHECKER: (u8, u8) = (200, 190);

/// The plan types by their wire numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Plan {
    Mission = 0,
    Fence = 1,
    Rally = 2,
}

impl Plan {
    fn from_wire(t: MavMissionType) -> Option<Plan> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(Plan::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(Plan::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(Plan::Rally),
            _ => None,
        }
    }

    fn wire(self) -> MavMissionType {
        match self {
            Plan::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            Plan::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            Plan::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
        }
    }
}

/// An item with what the vehicle must make of it.
#[derive(Clone, Copy, Debug)]
struct Spec {
    item: PlanItem,
    /// The plan type it is a valid item of (None: of none).
    valid_in: Option<Plan>,
    /// The MISSION_ACK result that refuses it in a mission (if it is valid in none).
    refusal: MavMissionResult,
    /// Valid on its own but not in any plan the tests upload (a jump past the end).
    spoils_plan: bool,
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

/// An optional parameter: NaN (unset) or a number in `range`.
fn opt(range: std::ops::Range<f32>) -> impl Strategy<Value = f32> + Clone {
    prop_oneof![1 => Just(f32::NAN), 3 => range]
}

fn valid(item: PlanItem, plan: Plan) -> Spec {
    Spec {
        item,
        valid_in: Some(plan),
        refusal: MavMissionResult::MAV_MISSION_UNSUPPORTED,
        spoils_plan: false,
    }
}

fn invalid(item: PlanItem, refusal: MavMissionResult) -> Spec {
    Spec {
        item,
        valid_in: None,
        refusal,
        spoils_plan: false,
    }
}

/// Items of every kind: valid mission items (positions in global and local frames, NaN
/// parameters, the `current` flag), valid rally points, and items refused with a known code.
fn spec() -> impl Strategy<Value = Spec> {
    use MavCmd::*;
    use MavMissionResult::*;
    let lat = -900_000_000i32..=900_000_000;
    let lon = -1_800_000_000i32..=1_800_000_000;
    let alt = opt(-100.0..500.0);
    let position = (
        prop::sample::select(vec![0u8, 1, 3, 5, 6]),
        lat.clone(),
        lon.clone(),
        alt.clone(),
    );
    let flags = (0u8..=1, 0u8..=1);
    let nav = (
        prop::sample::select(vec![
            MAV_CMD_NAV_WAYPOINT,
            MAV_CMD_NAV_TAKEOFF,
            MAV_CMD_NAV_LAND,
            MAV_CMD_NAV_LOITER_TIME,
            MAV_CMD_NAV_LOITER_UNLIM,
        ]),
        position,
        opt(0.0..60.0),
        opt(0.0..20.0),
        opt(-360.0..360.0),
        flags,
    )
        .prop_map(
            |(cmd, (frame, x, y, z), p1, p2, yaw, (current, autocontinue))| {
                let mut it = item(cmd, frame, [p1, p2, 0.0, yaw], x, y, z);
                it.current = current;
                it.autocontinue = autocontinue;
                valid(it, Plan::Mission)
            },
        );
    let other = prop_oneof![
        Just(valid(
            item(MAV_CMD_NAV_RETURN_TO_LAUNCH, 2, [0.0; 4], 0, 0, 0.0),
            Plan::Mission
        )),
        prop::sample::select(vec![-2.0f32, -1.0, 0.0, f32::NAN, 5.0]).prop_map(|v| valid(
            item(MAV_CMD_DO_CHANGE_SPEED, 2, [1.0, v, -1.0, 0.0], 0, 0, 0.0),
            Plan::Mission
        )),
        (0.0f32..30.0).prop_map(|t| valid(
            item(MAV_CMD_NAV_DELAY, 2, [t, -1.0, -1.0, -1.0], 0, 0, 0.0),
            Plan::Mission
        )),
    ];
    let rally =
        (prop::sample::select(vec![0u8, 3, 5, 6]), lat, lon, alt).prop_map(|(frame, x, y, z)| {
            valid(
                item(MAV_CMD_NAV_RALLY_POINT, frame, [0.0; 4], x, y, z),
                Plan::Rally,
            )
        });
    let refused = prop::sample::select(vec![
        invalid(
            item(MAV_CMD_NAV_WAYPOINT, 2, [0.0; 4], 1, 1, 10.0),
            MAV_MISSION_UNSUPPORTED_FRAME,
        ),
        invalid(
            item(MAV_CMD_NAV_WAYPOINT, 3, [0.0; 4], 950_000_000, 1, 10.0),
            MAV_MISSION_INVALID_PARAM5_X,
        ),
        invalid(
            item(MAV_CMD_NAV_WAYPOINT, 3, [-1.0, 0.0, 0.0, 0.0], 1, 1, 10.0),
            MAV_MISSION_INVALID_PARAM1,
        ),
        invalid(
            item(MAV_CMD_DO_DIGICAM_CONTROL, 2, [0.0; 4], 0, 0, 0.0),
            MAV_MISSION_UNSUPPORTED,
        ),
        Spec {
            spoils_plan: true,
            ..valid(
                item(MAV_CMD_DO_JUMP, 2, [40.0, 1.0, 0.0, 0.0], 0, 0, 0.0),
                Plan::Mission,
            )
        },
    ]);
    prop_oneof![5 => nav, 1 => other, 2 => rally, 1 => refused]
}

/// A mission of valid items only.
fn valid_mission(len: std::ops::Range<usize>) -> impl Strategy<Value = Vec<PlanItem>> {
    prop::collection::vec(
        spec().prop_filter("a flyable item", |s| {
            s.valid_in == Some(Plan::Mission) && !s.spoils_plan
        }),
        len,
    )
    .prop_map(|v| v.into_iter().map(|s| s.item).collect())
}

/// Which item a partner sends, relative to the one the vehicle expects.
#[derive(Clone, Copy, Debug)]
enum Pick {
    /// The one expected.
    Next,
    /// One already received (a duplicate).
    Earlier(u16),
    /// One from the future.
    Ahead(u16),
    /// The last of the plan (a replay after the upload, as when the final ACK is lost).
    Last,
}

/// One thing a client does to the mission service.
#[derive(Clone, Debug)]
enum MissionOp {
    /// MISSION_COUNT for `plan` (or for more items than fit).
    Count {
        who: usize,
        t: MavMissionType,
        plan: Vec<Spec>,
        too_many: bool,
    },
    /// MISSION_ITEM_INT `pick` of the partner's plan, sent as plan type `t` (None: the
    /// plan's own).
    Item {
        who: usize,
        pick: Pick,
        t: Option<MavMissionType>,
    },
    /// MISSION_REQUEST_LIST.
    RequestList { who: usize, t: MavMissionType },
    /// MISSION_CLEAR_ALL.
    Clear { who: usize, t: MavMissionType },
    /// MISSION_ACK (the partner ending its upload).
    Ack { who: usize },
    /// Milliseconds of steps (1 ms each).
    Step { ms: usize },
}

fn mission_op() -> impl Strategy<Value = MissionOp> {
    use MavMissionType::*;
    let who = prop_oneof![3 => Just(0usize), 1 => Just(1usize)];
    let count_type = prop_oneof![
        6 => Just(MAV_MISSION_TYPE_MISSION),
        2 => Just(MAV_MISSION_TYPE_RALLY),
        1 => Just(MAV_MISSION_TYPE_ALL),
    ];
    let any_type = prop::sample::select(vec![
        MAV_MISSION_TYPE_MISSION,
        MAV_MISSION_TYPE_FENCE,
        MAV_MISSION_TYPE_RALLY,
        MAV_MISSION_TYPE_ALL,
    ]);
    let pick = prop_oneof![
        8 => Just(Pick::Next),
        2 => (1u16..3).prop_map(Pick::Earlier),
        1 => (1u16..3).prop_map(Pick::Ahead),
        1 => Just(Pick::Last),
    ];
    let plan = prop::collection::vec(spec(), 0..5);
    let too_many = prop::bool::weighted(0.05);
    prop_oneof![
        3 => (who.clone(), count_type, plan, too_many)
            .prop_map(|(who, t, plan, too_many)| MissionOp::Count { who, t, plan, too_many }),
        12 => (who.clone(), pick, prop::option::weighted(0.1, any_type.clone()))
            .prop_map(|(who, pick, t)| MissionOp::Item { who, pick, t }),
        1 => (who.clone(), any_type.clone()).prop_map(|(who, t)| MissionOp::RequestList { who, t }),
        1 => (who.clone(), any_type).prop_map(|(who, t)| MissionOp::Clear { who, t }),
        1 => who.clone().prop_map(|who| MissionOp::Ack { who }),
        3 => prop_oneof![4 => 1usize..400, 1 => Just(6_000usize)]
            .prop_map(|ms| MissionOp::Step { ms }),
    ]
}

/// A mission-protocol reply as the model predicts it.
#[derive(Clone, Debug, PartialEq)]
enum Reply {
    Ack((u8, u8), MavMissionResult),
    Request((u8, u8), u16),
    Count((u8, u8), u16),
}

/// The mission-protocol replies in `got` (telemetry and status text left out).
fn mission_replies(got: &[(Dest, MavMessage)]) -> Vec<Reply> {
    got.iter()
        .filter_map(|(_, m)| match m {
            MavMessage::MISSION_ACK(a) => {
                Some(Reply::Ack((a.target_system, a.target_component), a.mavtype))
            }
            MavMessage::MISSION_REQUEST_INT(r) => {
                Some(Reply::Request((r.target_system, r.target_component), r.seq))
            }
            MavMessage::MISSION_COUNT(c) => {
                Some(Reply::Count((c.target_system, c.target_component), c.count))
            }
            _ => None,
        })
        .collect()
}

/// An upload as the model follows it.
#[derive(Clone, Debug)]
struct UploadModel {
    who: usize,
    plan: Plan,
    specs: Vec<Spec>,
    staged: usize,
    /// Time since the vehicle last heard an accepted item (or the count), s.
    silent_s: f64,
}

/// What the vehicle must store and do: the stored plans, the upload in progress, the upload
/// that finished last (whose final item may be repeated), and each partner's plan.
#[derive(Clone, Debug, Default)]
struct MissionModel {
    stored: [Vec<PlanItem>; 3],
    upload: Option<UploadModel>,
    finished: Option<(usize, Plan, usize)>,
    plans: [Vec<Spec>; 2],
}

/// Silence after which the vehicle gives an upload up: MAX_RETRIES requests again, each after
/// RETRY_S, and one more RETRY_S.
fn give_up_s() -> f64 {
    RETRY_S * f64::from(MAX_RETRIES + 1)
}

impl MissionModel {
    fn busy_with_other(&self, who: usize) -> bool {
        self.upload.as_ref().is_some_and(|u| u.who != who)
    }

    /// The seq and item that `pick` chooses for `who`, and the spec behind it.
    fn pick(&self, who: usize, pick: Pick) -> (u16, Spec) {
        let plan = &self.plans[who];
        let expected = match &self.upload {
            Some(u) if u.who == who => u.staged,
            _ => 0,
        };
        let seq = match pick {
            Pick::Next => expected,
            Pick::Earlier(k) => expected.saturating_sub(usize::from(k)),
            Pick::Ahead(k) => expected + usize::from(k),
            Pick::Last => plan.len().saturating_sub(1),
        };
        // Past the end of the plan: any well-formed item.
        let spec = plan.get(seq).copied().unwrap_or_else(|| {
            valid(
                item(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, 2, [0.0; 4], 0, 0, 0.0),
                Plan::Mission,
            )
        });
        (seq as u16, spec)
    }

    fn count(
        &mut self,
        who: usize,
        t: MavMissionType,
        plan: &[Spec],
        too_many: bool,
    ) -> Vec<Reply> {
        let to = PARTNERS[who];
        let Some(kind) = Plan::from_wire(t) else {
            return vec![Reply::Ack(to, MavMissionResult::MAV_MISSION_ERROR)];
        };
        if self.busy_with_other(who) {
            return vec![Reply::Ack(to, MavMissionResult::MAV_MISSION_DENIED)];
        }
        self.upload = None;
        self.finished = None;
        if too_many {
            return vec![Reply::Ack(to, MavMissionResult::MAV_MISSION_NO_SPACE)];
        }
        if plan.is_empty() {
            self.stored[kind as usize].clear();
            return vec![Reply::Ack(to, MavMissionResult::MAV_MISSION_ACCEPTED)];
        }
        self.plans[who] = plan.to_vec();
        self.upload = Some(UploadModel {
            who,
            plan: kind,
            specs: plan.to_vec(),
            staged: 0,
            silent_s: 0.0,
        });
        vec![Reply::Request(to, 0)]
    }

    fn item(&mut self, who: usize, seq: u16, t: MavMissionType, spec: Spec) -> Vec<Reply> {
        use MavMissionResult::*;
        let to = PARTNERS[who];
        let seq = usize::from(seq);
        let Some(up) = self.upload.as_mut() else {
            return match self.finished {
                Some((w, k, count))
                    if w == who && Plan::from_wire(t) == Some(k) && seq + 1 == count =>
                {
                    vec![Reply::Ack(to, MAV_MISSION_ACCEPTED)]
                }
                _ => Vec::new(),
            };
        };
        if up.who != who {
            return vec![Reply::Ack(to, MAV_MISSION_DENIED)];
        }
        let end = |m: &mut Self, r| {
            m.upload = None;
            vec![Reply::Ack(to, r)]
        };
        if Plan::from_wire(t) != Some(up.plan) {
            return end(self, MAV_MISSION_ERROR);
        }
        if seq < up.staged {
            return Vec::new();
        }
        if seq > up.staged {
            return end(self, MAV_MISSION_INVALID_SEQUENCE);
        }
        if spec.valid_in != Some(up.plan) {
            // None of the refused items is a rally point, so a rally plan refuses each for
            // its command; a mission names the problem.
            let code = match (spec.valid_in, up.plan) {
                (None, Plan::Mission) => spec.refusal,
                _ => MAV_MISSION_UNSUPPORTED,
            };
            return end(self, code);
        }
        up.staged += 1;
        up.silent_s = 0.0;
        if up.staged < up.specs.len() {
            return vec![Reply::Request(to, up.staged as u16)];
        }
        let Some(up) = self.upload.take() else {
            unreachable!()
        };
        // Items are sent from the partner's plan, so the staged items are the plan's.
        if up.specs.iter().any(|s| s.spoils_plan) {
            return vec![Reply::Ack(to, MAV_MISSION_INVALID_PARAM1)];
        }
        self.stored[up.plan as usize] = up.specs.iter().map(|s| s.item).collect();
        self.finished = Some((who, up.plan, up.specs.len()));
        vec![Reply::Ack(to, MAV_MISSION_ACCEPTED)]
    }

    fn clear(&mut self, who: usize, t: MavMissionType) -> Vec<Reply> {
        let to = PARTNERS[who];
        if self.busy_with_other(who) {
            return vec![Reply::Ack(to, MavMissionResult::MAV_MISSION_DENIED)];
        }
        self.upload = None;
        self.finished = None;
        match t {
            MavMissionType::MAV_MISSION_TYPE_ALL => self.stored.iter_mut().for_each(Vec::clear),
            other => {
                if let Some(k) = Plan::from_wire(other) {
                    self.stored[k as usize].clear();
                }
            }
        }
        vec![Reply::Ack(to, MavMissionResult::MAV_MISSION_ACCEPTED)]
    }
}

/// Downloads plan `plan` as a third client.
fn download(n: &mut Node, plan: Plan) -> Result<Vec<PlanItem>, TestCaseError> {
    let t = plan.wire();
    let got = send(
        n,
        1,
        CHECKER,
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        }),
    );
    let count = match mission_replies(&got).as_slice() {
        [Reply::Count(to, c)] if *to == CHECKER => *c,
        other => return Err(TestCaseError::fail(format!("list: {other:?}"))),
    };
    let mut items = Vec::new();
    for seq in 0..count {
        let got = send(
            n,
            1,
            CHECKER,
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
                mission_type: t,
            }),
        );
        match got.as_slice() {
            [(_, MavMessage::MISSION_ITEM_INT(m))] => {
                prop_assert_eq!((m.seq, m.mission_type), (seq, t));
                items.push(received(m));
            }
            other => return Err(TestCaseError::fail(format!("item {seq}: {other:?}"))),
        }
    }
    Ok(items)
}

/// MISSION_ITEM_INT carrying `it` as item `seq` of a plan of type `t`, to the vehicle.
fn item_message(it: &PlanItem, seq: u16, t: MavMissionType) -> MavMessage {
    use crate::mavlink::dialect::num_traits::FromPrimitive;
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: it.params[0],
        param2: it.params[1],
        param3: it.params[2],
        param4: it.params[3],
        x: it.x,
        y: it.y,
        z: it.z,
        seq,
        command: MavCmd::from_u16(it.command).expect("a command the dialect knows"),
        target_system: 1,
        target_component: 1,
        frame: MavFrame::from_u8(it.frame).expect("a frame the dialect knows"),
        current: it.current,
        autocontinue: it.autocontinue,
        mission_type: t,
    })
}

/// The item a MISSION_ITEM_INT carries.
fn received(m: &MISSION_ITEM_INT_DATA) -> PlanItem {
    PlanItem {
        command: m.command as u16,
        frame: m.frame as u8,
        params: [m.param1, m.param2, m.param3, m.param4],
        x: m.x,
        y: m.y,
        z: m.z,
        current: m.current,
        autocontinue: m.autocontinue,
    }
}

fn same(a: &[PlanItem], b: &[PlanItem]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_as(y))
}

/// The stored mission and rally plans download exactly as the model holds them.
fn assert_stored(n: &mut Node, model: &MissionModel) -> Result<(), TestCaseError> {
    for plan in [Plan::Mission, Plan::Rally] {
        let got = download(n, plan)?;
        prop_assert!(
            same(&got, &model.stored[plan as usize]),
            "{:?} stored {:?}, the model has {:?}",
            plan,
            got,
            model.stored[plan as usize]
        );
    }
    prop_assert_eq!(
        usize::from(n.mission.plan_status(&n.ap).total),
        model.stored[0].len()
    );
    Ok(())
}

fn run_missions(ops: &[MissionOp]) -> Result<(), TestCaseError> {
    let mut n = super::test_node(ParamSet::default(), 2);
    let mut m = MissionModel::default();
    for op in ops {
        let (got, expected) = match op {
            MissionOp::Count {
                who,
                t,
                plan,
                too_many,
            } => {
                let count = if *too_many {
                    MAX_ITEMS as u16 + 1
                } else {
                    plan.len() as u16
                };
                let from = PARTNERS[*who];
                let msg = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count,
                    target_system: 1,
                    target_component: 1,
                    mission_type: *t,
                    opaque_id: 0,
                });
                (
                    send(&mut n, *who, from, msg),
                    m.count(*who, *t, plan, *too_many),
                )
            }
            MissionOp::Item { who, pick, t } => {
                let (seq, spec) = m.pick(*who, *pick);
                // The plan type the op names, else that of the partner's upload, else the
                // item's own.
                let t = t.unwrap_or_else(|| match &m.upload {
                    Some(u) if u.who == *who => u.plan.wire(),
                    _ => spec.valid_in.unwrap_or(Plan::Mission).wire(),
                });
                let msg = item_message(&spec.item, seq, t);
                let from = PARTNERS[*who];
                (send(&mut n, *who, from, msg), m.item(*who, seq, t, spec))
            }
            MissionOp::RequestList { who, t } => {
                let from = PARTNERS[*who];
                let msg = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                    target_system: 1,
                    target_component: 1,
                    mission_type: *t,
                });
                let expected = match Plan::from_wire(*t) {
                    Some(k) => Reply::Count(from, m.stored[k as usize].len() as u16),
                    None => Reply::Ack(from, MavMissionResult::MAV_MISSION_ERROR),
                };
                (send(&mut n, *who, from, msg), vec![expected])
            }
            MissionOp::Clear { who, t } => {
                let from = PARTNERS[*who];
                let msg = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                    target_system: 1,
                    target_component: 1,
                    mission_type: *t,
                });
                (send(&mut n, *who, from, msg), m.clear(*who, *t))
            }
            MissionOp::Ack { who } => {
                let from = PARTNERS[*who];
                let msg = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                    target_system: 1,
                    target_component: 1,
                    mavtype: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                    opaque_id: 0,
                });
                if m.upload.as_ref().is_some_and(|u| u.who == *who) {
                    m.upload = None;
                }
                (send(&mut n, *who, from, msg), Vec::new())
            }
            MissionOp::Step { ms } => {
                let got = mission_replies(&steps(&mut n, *ms));
                check_waiting(&mut m, &got, *ms as f64 * 1e-3)?;
                assert_stored(&mut n, &m)?;
                continue;
            }
        };
        prop_assert_eq!(mission_replies(&got), expected, "after {:?}", op);
        assert_stored(&mut n, &m)?;
    }
    Ok(())
}

/// While an upload waits `dt` s, the vehicle may only ask the partner again for the item it
/// expects, and must give up (once) when, and only when, the partner has been silent too long.
fn check_waiting(m: &mut MissionModel, got: &[Reply], dt: f64) -> Result<(), TestCaseError> {
    let Some(up) = m.upload.as_mut() else {
        prop_assert!(got.is_empty(), "no upload runs: {:?}", got);
        return Ok(());
    };
    let to = PARTNERS[up.who];
    up.silent_s += dt;
    let mut cancelled = false;
    for r in got {
        match r {
            Reply::Request(t, seq) => {
                prop_assert!(!cancelled, "asked again after giving up");
                prop_assert_eq!((*t, usize::from(*seq)), (to, up.staged));
            }
            Reply::Ack(t, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED) if *t == to => {
                prop_assert!(!cancelled, "gave up twice");
                prop_assert!(
                    up.silent_s >= give_up_s() - 0.01,
                    "gave up after {} s",
                    up.silent_s
                );
                cancelled = true;
            }
            other => return Err(TestCaseError::fail(format!("while waiting: {other:?}"))),
        }
    }
    prop_assert!(
        cancelled || up.silent_s < give_up_s() + 0.01,
        "still waiting after {} s of silence",
        up.silent_s
    );
    if cancelled {
        m.upload = None;
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128))]

    /// Random interleavings of counts, items (duplicates, replays, items from the future, of
    /// the wrong plan type), list requests, clears, cancellations and waits from two
    /// partners: every reply is the one the model predicts, and after every frame the stored
    /// plans download exactly as the model holds them, so a plan is only ever the previous
    /// complete one or a completely uploaded new one, never part of one.
    #[test]
    fn mission_traffic_follows_the_model(ops in prop::collection::vec(mission_op(), 1..60)) {
        run_missions(&ops)?;
    }

    /// A valid mission uploaded with duplicates of earlier items and pauses in between is
    /// acknowledged MAV_MISSION_ACCEPTED exactly once, when its last item arrives, and
    /// downloads bit for bit; afterwards a replayed earlier item is ignored and a replayed
    /// last item acknowledged again with the same plan id.
    #[test]
    fn a_completed_upload_is_accepted_once_and_downloads_identically(
        items in valid_mission(1..8),
        noise in prop::collection::vec((0.0f64..1.0, 0usize..300, any::<bool>()), 8),
        replay in 0.0f64..1.0,
    ) {
        run_clean_upload(&items, &noise, replay)?;
    }
}

/// Uploads `items` as the ground station; before each item after the first a duplicate of the
/// earlier item at fraction `noise.0` of the way, then `noise.1` ms of steps, then the item
/// (twice if `noise.2`); afterwards replays the item at fraction `replay` and the last one.
fn run_clean_upload(
    items: &[PlanItem],
    noise: &[(f64, usize, bool)],
    replay: f64,
) -> Result<(), TestCaseError> {
    let mut n = super::test_node(ParamSet::default(), 2);
    let wire = |seq: usize| {
        item_message(
            &items[seq],
            seq as u16,
            MavMissionType::MAV_MISSION_TYPE_MISSION,
        )
    };
    let mut got = mission_replies(&send(
        &mut n,
        0,
        GCS,
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }),
    ));
    for (seq, &(dup, ms, twice)) in noise.iter().enumerate().take(items.len()) {
        if seq > 0 {
            // A duplicate of an earlier item, then a pause shorter than a retry.
            got.extend(mission_replies(&send(
                &mut n,
                0,
                GCS,
                wire((dup * seq as f64) as usize),
            )));
        }
        got.extend(mission_replies(&steps(&mut n, ms)));
        got.extend(mission_replies(&send(&mut n, 0, GCS, wire(seq))));
        if twice {
            got.extend(mission_replies(&send(&mut n, 0, GCS, wire(seq))));
        }
    }
    let accepted = Reply::Ack(GCS, MavMissionResult::MAV_MISSION_ACCEPTED);
    let mut expected: Vec<Reply> = (0..items.len())
        .map(|s| Reply::Request(GCS, s as u16))
        .collect();
    expected.push(accepted.clone());
    // The final item sent twice is the repeat whose ACK was lost: it is answered again.
    if noise[items.len() - 1].2 {
        expected.push(accepted.clone());
    }
    prop_assert_eq!(got, expected);
    prop_assert!(same(&download(&mut n, Plan::Mission)?, items));
    let id = n.mission.plan_status(&n.ap).mission_id;
    prop_assert_ne!(id, 0);
    let earlier = (replay * (items.len() - 1) as f64) as usize;
    if earlier + 1 < items.len() {
        prop_assert_eq!(
            mission_replies(&send(&mut n, 0, GCS, wire(earlier))),
            vec![]
        );
    }
    let again = send(&mut n, 0, GCS, wire(items.len() - 1));
    match again.as_slice() {
        [(_, MavMessage::MISSION_ACK(a))] => {
            prop_assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
            prop_assert_eq!(a.opaque_id, id);
        }
        other => return Err(TestCaseError::fail(format!("replay: {other:?}"))),
    }
    prop_assert!(same(&download(&mut n, Plan::Mission)?, items));
    Ok(())
}
