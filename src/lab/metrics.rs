//! A sweep's metrics: one number from one run's trace rows.
//!
//! Computed from the rows at the scenario's output rate (`output_rate_hz`), as a user would
//! compute them from its `trace.csv`. Depends on the trace rows and the battery's power model.

use crate::scenario::{COLUMNS, Row, nearest_row};
use crate::vehicle::rotor_power_w;
use serde::Deserialize;
use std::fmt;

/// What a metric measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MetricKind {
    /// A column's value at `t_s` (the row nearest to it).
    At,
    /// A column's mean over the window.
    Mean,
    /// A column's largest value over the window.
    Max,
    /// A column's smallest value over the window.
    Min,
    /// A column's largest magnitude over the window.
    MaxAbs,
    /// The largest tilt from level over the window, rad: acos(cos roll · cos pitch).
    MaxTilt,
    /// Time from the last change of the position setpoint to the first row within
    /// `radius_m` of it horizontally, s (NaN if it never gets there).
    Arrival,
    /// Time from the last change of the position setpoint after which the vehicle stays
    /// within `radius_m` of it to the end, s (NaN if it is not there at the end).
    Settling,
    /// How far the vehicle went past the position setpoint along the step's direction
    /// after its last change, m (0 if it never passed it).
    Overshoot,
    /// Electrical energy the rotors drew over the window, J (the battery's power model).
    Energy,
}

impl MetricKind {
    /// Whether the metric reads one trace column.
    pub fn needs_column(self) -> bool {
        matches!(
            self,
            MetricKind::At
                | MetricKind::Mean
                | MetricKind::Max
                | MetricKind::Min
                | MetricKind::MaxAbs
        )
    }

    /// Whether the metric takes a radius.
    pub fn needs_radius(self) -> bool {
        matches!(self, MetricKind::Arrival | MetricKind::Settling)
    }
}

impl fmt::Display for MetricKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            MetricKind::At => "at",
            MetricKind::Mean => "mean",
            MetricKind::Max => "max",
            MetricKind::Min => "min",
            MetricKind::MaxAbs => "max_abs",
            MetricKind::MaxTilt => "max_tilt",
            MetricKind::Arrival => "arrival",
            MetricKind::Settling => "settling",
            MetricKind::Overshoot => "overshoot",
            MetricKind::Energy => "energy",
        };
        f.write_str(name)
    }
}

/// One metric of a sweep, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// What it measures.
    pub kind: MetricKind,
    /// The column it reads (an index into [`COLUMNS`]), for the kinds that read one.
    pub column: Option<usize>,
    /// For `at`: the time, s.
    pub t_s: Option<f64>,
    /// The window's start, s.
    pub from_s: f64,
    /// The window's end, s (infinite: the end of the run).
    pub to_s: f64,
    /// For `arrival` and `settling`: the distance that counts as there, m.
    pub radius_m: Option<f64>,
}

const N_SP: usize = 34;
const E_SP: usize = 35;

impl Metric {
    /// The metric of a run whose trace is `rows` (NaN where it is undefined: an empty window,
    /// no position setpoint).
    pub fn of(&self, rows: &[Row]) -> f64 {
        debug_assert_eq!((COLUMNS[N_SP], COLUMNS[E_SP]), ("n_sp_m", "e_sp_m"));
        let window = || {
            rows.iter()
                .filter(|r| r.t_s >= self.from_s && r.t_s <= self.to_s)
        };
        let column = |r: &Row| r.values()[self.column.unwrap_or(0)];
        let fold = |init: f64, f: fn(f64, f64) -> f64, v: &dyn Fn(&Row) -> f64| {
            let mut any = false;
            let out = window().fold(init, |a, r| {
                any = true;
                f(a, v(r))
            });
            if any { out } else { f64::NAN }
        };
        match self.kind {
            MetricKind::At => nearest_row(rows, self.t_s.unwrap_or(0.0)).map_or(f64::NAN, column),
            MetricKind::Mean => {
                let (sum, n) = window().fold((0.0, 0u64), |(s, n), r| (s + column(r), n + 1));
                if n == 0 { f64::NAN } else { sum / n as f64 }
            }
            MetricKind::Max => fold(f64::NEG_INFINITY, f64::max, &column),
            MetricKind::Min => fold(f64::INFINITY, f64::min, &column),
            MetricKind::MaxAbs => fold(0.0, f64::max, &|r| column(r).abs()),
            MetricKind::MaxTilt => fold(0.0, f64::max, &|r| {
                (r.roll_rad.cos() * r.pitch_rad.cos())
                    .clamp(-1.0, 1.0)
                    .acos()
            }),
            MetricKind::Energy => {
                let w: Vec<&Row> = window().collect();
                w.windows(2)
                    .map(|p| {
                        let dt = p[1].t_s - p[0].t_s;
                        0.5 * (rotor_power_w(&p[0].thrust_n) + rotor_power_w(&p[1].thrust_n)) * dt
                    })
                    .sum()
            }
            MetricKind::Arrival | MetricKind::Settling | MetricKind::Overshoot => {
                self.against_target(rows)
            }
        }
    }

