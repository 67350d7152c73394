//! The scenario runner: flies a [`Scenario`] on a [`FlightLoop`] and emits trace rows.
//!
//! Deterministic and file-free: simulated time only, no clock, no I/O. The inner loop does
//! no allocation or formatting; rows are handed to a caller-supplied sink at the output rate.

use super::ScenarioError;
use super::format::{Action, Scenario};
use super::trace::{Row, step_at_or_after, steps_per_row};
use crate::control::{Heading, Horizontal, PlateMode, PlateSetpoint, Setpoint, Vertical};
use crate::flight::{FlightLoop, asks_to_leave_ground, down};
use crate::model::{Divergence, Touchdown};
use crate::params::ParamSet;
use nalgebra::{Vector2, Vector3};
use std::f64::consts::TAU;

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
    /// The touchdowns no real vehicle would survive ([`is_hard`]), in time order.
    pub hard_touchdowns: Vec<Touchdown>,
}

/// A touchdown faster than this, m/s, is a crash rather than a landing (a multicopter's legs
/// take about a metre a second; PX4 lands at 0.7 m/s).
pub const HARD_TOUCHDOWN_MPS: f64 = 2.0;
/// A touchdown tilted further than this from level, rad (about 29°), tips the vehicle over.
pub const HARD_TOUCHDOWN_TILT_RAD: f64 = 0.5;

/// Whether `t` is a touchdown no real vehicle would survive. The ground model stops the
/// vehicle level and still whatever the impact, so the flight after it is not a real one.
pub fn is_hard(t: &Touchdown) -> bool {
    t.speed_mps > HARD_TOUCHDOWN_MPS || t.tilt_rad > HARD_TOUCHDOWN_TILT_RAD
}

/// What [`simulate`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Flown {
    /// Simulation steps taken.
    pub steps: u64,
    /// The touchdowns no real vehicle would survive, in time order.
    pub hard_touchdowns: Vec<Touchdown>,
}

impl Trace {
    /// The last row (the state at the end of the run).
    pub fn last(&self) -> Option<&Row> {
        self.rows.last()
    }

    /// The row nearest to time `t_s`.
    pub fn at(&self, t_s: f64) -> Option<&Row> {
        let i = self.rows.partition_point(|r| r.t_s < t_s);
        match (
            i.checked_sub(1).and_then(|j| self.rows.get(j)),
            self.rows.get(i),
        ) {
            (Some(a), Some(b)) => Some(if t_s - a.t_s <= b.t_s - t_s { a } else { b }),
            (a, b) => a.or(b),
        }
    }
}

/// The counts a run will produce, known before it starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// Simulation steps.
    pub steps: u64,
    /// Trace rows.
    pub rows: u64,
}

/// How many steps and rows `scenario` gives with `params` (after its overrides).
pub fn plan(scenario: &Scenario, params: &ParamSet) -> Plan {
    let rate = f64::from(params.rate_hz);
    let steps = step_at_or_after(scenario.duration_s, rate);
    // A row every few steps from step 0 on, and the final state: counted without a pass
    // over the run, which may be long.
    let rows = steps.div_ceil(steps_per_row(rate, scenario.output_rate_hz)) + 1;
    Plan { steps, rows }
}

/// Who drives the motors.
#[derive(Clone, Copy, Debug)]
enum Drive {
    Closed,
    Constant([f64; 4]),
    Sine {
        start_step: u64,
        mean_n: [f64; 4],
        amplitude_n: [f64; 4],
        omega_radps: f64,
        phase_rad: [f64; 4],
    },
}

/// Runs `scenario` on `params` (the scenario's own overrides applied on top), keeping every
/// row in memory.
pub fn run(scenario: &Scenario, params: &ParamSet) -> Result<Trace, ScenarioError> {
    let resolved = scenario.resolve_params(params)?;
    let plan = plan(scenario, &resolved);
    let mut rows = Vec::with_capacity(usize::try_from(plan.rows).unwrap_or(0));
    let flown = simulate(
        scenario,
        &resolved,
        |r: &Row| {
            rows.push(*r);
            Ok::<(), ScenarioError>(())
        },
        |_| Ok(()),
    )?;
    Ok(Trace {
        rows,
        steps: flown.steps,
        dt_s: 1.0 / f64::from(resolved.rate_hz),
        params: resolved,
        hard_touchdowns: flown.hard_touchdowns,
    })
}

/// How often (in steps) the progress callback is called.
pub const PROGRESS_EVERY_STEPS: u64 = 1 << 14;

