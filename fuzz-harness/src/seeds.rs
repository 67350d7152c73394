//! Valid frames and the seed corpus built from them: what a ground station, MAVSDK or a
//! pymavlink script sends to svquad, encoded as on the wire.

// Clients still send the legacy messages (REQUEST_DATA_STREAM, MISSION_REQUEST) that MAVLink
// marks deprecated; the vehicle answers them, so the corpus has them.
#![allow(deprecated)]

use crate::Start;
use ::svquad::mavlink::dialect::mavlink_core::{self, MavHeader};
use ::svquad::mavlink::dialect::*;
use ::svquad::params::DEFS;
use ::svquad::vehicle::geo::DEFAULT_HOME;

pub use ::svquad::mavlink::ground::{
    GCS, arm, command_long, heartbeat as gcs_heartbeat, set_mode, takeoff,
};
/// A second client (e.g. MAVSDK next to a ground station).
pub const API: (u8, u8) = (245, 190);
/// The mission plan type.
pub const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
/// The geofence plan type.
pub const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
/// The rally plan type.
pub const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;

/// MAVLink 2 frames of `msgs` from `from`, sequence numbers counting from 0.
pub fn stream(from: (u8, u8), msgs: &[MavMessage]) -> Vec<u8> {
    let mut out = Vec::new();
    for (seq, m) in msgs.iter().enumerate() {
        let _ = mavlink_core::write_v2_msg(&mut out, header(from, seq as u8), m);
    }
    out
}

/// MAVLink 1 frames of `msgs` from `from` (extension fields are not sent).
pub fn stream_v1(from: (u8, u8), msgs: &[MavMessage]) -> Vec<u8> {
    let mut out = Vec::new();
    for (seq, m) in msgs.iter().enumerate() {
        let _ = mavlink_core::write_v1_msg(&mut out, header(from, seq as u8), m);
    }
    out
}

fn header(from: (u8, u8), sequence: u8) -> MavHeader {
    MavHeader {
        system_id: u32::from(from.0),
        component_id: from.1,
        sequence,
    }
}

/// COMMAND_INT `command` in `frame` with param1…param4 `p` and position `x`, `y`, `z`.
pub fn command_int(
    command: MavCmd,
    frame: MavFrame,
    p: [f32; 4],
    x: i32,
    y: i32,
    z: f32,
) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        x,
        y,
        z,
        command,
        target_system: 1,
        target_component: 1,
        frame,
        current: 0,
        autocontinue: 0,
    })
}

/// MAV_CMD_MISSION_START from the current item.
pub fn mission_start() -> MavMessage {
    command_long(MavCmd::MAV_CMD_MISSION_START, [0.0; 7])
}

fn param_id(name: &str) -> mavlink_core::types::CharArray<16> {
    let mut b = [0u8; 16];
    let n = name.len().min(16);
    b[..n].copy_from_slice(&name.as_bytes()[..n]);
    b.into()
}

/// PARAM_SET of `name` to `value` sent as `param_type` (INT32 values go byte-wise, as PX4).
pub fn param_set(name: &str, value: f32, param_type: MavParamType) -> MavMessage {
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 1,
        param_id: param_id(name),
        param_type,
    })
}

/// PARAM_REQUEST_READ by `name` (`index` -1) or by `index`.
pub fn param_read(name: &str, index: i16) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: index,
        target_system: 1,
        target_component: 1,
        param_id: param_id(name),
    })
}

/// PARAM_REQUEST_LIST.
pub fn param_list() -> MavMessage {
    MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    })
}

/// Home in degE7, as mission items carry it.
fn home_e7() -> (i32, i32) {
    (
        (DEFAULT_HOME.lat_deg * 1e7).round() as i32,
        (DEFAULT_HOME.lon_deg * 1e7).round() as i32,
    )
}

/// MISSION_ITEM_INT `seq` of a `t` plan.
#[allow(clippy::too_many_arguments)]
pub fn item(
    seq: u16,
    t: MavMissionType,
    command: MavCmd,
    frame: MavFrame,
    p: [f32; 4],
    x: i32,
    y: i32,
    z: f32,
) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        x,
        y,
        z,
        seq,
        command,
        target_system: 1,
        target_component: 1,
        frame,
        current: 0,
        autocontinue: 1,
        mission_type: t,
    })
}