    /// The metrics that measure the approach to the last position setpoint.
    fn against_target(&self, rows: &[Row]) -> f64 {
        let sp = |r: &Row| {
            let v = r.values();
            (v[N_SP], v[E_SP])
        };
        let Some(last) = rows.last() else {
            return f64::NAN;
        };
        let target = sp(last);
        if target.0.is_nan() || target.1.is_nan() {
            return f64::NAN;
        }
        // The first row of the last stretch flying this setpoint.
        let set = rows
            .iter()
            .rposition(|r| sp(r) != target)
            .map_or(0, |i| i + 1);
        let since = &rows[set..];
        let t0 = since[0].t_s;
        let dist = |r: &Row| (r.pos_ned_m[0] - target.0).hypot(r.pos_ned_m[1] - target.1);
        let radius = self.radius_m.unwrap_or(0.0);
        match self.kind {
            MetricKind::Arrival => since
                .iter()
                .find(|r| dist(r) <= radius)
                .map_or(f64::NAN, |r| r.t_s - t0),
            MetricKind::Settling => match since.iter().rposition(|r| dist(r) > radius) {
                None => 0.0,
                Some(i) if i + 1 < since.len() => since[i + 1].t_s - t0,
                Some(_) => f64::NAN,
            },
            _ => {
                // From where the vehicle was when the setpoint was given, toward it.
                let from = (since[0].pos_ned_m[0], since[0].pos_ned_m[1]);
                let (dn, de) = (target.0 - from.0, target.1 - from.1);
                let len = dn.hypot(de);
                if len == 0.0 {
                    return 0.0;
                }
                since
                    .iter()
                    .map(|r| {
                        ((r.pos_ned_m[0] - target.0) * dn + (r.pos_ned_m[1] - target.1) * de) / len
                    })
                    .fold(0.0, f64::max)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t_s: f64, e_m: f64, e_sp: f64) -> Row {
        let mut r = crate::scenario::Craft::new(
            &crate::params::ParamSet::default(),
            &crate::scenario::Start::default(),
        )
        .row();
        r.t_s = t_s;
        r.pos_ned_m = [0.0, e_m, -10.0];
        r.pos_sp_ne_m = [0.0, e_sp];
        r
    }

    fn metric(kind: MetricKind, radius_m: Option<f64>) -> Metric {
        Metric {
            kind,
            column: Some(2),
            t_s: Some(2.0),
            from_s: 0.0,
            to_s: f64::INFINITY,
            radius_m,
        }
    }

    #[test]
    fn the_approach_is_timed_from_the_last_setpoint_change() {
        // At rest at 0 until t = 1, then the setpoint 10 m east: 0, 6, 11, 9.5, 10.2, 10.
        let east = [0.0, 0.0, 6.0, 11.0, 9.5, 10.2, 10.0];
        let rows: Vec<Row> = east
            .iter()
            .enumerate()
            .map(|(i, &e)| row(i as f64, e, if i < 2 { 0.0 } else { 10.0 }))
            .collect();
        assert_eq!(metric(MetricKind::Arrival, Some(1.0)).of(&rows), 1.0);
        assert_eq!(metric(MetricKind::Settling, Some(1.0)).of(&rows), 1.0);
        assert_eq!(metric(MetricKind::Settling, Some(0.3)).of(&rows), 3.0);
        assert!((metric(MetricKind::Overshoot, None).of(&rows) - 1.0).abs() < 1e-12);
        assert_eq!(metric(MetricKind::At, None).of(&rows), 6.0);
        assert_eq!(metric(MetricKind::MaxAbs, None).of(&rows), 11.0);
        assert!((metric(MetricKind::Mean, None).of(&rows) - 46.7 / 7.0).abs() < 1e-12);
        assert!(
            metric(MetricKind::Arrival, Some(0.01))
                .of(&rows[..4])
                .is_nan()
        );
    }
}
