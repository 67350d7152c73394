//! `svquad._core`: the Rust core for Python, a thin layer over [`svquad::lab`] and
//! [`svquad::scenario`].
//!
//! Converts Python values to the core's and its errors to Python exceptions with the core's
//! messages; holds no rule of its own. The GIL is released while Rust steps.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt};
use std::path::{Path, PathBuf};
use svquad::lab::{self, STATE_COLUMNS};
use svquad::params::{ParamError, ParamSet, ParamValue};
use svquad::scenario::{self as scen, COLUMNS, EventAction, Start};

create_exception!(
    _core,
    DivergedError,
    PyRuntimeError,
    "The vehicle's physics diverged: its state is no longer a flight (reset it)."
);

/// A refused value (a [`lab::LabError`], a [`svquad::scenario::rules::RuleError`], or words of
/// the binding's own) as Python's `ValueError`, in the same words.
fn value_error(why: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(why.to_string())
}

/// A Python number as a parameter value: an `int` stays an integer, a `float` a real.
fn param_value(name: &str, v: &Bound<'_, PyAny>) -> PyResult<ParamValue> {
    if v.is_instance_of::<PyBool>() {
        return Err(value_error(format!(
            "{name}: expected a number, got a bool"
        )));
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v.extract()?;
        return i32::try_from(i)
            .map(ParamValue::Int)
            .map_err(|_| value_error(format!("{name}: {i} is outside the 32-bit range")));
    }
    v.extract::<f64>()
        .map(ParamValue::Real)
        .map_err(|_| value_error(format!("{name}: expected a number")))
}

fn overrides(params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, ParamValue)>> {
    let mut out = Vec::new();
    if let Some(d) = params {
        for (k, v) in d.iter() {
            let name: String = k
                .extract()
                .map_err(|_| value_error("parameter names are strings"))?;
            let value = param_value(&name, &v)?;
            out.push((name, value));
        }
    }
    Ok(out)
}

fn make_params(
    model: Option<&str>,
    params: Option<&Bound<'_, PyDict>>,
    seed: Option<i64>,
) -> PyResult<ParamSet> {
    lab::params_from(model, &overrides(params)?, seed).map_err(value_error)
}

/// A start from a dict with any of `north_m`, `east_m`, `altitude_m`, `yaw_rad`, `ep1_m`,
/// `ep2_m` (the rest at 0).
fn make_start(start: Option<&Bound<'_, PyDict>>) -> PyResult<Start> {
    let mut s = Start::new(0.0, 0.0, 0.0, 0.0, [0.0; 2], "start");
    if let Some(d) = start {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let x: f64 = v
                .extract()
                .map_err(|_| value_error(format!("start {key}: expected a number")))?;
            match key.as_str() {
                "north_m" => s.north_m = x,
                "east_m" => s.east_m = x,
                "altitude_m" => s.altitude_m = x,
                "yaw_rad" => s.yaw_rad = x,
                "ep1_m" => s.plates_m[0] = x,
                "ep2_m" => s.plates_m[1] = x,
                other => {
                    return Err(value_error(format!(
                        "start has no {other}; it takes north_m, east_m, altitude_m, yaw_rad, \
                         ep1_m, ep2_m"
                    )));
                }
            }
        }
    }
    Ok(s)
}

/// A scenario's error as Python's: a file that cannot be read is an `OSError`
/// (`FileNotFoundError` when it is missing), a divergence a `DivergedError`, the rest
/// `ValueError`; each with the message `svquad scenario` prints.
fn scenario_error(e: scen::ScenarioError) -> PyErr {
    match &e {
        scen::ScenarioError::Read { source, .. }
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            pyo3::exceptions::PyFileNotFoundError::new_err(e.to_string())
        }
        scen::ScenarioError::Read { .. } => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        scen::ScenarioError::Diverged(_) => DivergedError::new_err(e.to_string()),
        _ => value_error(e.to_string()),
    }
}