/// A short mission: take off to 5 m, fly 10 m north, move a plate, land there.
pub fn mission_plan() -> Vec<MavMessage> {
    let (lat, lon) = home_e7();
    let rel = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT;
    let nan = f32::NAN;
    vec![
        item(
            0,
            MISSION,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            rel,
            [0.0, 0.0, 0.0, nan],
            lat,
            lon,
            5.0,
        ),
        item(
            1,
            MISSION,
            MavCmd::MAV_CMD_NAV_WAYPOINT,
            rel,
            [0.0, 0.0, 0.0, nan],
            lat + 900,
            lon,
            5.0,
        ),
        item(
            2,
            MISSION,
            MavCmd::MAV_CMD_DO_SET_PLATES,
            MavFrame::MAV_FRAME_MISSION,
            [0.05, nan, 0.0, 0.0],
            0,
            0,
            0.0,
        ),
        item(
            3,
            MISSION,
            MavCmd::MAV_CMD_NAV_LAND,
            rel,
            [0.0, 0.0, 0.0, nan],
            lat + 900,
            lon,
            0.0,
        ),
    ]
}

/// A fence: an inclusion triangle around home and an exclusion circle north of it, then a
/// return point.
pub fn fence_plan() -> Vec<MavMessage> {
    let (lat, lon) = home_e7();
    let global = MavFrame::MAV_FRAME_GLOBAL;
    let vertex = |seq, dlat, dlon| {
        item(
            seq,
            FENCE,
            MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            global,
            [3.0, 0.0, 0.0, 0.0],
            lat + dlat,
            lon + dlon,
            0.0,
        )
    };
    vec![
        vertex(0, -20_000, -20_000),
        vertex(1, 20_000, 0),
        vertex(2, -20_000, 20_000),
        item(
            3,
            FENCE,
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            global,
            [5.0, 0.0, 0.0, 0.0],
            lat + 1_000,
            lon,
            0.0,
        ),
        item(
            4,
            FENCE,
            MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT,
            global,
            [0.0; 4],
            lat,
            lon,
            0.0,
        ),
    ]
}

/// One rally point east of home.
pub fn rally_plan() -> Vec<MavMessage> {
    let (lat, lon) = home_e7();
    vec![item(
        0,
        RALLY,
        MavCmd::MAV_CMD_NAV_RALLY_POINT,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        [0.0; 4],
        lat,
        lon + 2_000,
        15.0,
    )]
}

/// MISSION_COUNT `count` of a `t` plan.
pub fn mission_count(count: u16, t: MavMissionType) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count,
        target_system: 1,
        target_component: 1,
        mission_type: t,
        opaque_id: 0,
    })
}

/// The upload of `items` as the vehicle asks for it: MISSION_COUNT, then each item in turn.
pub fn upload(items: &[MavMessage], t: MavMissionType) -> Vec<MavMessage> {
    let mut m = vec![mission_count(items.len() as u16, t)];
    m.extend_from_slice(items);
    m
}

/// MISSION_REQUEST_LIST, then MISSION_REQUEST_INT for items 0..`count`: a download.
pub fn download(count: u16, t: MavMissionType) -> Vec<MavMessage> {
    let mut m = vec![MavMessage::MISSION_REQUEST_LIST(
        MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        },
    )];
    m.extend((0..count).map(|seq| {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
            mission_type: t,
        })
    }));
    m
}

/// MISSION_CLEAR_ALL of plan type `t`.
pub fn clear_all(t: MavMissionType) -> MavMessage {
    MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: t,
    })
}

/// SET_POSITION_TARGET_LOCAL_NED with `type_mask` and the fields it leaves on.
pub fn local_ned(type_mask: u16, pos: [f32; 3], vel: [f32; 3], yaw: f32) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: 0,
        x: pos[0],
        y: pos[1],
        z: pos[2],
        vx: vel[0],
        vy: vel[1],
        vz: vel[2],
        afx: 0.0,
        afy: 0.0,
        afz: 0.0,
        yaw,
        yaw_rate: 0.0,
        type_mask: PositionTargetTypemask::from_bits_truncate(type_mask),
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
    })
}

/// PLATE_SETPOINT (the dialect's own message): EP1, EP2 in m, mode (255 = keep).
pub fn plate_setpoint(ep1: f32, ep2: f32, mode: u8) -> MavMessage {
    MavMessage::PLATE_SETPOINT(PLATE_SETPOINT_DATA {
        ep1,
        ep2,
        target_system: 1,
        target_component: 1,
        mode,
    })
}

