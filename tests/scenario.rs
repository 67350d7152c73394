//! The headless scenario runner, end to end: files in, `trace.csv` and `plot.svg` out, and
//! the paper's qualitative results (its section 7) checked on the traces it produces.

use std::fs;
use std::path::{Path, PathBuf};
use svquad::params::ParamSet;
use svquad::scenario::{self, Row, RunOptions, Scenario, ScenarioError, Trace};

fn paper_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper")
}

fn paper_file(name: &str) -> PathBuf {
    paper_dir().join(format!("{name}.toml"))
}

fn load(path: &Path) -> Scenario {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Scenario::from_toml_str(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs one of the paper scenarios through the library.
fn paper(name: &str) -> Trace {
    scenario::run(&load(&paper_file(name)), &ParamSet::headless()).unwrap_or_else(|e| panic!("{e}"))
}

fn at(trace: &Trace, t_s: f64) -> Row {
    *trace.at(t_s).expect("the trace has rows")
}

fn max_by(trace: &Trace, from_s: f64, f: impl Fn(&Row) -> f64) -> f64 {
    trace
        .rows
        .iter()
        .filter(|r| r.t_s >= from_s)
        .map(f)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn min_by(trace: &Trace, from_s: f64, f: impl Fn(&Row) -> f64) -> f64 {
    -max_by(trace, from_s, |r| -f(r))
}

// --- Files, determinism and errors --------------------------------------------------------

#[test]
fn the_same_scenario_twice_gives_byte_identical_outputs() {
    let file = paper_file("roll_06_ep1_plus14");
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let sa = scenario::run_file(&file, a.path(), None, &RunOptions::default()).unwrap();
    let sb = scenario::run_file(&file, b.path(), None, &RunOptions::default()).unwrap();
    assert_eq!((sa.steps, sa.rows), (sb.steps, sb.rows));
    for name in [scenario::TRACE_FILE, scenario::PLOT_FILE] {
        let (x, y) = (
            fs::read(a.path().join(name)).unwrap(),
            fs::read(b.path().join(name)).unwrap(),
        );
        assert!(!x.is_empty() && x == y, "{name} differs between two runs");
    }
}

/// Runs `text` as a scenario file and returns its trace as (header, rows of text fields).
fn trace_text(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    fs::write(&file, text).unwrap();
    let summary =
        scenario::run_file(&file, &dir.path().join("out"), None, &RunOptions::default()).unwrap();
    let csv = fs::read_to_string(summary.trace_csv).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn output_decimals_sets_the_places_of_every_real_and_the_plate_velocities_are_traced() {
    let body = "duration_s = 2\noutput_rate_hz = 1000\n[start]\naltitude_m = 10\n\
                [[event]]\nt_s = 0.5\nplates = { ep1_m = 0.1, ep2_m = -0.05 }\n";
    let (header, six) = trace_text(body);
    let (header9, nine) = trace_text(&format!("output_decimals = 9\n{body}"));
    assert_eq!(header, header9);
    assert_eq!(six.len(), nine.len());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let real = |f: &str| f.parse::<f64>().unwrap();
    for (a, b) in six.iter().zip(&nine) {
        for (i, (x, y)) in a.iter().zip(b).enumerate().take(header.len() - 1) {
            // A setpoint the run does not fly is NaN in both.
            if x == "NaN" || y == "NaN" {
                assert_eq!(x, y, "column {}", header[i]);
                continue;
            }
            let places = |f: &str| f.split_once('.').map_or(0, |(_, d)| d.len());
            assert_eq!((places(x), places(y)), (6, 9), "column {}", header[i]);
            // The same run, written with more places: the six-place text is the nine-place
            // value rounded.
            assert!((real(x) - real(y)).abs() <= 0.5e-6 + 1e-12, "{x} vs {y}");
        }
    }
    // Each plate's velocity column is the rate of its position column.
    for (plate, vel) in [("ep1_m", "ep1_vel_mps"), ("ep2_m", "ep2_vel_mps")] {
        let (p, v) = (col(plate), col(vel));
        let mut moved = 0.0f64;
        for w in nine.windows(2) {
            let dp = real(&w[1][p]) - real(&w[0][p]);
            let trapezoid = 0.5e-3 * (real(&w[0][v]) + real(&w[1][v]));
            assert!(
                (dp - trapezoid).abs() < 1e-6,
                "{plate} at {}: {dp} vs {trapezoid}",
                w[1][0]
            );
            moved = moved.max(real(&w[1][p]).abs());
        }
        assert!(moved > 0.04, "{plate} never moved");
    }
}

#[test]
fn the_trace_has_the_documented_columns_and_the_plot_has_labelled_panels() {
    let out = tempfile::tempdir().unwrap();
    let nested = out.path().join("a/b");
    let summary = scenario::run_file(
        &paper_file("ep1_step_10cm"),
        &nested,
        None,
        &RunOptions::default(),
    )
    .unwrap();
    let csv = fs::read_to_string(&summary.trace_csv).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap_or_default();
    assert!(header.starts_with(
        "t_s,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,roll_rad,pitch_rad,yaw_rad,p_radps,q_radps,r_radps,\
         ep1_m,ep2_m,t1_n,t2_n,t3_n,t4_n,com_x_m,com_y_m,"
    ));
    let columns = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len() as u64, summary.rows);
    assert_eq!(rows.len(), 501, "10 s at 50 Hz, both ends included");
    assert!(rows.iter().all(|r| r.split(',').count() == columns));
    assert!(rows[0].starts_with("0.000000,"));
    assert!(rows[500].starts_with("10.000000,"));
    assert!(summary.real_time_factor > 1.0, "{summary}");

    let svg = fs::read_to_string(&summary.plot_svg).unwrap();
    for label in [
        "Position",
        "Attitude",
        "Plates",
        "Motor thrusts",
        "time (s)",
        "EP1",
        "altitude target",
    ] {
        assert!(svg.contains(label), "plot.svg lacks '{label}'");
    }
    // Nothing half-written is left behind.
    let names: Vec<String> = fs::read_dir(&nested)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

/// An output folder in `dir` holding a trace and a plot from an earlier run.
fn folder_with_earlier_outputs(dir: &Path) -> PathBuf {
    let out = dir.join("out");
    fs::create_dir_all(&out).unwrap();
    fs::write(out.join("trace.csv"), "earlier trace").unwrap();
    fs::write(out.join("plot.svg"), "earlier plot").unwrap();
    out
}

/// `out` holds the earlier run's outputs, unchanged, and nothing else.
fn assert_earlier_outputs_kept(out: &Path) {
    assert_eq!(
        fs::read_to_string(out.join("trace.csv")).unwrap(),
        "earlier trace"
    );
    assert_eq!(
        fs::read_to_string(out.join("plot.svg")).unwrap(),
        "earlier plot"
    );
    assert_eq!(fs::read_dir(out).unwrap().count(), 2, "stray files in out");
}

/// Writes `text` as a scenario, runs it into a folder holding earlier outputs, and returns
/// the error after checking that the folder was left as it was.
fn failing_run(text: &str, overlay: Option<&str>) -> (ScenarioError, String) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    fs::write(&file, text).unwrap();
    let overlay_path = dir.path().join("overlay.params");
    if let Some(o) = overlay {
        fs::write(&overlay_path, o).unwrap();
    }
    let out = folder_with_earlier_outputs(dir.path());
    let err = scenario::run_file(
        &file,
        &out,
        overlay.map(|_| overlay_path.as_path()),
        &RunOptions::default(),
    )
    .expect_err("the scenario should be rejected");
    assert_earlier_outputs_kept(&out);
    (err, file.display().to_string())
}

fn assert_line(text: &str, line: usize, wanted: &[&str]) {
    let (err, path) = failing_run(text, None);
    let msg = err.to_string();
    assert_eq!(
        err.location().and_then(|l| l.line()),
        Some(line),
        "wrong line in: {msg}"
    );
    assert!(msg.starts_with(&format!("{path}:{line}:")), "{msg}");
    for w in wanted {
        assert!(msg.contains(w), "'{w}' missing from: {msg}");
    }
}

const HEAD: &str = "duration_s = 10\nmodel = \"paper\"\n\n[start]\naltitude_m = 10\n";

#[test]
fn an_unknown_key_is_reported_at_its_line_with_the_expected_keys() {
    let text = format!("{HEAD}\n[[event]]\nt_s = 1\naltitud_m = 3\n");
    assert_line(&text, 9, &["altitud_m", "altitude_m"]);
    assert_line("duration_s = 3\nduraton_s = 4\n", 2, &["duraton_s"]);
    let text = format!("{HEAD}\n[[event]]\nt_s = 1\nattitude = {{ rol_rad = 0.2 }}\n");
    assert_line(&text, 9, &["rol_rad", "roll_rad"]);
}

#[test]
fn a_bad_value_is_reported_at_its_line() {
    assert_line("duration_s = -5\n", 1, &["positive"]);
    assert_line("\nduration_s = nan\n", 2, &["finite"]);
    assert_line(
        "\n\nduration_s = 1e12\n",
        3,
        &["at most 1e9 s", "1000000000000"],
    );
    // Checked against SIM_RATE_HZ once the parameters are known, and still at its line.
    assert_line(
        "duration_s = 1\noutput_rate_hz = 800\n[params]\nSIM_RATE_HZ = 500\n",
        2,
        &["output_rate_hz = 800", "SIM_RATE_HZ = 500"],
    );
    assert_line(
        &format!("{HEAD}\n[[event]]\nt_s = 1\nplate_mode = \"sideways\"\n"),
        9,
        &["sideways", "assist"],
    );
    assert_line(
        "duration_s = 2\nmodel = \"rigid\"\n",
        2,
        &["rigid", "multibody"],
    );
    assert_line(
        "duration_s = 2\noutput_decimals = 13\n",
        2,
        &["output_decimals", "0 to 12", "13"],
    );
    assert_line(
        "duration_s = 2\noutput_decimals = -1\n",
        2,
        &["output_decimals"],
    );
    assert_line("duration_s = 2\noutput_decimals = 9.5\n", 2, &["integer"]);
    assert_line(
        &format!("{HEAD}\n[[event]]\nt_s = 1\nyaw_rad = \"north\"\n"),
        9,
        &["yaw_rad"],
    );
    // Parameters are checked against their declaration.
    assert_line(
        "duration_s = 2\n[params]\nSV_PLATE_TRAVEL = 7\n",
        3,
        &["SV_PLATE_TRAVEL", "outside"],
    );
    assert_line(
        "duration_s = 2\n[params]\nSV_NO_SUCH = 7\n",
        3,
        &["SV_NO_SUCH"],
    );
    // Values each in range can still break a rule together: the later line is named.
    assert_line(
        "duration_s = 2\n[params]\nSV_THR_MIN = 10\nSV_THR_MAX = 5\n",
        4,
        &["SV_THR_MIN (10) must be at most SV_THR_MAX (5)"],
    );
    assert_line(
        "duration_s = 2\n[params]\nBAT_LOW_THR = 0.06\n",
        3,
        &["BAT_CRIT_THR (0.07) must be below BAT_LOW_THR (0.06)"],
    );
    // A commanded thrust beyond the motor limit names the parameter that sets it.
    assert_line(
        &format!("{HEAD}\n[[event]]\nt_s = 1\nthrusts_n = [15, 15, 15, 15]\n"),
        9,
        &["SV_THR_MAX"],
    );
    assert_line(
        &format!("{HEAD}\n[[event]]\nt_s = 1\nplates = {{ ep1_m = 0.3 }}\n"),
        9,
        &["travel"],
    );
    // The start's plates, each at its own line.
    assert_line(
        "duration_s = 2\n[start]\naltitude_m = 10\nep1_m = 0.05\nyaw_rad = 0\nep2_m = 0.3\n",
        6,
        &["plate position 0.3 m"],
    );
    // A yaw rate no setpoint may ask for saturates the mixer and climbs.
    assert_line(
        &format!("{HEAD}\n[[event]]\nt_s = 1\nyaw_rate_radps = 1000\n"),
        9,
        &["yaw_rate_radps = 1000 is beyond ±50 rad/s"],
    );
    assert_line(
        &format!("{HEAD}\n[[event]]\nt_s = 1\naltitude_m = -5\n"),
        9,
        &["below the ground, got -5"],
    );
    // Named choices say which names there are, whatever was written instead.
    assert_line(
        "duration_s = 2\nmodel = 1\n",
        2,
        &["model must be \"paper\" or \"multibody\", got 1"],
    );
    assert_line(
        "duration_s = 2\nmodel = { multibody = {} }\n",
        2,
        &["model must be"],
    );
    assert_line(
        &format!("{HEAD}\n[[event]]\nt_s = 1\nplate_mode = 2\n"),
        9,
        &["plate_mode must be \"manual\" or \"assist\" or \"locked\", got 2"],
    );
    // One bracket pair instead of two.
    assert_line(
        &format!("{HEAD}\n[event]\nt_s = 1\nyaw_rad = 1\n"),
        7,
        &["written [[event]] (two brackets)"],
    );
}

#[test]
fn errors_found_once_the_parameters_are_known_show_their_line_too() {
    for (text, line) in [
        (
            "duration_s = 2\n[params]\nSV_THR_MIN = 10\nSV_THR_MAX = 5\n",
            "4 | SV_THR_MAX = 5",
        ),
        (
            "duration_s = 1\noutput_rate_hz = 300\n",
            "2 | output_rate_hz = 300",
        ),
        (
            "duration_s = 2\n[params]\nSV_PLATE_TRAVEL = 7\n",
            "3 | SV_PLATE_TRAVEL = 7",
        ),
    ] {
        let (err, _) = failing_run(text, None);
        let msg = err.to_string();
        assert!(msg.contains(line) && msg.contains('^'), "{msg}");
    }
}

#[test]
fn events_out_of_order_or_past_the_end_are_reported_at_their_line() {
    let text =
        format!("{HEAD}\n[[event]]\nt_s = 5\nyaw_rad = 1\n\n[[event]]\nt_s = 2\nyaw_rad = 0\n");
    assert_line(&text, 12, &["time order"]);
    let text = format!("{HEAD}\n[[event]]\nt_s = 12\nyaw_rad = 1\n");
    assert_line(&text, 8, &["past the end"]);
    // At the end, or between the last step's start and the end: no step would apply it.
    for t in ["10", "9.9995"] {
        let text = format!("{HEAD}\n[[event]]\nt_s = {t}\nyaw_rad = 1\n");
        assert_line(&text, 8, &["after the run's last step starts (at 9.999 s)"]);
    }
    assert_line("duration_s = 1e-12\n", 1, &["shorter than one step"]);
    // Rows that would come every 3 or 4 steps.
    assert_line(
        "duration_s = 1\noutput_rate_hz = 300\n",
        2,
        &[
            "does not divide SIM_RATE_HZ = 1000",
            "1000, 500, 250, 200, 125, 100",
        ],
    );
    let text = format!("{HEAD}\n[[event]]\nt_s = 1\nyaw_rad = 1\naltitude_m = 4\n");
    assert_line(&text, 10, &["2 actions"]);
}

#[test]
fn a_bad_parameter_overlay_names_its_file_and_line() {
    let (err, _) = failing_run(HEAD, Some("SV_ALT_P 8\nSV_BOGUS 1\n"));
    let msg = err.to_string();
    assert!(matches!(err, ScenarioError::ParamFile { .. }), "{msg}");
    assert!(
        msg.contains("overlay.params: line 2") && msg.contains("SV_BOGUS"),
        "{msg}"
    );
}

#[test]
fn an_overlay_that_contradicts_the_scenario_or_itself_names_its_line() {
    // HEAD says model = "paper": a SIM_MODEL 1 overlay would be silently overridden.
    let (err, path) = failing_run(HEAD, Some("# multibody\nSIM_MODEL 1\n"));
    let msg = err.to_string();
    assert!(matches!(err, ScenarioError::ParamFile { .. }), "{msg}");
    assert!(
        msg.contains("overlay.params: line 2")
            && msg.contains(&format!(
                "SIM_MODEL 1 contradicts model = \"paper\" in {path}"
            )),
        "{msg}"
    );
    let (err, _) = failing_run(HEAD, Some("SV_THR_MIN 10\nSV_THR_MAX 5\n"));
    let msg = err.to_string();
    assert!(
        msg.contains("overlay.params: line 2") && msg.contains("must be at most"),
        "{msg}"
    );
    // The same model, or none in the scenario, is no contradiction.
    let dir = tempfile::tempdir().unwrap();
    for (scenario, overlay) in [
        (
            HEAD.replace("duration_s = 10", "duration_s = 0.1"),
            "SIM_MODEL 0\n",
        ),
        ("duration_s = 0.1\n".to_string(), "SIM_MODEL 1\n"),
    ] {
        let file = dir.path().join("s.toml");
        let params = dir.path().join("o.params");
        fs::write(&file, scenario).unwrap();
        fs::write(&params, overlay).unwrap();
        let out = dir.path().join("out");
        scenario::run_file(&file, &out, Some(&params), &RunOptions::default()).unwrap();
    }
}

#[test]
fn a_scenario_whose_physics_diverges_is_an_error_and_writes_nothing() {
    // A yaw drag factor 6,000 times the paper's, with motors 1 and 3 at full thrust and 2 and
    // 4 off: about 10⁶ rad/s² of yaw, past any sane body rate within 10 ms.
    for model in ["paper", "multibody"] {
        let text = format!(
            "duration_s = 1\nmodel = \"{model}\"\n[params]\nSV_DRAG_FACTOR = 1.0\n\
             [start]\naltitude_m = 10\n[[event]]\nt_s = 0.5\nthrusts_n = [12, 0, 12, 0]\n"
        );
        let (err, _) = failing_run(&text, None);
        let msg = err.to_string();
        let ScenarioError::Diverged(d) = err else {
            panic!("{model}: {msg}");
        };
        assert!(d.time_s > 0.5 && d.time_s < 0.52, "{model}: {msg}");
        assert!(
            msg.contains("diverged at t = 0.5") && msg.contains("SIM_RATE_HZ"),
            "{msg}"
        );
        // The same run through the library (no files) fails the same way.
        let scenario = Scenario::from_toml_str(&text, "inline").unwrap();
        let again = scenario::run(&scenario, &ParamSet::headless()).expect_err("diverges");
        assert_eq!(again.to_string(), msg);
    }
}

/// The trace is written beside the simulation, on a second thread: a write that fails part
/// way (here a full disk, the trace's temporary file pointing at /dev/full) stops the run with
/// that error and leaves the earlier outputs as they were.
#[cfg(target_os = "linux")]
#[test]
fn a_write_that_fails_part_way_stops_the_run_and_keeps_the_earlier_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = folder_with_earlier_outputs(dir.path());
    let tmp = out.join(format!(".trace.csv.{}.tmp", std::process::id()));
    std::os::unix::fs::symlink("/dev/full", &tmp).unwrap();
    // Long enough that the trace outgrows the writer's buffer well before the end.
    let file = dir.path().join("long.toml");
    fs::write(
        &file,
        "duration_s = 300\noutput_rate_hz = 1000\n[start]\naltitude_m = 10\n",
    )
    .unwrap();
    let err = scenario::run_file(&file, &out, None, &RunOptions::default())
        .expect_err("the disk is full");
    let msg = err.to_string();
    assert!(
        matches!(&err, ScenarioError::Write { path, .. } if path == &tmp),
        "{msg}"
    );
    assert!(msg.contains("No space left on device"), "{msg}");
    assert_earlier_outputs_kept(&out);
}

/// A stop asked for through [`RunOptions::stop`] ends the run at its next row, with nothing
/// written and the earlier outputs kept; a folder the run made for its outputs goes too.
#[test]
fn a_stopped_run_writes_nothing_and_removes_the_folders_it_made() {
    let dir = tempfile::tempdir().unwrap();
    let out = folder_with_earlier_outputs(dir.path());
    let opts = RunOptions {
        progress: false,
        stop: Some(std::sync::Arc::new(std::sync::atomic::AtomicBool::new(
            true,
        ))),
    };
    let file = paper_file("ep1_step_10cm");
    let err = scenario::run_file(&file, &out, None, &opts).expect_err("asked to stop");
    assert!(
        matches!(err, ScenarioError::Interrupted { sim_time_s } if sim_time_s == 0.0),
        "{err}"
    );
    assert_earlier_outputs_kept(&out);

    let nested = dir.path().join("new").join("deeper");
    scenario::run_file(&file, &nested, None, &opts).expect_err("asked to stop");
    assert!(
        !dir.path().join("new").exists(),
        "the run left the folders it made"
    );
    // Not asked to stop, the same run writes both files there.
    scenario::run_file(&file, &nested, None, &RunOptions::default()).unwrap();
    assert!(nested.join("trace.csv").is_file() && nested.join("plot.svg").is_file());
}

/// With rows far apart, a stop does not wait for the next row: the run checks for it every
/// [`scenario::PROGRESS_EVERY_STEPS`] steps too.
#[test]
fn a_stop_between_rows_far_apart_ends_the_run_within_a_progress_tick() {
    let dir = tempfile::tempdir().unwrap();
    let out = folder_with_earlier_outputs(dir.path());
    // A day's flight with its two rows at the start and the end: without the check between
    // rows, the stop would wait for the end.
    let file = dir.path().join("day.toml");
    fs::write(
        &file,
        "duration_s = 86400\noutput_rate_hz = 1e-5\n[start]\naltitude_m = 10\n",
    )
    .unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let opts = RunOptions {
        progress: false,
        stop: Some(stop.clone()),
    };
    let err = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        });
        scenario::run_file(&file, &out, None, &opts).expect_err("asked to stop")
    });
    let ScenarioError::Interrupted { sim_time_s } = err else {
        panic!("{err}")
    };
    let ticks = sim_time_s * 1000.0 / scenario::PROGRESS_EVERY_STEPS as f64;
    assert!(
        sim_time_s > 0.0 && sim_time_s < 86400.0 && ticks == ticks.round(),
        "stopped at {sim_time_s} s"
    );
    assert_earlier_outputs_kept(&out);
}