fn diverged(d: svquad::model::Divergence) -> PyErr {
    DivergedError::new_err(d.to_string())
}

/// The names of a state's values: the trace's columns but `open_loop`, in its order.
#[pyfunction]
fn columns() -> Vec<&'static str> {
    COLUMNS[..STATE_COLUMNS].to_vec()
}

/// One vehicle flown from Python.
#[pyclass(module = "svquad._core")]
struct Sim {
    inner: lab::Sim,
}

#[pymethods]
impl Sim {
    #[new]
    #[pyo3(signature = (model = "paper", params = None, seed = None, start = None))]
    fn new(
        model: Option<&str>,
        params: Option<&Bound<'_, PyDict>>,
        seed: Option<i64>,
        start: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Sim> {
        let p = make_params(model, params, seed)?;
        let inner = lab::Sim::new(p, make_start(start)?).map_err(value_error)?;
        Ok(Sim { inner })
    }

    /// Starts over (from `start` if given, else the last start; `seed` as `SIM_SEED`).
    #[pyo3(signature = (seed = None, start = None))]
    fn reset(&mut self, seed: Option<i64>, start: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let start = start.map(|s| make_start(Some(s))).transpose()?;
        self.inner.reset(start, seed).map_err(value_error)
    }

    /// `n` fixed steps (the GIL released).
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        let inner = &mut self.inner;
        py.detach(|| inner.step(n)).map_err(diverged)
    }

    /// `seconds` of simulated time, rounded to whole steps.
    fn run_for(&mut self, py: Python<'_>, seconds: f64) -> PyResult<()> {
        let n = self.inner.steps_in(seconds).map_err(value_error)?;
        self.step(py, n)
    }

    /// Simulated time, s.
    #[getter]
    fn time_s(&self) -> f64 {
        self.inner.craft().flight_loop().state().time_s
    }

