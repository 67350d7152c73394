//! Failsafes: what the vehicle does when something it needs is lost, as one typed [`Action`]
//! per cause, decoded once from the parameters, and one [`Failsafe::evaluate`] that picks
//! the cause to act on.
//!
//! Depends on the vehicle's vocabulary ([`FlightMode`] and PX4's names of the modes) and the
//! parameter set only; it reads no clock (the caller says how long each input has been
//! silent) and acts on nothing: the autopilot carries out the [`Decision`] it returns.

use super::px4_mode::px4_mode;
use super::{AutoMode, FlightMode};
use crate::params::ParamSet;

/// How long the attitude must stay beyond FD_FAIL_R / FD_FAIL_P to count as lost, s (PX4's
/// FD_FAIL_R_TTRI).
pub const ATTITUDE_FAIL_TRIGGER_S: f64 = 0.3;

/// What a failsafe does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Nothing (the failsafe is disabled).
    None,
    /// Tell the users, and fly on.
    Warn,
    /// Hold where the vehicle is (AUTO.LOITER).
    Hold,
    /// Return to home and land (AUTO.RTL).
    Rtl,
    /// Land where the vehicle is (AUTO.LAND).
    Land,
    /// Cut the motors: the flight ends where the vehicle falls.
    Terminate,
    /// Hand the vehicle to the pilot in POSCTL.
    PosCtl,
    /// Hand the vehicle to the pilot in ALTCTL.
    AltCtl,
    /// Hand the vehicle to the pilot in STABILIZED.
    Stabilized,
    /// Go back to the mode a fallback left, now that what it needed is back.
    Resume(FlightMode),
}

impl Action {
    /// The mode the action switches to, if it switches.
    pub fn mode(self) -> Option<FlightMode> {
        match self {
            Action::Hold => Some(FlightMode::Auto(AutoMode::Loiter)),
            Action::Rtl => Some(FlightMode::Auto(AutoMode::Rtl)),
            Action::Land => Some(FlightMode::Auto(AutoMode::Land)),
            Action::PosCtl => Some(FlightMode::PosCtl),
            Action::AltCtl => Some(FlightMode::AltCtl),
            Action::Stabilized => Some(FlightMode::Stabilized),
            Action::Resume(m) => Some(m),
            Action::None | Action::Warn | Action::Terminate => None,
        }
    }
}

/// Each failsafe's action, decoded from its parameter (PX4's meanings of each value).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Actions {
    /// NAV_DLL_ACT: the ground station is silent in AUTO or OFFBOARD.
    pub data_link: Action,
    /// COM_OBL_RC_ACT: the offboard setpoints stop in OFFBOARD.
    pub offboard: Action,
    /// COM_LOW_BAT_ACT at the critical level.
    pub battery_critical: Action,
    /// COM_LOW_BAT_ACT at the emergency level.
    pub battery_emergency: Action,
    /// GF_ACTION: the vehicle leaves the geofence.
    pub geofence: Action,
    /// COM_ACT_FAIL_ACT: a motor fails in flight.
    pub motor_failure: Action,
    /// FD_ACT_EN: the attitude failure detector trips.
    pub attitude_failure: Action,
}

impl Actions {
    /// The actions `params` ask for.
    pub fn from_params(params: &ParamSet) -> Actions {
        Actions {
            data_link: match params.dll_act {
                0 => Action::None,
                1 => Action::Hold,
                2 => Action::Rtl,
                _ => Action::Land,
            },
            offboard: match params.obl_act {
                0 => Action::PosCtl,
                1 => Action::AltCtl,
                2 => Action::Stabilized,
                3 => Action::Rtl,
                4 => Action::Land,
                _ => Action::Hold,
            },
            battery_critical: match params.low_bat_act {
                0 => Action::Warn,
                2 => Action::Land,
                _ => Action::Rtl,
            },
            battery_emergency: match params.low_bat_act {
                0 => Action::Warn,
                _ => Action::Land,
            },
            geofence: match params.gf_action {
                0 => Action::None,
                1 => Action::Warn,
                2 => Action::Hold,
                4 => Action::Terminate,
                5 => Action::Land,
                _ => Action::Rtl,
            },
            motor_failure: match params.act_fail_act {
                0 => Action::None,
                1 => Action::Hold,
                2 => Action::Land,
                3 => Action::Rtl,
                _ => Action::Terminate,
            },
            attitude_failure: if params.fd_act_en == 1 {
                Action::Terminate
            } else {
                Action::Warn
            },
        }
    }
}