#[test]
fn the_trace_shows_the_position_velocity_altitude_and_climb_targets_flown() {
    let (header, rows) = trace_text(
        "duration_s = 4\noutput_rate_hz = 10\n[start]\naltitude_m = 10\nnorth_m = 3\n\
         [[event]]\nt_s = 1\nvelocity = { north_mps = 2 }\n\
         [[event]]\nt_s = 2\nclimb_rate_mps = 0.5\n\
         [[event]]\nt_s = 3\nthrusts_n = [4, 4, 4, 4]\n",
    );
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let at = |t: &str, name: &str| {
        let row = rows.iter().find(|r| r[0] == t).unwrap();
        row[col(name)].clone()
    };
    let targets = |t: &str| {
        [
            "n_sp_m",
            "e_sp_m",
            "vn_sp_mps",
            "ve_sp_mps",
            "alt_sp_m",
            "climb_sp_mps",
        ]
        .map(|n| at(t, n))
    };
    let nan = || "NaN".to_string();
    let num = |v: &str| v.to_string();
    assert_eq!(
        targets("0.500000"),
        [
            num("3.000000"),
            num("0.000000"),
            nan(),
            nan(),
            num("10.000000"),
            nan()
        ]
    );
    // The row at an event's time shows what the step before it flew.
    assert_eq!(targets("1.000000")[0], "3.000000");
    assert_eq!(
        targets("1.500000"),
        [
            nan(),
            nan(),
            num("2.000000"),
            num("0.000000"),
            num("10.000000"),
            nan()
        ]
    );
    assert_eq!(
        targets("2.500000"),
        [
            nan(),
            nan(),
            num("2.000000"),
            num("0.000000"),
            nan(),
            num("0.500000")
        ]
    );
    // Open loop, nothing is flown to a target.
    assert_eq!(targets("3.500000"), [(); 6].map(|_| nan()));
}

