//! The flight controller: the paper's cascaded PID (section 5, table 5) as pure control laws.
//!
//! Position → attitude → motor thrusts through the FRD mixer, plus the plate PIDs and plate
//! assist. Uses [`crate::model`]'s types, and reads its gains from a [`crate::params::ParamSet`]
//! once ([`config`]); knows no clock (dt is an argument), no parameter store and no MAVLink: the autopilot
//! hands it a [`Setpoint`] and the measured state each step.
//!
//! Depends on: params, model.

mod config;
mod mixer;
mod pid;
mod plates;

pub use config::{ControllerConfig, PositionProfile};
pub use mixer::mix;
pub use pid::{Gains, Pid};
pub use plates::{PlateMode, PlateSetpoint};

use crate::model::{EulerAngles, PlantState};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use std::f64::consts::PI;

/// Fastest yaw rate a setpoint may ask for, rad/s: the limit the autopilot puts on the body
/// rates of a rate setpoint. A faster one is refused, like other out-of-range values, by
/// the MAVLink setpoints and by scenario files alike: a finite but absurd rate (1e30)
/// winds the yaw loop's target round and round and its derivative term saturates the
/// mixer, taking roll, pitch and collective thrust authority (and the position and
/// altitude hold) with it.
pub const YAW_RATE_LIMIT_RADPS: f64 = 50.0;

/// What the horizontal channel is asked to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Horizontal {
    /// Hold or go to a position (north, east, m), with an optional velocity feed-forward, m/s.
    Position {
        /// Target north/east, m.
        ne_m: Vector2<f64>,
        /// Velocity feed-forward north/east, m/s.
        vel_ff_mps: Vector2<f64>,
    },
    /// Fly a horizontal velocity (north, east, m/s) with an acceleration feed-forward.
    Velocity {
        /// Target velocity north/east, m/s.
        ne_mps: Vector2<f64>,
        /// Acceleration feed-forward north/east, m/s².
        accel_ff_mps2: Vector2<f64>,
    },
    /// Fly a horizontal acceleration (north, east, m/s²).
    Acceleration(Vector2<f64>),
    /// Hold a roll and pitch angle directly, rad.
    Attitude {
        /// Roll setpoint, rad.
        roll_rad: f64,
        /// Pitch setpoint, rad.
        pitch_rad: f64,
    },
    /// Fly body rates (roll, pitch), rad/s; the attitude target integrates them.
    Rates(Vector2<f64>),
}

/// What the vertical channel is asked to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Vertical {
    /// Hold an altitude above home (h = −d), m, with a climb-rate feed-forward, m/s.
    Altitude {
        /// Target altitude, m (positive up).
        alt_m: f64,
        /// Climb-rate feed-forward, m/s (positive up).
        climb_ff_mps: f64,
    },
    /// Fly a climb rate, m/s (positive up).
    ClimbRate(f64),
    /// Fly a vertical acceleration, m/s² (positive up), tilt-compensated.
    Acceleration(f64),
    /// Command the per-motor collective thrust directly, N (no tilt compensation).
    Collective(f64),
}

/// What the heading channel is asked to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Heading {
    /// Hold a yaw angle, rad (positive clockwise seen from above).
    Angle(f64),
    /// Turn at a yaw rate, rad/s.
    Rate(f64),
}

/// A complete setpoint for one controller step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Horizontal channel.
    pub horizontal: Horizontal,
    /// Vertical channel.
    pub vertical: Vertical,
    /// Heading channel.
    pub heading: Heading,
    /// Horizontal speed limit for the speed-limited profile, m/s (None = MPC_XY_VEL_MAX).
    pub speed_limit_mps: Option<f64>,
    /// Climb-rate limit for the speed-limited profile, m/s (None = MPC_Z_VEL_MAX_UP).
    pub climb_limit_mps: Option<f64>,
}

