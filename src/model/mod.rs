//! The plant: the structure-varying quadrotor's rigid body, plates, motors and environment.
//!
//! Reads actuator commands ([`PlantInput`]) and produces the true state ([`PlantState`]);
//! knows nothing of control, parameter files or MAVLink (its figures come from a
//! [`crate::params::ParamSet`]). World frame NED, body frame FRD,
//! SI units. Two variants share one interface ([`Variant`]): the paper's Euler model and a
//! rigid-multibody model. Integration is fixed-step RK4, so runs are deterministic.
//!
//! Depends on: params.

mod airframe;
mod attitude;
mod env;
mod forces;
mod multibody;
mod paper;
mod state;
mod trig;

use airframe::MassConstants;
pub use airframe::{Airframe, ModelOptions};
pub use attitude::EulerAngles;
pub use env::Environment;
pub use state::X;

use nalgebra::{UnitQuaternion, Vector2, Vector3};

/// Which equations of motion the plant integrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The paper's model (its eqs 17–37): COM shift in the thrust torques, plate-dependent
    /// MOI about the shell centre, plates driven by `r̈ = U/w`.
    Paper,
    /// Rigid multibody: shell and two sliding plates, inertia about the moving COM, actuator
    /// reactions on the shell, relative motion of the plates in the rotating body.
    Multibody,
}

impl Variant {
    /// The variant selected by the `SIM_MODEL` parameter value.
    pub fn from_index(i: i32) -> Variant {
        if i == 1 {
            Variant::Multibody
        } else {
            Variant::Paper
        }
    }

    /// The `SIM_MODEL` parameter value that selects this variant.
    pub fn index(self) -> i32 {
        match self {
            Variant::Paper => 0,
            Variant::Multibody => 1,
        }
    }
}

/// What the plant is commanded with for one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantInput {
    /// Commanded thrust of motors 1..4 (front, right, rear, left), N. Clamped by the plant
    /// to the motor's range.
    pub thrust_cmd_n: [f64; 4],
    /// Actuator force on EP1 and EP2 along their travel, N.
    pub plate_force_n: [f64; 2],
}

/// The plant's true state, as the controller and telemetry see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Simulation time, s.
    pub time_s: f64,
    /// Shell-centre position, NED, m (origin at home on the ground).
    pub pos_ned: Vector3<f64>,
    /// Shell-centre velocity, NED, m/s.
    pub vel_ned: Vector3<f64>,
    /// Acceleration of the shell centre, NED, m/s² (from the last step).
    pub accel_ned: Vector3<f64>,
    /// Attitude, body FRD to world NED.
    pub attitude: UnitQuaternion<f64>,
    /// The attitude's Euler angles.
    pub angles: EulerAngles,
    /// Body rates, FRD, rad/s.
    pub omega_frd: Vector3<f64>,
    /// Plate positions along their travel (EP1 along +y, EP2 along +x), m.
    pub plate_pos_m: Vector2<f64>,
    /// Plate velocities along their travel, m/s.
    pub plate_vel_mps: Vector2<f64>,
    /// Plates at a mechanical stop.
    pub plate_at_stop: [bool; 2],
    /// Actual thrust of motors 1..4, N.
    pub thrust_n: [f64; 4],
    /// Plate actuator forces applied this step, N.
    pub plate_force_n: [f64; 2],
    /// Whole-vehicle COM in the body frame, FRD, m.
    pub com_frd: Vector3<f64>,
    /// Whole-vehicle MOI diagonal, kg·m² (about the shell centre for the paper variant,
    /// about the COM for the multibody variant).
    pub inertia_diag: Vector3<f64>,
    /// Resting on the ground.
    pub on_ground: bool,
    /// The air's velocity over the last step (the constant wind plus the gust), NED, m/s.
    pub wind_ned: Vector3<f64>,
}

impl PlantState {
    /// Roll, pitch, yaw (ZYX Euler angles), rad.
    pub fn euler(&self) -> (f64, f64, f64) {
        let a = self.angles.rad;
        (a.x, a.y, a.z)
    }
}

