//! The mission microservice for the mission, fence and rally plans: upload, download, clear,
//! set-current, MISSION_CURRENT and MISSION_ITEM_REACHED; and the conversion between mission
//! items and the vehicle's domain types.
//!
//! Sans-IO and on simulation time. An upload is bound to one partner (system and component):
//! the vehicle asks that partner for each item in turn with MISSION_REQUEST_INT (addressed to
//! the partner, which MAVProxy requires), asks again after [`RETRY_S`] of silence and gives up
//! after [`MAX_RETRIES`] with MAV_MISSION_OPERATION_CANCELLED, on both clocks (see
//! [`crate::vehicle::inputs`]). Others trying to upload or clear
//! meanwhile get MAV_MISSION_DENIED. Items are checked as they arrive and the finished plan as
//! a whole; any error ends the upload with the MISSION_ACK code that names the problem, and the
//! stored plan stays as it was: items are staged and swapped in only on success. Plans are
//! stored exactly as uploaded, so a download returns the upload bit for bit. Downloads need no
//! state and are served to anyone. PX4 conventions: the first item is seq 0 (no home item),
//! an item received twice is ignored, an item from the future ends the upload with
//! MAV_MISSION_INVALID_SEQUENCE. Unlike PX4, the deprecated float protocol (a non-INT
//! MISSION_REQUEST or MISSION_ITEM) is answered MAV_MISSION_UNSUPPORTED.

mod items;

pub use items::{ItemError, PlanError};

use super::dialect::{
    MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA, MISSION_ITEM_REACHED_DATA,
    MISSION_REQUEST_INT_DATA, MavMessage, MavMissionResult, MavMissionType, MissionState,
};
use super::telemetry::{self, PlanStatus};
use super::{Dest, LinkId, Outbox};
use crate::mavlink::mission_files::{PlanItem, PlanSet};
use crate::vehicle::mission::{MAX_ITEMS, Mission, MissionError};
use crate::vehicle::{Autopilot, Command, Moment, Outcome, Severity};
use items::*;

/// Silence from the uploading partner after which the item is requested again, s: of
/// simulation time, and of wall time too when the wall time is known.
pub const RETRY_S: f64 = 0.5;
/// Requests sent again before an upload is given up (5 s of silence in all, as PX4).
pub const MAX_RETRIES: u32 = 10;

/// A stored plan and its id.
#[derive(Clone, Debug, Default)]
struct Stored {
    items: Vec<PlanItem>,
    id: u32,
}

/// An upload in progress.
#[derive(Clone, Debug)]
struct Upload {
    partner: (u8, u8),
    link: LinkId,
    kind: Kind,
    count: u16,
    staged: Vec<PlanItem>,
    last_request: Moment,
    retries: u32,
}

/// The upload that finished last (to answer a repeat of its last item whose ACK was lost).
#[derive(Clone, Copy, Debug)]
struct Finished {
    partner: (u8, u8),
    kind: Kind,
    count: u16,
    id: u32,
}

/// An item as it arrived: decoded, or known only by its sequence and why it did not decode.
struct Incoming {
    seq: u16,
    kind: Option<Kind>,
    item: Result<PlanItem, ItemError>,
}

/// Stored plans and the upload in progress.
#[derive(Default)]
pub struct Service {
    plans: [Stored; 3],
    upload: Option<Upload>,
    finished: Option<Finished>,
    announced: Option<(u16, u16, MissionState)>,
}

/// The answer to a mission message whose mission_type is no MAV_MISSION_TYPE: unsupported
/// (reported as a mission-type answer, since the wire type cannot carry the value sent).
pub(crate) fn unsupported_type_ack(to: (u8, u8)) -> MavMessage {
    ack(
        to,
        MavMissionResult::MAV_MISSION_UNSUPPORTED,
        MavMissionType::MAV_MISSION_TYPE_MISSION,
        0,
    )
}

