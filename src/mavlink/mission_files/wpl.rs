//! The `QGC WPL 110` text format: a header line, then one item a line as twelve fields
//! (index, current, frame, command, p1–p4, x/lat, y/lon, z/alt, autocontinue).
//!
//! Fields are split on any whitespace (QGroundControl writes tabs, MAVProxy accepts spaces);
//! blank lines and `#` comments are skipped. The first item (index 0) is the planned home and
//! is not a mission item; the rest become items 0, 1, … and DO_JUMP targets, which count the
//! home line, are shifted down by one to match (as QGroundControl does for PX4).

use super::{CMD_DO_JUMP, ParseError, PlanItem, PlanSet, encode_position};

const HEADER: &str = "QGC WPL 110";

fn bad(line: usize, reason: impl Into<String>) -> ParseError {
    ParseError::Line {
        line,
        reason: reason.into(),
    }
}

/// Parses WPL text into a mission plan.
pub fn parse(text: &str) -> Result<PlanSet, ParseError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let header = lines
        .next()
        .map(|(_, l)| l.trim_start_matches('\u{feff}').trim())
        .unwrap_or("");
    if header != HEADER {
        return Err(bad(1, format!("expected '{HEADER}', found '{header}'")));
    }
    let mut items = Vec::new();
    let mut sources = Vec::new();
    let mut expected_index = 0i64;
    for (line, raw) in lines {
        let content = raw.trim();
        if content.is_empty() || content.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = content.split_whitespace().collect();
        if f.len() != 12 {
            return Err(bad(line, format!("expected 12 fields, found {}", f.len())));
        }
        let int = |i: usize, name: &str, max: i64| -> Result<i64, ParseError> {
            f[i].parse::<i64>()
                .ok()
                .filter(|v| (0..=max).contains(v))
                .ok_or_else(|| bad(line, format!("{name} '{}' is not an integer 0…{max}", f[i])))
        };
        let real = |i: usize, name: &str| -> Result<f64, ParseError> {
            f[i].parse::<f64>()
                .map_err(|_| bad(line, format!("{name} '{}' is not a number", f[i])))
        };
        let index = int(0, "index", i64::from(u16::MAX))?;
        if index != expected_index {
            return Err(bad(
                line,
                format!(
                    "index {index}, expected {expected_index} (items must be numbered in order)"
                ),
            ));
        }
        expected_index += 1;
        let current = int(1, "current", 255)? as u8;
        let frame = int(2, "frame", 255)? as u8;
        let command = int(3, "command", i64::from(u16::MAX))? as u16;
        let mut params = [0f32; 4];
        for (k, p) in params.iter_mut().enumerate() {
            *p = real(4 + k, &format!("param{}", k + 1))? as f32;
        }
        let (lat, lon) = (real(8, "x/latitude")?, real(9, "y/longitude")?);
        let z = real(10, "z/altitude")? as f32;
        let autocontinue = int(11, "autocontinue", 255)? as u8;
        if index == 0 {
            // The planned home: not a mission item for PX4.
            continue;
        }
        let (x, y) = encode_position(frame, lat, lon).map_err(|e| bad(line, e))?;
        if command == CMD_DO_JUMP {
            let target = params[0];
            if !(target >= 1.0 && target.fract() == 0.0) {
                return Err(bad(
                    line,
                    format!("DO_JUMP to '{target}': must name an item after the home line"),
                ));
            }
            params[0] = target - 1.0;
        }
        sources.push(format!("line {line}"));
        items.push(PlanItem {
            command,
            frame,
            params,
            x,
            y,
            z,
            current,
            autocontinue,
        });
    }
    if expected_index == 0 {
        return Err(bad(1, "no items (not even the home line)"));
    }
    Ok(PlanSet {
        mission: items,
        mission_sources: sources,
        ..PlanSet::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: &str = "QGC WPL 110\n\
        0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.0\t1\n\
        1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1\n\
        # a comment\n\
        \n\
        2 0 3 16 0 0 0 0 47.3979216 8.545594 10 1\n\
        3\t0\t2\t177\t2\t1\t0\t0\t0\t0\t0\t1\n\
        4\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1\n";

    #[test]
    fn home_is_skipped_and_jumps_are_renumbered() {
        let p = parse(SQUARE).unwrap();
        let m = &p.mission;
        assert_eq!(m.len(), 4);
        assert_eq!(m[0].command, 22);
        assert_eq!(m[0].z, 10.0);
        assert_eq!((m[1].x, m[1].y), (473_979_216, 85_455_940));
        assert_eq!(m[2].command, 177);
        assert_eq!(
            m[2].params[0], 1.0,
            "DO_JUMP 2 in the file is item 1 without home"
        );
        assert_eq!(m[2].params[1], 1.0);
        assert_eq!(m[3].command, 21);
    }

    #[test]
    fn errors_name_the_line_and_the_field() {
        let e = parse("QGC WPL 100\n").unwrap_err();
        assert!(matches!(e, ParseError::Line { line: 1, .. }), "{e}");
        let text = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1\n1\t0\t3\t16\t0\t0\t0\n";
        let e = parse(text).unwrap_err();
        assert_eq!(e.to_string(), "line 3: expected 12 fields, found 7");
        let text = "QGC WPL 110\n0 1 0 16 0 0 0 0 0 0 0 1\n1 0 3 16 abc 0 0 0 0 0 0 1\n";
        let e = parse(text).unwrap_err().to_string();
        assert!(e.starts_with("line 3: param1 'abc'"), "{e}");
        let text = "QGC WPL 110\n0 1 0 16 0 0 0 0 0 0 0 1\n2 0 3 16 0 0 0 0 0 0 0 1\n";
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains("index 2, expected 1"), "{e}");
        let text = "QGC WPL 110\n0 1 0 16 0 0 0 0 0 0 0 1\n1 0 3 16 0 0 0 0 95 0 0 1\n";
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains("line 3: latitude 95"), "{e}");
        let text = "QGC WPL 110\n0 1 0 16 0 0 0 0 0 0 0 1\n1 0 2 177 0 1 0 0 0 0 0 1\n";
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains("DO_JUMP"), "{e}");
    }
}