/// Flies `scenario` with `params` already resolved (see [`Scenario::resolve_params`]),
/// handing each row to `sink` and calling `progress(steps_done)` every
/// [`PROGRESS_EVERY_STEPS`] steps. Stops at the first error of either, or when the physics
/// diverges ([`Divergence`]).
pub fn simulate<E: From<Divergence>>(
    scenario: &Scenario,
    params: &ParamSet,
    mut sink: impl FnMut(&Row) -> Result<(), E>,
    mut progress: impl FnMut(u64) -> Result<(), E>,
) -> Result<Flown, E> {
    let rate = f64::from(params.rate_hz);
    let steps = step_at_or_after(scenario.duration_s, rate);
    let st = &scenario.start;

    let mut fl = FlightLoop::new(params);
    let start_pos = Vector3::new(st.north_m, st.east_m, -st.altitude_m);
    fl.plant.place(start_pos, st.yaw_rad);
    if st.plates_m != [0.0; 2] {
        fl.plant.set_plates(Vector2::from(st.plates_m));
    }

    let mut sp = Setpoint::hold(start_pos, st.yaw_rad);
    let mut target_ne = start_pos.xy();
    let mut plates = PlateSetpoint {
        mode: PlateMode::from_index(params.plate_mode),
        pos_m: st.plates_m,
    };
    let mut drive = Drive::Closed;

    let event_steps: Vec<u64> = scenario
        .events
        .iter()
        .map(|e| step_at_or_after(e.t_s, rate))
        .collect();
    let mut next_event = 0;
    let every = steps_per_row(rate, scenario.output_rate_hz);
    let mut steps_to_row = 0;
    let mut last_open = false;
    // The setpoint the last step flew, for its row.
    let mut last_sp = sp;
    let hover_n = fl.plant.airframe().hover_thrust_n();
    let (mut touchdowns_seen, mut hard_touchdowns) = (0, Vec::new());

    for k in 0..steps {
        while next_event < scenario.events.len() && event_steps[next_event] <= k {
            let action = &scenario.events[next_event].action;
            apply(
                action,
                k,
                &mut sp,
                &mut target_ne,
                &mut plates,
                &mut drive,
                &mut fl,
            );
            next_event += 1;
        }
        // Down on the ground with nothing asking it to climb, the vehicle idles there as an
        // armed autopilot's does, and the ground carries it.
        let idle = matches!(drive, Drive::Closed)
            && down(fl.state())
            && !asks_to_leave_ground(&sp, hover_n);
        let open_now = idle || is_open(&drive);
        if steps_to_row == 0 {
            steps_to_row = every;
            let out = if k == 0 {
                // Nothing has been flown yet: show what the first step will fly.
                let mut c = fl.controller.clone();
                let m = crate::control::Measured::from(fl.state());
                c.update(&sp, &plates, &m, fl.dt_s())
            } else {
                *fl.last_output()
            };
            let open = if k == 0 { open_now } else { last_open };
            let flown = if k == 0 { &sp } else { &last_sp };
            sink(&row(&fl, &out, flown, open))?;
        }
        steps_to_row -= 1;
        match drive {
            Drive::Closed if idle => {
                fl.step_idle(&plates);
            }
            Drive::Closed => {
                fl.step(&sp, &plates);
            }
            Drive::Constant(t) => {
                fl.step_open_loop(t, &sp, &plates);
            }
            Drive::Sine {
                start_step,
                mean_n,
                amplitude_n,
                omega_radps,
                phase_rad,
            } => {
                let tau = (k - start_step) as f64 / rate;
                let mut t = [0.0; 4];
                for i in 0..4 {
                    t[i] = mean_n[i] + amplitude_n[i] * (omega_radps * tau + phase_rad[i]).sin();
                }
                fl.step_open_loop(t, &sp, &plates);
            }
        }
        if let Some(d) = fl.plant.diverged() {
            return Err(E::from(*d));
        }
        if let (n, Some(t)) = fl.plant.touchdowns()
            && n != touchdowns_seen
        {
            touchdowns_seen = n;
            if is_hard(t) {
                hard_touchdowns.push(*t);
            }
        }
        last_open = open_now;
        last_sp = sp;
        if (k + 1) % PROGRESS_EVERY_STEPS == 0 {
            progress(k + 1)?;
        }
    }
    // The final state is always written, whether or not the schedule lands on it; events
    // at the very end change nothing a row could show.
    let open = if steps == 0 {
        is_open(&drive)
    } else {
        last_open
    };
    let flown = if steps == 0 { &sp } else { &last_sp };
    sink(&row(&fl, fl.last_output(), flown, open))?;
    progress(steps)?;
    Ok(Flown {
        steps,
        hard_touchdowns,
    })
}

