//! Injected failures (MAV_CMD_INJECT_FAILURE, as PX4's failure injection): what is broken now.
//!
//! Motors and plates break here: a failed motor gives no thrust (and the motor-failure
//! failsafe acts), a stuck plate stays where it was and plate assist stops using it. The
//! sensors (gyro, accelerometer, magnetometer, barometer, GPS) break in the simulated sensors
//! themselves ([`crate::sensors::Sensors::set_failure`]), with the failure types PX4's SITL
//! implements for each (OFF and STUCK; the GPS also WRONG and DRIFT): the vehicle notices only
//! through its estimator, as PX4 does, and the failsafes act on the estimate's validity.
//!
//! On the truth (EKF2_EN = 0) there are no sensors to break: a GPS failed OFF takes the
//! position away at once (the vehicle knows its position from the GPS alone, perfectly), and
//! every other sensor failure is unsupported, since nothing would notice it.
//!
//! Depends on the vehicle's vocabulary and the sensors' failure types only.

use super::Severity;
use crate::sensors::{Failure, Unit};

/// What a failure is injected into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureUnit {
    /// Motor 1…4 (0 = all).
    Motor(u8),
    /// The rate gyro.
    Gyro,
    /// The accelerometer.
    Accel,
    /// The magnetometer.
    Mag,
    /// The barometer.
    Baro,
    /// The GPS receiver.
    Gps,
    /// Plate 1 (EP1) or 2 (EP2) (0 = both).
    Plate(u8),
}

impl FailureUnit {
    /// The sensor the unit is, if it is one.
    pub fn sensor(self) -> Option<Unit> {
        match self {
            FailureUnit::Gyro => Some(Unit::Gyro),
            FailureUnit::Accel => Some(Unit::Accel),
            FailureUnit::Mag => Some(Unit::Mag),
            FailureUnit::Baro => Some(Unit::Baro),
            FailureUnit::Gps => Some(Unit::Gps),
            FailureUnit::Motor(_) | FailureUnit::Plate(_) => None,
        }
    }
}

/// The kinds of failure MAV_CMD_INJECT_FAILURE names (FAILURE_TYPE); which a unit takes is
/// its own affair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FailureKind {
    /// Healthy again.
    #[default]
    Ok,
    /// Gone: a motor without thrust, a sensor without samples.
    Off,
    /// Stuck where it is: a plate that no longer moves, a sensor repeating its last sample.
    Stuck,
    /// Random values.
    Garbage,
    /// Plausible but wrong values.
    Wrong,
    /// Samples at a lower rate.
    Slow,
    /// Samples late.
    Delayed,
    /// Samples now and then.
    Intermittent,
    /// Values that walk away from the truth.
    Drift,
}

impl FailureKind {
    /// The sensors' name for the same failure.
    pub fn sensor_failure(self) -> Failure {
        match self {
            FailureKind::Ok => Failure::Ok,
            FailureKind::Off => Failure::Off,
            FailureKind::Stuck => Failure::Stuck,
            FailureKind::Garbage => Failure::Garbage,
            FailureKind::Wrong => Failure::Wrong,
            FailureKind::Slow => Failure::Slow,
            FailureKind::Delayed => Failure::Delayed,
            FailureKind::Intermittent => Failure::Intermittent,
            FailureKind::Drift => Failure::Drift,
        }
    }

    /// The word the users are told (PX4's console says "gps off", "baro stuck").
    fn word(self) -> &'static str {
        match self {
            FailureKind::Ok => "ok",
            FailureKind::Off => "off",
            FailureKind::Stuck => "stuck",
            FailureKind::Garbage => "garbage",
            FailureKind::Wrong => "wrong",
            FailureKind::Slow => "slow",
            FailureKind::Delayed => "delayed",
            FailureKind::Intermittent => "intermittent",
            FailureKind::Drift => "drift",
        }
    }
}

/// The sensors in the order [`Failures::sensor`] keeps them.
pub const SENSOR_UNITS: [FailureUnit; 5] = [
    FailureUnit::Gyro,
    FailureUnit::Accel,
    FailureUnit::Mag,
    FailureUnit::Baro,
    FailureUnit::Gps,
];

fn sensor_index(unit: FailureUnit) -> Option<usize> {
    SENSOR_UNITS.iter().position(|&u| u == unit)
}

