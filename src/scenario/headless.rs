//! The scenario runner: flies a [`Scenario`]'s events on a [`Craft`] and emits trace rows.
//!
//! Deterministic and file-free: simulated time only, no clock, no I/O. The inner loop does
//! no allocation or formatting; rows are handed to a caller-supplied sink at the output rate.

use super::ScenarioError;
use super::craft::Craft;
use super::format::Scenario;
use super::trace::{Row, Trace, step_at_or_after, steps_per_row};
use crate::model::{Divergence, Touchdown};
use crate::params::ParamSet;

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

/// The counts a run will produce, known before it starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunSize {
    /// Simulation steps.
    pub steps: u64,
    /// Trace rows.
    pub rows: u64,
}

/// How many steps and rows `scenario` gives with `params` (after its overrides).
pub fn run_size(scenario: &Scenario, params: &ParamSet) -> RunSize {
    let rate = f64::from(params.rate_hz);
    let steps = step_at_or_after(scenario.duration_s, rate);
    // A row every few steps from step 0 on, and the final state: counted without a pass
    // over the run, which may be long.
    let rows = steps.div_ceil(steps_per_row(rate, scenario.output_rate_hz)) + 1;
    RunSize { steps, rows }
}

/// Runs `scenario` on `params` (the scenario's own overrides applied on top), keeping every
/// row in memory.
pub fn run(scenario: &Scenario, params: &ParamSet) -> Result<Trace, ScenarioError> {
    let resolved = scenario.resolve_params(params)?;
    let size = run_size(scenario, &resolved);
    let mut rows = Vec::with_capacity(usize::try_from(size.rows).unwrap_or(0));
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
    let mut craft = Craft::new(params, &scenario.start);
    let event_steps: Vec<u64> = scenario
        .events
        .iter()
        .map(|e| step_at_or_after(e.t_s, rate))
        .collect();
    let mut next_event = 0;
    let every = steps_per_row(rate, scenario.output_rate_hz);
    let mut steps_to_row = 0;
    let mut hard_touchdowns = Vec::new();

    for k in 0..steps {
        while next_event < scenario.events.len() && event_steps[next_event] <= k {
            craft.apply(&scenario.events[next_event].action);
            next_event += 1;
        }
        if steps_to_row == 0 {
            steps_to_row = every;
            sink(&craft.row())?;
        }
        steps_to_row -= 1;
        match craft.step() {
            Err(d) => return Err(E::from(d)),
            Ok(Some(t)) if is_hard(&t) => hard_touchdowns.push(t),
            Ok(_) => {}
        }
        if (k + 1) % PROGRESS_EVERY_STEPS == 0 {
            progress(k + 1)?;
        }
    }
    // The final state is always written, whether or not the schedule lands on it; events
    // at the very end change nothing a row could show.
    sink(&craft.row())?;
    progress(steps)?;
    Ok(Flown {
        steps,
        hard_touchdowns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(text: &str) -> Scenario {
        Scenario::from_toml_str(text, "test").unwrap()
    }

    /// The paper's EP1 15 cm step, on the truth as the file says or on the estimate.
    fn ep1_step_15cm(ekf2_en: i32) -> Trace {
        let text = include_str!("../../scenarios/paper/ep1_step_15cm.toml")
            .replace("EKF2_EN = 0", &format!("EKF2_EN = {ekf2_en}"));
        run(&scenario(&text), &ParamSet::headless()).unwrap()
    }

    /// A trace's rows, written out (NaN setpoints compare equal this way, unlike as floats).
    fn bits(t: &Trace) -> String {
        format!("{:?}", t.rows)
    }

    /// Mean roll over the last `seconds` of a trace, rad.
    fn steady_roll(t: &Trace, seconds: f64) -> f64 {
        let end = t.last().unwrap().t_s;
        let rows: Vec<f64> = t
            .rows
            .iter()
            .filter(|r| r.t_s > end - seconds)
            .map(|r| r.roll_rad)
            .collect();
        rows.iter().sum::<f64>() / rows.len() as f64
    }

    #[test]
    fn the_paper_ep1_step_keeps_its_steady_roll_with_the_estimator_in_the_loop() {
        let truth = ep1_step_15cm(0);
        let estimated = ep1_step_15cm(1);
        let (r_truth, r_est) = (steady_roll(&truth, 3.0), steady_roll(&estimated, 3.0));
        assert!((r_truth - 0.160).abs() < 0.01, "on the truth: {r_truth}");
        assert!((r_est - 0.160).abs() < 0.01, "on the estimate: {r_est}");
        // The estimator is in the loop: the flight is not the truth's.
        assert_ne!(bits(&truth), bits(&estimated));
    }

    #[test]
    fn with_sensors_and_the_estimator_the_same_seed_gives_the_same_flight() {
        let text = "duration_s = 20\n[start]\naltitude_m = 10\n[params]\nEKF2_EN = 1\n";
        let a = run(&scenario(text), &ParamSet::headless()).unwrap();
        let b = run(&scenario(text), &ParamSet::headless()).unwrap();
        assert_eq!(bits(&a), bits(&b));
        let other = text.replace("EKF2_EN = 1", "EKF2_EN = 1\nSIM_SEED = 2");
        let c = run(&scenario(&other), &ParamSet::headless()).unwrap();
        assert_ne!(bits(&a), bits(&c), "another seed, other noise");
        // Hovering on the estimate holds its place within the estimate's error.
        let last = c.last().unwrap();
        assert!(
            (last.alt_m - 10.0).abs() < 0.5 && last.pos_ned_m[0].abs() < 0.5,
            "{last:?}"
        );
    }

    #[test]
    fn rows_come_at_the_output_rate_and_include_both_ends() {
        let s = scenario("duration_s = 1\noutput_rate_hz = 10\n[start]\naltitude_m = 5\n");
        let t = run(&s, &ParamSet::headless()).unwrap();
        assert_eq!(t.steps, 1000);
        assert_eq!(t.rows.len(), 11);
        assert_eq!(run_size(&s, &t.params).rows, 11);
        assert!((t.rows[3].t_s - 0.3).abs() < 1e-9);
        assert!((t.rows[10].t_s - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_longest_run_is_planned_without_a_pass_over_it() {
        // 10¹² steps: a pass over them would not end within any test's time.
        let s = scenario("duration_s = 1e9\noutput_rate_hz = 50\n");
        let p = run_size(&s, &ParamSet::headless());
        assert_eq!((p.steps, p.rows), (1_000_000_000_000, 50_000_000_001));
    }

    #[test]
    fn an_odd_duration_still_ends_with_the_final_state() {
        let s = scenario("duration_s = 0.105\noutput_rate_hz = 20\n[start]\naltitude_m = 5\n");
        let t = run(&s, &ParamSet::headless()).unwrap();
        assert_eq!(t.steps, 105);
        let times: Vec<f64> = t.rows.iter().map(|r| r.t_s).collect();
        assert_eq!(times.len(), 4, "{times:?}");
        assert_eq!(run_size(&s, &t.params).rows, 4);
        assert!((times[3] - 0.105).abs() < 1e-9);
    }

    #[test]
    fn a_hover_start_holds_its_altitude() {
        let s = scenario("duration_s = 5\n[start]\naltitude_m = 10\nnorth_m = 3\n");
        let t = run(&s, &ParamSet::headless()).unwrap();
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
            let t = run(&scenario(&text(gust_std)), &ParamSet::headless()).unwrap();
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
