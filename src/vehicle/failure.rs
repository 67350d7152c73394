//! Injected failures (MAV_CMD_INJECT_FAILURE, as PX4's failure injection): what is broken now.
//!
//! The reactions live in the autopilot: a failed motor gives no thrust, and the failure
//! detector terminates the flight when the attitude is lost; without GPS the position modes
//! are unavailable and the vehicle descends level; a stuck plate stays where it was and
//! plate assist stops using it.

use super::Severity;

/// What a failure is injected into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureUnit {
    /// Motor 1…4 (0 = all).
    Motor(u8),
    /// The GPS receiver.
    Gps,
    /// Plate 1 (EP1) or 2 (EP2) (0 = both).
    Plate(u8),
}

/// The kinds of failure the vehicle simulates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureKind {
    /// Healthy again.
    Ok,
    /// Gone: a motor without thrust, a GPS without fix.
    Off,
    /// Stuck where it is: a plate that no longer moves.
    Stuck,
}

/// What is broken.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Failures {
    /// Motors that give no thrust.
    pub motor_off: [bool; 4],
    /// The GPS has no fix.
    pub gps_off: bool,
    /// Plates stuck, and where, m.
    pub plate_stuck_m: [Option<f64>; 2],
}

/// Why an injection was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InjectError {
    /// The unit and kind together are not something the vehicle simulates.
    Unsupported(String),
    /// A motor or plate number that does not exist.
    NoSuchUnit(String),
}

impl Failures {
    /// True when nothing is broken.
    pub fn none(&self) -> bool {
        *self == Failures::default()
    }

    /// Applies an injection; `plate_pos_m` is where the plates are now (a stuck plate stays
    /// there). Returns what to tell the user.
    pub fn inject(
        &mut self,
        unit: FailureUnit,
        kind: FailureKind,
        plate_pos_m: [f64; 2],
    ) -> Result<(Severity, String), InjectError> {
        let unsupported = || {
            InjectError::Unsupported(format!(
                "Failure injection: {kind:?} is not simulated for {unit:?}"
            ))
        };
        match unit {
            FailureUnit::Motor(i) => {
                let ids = select(i, 4, "motor")?;
                let off = match kind {
                    FailureKind::Ok => false,
                    FailureKind::Off => true,
                    FailureKind::Stuck => return Err(unsupported()),
                };
                for k in ids.clone() {
                    self.motor_off[k] = off;
                }
                Ok(if off {
                    (Severity::Critical, format!("Motor {} failed", name(i)))
                } else {
                    (Severity::Info, format!("Motor {} healthy", name(i)))
                })
            }
            FailureUnit::Gps => match kind {
                FailureKind::Off => {
                    self.gps_off = true;
                    Ok((Severity::Critical, "GPS lost: no position fix".into()))
                }
                FailureKind::Ok => {
                    self.gps_off = false;
                    Ok((Severity::Info, "GPS fix regained".into()))
                }
                FailureKind::Stuck => Err(unsupported()),
            },
            FailureUnit::Plate(i) => {
                let ids = select(i, 2, "plate")?;
                let text = match kind {
                    FailureKind::Stuck => {
                        for k in ids.clone() {
                            self.plate_stuck_m[k] = Some(plate_pos_m[k]);
                        }
                        let at: Vec<String> = ids
                            .map(|k| format!("EP{} at {:+.3} m", k + 1, plate_pos_m[k]))
                            .collect();
                        (
                            Severity::Critical,
                            format!("Plate stuck: {}", at.join(", ")),
                        )
                    }
                    FailureKind::Ok => {
                        for k in ids {
                            self.plate_stuck_m[k] = None;
                        }
                        let which = if i == 0 {
                            "Plates".to_string()
                        } else {
                            format!("Plate EP{i}")
                        };
                        (Severity::Info, format!("{which} moving again"))
                    }
                    FailureKind::Off => return Err(unsupported()),
                };
                Ok(text)
            }
        }
    }
}

/// The indices unit number `i` selects among `n` (0 = all).
fn select(i: u8, n: usize, what: &str) -> Result<std::ops::Range<usize>, InjectError> {
    match usize::from(i) {
        0 => Ok(0..n),
        k if k <= n => Ok(k - 1..k),
        k => Err(InjectError::NoSuchUnit(format!(
            "Failure injection: there is no {what} {k} (1…{n}, 0 = all)"
        ))),
    }
}

fn name(i: u8) -> String {
    if i == 0 { "all".into() } else { i.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motors_fail_and_recover_one_or_all() {
        let mut f = Failures::default();
        f.inject(FailureUnit::Motor(2), FailureKind::Off, [0.0; 2])
            .unwrap();
        assert_eq!(f.motor_off, [false, true, false, false]);
        f.inject(FailureUnit::Motor(0), FailureKind::Ok, [0.0; 2])
            .unwrap();
        assert!(f.none());
    }

    #[test]
    fn a_stuck_plate_keeps_the_position_it_had() {
        let mut f = Failures::default();
        let (_, text) = f
            .inject(FailureUnit::Plate(1), FailureKind::Stuck, [0.15, -0.02])
            .unwrap();
        assert_eq!(f.plate_stuck_m, [Some(0.15), None]);
        assert_eq!(text, "Plate stuck: EP1 at +0.150 m");
    }

    #[test]
    fn unknown_units_and_unsimulated_kinds_are_refused_and_change_nothing() {
        let mut f = Failures::default();
        assert!(matches!(
            f.inject(FailureUnit::Motor(5), FailureKind::Off, [0.0; 2]),
            Err(InjectError::NoSuchUnit(_))
        ));
        assert!(matches!(
            f.inject(FailureUnit::Gps, FailureKind::Stuck, [0.0; 2]),
            Err(InjectError::Unsupported(_))
        ));
        assert!(matches!(
            f.inject(FailureUnit::Plate(3), FailureKind::Stuck, [0.0; 2]),
            Err(InjectError::NoSuchUnit(_))
        ));
        assert!(f.none());
    }
}