impl Setpoint {
    /// Hold `pos_ned` (altitude −d) with heading `yaw_rad`.
    pub fn hold(pos_ned: Vector3<f64>, yaw_rad: f64) -> Setpoint {
        Setpoint {
            horizontal: Horizontal::Position {
                ne_m: pos_ned.xy(),
                vel_ff_mps: Vector2::zeros(),
            },
            vertical: Vertical::Altitude {
                alt_m: -pos_ned.z,
                climb_ff_mps: 0.0,
            },
            heading: Heading::Angle(yaw_rad),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }
}

/// The measured state the controller reads (here: the plant's truth).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Position NED, m.
    pub pos_ned: Vector3<f64>,
    /// Velocity NED, m/s.
    pub vel_ned: Vector3<f64>,
    /// Roll, pitch, yaw, rad.
    pub euler_rad: Vector3<f64>,
    /// sin ψ and cos ψ of the yaw in `euler_rad` (for the position loop's rotation into the
    /// heading frame), taken from the attitude without trigonometry.
    pub yaw_sin_cos: (f64, f64),
    /// cos(roll)·cos(pitch): the vertical component of the body z axis (for the hover
    /// feed-forward), taken from the attitude without trigonometry.
    pub tilt_cos: f64,
    /// Body rates FRD, rad/s.
    pub omega_frd: Vector3<f64>,
    /// Plate positions, m.
    pub plate_pos_m: Vector2<f64>,
    /// Plate velocities, m/s.
    pub plate_vel_mps: Vector2<f64>,
}

impl Measured {
    /// The measurement of a vehicle at `pos_ned`/`vel_ned` with `attitude`, body rates and plates.
    #[inline]
    pub fn new(
        pos_ned: Vector3<f64>,
        vel_ned: Vector3<f64>,
        attitude: &UnitQuaternion<f64>,
        omega_frd: Vector3<f64>,
        plate_pos_m: Vector2<f64>,
        plate_vel_mps: Vector2<f64>,
    ) -> Measured {
        Measured::with_angles(
            pos_ned,
            vel_ned,
            &EulerAngles::of(attitude),
            omega_frd,
            plate_pos_m,
            plate_vel_mps,
        )
    }

    /// The same, with the attitude's angles already taken.
    #[inline]
    fn with_angles(
        pos_ned: Vector3<f64>,
        vel_ned: Vector3<f64>,
        angles: &EulerAngles,
        omega_frd: Vector3<f64>,
        plate_pos_m: Vector2<f64>,
        plate_vel_mps: Vector2<f64>,
    ) -> Measured {
        Measured {
            pos_ned,
            vel_ned,
            euler_rad: angles.rad,
            yaw_sin_cos: angles.yaw_sin_cos,
            tilt_cos: angles.tilt_cos,
            omega_frd,
            plate_pos_m,
            plate_vel_mps,
        }
    }
}

impl From<&PlantState> for Measured {
    fn from(s: &PlantState) -> Measured {
        Measured::with_angles(
            s.pos_ned,
            s.vel_ned,
            &s.angles,
            s.omega_frd,
            s.plate_pos_m,
            s.plate_vel_mps,
        )
    }
}

/// What the controller commands, with the intermediate setpoints for logging.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput {
    /// Thrust commands of motors 1..4, N, within the motor range.
    pub thrust_cmd_n: [f64; 4],
    /// Plate actuator forces, N.
    pub plate_force_n: [f64; 2],
    /// Attitude setpoint the inner loop flew: roll, pitch, yaw, rad.
    pub attitude_sp_rad: [f64; 3],
    /// Plate setpoints the plate PIDs flew, m.
    pub plate_sp_m: [f64; 2],
    /// Per-motor collective thrust U1, N.
    pub collective_n: f64,
}

/// Wraps an angle to (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI { w + 2.0 * PI } else { w }
}

/// The cascaded controller and its integrators.
#[derive(Clone, Debug)]
pub struct Controller {
    cfg: ControllerConfig,
    alt: Pid,
    roll: Pid,
    pitch: Pid,
    yaw: Pid,
    north: Pid,
    east: Pid,
    plates: [Pid; 2],
    /// Attitude target (roll, pitch, yaw) integrated from rate setpoints.
    rate_target: Option<Vector3<f64>>,
}