/// The battery levels, worst last.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum BatteryLevel {
    /// Above every threshold.
    Normal,
    /// At or below BAT_LOW_THR.
    Low,
    /// At or below BAT_CRIT_THR.
    Critical,
    /// At or below BAT_EMERGEN_THR.
    Emergency,
}

impl BatteryLevel {
    fn name(self) -> &'static str {
        match self {
            BatteryLevel::Normal => "normal",
            BatteryLevel::Low => "low",
            BatteryLevel::Critical => "critical",
            BatteryLevel::Emergency => "emergency",
        }
    }
}

/// Why a failsafe acts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reason {
    /// The battery reached a new level; `percent` is what is left.
    Battery {
        /// The level reached.
        level: BatteryLevel,
        /// Charge left, %.
        percent: f64,
    },
    /// Roll or pitch stayed beyond the failure detector's limits.
    Attitude,
    /// A mode that needs a position lost it: the estimate's position or velocity is no
    /// longer valid (PX4's mode fallback).
    NoPosition,
    /// The position estimate is valid again after a [`Reason::NoPosition`] fallback.
    PositionRegained,
    /// The attitude estimate is invalid (the IMU has stopped): no mode can fly.
    NoAttitude,
    /// The ground station fell silent.
    DataLink,
    /// The offboard setpoints stopped.
    Offboard,
    /// The sticks fell silent in a stick mode.
    ManualControl,
    /// The vehicle left the geofence.
    Geofence,
    /// A motor failed in flight.
    MotorFailure,
}

/// A failsafe to carry out: why, and what to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The cause.
    pub reason: Reason,
    /// The action.
    pub action: Action,
}

/// What the failsafes look at, taken fresh before each evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Situation {
    /// The mode flown.
    pub mode: FlightMode,
    /// The motors are armed.
    pub armed: bool,
    /// The land detector says the vehicle is on the ground.
    pub landed: bool,
    /// The vehicle is landing (AUTO.LAND, or the last leg of a return).
    pub landing: bool,
    /// The vehicle knows its position: the estimate's position and velocity are valid (on
    /// the truth, the GPS works).
    pub has_position: bool,
    /// The attitude estimate is valid (always on the truth).
    pub attitude_valid: bool,
    /// Sticks have been heard within COM_RC_LOSS_T.
    pub sticks_fresh: bool,
    /// Offboard setpoints have been heard within COM_OF_LOSS_T.
    pub offboard_fresh: bool,
    /// A ground station has been heard, and has been silent longer than COM_DL_LOSS_T.
    pub data_link_lost: bool,
    /// Charge left, 0 … 1.
    pub battery_remaining: f64,
    /// The vehicle is inside its geofence (None when there is none).
    pub inside_fence: Option<bool>,
}

/// The failsafes' state: each latches, so that it acts once per loss.
#[derive(Clone, Debug)]
pub struct Failsafe {
    actions: Actions,
    thresholds: [f64; 3],
    data_link_active: bool,
    battery_level: BatteryLevel,
    fence_breached: bool,
    /// How long the attitude has been beyond the failure detector's limits, s.
    attitude_lost_s: f64,
    /// The attitude detector tripped this step and has not been acted on yet.
    attitude_tripped: bool,
    /// FD_FAIL_R and FD_FAIL_P, rad (none where the parameter is 0 or less: no limit).
    attitude_limits_rad: [Option<f64>; 2],
    /// The position-loss fallback in force: the mode the user chose, and the one the
    /// vehicle fell back to.
    position_fallback: Option<(FlightMode, FlightMode)>,
}

impl Failsafe {
    /// Failsafes configured by `params`, nothing lost yet.
    pub fn new(params: &ParamSet) -> Failsafe {
        let mut f = Failsafe {
            // Filled in by `configure`, the one place the parameters are decoded.
            actions: Actions::from_params(&ParamSet::default()),
            thresholds: [0.0; 3],
            data_link_active: false,
            battery_level: BatteryLevel::Normal,
            fence_breached: false,
            attitude_lost_s: 0.0,
            attitude_tripped: false,
            attitude_limits_rad: [None; 2],
            position_fallback: None,
        };
        f.configure(params);
        f
    }

