//! The runner's output files: `trace.csv` (fixed, deterministic formatting) and `plot.svg`.
//!
//! The plot keeps a bounded number of points per series (the minimum and maximum of each
//! time bucket, so oscillations keep their envelope), whatever the length of the run.
//! Knows nothing of the simulation beyond [`Row`].

use super::trace::{COLUMNS, MAX_DECIMALS, Row};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::io::{self, Write};

/// The CSV header line, newline included.
pub fn csv_header() -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    s
}

/// Appends `v` with `decimals` places (at most [`MAX_DECIMALS`]; none and no point for 0):
/// the same bits always give the same text, and a value that rounds to zero is written
/// `0.000000`, never `-0.000000`.
///
/// The text is that of `(v · 10^decimals).round()` as an integer with the point put back:
/// written from the right two digits at a time into a stack buffer, and copied out once,
/// since a trace writes some thirty of these a row.
pub fn push_fixed(out: &mut Vec<u8>, v: f64, decimals: u32) {
    debug_assert!(decimals <= MAX_DECIMALS);
    let decimals = decimals.min(MAX_DECIMALS);
    let x = v * POWERS_OF_TEN[decimals as usize];
    if !x.is_finite() || x.abs() >= 9.0e18 {
        // Out of the fast path's range (or not finite): the standard formatter is as
        // deterministic.
        let mut s = String::new();
        let _ = write!(s, "{v:.0$}", decimals as usize);
        out.extend_from_slice(s.as_bytes());
        return;
    }
    let scaled = round_half_away(x);
    let mut u = scaled.unsigned_abs();
    // Sign, up to 19 digits and the point.
    let mut buf = [0u8; 24];
    let mut at = buf.len();
    for _ in 0..decimals / 2 {
        put_pair(&mut buf, &mut at, u % 100);
        u /= 100;
    }
    if decimals % 2 == 1 {
        at -= 1;
        buf[at] = b'0' + (u % 10) as u8;
        u /= 10;
    }
    if decimals > 0 {
        at -= 1;
        buf[at] = b'.';
    }
    // The integer part, which has at least one digit.
    while u >= 100 {
        put_pair(&mut buf, &mut at, u % 100);
        u /= 100;
    }
    if u >= 10 {
        put_pair(&mut buf, &mut at, u);
    } else {
        at -= 1;
        buf[at] = b'0' + u as u8;
    }
    if scaled < 0 {
        at -= 1;
        buf[at] = b'-';
    }
    out.extend_from_slice(&buf[at..]);
}

/// Writes the two digits of `pair` (< 100) just before `at`, and moves `at` there.
#[inline]
fn put_pair(buf: &mut [u8], at: &mut usize, pair: u64) {
    *at -= 2;
    let k = 2 * pair as usize;
    buf[*at..*at + 2].copy_from_slice(&DIGIT_PAIRS[k..k + 2]);
}

/// 10^k for k = 0..=[`MAX_DECIMALS`], each exact.
const POWERS_OF_TEN: [f64; MAX_DECIMALS as usize + 1] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12,
];

/// "00" to "99", for writing two digits at a time.
const DIGIT_PAIRS: &[u8; 200] = b"\
    0001020304050607080910111213141516171819\
    2021222324252627282930313233343536373839\
    4041424344454647484950515253545556575859\
    6061626364656667686970717273747576777879\
    8081828384858687888990919293949596979899";

/// `x.round() as i64` for |x| < 2⁶³, without the call to the C library's `round` that
/// `f64::round` is on a baseline x86-64: truncation and its remainder are both exact.
#[inline]
fn round_half_away(x: f64) -> i64 {
    let t = x as i64;
    let rest = x - t as f64;
    if rest >= 0.5 {
        t + 1
    } else if rest <= -0.5 {
        t - 1
    } else {
        t
    }
}

/// The fewest decimal places of the time column, whatever `output_decimals` says: enough
/// to tell the steps of any SIM_RATE_HZ apart (the fastest, 20 kHz, steps by 5e-5 s).
pub const TIME_DECIMALS: u32 = 6;

/// Appends one CSV line for `row` to `out`, its reals with `decimals` places (the time with
/// at least [`TIME_DECIMALS`]).
pub fn push_row(out: &mut Vec<u8>, row: &Row, decimals: u32) {
    let values = row.values();
    push_fixed(out, values[0], decimals.max(TIME_DECIMALS));
    for v in &values[1..] {
        out.push(b',');
        push_fixed(out, *v, decimals);
    }
    out.extend_from_slice(if row.open_loop { b",1\n" } else { b",0\n" });
}