#[test]
fn the_time_keeps_its_places_when_the_other_columns_have_none() {
    let (_, rows) = trace_text("duration_s = 1\noutput_rate_hz = 4\noutput_decimals = 0\n");
    let times: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        times,
        ["0.000000", "0.250000", "0.500000", "0.750000", "1.000000"]
    );
    assert!(rows.iter().all(|r| !r[1].contains('.')), "{rows:?}");
}

#[test]
fn sv_plate_mode_sets_the_plate_mode_at_the_start() {
    let text = "duration_s = 3\n[params]\nSV_PLATE_MODE = 1\n[start]\naltitude_m = 10\n\
                [[event]]\nt_s = 1\nattitude = { roll_rad = 0.4 }\n";
    let s = Scenario::from_toml_str(text, "assist.toml").unwrap();
    let t = scenario::run(&s, &ParamSet::headless()).unwrap();
    // Assist moves EP1 toward the side the vehicle rolls to (eqs 57–58); manual keeps it at 0.
    let ep1 = at(&t, 3.0).plates_m[0];
    assert!(ep1 > 0.05, "EP1 at {ep1} m after 2 s of roll");
    let manual = text.replace("SV_PLATE_MODE = 1", "SV_PLATE_MODE = 0");
    let s = Scenario::from_toml_str(&manual, "manual.toml").unwrap();
    let t = scenario::run(&s, &ParamSet::headless()).unwrap();
    assert!(at(&t, 3.0).plates_m[0].abs() < 1e-6);
}