fn apply(
    action: &Action,
    k: u64,
    sp: &mut Setpoint,
    target_ne: &mut Vector2<f64>,
    plates: &mut PlateSetpoint,
    drive: &mut Drive,
    fl: &mut FlightLoop,
) {
    match *action {
        Action::Attitude {
            roll_rad,
            pitch_rad,
        } => {
            sp.horizontal = Horizontal::Attitude {
                roll_rad,
                pitch_rad,
            };
        }
        Action::Position { north_m, east_m } => {
            if let Some(n) = north_m {
                target_ne.x = n;
            }
            if let Some(e) = east_m {
                target_ne.y = e;
            }
            sp.horizontal = Horizontal::Position {
                ne_m: *target_ne,
                vel_ff_mps: Vector2::zeros(),
            };
        }
        Action::Velocity {
            north_mps,
            east_mps,
        } => {
            sp.horizontal = Horizontal::Velocity {
                ne_mps: Vector2::new(north_mps, east_mps),
                accel_ff_mps2: Vector2::zeros(),
            };
        }
        Action::Altitude(alt_m) => {
            sp.vertical = Vertical::Altitude {
                alt_m,
                climb_ff_mps: 0.0,
            };
        }
        Action::ClimbRate(rate) => sp.vertical = Vertical::ClimbRate(rate),
        Action::Yaw(yaw) => sp.heading = Heading::Angle(yaw),
        Action::YawRate(rate) => sp.heading = Heading::Rate(rate),
        Action::Plates { ep1_m, ep2_m } => {
            plates.mode = PlateMode::Manual;
            if let Some(r) = ep1_m {
                plates.pos_m[0] = r;
            }
            if let Some(r) = ep2_m {
                plates.pos_m[1] = r;
            }
        }
        Action::PlateMode(mode) => plates.mode = mode,
        Action::Thrusts(t) => *drive = Drive::Constant(t),
        Action::ThrustsSine {
            mean_n,
            amplitude_n,
            freq_hz,
            phase_rad,
        } => {
            *drive = Drive::Sine {
                start_step: k,
                mean_n,
                amplitude_n,
                omega_radps: TAU * freq_hz,
                phase_rad,
            };
        }
        Action::ClosedLoop => {
            if !matches!(drive, Drive::Closed) {
                // The integrators ran on errors the controller had no say over.
                fl.controller.reset();
            }
            *drive = Drive::Closed;
        }
    }
}

fn is_open(drive: &Drive) -> bool {
    !matches!(drive, Drive::Closed)
}