/// Streams rows into a CSV writer, flushing its line buffer in large blocks.
pub struct CsvSink<W: Write> {
    writer: W,
    buf: Vec<u8>,
    decimals: u32,
}

impl<W: Write> CsvSink<W> {
    /// A sink that has written the header to `writer` and writes reals with `decimals`
    /// places.
    pub fn new(mut writer: W, decimals: u32) -> io::Result<CsvSink<W>> {
        writer.write_all(csv_header().as_bytes())?;
        Ok(CsvSink {
            writer,
            buf: Vec::with_capacity(1 << 16),
            decimals,
        })
    }

    /// Writes one row.
    pub fn row(&mut self, row: &Row) -> io::Result<()> {
        push_row(&mut self.buf, row, self.decimals);
        if self.buf.len() >= 1 << 16 {
            self.writer.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    /// Writes what is buffered and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.writer.write_all(&self.buf)?;
        self.writer.flush()?;
        Ok(self.writer)
    }
}

/// One plotted quantity.
struct Series {
    label: &'static str,
    color: RGBColor,
    get: fn(&Row) -> f64,
    /// Setpoints are dashed, so that they stay visible under the value that follows them.
    dashed: bool,
}

/// A stacked panel of the plot.
struct Panel {
    title: &'static str,
    y_label: &'static str,
    series: &'static [Series],
}

const ORANGE: RGBColor = RGBColor(230, 140, 0);
const GREY: RGBColor = RGBColor(120, 120, 120);

static PANELS: [Panel; 4] = [
    Panel {
        title: "Position",
        y_label: "m",
        series: &[
            Series {
                label: "north",
                color: RED,
                get: |r| r.pos_ned_m[0],
                dashed: false,
            },
            Series {
                label: "east",
                color: BLUE,
                get: |r| r.pos_ned_m[1],
                dashed: false,
            },
            Series {
                label: "altitude",
                color: GREEN,
                get: |r| r.alt_m,
                dashed: false,
            },
            Series {
                label: "north target",
                color: RED,
                get: |r| r.pos_sp_ne_m[0],
                dashed: true,
            },
            Series {
                label: "east target",
                color: BLUE,
                get: |r| r.pos_sp_ne_m[1],
                dashed: true,
            },
            Series {
                label: "altitude target",
                color: GREEN,
                get: |r| r.alt_sp_m,
                dashed: true,
            },
        ],
    },
    Panel {
        title: "Attitude",
        y_label: "rad",
        series: &[
            Series {
                label: "roll",
                color: RED,
                get: |r| r.roll_rad,
                dashed: false,
            },
            Series {
                label: "pitch",
                color: BLUE,
                get: |r| r.pitch_rad,
                dashed: false,
            },
            Series {
                label: "yaw",
                color: GREEN,
                get: |r| r.yaw_rad,
                dashed: false,
            },
            Series {
                label: "roll setpoint",
                color: ORANGE,
                get: |r| r.attitude_sp_rad[0],
                dashed: true,
            },
            Series {
                label: "pitch setpoint",
                color: CYAN,
                get: |r| r.attitude_sp_rad[1],
                dashed: true,
            },
        ],
    },
    Panel {
        title: "Plates",
        y_label: "m",
        series: &[
            Series {
                label: "EP1",
                color: RED,
                get: |r| r.plates_m[0],
                dashed: false,
            },
            Series {
                label: "EP2",
                color: BLUE,
                get: |r| r.plates_m[1],
                dashed: false,
            },
            Series {
                label: "EP1 setpoint",
                color: ORANGE,
                get: |r| r.plates_sp_m[0],
                dashed: true,
            },
            Series {
                label: "EP2 setpoint",
                color: CYAN,
                get: |r| r.plates_sp_m[1],
                dashed: true,
            },
        ],
    },
    Panel {
        title: "Motor thrusts",
        y_label: "N",
        series: &[
            Series {
                label: "T1 front",
                color: RED,
                get: |r| r.thrust_n[0],
                dashed: false,
            },
            Series {
                label: "T2 right",
                color: BLUE,
                get: |r| r.thrust_n[1],
                dashed: false,
            },
            Series {
                label: "T3 rear",
                color: GREEN,
                get: |r| r.thrust_n[2],
                dashed: false,
            },
            Series {
                label: "T4 left",
                color: GREY,
                get: |r| r.thrust_n[3],
                dashed: false,
            },
        ],
    },
];

/// Points kept per series: twice this many at most (each bucket's minimum and maximum).
pub const PLOT_BUCKETS: u64 = 1000;

#[derive(Clone, Copy)]
struct Extreme {
    min: (u64, f64, f64),
    max: (u64, f64, f64),
}

/// Collects the rows of a run into a bounded set of points per series, for [`render_svg`].
pub struct PlotData {
    bucket_rows: u64,
    seen: u64,
    current: Vec<Option<Extreme>>,
    points: Vec<Vec<(f64, f64)>>,
    t_end: f64,
}

impl PlotData {
    /// Ready for a run of `total_rows` rows.
    pub fn new(total_rows: u64) -> PlotData {
        let n: usize = PANELS.iter().map(|p| p.series.len()).sum();
        PlotData {
            bucket_rows: total_rows.div_ceil(PLOT_BUCKETS).max(1),
            seen: 0,
            current: vec![None; n],
            points: vec![Vec::new(); n],
            t_end: 0.0,
        }
    }