    /// The fixed step, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.inner.dt_s()
    }

    /// Steps since the start.
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.craft().steps()
    }

    /// The state: a float array named by `svquad.COLUMNS`, in the trace's units.
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.state().to_vec().into_pyarray(py)
    }

    /// What the vehicle knows of its state, as `state()`: its estimate when it flies on
    /// sensors and an estimator (`EKF2_EN` 1), else the truth.
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.estimate().to_vec().into_pyarray(py)
    }

    /// The state as a dict of column name to value.
    fn state_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in COLUMNS.iter().zip(self.inner.state()) {
            d.set_item(*k, v)?;
        }
        Ok(d)
    }

    /// Go to and hold a position (an axis not given keeps its target), m.
    #[pyo3(signature = (north_m = None, east_m = None, altitude_m = None))]
    fn position(
        &mut self,
        north_m: Option<f64>,
        east_m: Option<f64>,
        altitude_m: Option<f64>,
    ) -> PyResult<()> {
        if let Some(a) = altitude_m {
            lab::check_action(self.inner.params(), &EventAction::Altitude(a))
                .map_err(value_error)?;
        }
        self.apply(EventAction::Position { north_m, east_m })?;
        altitude_m.map_or(Ok(()), |a| self.apply(EventAction::Altitude(a)))
    }

    /// Fly a horizontal velocity, m/s (and a climb rate, m/s up, if given).
    #[pyo3(signature = (north_mps, east_mps, climb_rate_mps = None))]
    fn velocity(
        &mut self,
        north_mps: f64,
        east_mps: f64,
        climb_rate_mps: Option<f64>,
    ) -> PyResult<()> {
        if let Some(c) = climb_rate_mps {
            lab::check_action(self.inner.params(), &EventAction::ClimbRate(c))
                .map_err(value_error)?;
        }
        self.apply(EventAction::Velocity {
            north_mps,
            east_mps,
        })?;
        climb_rate_mps.map_or(Ok(()), |c| self.apply(EventAction::ClimbRate(c)))
    }

    /// Hold a roll and pitch, rad (no position loop: the vehicle drifts).
    fn attitude(&mut self, roll_rad: f64, pitch_rad: f64) -> PyResult<()> {
        self.apply(EventAction::Attitude {
            roll_rad,
            pitch_rad,
        })
    }

    /// Fly roll and pitch body rates, rad/s.
    fn rates(&mut self, roll_radps: f64, pitch_radps: f64) -> PyResult<()> {
        self.apply(EventAction::Rates {
            roll_radps,
            pitch_radps,
        })
    }

    /// Hold an altitude above home, m.
    fn altitude(&mut self, altitude_m: f64) -> PyResult<()> {
        self.apply(EventAction::Altitude(altitude_m))
    }

    /// Fly a climb rate, m/s (positive up).
    fn climb_rate(&mut self, climb_rate_mps: f64) -> PyResult<()> {
        self.apply(EventAction::ClimbRate(climb_rate_mps))
    }

    /// Command each motor's collective thrust, N (no altitude loop).
    fn collective(&mut self, thrust_n: f64) -> PyResult<()> {
        self.apply(EventAction::Collective(thrust_n))
    }

    /// Hold a heading, rad.
    fn yaw(&mut self, yaw_rad: f64) -> PyResult<()> {
        self.apply(EventAction::Yaw(yaw_rad))
    }

    /// Turn at a yaw rate, rad/s.
    fn yaw_rate(&mut self, yaw_rate_radps: f64) -> PyResult<()> {
        self.apply(EventAction::YawRate(yaw_rate_radps))
    }

    /// Open loop: these four motor thrusts, N (1 front, 2 right, 3 rear, 4 left).
    fn thrusts(&mut self, thrust_n: [f64; 4]) -> PyResult<()> {
        self.apply(EventAction::Thrusts(thrust_n))
    }

    /// Give the motors back to the controller.
    fn closed_loop(&mut self) -> PyResult<()> {
        self.apply(EventAction::ClosedLoop)
    }

    /// Move the plates to these setpoints, m (manual plate mode; one not given keeps its).
    #[pyo3(signature = (ep1_m = None, ep2_m = None))]
    fn plates(&mut self, ep1_m: Option<f64>, ep2_m: Option<f64>) -> PyResult<()> {
        self.apply(EventAction::Plates { ep1_m, ep2_m })
    }

    /// Switch the plate mode: "manual", "assist" or "locked".
    fn plate_mode(&mut self, mode: &str) -> PyResult<()> {
        let m = lab::plate_mode(mode).map_err(value_error)?;
        self.apply(EventAction::PlateMode(m))
    }

    /// A parameter's value by name.
    fn param(&self, name: &str) -> PyResult<f64> {
        self.inner.param(name).map_err(value_error)
    }

    /// Sets a parameter by name, with its declared range; returns the value taken.
    fn set_param(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
        let v = param_value(name, value)?;
        self.inner.set_param(name, v).map_err(value_error)
    }

    /// The parameters that differ from their defaults.
    fn changed_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.inner.params().changed() {
            d.set_item(k, v.as_f64())?;
        }
        Ok(d)
    }
}

impl Sim {
    fn apply(&mut self, action: EventAction) -> PyResult<()> {
        self.inner.apply(&action).map_err(value_error)
    }
}

/// `n` vehicles stepped together in Rust on every core.
#[pyclass(module = "svquad._core")]
struct Batch {
    inner: lab::Batch,
}

fn rows_of<const K: usize>(
    what: &str,
    a: &PyArrayLike2<'_, f64, AllowTypeChange>,
    n: usize,
) -> PyResult<Vec<[f64; K]>> {
    let v = a.as_array();
    if v.shape() != [n, K] {
        return Err(value_error(format!(
            "{what}: expected an array of shape ({n}, {K}), got {:?}",
            v.shape()
        )));
    }
    Ok(v.rows()
        .into_iter()
        .map(|r| std::array::from_fn(|j| r[j]))
        .collect())
}

