//! Setpoint generation: the controller's setpoint for each mode, from the navigator's
//! targets, the mission's guidance, the sticks and the offboard setpoints.
//!
//! Pure: reads what it is given and changes nothing (the stick modes' hold points are moved
//! by [`latch_stick_holds`], once a step, before the setpoint is made).

use super::inputs::OffboardInput;
use super::navigator::mission::Guidance;
use super::navigator::{Navigator, RtlPhase, Target};
use super::{AutoMode, FlightMode, OffboardFrame, OffboardSetpoint, Sticks};
use crate::control::{Heading, Horizontal, Setpoint, Vertical, wrap_pi};
use crate::model::PlantState;
use crate::params::ParamSet;
use nalgebra::{Vector2, Vector3};

/// Closer than this to the region of interest, horizontally, the heading is left as it is, m.
const ROI_MIN_DISTANCE_M: f64 = 1.0;
/// Stick deflection below which a stick counts as centred.
const STICK_DEADBAND: f64 = 0.05;
/// Largest yaw rate the yaw stick commands, rad/s (PX4's MPC_MAN_Y_MAX, 150 °/s).
const STICK_YAW_RATE_MAX: f64 = 2.618;
/// Largest body rate the ACRO sticks command, rad/s.
const STICK_ACRO_RATE_MAX: f64 = 3.5;

/// What a setpoint is made from.
pub(super) struct Flying<'a> {
    /// The mode flown.
    pub mode: FlightMode,
    /// The targets and the mission's guidance.
    pub nav: &'a Navigator,
    /// The vehicle's state.
    pub state: &'a PlantState,
    /// The parameters in force.
    pub params: &'a ParamSet,
    /// The GPS gives a fix.
    pub has_position: bool,
    /// The sticks as flown (centred when stale).
    pub sticks: Sticks,
    /// The last offboard setpoint, fresh or not.
    pub offboard: Option<&'a OffboardInput>,
}