    /// Takes the next row of the run.
    pub fn push(&mut self, row: &Row) {
        let i = self.seen;
        let series = PANELS.iter().flat_map(|p| p.series.iter());
        for ((s, cur), pts) in series.zip(&mut self.current).zip(&mut self.points) {
            let v = (s.get)(row);
            if !v.is_finite() {
                // A gap in the line (a setpoint nobody flies): close the bucket, mark once.
                flush(cur, pts);
                if pts.last().is_none_or(|p| p.1.is_finite()) {
                    pts.push((row.t_s, f64::NAN));
                }
                continue;
            }
            let e = cur.get_or_insert(Extreme {
                min: (i, row.t_s, v),
                max: (i, row.t_s, v),
            });
            if v < e.min.2 {
                e.min = (i, row.t_s, v);
            }
            if v > e.max.2 {
                e.max = (i, row.t_s, v);
            }
            if (i + 1).is_multiple_of(self.bucket_rows) {
                flush(cur, pts);
            }
        }
        self.seen += 1;
        self.t_end = row.t_s;
    }

    fn finish(&mut self) {
        for (cur, pts) in self.current.iter_mut().zip(&mut self.points) {
            flush(cur, pts);
        }
    }
}

fn flush(cur: &mut Option<Extreme>, pts: &mut Vec<(f64, f64)>) {
    if let Some(e) = cur.take() {
        let (a, b) = if e.min.0 <= e.max.0 {
            (e.min, e.max)
        } else {
            (e.max, e.min)
        };
        pts.push((a.1, a.2));
        if b.0 != a.0 {
            pts.push((b.1, b.2));
        }
    }
}

/// `points` with each run of points within `tol` (in y) of the run's first point reduced
/// to the run's first and last points. The line through what is left passes within 2·`tol`
/// of every point dropped, and it is drawn with a fraction of the points wherever a
/// quantity holds still: a setpoint, a plate at rest, a hover.
fn without_flat_runs(points: &[(f64, f64)], tol: f64) -> Vec<(f64, f64)> {
    let mut kept = Vec::with_capacity(points.len());
    let mut i = 0;
    while let Some(&first) = points.get(i) {
        let mut last = i;
        while points
            .get(last + 1)
            .is_some_and(|p| (p.1 - first.1).abs() <= tol)
        {
            last += 1;
        }
        kept.push(first);
        if last > i {
            kept.push(points[last]);
        }
        i = last + 1;
    }
    kept
}

/// Why a plot could not be drawn: the drawing library's words (its error type is generic
/// over the backend, so only its text is kept).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlotError(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> PlotError {
        PlotError(e.to_string())
    }
}

