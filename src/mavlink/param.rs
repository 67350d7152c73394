//! The parameter microservice (protocol v1): list, read by name or index, set with echo, and
//! PARAM_ERROR for what cannot be done. REAL32 and INT32 only, INT32 encoded byte-wise into
//! the float field as PX4 does.

use super::command::Context;
use super::dialect::*;
use crate::params::{DEFS, ParamSet, ParamType, ParamValue, index_of};
use crate::vehicle::Autopilot;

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

/// The parameter service's own state (storage lives here once configured).
#[derive(Default)]
pub struct Service {
    store: Option<Box<dyn ParamStore>>,
}

/// Where parameter values persist between runs.
pub trait ParamStore: Send {
    /// Saves the values that differ from the defaults.
    fn save(&mut self, params: &ParamSet) -> Result<(), String>;
    /// Loads the saved values on top of `base`.
    fn load(&mut self, base: &ParamSet) -> Result<ParamSet, String>;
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

/// The parameter name in a 16-byte field that may lack its NUL.
fn name_of(id: &CharArray16) -> String {
    let bytes: &[u8] = &id[..];
    let end = bytes.iter().position(|b| *b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

impl Service {
    /// PARAM_REQUEST_READ: the value, or PARAM_ERROR.
    pub fn read(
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

    /// PARAM_SET: on success the new value goes to every link; otherwise PARAM_ERROR and the
    /// unchanged value go back to the sender. Returns (to all links, to the sender's link).
    pub fn set(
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
                Some(ParamValue::Real(f64::from(p.param_value)))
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
        if next.set(index, value).is_err() {
            return refuse(MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, ap);
        }
        if let Some(store) = self.store.as_mut()
            && let Err(e) = store.save(&next)
        {
            tracing::warn!("parameters not saved: {e}");
            return refuse(MavParamError::MAV_PARAM_ERROR_READ_FAIL, ap);
        }
        ap.set_params(next);
        (
            value_message(ap.params(), index).into_iter().collect(),
            Vec::new(),
        )
    }
}

/// MAV_CMD_PREFLIGHT_STORAGE: param1 0 = load, 1 = save, 2 = reset to defaults.
pub fn storage_command(ctx: &mut Context<'_>, action: f32) -> (MavResult, Vec<MavMessage>) {
    let result = match action {
        2.0 => {
            let defaults = ParamSet::default();
            match ctx.params.store.as_mut().map(|s| s.save(&defaults)) {
                Some(Err(e)) => {
                    tracing::warn!("parameter reset not saved: {e}");
                    MavResult::MAV_RESULT_FAILED
                }
                _ => {
                    ctx.ap.set_params(defaults);
                    MavResult::MAV_RESULT_ACCEPTED
                }
            }
        }
        a if a == 0.0 || a == 1.0 => match ctx.params.store.as_mut() {
            None => MavResult::MAV_RESULT_FAILED,
            Some(store) if a == 1.0 => match store.save(ctx.ap.params()) {
                Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
                Err(_) => MavResult::MAV_RESULT_FAILED,
            },
            Some(store) => match store.load(&ParamSet::default()) {
                Ok(p) => {
                    ctx.ap.set_params(p);
                    MavResult::MAV_RESULT_ACCEPTED
                }
                Err(_) => MavResult::MAV_RESULT_FAILED,
            },
        },
        _ => MavResult::MAV_RESULT_DENIED,
    };
    (result, Vec::new())
}
