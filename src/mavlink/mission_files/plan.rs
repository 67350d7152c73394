//! QGroundControl's `.plan` format (JSON): `mission.items` of `SimpleItem`s, `geoFence`
//! circles and polygons, and `rallyPoints`.
//!
//! The planned home (`mission.plannedHomePosition`) is not an item. DO_JUMP's param1 holds a
//! `doJumpId` in the file and becomes the target's item index. Fence zones become the
//! vertex and circle items QGroundControl uploads (frame GLOBAL); rally points become
//! NAV_RALLY_POINT items with a relative altitude. Errors name the field as a path.

use super::{
    CMD_DO_JUMP, CMD_FENCE_CIRCLE_EXCLUSION, CMD_FENCE_CIRCLE_INCLUSION,
    CMD_FENCE_POLYGON_EXCLUSION, CMD_FENCE_POLYGON_INCLUSION, CMD_RALLY_POINT, FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT, ParseError, PlanItem, PlanSet, encode_position,
};
use serde_json::{Map, Value};

fn bad(field: &str, reason: impl Into<String>) -> ParseError {
    ParseError::Field {
        field: field.to_string(),
        reason: reason.into(),
    }
}

fn object<'a>(v: &'a Value, field: &str) -> Result<&'a Map<String, Value>, ParseError> {
    v.as_object().ok_or_else(|| bad(field, "must be an object"))
}

fn get<'a>(o: &'a Map<String, Value>, key: &str, at: &str) -> Result<&'a Value, ParseError> {
    o.get(key).ok_or_else(|| bad(&join(at, key), "is missing"))
}

fn array<'a>(v: &'a Value, field: &str) -> Result<&'a Vec<Value>, ParseError> {
    v.as_array().ok_or_else(|| bad(field, "must be an array"))
}

fn number(v: &Value, field: &str) -> Result<f64, ParseError> {
    v.as_f64().ok_or_else(|| bad(field, "must be a number"))
}

fn integer(v: &Value, field: &str, max: u64) -> Result<u64, ParseError> {
    v.as_u64()
        .filter(|n| *n <= max)
        .ok_or_else(|| bad(field, format!("must be an integer 0…{max}")))
}

fn join(at: &str, key: &str) -> String {
    if at.is_empty() {
        key.to_string()
    } else {
        format!("{at}.{key}")
    }
}

/// A `[lat, lon]` (or longer) array.
fn lat_lon(v: &Value, field: &str) -> Result<(f64, f64), ParseError> {
    let a = array(v, field)?;
    if a.len() < 2 {
        return Err(bad(field, "must be [latitude, longitude]"));
    }
    Ok((
        number(&a[0], &format!("{field}[0]"))?,
        number(&a[1], &format!("{field}[1]"))?,
    ))
}

fn global_item(
    command: u16,
    frame: u8,
    p1: f32,
    (lat, lon): (f64, f64),
    z: f32,
    field: &str,
) -> Result<PlanItem, ParseError> {
    let (x, y) = encode_position(frame, lat, lon).map_err(|e| bad(field, e))?;
    Ok(PlanItem {
        command,
        frame,
        params: [p1, 0.0, 0.0, 0.0],
        x,
        y,
        z,
        current: 0,
        autocontinue: 1,
    })
}

