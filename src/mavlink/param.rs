//! The parameter microservice (protocol v1): list, read by name or index, set with echo, and
//! PARAM_ERROR for what cannot be done. REAL32 and INT32 only, INT32 encoded byte-wise into
//! the float field as PX4 does. An accepted set is saved to the [`ParamStore`] before it takes
//! effect and is echoed; one that cannot be saved is refused like an invalid one.
//! MAV_CMD_PREFLIGHT_STORAGE reads, writes or resets the store.

use super::dialect::mavlink_core;
use super::dialect::{
    MavMessage, MavParamError, MavParamType, MavResult, PARAM_ERROR_DATA, PARAM_REQUEST_READ_DATA,
    PARAM_SET_DATA, PARAM_VALUE_DATA,
};
use super::{Dest, LinkId, Outbox};
use crate::params::{DEFS, ParamSet, ParamStore, ParamType, ParamValue, index_of};
use crate::vehicle::{Autopilot, Severity};

/// Parameters sent per step while a list download runs on a link.
const LIST_PER_STEP: usize = 4;

/// A list download in progress on one link.
#[derive(Clone, Debug, Default)]
pub struct ListStream {
    next: Option<usize>,
}

impl ListStream {
    /// Starts (or restarts) sending every parameter once.
    pub fn start(&mut self) {
        self.next = Some(0);
    }

    /// The next few PARAM_VALUEs of the download, if one is running.
    pub fn poll(&mut self, ap: &Autopilot) -> Vec<MavMessage> {
        let Some(start) = self.next else {
            return Vec::new();
        };
        let end = (start + LIST_PER_STEP).min(DEFS.len());
        self.next = (end < DEFS.len()).then_some(end);
        (start..end)
            .filter_map(|i| value_message(ap.params(), i))
            .collect()
    }
}

/// The parameter service's own state: where sets persist, and what they are saved over.
pub struct Service {
    store: Option<Box<dyn ParamStore>>,
    /// Defaults with the `--params` overlays: what a reset returns to.
    base: ParamSet,
}

impl Service {
    /// A service without persistence; a reset returns to `base`.
    pub fn new(base: ParamSet) -> Service {
        Service { store: None, base }
    }

    /// A service that saves every accepted set to `store`.
    pub fn with_store(store: Box<dyn ParamStore>, base: ParamSet) -> Service {
        Service {
            store: Some(store),
            base,
        }
    }
}

fn name_bytes(name: &str) -> CharArray16 {
    let mut b = [0u8; 16];
    let n = name.len().min(16);
    b[..n].copy_from_slice(&name.as_bytes()[..n]);
    b.into()
}

type CharArray16 = mavlink_core::types::CharArray<16>;

/// The wire form of a value: REAL32 as is, INT32 byte-wise in the float.
fn encode(v: ParamValue) -> (f32, MavParamType) {
    match v {
        ParamValue::Real(r) => (r as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
        ParamValue::Int(i) => (f32::from_bits(i as u32), MavParamType::MAV_PARAM_TYPE_INT32),
    }
}

/// PARAM_VALUE for parameter `index`.
pub fn value_message(params: &ParamSet, index: usize) -> Option<MavMessage> {
    let def = DEFS.get(index)?;
    let (param_value, param_type) = encode(params.get(index)?);
    Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value,
        param_count: DEFS.len() as u16,
        param_index: index as u16,
        param_id: name_bytes(def.name),
        param_type,
    }))
}

fn error(index: i16, name: &str, err: MavParamError, to: (u8, u8)) -> MavMessage {
    MavMessage::PARAM_ERROR(PARAM_ERROR_DATA {
        param_index: index,
        target_system: to.0,
        target_component: to.1,
        param_id: name_bytes(name),
        error: err,
    })
}

/// A REAL32 value as the parameter's f64: the number the float was written from, which is
/// the shortest decimal that rounds to it (0.3 for 0.30000001192…, 4.2 for 4.19999980…), so
/// that a value a ground station sets equals the same value in a parameter file: a limit
/// sent as its float is the limit, a value keeps its place in the rules between parameters,
/// and it is saved as it was typed.
fn wire_real(value: f32) -> f64 {
    value.to_string().parse::<f64>().unwrap_or(f64::from(value))
}