#[test]
fn an_output_that_is_a_folder_stops_the_run_before_either_output_is_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let out = folder_with_earlier_outputs(dir.path());
    fs::remove_file(out.join("plot.svg")).unwrap();
    fs::create_dir(out.join("plot.svg")).unwrap();
    let err = scenario::run_file(
        &paper_file("ep1_step_10cm"),
        &out,
        None,
        &RunOptions::default(),
    )
    .expect_err("plot.svg is a folder");
    assert!(
        err.to_string().ends_with("plot.svg: is a directory"),
        "{err}"
    );
    assert_eq!(
        fs::read_to_string(out.join("trace.csv")).unwrap(),
        "earlier trace"
    );
    assert_eq!(fs::read_dir(&out).unwrap().count(), 2, "stray files in out");
}

#[test]
fn an_output_folder_that_is_a_file_is_reported_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let not_a_folder = dir.path().join("afile");
    fs::write(&not_a_folder, "x").unwrap();
    let err = scenario::run_file(
        &paper_file("ep1_step_10cm"),
        &not_a_folder,
        None,
        &RunOptions::default(),
    )
    .expect_err("not a folder");
    assert!(err.to_string().ends_with("afile: not a directory"), "{err}");
    assert_eq!(fs::read_to_string(&not_a_folder).unwrap(), "x");
}