/// Parses a `.plan` document.
pub fn parse(text: &str) -> Result<PlanSet, ParseError> {
    let root: Value = serde_json::from_str(text).map_err(|e| ParseError::Json {
        line: e.line(),
        column: e.column(),
        reason: e.to_string(),
    })?;
    let root = object(&root, "(document)")?;
    match get(root, "fileType", "")?.as_str() {
        Some("Plan") => {}
        _ => return Err(bad("fileType", "must be \"Plan\"")),
    }
    if integer(get(root, "version", "")?, "version", u64::MAX)? != 1 {
        return Err(bad("version", "must be 1"));
    }
    let mission = object(get(root, "mission", "")?, "mission")?;
    let items = array(get(mission, "items", "mission")?, "mission.items")?;
    let mut out = PlanSet::default();

    // doJumpId → item index (QGroundControl numbers items from 1 when the id is absent).
    let mut jump_ids = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let field = format!("mission.items[{i}]");
        let id = match object(item, &field)?.get("doJumpId") {
            Some(v) => integer(v, &format!("{field}.doJumpId"), u64::MAX)?,
            None => i as u64 + 1,
        };
        jump_ids.push(id);
    }
    for (i, item) in items.iter().enumerate() {
        let field = format!("mission.items[{i}]");
        let o = object(item, &field)?;
        match get(o, "type", &field)?.as_str() {
            Some("SimpleItem") => {}
            Some(other) => {
                return Err(bad(
                    &format!("{field}.type"),
                    format!("'{other}' items are not supported (only SimpleItem)"),
                ));
            }
            None => return Err(bad(&format!("{field}.type"), "must be a string")),
        }
        let command = integer(
            get(o, "command", &field)?,
            &format!("{field}.command"),
            u64::from(u16::MAX),
        )? as u16;
        let frame = integer(get(o, "frame", &field)?, &format!("{field}.frame"), 255)? as u8;
        let pf = format!("{field}.params");
        let params = array(get(o, "params", &field)?, &pf)?;
        if params.len() != 7 {
            return Err(bad(
                &pf,
                format!("must hold 7 values, holds {}", params.len()),
            ));
        }
        let mut p = [f64::NAN; 7];
        for (k, v) in params.iter().enumerate() {
            p[k] = match v {
                Value::Null => f64::NAN,
                v => number(v, &format!("{pf}[{k}]"))?,
            };
        }
        let autocontinue = match get(o, "autoContinue", &field)? {
            Value::Bool(b) => u8::from(*b),
            _ => {
                return Err(bad(
                    &format!("{field}.autoContinue"),
                    "must be true or false",
                ));
            }
        };
        if command == CMD_DO_JUMP {
            let target = p[0];
            let seq = jump_ids
                .iter()
                .position(|id| (*id as f64) == target)
                .ok_or_else(|| {
                    bad(
                        &format!("{pf}[0]"),
                        format!("DO_JUMP to doJumpId {target}, which no item has"),
                    )
                })?;
            p[0] = seq as f64;
        }
        // x and y: NaN (null) means "not given", which the protocol carries as 0.
        let xy = |v: f64| if v.is_nan() { 0.0 } else { v };
        let (x, y) = encode_position(frame, xy(p[4]), xy(p[5])).map_err(|e| bad(&pf, e))?;
        out.mission.push(PlanItem {
            command,
            frame,
            params: [p[0] as f32, p[1] as f32, p[2] as f32, p[3] as f32],
            x,
            y,
            z: p[6] as f32,
            current: 0,
            autocontinue,
        });
    }

    if let Some(fence) = root.get("geoFence") {
        let fence = object(fence, "geoFence")?;
        if let Some(polygons) = fence.get("polygons") {
            for (i, poly) in array(polygons, "geoFence.polygons")?.iter().enumerate() {
                let field = format!("geoFence.polygons[{i}]");
                let o = object(poly, &field)?;
                let inclusion = get(o, "inclusion", &field)?
                    .as_bool()
                    .ok_or_else(|| bad(&format!("{field}.inclusion"), "must be true or false"))?;
                let vf = format!("{field}.polygon");
                let vertices = array(get(o, "polygon", &field)?, &vf)?;
                if vertices.len() < 3 || vertices.len() > usize::from(u16::MAX) {
                    return Err(bad(&vf, "must have at least 3 vertices"));
                }
                let command = if inclusion {
                    CMD_FENCE_POLYGON_INCLUSION
                } else {
                    CMD_FENCE_POLYGON_EXCLUSION
                };
                for (k, v) in vertices.iter().enumerate() {
                    let f = format!("{vf}[{k}]");
                    let at = lat_lon(v, &f)?;
                    out.fence.push(global_item(
                        command,
                        FRAME_GLOBAL,
                        vertices.len() as f32,
                        at,
                        0.0,
                        &f,
                    )?);
                }
            }
        }
        if let Some(circles) = fence.get("circles") {
            for (i, c) in array(circles, "geoFence.circles")?.iter().enumerate() {
                let field = format!("geoFence.circles[{i}]");
                let o = object(c, &field)?;
                let inclusion = get(o, "inclusion", &field)?
                    .as_bool()
                    .ok_or_else(|| bad(&format!("{field}.inclusion"), "must be true or false"))?;
                let cf = format!("{field}.circle");
                let circle = object(get(o, "circle", &field)?, &cf)?;
                let center = lat_lon(get(circle, "center", &cf)?, &format!("{cf}.center"))?;
                let radius = number(get(circle, "radius", &cf)?, &format!("{cf}.radius"))?;
                if !(radius > 0.0 && radius.is_finite()) {
                    return Err(bad(&format!("{cf}.radius"), "must be a positive number"));
                }
                let command = if inclusion {
                    CMD_FENCE_CIRCLE_INCLUSION
                } else {
                    CMD_FENCE_CIRCLE_EXCLUSION
                };
                out.fence.push(global_item(
                    command,
                    FRAME_GLOBAL,
                    radius as f32,
                    center,
                    0.0,
                    &cf,
                )?);
            }
        }
    }

    if let Some(rally) = root.get("rallyPoints") {
        let rally = object(rally, "rallyPoints")?;
        if let Some(points) = rally.get("points") {
            for (i, pt) in array(points, "rallyPoints.points")?.iter().enumerate() {
                let field = format!("rallyPoints.points[{i}]");
                let a = array(pt, &field)?;
                if a.len() != 3 {
                    return Err(bad(&field, "must be [latitude, longitude, altitude]"));
                }
                let at = lat_lon(pt, &field)?;
                let alt = number(&a[2], &format!("{field}[2]"))?;
                out.rally.push(global_item(
                    CMD_RALLY_POINT,
                    FRAME_GLOBAL_RELATIVE_ALT,
                    0.0,
                    at,
                    alt as f32,
                    &field,
                )?);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(items: &str, extra: &str) -> String {
        format!(
            r#"{{"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
               "mission": {{"version": 2, "firmwareType": 12,
                            "plannedHomePosition": [47.397742, 8.545594, 488],
                            "items": [{items}]}}{extra}}}"#
        )
    }

    const TAKEOFF: &str = r#"{"type": "SimpleItem", "autoContinue": true, "command": 22,
        "doJumpId": 1, "frame": 3, "params": [0, 0, 0, null, 47.397742, 8.545594, 15]}"#;

    #[test]
    fn items_fence_and_rally_become_plan_items() {
        let text = doc(
            &format!(
                r#"{TAKEOFF},
                {{"type": "SimpleItem", "autoContinue": true, "command": 177, "doJumpId": 2,
                  "frame": 2, "params": [1, 3, 0, 0, 0, 0, 0]}}"#
            ),
            r#", "geoFence": {"version": 2,
                 "circles": [{"circle": {"center": [47.397742, 8.545594], "radius": 150},
                              "inclusion": true, "version": 1}],
                 "polygons": [{"polygon": [[47.39, 8.54], [47.40, 8.54], [47.40, 8.55]],
                               "inclusion": false, "version": 1}]},
               "rallyPoints": {"version": 2, "points": [[47.398, 8.546, 20]]}"#,
        );
        let p = parse(&text).unwrap();
        assert_eq!(p.mission.len(), 2);
        assert_eq!(p.mission[0].command, 22);
        assert!(p.mission[0].params[3].is_nan());
        assert_eq!((p.mission[0].x, p.mission[0].y), (473_977_420, 85_455_940));
        assert_eq!(p.mission[1].params[0], 0.0, "doJumpId 1 is item 0");
        assert_eq!(p.fence.len(), 4);
        assert_eq!(p.fence[0].command, CMD_FENCE_POLYGON_EXCLUSION);
        assert_eq!(p.fence[0].params[0], 3.0);
        assert_eq!(p.fence[3].command, CMD_FENCE_CIRCLE_INCLUSION);
        assert_eq!(p.fence[3].params[0], 150.0);
        assert_eq!(p.rally.len(), 1);
        assert_eq!(p.rally[0].z, 20.0);
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse(&doc(
            r#"{"type": "SimpleItem", "autoContinue": true, "command": 16, "frame": 3,
                "params": [0, 0, 0]}"#,
            "",
        ))
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "mission.items[0].params: must hold 7 values, holds 3"
        );
        let e = parse(&doc(r#"{"type": "ComplexItem"}"#, "")).unwrap_err();
        assert!(e.to_string().starts_with("mission.items[0].type"), "{e}");
        let e = parse(r#"{"fileType": "Plan", "version": 1}"#).unwrap_err();
        assert_eq!(e.to_string(), "mission: is missing");
        let e = parse("{\n  \"fileType\": \"Plan\",\n  oops\n}").unwrap_err();
        assert!(matches!(e, ParseError::Json { line: 3, .. }), "{e}");
        let e = parse(&doc(
            r#"{"type": "SimpleItem", "autoContinue": true, "command": 177, "frame": 2,
                "params": [9, 1, 0, 0, 0, 0, 0]}"#,
            "",
        ))
        .unwrap_err();
        assert!(e.to_string().contains("doJumpId 9"), "{e}");
        let e = parse(&doc(
            r#"{"type": "SimpleItem", "autoContinue": true, "command": 16, "frame": 3,
                "params": [0, 0, 0, 0, 123, 8.5, 10]}"#,
            "",
        ))
        .unwrap_err();
        assert!(e.to_string().contains("latitude 123"), "{e}");
    }
}