/// MANUAL_CONTROL with sticks `x`, `y`, `z` (throttle, 0…1000), `r`.
pub fn manual_control(x: i16, y: i16, z: i16, r: i16) -> MavMessage {
    MavMessage::MANUAL_CONTROL(MANUAL_CONTROL_DATA {
        x,
        y,
        z,
        r,
        target: 1,
        ..Default::default()
    })
}

/// One seed input: its file name and its bytes (control bytes, then the stream).
#[derive(Clone, Debug)]
pub struct Seed {
    /// File name in the corpus directory.
    pub name: String,
    /// The input.
    pub bytes: Vec<u8>,
    /// Frames in the stream (checked by [`Seed::frames_decode`]).
    pub frames: usize,
}

impl Seed {
    /// A seed of `frames` frames in `stream`, after control bytes `ctl` and `chunk`.
    fn of(name: &str, ctl: u8, chunk: u8, stream: &[u8], frames: usize) -> Seed {
        let mut bytes = vec![ctl, chunk];
        bytes.extend_from_slice(stream);
        Seed {
            name: name.to_string(),
            bytes,
            frames,
        }
    }

    /// True when the stream, in the pieces its control byte says, decodes to exactly the
    /// frames it was built from.
    pub fn frames_decode(&self) -> bool {
        let mut d = ::svquad::mavlink::codec::Decoder::new();
        let pieces = crate::Pieces::from_control(self.bytes[1]);
        let mut n = 0;
        for piece in pieces.split(&self.bytes[2..]) {
            pieces.push(&mut d, piece);
            while d.next_frame().is_some() {
                n += 1;
            }
        }
        n == self.frames
    }
}

/// The first control byte: start state, checksum fixing, steps per frame (index into
/// 0, 1, 2, 4 … 64) and steps after the stream (index into 0, 10, 100, 1000).
fn control(start: Start, fix: bool, per_frame: u8, after: u8) -> u8 {
    start.bits() | (u8::from(fix) << 2) | ((per_frame & 7) << 3) | ((after & 3) << 6)
}

