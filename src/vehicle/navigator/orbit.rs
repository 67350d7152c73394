//! The orbit (PX4's Orbit mode, MAV_CMD_DO_ORBIT): a circle of a radius about a centre at
//! an altitude, flown at a tangential speed, clockwise for a positive speed seen from above.
//!
//! Pure geometry and setpoints; depends on the controller's setpoint vocabulary and the
//! parameters only. The MAVLink layer decodes the command into an [`OrbitRequest`].

use crate::control::{Heading, Horizontal, Setpoint, Vertical, wrap_pi};
use crate::model::PlantState;
use crate::params::ParamSet;
use crate::vehicle::Sticks;
use nalgebra::{Vector2, Vector3};

/// The smallest orbit radius, m (PX4's FlightTaskOrbit).
pub const RADIUS_MIN_M: f64 = 1.0;
/// The speed of an orbit entered without one, m/s (PX4's).
const DEFAULT_SPEED_MPS: f64 = 1.0;
/// Within this distance of the circle the approach ends and the circling begins, m.
const ON_CIRCLE_M: f64 = 0.5;
/// Stick deflection below which a stick changes nothing.
const STICK_DEADBAND: f64 = 0.05;

/// Where the vehicle's front points while it orbits (ORBIT_YAW_BEHAVIOUR).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrbitYaw {
    /// The front points at the centre (the default).
    FrontToCenter,
    /// The heading the vehicle had when the orbit was commanded.
    InitialHeading,
    /// No yaw control: the heading is left as it drifts (held where it is).
    Uncontrolled,
    /// The front follows the flight path, tangent to the circle.
    FrontTangent,
    /// The yaw stick turns the vehicle (without sticks the heading is held).
    RcControlled,
}

impl OrbitYaw {
    /// The behaviour numbered `v` by ORBIT_YAW_BEHAVIOUR; 5 (UNCHANGED) and others are None.
    pub fn from_number(v: u8) -> Option<OrbitYaw> {
        Some(match v {
            0 => OrbitYaw::FrontToCenter,
            1 => OrbitYaw::InitialHeading,
            2 => OrbitYaw::Uncontrolled,
            3 => OrbitYaw::FrontTangent,
            4 => OrbitYaw::RcControlled,
            _ => return None,
        })
    }

    /// Its ORBIT_YAW_BEHAVIOUR number.
    pub fn number(self) -> u8 {
        match self {
            OrbitYaw::FrontToCenter => 0,
            OrbitYaw::InitialHeading => 1,
            OrbitYaw::Uncontrolled => 2,
            OrbitYaw::FrontTangent => 3,
            OrbitYaw::RcControlled => 4,
        }
    }
}

/// What a DO_ORBIT asks; each None keeps the current orbit's value (or the default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OrbitRequest {
    /// Radius, m: positive clockwise, negative counter-clockwise.
    pub radius_m: Option<f64>,
    /// Tangential speed, m/s (its sign is ignored: the radius's sign gives the direction).
    pub speed_mps: Option<f64>,
    /// Yaw behaviour.
    pub yaw: Option<OrbitYaw>,
    /// Centre, north/east in the local frame, m.
    pub center_ne: Option<Vector2<f64>>,
    /// Altitude as local down, m.
    pub down_m: Option<f64>,
}

/// An orbit being flown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// Centre, north/east, m.
    pub center_ne: Vector2<f64>,
    /// Radius, m (≥ [`RADIUS_MIN_M`]).
    pub radius_m: f64,
    /// Tangential speed, m/s: positive clockwise seen from above.
    pub velocity_mps: f64,
    /// Altitude as local down, m.
    pub down_m: f64,
    /// Yaw behaviour.
    pub yaw: OrbitYaw,
    /// The heading when the orbit was commanded, rad.
    pub initial_yaw_rad: f64,
    /// Still flying to the circle (straight, at the cruise speed).
    pub approaching: bool,
}

