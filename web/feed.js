// The snapshot message, read: the one module that reads the feed's fields; the rest of the page
// is handed what `readSnapshot` returns. Depends on nothing.
//
// The message is defined once, in Rust: `Snapshot`, `Pose`, `Detail` and `ZoneOutline` in
// src/web/feed.rs, serialized as they are, with `type` and `selected` added by the connection.
// Every field it sends is either read here or named in UNUSED with the reason the page leaves
// it; tests/python/test_web_feed.py runs `readSnapshot` on a real snapshot and fails on a field
// read here that Rust does not send, and on a field sent that is neither read nor in UNUSED.

// The fields sent that the page does not read, by their path in the message ("[]": every
// element of an array), with why.
export const UNUSED = {
  'poses[].sysid': "the fleet is drawn by index; the selected vehicle's system id comes with its detail",
  'poses[].armed': "the fleet is drawn alike armed or not; the selected vehicle's armed state comes with its detail",
  'details[].omega': 'the page charts the attitude, not the body rates (in the protocol for other clients of /ws)',
  'details[].home_geo': 'the page draws home in the view frame (home_ned); the geodetic point is for other clients of /ws',
  'details[].origin_geo': 'the page draws in the view frame (origin_ned); the geodetic origin is for other clients of /ws',
  'details[].mission_current': 'the page draws the whole mission, not which item is current',
};

function readPose(p) {
  return { ned: p.ned, q: p.q, plates: p.plates, thrust: p.thrust };
}

function readZone(z) {
  return { inclusion: z.inclusion, ne: z.ne };
}

function readDetail(d) {
  return {
    index: d.index,
    sysid: d.sysid,
    vel_ned: d.vel_ned,
    rpy: d.rpy,
    rpy_sp: d.rpy_sp,
    plates: d.plates,
    plates_sp: d.plates_sp,
    plate_mode: d.plate_mode,
    plate_travel_m: d.plate_travel_m,
    com_xy: d.com_xy,
    inertia: d.inertia,
    arm_length_m: d.arm_length_m,
    alt_m: d.alt_m,
    mode: d.mode,
    armed: d.armed,
    landed: d.landed,
    battery: d.battery,
    battery_v: d.battery_v,
    failsafe: d.failsafe,
    target_ned: d.target_ned,
    home_ned: d.home_ned,
    origin_ned: d.origin_ned,
    mission: d.mission,
    fence: d.fence.map(readZone),
    signing_required: d.signing_required,
  };
}

// A `snapshot` message as the page uses it: the same names, only the fields read.
export function readSnapshot(m) {
  return {
    t_s: m.t_s,
    selected: m.selected,
    poses: m.poses.map(readPose),
    details: m.details.map(readDetail),
  };
}

// The detail of the selected vehicle in a read snapshot, or undefined.
export function selectedDetail(snap) {
  return snap.details.find((x) => x.index === snap.selected);
}

// The selected vehicle of a read snapshot, flattened as the HUD and the charts take it (the
// replay makes the same from a trace row), or null while its detail has not come.
export function liveState(snap) {
  const p = snap.poses[snap.selected];
  const d = selectedDetail(snap);
  if (!p || !d) return null;
  const [n, e, dd] = p.ned;
  return {
    t: snap.t_s, n, e, d: dd, alt: d.alt_m,
    speed: Math.hypot(d.vel_ned[0], d.vel_ned[1], d.vel_ned[2]),
    roll: d.rpy[0], pitch: d.rpy[1], yaw: d.rpy[2],
    roll_sp: d.rpy_sp[0], pitch_sp: d.rpy_sp[1], yaw_sp: d.rpy_sp[2],
    ep1: d.plates[0], ep2: d.plates[1], ep1_sp: d.plates_sp[0], ep2_sp: d.plates_sp[1],
    plate_mode: d.plate_mode, com_x: d.com_xy[0], com_y: d.com_xy[1], inertia: d.inertia,
    thrust: p.thrust, mode: d.mode, armed: d.armed, landed: d.landed, battery: d.battery,
    battery_v: d.battery_v, failsafe: d.failsafe, signing_required: d.signing_required,
    sysid: d.sysid,
  };
}