/// How the vehicle met the ground when it last came down on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touchdown {
    /// Simulation time of the step that reached the ground, s.
    pub time_s: f64,
    /// The shell centre's speed as it reached the ground, m/s.
    pub speed_mps: f64,
    /// The angle between the body's z axis and the vertical as it reached the ground, rad.
    pub tilt_rad: f64,
}

/// Body rates beyond this, rad/s (about 95,000 rpm), mean the integration has gone unstable:
/// no airframe turns that fast, and the next steps would overflow.
pub const MAX_BODY_RATE_RADPS: f64 = 1.0e4;

/// The moment the integration stopped making sense: parameters (very high gains, a huge
/// yaw drag factor, a stiff rotor term, a near-massless plate) can ask more of fixed-step RK4
/// than its step allows, and the state then grows without bound within a few steps. The
/// plant keeps the last sane state and stops integrating; this says when and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Divergence {
    /// Simulation time of the step that diverged, s.
    pub time_s: f64,
    /// What went out of bounds.
    pub cause: DivergenceCause,
    /// The integration rate, Hz.
    pub rate_hz: f64,
}

/// What a [`Divergence`] saw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DivergenceCause {
    /// A state value became NaN or infinite.
    NotFinite,
    /// The body rates passed [`MAX_BODY_RATE_RADPS`].
    BodyRate,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.cause {
            DivergenceCause::NotFinite => "the state became NaN or infinite".to_string(),
            DivergenceCause::BodyRate => {
                format!("the body rates passed {MAX_BODY_RATE_RADPS:.0} rad/s")
            }
        };
        write!(
            f,
            "the physics diverged at t = {:.3} s ({what}): the parameters or the commanded \
             thrusts ask more than fixed-step RK4 at {:.0} Hz can integrate; lower the gains, \
             SV_DRAG_FACTOR, SIM_ROTOR_J or the open-loop thrusts, or raise SIM_RATE_HZ",
            self.time_s, self.rate_hz
        )
    }
}

impl std::error::Error for Divergence {}

/// The simulated vehicle body: integrates its state one fixed step at a time.
#[derive(Clone, Debug)]
pub struct Plant {
    airframe: Airframe,
    /// The airframe's constants as the derivatives use them.
    mass: MassConstants,
    options: ModelOptions,
    variant: Variant,
    env: Environment,
    x: X,
    dt_s: f64,
    steps: u64,
    /// Set once the integration has diverged; the state is then frozen.
    diverged: Option<Divergence>,
    /// The last touchdown since the plant was built or placed, and how many there were.
    last_touchdown: Option<Touchdown>,
    touchdowns: u64,
    /// What [`Plant::state`] hands out: taken once per step (and on every change made from
    /// outside), since the autopilot, telemetry and the controller all read it. It also
    /// holds what is not integrated: the motors' thrusts, the plate forces, the acceleration,
    /// whether the ground holds the vehicle, and the wind.
    state: PlantState,
}

impl Plant {
    /// A plant at rest on the ground at the origin, heading north, plates retracted.
    pub fn new(airframe: Airframe, options: ModelOptions, variant: Variant, dt_s: f64) -> Plant {
        let env = Environment::new(&options);
        let x = X::at_rest(Vector3::zeros(), 0.0);
        let wind_ned = env.wind_ned();
        let mut plant = Plant {
            mass: MassConstants::of(&airframe),
            airframe,
            options,
            variant,
            env,
            x,
            dt_s,
            steps: 0,
            diverged: None,
            last_touchdown: None,
            touchdowns: 0,
            state: PlantState {
                time_s: 0.0,
                pos_ned: x.pos(),
                vel_ned: x.vel(),
                accel_ned: Vector3::zeros(),
                attitude: UnitQuaternion::identity(),
                angles: EulerAngles::LEVEL,
                omega_frd: x.omega(),
                plate_pos_m: x.plate_pos(),
                plate_vel_mps: x.plate_vel(),
                plate_at_stop: [false; 2],
                thrust_n: [0.0; 4],
                plate_force_n: [0.0; 2],
                com_frd: Vector3::zeros(),
                inertia_diag: Vector3::zeros(),
                on_ground: true,
                wind_ned,
            },
        };
        plant.refresh();
        plant
    }