/// The seed corpus: every message family the vehicle answers, from each start state where it
/// matters, as MAVLink 2 (and some as MAVLink 1).
pub fn corpus() -> Vec<Seed> {
    use MavParamType::{MAV_PARAM_TYPE_INT32 as INT32, MAV_PARAM_TYPE_REAL32 as REAL32};
    let nan = f32::NAN;
    let int = |v: i32| f32::from_bits(v as u32);
    let mut seeds = Vec::new();
    let mut add = |name: &str, ctl: u8, chunk: u8, from: (u8, u8), msgs: Vec<MavMessage>| {
        seeds.push(Seed::of(name, ctl, chunk, &stream(from, &msgs), msgs.len()));
    };

    for start in [Start::Ground, Start::Armed, Start::Flying, Start::Mission] {
        add(
            &format!("heartbeat-{start:?}"),
            control(start, false, 3, 2),
            0,
            GCS,
            vec![gcs_heartbeat()],
        );
    }
    add(
        "arm-takeoff-land",
        control(Start::Ground, false, 7, 3),
        0,
        GCS,
        vec![
            gcs_heartbeat(),
            arm(true),
            takeoff(),
            command_long(
                MavCmd::MAV_CMD_NAV_LAND,
                [0.0, 0.0, 0.0, nan, nan, nan, nan],
            ),
            arm(false),
        ],
    );
    add(
        "modes",
        control(Start::Flying, false, 5, 2),
        0,
        GCS,
        vec![
            set_mode(2, 0), // ALTCTL
            set_mode(3, 0), // POSCTL
            set_mode(4, 3), // AUTO.LOITER
            set_mode(4, 4), // AUTO.MISSION
            set_mode(4, 5), // AUTO.RTL
            MavMessage::SET_MODE(SET_MODE_DATA {
                custom_mode: (6 << 16) | (4 << 24), // AUTO.LAND
                target_system: 1,
                base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            }),
            set_mode(200, 0), // unknown
        ],
    );
    let (lat, lon) = home_e7();
    add(
        "reposition-speed-home",
        control(Start::Flying, false, 6, 3),
        0,
        GCS,
        vec![
            command_int(
                MavCmd::MAV_CMD_DO_REPOSITION,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                [-1.0, 1.0, 0.0, nan],
                lat + 500,
                lon + 500,
                8.0,
            ),
            command_long(
                MavCmd::MAV_CMD_DO_CHANGE_SPEED,
                [1.0, 3.0, -1.0, 0.0, 0.0, 0.0, 0.0],
            ),
            command_int(
                MavCmd::MAV_CMD_DO_SET_HOME,
                MavFrame::MAV_FRAME_GLOBAL,
                [0.0; 4],
                lat + 100,
                lon,
                490.0,
            ),
            command_long(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0; 7]),
        ],
    );
    add(
        "params",
        control(Start::Ground, false, 4, 2),
        0,
        GCS,
        vec![
            param_list(),
            param_read("SV_ALT_P", -1),
            param_read("", 3),
            param_read("NO_SUCH_PARAM", -1),
            param_read("", 30_000),
            param_set("SV_ALT_P", 8.0, REAL32),
            param_set("SIM_MODEL", int(1), INT32),
            param_set("SV_PLATE_TRAVEL", 99.0, REAL32),
            param_set("SV_ROLL_P", nan, REAL32),
            param_set("SV_ROLL_P", f32::INFINITY, REAL32),
            param_set("SIM_MODEL", 1.0, REAL32),
            param_set("MPC_XY_CRUISE16", 3.0, REAL32), // 16 characters, no NUL
            param_set("NOPE", 1.0, REAL32),
            command_long(
                MavCmd::MAV_CMD_PREFLIGHT_STORAGE,
                [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ),
        ],
    );
    // Every parameter set to its declared extremes while flying.
    let extremes: Vec<MavMessage> = DEFS
        .iter()
        .flat_map(|d| {
            [d.min, d.max].map(|v| match d.kind {
                ::svquad::params::ParamType::Real => param_set(d.name, v as f32, REAL32),
                ::svquad::params::ParamType::Int => param_set(d.name, int(v as i32), INT32),
            })
        })
        .collect();
    add(
        "param-extremes",
        control(Start::Flying, false, 3, 3),
        0,
        GCS,
        extremes,
    );
    let mut mission = upload(&mission_plan(), MISSION);
    mission.extend(download(4, MISSION));
    mission.push(command_long(
        MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        [2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    mission.push(clear_all(MavMissionType::MAV_MISSION_TYPE_ALL));
    mission.push(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
        mission_type: MISSION,
        opaque_id: 0,
    }));
    add(
        "mission-upload-download",
        control(Start::Ground, false, 1, 1),
        0,
        GCS,
        mission,
    );
    let mut plans = upload(&fence_plan(), FENCE);
    plans.extend(upload(&rally_plan(), RALLY));
    plans.extend(download(5, FENCE));
    plans.extend(download(1, RALLY));
    add(
        "fence-rally",
        control(Start::Flying, false, 2, 3),
        0,
        GCS,
        plans,
    );
    add(
        "mission-flight",
        control(Start::Mission, false, 7, 3),
        0,
        GCS,
        vec![
            MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                seq: 1,
                target_system: 1,
                target_component: 1,
            }),
            command_long(MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, [0.0; 7]),
            command_long(
                MavCmd::MAV_CMD_DO_PAUSE_CONTINUE,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ),
        ],
    );
    // Two partners: the API's upload is denied while the ground station's runs.
    let mut two = vec![mission_count(2, MISSION)];
    two.push(mission_count(1, MISSION));
    two.extend(mission_plan().into_iter().take(2));
    let mut bytes = stream(GCS, &two[..1]);
    bytes.extend(stream(API, &two[1..2]));
    bytes.extend(stream(GCS, &two[2..]));
    let two_partners = Seed::of(
        "mission-two-partners",
        control(Start::Ground, false, 1, 2),
        0,
        &bytes,
        two.len(),
    );
    let mut offboard: Vec<MavMessage> = (0..5)
        .map(|_| local_ned(0b0000_1111_1111_1000, [1.0, 2.0, -4.0], [0.0; 3], 0.5))
        .collect();
    offboard.push(set_mode(6, 0));
    offboard.push(local_ned(
        0b0000_1111_1100_0111,
        [0.0; 3],
        [1.0, 0.0, -0.5],
        nan,
    ));
    offboard.push(MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q: [1.0, 0.0, 0.0, 0.0],
        thrust: 0.5,
        target_system: 1,
        target_component: 1,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(0b0000_0111),
        ..Default::default()
    }));
    offboard.push(MavMessage::SET_POSITION_TARGET_GLOBAL_INT(
        SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: lat + 200,
            lon_int: lon,
            alt: 6.0,
            type_mask: PositionTargetTypemask::from_bits_truncate(0b0000_1111_1111_1000),
            target_system: 1,
            target_component: 1,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            ..Default::default()
        },
    ));
    add(
        "offboard",
        control(Start::Flying, false, 5, 2),
        0,
        GCS,
        offboard,
    );
    add(
        "plates",
        control(Start::Flying, false, 5, 2),
        0,
        GCS,
        vec![
            plate_setpoint(0.1, -0.1, 255),
            plate_setpoint(nan, 0.05, 1),
            plate_setpoint(0.2, 0.0, 0),
            plate_setpoint(f32::INFINITY, nan, 7),
            command_long(
                MavCmd::MAV_CMD_DO_SET_PLATES,
                [0.1, 0.1, 2.0, 0.0, 0.0, 0.0, 0.0],
            ),
        ],
    );
    let mut sticks: Vec<MavMessage> = vec![manual_control(0, 0, 500, 0); 3];
    sticks.extend([
        set_mode(1, 0), // MANUAL
        arm(true),
        manual_control(200, -100, 700, 50),
        set_mode(1, 7), // STABILIZED
        manual_control(0, 300, 600, 0),
        set_mode(5, 0), // ACRO
        manual_control(-100, 0, 650, -300),
    ]);
    add(
        "sticks",
        control(Start::Ground, false, 6, 2),
        0,
        GCS,
        sticks,
    );
    add(
        "failsafes",
        control(Start::Mission, false, 7, 3),
        0,
        GCS,
        vec![
            param_set("NAV_DLL_ACT", int(2), INT32),
            param_set("COM_DL_LOSS_T", 1.0, REAL32),
            param_set("BAT1_CAPACITY", 10.0, REAL32),
            param_set("GF_ACTION", int(5), INT32),
            mission_count(1, FENCE),
            item(
                0,
                FENCE,
                MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                MavFrame::MAV_FRAME_GLOBAL,
                [3.0, 0.0, 0.0, 0.0],
                lat,
                lon,
                0.0,
            ),
        ],
    );
    let mut misc = vec![
        MavMessage::PING(PING_DATA {
            time_usec: 1,
            seq: 2,
            target_system: 0,
            target_component: 0,
        }),
        MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: 0,
            ts1: 12345,
            ..Default::default()
        }),
        MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
            req_message_rate: 50,
            target_system: 1,
            target_component: 1,
            req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
            start_stop: 1,
        }),
        command_long(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [33.0, 1000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        command_long(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        command_long(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [53100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq: 0,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        }),
    ];
    misc.push(command_long(MavCmd::MAV_CMD_DO_DIGICAM_CONTROL, [0.0; 7]));
    add("misc", control(Start::Armed, false, 4, 2), 0, GCS, misc);

    seeds.push(two_partners);

    // MAVLink 1: no extension fields (mission_type, opaque_id) on the wire.
    let v1 = vec![
        gcs_heartbeat(),
        param_list(),
        arm(true),
        takeoff(),
        mission_count(1, MISSION),
        mission_plan().remove(1),
    ];
    seeds.push(Seed::of(
        "mavlink1",
        control(Start::Ground, false, 6, 2),
        0,
        &stream_v1(GCS, &v1),
        v1.len(),
    ));

    // Frames the dialect cannot decode: a command with an unknown id, a mission item in an
    // unknown frame (payload bytes 28..30 and 34; a MAVLink 2 payload starts at byte 10).
    let mut unknown = stream(GCS, &[arm(true)]);
    unknown[10 + 28..10 + 30].copy_from_slice(&60_000u16.to_le_bytes());
    let mut odd_item = stream(GCS, &[mission_plan().remove(1)]);
    odd_item[10 + 34] = 250;
    let mut bytes = stream(GCS, &[mission_count(1, MISSION)]);
    bytes.extend(unknown);
    bytes.extend(odd_item);
    crate::fix_checksums(&mut bytes);
    seeds.push(Seed::of(
        "undecodable",
        control(Start::Ground, true, 1, 1),
        0,
        &bytes,
        3,
    ));

    // Garbage around and between frames (false starts too short to swallow a frame), pushed
    // in pieces of 7 bytes.
    let mut bytes = vec![0x55, 0xfd, 0x02, 0xfe, 0x01, 0x00];
    bytes.extend(stream(GCS, &[gcs_heartbeat(), param_read("SV_EP_P", -1)]));
    bytes.extend([0x00, 0xfd, 0x00, 0x07]);
    bytes.extend(stream(GCS, &[plate_setpoint(0.1, 0.1, 0)]));
    seeds.push(Seed::of(
        "garbage-between-frames",
        control(Start::Flying, false, 2, 1),
        7,
        &bytes,
        3,
    ));

    // UDP datagrams that each begin with a false start marker announcing more bytes than the
    // datagram has: as a stream, the framer would wait for them and hold back the frames.
    let reads = [
        param_read("SV_EP_P", -1),
        param_read("SV_EP_I", -1),
        param_read("SV_EP_D", -1),
    ];
    let frames = stream(GCS, &reads);
    let len = frames.len() / reads.len();
    let false_start = [0xfd, 0xf0, 0x00];
    let bytes: Vec<u8> = frames
        .chunks(len)
        .flat_map(|f| false_start.iter().chain(f).copied())
        .collect();
    let pieces = crate::Pieces {
        size: u8::try_from(false_start.len() + len).expect("a short frame"),
        datagrams: true,
    };
    seeds.push(Seed::of(
        "datagrams-with-false-starts",
        control(Start::Flying, false, 1, 1),
        pieces.bits(),
        &bytes,
        reads.len(),
    ));
    seeds
}

/// A libFuzzer dictionary: frame markers, the ids of the messages and commands the vehicle
/// handles (as little-endian bytes), and every parameter name.
pub fn dictionary() -> String {
    let mut lines = vec![
        "stx_v2=\"\\xfd\"".to_string(),
        "stx_v1=\"\\xfe\"".to_string(),
        "nan=\"\\x00\\x00\\xc0\\x7f\"".to_string(),
        "inf=\"\\x00\\x00\\x80\\x7f\"".to_string(),
        "one=\"\\x00\\x00\\x80\\x3f\"".to_string(),
    ];
    let hex = |bytes: &[u8]| {
        bytes
            .iter()
            .map(|b| format!("\\x{b:02x}"))
            .collect::<String>()
    };
    let messages: [(&str, u32); 22] = [
        ("heartbeat", 0),
        ("set_mode", 11),
        ("param_request_read", 20),
        ("param_request_list", 21),
        ("param_set", 23),
        ("mission_request", 40),
        ("mission_set_current", 41),
        ("mission_request_list", 43),
        ("mission_count", 44),
        ("mission_clear_all", 45),
        ("mission_ack", 47),
        ("request_data_stream", 66),
        ("manual_control", 69),
        ("mission_item_int", 73),
        ("command_int", 75),
        ("command_long", 76),
        ("set_attitude_target", 82),
        ("set_position_target_local_ned", 84),
        ("set_position_target_global_int", 86),
        ("timesync", 111),
        ("file_transfer_protocol", 110),
        ("plate_setpoint", 53101),
    ];
    for (name, id) in messages {
        lines.push(format!("msg_{name}=\"{}\"", hex(&id.to_le_bytes()[..3])));
    }
    let commands = [
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        MavCmd::MAV_CMD_NAV_LAND,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        MavCmd::MAV_CMD_DO_SET_HOME,
        MavCmd::MAV_CMD_DO_JUMP,
        MavCmd::MAV_CMD_MISSION_START,
        MavCmd::MAV_CMD_DO_SET_PLATES,
        MavCmd::MAV_CMD_PREFLIGHT_STORAGE,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        MavCmd::MAV_CMD_NAV_RALLY_POINT,
    ];
    for c in commands {
        lines.push(format!(
            "cmd_{}=\"{}\"",
            c as u16,
            hex(&(c as u16).to_le_bytes())
        ));
    }
    for d in DEFS {
        lines.push(format!("param_{}=\"{}\"", d.name, d.name));
    }
    lines.join("\n") + "\n"
}