fn column_of(
    what: &str,
    a: &PyArrayLike1<'_, f64, AllowTypeChange>,
    n: usize,
) -> PyResult<Vec<f64>> {
    let v = a.as_array();
    if v.len() != n {
        return Err(value_error(format!(
            "{what}: expected {n} values (one per vehicle), got {}",
            v.len()
        )));
    }
    Ok(v.to_vec())
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (n, model = "paper", params = None, seed = None, start = None, threads = None))]
    fn new(
        n: usize,
        model: Option<&str>,
        params: Option<&Bound<'_, PyDict>>,
        seed: Option<i64>,
        start: Option<&Bound<'_, PyDict>>,
        threads: Option<usize>,
    ) -> PyResult<Batch> {
        let p = make_params(model, params, seed)?;
        let s = make_start(start)?;
        lab::check_start(&p, &s).map_err(value_error)?;
        let inner = lab::Batch::new(n, &p, &s, threads).map_err(|e| value_error(e.to_string()))?;
        Ok(Batch { inner })
    }

    /// Number of vehicles.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// `n` fixed steps of every vehicle (the GIL released); a vehicle whose physics
    /// diverged stays where it was (see `diverged()`).
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) {
        let inner = &mut self.inner;
        py.detach(|| inner.step(n));
    }

    /// Every vehicle's state: an (n, len(COLUMNS)) float array.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.rows(py, lab::Batch::states_into)
    }

    /// What every vehicle knows of its state, as `state()`: its estimate when it flies on
    /// sensors and an estimator (`EKF2_EN` 1), else the truth.
    fn estimate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.rows(py, lab::Batch::estimates_into)
    }

    /// Which vehicles' physics diverged (a bool per vehicle).
    fn diverged(&self) -> Vec<bool> {
        (0..self.inner.len())
            .map(|i| self.inner.divergence(i).is_some())
            .collect()
    }

    /// Puts the vehicles `indices` (all when None) back at their start, or at `start` (a
    /// dict, as `Batch(start=…)`), or each at its row of `positions`, a (len(indices), 3)
    /// array of north, east and altitude, m; `seeds` gives each its gust seed.
    #[pyo3(signature = (indices = None, start = None, positions = None, seeds = None))]
    fn reset(
        &mut self,
        indices: Option<Vec<usize>>,
        start: Option<&Bound<'_, PyDict>>,
        positions: Option<PyArrayLike2<'_, f64, AllowTypeChange>>,
        seeds: Option<Vec<i64>>,
    ) -> PyResult<()> {
        let n = self.inner.len();
        let indices = indices.unwrap_or_else(|| (0..n).collect());
        if let Some(bad) = indices.iter().find(|&&i| i >= n) {
            return Err(value_error(format!(
                "vehicle {bad}: the batch has vehicles 0 to {}",
                n - 1
            )));
        }
        let base = start.map(|s| make_start(Some(s))).transpose()?;
        let positions = positions
            .map(|p| rows_of::<3>("positions", &p, indices.len()))
            .transpose()?;
        if let Some(s) = &seeds
            && s.len() != indices.len()
        {
            return Err(value_error(format!(
                "{} seeds for {} vehicles",
                s.len(),
                indices.len()
            )));
        }
        let mut starts = Vec::with_capacity(indices.len());
        for (k, &i) in indices.iter().enumerate() {
            let mut s = base.clone().unwrap_or_else(|| self.inner.start(i).clone());
            if let Some(p) = &positions {
                [s.north_m, s.east_m, s.altitude_m] = p[k];
            }
            lab::check_start(self.inner.params(), &s)
                .map_err(|source| value_error(lab::LabError::Vehicle { vehicle: i, source }))?;
            starts.push(s);
        }
        let mut seed_of = Vec::with_capacity(indices.len());
        for s in seeds.iter().flatten() {
            seed_of.push(Some(
                i32::try_from(*s)
                    .ok()
                    .filter(|s| *s >= 0)
                    .ok_or_else(|| value_error(lab::LabError::SeedOutOfRange(*s)))?,
            ));
        }
        for (k, (&i, s)) in indices.iter().zip(&starts).enumerate() {
            self.inner
                .reset(i, Some(s), seed_of.get(k).copied().flatten());
        }
        Ok(())
    }

    /// Position targets, an (n, 2) array of north and east, m, or (n, 3) with altitude.
    fn position(&mut self, targets: PyArrayLike2<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let n = self.inner.len();
        let shape = targets.as_array().shape().to_vec();
        if shape == [n, 3] {
            let rows = rows_of::<3>("position", &targets, n)?;
            let altitudes: Vec<EventAction> =
                rows.iter().map(|r| EventAction::Altitude(r[2])).collect();
            let positions: Vec<EventAction> = rows
                .iter()
                .map(|r| EventAction::Position {
                    north_m: Some(r[0]),
                    east_m: Some(r[1]),
                })
                .collect();
            return self
                .inner
                .command_all(&[&altitudes, &positions])
                .map_err(value_error);
        }
        self.each_row("position", &targets, |[north, east]| {
            EventAction::Position {
                north_m: Some(north),
                east_m: Some(east),
            }
        })
    }

    /// Horizontal velocities, an (n, 2) array of north and east, m/s.
    fn velocity(&mut self, v: PyArrayLike2<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_row("velocity", &v, |[north_mps, east_mps]| {
            EventAction::Velocity {
                north_mps,
                east_mps,
            }
        })
    }

    /// Roll and pitch, an (n, 2) array, rad.
    fn attitude(&mut self, a: PyArrayLike2<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_row("attitude", &a, |[roll_rad, pitch_rad]| {
            EventAction::Attitude {
                roll_rad,
                pitch_rad,
            }
        })
    }

    /// Roll and pitch rates, an (n, 2) array, rad/s.
    fn rates(&mut self, a: PyArrayLike2<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_row("rates", &a, |[roll_radps, pitch_radps]| {
            EventAction::Rates {
                roll_radps,
                pitch_radps,
            }
        })
    }

    /// Altitudes, one per vehicle, m.
    fn altitude(&mut self, a: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_value("altitude", &a, EventAction::Altitude)
    }

    /// Climb rates, one per vehicle, m/s up.
    fn climb_rate(&mut self, a: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_value("climb_rate", &a, EventAction::ClimbRate)
    }

    /// Collective thrust per motor, one per vehicle, N.
    fn collective(&mut self, a: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_value("collective", &a, EventAction::Collective)
    }

    /// Headings, one per vehicle, rad.
    fn yaw(&mut self, a: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_value("yaw", &a, EventAction::Yaw)
    }

    /// Yaw rates, one per vehicle, rad/s.
    fn yaw_rate(&mut self, a: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_value("yaw_rate", &a, EventAction::YawRate)
    }

    /// Plate setpoints, an (n, 2) array of EP1 and EP2, m (manual plate mode).
    fn plates(&mut self, a: PyArrayLike2<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_row("plates", &a, |[ep1, ep2]| EventAction::Plates {
            ep1_m: Some(ep1),
            ep2_m: Some(ep2),
        })
    }

    /// Open-loop motor thrusts, an (n, 4) array, N.
    fn thrusts(&mut self, a: PyArrayLike2<'_, f64, AllowTypeChange>) -> PyResult<()> {
        self.each_row("thrusts", &a, EventAction::Thrusts)
    }

    /// Give every vehicle's motors back to its controller.
    fn closed_loop(&mut self) -> PyResult<()> {
        self.command(vec![EventAction::ClosedLoop; self.inner.len()])
    }

    /// Switch every vehicle's plate mode: "manual", "assist" or "locked".
    fn plate_mode(&mut self, mode: &str) -> PyResult<()> {
        let m = lab::plate_mode(mode).map_err(value_error)?;
        self.command(vec![EventAction::PlateMode(m); self.inner.len()])
    }

    /// A parameter's value by name.
    fn param(&self, name: &str) -> PyResult<f64> {
        self.inner
            .params()
            .get_by_name(name)
            .map(ParamValue::as_f64)
            .ok_or_else(|| value_error(ParamError::Unknown(name.to_string())))
    }

    /// Sets a parameter on every vehicle; returns the value taken.
    fn set_param(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
        let v = param_value(name, value)?;
        self.inner
            .set_param(name, v)
            .map(ParamValue::as_f64)
            .map_err(value_error)
    }
}

