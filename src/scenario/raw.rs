//! The scenario file as serde reads it — raw shapes with the spans of their values — and the
//! source locations and snippets that errors point at; the format module turns these into
//! a checked scenario.

use super::rules;
use super::{Location, ScenarioError};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub(super) duration_s: Spanned<f64>,
    pub(super) output_rate_hz: Option<Spanned<f64>>,
    pub(super) output_decimals: Option<Spanned<i64>>,
    pub(super) model: Option<Spanned<toml::Value>>,
    #[serde(default)]
    pub(super) params: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    pub(super) start: Option<Spanned<RawStart>>,
    #[serde(default)]
    pub(super) event: Vec<Spanned<RawEvent>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawStart {
    pub(super) on_ground: Option<Spanned<bool>>,
    pub(super) altitude_m: Option<Spanned<f64>>,
    pub(super) north_m: Option<Spanned<f64>>,
    pub(super) east_m: Option<Spanned<f64>>,
    pub(super) yaw_rad: Option<Spanned<f64>>,
    pub(super) ep1_m: Option<Spanned<f64>>,
    pub(super) ep2_m: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEvent {
    pub(super) t_s: Spanned<f64>,
    pub(super) attitude: Option<Spanned<RawAttitude>>,
    pub(super) position: Option<Spanned<RawPosition>>,
    pub(super) velocity: Option<Spanned<RawVelocity>>,
    pub(super) altitude_m: Option<Spanned<f64>>,
    pub(super) climb_rate_mps: Option<Spanned<f64>>,
    pub(super) yaw_rad: Option<Spanned<f64>>,
    pub(super) yaw_rate_radps: Option<Spanned<f64>>,
    pub(super) plates: Option<Spanned<RawPlates>>,
    pub(super) plate_mode: Option<Spanned<toml::Value>>,
    pub(super) thrusts_n: Option<Spanned<[f64; 4]>>,
    pub(super) thrusts_sine: Option<Spanned<RawSine>>,
    pub(super) closed_loop: Option<Spanned<bool>>,
}

/// The action keys of an event, in the order the messages list them.
pub(super) const ACTION_KEYS: &[&str] = &[
    "attitude",
    "position",
    "velocity",
    "altitude_m",
    "climb_rate_mps",
    "yaw_rad",
    "yaw_rate_radps",
    "plates",
    "plate_mode",
    "thrusts_n",
    "thrusts_sine",
    "closed_loop",
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAttitude {
    #[serde(default)]
    pub(super) roll_rad: f64,
    #[serde(default)]
    pub(super) pitch_rad: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPosition {
    pub(super) north_m: Option<f64>,
    pub(super) east_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawVelocity {
    #[serde(default)]
    pub(super) north_mps: f64,
    #[serde(default)]
    pub(super) east_mps: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPlates {
    pub(super) ep1_m: Option<f64>,
    pub(super) ep2_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSine {
    pub(super) mean_n: [f64; 4],
    pub(super) amplitude_n: [f64; 4],
    pub(super) freq_hz: f64,
    #[serde(default)]
    pub(super) phase_rad: [f64; 4],
}

// ---------------------------------------------------------------------------------------

/// One input file's text and the name it goes by: turns byte offsets in it into
/// `origin:line:column` locations.
pub(crate) struct SourceText<'a> {
    pub(super) origin: &'a str,
    pub(super) text: &'a str,
}

impl<'a> SourceText<'a> {
    pub(crate) fn new(origin: &'a str, text: &'a str) -> SourceText<'a> {
        SourceText { origin, text }
    }

    /// The 1-based line and column (in characters) of byte `offset`.
    pub(crate) fn at(&self, offset: usize) -> Location {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        Location::at(self.origin, line, column)
    }

    pub(super) fn span(&self, span: Range<usize>) -> Location {
        self.at(span.start)
    }

    /// The source line holding `offset`, with a caret under its column, rustc style.
    pub(super) fn snippet(&self, offset: usize) -> String {
        snippet_at(self.text, &self.at(offset))
    }

    pub(super) fn error(&self, span: Range<usize>, message: impl fmt::Display) -> ScenarioError {
        let mut message = message.to_string();
        message.push_str(&self.snippet(span.start));
        ScenarioError::Invalid {
            at: self.span(span),
            message,
        }
    }
}

/// The line of `text` that `at` names, with a caret under its column, rustc style (nothing
/// for a location without a line).
pub(super) fn snippet_at(text: &str, at: &Location) -> String {
    let Some((line, column)) = at.line_col else {
        return String::new();
    };
    let text = text.lines().nth(line - 1).unwrap_or("");
    let gutter = line.to_string();
    let pad = " ".repeat(gutter.len());
    let lead: String = text
        .chars()
        .take(column - 1)
        .map(|c| if c == '\t' { '\t' } else { ' ' })
        .collect();
    format!("\n{pad} |\n{gutter} | {text}\n{pad} | {lead}^")
}

/// serde's wording for the types a scenario uses, in the file's terms.
pub(super) fn plain_types(message: &str) -> String {
    message
        .trim_end()
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected an integer")
        .replace("a boolean", "true or false")
}

pub(super) fn finite(src: &SourceText, v: &Spanned<f64>, what: &str) -> Result<f64, ScenarioError> {
    rules::finite(what, *v.get_ref()).map_err(|m| src.error(v.span(), m))
}

pub(super) fn all_finite(
    src: &SourceText,
    span: Range<usize>,
    what: &str,
    xs: &[f64],
) -> Result<(), ScenarioError> {
    rules::all_finite(what, xs).map_err(|m| src.error(span, m))
}

/// The value named by the string in `v`, one of `choices`, or an error listing them.
pub(super) fn one_of<T: Copy>(
    src: &SourceText,
    v: &Spanned<toml::Value>,
    what: &str,
    choices: &[(&str, T)],
) -> Result<T, ScenarioError> {
    let name = v.get_ref().as_str();
    let got = match name {
        Some(n) => format!("\"{n}\""),
        None => v.get_ref().to_string(),
    };
    rules::one_of(what, name, &got, choices).map_err(|m| src.error(v.span(), m))
}