    /// Places the vehicle at `pos_ned` with heading `yaw_rad`, at rest, motors at hover thrust
    /// when airborne. On or below the ground it rests on the ground. A diverged plant
    /// integrates again from there.
    pub fn place(&mut self, pos_ned: Vector3<f64>, yaw_rad: f64) {
        let mut pos = pos_ned;
        pos.z = pos.z.min(0.0);
        self.x = X::at_rest(pos, yaw_rad);
        let on_ground = pos.z >= 0.0;
        let hover = if on_ground {
            0.0
        } else {
            self.airframe.hover_thrust_n()
        };
        let s = &mut self.state;
        s.on_ground = on_ground;
        s.thrust_n = [hover; 4];
        s.accel_ned = Vector3::zeros();
        self.diverged = None;
        (self.last_touchdown, self.touchdowns) = (None, 0);
        self.refresh();
    }

    /// The fixed step, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The airframe the plant was built with.
    pub fn airframe(&self) -> &Airframe {
        &self.airframe
    }

    /// The variant in use.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// Replaces airframe constants and model options (for parameter changes in flight);
    /// the state is kept.
    pub fn reconfigure(&mut self, airframe: Airframe, options: ModelOptions, variant: Variant) {
        self.env.reconfigure(&options);
        self.state.wind_ned = self.env.wind_ned();
        self.mass = MassConstants::of(&airframe);
        self.airframe = airframe;
        self.options = options;
        self.variant = variant;
        self.refresh();
    }

    /// Advances the plant by one fixed step under `input`. Once the integration has
    /// diverged ([`Plant::diverged`]) only the clock advances.
    pub fn step(&mut self, input: &PlantInput) {
        if self.diverged.is_some() {
            self.steps += 1;
            self.state.time_s = self.time_s();
            return;
        }
        let dt = self.dt_s;
        let af = &self.airframe;
        // Motors: exact first-order response over the step, held constant inside RK4.
        let alpha = if self.options.motor_tau_s > 0.0 {
            1.0 - (-dt / self.options.motor_tau_s).exp()
        } else {
            1.0
        };
        let mut thrust = self.state.thrust_n;
        for (t, cmd) in thrust.iter_mut().zip(input.thrust_cmd_n) {
            let cmd = if cmd.is_finite() { cmd } else { 0.0 };
            *t += (cmd.clamp(af.thrust_min_n, af.thrust_max_n) - *t) * alpha;
        }
        let force = input
            .plate_force_n
            .map(|f| if f.is_finite() { f } else { 0.0 });
        let wind = self.env.step(dt);
        let ctx = state::Inputs {
            plate_force_n: force,
            plate_accel_cmd: [0, 1].map(|k| {
                let w = af.mass_plate_kg[k];
                if w > 0.0 { force[k] / w } else { 0.0 }
            }),
            wind_ned: wind,
            total_thrust_n: forces::total_thrust(&thrust),
            rotor_torque_o: forces::rotor_torque(af, &thrust),
            rotor_momentum: forces::rotor_momentum(af, &self.options, &thrust),
        };
        // What is not integrated is the step's from here on; until the step ends, the rest of
        // `self.state` is the state at its start.
        self.state.thrust_n = thrust;
        self.state.plate_force_n = force;
        self.state.wind_ned = wind;
        if self.state.on_ground && self.held_by_ground(&ctx) {
            self.slide_plates_in_held_shell(dt, ctx.plate_accel_cmd);
            return;
        }
        let (mass, options) = (&self.mass, &self.options);
        let v0 = self.state.vel_ned;
        // One RK4 per variant, so that each integrates its own derivative inline: the paper's
        // small derivative with the stages written out, the multibody's in a loop (see
        // `state::rk4_looped`).
        let x = &mut self.x;
        match self.variant {
            Variant::Paper => state::rk4(
                x,
                dt,
                #[inline(always)]
                |x| paper::derivative(af, mass, options, x, &ctx),
            ),
            Variant::Multibody => state::rk4_looped(
                x,
                dt,
                #[inline(always)]
                |x| multibody::derivative(af, mass, options, x, &ctx),
            ),
        }
        self.x.normalize_attitude();
        enforce_plate_stops(af, self.variant == Variant::Multibody, &mut self.x);
        if let Some(cause) = self.x.insane() {
            self.diverge(cause);
            return;
        }
        self.state.accel_ned = (self.x.vel() - v0) * (1.0 / dt);
        self.ground_contact();
        self.steps += 1;
        self.refresh();
    }

