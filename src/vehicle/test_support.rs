//! What the vehicle's tests share: a vehicle at the default home, the ways to fly it for a
//! while, and the mission items they upload.
//!
//! Test code only (`#[cfg(test)]`); depends on the autopilot it flies.

use super::geo::{self, GeoPoint};
use super::{AutoMode, Autopilot, Command, FailureKind, FailureUnit, FlightMode, Outcome, mission};
use crate::params::ParamSet;

pub(super) fn zurich() -> GeoPoint {
    geo::DEFAULT_HOME
}

/// A vehicle at the default home on the default parameters, flying on its estimate, as a
/// ground station meets it: its estimator has converged.
pub(super) fn autopilot() -> Autopilot {
    let params = ParamSet {
        ekf2_en: 1,
        ..ParamSet::default()
    };
    let mut ap = Autopilot::new(params, zurich(), 0.0);
    ap.settle(60.0);
    ap
}

pub(super) fn run(ap: &mut Autopilot, seconds: f64) {
    let n = (seconds / ap.flight().dt_s()).round() as usize;
    for _ in 0..n {
        ap.step();
    }
}

pub(super) fn run_until(
    ap: &mut Autopilot,
    timeout_s: f64,
    cond: impl Fn(&Autopilot) -> bool,
) -> bool {
    let n = (timeout_s / ap.flight().dt_s()).round() as usize;
    for _ in 0..n {
        if cond(ap) {
            return true;
        }
        ap.step();
    }
    cond(ap)
}

/// A vehicle at the default home flying on the plant's truth (EKF2_EN = 0): for what the
/// commander decides whatever the estimate, where the estimate's noise would only blur it.
pub(super) fn autopilot_on_truth() -> Autopilot {
    let params = ParamSet {
        ekf2_en: 0,
        ..ParamSet::default()
    };
    Autopilot::new(params, zurich(), 0.0)
}

pub(super) fn airborne_at(alt: f64) -> Autopilot {
    airborne(autopilot(), alt)
}

/// `ap` armed, taken off to `alt` above home and holding there.
pub(super) fn airborne(mut ap: Autopilot, alt: f64) -> Autopilot {
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert_eq!(
        ap.command(Command::Takeoff {
            alt_amsl_m: Some(488.0 + alt),
            yaw_rad: None
        }),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 60.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Loiter)));
    ap
}

pub(super) fn local_item(n: f64, e: f64, up: f64) -> mission::ItemPosition {
    mission::ItemPosition::Local {
        north_m: n,
        east_m: e,
        down_m: Some(-up),
    }
}

pub(super) fn takeoff_item(up: f64) -> mission::MissionItem {
    mission::MissionItem::Takeoff {
        at: local_item(0.0, 0.0, up),
        yaw_rad: None,
    }
}

pub(super) fn waypoint_item(n: f64, e: f64, up: f64) -> mission::MissionItem {
    mission::MissionItem::Waypoint {
        at: local_item(n, e, up),
        hold_s: 0.0,
        accept_radius_m: None,
        yaw_rad: None,
    }
}

pub(super) fn land_item() -> mission::MissionItem {
    mission::MissionItem::Land {
        at: mission::ItemPosition::Global {
            lat_lon_deg: None,
            alt_m: None,
            alt_ref: mission::AltRef::Home,
        },
        yaw_rad: None,
    }
}

pub(super) fn with_mission(items: Vec<mission::MissionItem>) -> Autopilot {
    let mut ap = autopilot();
    ap.set_mission(mission::Mission::new(items).unwrap(), 0);
    ap
}

/// A vehicle hovering at `alt` m with failure injection allowed.
pub(super) fn airborne_with_failure_injection(alt: f64) -> Autopilot {
    with_failure_injection(airborne_at(alt))
}

/// `ap` with failure injection allowed (SYS_FAILURE_EN = 1).
pub(super) fn with_failure_injection(mut ap: Autopilot) -> Autopilot {
    let params = ParamSet {
        failure_en: 1,
        ..ap.params().clone()
    };
    ap.set_params(params);
    ap
}

pub(super) fn inject(ap: &mut Autopilot, unit: FailureUnit, kind: FailureKind) -> Outcome {
    ap.command(Command::InjectFailure { unit, kind })
}