/// Renders the stacked panels (position, attitude, plates, thrusts against time) as SVG.
/// Text is emitted as SVG `<text>` elements that the viewer's fonts draw, so no font is
/// needed here.
pub fn render_svg(mut data: PlotData, title: &str) -> Result<String, PlotError> {
    data.finish();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 1300)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 22))?;
        let areas = root.split_evenly((PANELS.len(), 1));
        let t_end = if data.t_end > 0.0 { data.t_end } else { 1.0 };
        let mut first = 0;
        for (panel, area) in PANELS.iter().zip(areas.iter()) {
            let pts = &data.points[first..first + panel.series.len()];
            first += panel.series.len();
            let (lo, hi) = pts
                .iter()
                .flatten()
                .filter(|p| p.1.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p.1), hi.max(p.1))
                });
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let pad = ((hi - lo) * 0.05).max(1e-3);
            // A run's points lie within this of its first value in y, a fortieth of a pixel
            // (the panels are some 250 pixels high), so within a twentieth of a pixel of the
            // line that joins the run's ends.
            let flat = (hi - lo + 2.0 * pad) * 1e-4;
            let mut chart = ChartBuilder::on(area)
                .caption(panel.title, ("sans-serif", 18))
                .margin(8)
                .margin_right(30)
                .x_label_area_size(36)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
            // The tick at zero can come out of the key-point arithmetic as −1e−17, which the
            // default formatter writes "-0.0".
            let y_label = |v: &f64| {
                let v = if v.abs() < flat { 0.0 } else { *v };
                <RangedCoordf64 as ValueFormatter<f64>>::format(&v)
            };
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc(panel.y_label)
                .y_label_formatter(&y_label)
                .light_line_style(WHITE.mix(0.0))
                .draw()?;
            for (s, p) in panel.series.iter().zip(pts) {
                let style = s.color.stroke_width(2);
                // The legend entry, then the line in pieces between the gaps.
                chart
                    .draw_series(LineSeries::new(std::iter::empty(), style))?
                    .label(s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
                for piece in p.split(|q| !q.1.is_finite()).filter(|q| !q.is_empty()) {
                    let piece = without_flat_runs(piece, flat).into_iter();
                    if s.dashed {
                        chart.draw_series(DashedLineSeries::new(piece, 8, 5, style))
                    } else {
                        chart.draw_series(LineSeries::new(piece, style))
                    }?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::trace::DECIMALS;

    fn fixed_with(v: f64, decimals: u32) -> String {
        let mut b = Vec::new();
        push_fixed(&mut b, v, decimals);
        String::from_utf8(b).unwrap_or_default()
    }

    fn fixed(v: f64) -> String {
        fixed_with(v, DECIMALS)
    }

    #[test]
    fn fixed_format_rounds_to_six_places_without_negative_zero() {
        assert_eq!(fixed(0.0), "0.000000");
        assert_eq!(fixed(-0.0), "0.000000");
        assert_eq!(fixed(-1e-9), "0.000000");
        assert_eq!(fixed(1.5), "1.500000");
        assert_eq!(fixed(-12.3456789), "-12.345679");
        assert_eq!(fixed(123456.000001), "123456.000001");
        assert_eq!(fixed(1e15), "1000000000000000.000000");
        assert_eq!(fixed(f64::NAN), "NaN");
        assert_eq!(fixed_with(-1.5e-9, 9), "-0.000000002");
        assert_eq!(fixed_with(2.5, 0), "3");
        assert_eq!(fixed_with(-0.25, 1), "-0.3");
        assert_eq!(fixed_with(1e15, 9), "1000000000000000.000000000");
    }

    /// What the fixed format means, written the slow way: the value times 10^decimals,
    /// rounded half away from zero by the standard library, printed as an integer with the
    /// point put back.
    fn by_the_standard_library(v: f64, decimals: u32) -> String {
        let scaled = (v * 10f64.powi(decimals as i32)).round() as i64;
        let sign = if scaled < 0 { "-" } else { "" };
        let u = scaled.unsigned_abs();
        let one = 10u64.pow(decimals);
        if decimals == 0 {
            format!("{sign}{u}")
        } else {
            let d = decimals as usize;
            format!("{sign}{}.{:0d$}", u / one, u % one)
        }
    }

    #[test]
    fn fixed_format_is_the_rounded_scaled_integer_for_every_kind_of_value() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for decimals in 0..=MAX_DECIMALS {
            let unit = 10f64.powi(-(decimals as i32));
            // The fast path's range: |v|·10^decimals < 9e18.
            let top = 8.9e18 * unit;
            let mut values = vec![0.5 * unit, -0.5 * unit, 1.5 * unit, -2.5 * unit, top, -top];
            for digits in 0..=18 - decimals as i32 {
                let p = 10f64.powi(digits);
                values.extend([p, -p, p - unit, p * 0.999_999_9]);
            }
            for _ in 0..20_000 {
                // Magnitudes from a thousandth of the last place up, and exact halves of it.
                let exponent = rng.random_range(-3.0 - f64::from(decimals)..top.log10());
                let magnitude = 10f64.powf(exponent).min(top);
                values.push(magnitude * if rng.random_bool(0.5) { 1.0 } else { -1.0 });
                let half = (rng.random_range(-top..top) / unit).trunc() + 0.5;
                values.push(half * unit);
                values.push(f64::from(rng.random_range(-100_000..100_000)) * unit);
            }
            for v in values {
                assert_eq!(
                    fixed_with(v, decimals),
                    by_the_standard_library(v, decimals),
                    "{v:e} with {decimals} places"
                );
            }
        }
    }

    #[test]
    fn rounding_halves_away_from_zero_matches_the_standard_library() {
        for x in [
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.499_999_999_999_999_94,
            4_503_599_627_370_495.5,
        ] {
            assert_eq!(round_half_away(x), x.round() as i64, "{x}");
        }
        for k in -2000..2000 {
            let x = f64::from(k) * 0.25;
            assert_eq!(round_half_away(x), x.round() as i64, "{x}");
        }
        let big = 9.0e18;
        assert_eq!(round_half_away(big), big as i64);
        assert_eq!(round_half_away(-big), -big as i64);
    }

    #[test]
    fn flat_runs_keep_their_ends_and_the_line_stays_within_twice_the_tolerance() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let tol = 1e-3;
        // A random walk that holds still, creeps within the tolerance and jumps.
        let mut y = 0.0;
        let points: Vec<(f64, f64)> = (0..20_000)
            .map(|i| {
                y += match rng.random_range(0..3) {
                    0 => 0.0,
                    1 => rng.random_range(-0.3..0.3) * tol,
                    _ => rng.random_range(-1.0..1.0),
                };
                (f64::from(i) * 0.01, y)
            })
            .collect();
        let kept = without_flat_runs(&points, tol);
        assert!(
            kept.len() < points.len() * 9 / 10,
            "{} of {}",
            kept.len(),
            points.len()
        );
        assert_eq!(kept.first(), points.first());
        assert_eq!(kept.last(), points.last());
        // What is kept is a subsequence, and every point left out lies near the segment
        // between the kept points on either side of it.
        let mut k = 0;
        for (i, p) in points.iter().enumerate() {
            if kept[k] == *p {
                k += 1;
                continue;
            }
            let (a, b) = (kept[k - 1], kept[k]);
            let on_line = a.1 + (b.1 - a.1) * (p.0 - a.0) / (b.0 - a.0);
            assert!(
                (p.1 - on_line).abs() <= 2.0 * tol,
                "point {i} is off the line"
            );
        }
        assert_eq!(k, kept.len());
        // A quantity that holds still is its two ends; one that never does is all of itself.
        let still: Vec<_> = (0..100).map(|i| (f64::from(i), 4.5)).collect();
        assert_eq!(
            without_flat_runs(&still, 0.0),
            vec![(0.0, 4.5), (99.0, 4.5)]
        );
        let moving: Vec<_> = (0..100).map(|i| (f64::from(i), f64::from(i))).collect();
        assert_eq!(without_flat_runs(&moving, 0.5), moving);
    }

    #[test]
    fn the_plot_keeps_a_bounded_number_of_points_and_has_labels() {
        let mut d = PlotData::new(100_000);
        for i in 0..100_000u32 {
            let t = f64::from(i) * 0.01;
            d.push(&Row {
                t_s: t,
                roll_rad: (t * 7.0).sin(),
                // A swing of ±0.13 m, whose zero tick the key points put at −1e−17.
                plates_m: [0.1325 * (t * 0.7).sin(), 0.0],
                ..Row::default()
            });
        }
        let svg = render_svg(d, "test").unwrap();
        assert!(svg.contains("time (s)") && svg.contains("Attitude") && svg.contains("roll"));
        assert!(
            svg.lines().all(|l| l.trim() != "-0.0"),
            "a tick labelled -0.0"
        );
        assert!(svg.len() < 2_000_000, "{} bytes", svg.len());
    }
}