impl Orbit {
    /// The orbit `req` asks for, from where the vehicle is (`pos_ned`, heading `yaw_rad`)
    /// and the orbit flown now, if
    /// any: what the request leaves unset keeps the current orbit's value, or takes the
    /// default (centre and altitude here, PX4's 1 m/s clockwise, MC_ORBIT_YAW_MOD). As PX4,
    /// the radius is clamped to [1 m, MC_ORBIT_RAD_MAX] and the speed to MPC_XY_VEL_MAX and
    /// to what MPC_ACC_HOR allows on that radius (v² ≤ a·r).
    pub fn new(
        req: &OrbitRequest,
        now: Option<&Orbit>,
        pos_ned: Vector3<f64>,
        yaw_rad: f64,
        p: &ParamSet,
    ) -> Orbit {
        let clockwise = match req.radius_m {
            Some(r) => r > 0.0,
            None => now.is_none_or(|o| o.velocity_mps >= 0.0),
        };
        let radius = req
            .radius_m
            .map(f64::abs)
            .or(now.map(|o| o.radius_m))
            .unwrap_or(RADIUS_MIN_M)
            .clamp(RADIUS_MIN_M, p.orbit_rad_max.max(RADIUS_MIN_M));
        let speed = req
            .speed_mps
            .map(f64::abs)
            .or(now.map(|o| o.velocity_mps.abs()))
            .unwrap_or(DEFAULT_SPEED_MPS)
            .min(p.xy_vel_max)
            .min((p.acc_hor * radius).sqrt());
        let yaw = req
            .yaw
            .or(now.map(|o| o.yaw))
            .or(OrbitYaw::from_number(p.orbit_yaw_mod as u8))
            .unwrap_or(OrbitYaw::FrontToCenter);
        Orbit {
            center_ne: req
                .center_ne
                .or(now.map(|o| o.center_ne))
                .unwrap_or(pos_ned.xy()),
            radius_m: radius,
            velocity_mps: if clockwise { speed } else { -speed },
            down_m: req.down_m.or(now.map(|o| o.down_m)).unwrap_or(pos_ned.z),
            yaw,
            initial_yaw_rad: yaw_rad,
            approaching: true,
        }
    }

    /// The signed radius ORBIT_EXECUTION_STATUS reports: positive clockwise.
    pub fn signed_radius_m(&self) -> f64 {
        if self.velocity_mps >= 0.0 {
            self.radius_m
        } else {
            -self.radius_m
        }
    }

    /// The centre with the orbit's altitude, NED, m.
    pub fn center_ned(&self) -> Vector3<f64> {
        Vector3::new(self.center_ne.x, self.center_ne.y, self.down_m)
    }

    /// The outward unit vector from the centre to `pos` (north when at the centre) and the
    /// distance.
    fn outward(&self, pos: &Vector3<f64>) -> (Vector2<f64>, f64) {
        let d = pos.xy() - self.center_ne;
        let n = d.norm();
        if n < 1e-6 {
            (Vector2::new(1.0, 0.0), 0.0)
        } else {
            (d / n, n)
        }
    }

    /// The sticks steer the orbit as PX4's do. Forward on the pitch stick shrinks the radius
    /// (up to MC_ORBIT_RAD_MAX / 8 per second), back widens it. Right on the roll stick slows
    /// the clockwise speed (up to MPC_XY_VEL_MAX / 4 per second², through zero into the other
    /// sense), left speeds it up. The throttle climbs or descends at up to
    /// MPC_Z_VEL_MAX_UP / DN. Centred sticks change nothing.
    pub fn steer(&mut self, st: &Sticks, dt_s: f64, p: &ParamSet) {
        let dead = |v: f64| if v.abs() > STICK_DEADBAND { v } else { 0.0 };
        let (pitch, roll, climb) = (dead(st.pitch), dead(st.roll), dead(st.throttle - 0.5) * 2.0);
        let rad_max = p.orbit_rad_max.max(RADIUS_MIN_M);
        if pitch != 0.0 {
            self.radius_m =
                (self.radius_m - pitch * dt_s * rad_max / 8.0).clamp(RADIUS_MIN_M, rad_max);
        }
        if roll != 0.0 {
            self.velocity_mps -= roll * dt_s * p.xy_vel_max / 4.0;
        }
        let most = p.xy_vel_max.min((p.acc_hor * self.radius_m).sqrt());
        self.velocity_mps = self.velocity_mps.clamp(-most, most);
        if climb != 0.0 {
            let rate = if climb > 0.0 {
                climb * p.z_vel_max_up
            } else {
                climb * p.z_vel_max_dn
            };
            self.down_m -= rate * dt_s;
        }
    }

    /// Moves the orbit on: the approach ends once the vehicle is on the circle.
    pub fn update(&mut self, s: &PlantState) {
        let (_, dist) = self.outward(&s.pos_ned);
        if self.approaching && (dist - self.radius_m).abs() < ON_CIRCLE_M {
            self.approaching = false;
        }
    }