impl Batch {
    /// An (n, len(COLUMNS)) array filled by `fill` (the GIL released).
    fn rows<'py>(
        &self,
        py: Python<'py>,
        fill: fn(&lab::Batch, &mut [f64]),
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.len();
        let inner = &self.inner;
        let flat = py.detach(|| {
            let mut out = vec![0.0; n * STATE_COLUMNS];
            fill(inner, &mut out);
            out
        });
        let a = Array2::from_shape_vec((n, STATE_COLUMNS), flat)
            .map_err(|e| value_error(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    fn command(&mut self, actions: Vec<EventAction>) -> PyResult<()> {
        self.inner.command(&actions).map_err(value_error)
    }

    /// Each vehicle holds the action its row of the (n, K) array `a` makes.
    fn each_row<const K: usize>(
        &mut self,
        what: &str,
        a: &PyArrayLike2<'_, f64, AllowTypeChange>,
        action: impl Fn([f64; K]) -> EventAction,
    ) -> PyResult<()> {
        let rows = rows_of::<K>(what, a, self.inner.len())?;
        self.command(rows.into_iter().map(action).collect())
    }

    /// Each vehicle holds the action its value of the (n,) array `a` makes.
    fn each_value(
        &mut self,
        what: &str,
        a: &PyArrayLike1<'_, f64, AllowTypeChange>,
        action: impl Fn(f64) -> EventAction,
    ) -> PyResult<()> {
        let values = column_of(what, a, self.inner.len())?;
        self.command(values.into_iter().map(action).collect())
    }
}

/// Runs the scenario file at `path` (its `[params]` over the defaults, then the file
/// `params_file` if given, as `svquad scenario --params`) and returns its trace: a dict of
/// column name to array, `open_loop` as bools.
#[pyfunction]
#[pyo3(signature = (path, params_file = None))]
fn run_scenario<'py>(
    py: Python<'py>,
    path: PathBuf,
    params_file: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let trace = py
        .detach(|| scen::run_path(&path, params_file.as_deref()))
        .map_err(scenario_error)?;
    let d = PyDict::new(py);
    for (j, name) in COLUMNS[..STATE_COLUMNS].iter().enumerate() {
        let col: Vec<f64> = trace.rows.iter().map(|r| r.values()[j]).collect();
        d.set_item(*name, col.into_pyarray(py))?;
    }
    let open: Vec<bool> = trace.rows.iter().map(|r| r.open_loop).collect();
    d.set_item(COLUMNS[STATE_COLUMNS], numpy::PyArray1::from_vec(py, open))?;
    Ok(d)
}

/// One run's result as Python holds it: (run, metrics, simulated seconds, status).
type ResultRow = (usize, Vec<f64>, f64, String);

/// A sweep, read from its texts so that any machine can fly its runs.
#[pyclass(module = "svquad._core")]
struct SweepPlan {
    inner: lab::Sweep,
    texts: [String; 4],
}

/// The texts a sweep file and its scenario are made of: (text, origin, scenario text,
/// scenario origin), what `SweepPlan` takes on a machine that has neither file.
#[pyfunction]
fn sweep_texts(path: PathBuf) -> PyResult<(String, String, String, String)> {
    let read = |p: &Path| {
        svquad::textfile::read(p)
            .map_err(|e| value_error(format!("cannot read {}: {e}", p.display())))
    };
    let text = read(&path)?;
    // Reading the whole sweep checks it and finds its scenario.
    let sweep = lab::Sweep::from_path(&path).map_err(|e| value_error(e.to_string()))?;
    let scenario = path
        .parent()
        .unwrap_or(Path::new(""))
        .join(&sweep.scenario_path);
    Ok((
        text,
        path.display().to_string(),
        read(&scenario)?,
        scenario.display().to_string(),
    ))
}

#[pymethods]
impl SweepPlan {
    #[new]
    fn new(
        text: String,
        origin: String,
        scenario_text: String,
        scenario_origin: String,
    ) -> PyResult<SweepPlan> {
        let inner = lab::Sweep::from_texts(&text, &origin, &scenario_text, &scenario_origin)
            .map_err(|e| value_error(e.to_string()))?;
        Ok(SweepPlan {
            inner,
            texts: [text, origin, scenario_text, scenario_origin],
        })
    }