fn sensor_name(unit: FailureUnit) -> &'static str {
    match unit {
        FailureUnit::Gyro => "gyro",
        FailureUnit::Accel => "accel",
        FailureUnit::Mag => "mag",
        FailureUnit::Baro => "baro",
        FailureUnit::Gps => "GPS",
        FailureUnit::Motor(_) | FailureUnit::Plate(_) => "",
    }
}

/// What is broken.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Failures {
    /// Motors that give no thrust.
    pub motor_off: [bool; 4],
    /// The GPS is failed OFF (it gives no fix).
    pub gps_off: bool,
    /// Plates stuck, and where, m.
    pub plate_stuck_m: [Option<f64>; 2],
    /// The failure in force on each sensor, in [`SENSOR_UNITS`]' order.
    pub sensor: [FailureKind; 5],
}

/// Why an injection was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InjectError {
    /// The unit and kind together are not something the vehicle simulates.
    Unsupported(String),
    /// A motor or plate number that does not exist.
    NoSuchUnit(String),
}

/// Where a sensor failure goes: the simulated sensors, or none (the vehicle flies on the
/// truth).
pub trait SensorSink {
    /// Breaks (or mends) `unit` with `failure`; false when it does not simulate that.
    fn set_failure(&mut self, unit: Unit, failure: Failure) -> bool;
}

impl SensorSink for crate::sensors::Sensors {
    fn set_failure(&mut self, unit: Unit, failure: Failure) -> bool {
        crate::sensors::Sensors::set_failure(self, unit, failure).is_ok()
    }
}

impl Failures {
    /// True when nothing is broken.
    pub fn none(&self) -> bool {
        *self == Failures::default()
    }

    /// The failure in force on sensor `unit` (Ok for a unit that is no sensor).
    pub fn sensor_failure(&self, unit: FailureUnit) -> FailureKind {
        sensor_index(unit).map_or(FailureKind::Ok, |i| self.sensor[i])
    }