    /// Decodes the failsafe parameters again (they were set).
    pub fn configure(&mut self, params: &ParamSet) {
        self.actions = Actions::from_params(params);
        self.thresholds = [
            params.bat_low_thr,
            params.bat_crit_thr,
            params.bat_emergen_thr,
        ];
        let limit = |deg: f64| (deg > 0.0).then(|| deg.to_radians());
        self.attitude_limits_rad = [limit(params.fd_fail_r), limit(params.fd_fail_p)];
    }

    /// The decoded actions.
    pub fn actions(&self) -> &Actions {
        &self.actions
    }

    /// True while the data-link failsafe is acting.
    pub fn data_link_active(&self) -> bool {
        self.data_link_active
    }

    /// The ground station was heard: the data-link failsafe ends. True when it was acting.
    pub fn data_link_regained(&mut self) -> bool {
        std::mem::replace(&mut self.data_link_active, false)
    }

    /// The geofence was replaced: a breach of the old one is forgotten.
    pub fn fence_replaced(&mut self) {
        self.fence_breached = false;
    }

    /// PX4's failure detector, once a step of `dt_s` in flight: roll or pitch beyond their
    /// limits for [`ATTITUDE_FAIL_TRIGGER_S`] trips it (not in ACRO, where any attitude is
    /// allowed). The time beyond the limits drains away only as fast as it builds up, so that
    /// a vehicle tumbling through the limits again and again is caught too.
    pub fn watch_attitude(&mut self, mode: FlightMode, roll_rad: f64, pitch_rad: f64, dt_s: f64) {
        if mode == FlightMode::Acro {
            self.attitude_lost_s = 0.0;
            return;
        }
        let beyond = |limit: Option<f64>, angle: f64| limit.is_some_and(|l| angle.abs() > l);
        if !(beyond(self.attitude_limits_rad[0], roll_rad)
            || beyond(self.attitude_limits_rad[1], pitch_rad))
        {
            self.attitude_lost_s = (self.attitude_lost_s - dt_s).max(0.0);
            return;
        }
        let before = self.attitude_lost_s;
        self.attitude_lost_s += dt_s;
        if before < ATTITUDE_FAIL_TRIGGER_S && self.attitude_lost_s >= ATTITUDE_FAIL_TRIGGER_S {
            self.attitude_tripped = true;
        }
    }

    /// The failsafe to act on now, if any, and latches it. Called again after each decision
    /// is carried out until it returns none, so that a later cause sees the mode an earlier
    /// one chose. The order, first acted on first:
    ///
    /// 1. battery (a new level: low warns, critical and emergency act);
    /// 2. attitude failure;
    /// 3. no attitude estimate (the flight is terminated: no mode can fly without one);
    /// 4. no valid position in a mode that needs one, PX4's mode fallback: POSCTL with sticks
    ///    falls back to ALTCTL, anything else descends level (AUTO.LAND, PX4's Descend); once
    ///    the position is valid again the vehicle goes back to the mode it fell back from, if
    ///    it is still in the fallback;
    /// 5. data link lost (AUTO and OFFBOARD, not while landing);
    /// 6. offboard setpoints lost (OFFBOARD);
    /// 7. manual control lost (the stick modes; always hold);
    /// 8. geofence breached.
    ///
    /// None of them acts on a disarmed or landed vehicle.
    pub fn evaluate(&mut self, s: &Situation) -> Option<Decision> {
        if !s.armed {
            self.position_fallback = None;
        }
        if !s.armed || s.landed {
            return None;
        }
        let decide = |reason, action| Some(Decision { reason, action });
        let level = self.battery_level_of(s.battery_remaining);
        if level > self.battery_level {
            self.battery_level = level;
            let action = match level {
                BatteryLevel::Critical => self.actions.battery_critical,
                BatteryLevel::Emergency => self.actions.battery_emergency,
                BatteryLevel::Low | BatteryLevel::Normal => Action::Warn,
            };
            let percent = (s.battery_remaining * 100.0).round();
            return decide(Reason::Battery { level, percent }, action);
        }
        if std::mem::take(&mut self.attitude_tripped) {
            return decide(Reason::Attitude, self.actions.attitude_failure);
        }
        if !s.attitude_valid {
            return decide(Reason::NoAttitude, Action::Terminate);
        }
        if !s.has_position && s.mode.needs_position() {
            let action = if s.mode == FlightMode::PosCtl && s.sticks_fresh {
                Action::AltCtl
            } else {
                Action::Land
            };
            if let Some(fallback) = action.mode() {
                let intended = self.position_fallback.map_or(s.mode, |(m, _)| m);
                self.position_fallback = Some((intended, fallback));
            }
            return decide(Reason::NoPosition, action);
        }
        if s.has_position
            && let Some((intended, fallback)) = self.position_fallback.take()
            && s.mode == fallback
        {
            // As PX4, an orbit (and a takeoff, whose climb is over) comes back as a hold.
            let back = match intended {
                FlightMode::Orbit | FlightMode::Auto(AutoMode::Takeoff) => {
                    FlightMode::Auto(AutoMode::Loiter)
                }
                m => m,
            };
            return decide(Reason::PositionRegained, Action::Resume(back));
        }
        let auto_or_offboard = matches!(s.mode, FlightMode::Auto(_) | FlightMode::Offboard);
        // As PX4, a landing carries on without the ground station.
        if s.data_link_lost
            && !self.data_link_active
            && auto_or_offboard
            && !s.landing
            && self.actions.data_link != Action::None
        {
            self.data_link_active = true;
            return decide(Reason::DataLink, self.actions.data_link);
        }
        if s.mode == FlightMode::Offboard && !s.offboard_fresh {
            // Stick modes need sticks; without them the vehicle holds instead.
            let action = match self.actions.offboard.mode() {
                Some(m) if m.needs_sticks() && !s.sticks_fresh => Action::Hold,
                _ => self.actions.offboard,
            };
            return decide(Reason::Offboard, action);
        }
        if s.mode.needs_sticks() && !s.sticks_fresh {
            return decide(Reason::ManualControl, Action::Hold);
        }
        match s.inside_fence {
            Some(inside) if s.has_position => {
                let newly_out = !inside && !self.fence_breached;
                self.fence_breached = !inside;
                if newly_out && self.actions.geofence != Action::None {
                    return decide(Reason::Geofence, self.actions.geofence);
                }
                None
            }
            _ => None,
        }
    }