fn row(
    fl: &FlightLoop,
    out: &crate::control::ControlOutput,
    sp: &Setpoint,
    open_loop: bool,
) -> Row {
    let s = fl.state();
    let [roll, pitch, yaw]: [f64; 3] = s.angles.rad.into();
    let nan2 = [f64::NAN; 2];
    let (pos_sp, vel_sp) = match sp.horizontal {
        _ if open_loop => (nan2, nan2),
        Horizontal::Position { ne_m, .. } => (ne_m.into(), nan2),
        Horizontal::Velocity { ne_mps, .. } => (nan2, ne_mps.into()),
        _ => (nan2, nan2),
    };
    let (alt_sp, climb_sp) = match sp.vertical {
        _ if open_loop => (f64::NAN, f64::NAN),
        Vertical::Altitude { alt_m, .. } => (alt_m, f64::NAN),
        Vertical::ClimbRate(rate) => (f64::NAN, rate),
        _ => (f64::NAN, f64::NAN),
    };
    Row {
        t_s: s.time_s,
        pos_ned_m: s.pos_ned.into(),
        vel_ned_mps: s.vel_ned.into(),
        roll_rad: roll,
        pitch_rad: pitch,
        yaw_rad: yaw,
        omega_frd_radps: s.omega_frd.into(),
        plates_m: s.plate_pos_m.into(),
        thrust_n: s.thrust_n,
        com_xy_m: [s.com_frd.x, s.com_frd.y],
        alt_m: -s.pos_ned.z,
        attitude_sp_rad: if open_loop {
            [f64::NAN; 3]
        } else {
            out.attitude_sp_rad
        },
        plates_sp_m: out.plate_sp_m,
        plate_force_n: out.plate_force_n,
        plates_vel_mps: s.plate_vel_mps.into(),
        wind_ned_mps: s.wind_ned.into(),
        pos_sp_ne_m: pos_sp,
        vel_sp_ne_mps: vel_sp,
        alt_sp_m: alt_sp,
        climb_sp_mps: climb_sp,
        open_loop,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(text: &str) -> Scenario {
        Scenario::from_toml_str(text, "test").unwrap()
    }

    #[test]
    fn rows_come_at_the_output_rate_and_include_both_ends() {
        let s = scenario("duration_s = 1\noutput_rate_hz = 10\n[start]\naltitude_m = 5\n");
        let t = run(&s, &ParamSet::default()).unwrap();
        assert_eq!(t.steps, 1000);
        assert_eq!(t.rows.len(), 11);
        assert_eq!(plan(&s, &t.params).rows, 11);
        assert!((t.rows[3].t_s - 0.3).abs() < 1e-9);
        assert!((t.rows[10].t_s - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_longest_run_is_planned_without_a_pass_over_it() {
        // 10¹² steps: a pass over them would not end within any test's time.
        let s = scenario("duration_s = 1e9\noutput_rate_hz = 50\n");
        let p = plan(&s, &ParamSet::default());
        assert_eq!((p.steps, p.rows), (1_000_000_000_000, 50_000_000_001));
    }

    #[test]
    fn an_odd_duration_still_ends_with_the_final_state() {
        let s = scenario("duration_s = 0.105\noutput_rate_hz = 20\n[start]\naltitude_m = 5\n");
        let t = run(&s, &ParamSet::default()).unwrap();
        assert_eq!(t.steps, 105);
        let times: Vec<f64> = t.rows.iter().map(|r| r.t_s).collect();
        assert_eq!(times.len(), 4, "{times:?}");
        assert_eq!(plan(&s, &t.params).rows, 4);
        assert!((times[3] - 0.105).abs() < 1e-9);
    }

    #[test]
    fn a_hover_start_holds_its_altitude() {
        let s = scenario("duration_s = 5\n[start]\naltitude_m = 10\nnorth_m = 3\n");
        let t = run(&s, &ParamSet::default()).unwrap();
        let last = t.last().unwrap();
        assert!((last.alt_m - 10.0).abs() < 0.01 && (last.pos_ned_m[0] - 3.0).abs() < 0.01);
    }

    #[test]
    fn the_wind_columns_are_the_constant_wind_plus_gusts_of_their_spread_and_time_constant() {
        let text = |gust_std: f64| {
            format!(
                "duration_s = 400\noutput_rate_hz = 100\n[params]\nSIM_WIND_N = 3\n\
                 SIM_WIND_D = -0.5\nSIM_GUST_STD = {gust_std}\nSIM_GUST_TAU = 0.5\n\
                 [start]\naltitude_m = 50\n"
            )
        };
        let winds = |gust_std: f64| -> Vec<[f64; 3]> {
            let t = run(&scenario(&text(gust_std)), &ParamSet::default()).unwrap();
            t.rows.iter().map(|r| r.wind_ned_mps).collect()
        };
        let constant = [3.0, 0.0, -0.5];
        assert!(winds(0.0).iter().all(|w| *w == constant));
        // Gusts about the constant wind, each axis an Ornstein–Uhlenbeck process: a spread
        // of SIM_GUST_STD, and a correlation of 1/e after SIM_GUST_TAU (50 rows).
        let w = winds(1.5);
        for axis in 0..3 {
            let g: Vec<f64> = w.iter().map(|w| w[axis] - constant[axis]).collect();
            let n = g.len() as f64;
            let mean = g.iter().sum::<f64>() / n;
            let var = g.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
            let lag = 50;
            let cov = g
                .windows(lag + 1)
                .map(|p| (p[0] - mean) * (p[lag] - mean))
                .sum::<f64>()
                / (n - lag as f64);
            assert!(
                (var.sqrt() - 1.5).abs() < 0.15,
                "axis {axis}: spread {}",
                var.sqrt()
            );
            assert!(mean.abs() < 0.15, "axis {axis}: mean {mean}");
            let rho = cov / var;
            assert!(
                (rho - (-1.0f64).exp()).abs() < 0.1,
                "axis {axis}: correlation {rho}"
            );
        }
    }

    #[test]
    fn events_fire_at_the_first_step_at_or_after_their_time() {
        assert_eq!(step_at_or_after(1.0, 1000.0), 1000);
        assert_eq!(step_at_or_after(0.1 + 0.2, 1000.0), 300);
        assert_eq!(step_at_or_after(0.0005, 1000.0), 1);
    }
}
