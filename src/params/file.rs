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
/// Values that break a rule between parameters ([`ParamSet::conflict`]) are an error of the
/// last line that set one of the two.
pub fn parse_overlay(text: &str, base: &ParamSet) -> Result<ParamSet, ParamFileError> {
    let mut out = base.clone();
    let entries = parse_lines(text)?;
    for &(_, index, value) in &entries {
        // Already checked against the declaration: cannot fail.
        let _ = out.set(index, value);
    }
    if let Some(c) = out.conflict() {
        let line = entries
            .iter()
            .rev()
            .find(|(_, index, _)| c.names().contains(&DEFS[*index].name))
            .map_or(text.lines().count().max(1), |(line, _, _)| *line);
        return Err(ParamFileError {
            line,
            reason: c.to_string(),
        });
    }
    Ok(out)
}

/// Every `NAME VALUE` line of `text` as (index in [`DEFS`], checked value), in file order.
/// A name given twice is an error (of its second line): only one of them could count.
pub fn parse_entries(text: &str) -> Result<Vec<(usize, ParamValue)>, ParamFileError> {
    Ok(parse_lines(text)?
        .into_iter()
        .map(|(_, index, value)| (index, value))
        .collect())
}

/// [`parse_entries`] with each entry's 1-based line number first: (line, index, value).
pub fn parse_lines(text: &str) -> Result<Vec<(usize, usize, ParamValue)>, ParamFileError> {
    // A byte-order mark, as some Windows editors begin a file with, is not part of a name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut out: Vec<(usize, usize, ParamValue)> = Vec::new();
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
        if let Some((first, _, _)) = out.iter().find(|(_, seen, _)| *seen == index) {
            return Err(ParamFileError {
                line,
                reason: format!("{name} is already set on line {first}"),
            });
        }
        out.push((line, index, typed));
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
    fn a_name_given_twice_is_an_error_of_its_second_line() {
        let e = parse_overlay("SV_ALT_P 8\n# more\nSV_ALT_P 9\n", &ParamSet::default());
        assert_eq!(
            e,
            Err(ParamFileError {
                line: 3,
                reason: "SV_ALT_P is already set on line 1".into()
            })
        );
    }

    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_name() {
        let p = parse_overlay("\u{feff}SV_ALT_P 8.5\r\n", &ParamSet::default()).unwrap();
        assert_eq!(p.alt_p, 8.5);
    }

    #[test]
    fn values_that_break_a_rule_together_are_an_error_of_the_later_line() {
        let base = ParamSet::default();
        let e = parse_overlay("SV_THR_MAX 5\nSV_ALT_P 9\nSV_THR_MIN 10\n", &base).unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(e.reason, "SV_THR_MIN (10) must be at most SV_THR_MAX (5)");
        // With only one of the two in the file, that one's line.
        let e = parse_overlay("# x\nBAT1_V_EMPTY 4.3\n", &base).unwrap_err();
        assert_eq!(e.line, 2);
        // Set in the right order, each in range: fine, whichever comes first.
        let p = parse_overlay("SV_THR_MIN 13\nSV_THR_MAX 20\n", &base).unwrap();
        assert_eq!((p.thrust_min, p.thrust_max), (13.0, 20.0));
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