impl Flying<'_> {
    /// The controller setpoint for the current mode and inputs.
    pub fn setpoint(&self) -> Setpoint {
        let t = self.nav.target;
        let hold = |t: &Target| Setpoint {
            speed_limit_mps: t.speed_mps,
            ..Setpoint::hold(t.pos_ned, t.yaw_rad)
        };
        match self.mode {
            FlightMode::Auto(AutoMode::Takeoff) => Setpoint {
                climb_limit_mps: Some(self.params.tko_speed),
                ..hold(&t)
            },
            FlightMode::Auto(AutoMode::Loiter) | FlightMode::Auto(AutoMode::Ready) => Setpoint {
                heading: Heading::Angle(self.facing_roi(t.yaw_rad)),
                ..hold(&t)
            },
            FlightMode::Auto(AutoMode::Mission) => match self.nav.guidance {
                Some(Guidance::Fly {
                    pos_ned,
                    yaw_rad,
                    speed_mps,
                }) => Setpoint {
                    speed_limit_mps: Some(speed_mps),
                    ..Setpoint::hold(pos_ned, self.facing_roi(yaw_rad))
                },
                Some(Guidance::Climb { pos_ned, yaw_rad }) => Setpoint {
                    climb_limit_mps: Some(self.params.tko_speed),
                    ..Setpoint::hold(pos_ned, yaw_rad)
                },
                Some(Guidance::Hold { pos_ned, yaw_rad }) => {
                    Setpoint::hold(pos_ned, self.facing_roi(yaw_rad))
                }
                Some(Guidance::Land { .. }) => self.land_setpoint(),
                Some(Guidance::ReturnToLaunch) | None => hold(&t),
            },
            FlightMode::Auto(AutoMode::Land) => self.land_setpoint(),
            FlightMode::Auto(AutoMode::Rtl) => match self.nav.rtl_phase {
                RtlPhase::Land => self.land_setpoint(),
                _ => hold(&t),
            },
            FlightMode::Offboard => self.offboard_to_setpoint(),
            FlightMode::PosCtl => self.posctl_setpoint(),
            FlightMode::Orbit => match &self.nav.orbit {
                Some(o) => o.setpoint(self.state, self.nav.cruise_speed(self.params)),
                None => hold(&t),
            },
            FlightMode::AltCtl => self.altctl_setpoint(),
            FlightMode::Manual | FlightMode::Stabilized | FlightMode::Acro => self.stick_setpoint(),
        }
    }

    /// The heading toward the region of interest, if one is set and the vehicle is not over
    /// it; `yaw_rad` otherwise (PX4's navigator points a multicopter at its ROI).
    fn facing_roi(&self, yaw_rad: f64) -> f64 {
        match self.nav.roi_ned {
            Some(roi) => {
                let to = roi.xy() - self.state.pos_ned.xy();
                if to.norm() > ROI_MIN_DISTANCE_M {
                    to.y.atan2(to.x)
                } else {
                    yaw_rad
                }
            }
            None => yaw_rad,
        }
    }

    fn land_setpoint(&self) -> Setpoint {
        let s = self.state;
        let alt = -s.pos_ned.z;
        // Descend at the cruise descent rate high up, at the landing speed near the ground.
        let rate = if alt > 10.0 {
            self.params.z_vel_max_dn
        } else {
            self.params.land_speed
        };
        // Without a position fix the vehicle cannot hold a point: it descends level.
        let horizontal = if self.has_position {
            Horizontal::Position {
                ne_m: self.nav.land_ne,
                vel_ff_mps: Vector2::zeros(),
            }
        } else {
            Horizontal::Attitude {
                roll_rad: 0.0,
                pitch_rad: 0.0,
            }
        };
        Setpoint {
            horizontal,
            vertical: Vertical::ClimbRate(-rate),
            heading: Heading::Angle(self.nav.target.yaw_rad),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn stick_vertical(&self, st: &Sticks) -> Vertical {
        let c = st.throttle - 0.5;
        if c.abs() > STICK_DEADBAND {
            let lim = if c > 0.0 {
                self.params.z_vel_max_up
            } else {
                self.params.z_vel_max_dn
            };
            Vertical::ClimbRate(2.0 * c * lim)
        } else {
            Vertical::Altitude {
                alt_m: -self.nav.target.pos_ned.z,
                climb_ff_mps: 0.0,
            }
        }
    }

    fn stick_heading(&self, st: &Sticks) -> Heading {
        if st.yaw.abs() > STICK_DEADBAND {
            Heading::Rate(st.yaw * STICK_YAW_RATE_MAX)
        } else {
            Heading::Angle(self.nav.target.yaw_rad)
        }
    }

    fn posctl_setpoint(&self) -> Setpoint {
        let st = self.sticks;
        let yaw = self.state.euler().2;
        let horizontal = if st.pitch.abs() > STICK_DEADBAND || st.roll.abs() > STICK_DEADBAND {
            let (s, c) = yaw.sin_cos();
            let v = self.params.xy_vel_max;
            let (fwd, right) = (st.pitch * v, st.roll * v);
            Horizontal::Velocity {
                ne_mps: Vector2::new(fwd * c - right * s, fwd * s + right * c),
                accel_ff_mps2: Vector2::zeros(),
            }
        } else {
            Horizontal::Position {
                ne_m: self.nav.target.pos_ned.xy(),
                vel_ff_mps: Vector2::zeros(),
            }
        };
        Setpoint {
            horizontal,
            vertical: self.stick_vertical(&st),
            heading: self.stick_heading(&st),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn altctl_setpoint(&self) -> Setpoint {
        let st = self.sticks;
        let lim = self.params.att_lim;
        Setpoint {
            horizontal: Horizontal::Attitude {
                roll_rad: st.roll * lim,
                pitch_rad: -st.pitch * lim,
            },
            vertical: self.stick_vertical(&st),
            heading: self.stick_heading(&st),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn stick_setpoint(&self) -> Setpoint {
        let st = self.sticks;
        let lim = self.params.att_lim;
        let collective = Vertical::Collective(st.throttle.clamp(0.0, 1.0) * self.params.thrust_max);
        let horizontal = if self.mode == FlightMode::Acro {
            Horizontal::Rates(Vector2::new(
                st.roll * STICK_ACRO_RATE_MAX,
                -st.pitch * STICK_ACRO_RATE_MAX,
            ))
        } else {
            Horizontal::Attitude {
                roll_rad: st.roll * lim,
                pitch_rad: -st.pitch * lim,
            }
        };
        Setpoint {
            horizontal,
            vertical: collective,
            heading: Heading::Rate(st.yaw * STICK_YAW_RATE_MAX),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn offboard_to_setpoint(&self) -> Setpoint {
        let Some(o) = self.offboard else {
            return Setpoint::hold(self.nav.target.pos_ned, self.nav.target.yaw_rad);
        };
        let thrust_n = |t: f64| t.clamp(0.0, 1.0) * self.params.thrust_max;
        match o.setpoint {
            OffboardSetpoint::Attitude { euler_rad, thrust } => Setpoint {
                horizontal: Horizontal::Attitude {
                    roll_rad: euler_rad.x,
                    pitch_rad: euler_rad.y,
                },
                vertical: Vertical::Collective(thrust_n(thrust)),
                heading: Heading::Angle(euler_rad.z),
                speed_limit_mps: None,
                climb_limit_mps: None,
            },
            OffboardSetpoint::Rates {
                rates_radps,
                thrust,
            } => Setpoint {
                horizontal: Horizontal::Rates(rates_radps.xy()),
                vertical: Vertical::Collective(thrust_n(thrust)),
                heading: Heading::Rate(rates_radps.z),
                speed_limit_mps: None,
                climb_limit_mps: None,
            },
            OffboardSetpoint::Local {
                frame,
                pos,
                vel,
                acc,
                yaw_rad,
                yaw_rate_radps,
            } => {
                let yaw_now = self.state.euler().2;
                let anchor = o.anchor;
                // Body-NED vectors turn with the heading; positions are offsets from the anchor.
                let turn = |v: Vector2<f64>| match frame {
                    OffboardFrame::LocalNed => v,
                    OffboardFrame::BodyNed => {
                        let (s, c) = yaw_now.sin_cos();
                        Vector2::new(v.x * c - v.y * s, v.x * s + v.y * c)
                    }
                };
                let base = match frame {
                    OffboardFrame::LocalNed => Vector3::zeros(),
                    OffboardFrame::BodyNed => anchor.pos_ned,
                };
                let xy = |a: &[Option<f64>; 3]| match (a[0], a[1]) {
                    (Some(x), Some(y)) => Some(Vector2::new(x, y)),
                    _ => None,
                };
                let vel_xy = xy(&vel).map(turn);
                let acc_xy = xy(&acc).map(turn);
                let horizontal = if let Some(p) = xy(&pos) {
                    Horizontal::Position {
                        ne_m: base.xy() + turn(p),
                        vel_ff_mps: vel_xy.unwrap_or_else(Vector2::zeros),
                    }
                } else if let Some(v) = vel_xy {
                    Horizontal::Velocity {
                        ne_mps: v,
                        accel_ff_mps2: acc_xy.unwrap_or_else(Vector2::zeros),
                    }
                } else if let Some(a) = acc_xy {
                    Horizontal::Acceleration(a)
                } else {
                    Horizontal::Position {
                        ne_m: anchor.pos_ned.xy(),
                        vel_ff_mps: Vector2::zeros(),
                    }
                };
                let vertical = if let Some(z) = pos[2] {
                    Vertical::Altitude {
                        alt_m: -(base.z + z),
                        climb_ff_mps: -vel[2].unwrap_or(0.0),
                    }
                } else if let Some(vz) = vel[2] {
                    Vertical::ClimbRate(-vz)
                } else if let Some(az) = acc[2] {
                    Vertical::Acceleration(-az)
                } else {
                    Vertical::Altitude {
                        alt_m: -anchor.pos_ned.z,
                        climb_ff_mps: 0.0,
                    }
                };
                let heading = match (yaw_rad, yaw_rate_radps) {
                    (Some(y), _) => Heading::Angle(wrap_pi(y)),
                    (None, Some(r)) => Heading::Rate(r),
                    (None, None) => Heading::Angle(anchor.yaw_rad),
                };
                Setpoint {
                    horizontal,
                    vertical,
                    heading,
                    speed_limit_mps: None,
                    climb_limit_mps: None,
                }
            }
        }
    }
}

/// In POSCTL and ALTCTL a deflected stick moves the hold point with the vehicle.
pub(super) fn latch_stick_holds(target: &mut Target, mode: FlightMode, st: &Sticks, here: Target) {
    let horizontal_moving = mode == FlightMode::AltCtl
        || st.pitch.abs() > STICK_DEADBAND
        || st.roll.abs() > STICK_DEADBAND;
    if horizontal_moving {
        target.pos_ned.x = here.pos_ned.x;
        target.pos_ned.y = here.pos_ned.y;
    }
    if (st.throttle - 0.5).abs() > STICK_DEADBAND {
        target.pos_ned.z = here.pos_ned.z;
    }
    if st.yaw.abs() > STICK_DEADBAND {
        target.yaw_rad = here.yaw_rad;
    }
}

#[cfg(test)]
mod tests;
