//! The trace's shape: one [`Row`] a sample, its [`COLUMNS`], how many decimals they are
//! written with, on which steps events and rows fall, and a whole run's rows kept in memory
//! ([`Trace`]).
//!
//! Shared by the format (which checks a scenario's times and decimals), the headless run
//! (which fills the rows) and the output (which writes them); depends on none of them, only
//! on the parameter set and the plant's touchdowns a [`Trace`] records.

use crate::model::Touchdown;
use crate::params::ParamSet;

/// One row of the trace: the vehicle's state at `t_s` and what it was flying.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Row {
    /// Simulated time, s.
    pub t_s: f64,
    /// Shell-centre position NED, m.
    pub pos_ned_m: [f64; 3],
    /// Velocity NED, m/s.
    pub vel_ned_mps: [f64; 3],
    /// Roll, rad.
    pub roll_rad: f64,
    /// Pitch, rad.
    pub pitch_rad: f64,
    /// Yaw, rad.
    pub yaw_rad: f64,
    /// Body rates p, q, r (FRD), rad/s.
    pub omega_frd_radps: [f64; 3],
    /// EP1 and EP2 positions, m.
    pub plates_m: [f64; 2],
    /// Actual thrust of motors 1..4, N.
    pub thrust_n: [f64; 4],
    /// COM in the body frame, x and y (FRD), m.
    pub com_xy_m: [f64; 2],
    /// Altitude above home (−d), m.
    pub alt_m: f64,
    /// Roll, pitch and yaw setpoints flown over the step that ended at `t_s`, rad; NaN
    /// while the motors are open loop (nothing flies them).
    pub attitude_sp_rad: [f64; 3],
    /// Plate setpoints flown over that step, m.
    pub plates_sp_m: [f64; 2],
    /// Plate actuator forces over that step, N.
    pub plate_force_n: [f64; 2],
    /// EP1 and EP2 velocities along their travel, m/s.
    pub plates_vel_mps: [f64; 2],
    /// The air's velocity over that step (constant wind plus gust), NED, m/s.
    pub wind_ned_mps: [f64; 3],
    /// The horizontal position target flown over that step (north, east), m; NaN unless
    /// the horizontal channel held a position.
    pub pos_sp_ne_m: [f64; 2],
    /// The horizontal velocity target flown over that step (north, east), m/s; NaN unless
    /// the horizontal channel flew a velocity.
    pub vel_sp_ne_mps: [f64; 2],
    /// The altitude target flown over that step, m above home; NaN unless the vertical
    /// channel held an altitude.
    pub alt_sp_m: f64,
    /// The climb-rate target flown over that step, m/s (positive up); NaN unless the
    /// vertical channel flew a climb rate.
    pub climb_sp_mps: f64,
    /// The motors were commanded open loop over that step.
    pub open_loop: bool,
}

/// The CSV header: the fixed leading columns, then the extra ones, in [`Row::values`] order
/// followed by `open_loop`.
pub const COLUMNS: [&str; 41] = [
    "t_s",
    "n_m",
    "e_m",
    "d_m",
    "vn_mps",
    "ve_mps",
    "vd_mps",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "ep1_m",
    "ep2_m",
    "t1_n",
    "t2_n",
    "t3_n",
    "t4_n",
    "com_x_m",
    "com_y_m",
    "alt_m",
    "roll_sp_rad",
    "pitch_sp_rad",
    "yaw_sp_rad",
    "ep1_sp_m",
    "ep2_sp_m",
    "ep1_force_n",
    "ep2_force_n",
    "ep1_vel_mps",
    "ep2_vel_mps",
    "wind_n_mps",
    "wind_e_mps",
    "wind_d_mps",
    "n_sp_m",
    "e_sp_m",
    "vn_sp_mps",
    "ve_sp_mps",
    "alt_sp_m",
    "climb_sp_mps",
    "open_loop",
];