    fn battery_level_of(&self, remaining: f64) -> BatteryLevel {
        let [low, critical, emergency] = self.thresholds;
        if remaining <= emergency {
            BatteryLevel::Emergency
        } else if remaining <= critical {
            BatteryLevel::Critical
        } else if remaining <= low {
            BatteryLevel::Low
        } else {
            BatteryLevel::Normal
        }
    }
}

impl Decision {
    /// What the users are told when the decision switches to `mode`.
    pub fn switch_text(&self, mode: FlightMode) -> String {
        let name = px4_mode(mode).name;
        match self.reason {
            Reason::Battery { level, percent } => {
                format!(
                    "Failsafe: battery {} ({percent:.0} %), {name}",
                    level.name()
                )
            }
            Reason::Attitude => format!("Failure detector: attitude failure, {name}"),
            Reason::NoPosition if mode == FlightMode::Auto(AutoMode::Land) => {
                format!("Failsafe activated: Autopilot disengaged, switching to {name} (descend)")
            }
            Reason::NoPosition => {
                format!("Failsafe activated: Autopilot disengaged, switching to {name}")
            }
            Reason::PositionRegained => format!("Position estimate valid again, {name}"),
            Reason::NoAttitude => format!("Failsafe activated: no attitude estimate, {name}"),
            Reason::DataLink => format!("Failsafe: data link lost, {name}"),
            Reason::Offboard => format!("Failsafe: offboard lost, {name}"),
            Reason::ManualControl => format!("Failsafe: manual control lost, {name}"),
            Reason::Geofence => format!("Geofence breached, {name}"),
            Reason::MotorFailure => format!("Failsafe: motor failure, {name}"),
        }
    }

    /// What the users are told when the decision only warns.
    pub fn warn_text(&self) -> String {
        match self.reason {
            Reason::Battery { level, percent } => {
                format!("Battery {}: {percent:.0} % left", level.name())
            }
            Reason::Attitude => "Failure detector: attitude failure".into(),
            Reason::Geofence => "Geofence breached".into(),
            Reason::NoPosition => "Failsafe: no valid position estimate".into(),
            Reason::PositionRegained => "Position estimate valid again".into(),
            Reason::NoAttitude => "Failsafe: no attitude estimate".into(),
            Reason::DataLink => "Failsafe: data link lost".into(),
            Reason::Offboard => "Failsafe: offboard lost".into(),
            Reason::ManualControl => "Failsafe: manual control lost".into(),
            Reason::MotorFailure => "Failsafe: motor failure".into(),
        }
    }