/// The parameter name in a 16-byte field that may lack its NUL.
fn name_of(id: &CharArray16) -> String {
    let bytes: &[u8] = &id[..];
    let end = bytes.iter().position(|b| *b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

impl Service {
    /// PARAM_REQUEST_READ from `link`: the value, or PARAM_ERROR, back to the sender.
    pub fn read(
        &self,
        ap: &Autopilot,
        r: &PARAM_REQUEST_READ_DATA,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        for m in self.read_replies(ap, r, from) {
            out.reply(Dest::Link(link), m);
        }
    }

    /// A PARAM_SET from `link` whose param_type is no MAV_PARAM_TYPE: refused as a type
    /// mismatch (PARAM_ERROR and the unchanged value), or DOES_NOT_EXIST for an unknown name.
    pub fn wrong_type(
        &self,
        ap: &Autopilot,
        param_id: &[u8; 16],
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        for m in self.wrong_type_replies(ap, param_id, from) {
            out.reply(Dest::Link(link), m);
        }
    }

    /// PARAM_SET from `link`: on success the new value goes to every link; otherwise
    /// PARAM_ERROR and the unchanged value go back to the sender.
    pub fn set(
        &mut self,
        ap: &mut Autopilot,
        p: &PARAM_SET_DATA,
        from: (u8, u8),
        link: LinkId,
        out: &mut Outbox,
    ) {
        let (to_all, to_sender) = self.set_replies(ap, p, from);
        for m in to_sender {
            out.reply(Dest::Link(link), m);
        }
        for m in to_all {
            out.reply(Dest::All, m);
        }
    }

    fn read_replies(
        &self,
        ap: &Autopilot,
        r: &PARAM_REQUEST_READ_DATA,
        from: (u8, u8),
    ) -> Vec<MavMessage> {
        let name = name_of(&r.param_id);
        let index = if r.param_index >= 0 {
            Some(r.param_index as usize).filter(|i| *i < DEFS.len())
        } else {
            index_of(&name)
        };
        match index.and_then(|i| value_message(ap.params(), i)) {
            Some(m) => vec![m],
            None => vec![error(
                r.param_index,
                &name,
                MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                from,
            )],
        }
    }

    fn wrong_type_replies(
        &self,
        ap: &Autopilot,
        param_id: &[u8; 16],
        from: (u8, u8),
    ) -> Vec<MavMessage> {
        let name = name_of(&CharArray16::from(*param_id));
        let Some(index) = index_of(&name) else {
            return vec![error(
                -1,
                &name,
                MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                from,
            )];
        };
        let mut v = vec![error(
            index as i16,
            &name,
            MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH,
            from,
        )];
        v.extend(value_message(ap.params(), index));
        v
    }

    /// Returns (to all links, to the sender's link).
    fn set_replies(
        &mut self,
        ap: &mut Autopilot,
        p: &PARAM_SET_DATA,
        from: (u8, u8),
    ) -> (Vec<MavMessage>, Vec<MavMessage>) {
        let name = name_of(&p.param_id);
        let Some(index) = index_of(&name) else {
            return (
                Vec::new(),
                vec![error(
                    -1,
                    &name,
                    MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                    from,
                )],
            );
        };
        let def = &DEFS[index];
        let value = match (def.kind, p.param_type) {
            (ParamType::Real, MavParamType::MAV_PARAM_TYPE_REAL32) => {
                Some(ParamValue::Real(wire_real(p.param_value)))
            }
            (ParamType::Int, MavParamType::MAV_PARAM_TYPE_INT32) => {
                Some(ParamValue::Int(p.param_value.to_bits() as i32))
            }
            _ => None,
        };
        let refuse = |err: MavParamError, ap: &Autopilot| {
            let mut v = vec![error(index as i16, &name, err, from)];
            v.extend(value_message(ap.params(), index));
            (Vec::new(), v)
        };
        let Some(value) = value else {
            return refuse(MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH, ap);
        };
        let mut next = ap.params().clone();
        let typed = match next.set(index, value) {
            Ok(v) => v,
            Err(_) => return refuse(MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, ap),
        };
        // In range on its own, but not with the others (a thrust range upside down, say).
        if let Some(c) = next.conflict() {
            ap.notify(Severity::Warning, format!("{name} not set: {c}"));
            return refuse(MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, ap);
        }
        // Saved first: a value the vehicle could not keep is not taken at all.
        if let Some(store) = self.store.as_mut()
            && let Err(e) = store.set(index, typed)
        {
            tracing::warn!("{name} not saved: {e}");
            ap.notify(
                Severity::Error,
                format!("{name} not set: cannot save it ({e})"),
            );
            return refuse(MavParamError::MAV_PARAM_ERROR_PERMISSION_DENIED, ap);
        }
        ap.set_params(next);
        (
            value_message(ap.params(), index).into_iter().collect(),
            Vec::new(),
        )
    }
}

impl Service {
    /// Takes up a parameter the vehicle changed itself (a calibration's result, as PX4's
    /// calibrations save theirs): saved to the store, and its PARAM_VALUE returned for every
    /// link, so that a ground station's copy follows.
    pub fn adopt(&mut self, ap: &mut Autopilot, index: usize) -> Option<MavMessage> {
        let value = ap.params().get(index)?;
        if let Some(store) = self.store.as_mut()
            && let Err(e) = store.set(index, value)
        {
            let name = DEFS.get(index).map_or("?", |d| d.name);
            tracing::warn!("{name} not saved: {e}");
            ap.notify(
                Severity::Error,
                format!("{name} not saved: cannot save it ({e})"),
            );
        }
        value_message(ap.params(), index)
    }
}

/// Takes `next` as the parameters in force and returns PARAM_VALUE for each that changed.
fn apply(ap: &mut Autopilot, next: ParamSet) -> Vec<MavMessage> {
    let changed: Vec<usize> = (0..DEFS.len())
        .filter(|i| ap.params().get(*i) != next.get(*i))
        .collect();
    ap.set_params(next);
    changed
        .into_iter()
        .filter_map(|i| value_message(ap.params(), i))
        .collect()
}

/// MAV_CMD_PREFLIGHT_STORAGE param1: 0 = read the saved values again, 1 = save the values in
/// force (those that differ from the defaults and `--params`), 2 or 4 = reset to the defaults
/// and `--params` and forget what was saved. The parameters that change are sent again.
/// Refused while armed, as PX4 refuses it: a reset or a reload in flight would change gains
/// and limits under the vehicle.
pub fn storage_command(
    ap: &mut Autopilot,
    svc: &mut Service,
    action: f32,
) -> (MavResult, Vec<MavMessage>) {
    if ap.armed() {
        ap.notify(
            Severity::Warning,
            "Parameter storage refused: disarm first".to_string(),
        );
        return (MavResult::MAV_RESULT_TEMPORARILY_REJECTED, Vec::new());
    }
    let failed = |ap: &mut Autopilot, what: &str, e: &dyn std::fmt::Display| {
        ap.notify(Severity::Error, format!("Parameter {what} failed: {e}"));
        (MavResult::MAV_RESULT_FAILED, Vec::new())
    };
    match action {
        0.0 => match svc.store.as_mut().map(|s| s.load(&svc.base)) {
            None => failed(ap, "load", &"no storage"),
            Some(Err(e)) => failed(ap, "load", &e),
            Some(Ok(p)) => match p.conflict() {
                Some(c) => failed(ap, "load", &c),
                None => (MavResult::MAV_RESULT_ACCEPTED, apply(ap, p)),
            },
        },
        1.0 => match svc
            .store
            .as_mut()
            .map(|s| s.save_all(ap.params(), &svc.base))
        {
            None => failed(ap, "save", &"no storage"),
            Some(Err(e)) => failed(ap, "save", &e),
            Some(Ok(())) => (MavResult::MAV_RESULT_ACCEPTED, Vec::new()),
        },
        2.0 | 4.0 => match svc.store.as_mut().map(|s| s.reset()) {
            Some(Err(e)) => failed(ap, "reset", &e),
            _ => {
                let base = svc.base.clone();
                (MavResult::MAV_RESULT_ACCEPTED, apply(ap, base))
            }
        },
        3.0 => (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new()),
        _ => (MavResult::MAV_RESULT_DENIED, Vec::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Node, Outgoing};
    use super::*;
    use crate::mavlink::dialect::MavCmd;
    use crate::params::MemoryStore;

    fn node_with(store: Option<MemoryStore>, base: ParamSet) -> Node {
        let mut n = super::super::test_node(base.clone(), 1);
        if let Some(s) = store {
            n.attach_param_store(Box::new(s), base);
        }
        n
    }

    fn send(n: &mut Node, msg: MavMessage) -> Vec<MavMessage> {
        n.handle(0, crate::mavlink::ground::frame(msg));
        n.drain()
            .filter_map(|q| match q.item {
                Outgoing::Msg(m) => Some(m),
                Outgoing::RawAck { .. } => None,
            })
            .collect()
    }

    fn set(name: &str, value: f32) -> MavMessage {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: name_bytes(name),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
    }

    fn storage(action: f32) -> MavMessage {
        let mut p = [0.0; 7];
        p[0] = action;
        crate::mavlink::ground::command_long(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, p)
    }

    fn values(msgs: &[MavMessage], name: &str) -> Vec<f32> {
        msgs.iter()
            .filter_map(|m| match m {
                MavMessage::PARAM_VALUE(v) if name_of(&v.param_id) == name => Some(v.param_value),
                _ => None,
            })
            .collect()
    }

    fn ack(msgs: &[MavMessage]) -> Option<MavResult> {
        msgs.iter().find_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
    }

    #[test]
    fn an_accepted_set_is_saved_then_echoed() {
        let store = MemoryStore::default();
        let mut n = node_with(Some(store.clone()), ParamSet::default());
        let got = send(&mut n, set("SV_ALT_P", 8.0));
        assert_eq!(values(&got, "SV_ALT_P"), vec![8.0]);
        assert_eq!(store.saved(), vec![("SV_ALT_P", ParamValue::Real(8.0))]);
        assert_eq!(n.autopilot().params().alt_p, 8.0);
    }

    #[test]
    fn a_set_that_cannot_be_saved_is_refused_and_changes_nothing() {
        let store = MemoryStore::default();
        store.set_failing(true);
        let mut n = node_with(Some(store.clone()), ParamSet::default());
        let got = send(&mut n, set("SV_ALT_P", 8.0));
        assert!(got.iter().any(|m| matches!(m, MavMessage::PARAM_ERROR(_))));
        assert_eq!(values(&got, "SV_ALT_P"), vec![10.1f32]);
        assert!(got.iter().any(|m| matches!(m, MavMessage::STATUSTEXT(_))));
        assert_eq!(n.autopilot().params().alt_p, 10.1);
        assert!(store.saved().is_empty());
    }

    #[test]
    fn every_limit_read_as_a_float_can_be_written_back() {
        let mut beyond = 0;
        for d in DEFS.iter().filter(|d| d.kind == ParamType::Real) {
            for limit in [d.min, d.max] {
                let wire = limit as f32;
                beyond += usize::from(d.validate(ParamValue::Real(f64::from(wire))).is_err());
                assert_eq!(wire_real(wire), limit, "{}", d.name);
                assert!(d.validate(ParamValue::Real(wire_real(wire))).is_ok());
            }
        }
        // The float nearest to many a limit lies beyond it: what this is about.
        assert!(beyond >= 5, "{beyond}");
        // In a set, too.
        let mut n = node_with(None, ParamSet::default());
        let got = send(&mut n, set("SIM_ROTOR_J", 0.001));
        assert_eq!(values(&got, "SIM_ROTOR_J"), vec![0.001f32]);
        assert_eq!(n.autopilot().params().rotor_j, 0.001);
    }

    #[test]
    fn a_float_set_is_the_decimal_it_was_written_from_so_the_rules_hold_for_it() {
        let store = MemoryStore::default();
        let mut n = node_with(Some(store.clone()), ParamSet::default());
        send(&mut n, set("SV_ALT_P", 8.3));
        assert_eq!(n.autopilot().params().alt_p, 8.3);
        assert_eq!(store.saved(), vec![("SV_ALT_P", ParamValue::Real(8.3))]);
        // 4.2 as a float is 4.19999980…, which would slip under BAT1_V_CHARGED's 4.2.
        let got = send(&mut n, set("BAT1_V_EMPTY", 4.2));
        assert!(got.iter().any(|m| matches!(m, MavMessage::PARAM_ERROR(_))));
        assert_eq!(n.autopilot().params().bat_v_empty, 3.5);
        let got = send(&mut n, set("BAT_LOW_THR", 0.07));
        assert!(got.iter().any(|m| matches!(m, MavMessage::PARAM_ERROR(_))));
    }

    #[test]
    fn a_set_that_breaks_a_rule_with_another_parameter_is_refused_saying_which() {
        let store = MemoryStore::default();
        let mut n = node_with(Some(store.clone()), ParamSet::default());
        let got = send(&mut n, set("SV_THR_MIN", 13.0));
        assert!(got.iter().any(|m| matches!(m, MavMessage::PARAM_ERROR(e)
            if e.error == MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE)));
        assert_eq!(values(&got, "SV_THR_MIN"), vec![0.0]);
        // One text, in 50-byte chunks as MAVLink 2 sends a long one.
        let text: String = got
            .iter()
            .filter_map(|m| match m {
                MavMessage::STATUSTEXT(t) => {
                    Some(String::from_utf8_lossy(&t.text[..]).into_owned())
                }
                _ => None,
            })
            .collect::<String>()
            .replace('\0', "");
        assert_eq!(
            text,
            "SV_THR_MIN not set: SV_THR_MIN (13) must be at most SV_THR_MAX (12)"
        );
        assert_eq!(n.autopilot().params().thrust_min, 0.0);
        assert!(store.saved().is_empty());
        // In the other order, both go through.
        assert_eq!(
            values(&send(&mut n, set("SV_THR_MAX", 20.0)), "SV_THR_MAX"),
            vec![20.0]
        );
        assert_eq!(
            values(&send(&mut n, set("SV_THR_MIN", 13.0)), "SV_THR_MIN"),
            vec![13.0]
        );
    }

    #[test]
    fn storage_is_refused_while_armed_and_changes_nothing() {
        let store = MemoryStore::default();
        let mut n = node_with(Some(store.clone()), ParamSet::default());
        send(&mut n, set("SV_ALT_P", 9.0));
        let arm = crate::mavlink::ground::arm(true);
        send(&mut n, arm);
        assert!(n.autopilot().armed());
        for action in [0.0, 1.0, 2.0] {
            let got = send(&mut n, storage(action));
            assert_eq!(ack(&got), Some(MavResult::MAV_RESULT_TEMPORARILY_REJECTED));
            assert!(values(&got, "SV_ALT_P").is_empty());
        }
        assert_eq!(n.autopilot().params().alt_p, 9.0);
        assert_eq!(store.saved(), vec![("SV_ALT_P", ParamValue::Real(9.0))]);
    }

    #[test]
    fn storage_reset_returns_to_the_base_and_sends_what_changed() {
        let store = MemoryStore::default();
        let base = ParamSet {
            alt_p: 12.0, // a --params overlay
            ..ParamSet::default()
        };
        let mut n = node_with(Some(store.clone()), base);
        send(&mut n, set("SV_ALT_P", 9.0));
        send(&mut n, set("SV_YAW_P", 3.0));
        let got = send(&mut n, storage(2.0));
        assert_eq!(ack(&got), Some(MavResult::MAV_RESULT_ACCEPTED));
        assert_eq!(values(&got, "SV_ALT_P"), vec![12.0]);
        assert_eq!(values(&got, "SV_YAW_P"), vec![4.2f32]);
        assert!(
            values(&got, "SV_ROLL_P").is_empty(),
            "unchanged ones are not re-sent"
        );
        assert!(store.saved().is_empty());
        // Write saves what differs from the base; read loads it back.
        send(&mut n, set("SV_ROLL_P", 6.0));
        assert_eq!(
            ack(&send(&mut n, storage(1.0))),
            Some(MavResult::MAV_RESULT_ACCEPTED)
        );
        assert_eq!(store.saved(), vec![("SV_ROLL_P", ParamValue::Real(6.0))]);
        assert_eq!(
            ack(&send(&mut n, storage(0.0))),
            Some(MavResult::MAV_RESULT_ACCEPTED)
        );
        assert_eq!(n.autopilot().params().roll_p, 6.0);
    }

    #[test]
    fn storage_without_a_store_cannot_read_or_write_but_can_reset() {
        let mut n = node_with(None, ParamSet::default());
        assert_eq!(
            ack(&send(&mut n, storage(0.0))),
            Some(MavResult::MAV_RESULT_FAILED)
        );
        assert_eq!(
            ack(&send(&mut n, storage(1.0))),
            Some(MavResult::MAV_RESULT_FAILED)
        );
        send(&mut n, set("SV_ALT_P", 9.0));
        assert_eq!(
            ack(&send(&mut n, storage(2.0))),
            Some(MavResult::MAV_RESULT_ACCEPTED)
        );
        assert_eq!(n.autopilot().params().alt_p, 10.1);
        assert_eq!(
            ack(&send(&mut n, storage(7.0))),
            Some(MavResult::MAV_RESULT_DENIED)
        );
    }
}
