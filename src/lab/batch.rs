//! Many vehicles stepped together on every core: the research interface's batch.
//!
//! Each vehicle is a [`Craft`] of its own: nothing is shared between them, so the split of the
//! batch among threads changes nothing in any vehicle's flight, and a batch gives the same
//! states on one core as on many.

use super::LabError;
use crate::model::Divergence;
use crate::params::{ParamSet, ParamValue};
use crate::scenario::{COLUMNS, Craft, EventAction, Start};
use rayon::prelude::*;

/// Real-valued trace columns per vehicle in [`Batch::states_into`] (all of [`COLUMNS`] but
/// `open_loop`).
pub const STATE_COLUMNS: usize = COLUMNS.len() - 1;

/// Fewest vehicles a thread takes at a time: below this the hand-over costs more than the
/// steps it shares out.
const MIN_PER_THREAD: usize = 8;

/// `n` vehicles of one parameter set, stepped together.
pub struct Batch {
    params: ParamSet,
    crafts: Vec<Craft>,
    starts: Vec<Start>,
    diverged: Vec<Option<Divergence>>,
    pool: Option<rayon::ThreadPool>,
}

/// Why a batch could not be made.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A batch of no vehicles.
    #[error("a batch needs at least one vehicle")]
    Empty,
    /// The thread pool could not be started.
    #[error("cannot start {threads} threads: {message}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// The cause.
        message: String,
    },
}

impl Batch {
    /// `n` vehicles at `start` flying `params`; vehicle `i` draws its gusts from seed
    /// `SIM_SEED + i`, so that a gusty batch is `n` different flights. `threads` is the
    /// number of threads that step it (`None`: rayon's pool, one per core).
    pub fn new(
        n: usize,
        params: &ParamSet,
        start: &Start,
        threads: Option<usize>,
    ) -> Result<Batch, BatchError> {
        if n == 0 {
            return Err(BatchError::Empty);
        }
        let pool = match threads {
            None => None,
            Some(t) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| BatchError::Threads {
                        threads: t,
                        message: e.to_string(),
                    })?,
            ),
        };
        let starts = vec![start.clone(); n];
        let crafts = (0..n)
            .map(|i| Craft::new(&seeded(params, i), start))
            .collect();
        Ok(Batch {
            params: params.clone(),
            crafts,
            starts,
            diverged: vec![None; n],
            pool,
        })
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.crafts.len()
    }

    /// Whether the batch has no vehicles (never: [`Batch::new`] refuses that).
    pub fn is_empty(&self) -> bool {
        self.crafts.is_empty()
    }

    /// The parameters every vehicle flies (vehicle `i` with its own seed).
    pub fn params(&self) -> &ParamSet {
        &self.params
    }

    /// Vehicle `i`.
    pub fn craft(&self, i: usize) -> &Craft {
        &self.crafts[i]
    }

    /// Where vehicle `i` starts (from its last reset).
    pub fn start(&self, i: usize) -> &Start {
        &self.starts[i]
    }

    /// Vehicle `i`'s divergence, if its physics diverged (it is then no longer stepped).
    pub fn divergence(&self, i: usize) -> Option<&Divergence> {
        self.diverged[i].as_ref()
    }

    /// Puts vehicle `i` back at `start` (or where it started) as a new vehicle, drawing its
    /// gusts from `seed` if given (else from its own seed, as at the start).
    pub fn reset(&mut self, i: usize, start: Option<&Start>, seed: Option<i32>) {
        if let Some(s) = start {
            self.starts[i] = s.clone();
        }
        let mut p = seeded(&self.params, i);
        if let Some(s) = seed {
            p.seed = s.max(0);
        }
        self.crafts[i] = Craft::new(&p, &self.starts[i]);
        self.diverged[i] = None;
    }

    /// Sets a parameter on every vehicle (a new `SIM_RATE_HZ` takes effect at a reset).
    pub fn set_param(&mut self, name: &str, value: ParamValue) -> Result<ParamValue, LabError> {
        self.params = super::with_param(&self.params, name, value)?;
        for (i, craft) in self.crafts.iter_mut().enumerate() {
            craft.reconfigure(&seeded(&self.params, i));
        }
        Ok(self.params.get_by_name(name).expect("a parameter just set"))
    }

    /// Vehicle `i` holds `action` from its next step on.
    pub fn apply(&mut self, i: usize, action: &EventAction) {
        self.crafts[i].apply(action);
    }

    /// Vehicle `i` holds `actions[i]` from its next step on, once every action is checked
    /// ([`super::check_action`]): one refused changes nothing for any vehicle.
    pub fn command(&mut self, actions: &[EventAction]) -> Result<(), LabError> {
        self.command_all(&[actions])
    }

    /// [`Batch::command`] with several actions per vehicle (`sets[k][i]` for vehicle `i`, in
    /// the order of `sets`), all checked before any is held.
    pub fn command_all(&mut self, sets: &[&[EventAction]]) -> Result<(), LabError> {
        for actions in sets {
            if actions.len() != self.len() {
                return Err(LabError::ActionCount {
                    given: actions.len(),
                    vehicles: self.len(),
                });
            }
            for (i, a) in actions.iter().enumerate() {
                super::check_action(&self.params, a)
                    .map_err(|source| LabError::Vehicle { vehicle: i, source })?;
            }
        }
        for actions in sets {
            self.apply_each(|i| actions[i].clone());
        }
        Ok(())
    }

    /// Every vehicle holds the action `action(i)` gives it.
    pub fn apply_each(&mut self, action: impl Fn(usize) -> EventAction + Sync) {
        self.run(|i, craft, _| craft.apply(&action(i)));
    }

    /// `steps` fixed steps of every vehicle whose physics has not diverged.
    pub fn step(&mut self, steps: u64) {
        self.run(|_, craft, diverged| {
            if diverged.is_some() {
                return;
            }
            for _ in 0..steps {
                if let Err(d) = craft.step() {
                    *diverged = Some(d);
                    return;
                }
            }
        });
    }

    /// Writes each vehicle's state, its trace row's [`STATE_COLUMNS`] values in [`COLUMNS`]
    /// order, into `out` (row-major, `len() × STATE_COLUMNS`).
    ///
    /// # Panics
    /// If `out` is not exactly that long.
    pub fn states_into(&self, out: &mut [f64]) {
        self.rows_into(out, Craft::row);
    }

    /// [`Batch::states_into`] with what each vehicle knows of its state in place of the
    /// truth ([`Craft::estimated_row`]): its estimate when it flies on sensors and an
    /// estimator (EKF2_EN = 1).
    ///
    /// # Panics
    /// If `out` is not exactly `len() × STATE_COLUMNS` long.
    pub fn estimates_into(&self, out: &mut [f64]) {
        self.rows_into(out, Craft::estimated_row);
    }

    fn rows_into(&self, out: &mut [f64], row_of: fn(&Craft) -> crate::scenario::Row) {
        assert_eq!(out.len(), self.len() * STATE_COLUMNS, "one row per vehicle");
        let crafts = &self.crafts;
        let mut fill = move || {
            out.par_chunks_mut(STATE_COLUMNS)
                .zip(crafts.par_iter())
                .with_min_len(MIN_PER_THREAD)
                .for_each(|(row, craft)| row.copy_from_slice(&row_of(craft).values()));
        };
        match &self.pool {
            Some(p) => p.install(fill),
            None => fill(),
        }
    }

    /// Runs `f` on every vehicle, shared among the threads.
    fn run(&mut self, f: impl Fn(usize, &mut Craft, &mut Option<Divergence>) + Sync) {
        let crafts = &mut self.crafts;
        let diverged = &mut self.diverged;
        let f = &f;
        let mut work = move || {
            crafts
                .par_iter_mut()
                .zip(diverged.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_PER_THREAD)
                .for_each(|(i, (c, d))| f(i, c, d));
        };
        match &self.pool {
            Some(p) => p.install(work),
            None => work(),
        }
    }
}