#[test]
fn a_missing_scenario_file_is_a_read_error() {
    let out = tempfile::tempdir().unwrap();
    let err = scenario::run_file(
        Path::new("no/such/file.toml"),
        out.path(),
        None,
        &RunOptions::default(),
    )
    .expect_err("no file");
    assert!(matches!(err, ScenarioError::Read { .. }), "{err}");
}

#[test]
fn every_paper_scenario_parses_and_runs() {
    let mut names: Vec<PathBuf> = fs::read_dir(paper_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 15, "{names:?}");
    for path in names {
        let s = load(&path);
        assert_eq!(
            s.model,
            Some(svquad::model::Variant::Paper),
            "{}",
            path.display()
        );
        let t = scenario::run(&s, &ParamSet::headless()).unwrap_or_else(|e| panic!("{e}"));
        let last = t.last().expect("rows");
        assert!((last.t_s - s.duration_s).abs() < 1e-9, "{}", path.display());
        assert!(
            t.rows
                .iter()
                .all(|r| r.values()[..22].iter().all(|v| v.is_finite())),
            "{}: non-finite state",
            path.display()
        );
    }
}

#[test]
fn the_hour_of_the_performance_benchmark_is_an_hour_of_the_paper_model_traced_at_50_hz() {
    let s = load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/hour_hover.toml"));
    assert_eq!(s.duration_s, 3600.0);
    assert_eq!(s.output_rate_hz, 50.0);
    assert_eq!(s.model, Some(svquad::model::Variant::Paper));
}

#[test]
fn the_binary_runs_a_scenario_and_reports_an_error_with_its_line() {
    let out = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_svquad");
    let ok = std::process::Command::new(bin)
        .arg("scenario")
        .arg(paper_file("ep2_step_05cm"))
        .arg("--out")
        .arg(out.path())
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(out.path().join("trace.csv").is_file() && out.path().join("plot.svg").is_file());

    let bad = out.path().join("bad.toml");
    fs::write(&bad, "duration_s = 1\nbogus = 2\n").unwrap();
    let err = std::process::Command::new(bin)
        .arg("scenario")
        .arg(&bad)
        .arg("--out")
        .arg(out.path().join("o2"))
        .output()
        .unwrap();
    assert!(!err.status.success());
    let stderr = String::from_utf8_lossy(&err.stderr);
    assert!(stderr.contains("bad.toml:2:1"), "{stderr}");

    // An error with a cause says each thing once, on one line, and never with a backtrace
    // (it is the input's fault, not the program's), even where backtraces are asked for.
    let overlay = out.path().join("bad.params");
    fs::write(&overlay, "# tuned\nSV_ALT_Q 3\n").unwrap();
    let err = std::process::Command::new(bin)
        .arg("scenario")
        .arg(paper_file("ep2_step_05cm"))
        .arg("--params")
        .arg(&overlay)
        .arg("--out")
        .arg(out.path().join("o3"))
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    assert_eq!(err.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&err.stderr);
    assert_eq!(
        stderr.trim_end(),
        format!(
            "Error: {}: line 2: unknown parameter 'SV_ALT_Q'",
            overlay.display()
        ),
        "{stderr}"
    );
    assert!(
        !out.path().join("o3").exists(),
        "a folder left by a failed run"
    );
}

/// A scenario file in `dir` whose flight lasts longer than any test waits (28 h at 1 kHz).
fn long_flight(dir: &Path) -> PathBuf {
    let file = dir.join("long.toml");
    fs::write(
        &file,
        "duration_s = 100000\noutput_rate_hz = 1000\n[start]\naltitude_m = 10\n",
    )
    .unwrap();
    file
}