impl Row {
    /// The real-valued columns in [`COLUMNS`] order (everything but `open_loop`).
    pub fn values(&self) -> [f64; 40] {
        let [n, e, d] = self.pos_ned_m;
        let [vn, ve, vd] = self.vel_ned_mps;
        let [p, q, r] = self.omega_frd_radps;
        let [t1, t2, t3, t4] = self.thrust_n;
        let [rs, ps, ys] = self.attitude_sp_rad;
        [
            self.t_s,
            n,
            e,
            d,
            vn,
            ve,
            vd,
            self.roll_rad,
            self.pitch_rad,
            self.yaw_rad,
            p,
            q,
            r,
            self.plates_m[0],
            self.plates_m[1],
            t1,
            t2,
            t3,
            t4,
            self.com_xy_m[0],
            self.com_xy_m[1],
            self.alt_m,
            rs,
            ps,
            ys,
            self.plates_sp_m[0],
            self.plates_sp_m[1],
            self.plate_force_n[0],
            self.plate_force_n[1],
            self.plates_vel_mps[0],
            self.plates_vel_mps[1],
            self.wind_ned_mps[0],
            self.wind_ned_mps[1],
            self.wind_ned_mps[2],
            self.pos_sp_ne_m[0],
            self.pos_sp_ne_m[1],
            self.vel_sp_ne_mps[0],
            self.vel_sp_ne_mps[1],
            self.alt_sp_m,
            self.climb_sp_mps,
        ]
    }
}

/// A whole run kept in memory (for tests and small scenarios).
#[derive(Clone, Debug)]
pub struct Trace {
    /// The rows at the output rate, first at t = 0, last at the end of the run.
    pub rows: Vec<Row>,
    /// Simulation steps taken.
    pub steps: u64,
    /// The fixed step, s.
    pub dt_s: f64,
    /// The parameters the run used (the base with the scenario's overrides).
    pub params: ParamSet,
    /// The touchdowns no real vehicle would survive ([`super::is_hard`]), in time order.
    pub hard_touchdowns: Vec<Touchdown>,
}

impl Trace {
    /// The last row (the state at the end of the run).
    pub fn last(&self) -> Option<&Row> {
        self.rows.last()
    }

    /// The row nearest to time `t_s`.
    pub fn at(&self, t_s: f64) -> Option<&Row> {
        nearest_row(&self.rows, t_s)
    }
}

/// The row of `rows` (in time order) nearest to time `t_s`, the earlier of two as near.
pub fn nearest_row(rows: &[Row], t_s: f64) -> Option<&Row> {
    let i = rows.partition_point(|r| r.t_s < t_s);
    match (i.checked_sub(1).and_then(|j| rows.get(j)), rows.get(i)) {
        (Some(a), Some(b)) => Some(if t_s - a.t_s <= b.t_s - t_s { a } else { b }),
        (a, b) => a.or(b),
    }
}

/// Decimal places of every real column unless the scenario says otherwise
/// (`output_decimals`).
pub const DECIMALS: u32 = 6;
/// The most decimal places a trace can be written with: f64 carries about 16 significant
/// digits, and 10¹² · |v| must stay within an i64 for the values a trace holds.
pub const MAX_DECIMALS: u32 = 12;

/// The first step whose start time k·dt is at or after `t_s` (with a tolerance for the
/// rounding of decimal times).
pub fn step_at_or_after(t_s: f64, rate_hz: f64) -> u64 {
    let x = t_s * rate_hz;
    let nearest = x.round();
    let k = if (x - nearest).abs() < 1e-6 {
        nearest
    } else {
        x.ceil()
    };
    k.max(0.0) as u64
}

/// Steps from one row to the next: SIM_RATE_HZ / output_rate_hz, which a resolved scenario
/// has whole (to 1e-9 of itself, see [`super::Scenario::resolve_params`]), so that the rows are
/// evenly spaced.
pub fn steps_per_row(rate_hz: f64, output_hz: f64) -> u64 {
    (rate_hz / output_hz).round().max(1.0) as u64
}