/// `params` with vehicle `i`'s gust seed, `SIM_SEED + i` (wrapping within the seed's range).
fn seeded(params: &ParamSet, i: usize) -> ParamSet {
    let mut p = params.clone();
    let span = i64::from(i32::MAX) + 1;
    p.seed = ((i64::from(params.seed) + i as i64) % span) as i32;
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hover_start() -> Start {
        Start {
            altitude_m: 10.0,
            ..Start::default()
        }
    }

    fn gusty() -> ParamSet {
        let mut p = ParamSet::default();
        p.set_by_name("SIM_GUST_STD", ParamValue::Real(2.0))
            .unwrap();
        p
    }

    fn states(b: &Batch) -> Vec<f64> {
        let mut out = vec![0.0; b.len() * STATE_COLUMNS];
        b.states_into(&mut out);
        out
    }

    #[test]
    fn a_batch_flies_the_same_on_one_thread_as_on_two() {
        let fly = |threads| {
            let mut b = Batch::new(40, &gusty(), &hover_start(), Some(threads)).unwrap();
            b.apply_each(|i| EventAction::Position {
                north_m: Some(i as f64 * 0.1),
                east_m: None,
            });
            b.step(500);
            states(&b)
        };
        let one = fly(1);
        let two = fly(2);
        assert!(
            one.iter()
                .zip(&two)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        // The seeds differ: no two vehicles fly the same gusts.
        assert_ne!(
            one[1..STATE_COLUMNS],
            one[STATE_COLUMNS + 1..2 * STATE_COLUMNS]
        );
    }

    #[test]
    fn each_vehicle_flies_as_the_one_craft_it_is() {
        let mut b = Batch::new(3, &gusty(), &hover_start(), None).unwrap();
        let mut alone = Craft::new(&seeded(&gusty(), 2), &hover_start());
        let climb = EventAction::ClimbRate(1.0);
        b.apply(2, &climb);
        alone.apply(&climb);
        b.step(300);
        for _ in 0..300 {
            alone.step().unwrap();
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let s = states(&b);
        assert_eq!(bits(&s[2 * STATE_COLUMNS..]), bits(&alone.row().values()));
        b.reset(2, None, None);
        let fresh = Craft::new(&seeded(&gusty(), 2), &hover_start())
            .row()
            .values();
        assert_eq!(bits(&states(&b)[2 * STATE_COLUMNS..]), bits(&fresh));
    }

    #[test]
    fn a_bad_parameter_changes_nothing() {
        let mut b = Batch::new(2, &ParamSet::default(), &hover_start(), None).unwrap();
        let err = b
            .set_param("SV_PLATE_TRAVEL", ParamValue::Real(9.0))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("SV_PLATE_TRAVEL: "), "{err}");
        assert_eq!(b.params(), &ParamSet::default());
        assert!(matches!(
            Batch::new(0, &ParamSet::default(), &hover_start(), None),
            Err(BatchError::Empty)
        ));
    }
}