    /// The texts it was made of, to make it again elsewhere.
    fn texts(&self) -> (String, String, String, String) {
        let [a, b, c, d] = self.texts.clone();
        (a, b, c, d)
    }

    /// Number of runs.
    fn __len__(&self) -> usize {
        self.inner.runs.len()
    }

    /// The summary table's column names.
    fn header(&self) -> Vec<String> {
        lab::header(&self.inner)
    }

    /// `key = value, …` of a run.
    fn describe(&self, run: usize) -> PyResult<String> {
        if run >= self.inner.runs.len() {
            return Err(value_error(format!("no run {run}")));
        }
        Ok(self.inner.describe(run))
    }

    /// Flies runs `start` to `stop` (not included) on `jobs` threads (all cores when None),
    /// the GIL released; returns their results as (run, metrics, sim_s, status) tuples.
    #[pyo3(signature = (start, stop, jobs = None))]
    fn run_chunk(
        &self,
        py: Python<'_>,
        start: usize,
        stop: usize,
        jobs: Option<usize>,
    ) -> PyResult<Vec<ResultRow>> {
        let sweep = &self.inner;
        let results = py
            .detach(|| lab::run_range(sweep, start..stop, jobs, &|| ()))
            .map_err(|e| value_error(e.to_string()))?;
        Ok(results
            .into_iter()
            .map(|r| (r.run, r.metrics, r.sim_s, r.status))
            .collect())
    }