    /// Applies an injection; `plate_pos_m` is where the plates are now (a stuck plate stays
    /// there), `sensors` the simulated sensors a sensor failure goes to (none on the truth).
    /// Returns what to tell the user.
    pub fn inject(
        &mut self,
        unit: FailureUnit,
        kind: FailureKind,
        plate_pos_m: [f64; 2],
        sensors: Option<&mut dyn SensorSink>,
    ) -> Result<(Severity, String), InjectError> {
        let unsupported = || {
            InjectError::Unsupported(format!(
                "Failure injection: {kind:?} is not simulated for {unit:?}"
            ))
        };
        if let (Some(i), Some(sensor)) = (sensor_index(unit), unit.sensor()) {
            match sensors {
                Some(s) => {
                    if !s.set_failure(sensor, kind.sensor_failure()) {
                        return Err(unsupported());
                    }
                }
                // On the truth only the GPS can fail, and only off (see the module's notes).
                None if unit == FailureUnit::Gps
                    && matches!(kind, FailureKind::Ok | FailureKind::Off) => {}
                None => {
                    return Err(InjectError::Unsupported(format!(
                        "Failure injection: {unit:?} is not simulated on the truth (EKF2_EN 0)"
                    )));
                }
            }
            self.sensor[i] = kind;
            if unit == FailureUnit::Gps {
                self.gps_off = kind == FailureKind::Off;
            }
            let name = sensor_name(unit);
            return Ok(if kind == FailureKind::Ok {
                (Severity::Info, format!("Failure cleared: {name} ok"))
            } else {
                (
                    Severity::Warning,
                    format!("Failure injected: {name} {}", kind.word()),
                )
            });
        }
        match unit {
            FailureUnit::Motor(i) => {
                let ids = select(i, 4, "motor")?;
                let off = match kind {
                    FailureKind::Ok => false,
                    FailureKind::Off => true,
                    _ => return Err(unsupported()),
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
                    _ => return Err(unsupported()),
                };
                Ok(text)
            }
            // The sensors were handled above.
            _ => Err(unsupported()),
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
        f.inject(FailureUnit::Motor(2), FailureKind::Off, [0.0; 2], None)
            .unwrap();
        assert_eq!(f.motor_off, [false, true, false, false]);
        f.inject(FailureUnit::Motor(0), FailureKind::Ok, [0.0; 2], None)
            .unwrap();
        assert!(f.none());
    }

    #[test]
    fn a_stuck_plate_keeps_the_position_it_had() {
        let mut f = Failures::default();
        let (_, text) = f
            .inject(
                FailureUnit::Plate(1),
                FailureKind::Stuck,
                [0.15, -0.02],
                None,
            )
            .unwrap();
        assert_eq!(f.plate_stuck_m, [Some(0.15), None]);
        assert_eq!(text, "Plate stuck: EP1 at +0.150 m");
    }

    #[test]
    fn unknown_units_and_unsimulated_kinds_are_refused_and_change_nothing() {
        let mut f = Failures::default();
        assert!(matches!(
            f.inject(FailureUnit::Motor(5), FailureKind::Off, [0.0; 2], None),
            Err(InjectError::NoSuchUnit(_))
        ));
        assert!(matches!(
            f.inject(FailureUnit::Gps, FailureKind::Stuck, [0.0; 2], None),
            Err(InjectError::Unsupported(_))
        ));
        assert!(matches!(
            f.inject(FailureUnit::Plate(3), FailureKind::Stuck, [0.0; 2], None),
            Err(InjectError::NoSuchUnit(_))
        ));
        assert!(f.none());
    }

    fn sensors() -> crate::sensors::Sensors {
        crate::sensors::Sensors::new(
            &crate::params::ParamSet::default(),
            crate::sensors::Home::PX4_SITL,
        )
    }

    #[test]
    fn sensor_failures_go_to_the_sensors_with_the_types_px4_simulates_for_each() {
        let mut f = Failures::default();
        let mut s = sensors();
        for unit in SENSOR_UNITS {
            for kind in [FailureKind::Off, FailureKind::Stuck, FailureKind::Ok] {
                f.inject(unit, kind, [0.0; 2], Some(&mut s)).unwrap();
                let sensor = unit.sensor().unwrap();
                assert_eq!(s.failure(sensor), kind.sensor_failure(), "{unit:?}");
                assert_eq!(f.sensor_failure(unit), kind);
            }
        }
        // The GPS alone also goes wrong and drifts; the others refuse it and stay healthy.
        for kind in [FailureKind::Wrong, FailureKind::Drift] {
            f.inject(FailureUnit::Gps, kind, [0.0; 2], Some(&mut s))
                .unwrap();
            assert_eq!(s.failure(Unit::Gps), kind.sensor_failure());
            assert!(matches!(
                f.inject(FailureUnit::Baro, kind, [0.0; 2], Some(&mut s)),
                Err(InjectError::Unsupported(_))
            ));
            assert_eq!(s.failure(Unit::Baro), Failure::Ok);
        }
        assert!(matches!(
            f.inject(
                FailureUnit::Gps,
                FailureKind::Garbage,
                [0.0; 2],
                Some(&mut s)
            ),
            Err(InjectError::Unsupported(_))
        ));
        f.inject(FailureUnit::Gps, FailureKind::Off, [0.0; 2], Some(&mut s))
            .unwrap();
        assert!(f.gps_off);
        f.inject(FailureUnit::Gps, FailureKind::Ok, [0.0; 2], Some(&mut s))
            .unwrap();
        assert!(f.none() && s.failure(Unit::Gps) == Failure::Ok);
    }

    #[test]
    fn on_the_truth_only_the_gps_fails_and_only_off() {
        let mut f = Failures::default();
        let (_, text) = f
            .inject(FailureUnit::Gps, FailureKind::Off, [0.0; 2], None)
            .unwrap();
        assert_eq!(text, "Failure injected: GPS off");
        assert!(f.gps_off);
        for unit in [FailureUnit::Gyro, FailureUnit::Baro, FailureUnit::Mag] {
            assert!(matches!(
                f.inject(unit, FailureKind::Off, [0.0; 2], None),
                Err(InjectError::Unsupported(_))
            ));
        }
        assert!(matches!(
            f.inject(FailureUnit::Gps, FailureKind::Drift, [0.0; 2], None),
            Err(InjectError::Unsupported(_))
        ));
        f.inject(FailureUnit::Gps, FailureKind::Ok, [0.0; 2], None)
            .unwrap();
        assert!(f.none());
    }
}