    /// Whether the ground goes on holding a resting vehicle through a step with these
    /// inputs: the net vertical force on it, at rest in the attitude it rests in, does not
    /// point up. Thrust lifts it off when it outweighs gravity, helped by an updraft's drag.
    #[inline]
    fn held_by_ground(&self, ctx: &state::Inputs) -> bool {
        let lift = self.state.angles.tilt_cos * ctx.total_thrust_n * self.mass.inv_mass;
        let mut down = self.airframe.gravity_mps2 - lift;
        if self.options.drag_lin_per_s != 0.0 {
            down += forces::drag_accel(&self.options, &Vector3::zeros(), &ctx.wind_ned).z;
        }
        down >= 0.0
    }

    /// One step of a vehicle the ground holds: the shell stays where and as it rests
    /// (friction holds it against wind, torques and the plates' reaction), so only the
    /// plates move, each as r̈ = U/w in the still shell, whichever the variant.
    fn slide_plates_in_held_shell(&mut self, dt: f64, accel_cmd: [f64; 2]) {
        let af = &self.airframe;
        let (r, v) = (self.x.plate_pos(), self.x.plate_vel());
        let mut plates = [r[0], r[1], v[0], v[1]];
        state::rk4(&mut plates, dt, |&[r1, r2, v1, v2]| {
            let [a1, a2] = paper::plate_accel(af, [r1, r2], [v1, v2], accel_cmd);
            [v1, v2, a1, a2]
        });
        let [r1, r2, v1, v2] = plates;
        self.x
            .set_plates(Vector2::new(r1, r2), Vector2::new(v1, v2));
        enforce_plate_stops(af, false, &mut self.x);
        if let Some(cause) = self.x.insane() {
            self.diverge(cause);
            return;
        }
        self.state.accel_ned = Vector3::zeros();
        self.steps += 1;
        self.refresh();
    }

    /// Freezes the plant at the state the step started from (the last sane one, which
    /// `self.state` still holds), motors and plate actuators off.
    #[cold]
    fn diverge(&mut self, cause: DivergenceCause) {
        self.diverged = Some(Divergence {
            time_s: self.time_s(),
            cause,
            rate_hz: 1.0 / self.dt_s,
        });
        let s = &self.state;
        self.x = X::of_parts(
            s.pos_ned,
            s.vel_ned,
            &s.attitude,
            s.omega_frd,
            s.plate_pos_m,
            s.plate_vel_mps,
        );
        self.state.thrust_n = [0.0; 4];
        self.state.plate_force_n = [0.0; 2];
        self.state.accel_ned = Vector3::zeros();
        self.steps += 1;
        self.refresh();
    }

    /// When and why the integration diverged, if it has; the state is frozen from then on.
    pub fn diverged(&self) -> Option<&Divergence> {
        self.diverged.as_ref()
    }

    /// The ground at d = 0 holds the vehicle level and still until thrust lifts it: an
    /// inelastic contact, so a landing neither bounces nor sinks, and friction, so that a
    /// vehicle resting there stays where and as it was at the step's start (`self.state`,
    /// still the state the step began from) whatever the wind, the plates or a yaw torque
    /// push it with. A landing keeps its heading.
    fn ground_contact(&mut self) {
        if self.x.pos().z < 0.0 {
            self.state.on_ground = false;
            return;
        }
        let (mut pos, attitude) = if self.state.on_ground {
            (self.state.pos_ned, self.state.attitude)
        } else {
            self.record_touchdown();
            let yaw = EulerAngles::of(&self.x.quat_raw()).rad.z;
            let level = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
            (self.x.pos(), level)
        };
        pos.z = 0.0;
        let zero = Vector3::zeros();
        self.x = X::of_parts(
            pos,
            zero,
            &attitude,
            zero,
            self.x.plate_pos(),
            self.x.plate_vel(),
        );
        self.state.accel_ned = Vector3::zeros();
        self.state.on_ground = true;
    }