fn ack(to: (u8, u8), result: MavMissionResult, t: MavMissionType, id: u32) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.0,
        target_component: to.1,
        mavtype: result,
        mission_type: t,
        opaque_id: id,
    })
}

fn request(to: (u8, u8), seq: u16, kind: Kind) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: to.0,
        target_component: to.1,
        mission_type: kind.wire(),
    })
}

impl Service {
    /// The stored plans and the mission's progress, as MISSION_CURRENT reports them.
    pub fn plan_status(&self, ap: &Autopilot) -> PlanStatus {
        PlanStatus {
            current: ap.mission().current(),
            total: self.plans[0].items.len() as u16,
            state: telemetry::mission_state(ap.mission_state()),
            mission_id: self.plans[0].id,
            fence_id: self.plans[1].id,
            rally_id: self.plans[2].id,
        }
    }

    /// Stores plans given at start (`--mission`), checked exactly as an upload would be.
    pub fn load_plans(&mut self, ap: &mut Autopilot, plans: &PlanSet) -> Result<(), PlanError> {
        for (kind, items) in [
            (Kind::Mission, &plans.mission),
            (Kind::Fence, &plans.fence),
            (Kind::Rally, &plans.rally),
        ] {
            if items.len() > MAX_ITEMS {
                return Err(PlanError {
                    plan: kind.name(),
                    seq: MAX_ITEMS,
                    error: item_err(
                        MavMissionResult::MAV_MISSION_NO_SPACE,
                        format!("{} items, at most {MAX_ITEMS} fit", items.len()),
                    ),
                });
            }
            for (seq, it) in items.iter().enumerate() {
                check_item(kind, it).map_err(|error| PlanError {
                    plan: kind.name(),
                    seq,
                    error,
                })?;
            }
        }
        // All checked: install each (a plan-level error still leaves nothing half-done per plan).
        for (kind, items) in [
            (Kind::Mission, &plans.mission),
            (Kind::Fence, &plans.fence),
            (Kind::Rally, &plans.rally),
        ] {
            self.install(ap, kind, items.clone())
                .map_err(|(seq, error)| PlanError {
                    plan: kind.name(),
                    seq,
                    error,
                })?;
        }
        Ok(())
    }

    /// Turns a complete, item-checked plan into the vehicle's and stores it; returns its id.
    fn install(
        &mut self,
        ap: &mut Autopilot,
        kind: Kind,
        items: Vec<PlanItem>,
    ) -> Result<u32, (usize, ItemError)> {
        match kind {
            Kind::Mission => {
                let domain = items
                    .iter()
                    .enumerate()
                    .map(|(i, it)| mission_item(it).map_err(|e| (i, e)))
                    .collect::<Result<Vec<_>, _>>()?;
                let mission = Mission::new(domain).map_err(|e| match e {
                    MissionError::TooMany(n) => (
                        n,
                        item_err(MavMissionResult::MAV_MISSION_NO_SPACE, e.to_string()),
                    ),
                    MissionError::JumpTarget { seq, .. } => (
                        seq,
                        item_err(MavMissionResult::MAV_MISSION_INVALID_PARAM1, e.to_string()),
                    ),
                })?;
                let current = items.iter().position(|it| it.current == 1).unwrap_or(0);
                ap.set_mission(mission, current as u16);
            }
            Kind::Fence => {
                let zones = fence_zones(&items)?;
                ap.set_fence(&zones);
            }
            Kind::Rally => {
                let points = items
                    .iter()
                    .enumerate()
                    .map(|(i, it)| rally_point(it).map_err(|e| (i, e)))
                    .collect::<Result<Vec<_>, _>>()?;
                ap.set_rally(points);
            }
        }
        let id = plan_id(kind, &items);
        self.plans[kind as usize] = Stored { items, id };
        Ok(id)
    }

