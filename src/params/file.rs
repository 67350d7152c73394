//! The `NAME VALUE` parameter file format: one parameter a line, `#` starts a comment.
//!
//! Used for the default files in `params/`, for `--params` overlays and for the state
//! directory. Parsing is all-or-nothing: a file with any bad line changes nothing.

use super::{DEFS, ParamError, ParamSet, ParamType, ParamValue, index_of};
use std::fmt::Write as _;

/// A line of a parameter file that could not be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct ParamFileError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong with it.
    pub reason: String,
}

/// Applies every `NAME VALUE` line of `text` on top of `base`, or changes nothing on error.
pub fn parse_overlay(text: &str, base: &ParamSet) -> Result<ParamSet, ParamFileError> {
    let mut out = base.clone();
    for (index, value) in parse_entries(text)? {
        // Already checked against the declaration: cannot fail.
        let _ = out.set(index, value);
    }
    Ok(out)
}

/// Every `NAME VALUE` line of `text` as (index in [`DEFS`], checked value), in file order.
pub fn parse_entries(text: &str) -> Result<Vec<(usize, ParamValue)>, ParamFileError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let mut words = content.split_whitespace();
        let (Some(name), Some(value), None) = (words.next(), words.next(), words.next()) else {
            return Err(ParamFileError {
                line,
                reason: format!("expected 'NAME VALUE', found '{content}'"),
            });
        };
        let index = index_of(name).ok_or_else(|| ParamFileError {
            line,
            reason: format!("unknown parameter '{name}'"),
        })?;
        let parsed = parse_value(DEFS[index].kind, value).ok_or_else(|| ParamFileError {
            line,
            reason: format!("{name}: '{value}' is not a number"),
        })?;
        let typed = DEFS[index]
            .validate(parsed)
            .map_err(|e: ParamError| ParamFileError {
                line,
                reason: e.to_string(),
            })?;
        out.push((index, typed));
    }
    Ok(out)
}

fn parse_value(kind: ParamType, text: &str) -> Option<ParamValue> {
    match kind {
        ParamType::Int => text
            .parse::<i32>()
            .ok()
            .map(ParamValue::Int)
            .or_else(|| text.parse::<f64>().ok().map(ParamValue::Real)),
        ParamType::Real => text.parse::<f64>().ok().map(ParamValue::Real),
    }
}

/// The defaults file: every parameter with its default, description, unit and range.
pub fn defaults_file_text() -> String {
    let mut s = String::from(
        "# svquad default parameters, generated from the declaration in src/params/table.rs\n\
         # (`svquad params` prints this file). Format: NAME VALUE, one per line; '#' starts a comment.\n",
    );
    for d in DEFS {
        let unit = if d.unit.is_empty() {
            String::new()
        } else {
            format!(" [{}]", d.unit)
        };
        let _ = writeln!(
            s,
            "\n# {}{} range {} … {}\n{} {}",
            d.description,
            unit,
            d.min,
            d.max,
            d.name,
            d.default_value()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlay_applies_values_and_ignores_comments() {
        let p = parse_overlay(
            "# a comment\n\nSV_ALT_P 8.5  # trailing\nSIM_MODEL 1\n",
            &ParamSet::default(),
        )
        .unwrap();
        assert_eq!(p.alt_p, 8.5);
        assert_eq!(p.model, 1);
    }

    #[test]
    fn unknown_names_and_bad_values_name_their_line() {
        let base = ParamSet::default();
        let e = parse_overlay("SV_ALT_P 8\nNOPE 1\n", &base).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.reason.contains("NOPE"), "{e}");
        let e = parse_overlay("SV_PLATE_TRAVEL 7\n", &base).unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.reason.contains("outside"), "{e}");
        let e = parse_overlay("\n\nSV_ALT_P abc\n", &base).unwrap_err();
        assert_eq!(e.line, 3);
        let e = parse_overlay("SV_ALT_P 1 2\n", &base).unwrap_err();
        assert_eq!(e.line, 1);
    }

    #[test]
    fn the_defaults_text_parses_back_to_the_defaults() {
        let base = ParamSet::default();
        assert_eq!(parse_overlay(&defaults_file_text(), &base), Ok(base));
    }

    #[test]
    fn params_default_file_matches_the_declaration() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/params/default.params");
        let on_disk = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            on_disk == defaults_file_text(),
            "params/default.params is out of date: regenerate it with `svquad params > params/default.params`"
        );
    }
}