    /// Keeps how the state just integrated meets the ground.
    #[cold]
    fn record_touchdown(&mut self) {
        let q = self.x.quat_raw();
        // R₂₂ = 1 − 2(i² + j²)/|q|² is the cosine of the tilt.
        let cos_tilt = 1.0 - 2.0 * (q.i * q.i + q.j * q.j) / q.norm_squared();
        self.last_touchdown = Some(Touchdown {
            time_s: (self.steps + 1) as f64 * self.dt_s,
            speed_mps: self.x.vel().norm(),
            tilt_rad: cos_tilt.clamp(-1.0, 1.0).acos(),
        });
        self.touchdowns += 1;
    }

    /// How many times the vehicle has come down on the ground since the plant was built or
    /// last placed, and how it met the ground the last time.
    pub fn touchdowns(&self) -> (u64, Option<&Touchdown>) {
        (self.touchdowns, self.last_touchdown.as_ref())
    }

    /// Moves the plates directly (for scenarios that start with the plates extended).
    pub fn set_plates(&mut self, pos_m: Vector2<f64>) {
        let lim = self.airframe.plate_travel_m;
        let p = pos_m.map(|r| r.clamp(-lim, lim));
        self.x.set_plates(p, Vector2::zeros());
        self.refresh();
    }

    /// The current true state.
    #[inline]
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Simulation time, s.
    fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    /// Takes [`Plant::state`]'s integrated part from the integrator's state (the thrusts,
    /// plate forces, acceleration, ground contact and wind are written where they change). The
    /// quaternion is of unit length (renormalised after every step, and unit wherever it is
    /// set), so it is used as stored.
    #[inline]
    fn refresh(&mut self) {
        let x = &self.x;
        let r = x.plate_pos();
        let lim = self.airframe.plate_travel_m;
        let q = x.quat_raw();
        let [p1, p2] = self.mass.com_per_travel;
        let com = Vector3::new(p2 * r[1], p1 * r[0], 0.0);
        let about_shell = self.mass.inertia_paper(r);
        // Field by field, in place: the state is large enough that building it whole and
        // moving it in costs a copy.
        let s = &mut self.state;
        s.time_s = self.steps as f64 * self.dt_s;
        s.pos_ned = x.pos();
        s.vel_ned = x.vel();
        s.attitude = UnitQuaternion::new_unchecked(q);
        s.angles = EulerAngles::of(&q);
        s.omega_frd = x.omega();
        s.plate_pos_m = r;
        s.plate_vel_mps = x.plate_vel();
        s.plate_at_stop = [r[0].abs() >= lim, r[1].abs() >= lim];
        s.com_frd = com;
        s.inertia_diag = match self.variant {
            Variant::Paper => about_shell,
            // The parallel-axis shift to the COM, c = (cx, cy, 0), of the diagonal alone (the
            // inertia about the shell centre has no products).
            Variant::Multibody => {
                let (xx, yy) = (com.x * com.x, com.y * com.y);
                about_shell - Vector3::new(yy, xx, xx + yy) * self.mass.mass_kg
            }
        };
    }

    /// The raw integrator state (for tests and validation).
    pub fn raw(&self) -> &X {
        &self.x
    }

    /// Overwrites the integrator state (for the crate's tests of what follows a state).
    #[cfg(test)]
    pub(crate) fn set_raw(&mut self, x: X) {
        self.x = x;
        self.x.normalize_attitude();
        self.refresh();
    }
}

/// Plates at a stop stay there with their travel velocity removed. Where the plates are
/// `coupled` to a free shell (the multibody model in flight) the stop is an inelastic impact
/// that conserves the system's momentum.
fn enforce_plate_stops(af: &Airframe, coupled: bool, x: &mut X) {
    let limit = af.plate_travel_m;
    for k in 0..2 {
        let r = x.plate_pos()[k];
        if r.abs() < limit {
            continue;
        }
        let clamped = limit.copysign(r);
        x.set_plate_pos(k, clamped);
        if coupled {
            // Moving the plate back onto its stop moves the shell the other way, so that
            // the projection leaves the system's COM where the dynamics put it.
            multibody::keep_com(af, x, k, clamped - r);
        }
        let v = x.plate_vel()[k];
        if v * r > 0.0 {
            if coupled {
                multibody::stop_impact(af, x, k);
            } else {
                x.set_plate_vel(k, 0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests;
