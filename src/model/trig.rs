//! atan2 for the attitude measurement, which takes two every step.
//!
//! The system library's atan2 is exact to the last bit and pays for it with several
//! branches and ~100 instructions a call, which made it a tenth of a closed-loop step. This
//! one reduces the argument to a table of atan(k/8) and a short odd series, and agrees with
//! the standard library's to a few units in the last place (the unit tests hold it to that).
//! Where the standard's conventions decide (both coordinates zero or infinite, NaN), it
//! answers.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// atan(k/8) for k = 0..=8, correctly rounded.
const ATAN_EIGHTHS: [f64; 9] = [
    0.0,
    0.12435499454676144,
    0.24497866312686414,
    0.35877067027057225,
    0.4636476090008061,
    0.5585993153435624,
    0.6435011087932844,
    0.7188299996216245,
    FRAC_PI_4,
];

/// atan(t) for 0 ≤ t ≤ 1.
///
/// With c the nearest eighth, atan(t) = atan(c) + atan(u) where u = (t − c)/(1 + t·c) and
/// |u| ≤ 1/16; t − c is exact (Sterbenz). Near zero (c = 0, so u = t) there is nothing to
/// reduce, which is the common case of a vehicle flying near level.
#[inline]
fn atan_unit(t: f64) -> f64 {
    if t < 1.0 / 16.0 {
        return t * atan_series(t * t);
    }
    // The nearest eighth; t ≤ 1, so k ≤ 8 (the `min` only spares the bounds check).
    let k = ((t * 8.0 + 0.5) as u32).min(8) as usize;
    let c = k as f64 / 8.0;
    let u = (t - c) / (1.0 + t * c);
    ATAN_EIGHTHS[k] + u * atan_series(u * u)
}

/// atan(u)/u for z = u² ≤ 1/256: the series 1 − z/3 + z²/5 − … up to z⁶, which leaves an
/// error below u¹⁴/15, under a hundredth of the last place. Evaluated by Estrin's scheme
/// (pairs of terms, then powers z², z⁴) rather than Horner's: three multiplications deep
/// instead of six, since every controller step waits for it.
#[inline]
fn atan_series(z: f64) -> f64 {
    let z2 = z * z;
    let z4 = z2 * z2;
    let low = (1.0 - z * (1.0 / 3.0)) + z2 * (1.0 / 5.0 - z * (1.0 / 7.0));
    let high = (1.0 / 9.0 - z * (1.0 / 11.0)) + z2 * (1.0 / 13.0);
    low + z4 * high
}

/// The angle of the point (x, y) from the x axis, in (−π, π], as [`f64::atan2`].
#[inline]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    // The smaller coordinate over the larger: in [0, 1] but for both zero, both infinite or
    // a NaN (0/0, ∞/∞, NaN), where the standard's conventions answer. One of them zero or
    // infinite gives t = 0, for which the octant arithmetic below is exact.
    let first_octant = ay <= ax;
    let t = if first_octant { ay / ax } else { ax / ay };
    if t.is_nan() {
        return y.atan2(x);
    }
    let a = if first_octant {
        atan_unit(t)
    } else {
        FRAC_PI_2 - atan_unit(t)
    };
    let a = if x < 0.0 { PI - a } else { a };
    a.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Within `ulps` units in the last place of the standard library's result.
    fn close(y: f64, x: f64, ulps: f64) {
        let (got, want) = (atan2(y, x), y.atan2(x));
        let tol = ulps * f64::EPSILON * want.abs().max(f64::MIN_POSITIVE);
        assert!(
            (got - want).abs() <= tol,
            "atan2({y:e}, {x:e}) = {got:e}, std {want:e}, {} ulp",
            (got - want).abs() / (f64::EPSILON * want.abs())
        );
    }

    #[test]
    fn agrees_with_the_standard_library_all_around_the_circle() {
        // Every direction at a fine step, and radii from tiny to huge.
        for n in 0..=20_000 {
            let angle = -PI + 2.0 * PI * f64::from(n) / 20_000.0;
            for radius in [1e-300, 1e-9, 0.3, 1.0, 7.0, 1e12, 1e300] {
                let (s, c) = angle.sin_cos();
                close(radius * s, radius * c, 2.0);
            }
        }
    }

    #[test]
    fn agrees_near_the_axes_and_the_diagonals() {
        for e in [1e-300, 1e-30, 1e-16, 1e-9, 1e-5, 1e-2] {
            for (y, x) in [
                (e, 1.0),
                (1.0, e),
                (-e, 1.0),
                (e, -1.0),
                (-e, -1.0),
                (1.0 + e, 1.0),
                (1.0, 1.0 + e),
                (-1.0, -1.0 - e),
            ] {
                close(y, x, 2.0);
            }
        }
        // Each table entry's own argument, and the midpoints between entries.
        for k in 0..=16 {
            let t = f64::from(k) / 16.0;
            close(t, 1.0, 2.0);
            close(-1.0, -t, 2.0);
        }
    }

    #[test]
    fn special_values_are_the_standard_librarys() {
        let specials = [0.0, -0.0, 1.0, -1.0, f64::INFINITY, f64::NEG_INFINITY];
        for y in specials {
            for x in specials {
                assert_eq!(atan2(y, x).to_bits(), y.atan2(x).to_bits(), "({y}, {x})");
            }
        }
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }
}