    /// The controller setpoint: straight to the nearest point of the circle at `cruise_mps`
    /// while approaching, then the tangential velocity with a radial correction and the
    /// centripetal acceleration as feed-forward (PX4's circle setpoints).
    pub fn setpoint(&self, s: &PlantState, cruise_mps: f64) -> Setpoint {
        let (out, dist) = self.outward(&s.pos_ned);
        let vertical = Vertical::Altitude {
            alt_m: -self.down_m,
            climb_ff_mps: 0.0,
        };
        if self.approaching {
            let nearest = self.center_ne + out * self.radius_m;
            let to = nearest - s.pos_ned.xy();
            let yaw = if to.norm() > ON_CIRCLE_M {
                to.y.atan2(to.x)
            } else {
                s.euler().2
            };
            return Setpoint {
                horizontal: Horizontal::Position {
                    ne_m: nearest,
                    vel_ff_mps: Vector2::zeros(),
                },
                vertical,
                heading: Heading::Angle(yaw),
                speed_limit_mps: Some(cruise_mps),
                climb_limit_mps: None,
            };
        }
        let v = self.velocity_mps;
        // Clockwise seen from above in NED (north x, east y): from north, go east.
        let tangent = Vector2::new(-out.y, out.x);
        let velocity = tangent * v + out * (self.radius_m - dist);
        let accel = -out * (v * v / self.radius_m);
        let heading = match self.yaw {
            OrbitYaw::FrontToCenter => Heading::Angle((-out.y).atan2(-out.x)),
            OrbitYaw::InitialHeading => Heading::Angle(self.initial_yaw_rad),
            OrbitYaw::FrontTangent => {
                let dir = tangent * v.signum();
                Heading::Angle(wrap_pi(dir.y.atan2(dir.x)))
            }
            OrbitYaw::Uncontrolled | OrbitYaw::RcControlled => Heading::Rate(0.0),
        };
        Setpoint {
            horizontal: Horizontal::Velocity {
                ne_mps: velocity,
                accel_ff_mps2: accel,
            },
            vertical,
            heading,
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state_at(n: f64, e: f64, d: f64) -> PlantState {
        let resting = *crate::flight::FlightLoop::new(&ParamSet::default()).state();
        PlantState {
            pos_ned: Vector3::new(n, e, d),
            ..resting
        }
    }

    #[test]
    fn a_request_fills_from_the_current_orbit_then_the_defaults_and_is_clamped_as_px4() {
        let p = ParamSet::default();
        let s = state_at(3.0, 4.0, -10.0);
        let o = Orbit::new(&OrbitRequest::default(), None, s.pos_ned, 0.0, &p);
        assert_eq!(o.center_ne, Vector2::new(3.0, 4.0));
        assert_eq!((o.radius_m, o.velocity_mps, o.down_m), (1.0, 1.0, -10.0));
        assert_eq!(o.yaw, OrbitYaw::FrontToCenter);
        let ccw = OrbitRequest {
            radius_m: Some(-20.0),
            speed_mps: Some(-3.0),
            ..OrbitRequest::default()
        };
        let o2 = Orbit::new(&ccw, Some(&o), s.pos_ned, 0.0, &p);
        assert_eq!((o2.radius_m, o2.velocity_mps), (20.0, -3.0));
        assert_eq!(o2.signed_radius_m(), -20.0);
        // Only a new speed: the direction and radius are kept.
        let faster = OrbitRequest {
            speed_mps: Some(4.0),
            ..OrbitRequest::default()
        };
        assert_eq!(
            Orbit::new(&faster, Some(&o2), s.pos_ned, 0.0, &p).velocity_mps,
            -4.0
        );
        // 10 m/s on 2 m would need 50 m/s²: the speed gives way to MPC_ACC_HOR.
        let tight = OrbitRequest {
            radius_m: Some(2.0),
            speed_mps: Some(10.0),
            ..OrbitRequest::default()
        };
        let o3 = Orbit::new(&tight, None, s.pos_ned, 0.0, &p);
        assert!((o3.velocity_mps - (p.acc_hor * 2.0).sqrt()).abs() < 1e-12);
        let huge = OrbitRequest {
            radius_m: Some(1e7),
            ..OrbitRequest::default()
        };
        assert_eq!(
            Orbit::new(&huge, None, s.pos_ned, 0.0, &p).radius_m,
            p.orbit_rad_max
        );
        let zero = OrbitRequest {
            radius_m: Some(0.0),
            ..OrbitRequest::default()
        };
        let oz = Orbit::new(&zero, None, s.pos_ned, 0.0, &p);
        assert_eq!(oz.radius_m, RADIUS_MIN_M);
        assert!(
            oz.velocity_mps < 0.0,
            "0 is not positive: counter-clockwise"
        );
    }

    #[test]
    fn on_the_circle_the_setpoint_turns_clockwise_for_a_positive_speed_facing_the_centre() {
        let p = ParamSet::default();
        let req = OrbitRequest {
            radius_m: Some(10.0),
            speed_mps: Some(2.0),
            center_ne: Some(Vector2::zeros()),
            down_m: Some(-20.0),
            ..OrbitRequest::default()
        };
        // North of the centre, on the circle.
        let s = state_at(10.0, 0.0, -20.0);
        let mut o = Orbit::new(&req, None, s.pos_ned, 0.0, &p);
        o.update(&s);
        assert!(!o.approaching);
        let sp = o.setpoint(&s, 8.0);
        let Horizontal::Velocity {
            ne_mps,
            accel_ff_mps2,
        } = sp.horizontal
        else {
            panic!("circling flies a velocity: {sp:?}");
        };
        assert!((ne_mps - Vector2::new(0.0, 2.0)).norm() < 1e-12, "east");
        assert!((accel_ff_mps2 - Vector2::new(-0.4, 0.0)).norm() < 1e-12);
        let Heading::Angle(yaw) = sp.heading else {
            panic!("{sp:?}");
        };
        assert!(
            (yaw.abs() - std::f64::consts::PI).abs() < 1e-12,
            "facing south"
        );
        // Tangent yaw: the direction of flight, east.
        o.yaw = OrbitYaw::FrontTangent;
        let Heading::Angle(yaw) = o.setpoint(&s, 8.0).heading else {
            panic!();
        };
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Outside the circle the radial term pulls inward.
        let out = state_at(12.0, 0.0, -20.0);
        let Horizontal::Velocity { ne_mps, .. } = o.setpoint(&out, 8.0).horizontal else {
            panic!();
        };
        assert!(ne_mps.x < 0.0);
    }

    #[test]
    fn the_sticks_steer_radius_speed_and_altitude_as_px4s_and_centred_change_nothing() {
        let p = ParamSet::default();
        let req = OrbitRequest {
            radius_m: Some(20.0),
            speed_mps: Some(2.0),
            ..OrbitRequest::default()
        };
        let mut o = Orbit::new(&req, None, Vector3::new(0.0, 0.0, -10.0), 0.0, &p);
        let centred = Sticks {
            pitch: 0.0,
            roll: 0.0,
            throttle: 0.5,
            yaw: 0.0,
        };
        let before = o;
        o.steer(&centred, 1.0, &p);
        assert_eq!(o, before);
        // Forward: 1/8 of MC_ORBIT_RAD_MAX per second, here 0.01 s of half a stick.
        o.steer(
            &Sticks {
                pitch: 0.5,
                ..centred
            },
            0.01,
            &p,
        );
        assert!((o.radius_m - (20.0 - 0.5 * 0.01 * p.orbit_rad_max / 8.0)).abs() < 1e-9);
        // Right roll slows the clockwise orbit, through zero into counter-clockwise.
        for _ in 0..200 {
            o.steer(
                &Sticks {
                    roll: 1.0,
                    ..centred
                },
                0.01,
                &p,
            );
        }
        assert!(o.velocity_mps < 0.0, "{}", o.velocity_mps);
        assert!(o.velocity_mps >= -(p.acc_hor * o.radius_m).sqrt());
        // Full throttle climbs at MPC_Z_VEL_MAX_UP.
        let down = o.down_m;
        o.steer(
            &Sticks {
                throttle: 1.0,
                ..centred
            },
            0.5,
            &p,
        );
        assert!((o.down_m - (down - 0.5 * p.z_vel_max_up)).abs() < 1e-9);
    }

    #[test]
    fn the_approach_flies_straight_to_the_nearest_point_of_the_circle() {
        let p = ParamSet::default();
        let req = OrbitRequest {
            radius_m: Some(10.0),
            center_ne: Some(Vector2::new(0.0, 30.0)),
            ..OrbitRequest::default()
        };
        let s = state_at(0.0, 0.0, -5.0);
        let mut o = Orbit::new(&req, None, s.pos_ned, 0.0, &p);
        o.update(&s);
        assert!(o.approaching);
        let sp = o.setpoint(&s, 8.0);
        assert_eq!(
            sp.horizontal,
            Horizontal::Position {
                ne_m: Vector2::new(0.0, 20.0),
                vel_ff_mps: Vector2::zeros(),
            }
        );
        assert_eq!(sp.speed_limit_mps, Some(8.0));
        assert_eq!(sp.heading, Heading::Angle(std::f64::consts::FRAC_PI_2));
    }
}