/// `svquad scenario FILE --out OUT` started, once its temporary trace exists.
fn binary_under_way(file: &Path, out: &Path) -> std::process::Child {
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_svquad"))
        .arg("scenario")
        .arg(file)
        .arg("--out")
        .arg(out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let tmp = out.join(format!(".trace.csv.{}.tmp", child.id()));
    let started = std::time::Instant::now();
    while !tmp.exists() && started.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(100));
    child
}

/// Ctrl-C (SIGINT) or SIGTERM stops a run: status 128 + the signal's number, the temporary
/// files removed, the earlier outputs kept.
#[cfg(unix)]
#[test]
fn a_signal_stops_the_binary_which_removes_its_temporary_files() {
    let dir = tempfile::tempdir().unwrap();
    let file = long_flight(dir.path());
    for (signal, status) in [("-INT", 130), ("-TERM", 143)] {
        let out = folder_with_earlier_outputs(dir.path());
        let mut child = binary_under_way(&file, &out);
        let sent = std::process::Command::new("kill")
            .arg(signal)
            .arg(child.id().to_string())
            .status();
        if !sent.is_ok_and(|s| s.success()) {
            let _ = child.kill();
        }
        let done = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&done.stderr);
        assert_eq!(done.status.code(), Some(status), "{signal}: {stderr}");
        assert!(stderr.contains("interrupted after"), "{signal}: {stderr}");
        assert_earlier_outputs_kept(&out);
    }
}

/// Two signals at once, as GNU `timeout` sends them (to the process, then to its process
/// group), are one request to stop: the run still cleans up and says it was interrupted.
#[cfg(unix)]
#[test]
fn two_signals_at_once_stop_the_binary_as_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let file = long_flight(dir.path());
    let out = folder_with_earlier_outputs(dir.path());
    let mut child = binary_under_way(&file, &out);
    let pid = child.id();
    let sent = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("kill -INT {pid}; kill -INT {pid}"))
        .status();
    if !sent.is_ok_and(|s| s.success()) {
        let _ = child.kill();
    }
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted after"), "{stderr}");
    assert_earlier_outputs_kept(&out);
}

/// A run killed outright (SIGKILL) cannot remove its temporary files. The next run into the
/// same folder does, once they have been idle a while, but leaves the files a live run holds,
/// a file too new to tell, and whatever else is there.
#[cfg(unix)]
#[test]
fn the_next_run_removes_what_a_killed_run_left_and_keeps_what_a_live_run_holds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    fs::create_dir(&out).unwrap();
    let mut child = binary_under_way(&long_flight(dir.path()), &out);
    let pid = child.id();
    child.kill().unwrap();
    child.wait().unwrap();
    let left = [".trace.csv", ".plot.svg"].map(|f| out.join(format!("{f}.{pid}.tmp")));
    let long_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(60);
    let idle = |path: &Path| {
        let f = fs::OpenOptions::new().write(true).open(path).unwrap();
        f.set_modified(long_ago).unwrap();
    };
    for f in &left {
        assert!(f.is_file(), "SIGKILL left no {}", f.display());
        idle(f);
    }
    // A live run's file: locked by its open handle.
    let live = out.join(".trace.csv.4000000.tmp");
    let held = fs::File::create(&live).unwrap();
    held.lock().unwrap();
    held.set_modified(long_ago).unwrap();
    // Created this moment, perhaps by a run about to lock it.
    let fresh = out.join(".plot.svg.4000001.tmp");
    fs::write(&fresh, "").unwrap();
    // Not a name a run writes under.
    let others = [".trace.csv.x1.tmp", ".trace.csv..tmp", "notes.tmp"].map(|n| out.join(n));
    for f in &others {
        fs::write(f, "keep").unwrap();
        idle(f);
    }

    scenario::run_file(
        &paper_file("ep1_step_10cm"),
        &out,
        None,
        &RunOptions::default(),
    )
    .unwrap();
    for f in &left {
        assert!(!f.exists(), "{} is still there", f.display());
    }
    for f in others.iter().chain([&live, &fresh]) {
        assert!(f.exists(), "{} was removed", f.display());
    }
    assert!(out.join("trace.csv").is_file() && out.join("plot.svg").is_file());
    drop(held);
}

// --- The paper's experiments (section 7) ---------------------------------------------------

fn steady_roll(t: &Trace) -> f64 {
    at(t, 9.0).roll_rad
}

#[test]
fn an_ep1_step_gives_a_steady_roll_toward_the_plate_proportional_to_the_step() {
    let traces: Vec<(f64, Trace)> = [(0.01, "01"), (0.05, "05"), (0.10, "10"), (0.15, "15")]
        .into_iter()
        .map(|(r, n)| (r, paper(&format!("ep1_step_{n}cm"))))
        .collect();
    let per_metre: Vec<f64> = traces.iter().map(|(r, t)| steady_roll(t) / r).collect();
    let reference = per_metre[2];
    for ((r, t), k) in traces.iter().zip(&per_metre) {
        // The plate settles well inside a second.
        let plate = at(t, 1.8).plates_m[0];
        assert!(
            (plate - r).abs() < 0.05 * r,
            "{r} m: plate at {plate} 0.8 s after the step"
        );
        // Positive roll (right side down), steady over the last seconds.
        let roll = steady_roll(t);
        assert!(
            roll > 0.0 && (at(t, 5.0).roll_rad - roll).abs() < 0.05 * roll,
            "{r} m: roll {roll}"
        );
        assert!(
            (k / reference - 1.0).abs() < 0.2,
            "{r} m: {k} rad/m against {reference} for 10 cm"
        );
        // East, ever faster.
        let (v4, v7, v10) = (
            at(t, 4.0).vel_ned_mps[1],
            at(t, 7.0).vel_ned_mps[1],
            at(t, 10.0).vel_ned_mps[1],
        );
        assert!(0.0 < v4 && v4 < v7 && v7 < v10, "{r} m: ve {v4} {v7} {v10}");
        assert!(at(t, 10.0).pos_ned_m[0].abs() < 1e-3, "{r} m: north drift");
        // Yaw is unaffected.
        let yaw = max_by(t, 0.0, |row| row.yaw_rad.abs());
        assert!(yaw < 1e-3, "{r} m: yaw reached {yaw}");
    }
}