    /// The summary table (CSV) of these results, in run order.
    fn table_csv(&self, results: Vec<ResultRow>) -> PyResult<String> {
        Ok(lab::table_csv(&self.inner, &self.results(results)?))
    }

    /// Writes the table and the plots into `out_dir`; returns the files written.
    fn write(&self, results: Vec<ResultRow>, out_dir: PathBuf) -> PyResult<Vec<String>> {
        let results = self.results(results)?;
        let files = lab::write_files(&self.inner, &results, &out_dir)
            .map_err(|e| value_error(format!("{e:#}")))?;
        Ok(files.iter().map(|p| p.display().to_string()).collect())
    }
}

impl SweepPlan {
    fn results(&self, results: Vec<ResultRow>) -> PyResult<Vec<lab::RunResult>> {
        let mut out: Vec<lab::RunResult> = results
            .into_iter()
            .map(|(run, metrics, sim_s, status)| lab::RunResult {
                run,
                metrics,
                sim_s,
                status,
                rows: None,
            })
            .collect();
        out.sort_by_key(|r| r.run);
        for r in &out {
            if r.run >= self.inner.runs.len() || r.metrics.len() != self.inner.metrics.len() {
                return Err(value_error(format!(
                    "result of run {} does not belong to this sweep",
                    r.run
                )));
            }
        }
        Ok(out)
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Sim>()?;
    m.add_class::<Batch>()?;
    m.add_class::<SweepPlan>()?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_texts, m)?)?;
    m.add("DivergedError", m.py().get_type::<DivergedError>())?;
    m.add("STATE_COLUMNS", STATE_COLUMNS)?;
    Ok(())
}