    /// Handles a mission-protocol message from `from` on `link`; false when `msg` is not one.
    pub fn handle(
        &mut self,
        ap: &mut Autopilot,
        msg: &MavMessage,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) -> bool {
        match msg {
            MavMessage::MISSION_COUNT(c) => self.on_count(ap, c, from, link, out),
            MavMessage::MISSION_ITEM_INT(m) => {
                let incoming = Incoming {
                    seq: m.seq,
                    kind: Kind::from_wire(m.mission_type),
                    item: Ok(plan_item(m)),
                };
                self.on_item(ap, incoming, from, link, out);
            }
            MavMessage::MISSION_ITEM(m) => {
                // Only MISSION_ITEM_INT is ever requested.
                let incoming = Incoming {
                    seq: m.seq,
                    kind: Kind::from_wire(m.mission_type),
                    item: Err(item_err(
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        "MISSION_ITEM is not supported: send MISSION_ITEM_INT",
                    )),
                };
                self.on_item(ap, incoming, from, link, out);
            }
            MavMessage::MISSION_REQUEST_INT(r) => self.on_request(r, from, link, out),
            MavMessage::MISSION_REQUEST(r) => {
                // PX4: the float protocol is not served.
                out.reply(
                    Dest::Link(link),
                    ack(
                        from,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        r.mission_type,
                        0,
                    ),
                );
            }
            MavMessage::MISSION_REQUEST_LIST(r) => {
                let reply = match Kind::from_wire(r.mission_type) {
                    Some(k) => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count: self.plans[k as usize].items.len() as u16,
                        target_system: from.0,
                        target_component: from.1,
                        mission_type: r.mission_type,
                        opaque_id: self.plans[k as usize].id,
                    }),
                    None => ack(from, MavMissionResult::MAV_MISSION_ERROR, r.mission_type, 0),
                };
                out.reply(Dest::Link(link), reply);
            }
            MavMessage::MISSION_CLEAR_ALL(c) => self.on_clear(ap, c, from, link, out),
            MavMessage::MISSION_SET_CURRENT(s) => {
                let outcome = ap.command(Command::SetMissionCurrent {
                    seq: s.seq,
                    reset_jumps: false,
                });
                // Success is told by MISSION_CURRENT to everyone; failure by the autopilot's
                // STATUSTEXT.
                if outcome == Outcome::Accepted {
                    let summary = self.plan_status(ap);
                    out.reply(Dest::All, telemetry::mission_current(ap, &summary));
                    self.announced = Some((summary.current, summary.total, summary.state));
                }
            }
            MavMessage::MISSION_ACK(_) => {
                // The partner ending its own upload (a cancellation or an error on its side).
                if self.upload.as_ref().is_some_and(|u| u.partner == from) {
                    self.upload = None;
                    ap.notify(Severity::Warning, "Mission upload cancelled by the sender");
                }
            }
            _ => return false,
        }
        true
    }

    /// A MISSION_ITEM_INT that did not decode (unknown command id, frame or mission type).
    #[allow(clippy::too_many_arguments)]
    pub fn undecodable_item(
        &mut self,
        ap: &mut Autopilot,
        seq: u16,
        command: u16,
        frame: u8,
        mission_type: u8,
        known_command: bool,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        let error = if known_command {
            item_err(
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                format!("frame {frame} is not supported"),
            )
        } else {
            item_err(
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                format!("command {command} is not supported"),
            )
        };
        let incoming = Incoming {
            seq,
            kind: Kind::from_raw(mission_type),
            item: Err(error),
        };
        self.on_item(ap, incoming, from, link, out);
    }

    fn busy_with_other(&self, from: (u8, u8)) -> bool {
        self.upload.as_ref().is_some_and(|u| u.partner != from)
    }

    fn on_count(
        &mut self,
        ap: &mut Autopilot,
        c: &MISSION_COUNT_DATA,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        let t = c.mission_type;
        let Some(kind) = Kind::from_wire(t) else {
            out.reply(
                Dest::Link(link),
                ack(from, MavMissionResult::MAV_MISSION_ERROR, t, 0),
            );
            return;
        };
        if self.busy_with_other(from) {
            out.reply(
                Dest::Link(link),
                ack(from, MavMissionResult::MAV_MISSION_DENIED, t, 0),
            );
            return;
        }
        // The same partner starting again (e.g. its first request was lost): start over.
        self.upload = None;
        self.finished = None;
        if usize::from(c.count) > MAX_ITEMS {
            ap.notify(
                Severity::Error,
                format!(
                    "Mission upload refused: {} items, at most {MAX_ITEMS} fit",
                    c.count
                ),
            );
            out.reply(
                Dest::Link(link),
                ack(from, MavMissionResult::MAV_MISSION_NO_SPACE, t, 0),
            );
            return;
        }
        if c.count == 0 {
            // An empty upload clears the plan.
            let _ = self.install(ap, kind, Vec::new());
            out.reply(
                Dest::Link(link),
                ack(from, MavMissionResult::MAV_MISSION_ACCEPTED, t, 0),
            );
            return;
        }
        self.upload = Some(Upload {
            partner: from,
            link,
            kind,
            count: c.count,
            staged: Vec::with_capacity(usize::from(c.count)),
            last_request: ap.moment(),
            retries: 0,
        });
        out.reply(Dest::Link(link), request(from, 0, kind));
    }

    fn fail_upload(
        &mut self,
        ap: &mut Autopilot,
        result: MavMissionResult,
        why: &str,
        out: &mut Outbox,
    ) {
        if let Some(up) = self.upload.take() {
            ap.notify(
                Severity::Error,
                format!("{} upload failed: {why}", capitalised(up.kind.name())),
            );
            out.reply(
                Dest::Link(up.link),
                ack(up.partner, result, up.kind.wire(), 0),
            );
        }
    }

    fn on_item(
        &mut self,
        ap: &mut Autopilot,
        inc: Incoming,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        let Some(up) = self.upload.as_ref() else {
            // The repeat of the last item of the upload that just finished: its ACK was lost.
            if let Some(f) = self.finished
                && f.partner == from
                && inc.kind == Some(f.kind)
                && u32::from(inc.seq) + 1 == u32::from(f.count)
            {
                out.reply(
                    Dest::Link(link),
                    ack(
                        from,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                        f.kind.wire(),
                        f.id,
                    ),
                );
            }
            // Otherwise there is no transfer to add it to: ignored (as PX4).
            return;
        };
        if up.partner != from {
            let t = inc
                .kind
                .map_or(MavMissionType::MAV_MISSION_TYPE_MISSION, Kind::wire);
            out.reply(
                Dest::Link(link),
                ack(from, MavMissionResult::MAV_MISSION_DENIED, t, 0),
            );
            return;
        }
        if inc.kind != Some(up.kind) {
            let why = format!(
                "an item of another plan type arrived in a {} upload",
                up.kind.name()
            );
            self.fail_upload(ap, MavMissionResult::MAV_MISSION_ERROR, &why, out);
            return;
        }
        let expected = up.staged.len() as u16;
        if inc.seq < expected {
            // A duplicate (our next request crossed it): ignored; the retry timer covers loss.
            return;
        }
        if inc.seq > expected {
            let why = format!("item {} arrived, item {expected} was expected", inc.seq);
            self.fail_upload(
                ap,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                &why,
                out,
            );
            return;
        }
        let kind = up.kind;
        let item = match inc.item.and_then(|it| check_item(kind, &it).map(|()| it)) {
            Ok(it) => it,
            Err(e) => {
                let why = format!("item {}: {}", inc.seq, e.reason);
                self.fail_upload(ap, e.code, &why, out);
                return;
            }
        };
        let now = ap.moment();
        let Some(up) = self.upload.as_mut() else {
            return;
        };
        up.staged.push(item);
        up.retries = 0;
        up.last_request = now;
        if up.staged.len() < usize::from(up.count) {
            let next = request(up.partner, up.staged.len() as u16, up.kind);
            let link = up.link;
            out.reply(Dest::Link(link), next);
            return;
        }
        let Some(up) = self.upload.take() else {
            return;
        };
        match self.install(ap, up.kind, up.staged) {
            Ok(id) => {
                self.finished = Some(Finished {
                    partner: up.partner,
                    kind: up.kind,
                    count: up.count,
                    id,
                });
                out.reply(
                    Dest::Link(up.link),
                    ack(
                        up.partner,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                        up.kind.wire(),
                        id,
                    ),
                );
            }
            Err((seq, e)) => {
                ap.notify(
                    Severity::Error,
                    format!(
                        "{} upload failed: item {seq}: {}",
                        capitalised(up.kind.name()),
                        e.reason
                    ),
                );
                out.reply(
                    Dest::Link(up.link),
                    ack(up.partner, e.code, up.kind.wire(), 0),
                );
            }
        }
    }

    fn on_request(
        &mut self,
        r: &MISSION_REQUEST_INT_DATA,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        let reply = Kind::from_wire(r.mission_type).and_then(|k| {
            self.plans[k as usize]
                .items
                .get(usize::from(r.seq))
                .and_then(|it| item_message(it, r.seq, k, from))
        });
        let reply = reply.unwrap_or_else(|| {
            ack(
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                r.mission_type,
                0,
            )
        });
        out.reply(Dest::Link(link), reply);
    }

    fn on_clear(
        &mut self,
        ap: &mut Autopilot,
        c: &MISSION_CLEAR_ALL_DATA,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        let t = c.mission_type;
        if self.busy_with_other(from) {
            out.reply(
                Dest::Link(link),
                ack(from, MavMissionResult::MAV_MISSION_DENIED, t, 0),
            );
            return;
        }
        let kinds: &[Kind] = match t {
            MavMissionType::MAV_MISSION_TYPE_ALL => &[Kind::Mission, Kind::Fence, Kind::Rally],
            other => match Kind::from_wire(other) {
                Some(Kind::Mission) => &[Kind::Mission],
                Some(Kind::Fence) => &[Kind::Fence],
                Some(Kind::Rally) => &[Kind::Rally],
                None => &[],
            },
        };
        self.upload = None;
        self.finished = None;
        for k in kinds {
            let _ = self.install(ap, *k, Vec::new());
        }
        out.reply(
            Dest::Link(link),
            ack(from, MavMissionResult::MAV_MISSION_ACCEPTED, t, 0),
        );
    }

    /// One step: retries and timeouts of the upload, MISSION_ITEM_REACHED for every item the
    /// vehicle reached, and MISSION_CURRENT whenever the current item, count or state changes.
    pub fn step(&mut self, ap: &mut Autopilot, out: &mut Outbox) {
        if let Some(up) = self.upload.as_mut()
            && ap.time_since(up.last_request) >= RETRY_S
        {
            if up.retries >= MAX_RETRIES {
                let why = format!(
                    "no answer for item {} after {MAX_RETRIES} requests",
                    up.staged.len()
                );
                self.fail_upload(
                    ap,
                    MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                    &why,
                    out,
                );
            } else {
                up.retries += 1;
                up.last_request = ap.moment();
                let again = request(up.partner, up.staged.len() as u16, up.kind);
                let link = up.link;
                out.reply(Dest::Link(link), again);
            }
        }
        for seq in ap.take_mission_reached() {
            out.reply(
                Dest::All,
                MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq }),
            );
        }
        let summary = self.plan_status(ap);
        let now_state = (summary.current, summary.total, summary.state);
        if self.announced != Some(now_state) {
            self.announced = Some(now_state);
            out.reply(Dest::All, telemetry::mission_current(ap, &summary));
        }
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests;