#[test]
fn an_ep2_step_pitches_the_nose_down_and_drifts_north() {
    for (r, n) in [(0.01, "01"), (0.05, "05"), (0.10, "10"), (0.15, "15")] {
        let t = paper(&format!("ep2_step_{n}cm"));
        let pitch = at(&t, 9.0).pitch_rad;
        assert!(
            pitch < 0.0 && (pitch / r + 1.06).abs() < 0.2,
            "{r} m: pitch {pitch}"
        );
        assert!(at(&t, 9.0).roll_rad.abs() < 1e-6);
        let (v4, v10) = (at(&t, 4.0).vel_ned_mps[0], at(&t, 10.0).vel_ned_mps[0]);
        assert!(0.0 < v4 && v4 < v10, "{r} m: vn {v4} {v10}");
        assert!(at(&t, 10.0).pos_ned_m[1].abs() < 1e-3);
        assert!(max_by(&t, 0.0, |row| row.yaw_rad.abs()) < 1e-3);
    }
}

#[test]
fn both_plates_roll_and_pitch_together_and_drift_diagonally() {
    let t = paper("both_plates_10cm");
    let end = at(&t, 10.0);
    assert!(end.roll_rad > 0.08 && end.pitch_rad < -0.08, "{end:?}");
    let (n5, e5) = (at(&t, 5.0).pos_ned_m[0], at(&t, 5.0).pos_ned_m[1]);
    let (n10, e10) = (end.pos_ned_m[0], end.pos_ned_m[1]);
    assert!(
        n10 > n5 && n5 > 0.5 && e10 > e5 && e5 > 0.5,
        "n {n5} {n10}, e {e5} {e10}"
    );
    assert!(
        (n10 / e10 - 1.0).abs() < 0.05,
        "not diagonal: n {n10} e {e10}"
    );
}

#[test]
fn moving_ep1_toward_a_turn_rolls_further_and_covers_more_ground() {
    let toward = paper("roll_06_ep1_plus14");
    let away = paper("roll_06_ep1_minus14");
    // Before the plates move both runs are the same, at the setpoint.
    assert!((at(&toward, 3.9).roll_rad - 0.6).abs() < 0.01);
    // Bit for bit (a setpoint the run does not fly is NaN in both).
    let bits = |r: Row| r.values().map(f64::to_bits);
    assert_eq!(bits(at(&toward, 3.9)), bits(at(&away, 3.9)));
    let grown = min_by(&toward, 6.0, |r| r.roll_rad);
    let shrunk = max_by(&away, 6.0, |r| r.roll_rad);
    assert!(grown > 0.7, "roll toward the turn {grown}");
    assert!(shrunk < 0.55, "roll away from the turn {shrunk}");
    let (d_toward, d_away) = (at(&toward, 10.0).pos_ned_m[1], at(&away, 10.0).pos_ned_m[1]);
    assert!(
        d_toward > d_away * 1.2,
        "east by 10 s: {d_toward} against {d_away}"
    );
}

/// The first time the east position is within `tol` of `target` and stays there.
fn settled_at(t: &Trace, target: f64, tol: f64) -> Option<f64> {
    let last_out = t
        .rows
        .iter()
        .rposition(|r| (r.pos_ned_m[1] - target).abs() >= tol)?;
    t.rows.get(last_out + 1).map(|r| r.t_s)
}

fn first_within(t: &Trace, target: f64, tol: f64) -> Option<f64> {
    t.rows
        .iter()
        .find(|r| (r.pos_ned_m[1] - target).abs() < tol)
        .map(|r| r.t_s)
}

#[test]
fn plate_assist_tilts_further_and_arrives_sooner_on_a_long_position_step() {
    let with = paper("position_step_assist");
    let without = paper("position_step_no_assist");
    let tilt = |t: &Trace| max_by(t, 0.0, |r| r.roll_rad.abs());
    assert!(
        tilt(&with) > 0.7 && tilt(&without) < 0.61,
        "{} {}",
        tilt(&with),
        tilt(&without)
    );

    let (first_with, first_without) = (
        first_within(&with, 300.0, 1.0).expect("assist reaches the target"),
        first_within(&without, 300.0, 1.0).expect("no-assist reaches the target"),
    );
    assert!(
        first_with + 1.0 < first_without,
        "first arrival {first_with} against {first_without}"
    );
    let (settled_with, settled_without) = (
        settled_at(&with, 300.0, 1.0).expect("assist settles"),
        settled_at(&without, 300.0, 1.0).expect("no-assist settles"),
    );
    assert!(
        settled_with + 3.0 < settled_without,
        "settled within 1 m at {settled_with} against {settled_without}"
    );
    // Stable: both end at rest on the target, well before the end of the run.
    for t in [&with, &without] {
        assert!(settled_at(t, 300.0, 1.0).is_some_and(|s| s < 70.0));
        let end = at(t, 80.0);
        assert!((end.pos_ned_m[1] - 300.0).abs() < 0.5 && end.vel_ned_mps[1].abs() < 0.05);
        assert!((end.alt_m - 10.0).abs() < 0.1);
    }
}

#[test]
fn open_loop_thrust_above_hover_climbs_and_below_sinks() {
    let up = paper("open_loop_above_hover");
    let down = paper("open_loop_below_hover");
    let start = at(&up, 1.0).alt_m;
    assert!(at(&up, 10.0).alt_m > start + 20.0 && at(&up, 10.0).vel_ned_mps[2] < -5.0);
    assert!(at(&down, 10.0).alt_m < start - 20.0 && at(&down, 10.0).vel_ned_mps[2] > 5.0);
    for t in [&up, &down] {
        let tilt = max_by(t, 0.0, |r| r.roll_rad.abs().max(r.pitch_rad.abs()));
        assert!(tilt < 1e-9, "equal thrusts tilted the vehicle by {tilt}");
        assert!(at(t, 5.0).open_loop && !at(t, 0.5).open_loop);
    }
}