impl Controller {
    /// A controller at rest with `cfg`.
    pub fn new(cfg: ControllerConfig) -> Controller {
        let lim = cfg.integral_limit;
        Controller {
            alt: Pid::new(cfg.alt, lim),
            roll: Pid::new(cfg.roll, lim),
            pitch: Pid::new(cfg.pitch, lim),
            yaw: Pid::new(cfg.yaw, lim),
            north: Pid::new(cfg.xy, lim),
            east: Pid::new(cfg.xy, lim),
            plates: [Pid::new(cfg.plate, lim), Pid::new(cfg.plate, lim)],
            rate_target: None,
            cfg,
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// Takes new gains and limits (parameter changes in flight), keeping the integrators.
    pub fn reconfigure(&mut self, cfg: ControllerConfig) {
        let lim = cfg.integral_limit;
        for (pid, g) in [
            (&mut self.alt, cfg.alt),
            (&mut self.roll, cfg.roll),
            (&mut self.pitch, cfg.pitch),
            (&mut self.yaw, cfg.yaw),
            (&mut self.north, cfg.xy),
            (&mut self.east, cfg.xy),
        ]
        .into_iter()
        .chain(self.plates.iter_mut().map(|p| (p, cfg.plate)))
        {
            pid.configure(g, lim);
        }
        self.cfg = cfg;
    }

    /// Forgets every integral and rate target (on the ground, at arming, on a mode change
    /// between incompatible setpoint kinds).
    pub fn reset(&mut self) {
        for pid in [
            &mut self.alt,
            &mut self.roll,
            &mut self.pitch,
            &mut self.yaw,
            &mut self.north,
            &mut self.east,
        ] {
            pid.reset();
        }
        self.rate_target = None;
    }

    /// Forgets the plate PIDs' integrals (the flight loop's are [`Controller::reset`]'s).
    pub fn reset_plates(&mut self) {
        for pid in &mut self.plates {
            pid.reset();
        }
    }

    /// One controller step: setpoint and measurement in, motor and plate commands out.
    pub fn update(
        &mut self,
        sp: &Setpoint,
        plate_sp: &PlateSetpoint,
        m: &Measured,
        dt_s: f64,
    ) -> ControlOutput {
        let [roll, pitch, yaw] = [m.euler_rad.x, m.euler_rad.y, m.euler_rad.z];
        let lim = self.cfg.att_limit_rad;

        // Outer loop: horizontal → roll/pitch setpoints; the rate target only lives in Rates.
        let mut rate_sp = Vector3::zeros();
        let (roll_sp, pitch_sp) = match sp.horizontal {
            Horizontal::Rates(rates) => {
                let target = self
                    .rate_target
                    .get_or_insert(Vector3::new(roll, pitch, yaw));
                target.x = (target.x + rates.x * dt_s).clamp(-lim, lim);
                target.y = (target.y + rates.y * dt_s).clamp(-lim, lim);
                rate_sp.x = rates.x;
                rate_sp.y = rates.y;
                (target.x, target.y)
            }
            Horizontal::Attitude {
                roll_rad,
                pitch_rad,
            } => {
                self.rate_target = None;
                (roll_rad.clamp(-lim, lim), pitch_rad.clamp(-lim, lim))
            }
            other => {
                self.rate_target = None;
                let accel = self.horizontal_accel(&other, sp.speed_limit_mps, m, dt_s);
                self.tilt_for(accel, m.yaw_sin_cos)
            }
        };

        // Heading.
        let yaw_sp = match sp.heading {
            // In (−π, π], as the measured yaw is, whatever turn the target was given in.
            Heading::Angle(a) => wrap_pi(a),
            Heading::Rate(r) => {
                rate_sp.z = r;
                let target = self
                    .rate_target
                    .get_or_insert(Vector3::new(roll, pitch, yaw));
                target.z = wrap_pi(target.z + r * dt_s);
                target.z
            }
        };

        // Vertical: per-motor collective thrust U1.
        let collective = self.collective(sp, m, dt_s);

        // Attitude loop (D on the measured body rates).
        let u2 = self
            .roll
            .update(roll_sp - roll, rate_sp.x - m.omega_frd.x, dt_s);
        let u3 = self
            .pitch
            .update(pitch_sp - pitch, rate_sp.y - m.omega_frd.y, dt_s);
        let u4 = self
            .yaw
            .update(wrap_pi(yaw_sp - yaw), rate_sp.z - m.omega_frd.z, dt_s);

        let thrust_cmd_n = mix(
            collective,
            u2,
            u3,
            u4,
            self.cfg.thrust_min_n,
            self.cfg.thrust_max_n,
        );

        // Plates.
        let plate_sp_m = plates::targets(plate_sp, roll, pitch, &self.cfg);
        let mut plate_force_n = [0.0; 2];
        for k in 0..2 {
            // The actuators saturate, as the motors do.
            let limit = self.cfg.plate_force_max_n[k];
            plate_force_n[k] = self.plates[k]
                .update(plate_sp_m[k] - m.plate_pos_m[k], -m.plate_vel_mps[k], dt_s)
                .clamp(-limit, limit);
        }

        ControlOutput {
            thrust_cmd_n,
            plate_force_n,
            attitude_sp_rad: [roll_sp, pitch_sp, yaw_sp],
            plate_sp_m,
            collective_n: collective,
        }
    }

    /// Desired horizontal acceleration (north, east), m/s², for the position-type channels.
    fn horizontal_accel(
        &mut self,
        h: &Horizontal,
        speed_limit: Option<f64>,
        m: &Measured,
        dt_s: f64,
    ) -> Vector2<f64> {
        let vel = m.vel_ned.xy();
        let g = self.cfg.xy;
        match *h {
            Horizontal::Position { ne_m, vel_ff_mps } => {
                let err = ne_m - m.pos_ned.xy();
                let v_max = speed_limit
                    .unwrap_or(self.cfg.xy_vel_max_mps)
                    .min(self.cfg.xy_vel_max_mps);
                match self.cfg.profile {
                    // a = Kp·e + Ki·∫e + Kd·(v_ff − v): the paper's law, unchanged.
                    PositionProfile::Paper => Vector2::new(
                        self.north.update(err.x, vel_ff_mps.x - vel.x, dt_s),
                        self.east.update(err.y, vel_ff_mps.y - vel.y, dt_s),
                    ),
                    // The same law written as a = Kd·(v_d − v) + Ki·∫e with v_d = (Kp/Kd)·e,
                    // and v_d limited to the speed limit: identical for small errors, and long
                    // moves cruise at the limit instead of winding up speed they cannot shed.
                    PositionProfile::SpeedLimited => {
                        let wanted = if g.d > 0.0 {
                            err * (g.p / g.d) + vel_ff_mps
                        } else {
                            vel_ff_mps
                        };
                        let v_d = limit_norm(wanted, v_max);
                        // Integrate only while the speed limit is not in force, so a long
                        // cruise winds up no integral to overshoot with.
                        if wanted.norm() <= v_max {
                            self.north.integrate(err.x, dt_s);
                            self.east.integrate(err.y, dt_s);
                        }
                        let kd = if g.d > 0.0 { g.d } else { g.p };
                        Vector2::new(
                            kd * (v_d.x - vel.x) + self.north.integral_term(),
                            kd * (v_d.y - vel.y) + self.east.integral_term(),
                        )
                    }
                }
            }
            Horizontal::Velocity {
                ne_mps,
                accel_ff_mps2,
            } => {
                let v_d = limit_norm(ne_mps, self.cfg.xy_vel_max_mps);
                let kd = if g.d > 0.0 { g.d } else { g.p };
                // Without drag a steady velocity needs no acceleration: P on the velocity
                // error (the position law's D gain) is enough.
                (v_d - vel) * kd + accel_ff_mps2
            }
            Horizontal::Acceleration(a) => a,
            Horizontal::Attitude { .. } | Horizontal::Rates(_) => Vector2::zeros(),
        }
    }

    /// Small-angle inverse of the thrust tilt: the roll and pitch that give `accel` (NED).
    /// `yaw_sin_cos` is the sine and cosine of the heading.
    fn tilt_for(&self, accel: Vector2<f64>, yaw_sin_cos: (f64, f64)) -> (f64, f64) {
        let (s, c) = yaw_sin_cos;
        // 1/g does not wait for the acceleration, so no division is left on the way from
        // the measurement to the motors.
        let inv_g = 1.0 / self.cfg.gravity_mps2;
        let lim = self.cfg.att_limit_rad;
        let pitch = -(accel.x * c + accel.y * s) * inv_g;
        let roll = (-accel.x * s + accel.y * c) * inv_g;
        (roll.clamp(-lim, lim), pitch.clamp(-lim, lim))
    }

    /// U1 = m·g / (4·cosφ·cosθ) + the altitude channel's correction, N per motor.
    fn collective(&mut self, sp: &Setpoint, m: &Measured, dt_s: f64) -> f64 {
        let hover = self.cfg.mass_kg * self.cfg.gravity_mps2 / 4.0;
        let tilt = m.tilt_cos.max(0.5);
        let feed = hover / tilt;
        let alt = -m.pos_ned.z;
        let climb = -m.vel_ned.z;
        let g = self.cfg.alt;
        let up = sp.climb_limit_mps.map_or(self.cfg.z_vel_max_up_mps, |l| {
            l.min(self.cfg.z_vel_max_up_mps)
        });
        let down = self.cfg.z_vel_max_dn_mps;
        match sp.vertical {
            Vertical::Collective(n) => n,
            Vertical::Acceleration(up) => feed * (1.0 + up / self.cfg.gravity_mps2),
            Vertical::Altitude {
                alt_m,
                climb_ff_mps,
            } => {
                let err = alt_m - alt;
                match self.cfg.profile {
                    PositionProfile::Paper => {
                        feed + self.alt.update(err, climb_ff_mps - climb, dt_s)
                    }
                    PositionProfile::SpeedLimited => {
                        let wanted = if g.d > 0.0 {
                            err * g.p / g.d + climb_ff_mps
                        } else {
                            climb_ff_mps
                        };
                        let v_d = wanted.clamp(-down, up);
                        if v_d == wanted {
                            self.alt.integrate(err, dt_s);
                        }
                        let kd = if g.d > 0.0 { g.d } else { g.p };
                        feed + kd * (v_d - climb) + self.alt.integral_term()
                    }
                }
            }
            Vertical::ClimbRate(rate) => {
                let v_d = rate.clamp(-down, up);
                let kd = if g.d > 0.0 { g.d } else { g.p };
                feed + kd * (v_d - climb)
            }
        }
    }
}

/// `v` shortened to at most `max` in length.
fn limit_norm(v: Vector2<f64>, max: f64) -> Vector2<f64> {
    let n = v.norm();
    if n > max && n > 0.0 { v * (max / n) } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_keeps_angles_in_range() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_pi(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn measured_angles_are_nalgebras_to_rounding() {
        let measure = |q: &UnitQuaternion<f64>| {
            let z = Vector3::zeros();
            Measured::new(z, z, q, z, Vector2::zeros(), Vector2::zeros())
        };
        // Every heading and roll, pitch up to 1.5 rad.
        for a in -12..=12 {
            for b in -12..=12 {
                for c in -12..=12 {
                    let (roll, pitch, yaw) = (
                        0.26 * f64::from(a),
                        0.125 * f64::from(b),
                        0.26 * f64::from(c),
                    );
                    let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                    let (r, p, y) = q.euler_angles();
                    let m = measure(&q);
                    assert!(
                        (m.euler_rad - Vector3::new(r, p, y)).amax() < 1e-13,
                        "{} vs {r} {p} {y}",
                        m.euler_rad
                    );
                    let (s, c) = y.sin_cos();
                    assert!(
                        (m.yaw_sin_cos.0 - s).abs() < 1e-13 && (m.yaw_sin_cos.1 - c).abs() < 1e-13
                    );
                }
            }
        }
        // Level, exactly.
        let m = measure(&UnitQuaternion::identity());
        assert_eq!(m.euler_rad, Vector3::zeros());
        assert_eq!((m.yaw_sin_cos, m.tilt_cos), ((0.0, 1.0), 1.0));
        // Nose straight up (|R₂₀| = 1): nalgebra's choice of yaw = 0.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(h, 0.0, h, 0.0));
        let (r, p, y) = q.euler_angles();
        assert_eq!(measure(&q).euler_rad, Vector3::new(r, p, y));
    }
    #[test]
    fn a_heading_target_is_flown_and_reported_within_a_turn() {
        let mut c = Controller::new(ControllerConfig::default());
        let z = Vector3::zeros();
        let m = Measured::new(
            z,
            z,
            &UnitQuaternion::from_euler_angles(0.0, 0.0, -2.5),
            z,
            Vector2::zeros(),
            Vector2::zeros(),
        );
        let plates = PlateSetpoint::default();
        // 10 rad is 10 − 4π = −2.566 rad: the same heading, reported as the yaw is.
        let out = c.update(&Setpoint::hold(z, 10.0), &plates, &m, 0.001);
        assert!((out.attitude_sp_rad[2] - (10.0 - 4.0 * PI)).abs() < 1e-12);
        let mut same = Controller::new(ControllerConfig::default());
        let wrapped = same.update(&Setpoint::hold(z, 10.0 - 4.0 * PI), &plates, &m, 0.001);
        assert!((out.thrust_cmd_n[0] - wrapped.thrust_cmd_n[0]).abs() < 1e-9);
    }

    #[test]
    fn tilt_inverse_points_thrust_toward_the_desired_acceleration() {
        let c = Controller::new(ControllerConfig::default());
        // North acceleration heading north: nose down (negative pitch).
        let (r, p) = c.tilt_for(Vector2::new(1.0, 0.0), (0.0, 1.0));
        assert!(p < 0.0 && r.abs() < 1e-12);
        // East acceleration heading north: right side down (positive roll).
        let (r, p) = c.tilt_for(Vector2::new(0.0, 1.0), (0.0, 1.0));
        assert!(r > 0.0 && p.abs() < 1e-12);
        // East acceleration heading east: nose down.
        let (r, p) = c.tilt_for(Vector2::new(0.0, 1.0), (PI / 2.0).sin_cos());
        assert!(p < 0.0 && r.abs() < 1e-9);
    }
}