    /// What the users are told, and the reason the motors stop, when the decision terminates.
    pub fn terminate_texts(&self) -> (&'static str, &'static str) {
        match self.reason {
            Reason::Attitude => (
                "Failure detector: attitude failure, flight terminated",
                "Disarmed: flight terminated",
            ),
            Reason::Geofence => (
                "Geofence breached, flight terminated",
                "Disarmed: flight termination",
            ),
            Reason::NoAttitude => (
                "Failsafe activated: no attitude estimate, flight terminated",
                "Disarmed: flight terminated",
            ),
            _ => (
                "Failsafe: motor failure, flight terminated",
                "Disarmed: flight terminated",
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flying(mode: FlightMode) -> Situation {
        Situation {
            mode,
            armed: true,
            landed: false,
            landing: false,
            has_position: true,
            attitude_valid: true,
            sticks_fresh: true,
            offboard_fresh: true,
            data_link_lost: false,
            battery_remaining: 1.0,
            inside_fence: None,
        }
    }

    fn params() -> ParamSet {
        ParamSet::default()
    }

    #[test]
    fn each_parameter_value_decodes_to_px4s_action() {
        let mut p = params();
        let dll: Vec<_> = (0..=3)
            .map(|v| {
                p.dll_act = v;
                Actions::from_params(&p).data_link
            })
            .collect();
        assert_eq!(dll, [Action::None, Action::Hold, Action::Rtl, Action::Land]);
        let obl: Vec<_> = (0..=5)
            .map(|v| {
                p.obl_act = v;
                Actions::from_params(&p).offboard
            })
            .collect();
        assert_eq!(
            obl,
            [
                Action::PosCtl,
                Action::AltCtl,
                Action::Stabilized,
                Action::Rtl,
                Action::Land,
                Action::Hold
            ]
        );
        let bat: Vec<_> = (0..=3)
            .map(|v| {
                p.low_bat_act = v;
                let a = Actions::from_params(&p);
                (a.battery_critical, a.battery_emergency)
            })
            .collect();
        assert_eq!(
            bat,
            [
                (Action::Warn, Action::Warn),
                (Action::Rtl, Action::Land),
                (Action::Land, Action::Land),
                (Action::Rtl, Action::Land)
            ]
        );
        let gf: Vec<_> = (0..=5)
            .map(|v| {
                p.gf_action = v;
                Actions::from_params(&p).geofence
            })
            .collect();
        assert_eq!(
            gf,
            [
                Action::None,
                Action::Warn,
                Action::Hold,
                Action::Rtl,
                Action::Terminate,
                Action::Land
            ]
        );
        let act: Vec<_> = (0..=4)
            .map(|v| {
                p.act_fail_act = v;
                Actions::from_params(&p).motor_failure
            })
            .collect();
        assert_eq!(
            act,
            [
                Action::None,
                Action::Hold,
                Action::Land,
                Action::Rtl,
                Action::Terminate
            ]
        );
    }

    #[test]
    fn the_battery_comes_before_every_other_cause_and_the_fence_after_all() {
        let mut p = params();
        p.dll_act = 2;
        let mut f = Failsafe::new(&p);
        let mut s = Situation {
            data_link_lost: true,
            battery_remaining: 0.0,
            offboard_fresh: false,
            inside_fence: Some(false),
            ..flying(FlightMode::Offboard)
        };
        // Each decision carried out as the autopilot does: its mode is entered.
        let mut reasons = Vec::new();
        while let Some(d) = f.evaluate(&s) {
            reasons.push(d.reason);
            if let Some(m) = d.action.mode() {
                s.mode = m;
            }
            assert!(reasons.len() < 10, "{reasons:?}");
        }
        assert_eq!(
            reasons,
            [
                Reason::Battery {
                    level: BatteryLevel::Emergency,
                    percent: 0.0
                },
                // In AUTO.LAND now, the data link still acts (not a return's landing leg).
                Reason::DataLink,
                // Out of OFFBOARD by then, so its loss no longer acts; the fence comes last.
                Reason::Geofence,
            ]
        );
    }

    #[test]
    fn each_loss_acts_once_until_it_ends() {
        let mut p = params();
        p.dll_act = 1;
        let mut f = Failsafe::new(&p);
        let lost = Situation {
            data_link_lost: true,
            ..flying(FlightMode::Auto(AutoMode::Mission))
        };
        assert_eq!(f.evaluate(&lost).map(|d| d.action), Some(Action::Hold));
        assert_eq!(f.evaluate(&lost), None);
        assert!(f.data_link_regained());
        assert_eq!(f.evaluate(&lost).map(|d| d.reason), Some(Reason::DataLink));
        // The fence fires once per excursion.
        let out = Situation {
            inside_fence: Some(false),
            ..flying(FlightMode::PosCtl)
        };
        let inside = Situation {
            inside_fence: Some(true),
            ..out
        };
        assert_eq!(f.evaluate(&out).map(|d| d.reason), Some(Reason::Geofence));
        assert_eq!(f.evaluate(&out), None);
        assert_eq!(f.evaluate(&inside), None);
        assert_eq!(f.evaluate(&out).map(|d| d.action), Some(Action::Rtl));
    }

    #[test]
    fn nothing_acts_on_the_ground_or_disarmed_and_a_landing_keeps_on_without_the_link() {
        let mut p = params();
        p.dll_act = 2;
        let mut f = Failsafe::new(&p);
        let lost = Situation {
            data_link_lost: true,
            battery_remaining: 0.0,
            ..flying(FlightMode::Auto(AutoMode::Rtl))
        };
        assert_eq!(
            f.evaluate(&Situation {
                landed: true,
                ..lost
            }),
            None
        );
        assert_eq!(
            f.evaluate(&Situation {
                armed: false,
                ..lost
            }),
            None
        );
        let landing = Situation {
            landing: true,
            battery_remaining: 1.0,
            ..lost
        };
        assert_eq!(f.evaluate(&landing), None);
    }

    #[test]
    fn the_attitude_detector_trips_after_its_time_beyond_the_limit_and_not_in_acro() {
        let mut p = params();
        p.fd_fail_r = 60.0;
        let mut f = Failsafe::new(&p);
        let s = flying(FlightMode::Stabilized);
        let dt = 0.001;
        let steps = (ATTITUDE_FAIL_TRIGGER_S / dt) as usize;
        for _ in 0..steps - 2 {
            f.watch_attitude(s.mode, 1.2, 0.0, dt);
        }
        assert_eq!(f.evaluate(&s), None);
        for _ in 0..4 {
            f.watch_attitude(s.mode, 1.2, 0.0, dt);
        }
        assert_eq!(f.evaluate(&s).map(|d| d.reason), Some(Reason::Attitude));
        assert_eq!(f.evaluate(&s), None);
        let mut acro = Failsafe::new(&p);
        for _ in 0..2 * steps {
            acro.watch_attitude(FlightMode::Acro, 1.2, 0.0, dt);
        }
        assert_eq!(acro.evaluate(&flying(FlightMode::Acro)), None);
    }

    #[test]
    fn a_lost_position_falls_back_as_px4_and_comes_back_when_it_is_valid_again() {
        let mut f = Failsafe::new(&params());
        // POSCTL with sticks: ALTCTL, and back to POSCTL once the position is valid.
        let mut s = Situation {
            has_position: false,
            ..flying(FlightMode::PosCtl)
        };
        let d = f.evaluate(&s).unwrap();
        assert_eq!((d.reason, d.action), (Reason::NoPosition, Action::AltCtl));
        s.mode = FlightMode::AltCtl;
        assert_eq!(f.evaluate(&s), None);
        s.has_position = true;
        assert_eq!(
            f.evaluate(&s).map(|d| d.action),
            Some(Action::Resume(FlightMode::PosCtl))
        );
        assert_eq!(f.evaluate(&s), None);
        // POSCTL without sticks, and a hold, descend level (AUTO.LAND).
        for mode in [FlightMode::PosCtl, FlightMode::Auto(AutoMode::Loiter)] {
            let s = Situation {
                has_position: false,
                sticks_fresh: false,
                ..flying(mode)
            };
            assert_eq!(f.evaluate(&s).map(|d| d.action), Some(Action::Land));
        }
        // A pilot who chose another mode meanwhile keeps it.
        let regained = Situation {
            has_position: true,
            ..flying(FlightMode::Stabilized)
        };
        assert_eq!(f.evaluate(&regained), None);
    }

    #[test]
    fn without_an_attitude_estimate_the_flight_ends() {
        let mut f = Failsafe::new(&params());
        let s = Situation {
            attitude_valid: false,
            ..flying(FlightMode::Auto(AutoMode::Loiter))
        };
        let d = f.evaluate(&s).unwrap();
        assert_eq!(
            (d.reason, d.action),
            (Reason::NoAttitude, Action::Terminate)
        );
        assert_eq!(
            d.terminate_texts().0,
            "Failsafe activated: no attitude estimate, flight terminated"
        );
    }
}