#[test]
fn open_loop_thrust_oscillating_from_zero_to_fifteen_newtons_climbs_in_ripples() {
    let t = paper("open_loop_oscillating");
    assert_eq!(t.params.thrust_max, 15.0);
    let (lo, hi) = (
        min_by(&t, 1.1, |r| r.thrust_n[0]),
        max_by(&t, 1.1, |r| r.thrust_n[0]),
    );
    assert!(lo < 0.05 && hi > 14.95, "thrust swings {lo} … {hi}");
    assert!(at(&t, 10.0).alt_m > 100.0);
    // The climb rate ripples: it falls while the motors are near zero.
    let climb = |s: f64| -at(&t, s).vel_ned_mps[2];
    assert!(climb(8.75) < climb(8.5), "{} {}", climb(8.5), climb(8.75));
}

#[test]
fn a_sine_on_motors_one_and_two_rolls_pitches_and_drifts() {
    let t = paper("open_loop_sine_motors_1_2");
    let roll = max_by(&t, 1.0, |r| r.roll_rad.abs());
    let pitch = max_by(&t, 1.0, |r| r.pitch_rad.abs());
    assert!(roll > 0.2 && pitch > 0.2, "roll {roll} pitch {pitch}");
    let end = at(&t, 10.0);
    assert!(end.pos_ned_m[0].hypot(end.pos_ned_m[1]) > 20.0, "{end:?}");
    assert!(at(&t, 1.0).pos_ned_m[0].abs() < 1e-6);
}

/// Runs a scenario given as text.
fn run_text(text: &str) -> Trace {
    let s = Scenario::from_toml_str(text, "inline.toml").unwrap_or_else(|e| panic!("{e}"));
    scenario::run(&s, &ParamSet::headless()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_vehicle_resting_on_the_ground_idles_and_the_ground_holds_it_until_it_is_asked_to_climb() {
    for model in ["paper", "multibody"] {
        // A plate run out to its stop and a 10 m/s crosswind on its drag, then a climb.
        let t = run_text(&format!(
            "duration_s = 6\nmodel = \"{model}\"\n\
             [params]\nSIM_DRAG_LIN = 0.5\nSIM_WIND_E = 10\n\
             [start]\non_ground = true\n\
             [[event]]\nt_s = 1\nplates = {{ ep1_m = 0.15 }}\n\
             [[event]]\nt_s = 4\naltitude_m = 2\n"
        ));
        let resting = t.rows.iter().filter(|r| r.t_s <= 4.0);
        for r in resting {
            let moved = r
                .pos_ned_m
                .iter()
                .chain(&r.vel_ned_mps)
                .chain(&r.omega_frd_radps);
            assert!(
                moved.chain(&[r.roll_rad, r.pitch_rad]).all(|v| *v == 0.0),
                "{model}: the shell moved on the ground at {}: {r:?}",
                r.t_s
            );
            assert_eq!(r.thrust_n, [0.0; 4], "{model}: idle is SV_THR_MIN");
            assert!(
                r.open_loop && r.alt_sp_m.is_nan(),
                "{model}: nothing flies it"
            );
        }
        assert!((at(&t, 3.0).plates_m[0] - 0.15).abs() < 1e-9, "{model}");
        // Asked to climb, it is flown again and leaves the ground.
        let end = t.last().unwrap();
        assert!(!end.open_loop && end.alt_sp_m == 2.0, "{model}: {end:?}");
        assert!(end.alt_m > 1.0, "{model}: {end:?}");
    }
}

#[test]
fn a_crash_is_told_from_a_landing() {
    // Motors cut at 10 m: a free fall onto the ground at √(2·g·10) ≈ 14 m/s.
    let crash = "duration_s = 4\n[start]\naltitude_m = 10\n[[event]]\nt_s = 0.5\nthrusts_n = [0, 0, 0, 0]\n";
    let t = run_text(crash);
    assert_eq!(t.hard_touchdowns.len(), 1, "{:?}", t.hard_touchdowns);
    let hit = t.hard_touchdowns[0];
    assert!(
        (hit.speed_mps - (2.0_f64 * 9.81 * 10.0).sqrt()).abs() < 0.05,
        "{hit:?}"
    );
    assert!(hit.tilt_rad < 1e-9 && (hit.time_s - (0.5 + (20.0_f64 / 9.81).sqrt())).abs() < 0.01);
    // Landed by the controller, it is no crash.
    let landing =
        run_text("duration_s = 20\n[start]\naltitude_m = 3\n[[event]]\nt_s = 1\naltitude_m = 0\n");
    assert!(landing.last().unwrap().alt_m == 0.0, "it landed");
    assert!(
        landing.hard_touchdowns.is_empty(),
        "{:?}",
        landing.hard_touchdowns
    );

    // The binary says so on its standard error, and still writes both outputs.
    let out = tempfile::tempdir().unwrap();
    let file = out.path().join("crash.toml");
    fs::write(&file, crash).unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_svquad"))
        .arg("scenario")
        .arg(&file)
        .arg("--out")
        .arg(out.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: the vehicle hit the ground at t = 1.928 s at 14.0 m/s"),
        "{stderr}"
    );
    assert!(out.path().join("trace.csv").is_file() && out.path().join("plot.svg").is_file());
}

#[test]
fn a_vehicle_sent_back_to_the_ground_sets_down_and_idles_there() {
    for model in ["paper", "multibody"] {
        // Up to 5 m from the ground, then down to it: the climb leaves an integral that would
        // hold the vehicle a millimetre up for minutes, were the motors not cut just above it.
        let t = run_text(&format!(
            "duration_s = 40\nmodel = \"{model}\"\n[start]\non_ground = true\n\
             [[event]]\nt_s = 1\naltitude_m = 5\n[[event]]\nt_s = 20\naltitude_m = 0\n"
        ));
        assert!(
            (at(&t, 19.0).alt_m - 5.0).abs() < 0.01,
            "{model}: it climbed"
        );
        let end = t.last().unwrap();
        assert!(
            end.open_loop && end.thrust_n == [0.0; 4],
            "{model}: {end:?}"
        );
        assert_eq!((end.alt_m, end.vel_ned_mps), (0.0, [0.0; 3]), "{model}");
        assert!(
            t.hard_touchdowns.is_empty(),
            "{model}: {:?}",
            t.hard_touchdowns
        );
    }
}
